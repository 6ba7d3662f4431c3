"""Variance-based (Sobol) sensitivity of the calibration objective to each parameter.

Method
------
The calibration objective of a pair, the gap RMSE (m) on its calibration part (the first
``cal_fraction`` of its samples, ``idmts_env.calibration.pipeline.GapObjective``), is a
function of the model's parameters. Drawing the parameters uniformly over the calibration
bounds (paper Table 2, or narrower bounds given here), its variance splits into the shares of
each parameter (Sobol 2001): the first-order index S1_j is the share of the variance explained
by parameter j alone, the total index ST_j the share in which j takes part, alone or through
interactions. A parameter with ST_j near 0 does not change the objective anywhere in the
bounds and cannot be calibrated; Punzo, Montanino & Ciuffo (2015) used these indices to
decide which car-following parameters to calibrate.

The estimates are those of SALib 1.6 (``SALib.sample.sobol.sample``: Saltelli's scheme on a
scrambled Sobol sequence, N (D + 2) parameter sets for D parameters; ``SALib.analyze.sobol``:
Saltelli et al. 2010 for S1, Jansen 1999 for ST), with bootstrap confidence intervals over the
N base samples. All pairs share one sample; the objective is evaluated for all pairs and a
block of parameter sets at once, one compiled ``idmts_env.sim.batch_gap_sse`` call per block.

A categorical gamma ({1, ..., gamma_max}, as calibrated) is sampled uniformly on
[lo - 0.5, hi + 0.5] and rounded, so that every category carries the same weight.

Aggregation over pairs (``aggregate``): the mean of each index over the pairs with a Student-t
95 % interval over the pairs (the pairs are the replicates), the median, and the share of
pairs where ST exceeds ``NEGLIGIBLE``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ...models import IDMTS, model_id
from ..data import PairBatch
from ..pipeline import GapObjective, bounds_for, model_fields, split_index
from ..settings import CalibrationSettings

SOBOL_COLUMNS: tuple[str, ...] = ("pair_id", "model", "param", "S1", "S1_conf", "ST",
                                  "ST_conf", "rmse_mean", "rmse_std")
"""Columns of the per-pair indices (``indices.csv``): ``S1_conf`` and ``ST_conf`` are the
half-widths of the bootstrap intervals; ``rmse_mean`` and ``rmse_std`` the mean and standard
deviation of the objective (m) over the sample."""

AGGREGATE_COLUMNS: tuple[str, ...] = ("model", "param", "pairs", "S1_mean", "S1_half",
                                      "ST_mean", "ST_half", "ST_median", "ST_above")
"""Columns of ``aggregate``: means over the pairs with the half-width of their Student-t
interval, the median ST and the share of pairs with ST above ``NEGLIGIBLE``."""

TRANSFORMS: tuple[str, ...] = ("none", "log")
"""What is analysed: the gap RMSE itself, or its logarithm (which tames the few parameter
sets of very large error, e.g. collisions, that can dominate the variance)."""

NEGLIGIBLE: float = 0.05
"""Total index below which a parameter is counted as not influential (dimensionless)."""


@dataclass
class SobolIndices:
    """Sobol indices of G outputs with respect to D inputs.

    Attributes
    ----------
    names : tuple of str
        The D inputs.
    S1, S1_conf, ST, ST_conf : numpy.ndarray
        (G, D) first-order and total indices and the half-widths of their bootstrap
        intervals (dimensionless).
    n : int
        Base sample size N (dimensionless).
    n_evals : int
        Evaluations of each output, N (D + 2).
    y_mean, y_std : numpy.ndarray
        (G,) mean and standard deviation of each output over the sample.
    """

    names: tuple[str, ...]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    n: int
    n_evals: int
    y_mean: np.ndarray
    y_std: np.ndarray


def _check_n(n: int) -> int:
    n = int(n)
    if n < 2 or n & (n - 1):
        raise ValueError(f"the Sobol base sample size N must be a power of 2 (>= 2), got {n}")
    return n


def sobol_indices(f: Callable[[np.ndarray], np.ndarray], bounds: np.ndarray,
                  names: tuple[str, ...] | list[str], n: int = 1024, *,
                  integer: np.ndarray | None = None, seed: int = 0,
                  num_resamples: int = 1000, conf_level: float = 0.95,
                  block: int = 8192) -> SobolIndices:
    """First-order and total Sobol indices of a vectorised function (SALib estimators).

    Parameters
    ----------
    f : callable
        Maps inputs (M, D) to outputs (M,) or (G, M): G outputs analysed from one sample.
    bounds : numpy.ndarray
        (D, 2) lower and upper bound of each input (its units); inputs are uniform there.
    names : sequence of str
        The D input names.
    n : int
        Base sample size N, a power of 2; f is evaluated at N (D + 2) points.
    integer : numpy.ndarray of bool or None
        (D,) inputs that take integer values: sampled on [lo - 0.5, hi + 0.5] and rounded,
        every integer in [lo, hi] with the same probability.
    seed : int
        Seed of the scrambled Sobol sequence and of the bootstrap.
    num_resamples : int
        Bootstrap resamples of the N base samples (dimensionless).
    conf_level : float
        Level of the bootstrap intervals (dimensionless, in (0, 1)).
    block : int
        Points per call of ``f`` (bounds memory; the result does not depend on it).

    Returns
    -------
    SobolIndices
        Indices of every output.

    Raises
    ------
    ValueError
        If N is not a power of 2, the bounds are not finite with lower < upper, ``names``
        does not match them, ``conf_level`` is outside (0, 1), or ``f`` returns a wrong shape
        or non-finite values.
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    n = _check_n(n)
    bd = np.asarray(bounds, float)
    names = tuple(names)
    if bd.ndim != 2 or bd.shape[1] != 2 or bd.shape[0] != len(names) or not len(names):
        raise ValueError(f"bounds must have shape ({len(names)}, 2) for the inputs {names}, "
                         f"got {bd.shape}")
    if not np.all(np.isfinite(bd)) or np.any(bd[:, 1] <= bd[:, 0]):
        bad = [nm for nm, (a, b) in zip(names, bd, strict=True)
               if not (np.isfinite(a) and np.isfinite(b) and b > a)]
        raise ValueError(f"bounds must be finite with lower < upper; not so for {bad}")
    if not 0.0 < conf_level < 1.0:
        raise ValueError(f"conf_level must be in (0, 1), got {conf_level!r}")
    imask = np.zeros(len(names), bool) if integer is None else np.asarray(integer, bool)
    sbd = bd.copy()
    sbd[imask, 0] -= 0.5
    sbd[imask, 1] += 0.5
    problem = {"num_vars": len(names), "names": list(names), "bounds": sbd.tolist()}
    # SALib's analyze treats seed 0 as "no seed": shift the seeds away from 0
    Xs = sobol_sample.sample(problem, n, calc_second_order=False, seed=int(seed) + 1)
    if imask.any():
        Xs[:, imask] = np.clip(np.rint(Xs[:, imask]), bd[imask, 0], bd[imask, 1])
    M = len(Xs)
    parts = []
    for i in range(0, M, max(int(block), 1)):
        y = np.asarray(f(Xs[i:i + block]), float)
        parts.append(y.reshape(1, -1) if y.ndim == 1 else y)
    Y = np.concatenate(parts, axis=1)
    if Y.ndim != 2 or Y.shape[1] != M:
        raise ValueError(f"f must return (M,) or (G, M) outputs for M = {M} inputs, "
                         f"got shape {Y.shape}")
    if not np.all(np.isfinite(Y)):
        raise ValueError(f"f returned {int(np.sum(~np.isfinite(Y)))} non-finite value(s)")
    G, D = Y.shape[0], len(names)
    out = {k: np.full((G, D), np.nan) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    for g in range(G):
        if np.std(Y[g]) == 0:          # a constant output: no parameter has any influence
            for k in out:
                out[k][g] = 0.0
            continue
        S = sobol_analyze.analyze(problem, Y[g], calc_second_order=False,
                                  num_resamples=int(num_resamples), conf_level=conf_level,
                                  seed=int(seed) + 1)
        for k in out:
            out[k][g] = S[k]
    return SobolIndices(names=names, n=n, n_evals=M, y_mean=Y.mean(axis=1),
                        y_std=Y.std(axis=1), **out)


@dataclass(frozen=True)
class ParameterSpace:
    """Which of a model's parameters vary, over which bounds, and the values of the others.

    Attributes
    ----------
    model : str
        Model name.
    fields : tuple of str
        All calibrated parameters (``model_fields``).
    names : tuple of str
        The varied ones.
    bounds : numpy.ndarray
        (len(names), 2) their bounds (SI).
    integer : numpy.ndarray
        (len(names),) bool: categorical (gamma with ``gamma="categorical"``).
    base : numpy.ndarray
        (len(fields),) the value of every fixed parameter (NaN where varied).
    """

    model: str
    fields: tuple[str, ...]
    names: tuple[str, ...]
    bounds: np.ndarray
    integer: np.ndarray
    base: np.ndarray

    def full(self, Z: np.ndarray) -> np.ndarray:
        """Complete parameter sets from values of the varied parameters.

        Parameters
        ----------
        Z : numpy.ndarray
            (M, len(names)) values of the varied parameters.

        Returns
        -------
        numpy.ndarray
            (M, len(fields)) in the order of ``fields`` (SI).
        """
        X = np.broadcast_to(self.base, (len(Z), len(self.fields))).copy()
        X[:, [self.fields.index(f) for f in self.names]] = Z
        return X


def parameter_space(model: str, fixed: Mapping[str, float] | None = None,
                    bounds: Mapping[str, tuple[float, float]] | None = None,
                    settings: CalibrationSettings | None = None) -> ParameterSpace:
    """The sampled space: the calibration bounds, some parameters fixed or narrowed.

    Parameters
    ----------
    model : str
        Model name.
    fixed : mapping of str to float or None
        Parameters held at a value (SI) instead of varied.
    bounds : mapping of str to (float, float) or None
        Bounds replacing the calibration's for some varied parameters (SI).
    settings : CalibrationSettings or None
        Gives gamma_max and the gamma mode (None: the defaults); with ``gamma="fixed"``
        gamma is held at gamma_max unless ``fixed`` sets it.

    Returns
    -------
    ParameterSpace
        The space.

    Raises
    ------
    ValueError
        For a parameter the model does not have, one both fixed and bounded, bounds that are
        not finite with lower < upper, or nothing left to vary.
    """
    s = settings or CalibrationSettings()
    fields = model_fields(model)
    fixed, bounds = dict(fixed or {}), dict(bounds or {})
    if s.gamma == "fixed" and "gamma" in fields and "gamma" not in fixed:
        fixed["gamma"] = s.gamma_max            # the nested variant: gamma not calibrated
    for kind, d in (("fixed", fixed), ("bounded", bounds)):
        bad = [k for k in d if k not in fields]
        if bad:
            raise ValueError(f"unknown parameter(s) {bad} {kind} for {model.upper()}; its "
                             f"parameters are {', '.join(fields)}")
    both = sorted(set(fixed) & set(bounds))
    if both:
        raise ValueError(f"parameter(s) {both} both fixed and given bounds")
    bd = bounds_for(model, s.gamma_max)
    for k, (a, b) in bounds.items():
        if not (np.isfinite(a) and np.isfinite(b) and b > a):
            raise ValueError(f"bounds of {k} must be finite with lower < upper, got {a}:{b}")
        bd[fields.index(k)] = (a, b)
    names = tuple(f for f in fields if f not in fixed)
    if not names:
        raise ValueError("every parameter is fixed: nothing to vary")
    base = np.array([float(fixed[f]) if f in fixed else np.nan for f in fields])
    cat = model_id(model) == IDMTS and s.gamma == "categorical"
    integer = np.array([f == "gamma" and cat for f in names])
    return ParameterSpace(model=model, fields=fields, names=names,
                          bounds=np.array([bd[fields.index(f)] for f in names]),
                          integer=integer, base=base)


def objective_function(batch: PairBatch, space: ParameterSpace,
                       settings: CalibrationSettings | None = None,
                       transform: str = "none") -> Callable[[np.ndarray], np.ndarray]:
    """The calibration objective of every pair as a function of the varied parameters.

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    space : ParameterSpace
        Varied parameters and the values of the fixed ones.
    settings : CalibrationSettings or None
        Gives ``cal_fraction`` (None: the defaults).
    transform : str
        One of ``TRANSFORMS``.

    Returns
    -------
    callable
        (M, len(space.names)) -> (P, M): the gap RMSE (m) on each pair's calibration part,
        or its natural logarithm.

    Raises
    ------
    ValueError
        For a transform not in ``TRANSFORMS``.
    """
    if transform not in TRANSFORMS:
        raise ValueError(f"transform must be one of {TRANSFORMS}, got {transform!r}")
    s = settings or CalibrationSettings()
    obj = GapObjective(space.model, batch, 0, split_index(batch.n, s.cal_fraction))
    P = len(batch)

    def f(Z: np.ndarray) -> np.ndarray:
        X = space.full(np.asarray(Z, float))
        r = obj(np.broadcast_to(X, (P,) + X.shape))
        return np.log(np.maximum(r, 1e-12)) if transform == "log" else r

    return f


def objective_sobol(batch: PairBatch, model: str, n: int = 1024, *,
                    fixed: Mapping[str, float] | None = None,
                    bounds: Mapping[str, tuple[float, float]] | None = None,
                    settings: CalibrationSettings | None = None, transform: str = "none",
                    seed: int = 0, num_resamples: int = 1000, conf_level: float = 0.95,
                    block: int = 4096) -> pd.DataFrame:
    """Sobol indices of the calibration objective of every pair, per parameter.

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    model : str
        Model name.
    n : int
        Base sample size N, a power of 2 (N (D + 2) evaluations per pair).
    fixed, bounds : mapping or None
        See ``parameter_space``.
    settings : CalibrationSettings or None
        gamma_max, gamma mode and ``cal_fraction`` (None: the defaults).
    transform : str
        One of ``TRANSFORMS``.
    seed : int
        Seed of the sample and the bootstrap.
    num_resamples : int
        Bootstrap resamples (dimensionless).
    conf_level : float
        Level of the bootstrap intervals (dimensionless).
    block : int
        Parameter sets per compiled call (all pairs at once).

    Returns
    -------
    pandas.DataFrame
        One row per pair and varied parameter, columns ``SOBOL_COLUMNS``.
    """
    space = parameter_space(model, fixed, bounds, settings)
    f = objective_function(batch, space, settings, transform)
    res = sobol_indices(f, space.bounds, space.names, n, integer=space.integer, seed=seed,
                        num_resamples=num_resamples, conf_level=conf_level, block=block)
    rows = []
    for p, key in enumerate(batch.keys()):
        for j, name in enumerate(space.names):
            rows.append({"pair_id": key, "model": model, "param": name,
                         "S1": res.S1[p, j], "S1_conf": res.S1_conf[p, j],
                         "ST": res.ST[p, j], "ST_conf": res.ST_conf[p, j],
                         "rmse_mean": float(res.y_mean[p]) if transform == "none" else np.nan,
                         "rmse_std": float(res.y_std[p]) if transform == "none" else np.nan})
    return pd.DataFrame(rows, columns=list(SOBOL_COLUMNS))


def aggregate(indices: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Indices over the pairs: means with Student-t intervals, median ST, share influential.

    Parameters
    ----------
    indices : pandas.DataFrame
        Rows of ``objective_sobol`` (``SOBOL_COLUMNS``).
    level : float
        Level of the intervals over the pairs (dimensionless).

    Returns
    -------
    pandas.DataFrame
        One row per model and parameter, columns ``AGGREGATE_COLUMNS``.
    """
    from ...stats import t_interval

    rows = []
    for (m, prm), g in indices.groupby(["model", "param"], sort=False):
        s1, s1h = t_interval(g["S1"].to_numpy(), level)
        st, sth = t_interval(g["ST"].to_numpy(), level)
        rows.append({"model": m, "param": prm, "pairs": len(g), "S1_mean": s1, "S1_half": s1h,
                     "ST_mean": st, "ST_half": sth, "ST_median": float(g["ST"].median()),
                     "ST_above": float((g["ST"] > NEGLIGIBLE).mean())})
    return pd.DataFrame(rows, columns=list(AGGREGATE_COLUMNS))


def aggregate_markdown(agg: pd.DataFrame) -> str:
    """The aggregated indices as a markdown table.

    Parameters
    ----------
    agg : pandas.DataFrame
        Rows of ``aggregate``.

    Returns
    -------
    str
        model, parameter, pairs, mean S1 and ST with 95 % intervals over the pairs, median ST,
        share of pairs with ST above ``NEGLIGIBLE``.
    """
    lines = [f"| model | parameter | pairs | S1 mean (95 % CI) | ST mean (95 % CI) | ST median "
             f"| pairs with ST > {NEGLIGIBLE:g} |", "|---|---|---|---|---|---|---|"]
    for r in agg.itertuples():
        lines.append(f"| {r.model.upper()} | {r.param} | {r.pairs} | {r.S1_mean:.3f} "
                     f"+- {r.S1_half:.3f} | {r.ST_mean:.3f} +- {r.ST_half:.3f} | "
                     f"{r.ST_median:.3f} | {100 * r.ST_above:.0f} % |")
    return "\n".join(lines)


def save_figure(fig: object, path: str | Path) -> None:
    """Save a matplotlib figure atomically (temporary file, then ``os.replace``).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        The image file (its suffix gives the format); its folder is created if needed.
    """
    from ..report import atomic_file

    path = Path(path)
    with atomic_file(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix.lstrip(".") or None, dpi=130, bbox_inches="tight")


def plot_indices(indices: pd.DataFrame, path: str | Path, title: str = "") -> None:
    """Bar chart of the mean S1 and ST per parameter (95 % intervals), pairs as dots.

    Parameters
    ----------
    indices : pandas.DataFrame
        Rows of ``objective_sobol`` (one or more models).
    path : str or pathlib.Path
        The image file (PNG).
    title : str
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    agg = aggregate(indices)
    models = list(dict.fromkeys(agg["model"]))
    fig, axes = plt.subplots(1, len(models), figsize=(4.2 * len(models), 3.4), squeeze=False,
                             sharey=True)
    rng = np.random.default_rng(0)
    for ax, m in zip(axes[0], models, strict=True):
        a = agg[agg["model"] == m]
        x = np.arange(len(a))
        ax.bar(x - 0.18, a["S1_mean"], 0.36, yerr=a["S1_half"], label="first order S1",
               color="#4c72b0", capsize=2)
        ax.bar(x + 0.18, a["ST_mean"], 0.36, yerr=a["ST_half"], label="total ST",
               color="#dd8452", capsize=2)
        for i, prm in enumerate(a["param"]):
            st = indices[(indices["model"] == m) & (indices["param"] == prm)]["ST"]
            ax.plot(i + 0.18 + rng.uniform(-0.1, 0.1, len(st)), st, ".", color="k", ms=2,
                    alpha=0.5)
        ax.axhline(NEGLIGIBLE, color="grey", lw=0.8, ls=":")
        ax.set_xticks(x, list(a["param"]), fontsize=8)
        ax.set_title(m.upper())
        ax.set_ylim(-0.05, 1.05)
    axes[0, 0].set_ylabel("Sobol index of the gap RMSE")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    save_figure(fig, path)
    plt.close(fig)
