"""Results of a calibration run: Table 5 style summary, driver split, population YAML.

``summary.md`` follows the layout of the paper's Table 5 (mean / std / min / max per parameter
and RMSE, per model; v0 in km/h there, m/s in ``params.csv``) with the paper's values beside
ours. The split by follower vehicle (70/30, seeded) measures how a population of parameter sets
fitted on the calibration drivers reproduces drivers it has not seen.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd
import yaml

from ..models import KMH, TABLE2_BOUNDS
from .data import PairBatch
from .paper import PAPER_TABLE5, Stats
from .pipeline import model_fields, params_matrix, simulate_rmse

DRIVER_FRACTION = 0.7
"""Share of the follower vehicles in the calibration part of the split by driver."""

LABELS: dict[str, str] = {
    "a": "a (m/s2)", "b": "b (m/s2)", "s0": "s0 (m)", "v0": "v0 (km/h)", "T": "T (s)",
    "delta": "delta", "gamma": "gamma", "rmse_cal": "RMSE calibration (m)",
    "rmse_val": "RMSE validation (m)"}
"""Row labels of the Table 5 layout in ``summary.md``."""


@contextlib.contextmanager
def atomic_file(path: str | Path, mode: str = "w") -> Iterator[IO[Any]]:
    """Open a file for writing that appears complete or not at all.

    Writes go to a temporary file in the same folder, renamed over ``path`` (``os.replace``)
    when the block ends without an exception; on an exception the temporary file is removed
    and an existing ``path`` stays as it was.

    Parameters
    ----------
    path : str or pathlib.Path
        The file; its folder is created if needed.
    mode : {"w", "wb"}, default "w"
        Text or binary.

    Yields
    ------
    file object
        The temporary file, open for writing.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_atomic(path: str | Path, text: str) -> None:
    """Write a text file atomically (``atomic_file``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file; its folder is created if needed.
    text : str
        The content.
    """
    with atomic_file(path) as fh:
        fh.write(text)


def write_section(path: str | Path, mark: str, body: str) -> None:
    """Replace the text between ``<!-- mark -->`` and ``<!-- /mark -->`` of a text file
    (the pair appended when missing, the file created), atomically; the rest is kept.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    mark : str
        The section's name.
    body : str
        Its new content.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "r.md"
    >>> p.write_text("# R\\n") and write_section(p, "table", "old\\n")
    >>> write_section(p, "table", "new\\n")
    >>> print(p.read_text(), end="")
    # R
    <BLANKLINE>
    <!-- table -->
    new
    <!-- /table -->
    """
    p = Path(path)
    text = p.read_text() if p.exists() else ""
    if f"<!-- {mark} -->" not in text:
        text += f"\n<!-- {mark} -->\n<!-- /{mark} -->\n"
    a, b = text.index(f"<!-- {mark} -->"), text.index(f"<!-- /{mark} -->")
    write_atomic(p, text[:a] + f"<!-- {mark} -->\n" + body + text[b:])


def _stats(x: np.ndarray) -> Stats:
    """mean, std (ddof 1; 0 for one value), min, max."""
    x = np.asarray(x, float)
    return (float(np.mean(x)), float(np.std(x, ddof=1)) if len(x) > 1 else 0.0,
            float(np.min(x)), float(np.max(x)))


def _mode(x: np.ndarray) -> float:
    """Most frequent value of ``x`` rounded to integers."""
    vals, counts = np.unique(np.rint(x), return_counts=True)
    return float(vals[np.argmax(counts)])


def table5(params: pd.DataFrame, model: str, categorical_gamma: bool = True
           ) -> dict[str, Stats]:
    """Statistics of one model's calibrated parameters and RMSEs, in the Table 5 layout.

    Parameters
    ----------
    params : pandas.DataFrame
        ``params.csv`` rows.
    model : str
        Model name.
    categorical_gamma : bool
        Whether gamma's 'mean' is its mode.

    Returns
    -------
    dict of str to tuple of float
        mean, std, min, max per parameter and RMSE (v0 in km/h, RMSE in m).
    """
    rows = params[params["model"] == model]
    out = {}
    for f in model_fields(model) + ("rmse_cal", "rmse_val"):
        x = rows[f].to_numpy(float)
        if f == "v0":
            x = x / KMH
        st = _stats(x)
        if f == "gamma" and categorical_gamma:
            st = (_mode(x),) + st[1:]
        out[f] = st
    return out


def table5_markdown(params: pd.DataFrame, models: list[str], categorical_gamma: bool = True,
                    paper: bool = True) -> str:
    """The Table 5 layout as markdown: per model, ours (mean std min max) and the paper's.

    Parameters
    ----------
    params : pandas.DataFrame
        ``params.csv`` rows.
    models : list of str
        Models to show, in order.
    categorical_gamma : bool
        Whether gamma's 'mean' is its mode.
    paper : bool
        Whether to add the paper's values (``idmts_env.calibration.paper.PAPER_TABLE5``).

    Returns
    -------
    str
        One markdown table per model with rows.
    """
    lines = []
    for m in models:
        rows = params[params["model"] == m]
        if len(rows) == 0:
            continue
        ours = table5(params, m, categorical_gamma)
        pap = PAPER_TABLE5.get(m) if paper else None
        head = f"| {m.upper()} ({len(rows)} pairs) | mean | std | min | max |"
        sep = "|---|---|---|---|---|"
        if pap:
            head += " paper mean | paper std | paper min | paper max |"
            sep += "---|---|---|---|"
        lines += [head, sep]
        for f, st in ours.items():
            mean = f"{st[0]:.2f}" + ("*" if f == "gamma" and categorical_gamma else "")
            cells = [mean] + [f"{v:.2f}" for v in st[1:]]
            if pap:
                ps = pap.get(f)
                cells += [f"{v:.2f}" for v in ps] if ps else [""] * 4
            lines.append(f"| {LABELS[f]} | " + " | ".join(cells) + " |")
        lines.append("")
    if categorical_gamma and any(m == "idmts" for m in models):
        lines.append("\\* mode of gamma (categorical, values 1..gamma_max).")
    return "\n".join(lines)


def idmts_vs_idmplus(params: pd.DataFrame, tol: float = 1e-3) -> pd.DataFrame:
    """IDM+ and IDMTS calibration RMSE per pair and their difference.

    Parameters
    ----------
    params : pandas.DataFrame
        ``params.csv`` rows.
    tol : float
        Difference above which IDMTS counts as worse (m).

    Returns
    -------
    pandas.DataFrame
        Indexed by pair id: ``idm+``, ``idmts`` (m), ``diff`` = IDMTS - IDM+ (m) and
        ``idmts_worse``.
    """
    a = params[params["model"] == "idm+"].set_index("pair_id")["rmse_cal"]
    b = params[params["model"] == "idmts"].set_index("pair_id")["rmse_cal"]
    both = pd.DataFrame({"idm+": a, "idmts": b}).dropna()
    both["diff"] = both["idmts"] - both["idm+"]
    both["idmts_worse"] = both["diff"] > tol
    return both


def driver_split(batch: PairBatch, seed: int = 0, fraction: float = DRIVER_FRACTION
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Split the follower vehicles (not rows or pairs) into calibration and validation drivers.

    Parameters
    ----------
    batch : PairBatch
        The pairs.
    seed : int
        Seed of the split.
    fraction : float
        Share of the drivers in the calibration part (dimensionless).

    Returns
    -------
    cal, val : numpy.ndarray
        Boolean masks over the pairs of ``batch``.
    """
    keys = batch.driver_keys()
    drivers = np.array(sorted(set(keys)))
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(70,)))
    perm = rng.permutation(len(drivers))
    n_cal = int(round(fraction * len(drivers)))
    cal_drivers = set(drivers[perm[:n_cal]].tolist())
    cal = np.array([k in cal_drivers for k in keys])
    return cal, ~cal


def population_transfer(batch: PairBatch, params: pd.DataFrame, model: str, seed: int = 0,
                        fraction: float = DRIVER_FRACTION) -> dict[str, Any] | None:
    """How the parameter sets of the calibration drivers reproduce the unseen drivers.

    Every validation pair is simulated over its whole duration with (i) its own calibrated
    parameters (fitted on its calibration part, the reference), (ii) the median parameter set
    of the calibration drivers, (iii) each calibration driver's set (mean over the population:
    a randomly drawn driver) and (iv) the best of them for that pair.

    Parameters
    ----------
    batch : PairBatch
        The pairs.
    params : pandas.DataFrame
        ``params.csv`` rows.
    model : str
        Model name.
    seed : int
        Seed of the split by driver.
    fraction : float
        Share of the drivers in the calibration part (dimensionless).

    Returns
    -------
    dict of str to Any or None
        ``n_cal_drivers``, ``n_val_drivers`` and the mean gap RMSEs (m) ``own``,
        ``median_set``, ``random_member``, ``best_member``; None with too few pairs.
    """
    rows = params[params["model"] == model].set_index("pair_id")
    ok = np.isin(batch.pair_id, rows.index.to_numpy())
    if ok.sum() < 4:
        return None
    b = batch.subset(ok)
    cal, val = driver_split(b, seed, fraction)
    if cal.sum() < 2 or val.sum() < 1:
        return None
    pop = params_matrix(rows.loc[b.pair_id[cal]].reset_index(), model)
    vb = b.subset(val)
    own = params_matrix(rows.loc[vb.pair_id].reset_index(), model)
    fields = model_fields(model)
    med = np.median(pop, axis=0)
    if "gamma" in fields:
        g = fields.index("gamma")
        med[g] = _mode(pop[:, g]) if np.allclose(pop[:, g], np.rint(pop[:, g])) else med[g]
    r_own, _ = simulate_rmse(model, vb, own[:, None, :])
    r_med, _ = simulate_rmse(model, vb, med[None, :])
    r_pop, _ = simulate_rmse(model, vb, pop)
    return {"n_cal_drivers": int(cal.sum()), "n_val_drivers": int(val.sum()),
            "own": float(r_own.mean()), "median_set": float(r_med.mean()),
            "random_member": float(r_pop.mean()), "best_member": float(r_pop.min(axis=1).mean())}


def population_dict(params: pd.DataFrame, model: str, name: str, source: str,
                    categorical_gamma: bool = True,
                    gamma_max: float = TABLE2_BOUNDS["gamma"][1],
                    intervals: pd.DataFrame | None = None) -> dict[str, Any]:
    """A driver population mapping (layout of ``idmts_env.population``, SI units).

    The population bootstraps whole calibrated rows, one per pair, so that it keeps the
    dependence between a driver's parameters: where the data fix only a combination of
    parameters (T and delta trade off through T_B = T (1 - delta)^(-1/gamma)), the drawn
    drivers keep that combination, where independent draws of each parameter would build
    drivers no pair supports. With ``intervals`` the notes give each parameter's identified
    share (90 % profile interval) and the share of pairs flagged for a low effective sample
    size: a parameter identified on few pairs varies across the rows by estimation error as
    much as by drivers' differences.

    Parameters
    ----------
    params : pandas.DataFrame
        ``params.csv`` rows.
    model : str
        Model name.
    name : str
        The population's name.
    source : str
        Where it comes from.
    categorical_gamma : bool
        Whether to count the gamma values in the notes.
    gamma_max : float
        Upper bound of gamma (dimensionless); above 4 it is written as a bound.
    intervals : pandas.DataFrame or None
        ``intervals.csv`` rows (any models; this model's are used).

    Returns
    -------
    dict of str to Any
        ``dist: empirical`` with the per-driver ``samples`` it bootstraps; summary statistics
        of each parameter, its identified share and the pair ids in ``notes``.
    """
    rows = params[params["model"] == model]
    fields = model_fields(model)
    X = params_matrix(rows, model)
    share: dict[str, float] | None = None
    low = None
    if intervals is not None:
        iv = intervals[intervals["model"] == model]
        share = {f: float(iv.loc[iv["param"] == f, "identified"].astype(str).str.lower()
                          .eq("true").mean()) if (iv["param"] == f).any() else 0.0
                 for f in fields}
        if "low_n_eff" in iv and len(iv):
            low = iv.groupby("pair_id")["low_n_eff"].first().astype(str).str.lower().eq("true")
    notes = [f"{len(X)} calibrated drivers (one per pair), bootstrapped as whole rows (the "
             "dependence between parameters kept); summary, SI units:"]
    for i, f in enumerate(fields):
        x = X[:, i]
        st = _stats(x)
        line = f"{f}: mean {st[0]:.4g}, std {st[1]:.4g}, min {st[2]:.4g}, max {st[3]:.4g}"
        if f == "gamma" and categorical_gamma:
            vals = np.arange(1, int(gamma_max) + 1)
            counts = [int((np.rint(x) == v).sum()) for v in vals]
            line += ", counts " + ", ".join(f"{v}: {c}" for v, c in zip(vals, counts,
                                                                           strict=True))
        if share is not None:
            line += f"; identified (90 % profile interval) on {share[f]:.0%} of the pairs"
        notes.append(line)
    if "T" in fields and "delta" in fields:
        j_t, j_d, j_g = fields.index("T"), fields.index("delta"), fields.index("gamma")
        t_b = X[:, j_t] * (1.0 - X[:, j_d]) ** (-1.0 / X[:, j_g])
        notes.append(f"T_B = T (1 - delta)^(-1/gamma): mean {np.mean(t_b):.4g}, median "
                     f"{np.median(t_b):.4g} s; corr(T, delta) "
                     f"{np.corrcoef(X[:, j_t], X[:, j_d])[0, 1]:+.2f}")
    if share is None:
        notes.append("identification not checked (no profile intervals); idmts calibrate "
                     "--uncertainty profile adds each parameter's identified share")
    else:
        notes.append("a parameter identified on few pairs varies across the rows by "
                     "estimation error as much as by drivers' differences: its spread is an "
                     "upper bound on the drivers' heterogeneity, not a measurement of it")
    if low is not None:
        notes.append(f"pairs with an effective sample size below 10: {float(low.mean()):.0%}")
    notes.append("pair ids: " + ", ".join(str(p) for p in rows["pair_id"]))
    out: dict[str, Any] = {"name": name, "model": model, "source": source,
                           "notes": "\n".join(notes)}
    if "gamma" in fields and gamma_max > TABLE2_BOUNDS["gamma"][1]:
        out["bounds"] = {"gamma": [1.0, float(gamma_max)]}
    out["dist"] = "empirical"
    out["samples"] = [{f: float(x[j]) for j, f in enumerate(fields)} for x in X]
    return out


def write_population(path: str | Path, pop: dict[str, Any]) -> None:
    """Write a population mapping as YAML, atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        The YAML file.
    pop : dict of str to Any
        A mapping from ``population_dict``.
    """
    write_atomic(path, yaml.safe_dump(pop, sort_keys=False, default_flow_style=None, width=100))
