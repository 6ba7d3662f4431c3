"""The paper's Tables 3-5 (calibrated parameters: mean, std, min, max per model) and the same
layout computed from a calibration's ``params.csv`` (DESIGN.md §4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..calibration.data import numeric_columns
from ..models import KMH

ROWS: tuple[str, ...] = ("a", "b", "s0", "v0", "T", "delta", "gamma", "rmse_cal", "rmse_val")
"""Row order of the tables."""

LABELS: dict[str, str] = {
    "a": "a (m/s²)", "b": "b (m/s²)", "s0": "s0 (m)", "v0": "v0 (km/h)", "T": "T (s)",
    "delta": "δ", "gamma": "γ", "rmse_cal": "RMSE calibration (m)",
    "rmse_val": "RMSE validation (m)",
}

PARAMS_COLUMNS: tuple[str, ...] = ("pair_id", "model", "a", "b", "s0", "v0", "T", "delta",
                                   "gamma", "rmse_cal", "rmse_val", "n_evals")
"""Columns of ``params.csv`` (v0 in m/s; delta, gamma empty for IDM+)."""


def _t(rows: dict[str, tuple[float, float, float, float]]) -> dict[str, tuple[float, ...]]:
    return rows


# mean, std, min, max; v0 in km/h; gamma mean is the mode (categorical in the paper)
PAPER_TABLES: dict[str, dict[str, dict[str, tuple[float, ...]]]] = {
    "3": {  # driving simulator, normal driving
        "idm+": _t({"a": (3.45, 0.90, 0.88, 4.00), "b": (3.67, 1.25, 0.85, 4.50),
                    "s0": (6.94, 3.30, 1.00, 10.00), "v0": (79.49, 30.37, 32.45, 108.00),
                    "T": (1.29, 0.80, 0.20, 3.00), "rmse_cal": (2.77, 0.92, 0.82, 4.68),
                    "rmse_val": (3.63, 0.98, 0.93, 6.32)}),
        "idmts": _t({"a": (3.55, 0.68, 1.06, 4.00), "b": (3.72, 1.15, 0.87, 4.50),
                     "s0": (6.20, 3.10, 1.00, 10.00), "v0": (79.06, 27.20, 33.93, 108.00),
                     "T": (1.29, 0.78, 0.20, 3.00), "delta": (0.59, 0.30, 0.04, 0.90),
                     "gamma": (3.00, 0.92, 1.00, 4.00), "rmse_cal": (2.53, 0.92, 0.72, 4.12),
                     "rmse_val": (2.63, 0.94, 0.76, 4.72)}),
    },
    "4": {  # driving simulator, distracted driving
        "idm+": _t({"a": (3.01, 1.12, 0.73, 4.00), "b": (3.24, 1.44, 0.50, 4.50),
                    "s0": (5.97, 3.20, 1.00, 10.00), "v0": (78.74, 30.44, 27.37, 108.00),
                    "T": (1.68, 0.93, 0.20, 3.00), "rmse_cal": (2.25, 1.03, 0.31, 4.47),
                    "rmse_val": (3.21, 1.02, 0.39, 5.32)}),
        "idmts": _t({"a": (3.09, 1.05, 0.69, 4.00), "b": (3.73, 1.08, 0.90, 4.50),
                     "s0": (6.13, 2.77, 1.00, 10.00), "v0": (77.81, 26.04, 27.55, 108.00),
                     "T": (1.55, 0.85, 0.20, 3.00), "delta": (0.60, 0.26, 0.05, 0.90),
                     "gamma": (3.00, 0.98, 1.00, 4.00), "rmse_cal": (1.92, 1.01, 0.32, 4.32),
                     "rmse_val": (2.32, 1.03, 0.36, 4.68)}),
    },
    "5": {  # NGSIM I-80, 396 lane-2 pairs
        "idm+": _t({"a": (2.16, 1.23, 0.73, 4.00), "b": (2.92, 1.39, 0.50, 4.50),
                    "s0": (2.23, 1.57, 0.5, 4.30), "v0": (96.76, 25.17, 54.16, 113.99),
                    "T": (2.06, 0.54, 0.50, 2.50), "rmse_cal": (4.72, 1.90, 1.08, 12.15),
                    "rmse_val": (5.32, 1.80, 2.45, 12.09)}),
        "idmts": _t({"a": (2.31, 1.15, 0.72, 4.00), "b": (2.52, 1.24, 0.50, 4.50),
                     "s0": (2.26, 1.28, 0.50, 5.23), "v0": (99.46, 23.39, 54.87, 115.54),
                     "T": (1.65, 0.58, 0.51, 2.50), "delta": (0.60, 0.29, 0.0, 0.9),
                     "gamma": (3.00, 1.06, 1.00, 4.00), "rmse_cal": (3.98, 2.08, 0.64, 12.23),
                     "rmse_val": (4.81, 1.72, 1.71, 11.45)}),
    },
}
"""The paper's Tables 3 (simulator, normal), 4 (simulator, distracted) and 5 (NGSIM I-80)."""


def paper_mean_params(table: str, model: str = "idmts") -> dict[str, float]:
    """Mean parameters of a paper table in SI (v0 converted from km/h; gamma: the mode)."""
    t = PAPER_TABLES[table][model]
    out = {k: t[k][0] for k in ("a", "b", "s0", "v0", "T", "delta", "gamma") if k in t}
    out["v0"] *= KMH
    return out


def read_params(path: str | Path) -> pd.DataFrame:
    """Read a calibration ``params.csv`` (a file or the directory holding it).

    Checks the DESIGN.md §4 columns and that every parameter is numeric; ValueError names the
    file, the column and the line."""
    path = Path(path)
    if path.is_dir():
        path = path / "params.csv"
    if not path.exists():
        raise ValueError(f"{path}: no calibration result (params.csv) found")
    df = pd.read_csv(path)
    missing = [c for c in PARAMS_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; params.csv needs "
                         f"{list(PARAMS_COLUMNS)}")
    df["model"] = df["model"].astype(str).str.lower()
    numeric_columns(df, ("a", "b", "s0", "v0", "T", "rmse_cal"), path, error=ValueError)
    for c in ("delta", "gamma", "rmse_val", "n_evals"):
        df[c] = pd.to_numeric(df[c], errors="coerce")
    ts = df["model"] == "idmts"
    for c in ("delta", "gamma"):
        bad = np.flatnonzero(ts.to_numpy() & ~np.isfinite(df[c].to_numpy(float)))
        if len(bad):
            raise ValueError(f"{path}: IDMTS row at line {bad[0] + 2} has no {c!r}")
    df.attrs["source"] = str(path)
    return df


def _is_categorical(x: np.ndarray) -> bool:
    return len(x) > 0 and bool(np.all(np.abs(x - np.round(x)) < 1e-9))


def summarize(df: pd.DataFrame, models: tuple[str, ...] = ("idm+", "idmts")
              ) -> dict[str, dict[str, tuple[float, float, float, float]]]:
    """mean, std, min, max of every parameter and RMSE per model (v0 in km/h). gamma's 'mean'
    is its mode when all fitted gammas are integers (the paper's categorical gamma)."""
    out: dict[str, dict[str, tuple[float, float, float, float]]] = {}
    for m in models:
        sub = df[df["model"] == m]
        if not len(sub):
            continue
        rows = {}
        for r in ROWS:
            if r in ("delta", "gamma") and m != "idmts":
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
    return "" if v is None or not np.isfinite(v) else f"{v:.2f}"


def comparison_table(ours: dict[str, dict[str, tuple[float, ...]]], table: str | None,
                     models: tuple[str, ...] = ("idm+", "idmts")) -> str:
    """Markdown table in the paper's layout: per model mean/std/min/max, our values and, when
    ``table`` names a paper table ("3", "4", "5"), the paper's mean and std beside them."""
    paper = PAPER_TABLES.get(table or "", {})
    head = ["parameter"]
    for m in models:
        name = "IDM+" if m == "idm+" else "IDMTS"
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
