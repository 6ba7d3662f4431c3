"""The paper's Tables 3-5 and the same layout computed from a calibration.

The tables hold the calibrated parameters (mean, std, min, max per model); ours are computed from a
calibration's ``params.csv`` (columns described in ``data/README.md``).

The paper's values are defined once, in ``idmts_env.calibration.paper``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..calibration.data import numeric_columns
from ..calibration.paper import PAPER_TABLES, Stats
from ..calibration.pipeline import PARAM_COLUMNS, RESULT_COLUMNS
from ..models import IDM_FIELDS, IDM_PLUS, IDMTS, KMH, MODEL_NAMES, model_name

ROWS: tuple[str, ...] = PARAM_COLUMNS + ("rmse_cal", "rmse_val")
"""Row order of the tables."""

COMPARED: tuple[str, ...] = (MODEL_NAMES[IDM_PLUS], MODEL_NAMES[IDMTS])
"""The models the paper's tables compare."""

LABELS: dict[str, str] = {
    "a": "a (m/s²)", "b": "b (m/s²)", "s0": "s0 (m)", "v0": "v0 (km/h)", "T": "T (s)",
    "delta": "δ", "gamma": "γ", "rmse_cal": "RMSE calibration (m)",
    "rmse_val": "RMSE validation (m)",
}
"""Row labels of the tables."""

def read_params(path: str | Path) -> pd.DataFrame:
    """Read a calibration's ``params.csv`` and check its columns and values.

    Parameters
    ----------
    path : str or pathlib.Path
        The file, or the folder holding it.

    Returns
    -------
    pandas.DataFrame
        The rows (model names lower case; ``attrs["source"]`` the file).

    Raises
    ------
    ValueError
        If the file is missing, lacks a column of
        ``idmts_env.calibration.pipeline.RESULT_COLUMNS`` or has a missing or non-numeric
        parameter; the message names the file, the column and the line.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "params.csv"
    if not path.exists():
        raise ValueError(f"{path}: no calibration result (params.csv) found")
    df = pd.read_csv(path)
    missing = [c for c in RESULT_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; params.csv needs "
                         f"{list(RESULT_COLUMNS)}")
    df["model"] = df["model"].astype(str).str.lower()
    numeric_columns(df, IDM_FIELDS + ("rmse_cal",), path, error=ValueError)
    for c in ("delta", "gamma", "rmse_val", "n_evals"):
        df[c] = pd.to_numeric(df[c], errors="coerce")
    ts = df["model"] == MODEL_NAMES[IDMTS]
    for c in ("delta", "gamma"):
        bad = np.flatnonzero(ts.to_numpy() & ~np.isfinite(df[c].to_numpy(float)))
        if len(bad):
            raise ValueError(f"{path}: IDMTS row at line {bad[0] + 2} has no {c!r}")
    df.attrs["source"] = str(path)
    return df


def _is_categorical(x: np.ndarray) -> bool:
    """Whether every value of a non-empty ``x`` is an integer."""
    return len(x) > 0 and bool(np.all(np.abs(x - np.round(x)) < 1e-9))


def summarize(df: pd.DataFrame, models: tuple[str, ...] = COMPARED
              ) -> dict[str, dict[str, Stats]]:
    """Statistics of every parameter and RMSE per model, in the layout of the paper's tables.

    Parameters
    ----------
    df : pandas.DataFrame
        ``params.csv`` rows (``read_params``).
    models : tuple of str
        Models to summarise.

    Returns
    -------
    dict of str to dict
        Per model, per row of ``ROWS``: mean, std, min, max (v0 in km/h, RMSE in m);
        gamma's 'mean' is its mode when all fitted gammas are integers (the paper's
        categorical gamma); ``n`` the number of pairs.
    """
    out: dict[str, dict[str, Stats]] = {}
    for m in models:
        sub = df[df["model"] == m]
        if not len(sub):
            continue
        rows = {}
        for r in ROWS:
            if r in ("delta", "gamma") and m != MODEL_NAMES[IDMTS]:
                continue
            x = sub[r].to_numpy(float)
            x = x[np.isfinite(x)]
            if r == "v0":
                x = x / KMH
            if not len(x):
                continue
            centre = float(np.mean(x))
            if r == "gamma" and _is_categorical(x):
                vals, counts = np.unique(np.round(x), return_counts=True)
                centre = float(vals[np.argmax(counts)])
            sd = float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
            rows[r] = (centre, sd, float(np.min(x)), float(np.max(x)))
        rows["n"] = (float(len(sub)),) * 4
        out[m] = rows
    return out


def _fmt(v: float | None) -> str:
    """Two decimals, or empty for None and non-finite values."""
    return "" if v is None or not np.isfinite(v) else f"{v:.2f}"


def comparison_table(ours: dict[str, dict[str, tuple[float, ...]]], table: str | None,
                     models: tuple[str, ...] = COMPARED) -> str:
    """Markdown table in the layout of the paper's tables, ours beside the paper's.

    Parameters
    ----------
    ours : dict of str to dict
        ``summarize`` of a calibration.
    table : str or None
        ``"3"``, ``"4"`` or ``"5"`` adds that paper table's mean and std; None: ours only.
    models : tuple of str
        Models to show, in order.

    Returns
    -------
    str
        The markdown table (one row per entry of ``ROWS``, then the pair counts).
    """
    paper = PAPER_TABLES.get(table or "", {})
    head = ["parameter"]
    for m in models:
        name = model_name(m).upper()
        head += [f"{name} mean", f"{name} std", f"{name} min", f"{name} max"]
        if paper:
            head += [f"{name} paper mean", f"{name} paper std"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in ROWS:
        cells = [LABELS[r] + ("*" if r == "gamma" else "")]
        for m in models:
            o = ours.get(m, {}).get(r)
            cells += [_fmt(x) for x in o] if o else [""] * 4
            if paper:
                pv = paper.get(m, {}).get(r)
                cells += [_fmt(pv[0]), _fmt(pv[1])] if pv else ["", ""]
        lines.append("| " + " | ".join(cells) + " |")
    cells = ["pairs"]
    for m in models:
        cells += [str(int(ours.get(m, {}).get("n", (0,))[0]))] + [""] * (5 if paper else 3)
    lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
