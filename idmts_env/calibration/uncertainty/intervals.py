"""Profile-likelihood intervals of calibrated parameters, per pair and model.

Error model
-----------
The gap error of the calibrated model on a pair's calibration part, e_k = s_sim,k - s_obs,k
(m), is taken as Gaussian and stationary with an unknown autocorrelation. Gap errors of a
simulated 10 Hz trajectory are smooth (the gap integrates a speed error), so their lag-1
autocorrelation r1 is near 1 whatever their correlation time, and neither independence
(n_eff = n) nor an AR(1) fitted at lag 1 (n (1 - r1) / (1 + r1), about 0.5 on NGSIM) describes
them. The correlation is carried instead by an *effective sample size* from the integrated
autocorrelation time of the errors,

    n_eff = n / tau_int,   tau_int = S(0) / gamma_0 = 1 + 2 sum_k rho_k,

estimated in two steps (``pair_effective_sample_size``):

1. an autoregressive model AR(p) of the residuals at the optimum, fitted by Yule-Walker with
   the order chosen by AIC (p <= ``AR_MAX_ORDER``), whose tau_int is exact (``ar_fit``,
   ``ar_autocorrelation_time``);
2. a correction for what the fit absorbed. The residuals are the errors less their
   projection on the parameters' sensitivities (the derivatives of the simulated gap,
   ``sensitivities``), which are slow, so the fit removes the errors' slowest components and
   any estimate from the residuals alone falls short of the errors' tau_int. Errors are
   simulated from the fitted AR model, projected on the same sensitivities and estimated the
   same way, and tau_int is scaled by the model's value over the median estimate (a
   parametric bootstrap bias correction; ``CORRECTION_DRAWS`` series per pair).

On synthetic pairs with AR(1) errors (lag-1 correlation 0.9, true n_eff about 24) Geyer's
(1992) initial monotone sum over the residuals' autocorrelations
(``integrated_autocorrelation_time``) gave a median n_eff of 41 and the uncorrected AR model
30; the corrected one gives 25.5, and the identified 90 % intervals of the recovery study
(``idmts recovery``) cover the truth in 84-94 % of the cases under AR(1), white, smooth and
real-residual errors (64-93 % before). The guide on uncertainty has the evidence.
n_eff is kept within [1, n] and a pair whose n_eff is below ``LOW_N_EFF`` is flagged
(``low_n_eff``): its intervals rest on very few independent errors. With the error variance
profiled out, the log-likelihood of the parameters theta is
l(theta) = -(n_eff / 2) ln SSE(theta) + const, so the profile deviance of parameter j is

    D_j(x) = 2 (l_max - l_j(x)) = n_eff ln(SSE_j(x) / SSE_min),

where SSE_j(x) is the smallest sum of squared gap errors (m2) with parameter j fixed at x and
the others re-optimised within their bounds, and SSE_min the smallest SSE found (the estimate
or any profile point, whichever is lower). Wilks' chi-square(1) calibration of D_j needs
n_eff far above the k calibrated parameters, which NGSIM pairs do not have; the interval is
therefore the small-sample (profile-t) one of nonlinear least squares,
{x : (n_eff - k) (SSE_j(x) / SSE_min - 1) <= F_0.9(1, n_eff - k)} (Bates & Watts 1988),
within the bounds of the calibration (paper Table 2); with n_eff <= k it is the whole range.
``deviance`` puts the statistic on the chi-square scale, so that 2.706 bounds the interval.
How well this covers known truths under smooth and AR(1) errors is measured by
``idmts recovery`` (see the uncertainty guide).

Computation
-----------
Each continuous parameter is fixed on ``points`` values spread evenly across its bounds plus
``NEAR`` values each side of the estimate; at each, the other parameters are re-optimised by
the package's bounded lockstep pattern search followed by its lockstep projected BFGS
(``idmts_env.calibration.optimise.polish.pattern_polish``), warm-started from the optimum, for all
pairs, parameters and points of a chunk at once (one compiled ``batch_gap_sse`` call per
iteration and size class of pairs). A categorical gamma ({1, ..., gamma_max}) is profiled over
its categories, from three starts each (the estimate's delta, delta 0 and halfway). Profile
points above the threshold are re-polished from up to ``MODES`` other accepted optima of the
pair (the optimum of every other gamma category and the calibration's other local optima,
``modes``), every point once more from its inner neighbour's solution (continuation), and
``REFINE`` points are added in each grid cell where a profile leaves the accepted set. Every
fit evaluated on the way bounds all the profiles from above, so the interval of each
parameter also spans the coordinates of every accepted fit (the profiles' envelope: a
valley found by one parameter's profile widens the others'). On synthetic pairs with white
noise, half of the intervals that missed a truth did so because the local searches from the
estimate never reached the truth's valley; the other optima and the envelope halve those
misses (see the uncertainty guide). The ends are interpolated linearly in sqrt(D). Where a
profile finds a fit better than the estimate by more than ``RECENTER`` in deviance, the pair
is profiled again around that point.

Output columns (``INTERVAL_COLUMNS``): ``lo`` and ``hi`` are the ends of the hull of the
accepted set (NaN where the profile never came near the best fit found; for gamma: the
smallest and largest accepted category, all listed in ``categories`` as e.g. ``2;3``);
``identified`` is true only when the profile rises above the threshold on both sides of the
estimate inside the bounds (for gamma: the accepted categories reach neither bound
category); ``at_bound`` when the estimate lies within 0.1 % of a bound's width of it; ``r1``
and ``n_eff`` the pair's lag-1 residual autocorrelation and effective sample size;
``low_n_eff`` when n_eff < ``LOW_N_EFF``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd

from ...models import IDMTS, model_id
from ...sim import follow_leader
from ..data import PairBatch
from ..optimise.polish import pattern_polish
from ..optimise.problem import OptimizeResult, child_seeds
from ..pipeline import (
    GapObjective,
    bounds_for,
    model_fields,
    pair_seeds,
    split_index,
)
from ..settings import CalibrationSettings

THRESHOLD: float = 2.705543454095404
"""The chi-square(1) 90 % quantile: the profile deviance (``deviance``) that bounds a 90 %
interval."""

LEVEL: float = 0.90
"""Nominal level of the intervals."""

INTERVAL_COLUMNS: tuple[str, ...] = ("pair_id", "model", "param", "estimate", "lo", "hi",
                                     "identified", "at_bound", "categories", "r1", "n_eff",
                                     "low_n_eff")
"""Columns of ``intervals.csv`` (SI units: v0 in m/s)."""

AT_BOUND: float = 1e-3
"""Share of a bound's width within which an estimate counts as at the bound."""

NEAR: np.ndarray = np.array([0.003, 0.01, 0.03, 0.08])
"""Profile points beside the estimate, each side, as shares of the bound's width."""

RECENTER: float = 0.2
"""Profile deviance of the estimate (against the best point found) above which a pair's
profiles are computed again around the best point."""

REFINE: int = 3
"""Extra profile points in each grid cell where a profile leaves the accepted set."""

MODES: int = 3
"""Other accepted optima of a pair (gamma categories, the calibration's local optima) from
which its rejected profile points are searched again."""


LOW_N_EFF: float = 10.0
"""Effective sample size below which a pair is flagged: its likelihood rests on fewer than this
many independent gap errors (a chi-square calibration of the deviance is then rough)."""


def deviance(sse: np.ndarray, sse_min: np.ndarray, n_eff: np.ndarray, k: int) -> np.ndarray:
    """Profile deviance of SSE values on the chi-square(1) scale, small-sample calibrated.

    The likelihood-ratio statistic n_eff ln(SSE / SSE_min) is chi-square(1) only for large
    n_eff; with n_eff of the order of the k parameters (NGSIM pairs: about 8), its finite-sample
    counterpart in nonlinear least squares is the F statistic (n_eff - k) (SSE / SSE_min - 1)
    against F(1, n_eff - k) (Bates & Watts 1988, profile t). It is returned rescaled so that
    ``THRESHOLD`` bounds the 90 % interval: THRESHOLD (n_eff - k) (SSE / SSE_min - 1) /
    F_0.9(1, n_eff - k). With n_eff <= k nothing is excluded (0).

    Parameters
    ----------
    sse, sse_min : numpy.ndarray
        Sums of squared gap errors (m2) and the smallest found, broadcast together.
    n_eff : numpy.ndarray
        Effective sample sizes (dimensionless), broadcast with them.
    k : int
        Calibrated parameters of the model.

    Returns
    -------
    numpy.ndarray
        The deviance (dimensionless, >= 0 up to round-off below SSE_min).
    """
    from scipy.stats import f as f_dist

    nu = np.asarray(n_eff, float) - k
    ratio = np.maximum(np.asarray(sse, float), 1e-300) / np.maximum(np.asarray(sse_min, float),
                                                                     1e-300)
    q = f_dist.ppf(LEVEL, 1, np.maximum(nu, 1e-9))
    return np.where(nu > 0, THRESHOLD * np.maximum(nu, 0.0) * (ratio - 1.0) / q, 0.0)


def integrated_autocorrelation_time(e: np.ndarray) -> float:
    """Integrated autocorrelation time of one series, Geyer's initial monotone sequence.

    tau = -1 + 2 sum_{m < M} G_m with G_m = rho_2m + rho_(2m+1) the sums of consecutive
    autocorrelations (rho_0 = 1), M the first m where G_m <= 0, and each G_m lowered to the
    one before where it is larger (Geyer 1992, Statistical Science 7, 473-483).

    Parameters
    ----------
    e : numpy.ndarray
        (n,) series (any unit); demeaned here.

    Returns
    -------
    float
        tau_int (in samples, >= 1 / n); 1 for a constant series.
    """
    e = np.asarray(e, float)
    n = e.size
    e = e - e.mean()
    c0 = float(e @ e)
    if n < 2 or not c0 > 0:
        return 1.0
    f = np.fft.rfft(e, 2 * n)
    acov = np.fft.irfft(f * np.conj(f), 2 * n)[:n]
    rho = acov / acov[0]
    if n % 2:
        rho = np.append(rho, 0.0)
    g = rho[0::2] + rho[1::2]
    stop = np.flatnonzero(g <= 0.0)
    g = g[:stop[0]] if stop.size else g
    g = np.minimum.accumulate(g)
    return float(max(-1.0 + 2.0 * g.sum(), 1.0 / n))


AR_MAX_ORDER: int = 20
"""Largest order of the autoregressive model fitted to a pair's residuals (AIC chooses)."""

CORRECTION_DRAWS: int = 64
"""Simulated error series per pair behind the fit-absorption correction of tau_int."""

CORRECTION_SEED: int = 0x6E656666
"""Seed of those series (the same for every pair: n_eff does not depend on the chunking)."""


def ar_fit(e: np.ndarray, max_order: int = AR_MAX_ORDER) -> tuple[np.ndarray, float]:
    """Autoregressive model of a series by Yule-Walker (Levinson-Durbin), order by AIC.

    Parameters
    ----------
    e : numpy.ndarray
        (n,) series (any unit); demeaned here.
    max_order : int
        Largest order tried (at most n / 4).

    Returns
    -------
    phi : numpy.ndarray
        (p,) coefficients of x_t = sum_i phi_i x_(t-i) + w_t (p = 0: white noise).
    v : float
        Innovation variance (unit of e squared).
    """
    e = np.asarray(e, float)
    n = e.size
    e = e - e.mean()
    c0 = float(e @ e) / max(n, 1)
    if n < 4 or not c0 > 0:
        return np.zeros(0), c0
    f = np.fft.rfft(e, 2 * n)
    acov = np.fft.irfft(f * np.conj(f), 2 * n)[:max_order + 1] / n
    phi, v = np.zeros(0), c0
    best, best_aic = (phi, v), n * math.log(c0)
    for p in range(1, min(int(max_order), n // 4) + 1):
        k = (acov[p] - phi @ acov[1:p][::-1]) / v
        phi = np.concatenate([phi - k * phi[::-1], [k]])
        v *= 1.0 - k * k
        if not v > 0:
            break
        aic = n * math.log(v) + 2 * p
        if aic < best_aic:
            best, best_aic = (phi.copy(), v), aic
    return best


def ar_autocorrelation_time(phi: np.ndarray) -> float:
    """Integrated autocorrelation time of a stationary AR model, S(0) / gamma_0.

    S(0) = v / (1 - sum phi)^2 and gamma_0 = v / prod(1 - k_m^2), with k_m the reflection
    coefficients of phi (the Levinson-Durbin recursion run backwards).

    Parameters
    ----------
    phi : numpy.ndarray
        (p,) AR coefficients of a stationary model (``ar_fit``).

    Returns
    -------
    float
        tau_int (in samples): (1 + phi) / (1 - phi) for AR(1), 1 for white noise.

    Raises
    ------
    ValueError
        For a model that is not stationary (a reflection coefficient of modulus >= 1).
    """
    a = np.asarray(phi, float).copy()
    if a.size == 0:
        return 1.0
    scale = (1.0 - a.sum()) ** 2
    prod = 1.0
    for m in range(a.size, 0, -1):
        k = a[m - 1]
        if not abs(k) < 1.0:
            raise ValueError(f"AR model {phi!r} is not stationary")
        prod *= 1.0 - k * k
        a = (a[:m - 1] + k * a[:m - 1][::-1]) / (1.0 - k * k)
    return float(prod / scale)


def _absorption(phi: np.ndarray, sens: np.ndarray, rng: np.random.Generator) -> float:
    """Factor by which fitting the parameters shortens the apparent tau_int of residuals whose
    AR model is ``phi``.

    The residuals of a fit are the errors less their projection on the fitted parameters'
    sensitivities (the columns of ``sens``, (n, k)), which removes their slowest components,
    so an AR model fitted to the residuals has a shorter tau_int than the errors'. Errors are
    simulated from that AR model, projected the same way and their AR tau_int estimated the
    same way; the factor is the model's tau_int over the median estimate (a parametric
    bootstrap correction of the bias, which also takes in the estimator's own small-sample
    bias)."""
    from scipy.signal import lfilter

    n = sens.shape[0]
    tau_m = ar_autocorrelation_time(phi)
    Q, _ = np.linalg.qr(sens)
    burn = int(min(50_000, 1000 + 50 * tau_m))
    w = rng.standard_normal((CORRECTION_DRAWS, n + burn))
    x = lfilter([1.0], np.concatenate([[1.0], -phi]), w, axis=1)[:, burn:]
    x -= (x @ Q) @ Q.T
    est = np.median([ar_autocorrelation_time(ar_fit(r)[0]) for r in x])
    return tau_m / est


def effective_sample_size(residuals: np.ndarray, n: np.ndarray,
                          sensitivities: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Lag-1 autocorrelation and effective sample size n / tau_int of residual series.

    tau_int is that of the autoregressive model of the residuals (``ar_fit``, order by AIC;
    ``ar_autocorrelation_time``), corrected for what the fit absorbed when ``sensitivities``
    are given (``_absorption``).

    Parameters
    ----------
    residuals : numpy.ndarray
        (P, N) gap errors (m), NaN after each pair's ``n`` samples.
    n : numpy.ndarray
        (P,) samples per pair (dimensionless).
    sensitivities : numpy.ndarray or None
        (P, N, k) derivatives of the simulated gap with respect to the fitted parameters
        (``sensitivities``); None: no correction (for errors that were not fitted).

    Returns
    -------
    r1 : numpy.ndarray
        (P,) lag-1 autocorrelation of the demeaned residuals (reported, not used).
    n_eff : numpy.ndarray
        (P,) n / tau_int, kept within [1, n].
    """
    P = residuals.shape[0]
    n = np.broadcast_to(np.asarray(n, float), (P,))
    r1 = np.zeros(P)
    n_eff = np.ones(P)
    for p in range(P):
        k = int(n[p])
        e = residuals[p, :k]
        e = e - e.mean()
        den = float(e @ e)
        r1[p] = float(e[1:] @ e[:-1]) / den if den > 0 else 0.0
        phi, _ = ar_fit(e)
        tau = ar_autocorrelation_time(phi)
        if sensitivities is not None and den > 0:
            sens = np.nan_to_num(np.asarray(sensitivities[p, :k], float))
            sens = sens[:, np.abs(sens).max(axis=0) > 0]
            if sens.shape[1]:
                tau *= _absorption(phi, sens, np.random.default_rng(CORRECTION_SEED))
        n_eff[p] = n[p] / tau
    return r1, np.clip(n_eff, 1.0, n)


def sensitivities(model: str, batch: PairBatch, X: np.ndarray, stop: np.ndarray,
                  gamma_max: int = 4) -> np.ndarray:
    """Derivatives of the simulated gap with respect to the continuous parameters.

    Central differences of 1e-4 of each bound's width (one-sided at a bound); gamma is left
    out (an integer in the default calibration).

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        P pairs.
    X : numpy.ndarray
        (P, dim) parameter sets in the order of ``model_fields`` (SI).
    stop : numpy.ndarray
        (P,) end sample (exclusive) per pair.
    gamma_max : int
        Upper bound of gamma (for the bounds only).

    Returns
    -------
    numpy.ndarray
        (P, max(stop), k) in m per unit of each parameter, NaN beyond each pair's ``stop``.
    """
    fields = model_fields(model)
    bd = bounds_for(model, gamma_max)
    X = np.asarray(X, float).reshape(len(batch), len(fields))
    out = []
    for j, f in enumerate(fields):
        if f == "gamma":
            continue
        h = 1e-4 * (bd[j, 1] - bd[j, 0])
        up, dn = X.copy(), X.copy()
        up[:, j] = np.minimum(X[:, j] + h, bd[j, 1])
        dn[:, j] = np.maximum(X[:, j] - h, bd[j, 0])
        out.append((residuals(model, batch, up, stop) - residuals(model, batch, dn, stop))
                   / (up[:, j] - dn[:, j])[:, None])
    return np.stack(out, axis=-1)


def pair_effective_sample_size(model: str, batch: PairBatch, X: np.ndarray,
                               stop: np.ndarray, gamma_max: int = 4
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Lag-1 autocorrelation and effective sample size of each pair's fit on [0, stop).

    The error model of every interval, posterior and information criterion of the package:
    ``effective_sample_size`` of the residuals of ``X``, corrected for what the fit absorbed.

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        P pairs.
    X : numpy.ndarray
        (P, dim) calibrated parameter sets (SI).
    stop : numpy.ndarray
        (P,) end sample (exclusive) per pair.
    gamma_max : int
        Upper bound of gamma.

    Returns
    -------
    r1, n_eff : numpy.ndarray
        (P,) each, as ``effective_sample_size``.
    """
    return effective_sample_size(residuals(model, batch, X, stop), stop,
                                 sensitivities(model, batch, X, stop, gamma_max))


def residuals(model: str, batch: PairBatch, X: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """Simulated minus observed gap of each pair's own parameter set on samples [0, stop).

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        P pairs.
    X : numpy.ndarray
        (P, dim) parameter sets in the order of ``model_fields`` (SI).
    stop : numpy.ndarray
        (P,) end sample (exclusive) per pair.

    Returns
    -------
    numpy.ndarray
        (P, max(stop)) gap errors (m), NaN beyond each pair's ``stop``.
    """
    fields = model_fields(model)
    N = int(np.max(stop))
    from ...models import DriverParams

    p = DriverParams(**{f: X[:, i].copy() for i, f in enumerate(fields)})
    tr = follow_leader(model, p, batch.t[:, :N], batch.leader_x[:, :N], batch.leader_v[:, :N],
                       batch.leader_length, batch.follower_x[:, 0], batch.follower_v[:, 0],
                       n_steps=stop)
    e = tr.gap[:, :N] - batch.gap[:, :N]
    e[np.arange(N)[None, :] >= np.asarray(stop)[:, None]] = np.nan
    return e


class _Profiles:
    """SSE (m2) of the reduced problems: pair ``pair[b]`` with dimension ``fix[b]`` held at
    ``val[b]``; positions hold the other dimensions (in order). Pairs are grouped by how many
    rows they have in a call, so that padding at most doubles a group's work."""

    def __init__(self, obj: GapObjective, dim: int, pair: np.ndarray, fix: np.ndarray,
                 val: np.ndarray):
        self.obj, self.dim = obj, dim
        self.pair, self.fix, self.val = pair, fix, val
        allc = np.arange(dim)
        self.cols = np.stack([np.delete(allc, j) for j in fix]) if len(fix) else \
            np.zeros((0, dim - 1), np.int64)

    def full(self, X: np.ndarray, index: np.ndarray) -> np.ndarray:
        """(R, M, dim - 1) reduced positions of problems ``index`` -> (R, M, dim)."""
        R, M, _ = X.shape
        out = np.empty((R, M, self.dim))
        rr = np.arange(R)[:, None, None]
        mm = np.arange(M)[None, :, None]
        out[rr, mm, self.cols[index][:, None, :]] = X
        out[np.arange(R), :, self.fix[index]] = self.val[index][:, None]
        return out

    def __call__(self, X: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        idx = np.arange(len(self.pair)) if index is None else np.asarray(index)
        Xf = self.full(X, idx)
        R, M, dim = Xf.shape
        pr = self.pair[idx]
        u, inv, cnt = np.unique(pr, return_inverse=True, return_counts=True)
        starts = np.cumsum(cnt) - cnt
        order = np.argsort(inv, kind="stable")
        slot = np.empty(R, np.int64)
        slot[order] = np.arange(R) - np.repeat(starts, cnt)
        out = np.empty((R, M))
        size = 2 ** np.ceil(np.log2(np.maximum(cnt, 1))).astype(np.int64)
        for C in np.unique(size):
            g = np.flatnonzero(size == C)                    # groups (pairs) of this size
            Xg = np.empty((len(g), int(C), M, dim))
            Xg[:] = Xf[order[starts[g]]][:, None]           # padding: the pair's first row
            rows = np.flatnonzero(np.isin(inv, g))
            gpos = np.searchsorted(g, inv[rows])
            Xg[gpos, slot[rows]] = Xf[rows]
            sse, _, _ = self.obj.sse(Xg.reshape(len(g), int(C) * M, dim), index=u[g])
            out[rows] = sse.reshape(len(g), int(C), M)[gpos, slot[rows]]
        return out


def _polish(obj: GapObjective, lo: np.ndarray, hi: np.ndarray, imask: np.ndarray,
            pair: np.ndarray, fix: np.ndarray, val: np.ndarray, starts: np.ndarray,
            maxfev: int, finish: int) -> tuple[np.ndarray, np.ndarray]:
    """Re-optimise the free dimensions of every reduced problem from ``starts`` (B, S, dim):
    a pattern search of ``maxfev`` evaluations, then ``finish`` of the lockstep BFGS.

    Returns the full positions (B, dim) and their SSE (B,) (m2)."""
    B, S, dim = starts.shape
    f = _Profiles(obj, dim, pair, fix, val)
    if B == 0:
        return np.zeros((0, dim)), np.zeros(0)
    red = np.take_along_axis(starts, f.cols[:, None, :], axis=2)       # (B, S, dim - 1)
    blo = np.take_along_axis(lo[pair], f.cols, axis=1)
    bhi = np.take_along_axis(hi[pair], f.cols, axis=1)
    red = np.clip(red, blo[:, None], bhi[:, None])
    rim = imask[f.cols[0]] if B else imask[:-1]
    if len(np.unique(imask[f.cols], axis=0)) > 1:
        raise ValueError("profiles of one call must share their integer dimensions")
    res0 = OptimizeResult(x=red[:, 0], fun=np.full(B, np.inf), history=np.zeros((B, 0)),
                          n_evals=np.zeros(B, np.int64), method="profile",
                          starts_x=red[:, 1:] if S > 1 else None,
                          starts_fun=np.zeros((B, S - 1)) if S > 1 else None)
    res = pattern_polish(f, res0, np.stack([blo, bhi], axis=-1), integer=rim, batch=B,
                         n_starts=S, maxfev=maxfev, step=0.05, min_step=1e-3,
                         finish_maxfev=finish)
    X = f.full(np.asarray(res.x)[:, None, :], np.arange(B))[:, 0]
    return X, np.asarray(res.fun, float)


def profile_intervals(batch: PairBatch, model: str, X: np.ndarray,
                      settings: CalibrationSettings | None = None, *,
                      points: int | None = None, maxfev: int | None = None,
                      finish: int | None = None, refine: int = REFINE,
                      recenter: bool = True, modes: np.ndarray | None = None
                      ) -> pd.DataFrame:
    """90 % profile-likelihood intervals of every calibrated parameter of every pair.

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    model : str
        Model name.
    X : numpy.ndarray
        (P, dim) calibrated parameter sets in the order of ``model_fields`` (SI).
    settings : CalibrationSettings or None
        The calibration's settings (bounds, gamma mode, ``cal_fraction``, profile grid).
    points : int or None
        Grid points per continuous parameter (None: ``settings.profile_points``).
    maxfev : int or None
        Pattern-search evaluations per profile point (None: ``settings.profile_maxfev``).
    finish : int or None
        Evaluations of the final lockstep BFGS per profile point, which follows the narrow
        curved valleys of correlated parameters (None: ``settings.profile_finish``).
    refine : int
        Extra points in each grid cell where a profile crosses the threshold.
    recenter : bool
        Where a profile finds a point better than the estimate by more than ``RECENTER`` in
        deviance, compute that pair's profiles again around the best point found (the
        ``estimate`` column keeps the calibrated value).
    modes : numpy.ndarray or None
        (P, S, dim) other local optima of each pair's calibration (``starts_x`` of its
        ``OptimizeResult``): accepted ones bound the profiles and restart rejected profile
        points, so that an interval spans every valley the calibration found.

    Returns
    -------
    pandas.DataFrame
        One row per pair and parameter with the columns of ``INTERVAL_COLUMNS``.
    """
    s = settings or CalibrationSettings()
    points = int(points or s.profile_points)
    maxfev = int(maxfev or s.profile_maxfev)
    finish = int(s.profile_finish if finish is None else finish)
    fields = model_fields(model)
    dim, P = len(fields), len(batch)
    X = np.asarray(X, float).reshape(P, dim)
    bd = bounds_for(model, s.gamma_max)
    lo = np.broadcast_to(bd[:, 0], (P, dim)).copy()
    hi = np.broadcast_to(bd[:, 1], (P, dim)).copy()
    cat = model_id(model) == IDMTS and s.gamma == "categorical"
    imask = np.array([f == "gamma" and cat for f in fields])
    kcal = split_index(batch.n, s.cal_fraction)
    obj = GapObjective(model, batch, 0, kcal)
    sse_hat = obj.sse(X[:, None, :])[0][:, 0]
    r1, n_eff = pair_effective_sample_size(model, batch, X, kcal, s.gamma_max)
    cont = [j for j in range(dim) if not imask[j]]
    span_max = float((bd[:, 1] - bd[:, 0]).max())

    # 1. every continuous parameter on an even grid across its bounds plus points close to
    # the estimate (NEAR, shares of the bound's width), warm-started at the optimum
    seg: dict[tuple[int, int], np.ndarray] = {}
    pr_l, fx_l, vv_l = [], [], []
    for p in range(P):
        for j in cont:
            w = bd[j, 1] - bd[j, 0]
            v = np.concatenate([np.linspace(bd[j, 0], bd[j, 1], points),
                                X[p, j] + w * np.concatenate([-NEAR, NEAR])])
            v = np.unique(np.clip(v, bd[j, 0], bd[j, 1]))
            v = v[np.abs(v - X[p, j]) > 1e-9 * w]                # the estimate is known
            seg[(p, j)] = len(pr_l) + np.arange(len(v))
            pr_l += [p] * len(v)
            fx_l += [j] * len(v)
            vv_l += list(v)
    pr, fx, vv = np.array(pr_l, np.int64), np.array(fx_l, np.int64), np.array(vv_l)
    B = len(pr)
    st = X[pr].copy()
    st[np.arange(B), fx] = vv
    Xg, Fg = _polish(obj, lo, hi, imask, pr, fx, vv, st[:, None], maxfev, finish)
    seen = [(pr, Xg.copy(), Fg.copy())]       # every profile solution: an evaluated fit

    # 2. a categorical gamma: its categories, all continuous parameters re-optimised from
    # three starts
    gam: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if cat:
        jg = fields.index("gamma")
        levels = np.arange(int(bd[jg, 0]), int(bd[jg, 1]) + 1, dtype=float)
        L = len(levels)
        gp = np.repeat(np.arange(P), L)
        gv = np.tile(levels, P)
        st = np.repeat(X[gp][:, None], 3, axis=1)
        st[:, :, jg] = gv[:, None]
        jd = fields.index("delta")              # BAR off (delta 0) and halfway, besides
        st[:, 1, jd] = bd[jd, 0]                # the estimate's: the modes of a category
        st[:, 2, jd] = bd[jd].mean()
        Xl, Fl = _polish(obj, lo, hi, imask, gp, np.full(len(gp), jg), gv, st, maxfev,
                         finish)
        seen.append((gp, Xl, Fl))
        for p in range(P):
            gam[p] = (levels, Fl[p * L:(p + 1) * L])
    # 3. the rejected points again from each of the pair's other accepted optima: the
    # optimum of every other accepted gamma category and the calibration's other local
    # optima (``modes``). The profile is the lowest over the valleys, and a local search
    # from the estimate can miss another valley's.
    sm = sse_hat.copy()
    np.minimum.at(sm, pr, Fg)
    cand_x = [np.zeros((0, dim))] * P
    cand_f = [np.zeros(0)] * P
    if cat:
        np.minimum.at(sm, gp, Fl)
        own = gv == np.rint(X[gp, jg])
        for p in range(P):
            r = slice(p * L, (p + 1) * L)
            cand_x[p], cand_f[p] = Xl[r][~own[r]], Fl[r][~own[r]]
    if modes is not None:
        M = np.clip(np.asarray(modes, float).reshape(P, -1, dim), lo[:, None], hi[:, None])
        Fm = obj.sse(M)[0]
        seen.append((np.repeat(np.arange(P), M.shape[1]), M.reshape(-1, dim), Fm.reshape(-1)))
        np.minimum.at(sm, np.arange(P), Fm.min(axis=1))
        for p in range(P):
            far = np.abs(M[p] - X[p]).max(axis=1) > 1e-6 * span_max
            cand_x[p] = np.concatenate([cand_x[p], M[p][far]])
            cand_f[p] = np.concatenate([cand_f[p], Fm[p][far]])
    alt = []
    for p in range(P):
        ok = np.flatnonzero(deviance(cand_f[p], sm[p], n_eff[p], dim) <= THRESHOLD)
        ok = ok[np.argsort(cand_f[p][ok], kind="stable")]
        chosen: list[np.ndarray] = []
        for i in ok:                          # distinct optima, the best first
            if len(chosen) < MODES and not any(
                    np.allclose(cand_x[p][i], c, rtol=0, atol=1e-6 * span_max)
                    for c in chosen):
                chosen.append(cand_x[p][i])
        alt.append(np.array(chosen).reshape(-1, dim))
    c = np.flatnonzero(deviance(Fg, sm[pr], n_eff[pr], dim) > THRESHOLD)
    c = c[[len(alt[pr[b]]) > 0 for b in c]]
    S = max([len(alt[pr[b]]) for b in c], default=0)
    if S:
        st = np.stack([np.resize(alt[pr[b]], (S, dim)) for b in c])
        st[np.arange(len(c)), :, fx[c]] = vv[c][:, None]
        Xo, Fo = _polish(obj, lo, hi, imask, pr[c], fx[c], vv[c], st, maxfev, finish)
        seen.append((pr[c], Xo, Fo))
        better = Fo < Fg[c]
        Xg[c[better]], Fg[c[better]] = Xo[better], Fo[better]

    # 4. continuation: each point again from its inner neighbour's solution (toward the
    # estimate), so that a local minimum at one point does not narrow the interval
    nb = np.full(B, -1)
    for (p, j), ix in seg.items():
        v = vv[ix]
        up, dn = ix[v > X[p, j]], ix[v < X[p, j]]
        nb[up[1:]] = up[:-1]
        nb[dn[:-1]] = dn[1:]
    c = np.flatnonzero(nb >= 0)
    st = Xg[nb[c]].copy()
    st[np.arange(len(c)), fx[c]] = vv[c]
    Xc, Fc = _polish(obj, lo, hi, imask, pr[c], fx[c], vv[c], st[:, None], maxfev, finish)
    seen.append((pr[c], Xc, Fc))
    better = Fc < Fg[c]
    Xg[c[better]], Fg[c[better]] = Xc[better], Fc[better]

    best_x, sse_min = X.copy(), sse_hat.copy()

    def record(rows_p: np.ndarray, Xs: np.ndarray, Fs: np.ndarray) -> None:
        for p, xx, ff in zip(rows_p, Xs, Fs, strict=True):
            if ff < sse_min[p]:
                sse_min[p], best_x[p] = ff, xx

    for rows_p, Xs, Fs in seen:
        record(rows_p, Xs, Fs)

    def dev(p: int, F: np.ndarray) -> np.ndarray:
        return deviance(F, sse_min[p], n_eff[p], dim)

    def curve(p: int, j: int, ex: list[tuple[float, float]] = ()) -> tuple:
        """The profile of (p, j): sorted values (with the estimate) and their SSE."""
        ix = seg[(p, j)]
        x = np.concatenate([vv[ix], [X[p, j]], [a for a, _ in ex]])
        F = np.concatenate([Fg[ix], [sse_hat[p]], [b for _, b in ex]])
        o = np.argsort(x, kind="stable")
        return x[o], F[o]

    # 5. refinement: `refine` points in each cell where a profile leaves the accepted set,
    # started from the solutions at both ends of the cell
    rp, rf, rv, rs = [], [], [], []
    for (p, j), ix in seg.items():
        x, F = curve(p, j)
        sol_x = np.concatenate([Xg[ix], X[p][None]])[np.argsort(
            np.concatenate([vv[ix], [X[p, j]]]), kind="stable")]
        ok = np.flatnonzero(dev(p, F) <= THRESHOLD)
        if len(ok) == 0:
            continue
        for a, b in ((ok[0], ok[0] - 1), (ok[-1], ok[-1] + 1)):
            if not 0 <= b < len(x):
                continue
            for w in np.linspace(0, 1, refine + 2)[1:-1]:
                v = x[a] + w * (x[b] - x[a])
                s2 = np.stack([sol_x[a], sol_x[b]]).copy()
                s2[:, j] = v
                rp.append(p)
                rf.append(j)
                rv.append(v)
                rs.append(s2)
    extra: dict[tuple[int, int], list[tuple[float, float]]] = {}
    if rp:
        Xr, Fr = _polish(obj, lo, hi, imask, np.array(rp), np.array(rf), np.array(rv),
                         np.stack(rs), maxfev, finish)
        for i, (p, j, v) in enumerate(zip(rp, rf, rv, strict=True)):
            extra.setdefault((p, j), []).append((v, float(Fr[i])))
        record(np.array(rp), Xr, Fr)
        seen.append((np.array(rp), Xr, Fr))

    # 6. every fit evaluated on the way bounds every profile from above: the coordinates of
    # an accepted fit are accepted values of all its parameters (the envelope of the
    # profiles), so a valley that one parameter's profile found widens the others'
    sp = np.concatenate([a for a, _, _ in seen])
    sX = np.concatenate([b for _, b, _ in seen])
    sF = np.concatenate([c for _, _, c in seen])
    acc = deviance(sF, sse_min[sp], n_eff[sp], dim) <= THRESHOLD
    sp, sX, sF = sp[acc], sX[acc], sF[acc]

    rows: list[dict[str, Any]] = []
    keys = batch.keys()
    for p in range(P):
        for j, f in enumerate(fields):
            est = float(X[p, j])
            width = bd[j, 1] - bd[j, 0]
            atb = bool(min(est - bd[j, 0], bd[j, 1] - est) <= AT_BOUND * width)
            row = {"pair_id": keys[p], "model": model, "param": f, "estimate": est,
                   "at_bound": atb, "categories": "", "r1": float(r1[p]),
                   "n_eff": float(n_eff[p]), "low_n_eff": bool(n_eff[p] < LOW_N_EFF)}
            mine = sp == p
            if imask[j]:
                levels, F = gam[p]
                ok = np.union1d(levels[dev(p, F) <= THRESHOLD], np.rint(sX[mine, j]))
                if len(ok) == 0:
                    ok = np.array([est])
                row.update(lo=float(ok.min()), hi=float(ok.max()),
                           identified=bool(ok.min() > levels[0] and ok.max() < levels[-1]),
                           categories=";".join(str(int(c)) for c in ok))
            else:
                x, F = curve(p, j, extra.get((p, j), [])
                             + list(zip(sX[mine, j], sF[mine], strict=True)))
                lo_, hi_, ident = _interval(x, dev(p, F), est)
                row.update(lo=lo_, hi=hi_, identified=ident and not atb)
            rows.append(row)
    out = pd.DataFrame(rows, columns=list(INTERVAL_COLUMNS))
    moved = np.flatnonzero(deviance(sse_hat, sse_min, n_eff, dim) > RECENTER)
    if recenter and len(moved):
        again = profile_intervals(batch.subset(moved), model, best_x[moved], s, points=points,
                                  maxfev=maxfev, finish=finish, refine=refine,
                                  recenter=False, modes=None if modes is None else np.concatenate(
                                      [np.asarray(modes, float).reshape(P, -1, dim)[moved],
                                       X[moved][:, None]], axis=1))
        again["estimate"] = X[moved].reshape(-1)
        again["at_bound"] = out["at_bound"].to_numpy().reshape(P, dim)[moved].reshape(-1)
        again["identified"] &= ~again["at_bound"]
        res = out.to_numpy(object).reshape(P, dim, -1)
        res[moved] = again.to_numpy(object).reshape(len(moved), dim, -1)
        out = pd.DataFrame(res.reshape(P * dim, -1), columns=out.columns).astype(
            out.dtypes.to_dict())
    return out


def _interval(x: np.ndarray, D: np.ndarray, est: float) -> tuple[float, float, bool]:
    """Hull of {x : D(x) <= THRESHOLD} on a sorted grid, its ends interpolated linearly in
    the root deviance sqrt(D) (about linear in x near the optimum); identified when D exceeds
    the threshold at both ends of the grid (the bounds)."""
    ok = D <= THRESHOLD
    if not ok.any():          # the profile never came near the best fit found: unreliable
        return float("nan"), float("nan"), False
    i0, i1 = np.flatnonzero(ok)[[0, -1]]
    r = np.sqrt(np.maximum(D, 0.0))

    def cross(a: int, b: int) -> float:
        t = (np.sqrt(THRESHOLD) - r[a]) / max(r[b] - r[a], 1e-300)
        return float(x[a] + np.clip(t, 0.0, 1.0) * (x[b] - x[a]))

    lo = float(x[0]) if i0 == 0 else cross(i0, i0 - 1)
    hi = float(x[-1]) if i1 == len(x) - 1 else cross(i1, i1 + 1)
    return min(lo, est), max(hi, est), bool(i0 > 0 and i1 < len(x) - 1)


BOOT_KEY: int = 0x626F6F74
"""Spawn key that separates the bootstrap's random streams from the calibration's."""


def block_resample(e: np.ndarray, block: int, size: int, rng: np.random.Generator
                   ) -> np.ndarray:
    """``size`` circular moving-block resamples of a series (Politis & Romano 1992).

    Parameters
    ----------
    e : numpy.ndarray
        (n,) series (any unit).
    block : int
        Block length (samples, >= 1).
    size : int
        Resamples.

    Returns
    -------
    numpy.ndarray
        (size, n): each row blocks of ``block`` consecutive values (wrapping around the end)
        from uniform random starts, concatenated and cut to n.
    """
    n = len(e)
    block = int(min(max(block, 1), n))
    k = -(-n // block)
    starts = rng.integers(0, n, (size, k))
    idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(size, -1)[:, :n] % n
    return e[idx]


def bootstrap_intervals(batch: PairBatch, model: str, X: np.ndarray,
                        settings: CalibrationSettings | None = None, *,
                        replicates: int | None = None) -> pd.DataFrame:
    """90 % moving-block residual-bootstrap intervals of every calibrated parameter.

    For each pair, the gap errors of the calibrated model on the calibration part are
    resampled in circular moving blocks of length tau_int (the pair's integrated
    autocorrelation time, so that a block keeps the errors' correlation; at least 2 samples),
    added back to the simulated gap as pseudo-observations, and the model re-calibrated on
    each of ``replicates`` such pairs by the calibration's pattern polish from the estimate
    (``polish_maxfev``, ``polish_kicks`` restarts of ``kick_size``, ``polish_finish``; the
    global WOA stage is not repeated). The interval is the 5-95 % range of the
    re-calibrated values; ``identified`` when neither end is within ``AT_BOUND`` of the
    bound's width of a bound (gamma: the categories in that range reach neither bound
    category). Each pair draws from its own stream derived from (seed, pair id, model).

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    model : str
        Model name.
    X : numpy.ndarray
        (P, dim) calibrated parameter sets (``model_fields`` order, SI).
    settings : CalibrationSettings or None
        Bounds, gamma mode, ``cal_fraction``, seed, the polish budget and
        ``bootstrap_replicates``.
    replicates : int or None
        Bootstrap replicates per pair (None: ``settings.bootstrap_replicates``).

    Returns
    -------
    pandas.DataFrame
        One row per pair and parameter with the columns of ``INTERVAL_COLUMNS``.
    """
    s = settings or CalibrationSettings()
    B = int(replicates or s.bootstrap_replicates)
    if B < 2:
        raise ValueError(f"bootstrap replicates must be >= 2, got {B}")
    fields = model_fields(model)
    dim, P = len(fields), len(batch)
    X = np.asarray(X, float).reshape(P, dim)
    bd = bounds_for(model, s.gamma_max)
    cat = model_id(model) == IDMTS and s.gamma == "categorical"
    imask = np.array([f == "gamma" and cat for f in fields])
    kcal = split_index(batch.n, s.cal_fraction)
    res = residuals(model, batch, X, kcal)
    r1, n_eff = effective_sample_size(res, kcal, sensitivities(model, batch, X, kcal, s.gamma_max))
    # per pair: one stream for the resampling, one per replicate for the polish's restarts
    streams = [np.random.SeedSequence(q.entropy, spawn_key=q.spawn_key).spawn(B + 1)
               for q in child_seeds(pair_seeds(s.seed, batch.pair_id, model), P, BOOT_KEY)]
    rep = batch.subset(np.repeat(np.arange(P), B))
    gap = rep.gap.copy()
    for p in range(P):
        k = int(kcal[p])
        e = res[p, :k]
        star = block_resample(e, max(2, round(k / n_eff[p])), B,
                              np.random.default_rng(streams[p][0]))
        sim = batch.gap[p, :k] + e                       # the simulated gap at the estimate
        gap[p * B:(p + 1) * B, :k] = sim[None, :] - star
    rep = dataclasses.replace(rep, gap=gap)
    obj = GapObjective(model, rep, 0, np.repeat(kcal, B))
    start = np.repeat(X, B, axis=0)
    res0 = OptimizeResult(x=start, fun=np.full(P * B, np.inf), history=np.zeros((P * B, 0)),
                          n_evals=np.zeros(P * B, np.int64), method="bootstrap")
    fit = pattern_polish(obj, res0, bd, integer=imask, batch=P * B, n_starts=1,
                         maxfev=s.polish_maxfev, kicks=s.polish_kicks, kick_size=s.kick_size,
                         seed=[q for st in streams for q in st[1:]],
                         finish_maxfev=s.polish_finish)
    est = np.asarray(fit.x, float).reshape(P, B, dim)
    rows = []
    width = bd[:, 1] - bd[:, 0]
    for p, key in enumerate(batch.keys()):
        for j, f in enumerate(fields):
            x = est[p, :, j]
            lo, hi = np.quantile(x, [0.05, 0.95])
            row = {"pair_id": key, "model": model, "param": f, "estimate": float(X[p, j]),
                   "at_bound": bool(min(X[p, j] - bd[j, 0], bd[j, 1] - X[p, j])
                                    <= AT_BOUND * width[j]),
                   "categories": "", "r1": float(r1[p]), "n_eff": float(n_eff[p]),
                   "low_n_eff": bool(n_eff[p] < LOW_N_EFF)}
            if imask[j]:
                ok = np.unique(np.rint(x[(x >= lo) & (x <= hi)]))
                row.update(lo=float(ok.min()), hi=float(ok.max()),
                           identified=bool(ok.min() > bd[j, 0] and ok.max() < bd[j, 1]),
                           categories=";".join(str(int(c)) for c in ok))
            else:
                tol = AT_BOUND * width[j]
                row.update(lo=float(lo), hi=float(hi),
                           identified=bool(lo > bd[j, 0] + tol and hi < bd[j, 1] - tol))
            rows.append(row)
    return pd.DataFrame(rows, columns=list(INTERVAL_COLUMNS))


def identifiability_markdown(intervals: pd.DataFrame,
                             gamma_max: float = CalibrationSettings.gamma_max) -> str:
    """Share of pairs where each parameter is identified and where it sits at a bound.

    Parameters
    ----------
    intervals : pandas.DataFrame
        Rows of ``intervals.csv``.
    gamma_max : float
        Upper bound of gamma in the calibration (dimensionless).

    Returns
    -------
    str
        A markdown table: model, parameter, pairs, identified (%), at a bound (%), median
        interval width as a share of the bound's width (%).
    """
    lines = ["| model | parameter | pairs | identified | at a bound | median width / bounds |",
             "|---|---|---|---|---|---|"]
    for (m, f), g in intervals.groupby(["model", "param"], sort=False):
        bd = bounds_for(m, gamma_max)
        j = model_fields(m).index(f)
        w = (g["hi"] - g["lo"]) / (bd[j, 1] - bd[j, 0])
        lines.append(f"| {m.upper()} | {f} | {len(g)} | {100 * g['identified'].mean():.0f} % | "
                     f"{100 * g['at_bound'].mean():.0f} % | {100 * w.median():.0f} % |")
    return "\n".join(lines)
