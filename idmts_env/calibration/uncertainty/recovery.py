"""Synthetic recovery study: known parameters behind real leaders, calibrated and profiled.

Design
------
For every leader of a pair file and every seed, a true parameter set is drawn uniformly over
the calibration bounds (paper Table 2; a categorical gamma uniformly over {1, ..., gamma_max}).
The follower is simulated behind the *observed* leader from the observed initial follower
state (``idmts_env.sim.follow_leader``, the package's ballistic scheme); a draw whose follower
collides anywhere in the pair is replaced by a fresh draw (at most ``MAX_TRIES`` draws). The
observed gap is the simulated one plus stationary AR(1) noise of standard deviation ``sd`` (m)
and lag-1 correlation ``r1``,

    e_0 ~ N(0, sd^2),   e_k = r1 e_(k-1) + sqrt(1 - r1^2) sd u_k,   u_k ~ N(0, 1),

the error structure assumed by the profile intervals
(``idmts_env.calibration.uncertainty.intervals``).
The synthetic pairs are then calibrated exactly as data are (``calibrate``: WOA and polish on
the first ``cal_fraction`` of each pair) and profiled (``profile_intervals``: 90 % intervals).

Reported per parameter (``summarize``)
--------------------------------------
* recovery error: the median over the pairs of |estimate - truth| / (bound width), with a
  distribution-free 95 % interval of the median (binomial order statistics);
* the share of pairs where the parameter is ``identified`` (its profile rises above the 90 %
  threshold on both sides inside the bounds), with a 95 % Wilson interval;
* coverage: the share of the identified intervals that contain the truth (nominal 90 %), with a
  95 % Wilson interval; also the coverage of all intervals, identified or not (an unidentified
  interval reaches a bound and usually covers the truth trivially).

For gamma (categorical) an interval covers the truth when the true category is among the
accepted ones (``categories``). Each trajectory's share of samples in the BAR regime and
whether it switches between CFR and BAR are recorded with the truth: delta only acts inside
BAR (where it works like a second time gap), so it can only be pinned on a trajectory that
switches.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ...models import BAR, CFR, IDMTS, DriverParams, model_id
from ...sim import follow_leader
from ...stats import median_interval, wilson_interval
from ..data import PairBatch
from ..pipeline import bounds_for, calibrate, model_fields, params_matrix, split_index
from ..settings import CalibrationSettings
from .intervals import bootstrap_intervals, profile_intervals

RECOVERY_COLUMNS: tuple[str, ...] = (
    "seed", "pair_id", "model", "param", "truth", "estimate", "lo", "hi", "categories",
    "identified", "at_bound", "covered", "rel_error", "bar_share", "switches", "draws",
    "rmse_cal", "r1", "n_eff")
"""Columns of ``recovery.csv``: one row per seed, pair and parameter (SI units, v0 in m/s).
``rel_error`` is |estimate - truth| / bound width; ``bar_share`` the share of the calibration
part in BAR; ``switches`` whether the true trajectory there changes between CFR and BAR;
``draws`` how many parameter draws it took to find one without a collision."""

SUMMARY_COLUMNS: tuple[str, ...] = (
    "model", "param", "runs", "err_median", "err_lo", "err_hi", "identified", "ident_lo",
    "ident_hi", "n_identified", "coverage", "cov_lo", "cov_hi", "coverage_all")
"""Columns of ``summarize`` (shares as fractions in [0, 1])."""

MAX_TRIES: int = 200
"""Largest number of parameter draws per pair in the search for one without a collision."""


def ar1_noise(rng: np.random.Generator, shape: tuple[int, ...], sd: float, r1: float
              ) -> np.ndarray:
    """Stationary Gaussian AR(1) series along the last axis.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the innovations.
    shape : tuple of int
        Output shape; the last axis is time.
    sd : float
        Marginal standard deviation (m), >= 0.
    r1 : float
        Lag-1 correlation, in [0, 1).

    Returns
    -------
    numpy.ndarray
        e with e[..., 0] ~ N(0, sd^2) and e[..., k] = r1 e[..., k-1] + sqrt(1 - r1^2) sd u_k.

    Raises
    ------
    ValueError
        For a negative ``sd`` or ``r1`` outside [0, 1).
    """
    if not (np.isfinite(sd) and sd >= 0):
        raise ValueError(f"noise sd must be >= 0 (m), got {sd!r}")
    if not 0.0 <= r1 < 1.0:
        raise ValueError(f"noise r1 (lag-1 correlation) must be in [0, 1), got {r1!r}")
    u = rng.standard_normal(shape)
    e = np.empty(shape)
    e[..., 0] = sd * u[..., 0]
    c = sd * math.sqrt(1.0 - r1 * r1)
    for k in range(1, shape[-1]):
        e[..., k] = r1 * e[..., k - 1] + c * u[..., k]
    return e


def _check_model(model: str, s: CalibrationSettings) -> None:
    if s.gamma == "fixed" and model_id(model) == IDMTS:
        raise ValueError("the recovery study needs gamma 'categorical' or 'continuous' (the "
                         "profile intervals are not defined with gamma fixed)")


def draw_parameters(model: str, count: int, rng: np.random.Generator,
                    settings: CalibrationSettings | None = None) -> np.ndarray:
    """Parameter sets drawn uniformly over the calibration bounds.

    Parameters
    ----------
    model : str
        Model name.
    count : int
        Number of sets (dimensionless).
    rng : numpy.random.Generator
        Source of the draws.
    settings : CalibrationSettings or None
        gamma_max and gamma mode (categorical: gamma uniform over {1, ..., gamma_max}).

    Returns
    -------
    numpy.ndarray
        (count, dim) in the order of ``model_fields`` (SI).
    """
    s = settings or CalibrationSettings()
    _check_model(model, s)
    fields = model_fields(model)
    bd = bounds_for(model, s.gamma_max)
    X = rng.uniform(bd[:, 0], bd[:, 1], size=(count, len(fields)))
    if "gamma" in fields and s.gamma == "categorical":
        j = fields.index("gamma")
        X[:, j] = rng.integers(int(bd[j, 0]), int(bd[j, 1]) + 1, size=count)
    return X


def _simulate(model: str, leaders: PairBatch, X: np.ndarray):
    fields = model_fields(model)
    p = DriverParams(**{f: X[:, i].copy() for i, f in enumerate(fields)})
    return follow_leader(model, p, leaders.t, leaders.leader_x, leaders.leader_v,
                         leaders.leader_length, leaders.follower_x[:, 0],
                         leaders.follower_v[:, 0], n_steps=leaders.n)


NOISE_PROCESSES: tuple[str, ...] = ("ar1", "smooth", "residuals")
"""Gap error processes of the recovery study: ``ar1`` (``ar1_noise``), ``smooth``
(``smooth_noise``, like a calibrated model's residuals) and ``residuals`` (``model_residuals``:
the real misfit of IDM+ calibrated on each leader's own pair)."""

RESIDUAL_MODEL: str = "idm+"
"""The second driver model whose real residuals are the ``residuals`` error process."""


def model_residuals(leaders: PairBatch, settings: CalibrationSettings | None = None,
                    model: str = RESIDUAL_MODEL) -> np.ndarray:
    """Real gap errors of a second driver model: observed minus simulated gap (m).

    ``model`` is calibrated on every real pair (``calibrate``, ``settings``) and simulated over
    the whole pair from the observed initial state; what it misses of the observed gap, model
    error and measurement noise together, is the error process. Added to a synthetic truth's
    gap behind the same leader, it gives errors exactly as smooth, persistent and
    heteroscedastic as those of real data.

    Parameters
    ----------
    leaders : PairBatch
        The real pairs.
    settings : CalibrationSettings or None
        The calibration of the second model.
    model : str
        The second model.

    Returns
    -------
    numpy.ndarray
        (P, N) errors, NaN after each pair's samples.
    """
    rows, _ = calibrate(leaders, model, settings or CalibrationSettings())
    tr = _simulate(model, leaders, params_matrix(rows, model))
    N = leaders.gap.shape[1]
    valid = np.arange(N)[None, :] < leaders.n[:, None]
    return np.where(valid, leaders.gap - tr.gap[:, :N], np.nan)


def smooth_noise(rng: np.random.Generator, shape: tuple[int, ...], sd: float, tau: float,
                 dt: float = 0.1) -> np.ndarray:
    """Stationary smooth gap errors: an OU speed error integrated into the gap, which the
    follower's feedback pulls back with the same time constant.

    de = (w - e / tau) dt, dw = -(w / tau) dt + sigma dW: a critically damped second-order
    process with autocorrelation (1 + t / tau) exp(-t / tau), lag-1 correlation near 1 at
    10 Hz and integrated autocorrelation time 4 tau; the residuals of a car-following fit look
    like this (smooth, a few zero crossings per minute), not like AR(1). Discretised exactly
    (matrix exponential) and started from the stationary law.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the innovations.
    shape : tuple of int
        Output shape; the last axis is time.
    sd : float
        Marginal standard deviation of e (m), >= 0.
    tau : float
        Time constant (s), > 0.
    dt : float, default 0.1
        Sampling step (s).

    Returns
    -------
    numpy.ndarray
        e (m).
    """
    from scipy.linalg import expm, solve_discrete_lyapunov

    if not (np.isfinite(sd) and sd >= 0):
        raise ValueError(f"noise sd must be >= 0 (m), got {sd!r}")
    if not (np.isfinite(tau) and tau > 0):
        raise ValueError(f"noise tau must be > 0 (s), got {tau!r}")
    drift = np.array([[-1.0 / tau, 1.0], [0.0, -1.0 / tau]])
    A = expm(drift * dt)
    # exact innovation covariance: int_0^dt e^(F u) G G' e^(F' u) du, by Van Loan's method
    G = np.array([[0.0, 0.0], [0.0, 1.0]])
    M = expm(np.block([[-drift, G], [np.zeros((2, 2)), drift.T]]) * dt)
    Q = A @ M[:2, 2:]
    Q = 0.5 * (Q + Q.T)
    S = solve_discrete_lyapunov(A, Q)
    scale = sd / math.sqrt(S[0, 0])
    Lq, Ls = np.linalg.cholesky(Q + 1e-300 * np.eye(2)), np.linalg.cholesky(S)
    z = rng.standard_normal(shape[:-1] + (2,))
    x = z @ Ls.T
    out = np.empty(shape)
    out[..., 0] = x[..., 0]
    u = rng.standard_normal(shape + (2,))
    for k in range(1, shape[-1]):
        x = x @ A.T + u[..., k, :] @ Lq.T
        out[..., k] = x[..., 0]
    return scale * out


def gap_noise(rng: np.random.Generator, shape: tuple[int, ...], sd: float, r1: float,
              process: str = "ar1", tau: float = 1.5) -> np.ndarray:
    """Gap errors of the recovery study: ``ar1_noise`` or ``smooth_noise`` (``process``);
    ``residuals`` needs the real pairs and is drawn by ``synthetic_pairs`` (zeros here)."""
    if process == "ar1":
        return ar1_noise(rng, shape, sd, r1)
    if process == "smooth":
        return smooth_noise(rng, shape, sd, tau)
    if process == "residuals":
        return np.zeros(shape)
    raise ValueError(f"noise process {process!r}; expected one of {list(NOISE_PROCESSES)}")


def synthetic_pairs(leaders: PairBatch, model: str, sd: float, r1: float,
                    rng: np.random.Generator, settings: CalibrationSettings | None = None,
                    max_tries: int = MAX_TRIES, process: str = "ar1", tau: float = 1.5
                    ) -> tuple[PairBatch, np.ndarray, pd.DataFrame]:
    """Followers with known parameters behind real leaders, their gaps with noise
    (``gap_noise``: AR(1) with lag-1 correlation ``r1``, or smooth with time constant ``tau``).

    Parameters
    ----------
    leaders : PairBatch
        P real pairs: their leaders, times and initial follower states are used.
    model : str
        Model name.
    sd : float
        Noise standard deviation (m).
    r1 : float
        Noise lag-1 correlation, in [0, 1).
    rng : numpy.random.Generator
        Source of the parameter draws and the noise.
    settings : CalibrationSettings or None
        Bounds (gamma_max, gamma mode) and ``cal_fraction``.
    max_tries : int
        Draws per pair at most while its follower collides.

    Returns
    -------
    batch : PairBatch
        The synthetic pairs (ids and leaders of ``leaders``).
    X : numpy.ndarray
        (P, dim) the true parameters.
    info : pandas.DataFrame
        Per pair: ``pair_id``, ``bar_share``, ``switches``, ``draws``.

    Raises
    ------
    ValueError
        For bad noise settings, or a pair whose follower collides for ``max_tries`` draws.
    """
    s = settings or CalibrationSettings()
    gap_noise(np.random.default_rng(0), (1, 2), sd, r1, process, tau)  # checks them first
    P = len(leaders)
    X = draw_parameters(model, P, rng, s)
    draws = np.ones(P, np.int64)
    tr = _simulate(model, leaders, X)
    bad = np.flatnonzero(tr.collided)
    while len(bad):
        if draws[bad].max() >= max_tries:
            keys = [leaders.keys()[i] for i in bad if draws[i] >= max_tries]
            raise ValueError(f"pair(s) {keys[:10]}: the follower collides for {max_tries} "
                             "parameter draws")
        X[bad] = draw_parameters(model, len(bad), rng, s)
        draws[bad] += 1
        sub = _simulate(model, leaders.subset(bad), X[bad])
        N = sub.gap.shape[1]
        for name in ("x", "v", "gap", "regime"):
            arr = getattr(tr, name)
            arr[bad, :N] = getattr(sub, name)
        tr.collided[bad] = sub.collided
        bad = bad[sub.collided]
    N = leaders.gap.shape[1]
    valid = np.arange(N)[None, :] < leaders.n[:, None]
    if process == "residuals":     # the real misfit of a second model behind each leader
        noise = np.nan_to_num(model_residuals(leaders, s))
    else:
        noise = gap_noise(rng, (P, N), sd, r1, process, tau)
    gap = np.where(valid, tr.gap[:, :N] + noise, np.nan)
    batch = dataclasses.replace(leaders, follower_x=np.where(valid, tr.x[:, :N], np.nan),
                                follower_v=np.where(valid, tr.v[:, :N], np.nan), gap=gap)
    kcal = split_index(leaders.n, s.cal_fraction)
    cal = np.arange(N)[None, :] < kcal[:, None]
    reg = np.where(cal, tr.regime[:, :N], -1)
    bar = (reg == BAR).sum(axis=1) / kcal
    switch = np.array([bool(np.any((r[:-1] == CFR) & (r[1:] == BAR))
                            | np.any((r[:-1] == BAR) & (r[1:] == CFR))) for r in reg])
    info = pd.DataFrame({"pair_id": leaders.keys(), "bar_share": bar, "switches": switch,
                         "draws": draws})
    return batch, X, info


def covered(truth: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            categories: np.ndarray | None = None) -> np.ndarray:
    """Whether each interval contains its true value.

    Parameters
    ----------
    truth, lo, hi : numpy.ndarray
        True values and interval ends (units of the parameter); NaN ends never cover.
    categories : numpy.ndarray or None
        Per row, the accepted categories as text (``"2;3"``) for a categorical parameter,
        empty otherwise; a non-empty entry is used instead of [lo, hi].

    Returns
    -------
    numpy.ndarray
        Bool, the shape of ``truth``.
    """
    truth, lo, hi = (np.asarray(a, float) for a in (truth, lo, hi))
    out = (lo <= truth) & (truth <= hi)           # NaN compares False
    if categories is not None:
        for i, c in enumerate(np.asarray(categories, object).ravel()):
            if isinstance(c, str) and c.strip():
                cats = {int(float(x)) for x in c.split(";")}
                out.ravel()[i] = int(round(truth.ravel()[i])) in cats
    return out


def recovery_study(leaders: PairBatch, model: str, sd: float, r1: float,
                   settings: CalibrationSettings | None = None, seed: int = 0,
                   process: str = "ar1", tau: float = 1.5, intervals: str = "profile",
                   **profile: Any) -> pd.DataFrame:
    """Draw, simulate, add noise, calibrate and profile: one replicate over all leaders.

    Parameters
    ----------
    leaders : PairBatch
        Real pairs whose leaders (and initial follower states) are used.
    model : str
        Model name.
    sd : float
        Gap noise standard deviation (m).
    r1 : float
        Gap noise lag-1 correlation, in [0, 1).
    settings : CalibrationSettings or None
        The calibration and profile settings (its ``seed`` is replaced by ``seed``).
    seed : int
        Seed of the draws, the noise and the optimiser.
    process : {"ar1", "smooth"}
        Gap error process (``gap_noise``).
    tau : float
        Time constant of the smooth process (s).
    intervals : {"profile", "bootstrap"}
        ``profile_intervals`` or ``bootstrap_intervals`` (``settings.bootstrap_replicates``).
    **profile : Any
        Passed to ``profile_intervals`` (``points``, ``maxfev``, ``finish``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per pair and parameter, columns ``RECOVERY_COLUMNS``.
    """
    s = dataclasses.replace(settings or CalibrationSettings(), seed=int(seed))
    _check_model(model, s)
    rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed),
                                                       spawn_key=(model_id(model), 7)))
    batch, X, info = synthetic_pairs(leaders, model, sd, r1, rng, s, process=process, tau=tau)
    rows, res = calibrate(batch, model, s)
    Xh = params_matrix(rows, model)
    if intervals == "bootstrap":
        iv = bootstrap_intervals(batch, model, Xh, s)
    elif intervals == "profile":
        iv = profile_intervals(batch, model, Xh, s, modes=res.starts_x, **profile)
    else:
        raise ValueError(f"intervals must be 'profile' or 'bootstrap', got {intervals!r}")
    fields = model_fields(model)
    bd = bounds_for(model, s.gamma_max)
    P, D = X.shape
    iv = iv.reset_index(drop=True)
    truth = X.reshape(-1)                         # rows of iv: pair-major, fields in order
    width = np.tile(bd[:, 1] - bd[:, 0], P)
    out = pd.DataFrame({
        "seed": int(seed), "pair_id": iv["pair_id"], "model": model, "param": iv["param"],
        "truth": truth, "estimate": iv["estimate"], "lo": iv["lo"], "hi": iv["hi"],
        "categories": iv["categories"], "identified": iv["identified"].astype(bool),
        "at_bound": iv["at_bound"].astype(bool),
        "covered": covered(truth, iv["lo"], iv["hi"], iv["categories"]),
        "rel_error": np.abs(iv["estimate"].to_numpy(float) - truth) / width,
        "bar_share": np.repeat(info["bar_share"].to_numpy(), D),
        "switches": np.repeat(info["switches"].to_numpy(), D),
        "draws": np.repeat(info["draws"].to_numpy(), D),
        "rmse_cal": np.repeat(rows["rmse_cal"].to_numpy(), D),
        "r1": iv["r1"], "n_eff": iv["n_eff"]})
    assert list(out["param"][:D]) == list(fields)
    return out[list(RECOVERY_COLUMNS)]


def summarize(rows: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Recovery error, share identified and coverage per model and parameter.

    Parameters
    ----------
    rows : pandas.DataFrame
        Rows of ``recovery_study`` (``RECOVERY_COLUMNS``), any number of seeds.
    level : float
        Level of the reported intervals (dimensionless).

    Returns
    -------
    pandas.DataFrame
        One row per model and parameter, columns ``SUMMARY_COLUMNS``: the median relative
        error with its interval, the share identified with its Wilson interval, the number
        identified, their coverage with its Wilson interval, and the coverage of all
        intervals.
    """
    out = []
    for (m, prm), g in rows.groupby(["model", "param"], sort=False):
        med, elo, ehi = median_interval(g["rel_error"].to_numpy(), level)
        n, ki = len(g), int(g["identified"].sum())
        ilo, ihi = wilson_interval(ki, n, level)
        kc = int((g["identified"] & g["covered"]).sum())
        clo, chi = wilson_interval(kc, ki, level)
        out.append({"model": m, "param": prm, "runs": n, "err_median": med, "err_lo": elo,
                    "err_hi": ehi, "identified": ki / n, "ident_lo": ilo, "ident_hi": ihi,
                    "n_identified": ki, "coverage": kc / ki if ki else math.nan,
                    "cov_lo": clo, "cov_hi": chi,
                    "coverage_all": float(g["covered"].mean())})
    return pd.DataFrame(out, columns=list(SUMMARY_COLUMNS))


def summary_markdown(summary: pd.DataFrame) -> str:
    """The recovery summary as a markdown table.

    Parameters
    ----------
    summary : pandas.DataFrame
        Rows of ``summarize``.

    Returns
    -------
    str
        model, parameter, runs, median |error| / width (95 % CI), identified (95 % CI),
        coverage of the identified 90 % intervals (95 % CI), coverage of all intervals.
    """
    def pct(x: float) -> str:
        return "-" if not np.isfinite(x) else f"{100 * x:.0f}"

    lines = ["| model | parameter | runs | median abs error / width (95 % CI) | identified "
             "(95 % CI) | coverage of identified 90 % intervals (95 % CI) | coverage, all |",
             "|---|---|---|---|---|---|---|"]
    for r in summary.itertuples():
        lines.append(
            f"| {r.model.upper()} | {r.param} | {r.runs} | {pct(r.err_median)} % "
            f"({pct(r.err_lo)}-{pct(r.err_hi)}) | {pct(r.identified)} % "
            f"({pct(r.ident_lo)}-{pct(r.ident_hi)}) | "
            + (f"{pct(r.coverage)} % of {r.n_identified} ({pct(r.cov_lo)}-{pct(r.cov_hi)})"
               if r.n_identified else "- (none identified)")
            + f" | {pct(r.coverage_all)} % |")
    return "\n".join(lines)


def plot_recovery(rows: pd.DataFrame, path: str | Path,
                  settings: CalibrationSettings | None = None, title: str = "") -> None:
    """Estimate against truth per parameter: identified intervals as bars, the rest as dots.

    Parameters
    ----------
    rows : pandas.DataFrame
        Rows of ``recovery_study`` of one model.
    path : str or pathlib.Path
        The image file (PNG).
    settings : CalibrationSettings or None
        Gives the bounds drawn as the axes' limits (gamma_max).
    title : str
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .sensitivity import save_figure

    s = settings or CalibrationSettings()
    model = str(rows["model"].iloc[0])
    fields = [f for f in model_fields(model) if f in set(rows["param"])]
    bd = bounds_for(model, s.gamma_max)
    ncol = min(4, len(fields))
    nrow = math.ceil(len(fields) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 2.9 * nrow), squeeze=False)
    for ax, f in zip(axes.ravel(), fields, strict=False):
        g = rows[rows["param"] == f]
        lo, hi = bd[model_fields(model).index(f)]
        idf = g[g["identified"]]
        un = g[~g["identified"]]
        ax.plot([lo, hi], [lo, hi], color="grey", lw=0.8)
        # the interval of a re-centred profile need not contain the estimate: clip at 0
        ax.errorbar(idf["truth"], idf["estimate"],
                    yerr=[np.maximum(idf["estimate"] - idf["lo"], 0),
                          np.maximum(idf["hi"] - idf["estimate"], 0)],
                    fmt="o", ms=3, lw=0.7, color="#4c72b0", label="identified (90 % CI)")
        ax.plot(un["truth"], un["estimate"], "x", ms=3, color="#c44e52",
                label="not identified")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_title(f, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(fields):]:
        ax.axis("off")
    axes[0, 0].set_ylabel("estimate")
    axes[-1, 0].set_xlabel("truth")
    axes[0, 0].legend(fontsize=6, loc="upper left")
    fig.suptitle(title or f"{model.upper()} recovery", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
