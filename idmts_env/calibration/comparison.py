"""Model comparison of calibrated car-following models: by-driver cross-validation, paired
bootstrap intervals, information criteria and several goodness-of-fit measures.

Protocol
--------
A car-following model is calibrated per pair, so there is no single fitted model to test on
held-out data. What a simulation with a calibrated model uses, and what the comparison must
therefore test, is a *population*: parameter sets fitted on some drivers, applied to drivers
not seen. The by-driver K-fold cross-validation (``cv_by_driver``, default K = 5) splits the
follower vehicles (``PairBatch.driver_keys``; no driver in two folds) into K folds; for each
fold, the pairs of the other K - 1 folds supply their calibrated parameter sets (each fitted
on its own pair's calibration part, ``params.csv``), their per-parameter median (gamma: the
most frequent category) is the population's typical driver, and every pair of the held-out
fold is simulated over its whole duration, from its observed initial state, with that set.
This is the paper-like test of a population on unseen drivers, with every driver held out
once instead of a single 70/30 split; the fold assignment is repeated over several seeds and
each pair's error averaged over them, so that the result does not hang on one partition.
Punzo, Zheng and Montanino (2021, Transp. Res. C 128) insist that calibration results be
judged on data not used in the fit, with the gap (spacing) as measure of performance; the
two other evaluations kept here are the calibration error itself (in sample) and the
per-pair split in time (``rmse_val``: the same driver's last 30 %, re-started from the
observed state), which holds out time but not the driver.

Intervals
---------
Differences between models are paired (the same pairs) and their uncertainty comes from the
drivers: ``paired_bootstrap`` resamples drivers with replacement (all pairs of a drawn driver
together, a cluster bootstrap), recomputes the mean and median paired difference, and reports
percentile 95 % intervals. Resampling 10 Hz samples would treat strongly autocorrelated
errors as independent and give far too narrow intervals.

Information criteria
--------------------
With Gaussian errors of variance sigma^2 profiled out (sigma^2 = RMSE^2) and the effective
sample size n_eff = n / tau_int of
``idmts_env.calibration.uncertainty.intervals.pair_effective_sample_size`` (an AR(p) model of the
residuals, corrected for what the fit absorbed), -2 ln L = n_eff (ln(2 pi RMSE^2) + 1); AIC =
-2 ln L + 2 q and BIC = -2 ln L + q ln(n_eff), with q the model's free parameters plus one for
sigma^2 (``information_criteria``). With n_eff of the order of q, AIC's asymptotics do not hold
and the small-sample AICc = AIC + 2 q (q + 1) / (n_eff - q - 1) is reported too (``aicc``;
undefined, and the pair left out of that comparison, where n_eff <= q + 1 for a model). To
compare models on a pair with one likelihood scale, the pair's n_eff is the smallest over the
models compared (the most conservative); n_eff = n (independent errors) is given beside it for
contrast.

Goodness of fit (``goodness_of_fit``), each per pair, all from the same simulation: RMSE of
the gap (m, the calibration objective); normalised RMSE of the gap, RMSE / sqrt(mean(s_obs^2))
(dimensionless); Theil's inequality coefficient of the gap,
U = RMSE / (sqrt(mean(s_sim^2)) + sqrt(mean(s_obs^2))) (dimensionless, 0 perfect, 1 worst);
RMSE of the speed (m/s), a measure the calibration did not fit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..models import DriverParams, model_id
from ..sim import follow_leader
from .data import PairBatch
from .optimise.woa import minimize
from .pipeline import bounds_for, model_fields, params_matrix, simulate_rmse, split_index
from .settings import CalibrationSettings

FOLDS: int = 5
"""Folds of the by-driver cross-validation (dimensionless)."""

FOLD_SEEDS: tuple[int, ...] = (0, 1, 2, 3, 4)
"""Seeds of the fold assignments whose held-out errors are averaged per pair."""

N_BOOT: int = 10000
"""Bootstrap resamples of the drivers (dimensionless)."""

MEASURES: tuple[str, ...] = ("rmse_gap", "nrmse_gap", "theil_u_gap", "rmse_speed")
"""Goodness-of-fit measures of ``goodness_of_fit``: gap RMSE (m), normalised gap RMSE, Theil's
U of the gap (dimensionless) and speed RMSE (m/s)."""

EVALUATIONS: tuple[str, ...] = ("cv_driver", "validation", "calibration")
"""Where the measures are taken: held-out drivers (population median set, whole pair), the
last 30 % of each pair with its own parameters, and the calibration part."""

EVALUATION_LABELS: dict[str, str] = {
    "cv_driver": "held-out drivers (5-fold CV, population median set, whole pair)",
    "validation": "time split (own parameters, last 30 % of the pair)",
    "calibration": "calibration (own parameters, first 70 %, in sample)"}
"""Readable names of ``EVALUATIONS``."""

COMPARISON_COLUMNS: tuple[str, ...] = (
    "evaluation", "measure", "model", "reference", "k", "n_pairs", "n_drivers", "mean",
    "median", "diff_mean", "diff_mean_lo", "diff_mean_hi", "diff_median", "diff_median_lo",
    "diff_median_hi", "share_lower", "share_higher")
"""Columns of ``comparison.csv``: one row per evaluation, measure and model; the ``diff_*``
columns are the paired differences model - reference with 95 % driver-bootstrap intervals,
``share_lower`` and ``share_higher`` the shares of pairs where the model's value is lower or
higher than the reference's by more than ``TIE`` (the rest are ties)."""

TIE: float = 1e-4
"""Paired differences within TIE times the median absolute reference value count as ties (a
model that reduces to the reference on a pair gives differences of rounding size)."""


@dataclass(frozen=True)
class ModelRun:
    """One model's calibrated parameters, as a row of the comparison.

    Attributes
    ----------
    label : str
        Name in the tables, e.g. ``"IDMTS (gamma 3)"``.
    model : str
        The law: ``"idm"``, ``"idm+"`` or ``"idmts"``.
    params : pandas.DataFrame
        This model's ``params.csv`` rows (v0 in m/s).
    k : int
        Free (calibrated) parameters, the error variance not counted (dimensionless).
    fixed_gamma : float or None
        IDMTS calibrated with gamma held at this value (``--gamma fixed``); None otherwise.
    """

    label: str
    model: str
    params: pd.DataFrame
    k: int
    fixed_gamma: float | None = None


def runs_from_params(params: pd.DataFrame, models: Sequence[str],
                     settings: CalibrationSettings | None = None) -> list[ModelRun]:
    """The ``ModelRun`` of each model of a ``params.csv``.

    Parameters
    ----------
    params : pandas.DataFrame
        ``params.csv`` rows.
    models : sequence of str
        Model names, the first one the reference of the differences.
    settings : CalibrationSettings or None
        The run's settings (``gamma="fixed"`` removes gamma from IDMTS's free parameters).

    Returns
    -------
    list of ModelRun
        One per model with rows in ``params``.
    """
    fixed = settings is not None and settings.gamma == "fixed"
    out = []
    for m in models:
        rows = params[params["model"] == m]
        if len(rows) == 0:
            continue
        k = len(model_fields(m)) - (1 if fixed and "gamma" in model_fields(m) else 0)
        label = m.upper() + (f" (gamma {settings.gamma_max:g})" if fixed and k == 6 else "")
        held = float(settings.gamma_max) if fixed and "gamma" in model_fields(m) else None
        out.append(ModelRun(label, m, rows.reset_index(drop=True), k, held))
    return out


def driver_folds(keys: ArrayLike, k: int = FOLDS, seed: int = 0) -> np.ndarray:
    """Assign every pair to one of ``k`` folds by its driver; no driver in two folds.

    Parameters
    ----------
    keys : array_like of str
        One driver key per pair (``PairBatch.driver_keys``).
    k : int
        Number of folds (dimensionless, >= 2).
    seed : int
        Seed of the assignment.

    Returns
    -------
    numpy.ndarray
        (P,) fold index in [0, k) per pair; the drivers, in a seeded random order, are dealt to
        the folds in turn, so fold sizes in drivers differ by at most one.

    Raises
    ------
    ValueError
        With fewer than ``k`` drivers or ``k < 2``.
    """
    keys = np.asarray(keys).astype(str)
    drivers, inv = np.unique(keys, return_inverse=True)
    if k < 2 or len(drivers) < k:
        raise ValueError(f"by-driver cross-validation needs k >= 2 and at least k drivers; "
                         f"got k = {k} and {len(drivers)} driver(s)")
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(5,)))
    fold_of_driver = np.empty(len(drivers), np.int64)
    fold_of_driver[rng.permutation(len(drivers))] = np.arange(len(drivers)) % k
    return fold_of_driver[inv]


def windows(batch: PairBatch, start: ArrayLike, stop: ArrayLike | None = None) -> PairBatch:
    """Samples ``start`` to ``stop`` of every pair, as a batch starting at sample 0.

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    start : array_like of int
        First sample per pair (or one for all).
    stop : array_like of int or None
        End sample (exclusive) per pair; None: each pair's length.

    Returns
    -------
    PairBatch
        The windows, left-aligned and padded with NaN.
    """
    P = len(batch)
    start = np.broadcast_to(np.asarray(start, np.int64), (P,))
    stop = batch.n if stop is None else np.broadcast_to(np.asarray(stop, np.int64), (P,))
    length = stop - start
    if np.any(length < 2) or np.any(stop > batch.n) or np.any(start < 0):
        raise ValueError("windows: every window needs 2 samples or more within its pair")
    N = int(length.max())
    valid = np.arange(N)[None, :] < length[:, None]
    idx = np.where(valid, start[:, None] + np.arange(N)[None, :], 0)

    def take(a: np.ndarray) -> np.ndarray:
        return np.where(valid, np.take_along_axis(a, idx, axis=1), np.nan)

    return PairBatch(pair_id=batch.pair_id, t=take(batch.t), leader_x=take(batch.leader_x),
                     leader_v=take(batch.leader_v), follower_x=take(batch.follower_x),
                     follower_v=take(batch.follower_v), gap=take(batch.gap),
                     leader_length=batch.leader_length, n=length.astype(np.int64),
                     meta=batch.meta, source=batch.source)


def goodness_of_fit(model: str, batch: PairBatch, X: ArrayLike) -> dict[str, np.ndarray]:
    """Goodness-of-fit measures of one parameter set per pair (``MEASURES``).

    Each follower is simulated behind its observed leader from its observed state at the
    batch's first sample (``idmts_env.sim.follow_leader``, the package's ballistic scheme).

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        P pairs (or windows of them, ``windows``).
    X : array_like
        (P, dim) parameter sets in the order of ``model_fields`` (SI), or (dim,) for all.

    Returns
    -------
    dict of str to numpy.ndarray
        ``rmse_gap`` (m), ``nrmse_gap`` and ``theil_u_gap`` (dimensionless), ``rmse_speed``
        (m/s), each (P,).
    """
    fields = model_fields(model)
    X = np.broadcast_to(np.asarray(X, float), (len(batch), len(fields)))
    p = DriverParams(**{f: np.ascontiguousarray(X[:, i]) for i, f in enumerate(fields)})
    tr = follow_leader(model, p, batch.t, batch.leader_x, batch.leader_v, batch.leader_length,
                       batch.follower_x[:, 0], batch.follower_v[:, 0], n_steps=batch.n)
    N = batch.t.shape[1]
    valid = np.arange(N)[None, :] < batch.n[:, None]

    def rms(a: np.ndarray) -> np.ndarray:
        return np.sqrt(np.sum(np.where(valid, a, 0.0) ** 2, axis=1) / batch.n)

    g_sim, g_obs = tr.gap[:, :N], batch.gap
    rmse = rms(g_sim - g_obs)
    return {"rmse_gap": rmse, "nrmse_gap": rmse / rms(g_obs),
            "theil_u_gap": rmse / (rms(g_sim) + rms(g_obs)),
            "rmse_speed": rms(tr.v[:, :N] - batch.follower_v)}


def median_set(X: np.ndarray, fields: Sequence[str]) -> np.ndarray:
    """The population's typical driver: per-parameter median, gamma's most frequent category.

    Parameters
    ----------
    X : numpy.ndarray
        (n, dim) calibrated parameter sets (SI).
    fields : sequence of str
        Their field names.

    Returns
    -------
    numpy.ndarray
        (dim,) the median of each column; for an integer-valued gamma its mode (ties: the
        smallest).
    """
    med = np.median(X, axis=0)
    if "gamma" in fields:
        g = list(fields).index("gamma")
        col = X[:, g]
        if np.allclose(col, np.rint(col)):
            vals, counts = np.unique(np.rint(col), return_counts=True)
            med[g] = vals[np.argmax(counts)]
    return med


def _aligned(batch: PairBatch, run: ModelRun) -> np.ndarray:
    """(P, dim) parameters of ``run`` in the batch's pair order; KeyError for a missing pair."""
    rows = run.params.set_index("pair_id")
    missing = [p for p in batch.keys() if p not in rows.index]
    if missing:
        raise KeyError(f"{run.label}: no calibrated parameters for pair(s) {missing[:10]}")
    return params_matrix(rows.loc[batch.keys()].reset_index(), run.model)


CV_RULES: tuple[str, ...] = ("median", "best_set", "population", "pooled")
"""How the training drivers' calibrations become one simulated driver for a held-out pair:
``median`` the coordinate-wise median set (``median_set``; gamma its mode); ``best_set`` the
training driver's set with the lowest mean gap RMSE over all training pairs; ``population`` the
empirical population itself, the held-out error being the mean over its members (what
``population_<model>.yaml`` simulates on average); ``pooled`` one set calibrated on the pooled
training pairs (mean gap RMSE over them, the pairs' optimiser and budget)."""

POOLED_SEEDS: int = 1
"""Fold assignments (the first of the seeds) on which the ``pooled`` rule calibrates: each of
its fits costs a whole calibration's budget over all training pairs."""

CV_RULE_LABELS: dict[str, str] = {
    "median": "median set", "best_set": "best training set",
    "population": "empirical population (mean over members)",
    "pooled": "pooled calibration"}
"""Readable names of ``CV_RULES``."""


def pooled_fit(model: str, batch: PairBatch, settings: CalibrationSettings | None = None,
               seed: int = 0) -> np.ndarray:
    """One parameter set calibrated on all pairs of a batch together.

    Minimises the mean over the pairs of the gap RMSE, each pair simulated over its whole
    length from its observed initial state, with the optimiser and budget of a pair's
    calibration (``settings``: method, population, iterations, polish).

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        The pooled pairs.
    settings : CalibrationSettings or None
        Optimiser, budget, bounds and gamma mode.
    seed : int
        Seed of the optimiser.

    Returns
    -------
    numpy.ndarray
        (dim,) the set, ``model_fields`` order (SI).
    """
    s = settings or CalibrationSettings()
    fields = model_fields(model)
    bounds = bounds_for(model, s.gamma_max)
    if s.gamma == "fixed" and "gamma" in fields:
        bounds[fields.index("gamma")] = s.gamma_max
    integer = np.array([f == "gamma" and s.gamma != "continuous" for f in fields])

    def objective(X: np.ndarray) -> np.ndarray:
        rmse, _ = simulate_rmse(model, batch, X)
        return rmse.mean(axis=0)

    pattern = s.polish_method == "pattern"
    res = minimize(objective, bounds, method=s.method, n_pop=s.pop, n_iter=s.iters,
                   seed=np.random.SeedSequence(entropy=int(seed), spawn_key=(11,)),
                   integer=integer, polish_method=s.polish_method,
                   polish_maxfev=s.polish_maxfev, polish_starts=s.polish_starts,
                   polish_kicks=s.polish_kicks if pattern else 0, kick_size=s.kick_size,
                   polish_finish=s.polish_finish if pattern else 0, greedy=s.greedy,
                   islands=s.islands)
    return np.asarray(res.x, float)


def cv_rules(batch: PairBatch, run: ModelRun, k: int = FOLDS,
             seeds: Sequence[int] = FOLD_SEEDS, settings: CalibrationSettings | None = None,
             rules: Sequence[str] = CV_RULES) -> dict[str, np.ndarray]:
    """Held-out gap RMSE (m) of every pair under each of ``CV_RULES``, by-driver K-fold.

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    run : ModelRun
        The model and its calibrated parameters for every pair of ``batch``.
    k : int
        Folds (dimensionless).
    seeds : sequence of int
        Fold-assignment seeds; each pair's errors are averaged over them.
    settings : CalibrationSettings or None
        The optimiser and budget of the ``pooled`` rule.
    rules : sequence of str
        Which of ``CV_RULES``.

    Returns
    -------
    dict of str to numpy.ndarray
        Per rule, (P,) held-out gap RMSE averaged over the seeds (m; ``pooled``: over the
        first ``POOLED_SEEDS`` of them).
    """
    unknown = sorted(set(rules) - set(CV_RULES))
    if unknown:
        raise ValueError(f"unknown rule(s) {unknown}; expected some of {list(CV_RULES)}")
    X = _aligned(batch, run)
    fields = model_fields(run.model)
    keys = batch.driver_keys()
    s = settings or CalibrationSettings()
    if run.fixed_gamma is not None:          # the pooled set keeps the run's fixed gamma
        s = dataclasses.replace(s, gamma="fixed", gamma_max=run.fixed_gamma)
    acc = {r: np.zeros((min(len(seeds), POOLED_SEEDS) if r == "pooled" else len(seeds),
                        len(batch))) for r in rules}
    for i, sd in enumerate(seeds):
        fold = driver_folds(keys, k, sd)
        for f in range(k):
            test = fold == f
            train = batch.subset(np.flatnonzero(~test))
            held = batch.subset(np.flatnonzero(test))
            Xt = X[~test]
            for r in rules:
                if r == "pooled" and i >= POOLED_SEEDS:
                    continue
                if r == "median":
                    rm, _ = simulate_rmse(run.model, held, median_set(Xt, fields)[None, :])
                    acc[r][i, test] = rm[:, 0]
                elif r == "best_set":
                    on_train, _ = simulate_rmse(run.model, train, Xt)
                    best = Xt[np.argmin(on_train.mean(axis=0))]
                    acc[r][i, test] = simulate_rmse(run.model, held, best[None, :])[0][:, 0]
                elif r == "population":
                    acc[r][i, test] = simulate_rmse(run.model, held, Xt)[0].mean(axis=1)
                else:
                    x = pooled_fit(run.model, train, s,
                                   seed=1000 * int(sd) + 10 * f + model_id(run.model))
                    acc[r][i, test] = simulate_rmse(run.model, held, x[None, :])[0][:, 0]
    return {r: v.mean(axis=0) for r, v in acc.items()}


def cv_by_driver(batch: PairBatch, run: ModelRun, k: int = FOLDS,
                 seeds: Sequence[int] = FOLD_SEEDS) -> dict[str, np.ndarray]:
    """By-driver K-fold cross-validation of a calibrated population (see the module notes).

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    run : ModelRun
        The model and its calibrated parameters for every pair of ``batch``.
    k : int
        Folds (dimensionless).
    seeds : sequence of int
        Fold-assignment seeds; each pair's measures are averaged over them.

    Returns
    -------
    dict of str to numpy.ndarray
        Per measure (``MEASURES``), (P,) held-out values averaged over the seeds, and
        ``by_seed``: (len(seeds), P) gap RMSE (m) per seed.
    """
    X = _aligned(batch, run)
    fields = model_fields(run.model)
    keys = batch.driver_keys()
    acc = {m: np.zeros((len(seeds), len(batch))) for m in MEASURES}
    for i, s in enumerate(seeds):
        fold = driver_folds(keys, k, s)
        for f in range(k):
            test = fold == f
            med = median_set(X[~test], fields)
            gof = goodness_of_fit(run.model, batch.subset(test), med)
            for m in MEASURES:
                acc[m][i, test] = gof[m]
    out = {m: v.mean(axis=0) for m, v in acc.items()}
    out["by_seed"] = acc["rmse_gap"]
    return out


def information_criteria(rmse: ArrayLike, n_eff: ArrayLike, k: ArrayLike
                         ) -> tuple[np.ndarray, np.ndarray]:
    """AIC and BIC of Gaussian gap errors with an effective sample size.

    Parameters
    ----------
    rmse : array_like
        Gap RMSE (m), the maximum-likelihood error standard deviation.
    n_eff : array_like
        Effective sample size (dimensionless, >= 1).
    k : array_like of int
        Free model parameters; the error variance is added as one more.

    Returns
    -------
    aic, bic : numpy.ndarray
        n_eff (ln(2 pi rmse^2) + 1) + 2 (k + 1) and the same with (k + 1) ln(n_eff)
        (dimensionless; lower is better).
    """
    rmse, n_eff = np.asarray(rmse, float), np.asarray(n_eff, float)
    q = np.asarray(k, float) + 1.0
    m2ll = n_eff * (np.log(2 * np.pi * rmse**2) + 1.0)
    return m2ll + 2 * q, m2ll + q * np.log(n_eff)


def aicc(aic: ArrayLike, n_eff: ArrayLike, k: ArrayLike) -> np.ndarray:
    """Small-sample AIC: AIC + 2 q (q + 1) / (n_eff - q - 1) with q = k + 1.

    Parameters
    ----------
    aic : array_like
        AIC from ``information_criteria`` (dimensionless).
    n_eff : array_like
        Effective sample size (dimensionless).
    k : array_like of int
        Free model parameters; the error variance is added as one more.

    Returns
    -------
    numpy.ndarray
        AICc (dimensionless); NaN where n_eff <= q + 1 (the correction is undefined: fewer
        independent errors than parameters).
    """
    n_eff = np.asarray(n_eff, float)
    q = np.asarray(k, float) + 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = 2.0 * q * (q + 1.0) / (n_eff - q - 1.0)
    return np.where(n_eff > q + 1.0, np.asarray(aic, float) + corr, np.nan)


def paired_bootstrap(diff: ArrayLike, clusters: ArrayLike, n_boot: int = N_BOOT, seed: int = 0,
                     level: float = 0.95) -> dict[str, float]:
    """Mean and median of paired differences with cluster-bootstrap percentile intervals.

    Parameters
    ----------
    diff : array_like
        (P,) paired differences per pair (e.g. IDMTS - IDM+ RMSE, m).
    clusters : array_like
        (P,) the driver of each pair; drivers are resampled with replacement, all their pairs
        together.
    n_boot : int
        Bootstrap resamples (dimensionless).
    seed : int
        Seed of the resampling.
    level : float
        Coverage of the intervals (dimensionless).

    Returns
    -------
    dict of str to float
        ``mean``, ``mean_lo``, ``mean_hi``, ``median``, ``median_lo``, ``median_hi``.

    Raises
    ------
    ValueError
        For no differences, non-finite ones or lengths that differ.
    """
    d = np.asarray(diff, float)
    c = np.asarray(clusters).astype(str)
    if d.ndim != 1 or len(d) == 0 or len(c) != len(d):
        raise ValueError(f"paired_bootstrap: need one cluster per difference, got {d.shape} "
                         f"differences and {c.shape} clusters")
    if not np.all(np.isfinite(d)):
        raise ValueError("paired_bootstrap: differences must be finite")
    uc, inv = np.unique(c, return_inverse=True)
    C = len(uc)
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(95,)))
    draws = rng.integers(0, C, size=(n_boot, C))
    W = np.zeros((n_boot, C))
    np.add.at(W, (np.repeat(np.arange(n_boot), C), draws.ravel()), 1.0)   # times drawn
    w = W[:, inv]                                                        # (n_boot, P)
    means = (w @ d) / w.sum(axis=1)
    order = np.argsort(d)
    cw = np.cumsum(w[:, order], axis=1)
    half = cw[:, -1:] / 2
    lo_i = np.argmax(cw >= half, axis=1)            # weighted median (mean of the two middles)
    hi_i = np.argmax(cw > half, axis=1)
    ds = d[order]
    meds = 0.5 * (ds[lo_i] + ds[hi_i])
    a = (1 - level) / 2
    return {"mean": float(d.mean()), "mean_lo": float(np.quantile(means, a)),
            "mean_hi": float(np.quantile(means, 1 - a)), "median": float(np.median(d)),
            "median_lo": float(np.quantile(meds, a)),
            "median_hi": float(np.quantile(meds, 1 - a))}


def per_pair_measures(batch: PairBatch, runs: Sequence[ModelRun],
                      settings: CalibrationSettings | None = None, k: int = FOLDS,
                      seeds: Sequence[int] = FOLD_SEEDS) -> pd.DataFrame:
    """Every evaluation and measure per pair and model, and AIC/BIC on the calibration part.

    Parameters
    ----------
    batch : PairBatch
        The calibrated pairs.
    runs : sequence of ModelRun
        The models compared (each with parameters for every pair).
    settings : CalibrationSettings or None
        The run's settings (``cal_fraction``); None: the defaults.
    k : int
        Folds of the by-driver cross-validation.
    seeds : sequence of int
        Fold-assignment seeds.

    Returns
    -------
    pandas.DataFrame
        Long table: ``pair_id``, ``driver``, ``model`` (label), ``evaluation``, ``measure``,
        ``value``; evaluation ``calibration`` adds the measures ``aic``, ``aicc`` (NaN where
        undefined), ``bic`` (common n_eff per pair), ``aic_iid``, ``bic_iid`` (n_eff = n) and
        ``n_eff``; evaluations ``cv_best_set``, ``cv_population`` and ``cv_pooled`` hold the
        held-out gap RMSE under the other ``CV_RULES`` (``cv_driver`` is ``median``).
    """
    from .uncertainty.intervals import pair_effective_sample_size

    s = settings or CalibrationSettings()
    kcal = split_index(batch.n, s.cal_fraction)
    cal_w, val_w = windows(batch, 0, kcal), windows(batch, kcal)
    keys, drivers = batch.keys(), batch.driver_keys()
    frames, neff, rmse_cal = [], {}, {}

    def add(label: str, evaluation: str, measure: str, values: np.ndarray) -> None:
        frames.append(pd.DataFrame({"pair_id": keys, "driver": drivers, "model": label,
                                    "evaluation": evaluation, "measure": measure,
                                    "value": np.asarray(values, float)}))

    for run in runs:
        X = _aligned(batch, run)
        cv = cv_by_driver(batch, run, k, seeds)
        by_rule = cv_rules(batch, run, k, seeds, s, rules=[r for r in CV_RULES if r != "median"])
        for r, v in by_rule.items():
            add(run.label, f"cv_{r}", "rmse_gap", v)
        for ev, gof in (("cv_driver", cv), ("validation", goodness_of_fit(run.model, val_w, X)),
                        ("calibration", goodness_of_fit(run.model, cal_w, X))):
            for m in MEASURES:
                add(run.label, ev, m, gof[m])
        rmse_cal[run.label] = goodness_of_fit(run.model, cal_w, X)["rmse_gap"]
        _, neff[run.label] = pair_effective_sample_size(run.model, batch, X, kcal, s.gamma_max)
    n_common = np.min(np.stack(list(neff.values())), axis=0)
    for run in runs:
        aic, bic = information_criteria(rmse_cal[run.label], n_common, run.k)
        aic_i, bic_i = information_criteria(rmse_cal[run.label], kcal, run.k)
        for m, v in (("aic", aic), ("aicc", aicc(aic, n_common, run.k)), ("bic", bic),
                     ("aic_iid", aic_i), ("bic_iid", bic_i), ("n_eff", neff[run.label])):
            add(run.label, "calibration", m, v)
    return pd.concat(frames, ignore_index=True)


def compare(per_pair: pd.DataFrame, runs: Sequence[ModelRun], n_boot: int = N_BOOT,
            seed: int = 0) -> pd.DataFrame:
    """Summaries and paired differences against the first model (``COMPARISON_COLUMNS``).

    Parameters
    ----------
    per_pair : pandas.DataFrame
        ``per_pair_measures`` output.
    runs : sequence of ModelRun
        The models; the first is the reference.
    n_boot : int
        Bootstrap resamples of the drivers.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    pandas.DataFrame
        One row per evaluation, measure and model (``COMPARISON_COLUMNS``); the reference's
        own row has no differences.
    """
    ref = runs[0].label
    ks = {r.label: r.k for r in runs}
    rows = []
    for (ev, meas), g in per_pair.groupby(["evaluation", "measure"], sort=False):
        if meas == "n_eff":
            continue
        wide = g.pivot_table(index=["pair_id", "driver"], columns="model", values="value",
                             sort=False, dropna=False).dropna()  # AICc: where defined for all
        if wide.empty:
            continue
        drivers = wide.index.get_level_values("driver").to_numpy()
        for r in runs:
            x = wide[r.label].to_numpy()
            row = {"evaluation": ev, "measure": meas, "model": r.label, "reference": ref,
                   "k": ks[r.label], "n_pairs": len(x), "n_drivers": len(set(drivers)),
                   "mean": float(np.mean(x)), "median": float(np.median(x))}
            if r.label != ref:
                d = x - wide[ref].to_numpy()
                tie = TIE * float(np.median(np.abs(wide[ref].to_numpy())))
                b = paired_bootstrap(d, drivers, n_boot, seed)
                row.update({"diff_mean": b["mean"], "diff_mean_lo": b["mean_lo"],
                            "diff_mean_hi": b["mean_hi"], "diff_median": b["median"],
                            "diff_median_lo": b["median_lo"], "diff_median_hi": b["median_hi"],
                            "share_lower": float(np.mean(d < -tie)),
                            "share_higher": float(np.mean(d > tie))})
            rows.append(row)
    return pd.DataFrame(rows, columns=list(COMPARISON_COLUMNS))


MEASURE_LABELS: dict[str, str] = {
    "rmse_gap": "gap RMSE (m)", "nrmse_gap": "normalised gap RMSE", "theil_u_gap":
    "Theil's U (gap)", "rmse_speed": "speed RMSE (m/s)", "aic": "AIC (n_eff)",
    "aicc": "AICc (n_eff)", "bic": "BIC (n_eff)", "aic_iid": "AIC (n_eff = n)",
    "bic_iid": "BIC (n_eff = n)"}
"""Readable names of the measures."""


def _fmt(x: float, meas: str, sign: bool = False) -> str:
    """A value with the precision its measure needs (``sign``: always with + or -)."""
    digits = 4 if meas in ("nrmse_gap", "theil_u_gap") else 1 if meas.startswith(
        ("aic", "bic")) else 3
    return f"{x:{'+' if sign else ''}.{digits}f}"


def _verdict(row: pd.Series) -> str:
    """'lower', 'higher' or 'no difference' from a difference's 95 % interval."""
    if row["diff_mean_hi"] < 0:
        return "lower"
    if row["diff_mean_lo"] > 0:
        return "higher"
    return "no difference"


def comparison_markdown(table: pd.DataFrame, per_pair: pd.DataFrame | None = None) -> str:
    """The comparison as markdown: headline CV table, all measures, ranking, AIC/BIC.

    Parameters
    ----------
    table : pandas.DataFrame
        ``compare`` output.
    per_pair : pandas.DataFrame or None
        ``per_pair_measures`` output, for the AIC/BIC win counts and n_eff.

    Returns
    -------
    str
        Markdown sections (level 3 headings).
    """
    models = list(dict.fromkeys(table["model"]))
    ref = models[0]
    lines = []
    t = table[table["measure"] == "rmse_gap"]
    lines += ["### Gap RMSE: held-out drivers, time split, calibration", "",
              f"Mean and median per pair (m); paired difference against {ref}, mean (median) "
              "with 95 % driver-bootstrap intervals; shares of pairs where the model is lower "
              f"/ higher (the rest within {TIE:g} of the median reference value: ties).",
              "", "| evaluation | model | k | mean | median | difference, mean [95 %] | "
              "difference, median [95 %] | lower / higher on |",
              "|---|---|---|---|---|---|---|---|"]
    for ev in EVALUATIONS:
        for _, r in t[t["evaluation"] == ev].iterrows():
            diff = med = share = ""
            if r["model"] != ref:
                diff = (f"{r['diff_mean']:+.3f} [{r['diff_mean_lo']:+.3f}, "
                        f"{r['diff_mean_hi']:+.3f}]")
                med = (f"{r['diff_median']:+.3f} [{r['diff_median_lo']:+.3f}, "
                       f"{r['diff_median_hi']:+.3f}]")
                share = f"{r['share_lower']:.0%} / {r['share_higher']:.0%}"
            lines.append(f"| {EVALUATION_LABELS[ev]} | {r['model']} | {r['k']} | "
                         f"{r['mean']:.3f} | {r['median']:.3f} | {diff} | {med} | {share} |")
    rule_ev = {"median": "cv_driver", **{r: f"cv_{r}" for r in CV_RULES if r != "median"}}
    rr = t[t["evaluation"].isin(rule_ev.values())]
    if rr["evaluation"].nunique() > 1:
        lines += ["", "### Held-out drivers: does the verdict depend on the population rule?",
                  "", "Held-out gap RMSE (m) of each pair with the training drivers turned into "
                  "one simulated driver by each rule (`CV_RULES`), the same folds; paired "
                  f"difference against {ref}, mean [95 % driver bootstrap].", "",
                  "| rule | " + " | ".join(models) + " | "
                  + " | ".join(f"{m} - {ref}" for m in models[1:]) + " |",
                  "|---|" + "---|" * (2 * len(models) - 1)]
        verdicts: dict[str, set[str]] = {m: set() for m in models[1:]}
        for rule, ev in rule_ev.items():
            g = rr[rr["evaluation"] == ev]
            if len(g) == 0:
                continue
            cells = [f"{g[g['model'] == m].iloc[0]['mean']:.3f}" for m in models]
            for m in models[1:]:
                r = g[g["model"] == m].iloc[0]
                verdicts[m].add(_verdict(r))
                cells.append(f"{r['diff_mean']:+.3f} [{r['diff_mean_lo']:+.3f}, "
                             f"{r['diff_mean_hi']:+.3f}]")
            lines.append(f"| {CV_RULE_LABELS[rule]} | " + " | ".join(cells) + " |")
        for m, v in verdicts.items():
            if v == {"higher"}:
                say = f"{m} is worse than {ref} on held-out drivers under every rule."
            elif v == {"lower"}:
                say = f"{m} is better than {ref} on held-out drivers under every rule."
            elif "lower" not in v:
                say = (f"{m} is not better than {ref} on held-out drivers under any rule; "
                       "whether it is worse depends on the rule.")
            elif "higher" not in v:
                say = (f"{m} is not worse than {ref} on held-out drivers under any rule; "
                       "whether it is better depends on the rule.")
            else:
                say = f"{m} against {ref}: the sign of the difference depends on the rule."
            lines += ["", say]
    lines += ["", "### Other goodness-of-fit measures", "",
              "Mean per pair; in brackets the paired difference against "
              f"{ref} with its 95 % driver-bootstrap interval.", "",
              "| evaluation | measure | " + " | ".join(models) + " |",
              "|---|---|" + "---|" * len(models)]
    for ev in EVALUATIONS:
        for meas in MEASURES:
            g = table[(table["evaluation"] == ev) & (table["measure"] == meas)]
            cells = []
            for m in models:
                r = g[g["model"] == m].iloc[0]
                c = _fmt(r["mean"], meas)
                if m != ref:
                    c += (f" ({_fmt(r['diff_mean'], meas, True)} "
                          f"[{_fmt(r['diff_mean_lo'], meas, True)}, "
                          f"{_fmt(r['diff_mean_hi'], meas, True)}])")
                cells.append(c)
            lines.append(f"| {ev} | {MEASURE_LABELS[meas]} | " + " | ".join(cells) + " |")
    lines += ["", "### Does the ranking survive?", "",
              "Ranking by the mean of each measure (lower is better) and, for each model against "
              f"{ref}, whether the 95 % interval of the mean paired difference lies below zero "
              "(lower), above (higher) or contains it (no difference).", "",
              "| evaluation | measure | ranking (best first) | "
              + " | ".join(f"{m} vs {ref}" for m in models[1:]) + " |",
              "|---|---|---|" + "---|" * (len(models) - 1)]
    for ev in EVALUATIONS:
        meas_list = list(MEASURES) + (["aic", "bic", "aic_iid", "bic_iid"]
                                      if ev == "calibration" else [])
        for meas in meas_list:
            g = table[(table["evaluation"] == ev) & (table["measure"] == meas)]
            if len(g) == 0:
                continue
            rank = " < ".join(g.sort_values("mean")["model"])
            verdicts = [_verdict(g[g["model"] == m].iloc[0]) for m in models[1:]]
            lines.append(f"| {ev} | {MEASURE_LABELS[meas]} | {rank} | " + " | ".join(verdicts)
                         + " |")
    ic = table[(table["evaluation"] == "calibration")
               & table["measure"].isin(["aic", "aicc", "bic", "aic_iid", "bic_iid"])]
    if len(ic):
        lines += ["", "### Information criteria (calibration part)", "",
                  "Sum over pairs and mean paired difference against "
                  f"{ref} [95 %]; shares of pairs where the model has the lower / higher "
                  "criterion.", "",
                  "| criterion | model | k + 1 | sum | difference, mean [95 %] | "
                  "lower / higher on |",
                  "|---|---|---|---|---|---|"]
        for meas in ("aic", "aicc", "bic", "aic_iid", "bic_iid"):
            for _, r in ic[ic["measure"] == meas].iterrows():
                diff = share = ""
                if r["model"] != ref:
                    diff = (f"{r['diff_mean']:+.2f} [{r['diff_mean_lo']:+.2f}, "
                            f"{r['diff_mean_hi']:+.2f}]")
                    share = f"{r['share_lower']:.0%} / {r['share_higher']:.0%}"
                lines.append(f"| {MEASURE_LABELS[meas]} | {r['model']} | {r['k'] + 1} | "
                             f"{r['mean'] * r['n_pairs']:.1f} | {diff} | {share} |")
        if per_pair is not None:
            from .uncertainty.intervals import LOW_N_EFF

            ne = per_pair[per_pair["measure"] == "n_eff"]
            parts = [f"{m} median {g['value'].median():.1f} (IQR {g['value'].quantile(0.25):.1f}"
                     f"-{g['value'].quantile(0.75):.1f}), below {LOW_N_EFF:g} on "
                     f"{(g['value'] < LOW_N_EFF).mean():.0%} of the pairs"
                     for m, g in ne.groupby("model", sort=False)]
            n_aicc = ic[ic["measure"] == "aicc"]["n_pairs"]
            lines += ["", "Effective sample size n / tau_int (an AR(p) model of the residuals, "
                      "corrected for what the fit absorbed) of the calibration residuals: "
                      + "; ".join(parts)
                      + ". The criteria use the smallest per pair; AICc is defined on "
                      + (f"{int(n_aicc.iloc[0])}" if len(n_aicc) else "none")
                      + " of the pairs (n_eff above the parameters plus 2 for every model)."]
    return "\n".join(lines)


def comparison_section(batch: PairBatch, runs: Sequence[ModelRun],
                       settings: CalibrationSettings | None = None, n_boot: int = N_BOOT,
                       k: int = FOLDS, seeds: Sequence[int] = FOLD_SEEDS
                       ) -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """Everything of a comparison: per-pair values, the summary table and its markdown.

    Parameters
    ----------
    batch : PairBatch
        The calibrated pairs.
    runs : sequence of ModelRun
        The models, the first the reference.
    settings : CalibrationSettings or None
        The run's settings (``cal_fraction``).
    n_boot : int
        Bootstrap resamples of the drivers.
    k : int
        Folds.
    seeds : sequence of int
        Fold-assignment seeds.

    Returns
    -------
    per_pair, table : pandas.DataFrame
        ``per_pair_measures`` and ``compare`` outputs (``table`` is ``comparison.csv``).
    markdown : str
        ``comparison_markdown``, with a paragraph on the protocol first.

    Raises
    ------
    ValueError
        With fewer than two models.
    """
    if len(runs) < 2:
        raise ValueError("a comparison needs at least two models")
    per_pair = per_pair_measures(batch, runs, settings, k, seeds)
    table = compare(per_pair, runs, n_boot)
    intro = (f"By-driver {k}-fold cross-validation: the follower vehicles are split into {k} "
             "folds (no driver in two); each held-out pair is simulated over its whole "
             "duration with the median calibrated parameter set of the other folds' drivers "
             f"(gamma: its most frequent category); each pair's error is averaged over {len(seeds)}"
             " seeded fold assignments. Three more population rules on the same folds: the "
             "best training set, the empirical population (mean over its members) and one set "
             "calibrated on the pooled training pairs with the pairs' optimiser and budget "
             f"(on the first {POOLED_SEEDS} fold assignment(s) only: each fit costs a whole "
             "calibration). "
             "Intervals: 95 % percentile intervals of the mean "
             f"(median) paired difference, {n_boot} bootstrap resamples of the drivers. "
             "AIC/AICc/BIC: Gaussian errors with the effective sample size n / tau_int, "
             "k calibrated parameters plus the error variance.")
    return per_pair, table, intro + "\n\n" + comparison_markdown(table, per_pair)
