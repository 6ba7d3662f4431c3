"""Posterior sampling of calibrated parameters (``idmts calibrate --uncertainty mcmc``).

Posterior
---------
The likelihood is the error model of the profile intervals
(``idmts_env.calibration.uncertainty.intervals``): Gaussian gap errors on a pair's calibration part
whose correlation is carried by the effective sample size ``n_eff = n / tau_int``
(``uncertainty.pair_effective_sample_size`` of the residuals at the calibrated optimum: an
AR(p) model of them, corrected for what the fit absorbed). The error standard deviation sigma is
*marginalised analytically* under the scale-invariant prior p(sigma) ~ 1/sigma, which gives
the same form as profiling it out:

    ln p(theta | data) = -(n_eff / 2) ln SSE(theta) + const   for theta within the bounds,

and -inf outside; the prior is uniform on the calibration bounds (paper Table 2, gamma up to
``gamma_max``). SSE is the sum of squared gap errors (m2) of the simulation from the observed
initial state, the calibration objective (``GapObjective``, compiled ``batch_gap_sse``).

gamma
-----
With ``gamma="continuous"`` gamma is sampled as any other parameter in [1, gamma_max]. With
the default ``gamma="categorical"`` ({1, ..., gamma_max}) the sampler moves a continuous
latent u in [0.5, floor(gamma_max) + 0.5] and the model runs with gamma = round(u): each
category owns an interval of u of width 1, so the prior is uniform on the categories and the
posterior draws of gamma are the categories' posterior probabilities, i.e. the sampler
marginalises over the categories (it does not condition on the calibrated one). The stored
draws hold the rounded gamma. ``gamma="fixed"`` has no uncertainty mode (``idmts calibrate``
rejects the combination).

Sampler
-------
emcee's ensemble sampler (Foreman-Mackey et al. 2013), run for all pairs of a chunk at once:
one ``emcee.EnsembleSampler`` holds ``walkers`` walkers per pair (``vectorize=True``), and its
move (``PairEnsembleMove``: differential evolution, ter Braak 2006, mixed with the
affine-invariant stretch move of Goodman & Weare 2010) builds every walker's proposal only
from walkers of its own pair, so that the pairs are independent samplers whose
log-posteriors are evaluated together: one compiled ``batch_gap_sse`` call per half-step of
the red-blue update (two per emcee step) for all walkers of all pairs. Every pair draws its
random numbers from its own stream, derived from
(seed, pair_id, model) as the calibration's, so the draws do not depend on how pairs are
grouped into chunks or processes. Walkers start in a ball around the calibrated estimate
(``INIT_SCALE`` of each bound's width, reflected into the bounds; a categorical gamma's latent
within its category); the first ``burn`` steps are discarded.

Diagnostics
-----------
Each pair is sampled by ``ENSEMBLES`` independent ensembles (own random streams, same start
ball): the walkers of one ensemble interact and are not independent chains. Per pair and
parameter (``ensemble_diagnostics``), on the post-burn-in draws: the rank-normalised split
R-hat of Vehtari, Gelman, Simpson, Carpenter & Buerkner (2021) with each ensemble as one chain
(``rank_rhat``), and the ESS, steps x walkers / tau summed over the ensembles, tau from emcee's
integrated autocorrelation time; and each pair's acceptance rate after burn-in. Targets:
R-hat <= ``RHAT_MAX`` and ESS >= ``ESS_MIN``. Where all draws of a parameter are equal (a
categorical gamma that never leaves one category) R-hat and ESS are undefined and left empty.

Outputs
-------
``posterior_<model>.npz`` (``save_posterior``, ``load_posterior``) and
``mcmc_diagnostics.csv`` (``DIAGNOSTIC_COLUMNS``); ``population_posterior`` builds a driver
population from the draws (``idmts calibrate --population-from posterior``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ...models import IDMTS, model_id
from ..data import PairBatch
from ..optimise.problem import child_seeds
from ..pipeline import (
    GapObjective,
    bounds_for,
    model_fields,
    pair_seeds,
    params_matrix,
    split_index,
)
from ..settings import CalibrationSettings
from .intervals import pair_effective_sample_size

DIAGNOSTIC_COLUMNS: tuple[str, ...] = ("pair_id", "model", "param", "rhat", "ess",
                                       "length_over_tau", "acceptance")
"""Columns of ``mcmc_diagnostics.csv``: rank-normalised split R-hat across the independent
ensembles, ESS from emcee's integrated autocorrelation time (draws), the post-burn-in chain
length in autocorrelation times (ESS / walkers) and the pair's acceptance rate after burn-in
(share of proposals accepted)."""

LENGTH_OVER_TAU_MIN: float = 50.0
"""Chain length, in integrated autocorrelation times, below which tau itself is unreliable
(emcee's documentation); such a pair is not counted as converged."""

RHAT_MAX: float = 1.01
"""Largest R-hat (across ``ENSEMBLES`` independent ensembles) counted as converged, Vehtari et
al. (2021)'s threshold."""

ESS_MIN: float = 400.0
"""Smallest ESS (steps x walkers / tau, summed over the ensembles) counted as enough: Vehtari
et al. (2021) ask for 100 per chain; with 24 walkers per ensemble it also means a chain of
more than 8 tau (emcee's documentation asks 50 tau for a reliable tau itself)."""

INIT_SCALE: float = 0.01
"""Standard deviation of the walkers' start around the estimate, share of each bound's width."""

STRETCH: float = 2.0
"""Scale a of the stretch move (Goodman & Weare 2010)."""

DE_SHARE: float = 0.8
"""Share of differential-evolution proposals; the rest are stretch moves."""

DE_JUMP: float = 0.1
"""Share of differential-evolution proposals with the full step g = 1 (mode jumps)."""

POPULATION_DRAWS: int = 20
"""Posterior draws per pair in a population built from the posterior."""

ENSEMBLES: int = 2
"""Independent ensembles per pair, each of ``mcmc_walkers`` walkers: the chains of R-hat."""

SEED_KEY: int = 0x6D636D63
"""Spawn key that separates the sampler's random streams from the calibration's."""

NPZ_KEYS: tuple[str, ...] = ("model", "params", "pair_id", "draws", "log_post", "walkers",
                             "n_eff", "r1", "acceptance", "rhat", "ess")
"""Arrays of ``posterior_<model>.npz``."""


@dataclass
class Posterior:
    """Posterior draws of one model on P pairs.

    Attributes
    ----------
    model : str
        Model name.
    params : tuple of str
        Parameter names, the order of the last axis of ``draws`` (``model_fields``).
    pair_id : list of int or str
        Pair ids as given (str for named pairs).
    draws : numpy.ndarray
        (P, D, dim) draws (SI units: v0 in m/s; a categorical gamma as its category). The D
        draws of a pair are walker-major: ``draws.reshape(P, walkers, D // walkers, dim)``
        gives each walker's thinned chain in order.
    log_post : numpy.ndarray
        (P, D) log-posterior of the draws, up to a constant per pair.
    walkers : int
        Walkers per pair, over all ``ENSEMBLES`` ensembles (ensemble-major).
    n_eff : numpy.ndarray
        (P,) effective sample size n / tau_int of the likelihood.
    r1 : numpy.ndarray
        (P,) lag-1 autocorrelation of the residuals at the calibrated optimum.
    acceptance : numpy.ndarray
        (P,) acceptance rate after burn-in.
    rhat : numpy.ndarray
        (P, dim) rank-normalised split R-hat across the ensembles (NaN where all draws are
        equal).
    ess : numpy.ndarray
        (P, dim) effective sample size from emcee's tau (draws; NaN where all are equal).
    """

    model: str
    params: tuple[str, ...]
    pair_id: list[int | str]
    draws: np.ndarray
    log_post: np.ndarray
    walkers: int
    n_eff: np.ndarray
    r1: np.ndarray
    acceptance: np.ndarray
    rhat: np.ndarray
    ess: np.ndarray

    def __len__(self) -> int:
        """Number of pairs."""
        return len(self.pair_id)

    @property
    def diagnostics(self) -> pd.DataFrame:
        """One row per pair and parameter: the columns of ``DIAGNOSTIC_COLUMNS``."""
        P, dim = len(self), len(self.params)
        return pd.DataFrame({"pair_id": np.repeat(np.array(self.pair_id, object), dim),
                             "model": self.model, "param": np.tile(self.params, P),
                             "rhat": self.rhat.reshape(-1), "ess": self.ess.reshape(-1),
                             "length_over_tau": self.ess.reshape(-1) / max(self.walkers, 1),
                             "acceptance": np.repeat(self.acceptance, dim)},
                            columns=list(DIAGNOSTIC_COLUMNS))

    def credible_intervals(self, level: float = 0.9) -> pd.DataFrame:
        """Equal-tailed credible intervals of every parameter of every pair.

        Parameters
        ----------
        level : float
            Probability inside the interval (dimensionless, in (0, 1)).

        Returns
        -------
        pandas.DataFrame
            Columns ``pair_id, model, param, median, lo, hi`` (SI units).
        """
        q = np.quantile(self.draws, [0.5, (1 - level) / 2, (1 + level) / 2], axis=1)
        rows = [{"pair_id": p, "model": self.model, "param": f, "median": q[0, i, j],
                 "lo": q[1, i, j], "hi": q[2, i, j]}
                for i, p in enumerate(self.pair_id) for j, f in enumerate(self.params)]
        return pd.DataFrame(rows, columns=["pair_id", "model", "param", "median", "lo", "hi"])


def check_mcmc_settings(settings: CalibrationSettings, models: list[str] | tuple[str, ...]
                        = ("idmts",)) -> None:
    """Reject sampler settings that cannot work, naming the setting.

    Parameters
    ----------
    settings : CalibrationSettings
        The run's settings (``mcmc_walkers``, ``mcmc_steps``, ``mcmc_burn``, ``mcmc_thin``).
    models : list of str
        The models to sample (the largest dimension bounds the walkers).

    Raises
    ------
    ValueError
        Fewer walkers than twice the dimension or an odd number of walkers, steps not above
        the burn-in, a thinning below 1 or above the steps kept.
    """
    s = settings
    dim = max(len(model_fields(m)) for m in models)
    if s.mcmc_walkers < 2 * dim or s.mcmc_walkers % 2:
        raise ValueError(f"--mcmc-walkers {s.mcmc_walkers}: need an even number of at least "
                         f"twice the parameters ({2 * dim} for {dim} parameters)")
    if s.mcmc_burn < 0 or s.mcmc_steps <= s.mcmc_burn:
        raise ValueError(f"--mcmc-steps {s.mcmc_steps} must exceed --mcmc-burn {s.mcmc_burn} "
                         "(>= 0): the burn-in steps are discarded")
    if s.mcmc_thin < 1 or s.mcmc_thin > s.mcmc_steps - s.mcmc_burn:
        raise ValueError(f"--mcmc-thin {s.mcmc_thin} must be within [1, steps - burn-in = "
                         f"{s.mcmc_steps - s.mcmc_burn}]")


class PairEnsembleMove:
    """Ensemble moves for independent groups of walkers: differential evolution and stretch.

    The ensemble holds ``groups`` x ``walkers`` walkers, group-major (walker i belongs to group
    i // walkers). Each step updates the first and then the second half of every group's
    walkers (red-blue), each walker's proposal built from walkers of the other half of its
    own group only, by one of two moves chosen at random per walker and step (a mixture of
    valid kernels):

    * with probability ``de_share``, differential evolution (ter Braak 2006; Nelson et al.
      2014): q = x + g (c1 - c2) + e, c1 != c2 two walkers of the other half, g =
      2.38 / sqrt(2 dim) (1 with probability ``DE_JUMP``, to jump between modes), e ~ N(0,
      (1e-6 x |c1 - c2|)^2) per coordinate: symmetric, accepted with probability
      min(1, p(q) / p(x));
    * else the stretch move (Goodman & Weare 2010): q = c + z (x - c), z ~ 1/sqrt(z) on
      [1/a, a], accepted with probability min(1, z^(dim - 1) p(q) / p(x)).

    The stretch move alone mixes slowly in a 7-parameter posterior close to the uniform prior
    (integrated autocorrelation time about 150 steps in a 7-dimensional box, against about 30
    with differential evolution). All proposals of a half-step go to the log-posterior in one
    call; random numbers come from one generator per group.

    Parameters
    ----------
    groups : int
        Number of independent samplers (pairs).
    walkers : int
        Walkers per group (even, >= 4).
    rngs : list of numpy.random.Generator
        One per group.
    a : float
        Stretch scale (dimensionless, > 1).
    de_share : float
        Share of differential-evolution proposals (dimensionless, in [0, 1]).
    """

    def __init__(self, groups: int, walkers: int, rngs: list[np.random.Generator],
                 a: float = STRETCH, de_share: float = DE_SHARE):
        if walkers % 2 or walkers < 4:
            raise ValueError(f"walkers per group must be even and >= 4, got {walkers}")
        if len(rngs) != groups:
            raise ValueError(f"need one random generator per group, got {len(rngs)} for "
                             f"{groups}")
        self.G, self.W, self.rngs, self.a = groups, walkers, rngs, float(a)
        self.de_share = float(de_share)
        self.accepted: list[np.ndarray] = []
        """Whether each walker moved, one (G * W,) array per step."""
        h = walkers // 2
        first = (np.arange(groups)[:, None] * walkers + np.arange(h)[None, :]).ravel()
        self.halves = (first, first + h)

    def propose(self, model: Any, state: Any) -> tuple[Any, np.ndarray]:
        """One step of every walker (the ``emcee.moves.Move`` interface).

        Parameters
        ----------
        model : emcee model tuple
            Gives ``compute_log_prob_fn``.
        state : emcee.State
            The ensemble's coordinates (G * W, dim) and log-posteriors.

        Returns
        -------
        state : emcee.State
            The updated ensemble.
        accepted : numpy.ndarray
            (G * W,) whether each walker moved.
        """
        from emcee.state import State

        n, dim = state.coords.shape
        G, h = self.G, self.W // 2
        base = np.arange(G)[:, None] * h
        g_de = 2.38 / np.sqrt(2.0 * dim)
        accepted = np.zeros(n, bool)
        for k in (0, 1):
            act, oth = self.halves[k], self.halves[1 - k]
            u = np.stack([r.random((6, h)) for r in self.rngs], axis=1)    # (6, G, h)
            e = np.stack([r.standard_normal((h, dim)) for r in self.rngs])  # (G, h, dim)
            x, other = state.coords[act], state.coords[oth]
            # stretch: z and one partner
            z = (((self.a - 1.0) * u[0] + 1.0) ** 2 / self.a).ravel()
            i1 = np.minimum((u[1] * h).astype(np.int64), h - 1)
            c = other[(base + i1).ravel()]
            q = c + z[:, None] * (x - c)
            factor = (dim - 1.0) * np.log(z)
            # differential evolution: two distinct partners
            i2 = np.minimum((u[2] * (h - 1)).astype(np.int64), h - 2)
            i2 = i2 + (i2 >= i1)
            diff = c - other[(base + i2).ravel()]
            g = np.where(u[3] < DE_JUMP, 1.0, g_de).ravel()
            de = (u[4] < self.de_share).ravel()
            q_de = x + g[:, None] * diff + 1e-6 * np.abs(diff) * e.reshape(-1, dim)
            q[de] = q_de[de]
            factor[de] = 0.0
            new_lp, _ = model.compute_log_prob_fn(q)
            ln_ratio = factor + new_lp - state.log_prob[act]
            ok = ln_ratio > np.log(u[5].ravel())
            accepted[act] = ok
            state.coords[act[ok]] = q[ok]
            state.log_prob[act[ok]] = new_lp[ok]
        self.accepted.append(accepted)
        return State(state.coords, log_prob=state.log_prob, blobs=None,
                     random_state=state.random_state), accepted


def run_ensemble(log_post: Any, start: np.ndarray, steps: int,
                 rngs: list[np.random.Generator], a: float = STRETCH
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run independent ensemble samplers, one per group, evaluated together by emcee.

    Parameters
    ----------
    log_post : callable
        Vectorised log-posterior: (G * K, dim) group-major rows (K the same for every group:
        the walkers, or half of them) -> (G * K,) log-densities, -inf outside the support.
    start : numpy.ndarray
        (G, W, dim) starting points, inside the support.
    steps : int
        Steps per walker.
    rngs : list of numpy.random.Generator
        One per group.
    a : float
        Stretch scale (dimensionless).

    Returns
    -------
    chain : numpy.ndarray
        (steps, G, W, dim) positions after each step.
    log_prob : numpy.ndarray
        (steps, G, W) their log-posteriors.
    accepted : numpy.ndarray
        (steps, G, W) whether each walker moved at each step.
    """
    import emcee

    G, W, dim = start.shape
    move = PairEnsembleMove(G, W, rngs, a)
    sampler = emcee.EnsembleSampler(G * W, dim, log_post, moves=move, vectorize=True)
    sampler.run_mcmc(start.reshape(G * W, dim), steps, skip_initial_state_check=True)
    chain = sampler.get_chain().reshape(steps, G, W, dim)
    lp = sampler.get_log_prob().reshape(steps, G, W)
    acc = np.stack(move.accepted) if move.accepted else np.zeros((0, G * W), bool)
    return chain, lp, acc.reshape(steps, G, W)


class PairLogPosterior:
    """Log-posterior of a model's parameters on every pair of a batch (SSE^(-n_eff/2)).

    Called with (P * K, dim) rows, pair-major, in the sampler's coordinates (a categorical
    gamma as its latent), it returns (P * K,) log-posteriors: one compiled ``batch_gap_sse``
    call for all rows.

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        P pairs.
    n_eff : numpy.ndarray
        (P,) effective sample size per pair (dimensionless).
    settings : CalibrationSettings
        Bounds (``gamma_max``), gamma mode and ``cal_fraction``.
    """

    def __init__(self, model: str, batch: PairBatch, n_eff: np.ndarray,
                 settings: CalibrationSettings):
        self.model, self.P = model, len(batch)
        self.fields = model_fields(model)
        self.bounds = bounds_for(model, settings.gamma_max)
        self.cat = model_id(model) == IDMTS and settings.gamma == "categorical"
        self.jg = self.fields.index("gamma") if self.cat else -1
        self.support = self.bounds.copy()
        if self.cat:
            self.support[self.jg] = [np.rint(self.bounds[self.jg, 0]) - 0.5,
                                     np.floor(self.bounds[self.jg, 1]) + 0.5]
        self.obj = GapObjective(model, batch, 0, split_index(batch.n, settings.cal_fraction))
        self.half_n = 0.5 * np.asarray(n_eff, float)

    def decode(self, U: np.ndarray) -> np.ndarray:
        """Model parameters of sampler coordinates (a categorical gamma rounded).

        Parameters
        ----------
        U : numpy.ndarray
            (..., dim) sampler coordinates.

        Returns
        -------
        numpy.ndarray
            (..., dim) parameters within the bounds (SI units).
        """
        X = np.array(U, float)
        if self.cat:
            X[..., self.jg] = np.rint(X[..., self.jg])
        return np.clip(X, self.bounds[:, 0], self.bounds[:, 1])

    def __call__(self, U: np.ndarray) -> np.ndarray:
        U3 = np.asarray(U, float).reshape(self.P, -1, len(self.fields))
        inside = np.all((U3 >= self.support[:, 0]) & (U3 <= self.support[:, 1]), axis=-1)
        sse = self.obj.sse(self.decode(U3))[0]
        lp = -self.half_n[:, None] * np.log(np.maximum(sse, 1e-300))
        return np.where(inside & np.isfinite(lp), lp, -np.inf).reshape(-1)


def _start(lp: PairLogPosterior, X: np.ndarray, W: int, rngs: list[np.random.Generator]
           ) -> np.ndarray:
    """(P, W, dim) walkers around the estimates ``X``, inside the support."""
    P, dim = X.shape
    lo, hi = lp.support[:, 0], lp.support[:, 1]
    w = lp.bounds[:, 1] - lp.bounds[:, 0]
    out = np.empty((P, W, dim))
    for p, r in enumerate(rngs):
        x = X[p] + INIT_SCALE * w * r.standard_normal((W, dim))
        x = np.where(x < lo, 2 * lo - x, x)                   # reflect into the support
        x = np.where(x > hi, 2 * hi - x, x)
        if lp.cat:
            x[:, lp.jg] = np.rint(X[p, lp.jg]) + r.uniform(-0.45, 0.45, W)
        out[p] = np.clip(x, lo, hi)
    return out


def sample_posterior(batch: PairBatch, model: str, X: np.ndarray,
                     settings: CalibrationSettings | None = None, *,
                     n_eff: np.ndarray | None = None) -> Posterior:
    """Posterior draws of every pair's parameters, all pairs' walkers evaluated together.

    Parameters
    ----------
    batch : PairBatch
        P pairs.
    model : str
        Model name.
    X : numpy.ndarray
        (P, dim) calibrated parameter sets (``model_fields`` order, SI): the walkers' start,
        and where the residual autocorrelation is measured.
    settings : CalibrationSettings or None
        The calibration's settings: bounds, gamma mode, ``cal_fraction``, seed and the
        sampler's ``mcmc_walkers``, ``mcmc_steps``, ``mcmc_burn``, ``mcmc_thin``.
    n_eff : numpy.ndarray or None
        (P,) effective sample sizes to use instead of the estimated ones (for checks of the
        error model; None: ``pair_effective_sample_size`` of the residuals at ``X``).

    Returns
    -------
    Posterior
        The thinned post-burn-in draws, their log-posteriors and the diagnostics.

    Raises
    ------
    ValueError
        For sampler settings ``check_mcmc_settings`` rejects, or a fixed gamma.
    """
    s = settings or CalibrationSettings()
    check_mcmc_settings(s, [model])
    if s.gamma == "fixed" and model_id(model) == IDMTS:
        raise ValueError("posterior sampling needs gamma 'categorical' or 'continuous'")
    fields = model_fields(model)
    P, dim = len(batch), len(fields)
    X = np.asarray(X, float).reshape(P, dim)
    kcal = split_index(batch.n, s.cal_fraction)
    r1, ne = pair_effective_sample_size(model, batch, X, kcal, s.gamma_max)
    if n_eff is not None:
        ne = np.broadcast_to(np.asarray(n_eff, float), (P,)).copy()
    lp = PairLogPosterior(model, batch, ne, s)
    W, burn, thin = s.mcmc_walkers, s.mcmc_burn, s.mcmc_thin
    runs = []
    for e in range(ENSEMBLES):       # independent ensembles: walkers of one are not chains
        seeds = child_seeds(pair_seeds(s.seed, batch.pair_id, model), P, SEED_KEY + e)
        rngs = [np.random.default_rng(q) for q in seeds]
        chain, logp, acc = run_ensemble(lp, _start(lp, X, W, rngs), s.mcmc_steps, rngs)
        runs.append((lp.decode(chain[burn:]), logp[burn:], acc[burn:]))
    values = np.concatenate([r[0] for r in runs], axis=2)        # (S, P, E W, dim)
    logp = np.concatenate([r[1] for r in runs], axis=2)
    acc = np.concatenate([r[2] for r in runs], axis=2)
    rhat, ess = ensemble_diagnostics(values, W)
    kept = values[::thin].transpose(1, 2, 0, 3)                  # (P, E W, S', dim)
    return Posterior(model=model, params=fields, pair_id=batch.keys(),
                     draws=kept.reshape(P, -1, dim),
                     log_post=logp[::thin].transpose(1, 2, 0).reshape(P, -1),
                     walkers=ENSEMBLES * W, n_eff=ne, r1=r1, acceptance=acc.mean(axis=(0, 2)),
                     rhat=rhat, ess=ess)


def ensemble_diagnostics(values: np.ndarray, walkers: int) -> tuple[np.ndarray, np.ndarray]:
    """R-hat across independent ensembles and ESS from emcee's autocorrelation time.

    The walkers of one affine-invariant or differential-evolution ensemble move together, so
    they are not independent chains and an R-hat across them is optimistic. Each ensemble is
    one chain here (its draws in step order); R-hat is the rank-normalised split R-hat of
    Vehtari et al. (2021) across the ensembles (``rank_rhat``), and the ESS the sum over the
    ensembles of steps x walkers / tau, tau from ``emcee.autocorr.integrated_time`` (the
    walker-averaged autocorrelation function with Sokal's window, c = 5) over the walkers that
    moved (a walker that kept one value, e.g. a gamma in one category, adds nothing).

    Parameters
    ----------
    values : numpy.ndarray
        (S, P, E W, dim) post-burn-in draws, ensemble-major along the walker axis.
    walkers : int
        W, walkers per ensemble.

    Returns
    -------
    rhat, ess : numpy.ndarray
        (P, dim) each; NaN where a parameter's draws are all equal.
    """
    from emcee.autocorr import integrated_time

    S, P, EW, dim = values.shape
    E = EW // walkers
    rhat, ess = np.full((P, dim), np.nan), np.full((P, dim), np.nan)
    for p in range(P):
        for j in range(dim):
            x = values[:, p, :, j]
            if np.ptp(x) == 0:
                continue
            per = [x[:, e * walkers:(e + 1) * walkers] for e in range(E)]
            rhat[p, j] = rank_rhat(np.stack([c.reshape(-1) for c in per]))
            total = 0.0
            for c in per:   # walkers that never moved (a gamma kept in one category) add 0
                moving = c[:, np.ptp(c, axis=0) > 0]
                if moving.shape[1]:
                    tau = float(integrated_time(moving[:, :, None], quiet=True)[0])
                    total += S * moving.shape[1] / max(tau, 1.0)
            ess[p, j] = total
    return rhat, ess


# -- diagnostics (Vehtari et al. 2021) --------------------------------------------------------


def _split_chains(x: np.ndarray) -> np.ndarray:
    """(M, N) chains -> (2M, N // 2): each chain's first and last halves (a middle draw of an
    odd N dropped)."""
    h = x.shape[1] // 2
    return np.concatenate([x[:, :h], x[:, x.shape[1] - h:]], axis=0)


def _rank_normal(x: np.ndarray) -> np.ndarray:
    """Normal scores of the pooled ranks (ties averaged): Phi^-1((r - 3/8) / (S + 1/4))."""
    from scipy.special import ndtri
    from scipy.stats import rankdata

    r = rankdata(x, method="average").reshape(x.shape)
    return ndtri((r - 0.375) / (x.size + 0.25))


def _basic_rhat(x: np.ndarray) -> float:
    """Potential scale reduction sqrt(var+ / W) of (M, N) chains (Gelman et al., BDA3 11.4)."""
    N = x.shape[1]
    w = float(np.mean(np.var(x, axis=1, ddof=1)))
    b_over_n = float(np.var(np.mean(x, axis=1), ddof=1))
    if not w > 0:
        return float("nan")
    return float(np.sqrt(((N - 1) / N * w + b_over_n) / w))


def rank_rhat(chains: np.ndarray) -> float:
    """Rank-normalised split R-hat (Vehtari et al. 2021, Eq. 14 and after).

    The larger of the split R-hat of the rank-normalised draws (bulk) and of the
    rank-normalised folded draws |x - median| (tails).

    Parameters
    ----------
    chains : numpy.ndarray
        (M, N) draws, M chains of N draws each (N >= 4).

    Returns
    -------
    float
        R-hat (dimensionless, 1 at convergence); NaN when all draws are equal or N < 4.
    """
    x = np.asarray(chains, float)
    if x.shape[-1] < 4 or np.ptp(x) <= 0 or not np.all(np.isfinite(x)):
        return float("nan")
    s = _split_chains(x)
    bulk = _basic_rhat(_rank_normal(s))
    tail = _basic_rhat(_rank_normal(np.abs(s - np.median(x))))
    return float(max(bulk, tail))


def _autocov(x: np.ndarray) -> np.ndarray:
    """Biased autocovariance (divided by N) of each row of (M, N), lags 0..N-1, by FFT."""
    M, N = x.shape
    y = x - x.mean(axis=1, keepdims=True)
    n = 1 << int(np.ceil(np.log2(2 * N)))
    f = np.fft.rfft(y, n=n, axis=1)
    return np.fft.irfft(f * np.conj(f), n=n, axis=1)[:, :N] / N


def chain_ess(chains: np.ndarray) -> float:
    """Effective sample size of (M, N) chains (Vehtari et al. 2021, Eqs. 9-11).

    The autocorrelation at lag t combines the chains as
    rho_t = 1 - (W - mean_m acov_m(t)) / var+, with W the mean within-chain variance and var+
    the pooled variance estimate; the sum is truncated by Geyer's initial positive sequence
    (pairs rho_2k + rho_2k+1 while positive, at most up to lag N - 2), made monotone; as in
    the Stan reference manual, the positive even term of the first pair left out is added
    once and tau is at least 1 / log10(M N).

    Parameters
    ----------
    chains : numpy.ndarray
        (M, N) draws (N >= 4).

    Returns
    -------
    float
        M N / tau (draws); NaN when all draws are equal or N < 2.
    """
    x = np.asarray(chains, float)
    M, N = x.shape
    if N < 2 or np.ptp(x) <= 0 or not np.all(np.isfinite(x)):
        return float("nan")
    acov = _autocov(x)
    w = float(np.mean(acov[:, 0])) * N / (N - 1)
    var_plus = w * (N - 1) / N
    if M > 1:
        var_plus += float(np.var(np.mean(x, axis=1), ddof=1))
    rho = 1.0 - (w - np.mean(acov, axis=0)) / var_plus                 # (N,)
    rho[0] = 1.0
    K = (N - 3) // 2                          # pairs (rho_2k, rho_2k+1), k = 0..K, summed
    pair = rho[0:2 * K + 1:2] + rho[1:2 * K + 2:2]
    neg = np.flatnonzero(pair[1:] <= 0)
    stop = int(neg[0]) + 1 if len(neg) else K           # the first pair not kept (or the last)
    kept = np.minimum.accumulate(pair[:stop])           # initial monotone sequence
    tau = -1.0 + 2.0 * float(np.sum(kept)) + max(float(rho[2 * stop]), 0.0)
    tau = max(tau, 1.0 / np.log10(M * N))
    return float(M * N / tau)


def bulk_ess(chains: np.ndarray) -> float:
    """Bulk effective sample size: ``chain_ess`` of the rank-normalised split chains
    (Vehtari et al. 2021, section 4.3).

    Parameters
    ----------
    chains : numpy.ndarray
        (M, N) draws (N >= 4).

    Returns
    -------
    float
        Bulk ESS (draws); NaN when all draws are equal or N < 4.
    """
    x = np.asarray(chains, float)
    if x.shape[-1] < 4 or np.ptp(x) <= 0 or not np.all(np.isfinite(x)):
        return float("nan")
    return chain_ess(_rank_normal(_split_chains(x)))


# -- files ------------------------------------------------------------------------------------


def save_posterior(path: str | Path, post: Posterior) -> Path:
    """Write draws as ``.npz`` (compressed), atomically.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (``posterior_<model>.npz``).
    post : Posterior
        The draws.

    Returns
    -------
    pathlib.Path
        The file written. Arrays ``NPZ_KEYS``: ``pair_id`` is a string array for named pairs
        and int64 otherwise, ``params`` the parameter names, ``draws`` (P, D, dim).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = any(isinstance(p, str) for p in post.pair_id)
    ids = np.array([str(p) for p in post.pair_id]) if text else np.array(
        post.pair_id, np.int64).reshape(len(post))
    from ..report import atomic_file

    with atomic_file(path, "wb") as fh:
        np.savez_compressed(fh, model=np.array(post.model), params=np.array(post.params),
                            pair_id=ids, draws=post.draws, log_post=post.log_post,
                            walkers=np.array(post.walkers), n_eff=post.n_eff, r1=post.r1,
                            acceptance=post.acceptance, rhat=post.rhat, ess=post.ess)
    return path


def load_posterior(path: str | Path) -> Posterior:
    """Read ``posterior_<model>.npz``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    Posterior
        The draws, pair ids as written (str or int).

    Raises
    ------
    ValueError
        For a file that is not such an archive or lacks one of ``NPZ_KEYS``, or arrays of
        inconsistent shapes.
    FileNotFoundError
        For a missing file.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in NPZ_KEYS if k not in z.files]
            if missing:
                raise ValueError(f"{path}: not a posterior archive, missing {missing}")
            d = {k: z[k] for k in NPZ_KEYS}
    except (OSError, EOFError) as exc:
        raise ValueError(f"{path}: cannot read as .npz ({exc})") from None
    except ValueError as exc:
        if str(path) in str(exc):
            raise
        raise ValueError(f"{path}: cannot read as .npz ({exc})") from None
    draws = np.asarray(d["draws"], float)
    params = tuple(str(p) for p in d["params"])
    ids = d["pair_id"]
    P = len(ids)
    if draws.ndim != 3 or draws.shape[0] != P or draws.shape[2] != len(params) \
            or d["log_post"].shape != draws.shape[:2] or d["rhat"].shape != (P, len(params)) \
            or d["ess"].shape != (P, len(params)):
        raise ValueError(f"{path}: draws of shape {draws.shape} do not match {P} pairs and "
                         f"{len(params)} parameters")
    keys: list[int | str] = [str(p) for p in ids] if ids.dtype.kind in "US" else \
        [int(p) for p in ids]
    return Posterior(model=str(d["model"]), params=params, pair_id=keys, draws=draws,
                     log_post=np.asarray(d["log_post"], float), walkers=int(d["walkers"]),
                     n_eff=np.asarray(d["n_eff"], float), r1=np.asarray(d["r1"], float),
                     acceptance=np.asarray(d["acceptance"], float),
                     rhat=np.asarray(d["rhat"], float), ess=np.asarray(d["ess"], float))


def combine(posts: list[Posterior], order: list[int | str] | None = None) -> Posterior:
    """One model's posteriors of several chunks as one, pairs in ``order``.

    Parameters
    ----------
    posts : list of Posterior
        Chunks of one model (same sampler settings); a pair in several keeps the last.
    order : list of int or str or None
        The pair ids wanted, in order (None: as they come).

    Returns
    -------
    Posterior
        All pairs.

    Raises
    ------
    ValueError
        For chunks of different models, parameters or numbers of draws, or a wanted pair
        that none holds.
    """
    if not posts:
        raise ValueError("no posterior chunks to combine")
    m, prm, D = posts[0].model, posts[0].params, posts[0].draws.shape[1]
    if any(p.model != m or p.params != prm or p.draws.shape[1] != D for p in posts):
        raise ValueError("posterior chunks differ in model, parameters or draws per pair")
    where: dict[int | str, tuple[int, int]] = {}
    for c, p in enumerate(posts):
        for i, k in enumerate(p.pair_id):
            where[k] = (c, i)
    want = list(where) if order is None else list(order)
    lost = [k for k in want if k not in where]
    if lost:
        raise ValueError(f"no posterior draws for pair(s) {lost[:10]}")
    ix = [where[k] for k in want]

    def take(attr: str) -> np.ndarray:
        return np.stack([getattr(posts[c], attr)[i] for c, i in ix]) if ix else np.zeros(
            (0,) + getattr(posts[0], attr).shape[1:])

    return Posterior(model=m, params=prm, pair_id=want, draws=take("draws"),
                     log_post=take("log_post"), walkers=posts[0].walkers, n_eff=take("n_eff"),
                     r1=take("r1"), acceptance=take("acceptance"), rhat=take("rhat"),
                     ess=take("ess"))


def convergence_markdown(diagnostics: pd.DataFrame, rhat_max: float = RHAT_MAX,
                         ess_min: float = ESS_MIN) -> str:
    """Per model and parameter: the share of pairs with R-hat <= ``rhat_max`` and bulk ESS
    >= ``ess_min``.

    Parameters
    ----------
    diagnostics : pandas.DataFrame
        Rows of ``mcmc_diagnostics.csv``.
    rhat_max : float
        Largest R-hat counted as converged (dimensionless).
    ess_min : float
        Smallest ESS counted as enough (draws).

    Returns
    -------
    str
        A markdown table: model, parameter, pairs, defined (draws not all equal), R-hat <=,
        ESS >=, both (shares of the pairs with defined diagnostics), median R-hat, median ESS,
        median acceptance.
    """
    lines = [f"| model | parameter | pairs | defined | R-hat <= {rhat_max:g} | ESS >= "
             f"{ess_min:g} | chain >= {LENGTH_OVER_TAU_MIN:g} tau | all three | median R-hat | "
             "median ESS | median acceptance |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (m, f), g in diagnostics.groupby(["model", "param"], sort=False):
        d = g[g["rhat"].notna() & g["ess"].notna()]
        n = max(len(d), 1)
        long = d["length_over_tau"] >= LENGTH_OVER_TAU_MIN if "length_over_tau" in d else True
        ok = (d["rhat"] <= rhat_max) & (d["ess"] >= ess_min) & long
        lines.append(
            f"| {m.upper()} | {f} | {len(g)} | {len(d)} | "
            f"{100 * (d['rhat'] <= rhat_max).sum() / n:.0f} % | "
            f"{100 * (d['ess'] >= ess_min).sum() / n:.0f} % | "
            f"{100 * np.sum(long) / n:.0f} % | {100 * ok.sum() / n:.0f} % | "
            f"{d['rhat'].median():.3f} | {d['ess'].median():.0f} | "
            f"{g['acceptance'].median():.2f} |")
    return "\n".join(lines)


def population_posterior(post: Posterior, name: str, source: str, *,
                         draws_per_pair: int = POPULATION_DRAWS, seed: int = 0,
                         categorical_gamma: bool = True,
                         gamma_max: float = CalibrationSettings.gamma_max) -> dict[str, Any]:
    """A driver population (``idmts_env.population`` layout) of posterior draws.

    Every pair contributes ``draws_per_pair`` draws picked at random without replacement
    (seeded), so every driver weighs the same and the population carries each driver's
    parameter uncertainty; ``dist: empirical`` bootstraps them.

    Parameters
    ----------
    post : Posterior
        The draws.
    name, source : str
        The population's name and where it comes from.
    draws_per_pair : int
        Draws per pair (at most the draws stored).
    seed : int
        Seed of the pick.
    categorical_gamma : bool
        Whether gamma is categorical (its counts go to the notes).
    gamma_max : float
        Upper bound of gamma (dimensionless).

    Returns
    -------
    dict of str to Any
        The mapping ``idmts_env.calibration.report.write_population`` writes.

    Raises
    ------
    ValueError
        For ``draws_per_pair`` < 1.
    """
    from ..report import population_dict

    if draws_per_pair < 1:
        raise ValueError(f"draws_per_pair must be >= 1, got {draws_per_pair}")
    P, D, _ = post.draws.shape
    k = min(int(draws_per_pair), D)
    rng = np.random.default_rng(seed)
    pick = np.stack([rng.choice(D, size=k, replace=False) for _ in range(P)]) if P else \
        np.zeros((0, k), np.int64)
    X = post.draws[np.arange(P)[:, None], pick].reshape(-1, len(post.params))
    rows = pd.DataFrame(X, columns=list(post.params)).assign(
        pair_id=np.repeat(np.array(post.pair_id, object), k), model=post.model)
    out = population_dict(rows, post.model, name, source, categorical_gamma, gamma_max)
    notes = out["notes"].split("\n")
    notes[0] = (f"{P} calibrated drivers, {k} posterior draws each ({len(X)} samples); "
                "summary of the draws, SI units:")
    notes[-1] = "pair ids: " + ", ".join(str(p) for p in post.pair_id)
    out["notes"] = "\n".join(notes)
    return out


def calibrate_chunk_uncertainty(batch: PairBatch, model: str, settings: dict[str, Any]
                                ) -> tuple[pd.DataFrame, pd.DataFrame | None,
                                           Posterior | None]:
    """Calibrate one chunk and add what ``uncertainty`` asks for.

    The worker entry point of ``idmts calibrate`` (local processes and Dask): ``"profile"``
    adds profile intervals (``uncertainty.profile_intervals``, started also from the
    calibration's other local optima), ``"bootstrap"`` moving-block
    bootstrap intervals (``uncertainty.bootstrap_intervals``), ``"mcmc"`` posterior draws
    (``sample_posterior``, started at the calibrated parameters).

    Parameters
    ----------
    batch : PairBatch
        The chunk's pairs.
    model : str
        Model name.
    settings : dict of str to Any
        ``CalibrationSettings.to_dict`` of the run.

    Returns
    -------
    rows : pandas.DataFrame
        One row per pair (``RESULT_COLUMNS``).
    intervals : pandas.DataFrame or None
        Intervals (``INTERVAL_COLUMNS``) with ``"profile"`` or ``"bootstrap"``.
    posterior : Posterior or None
        Posterior draws with ``"mcmc"``.
    """
    from ..pipeline import calibrate
    from .intervals import bootstrap_intervals, profile_intervals

    s = CalibrationSettings(**settings)
    rows, res = calibrate(batch, model, s)
    if s.uncertainty == "profile":
        return rows, profile_intervals(batch, model, params_matrix(rows, model), s,
                                       modes=res.starts_x), None
    if s.uncertainty == "bootstrap":
        return rows, bootstrap_intervals(batch, model, params_matrix(rows, model), s), None
    if s.uncertainty == "mcmc":
        return rows, None, sample_posterior(batch, model, params_matrix(rows, model), s)
    return rows, None, None


def _by_model(posteriors: list[Posterior], batch: PairBatch, models: list[str]
              ) -> dict[str, Posterior]:
    """The chunks' posteriors combined per model, pairs in batch order."""
    out = {}
    for m in models:
        chunks = [p for p in posteriors if p.model == m]
        if chunks:
            out[m] = combine(chunks, batch.keys())
    return out


def write_posterior_outputs(out: Path, posteriors: list[Posterior], batch: PairBatch,
                            models: list[str]) -> tuple[list[Path], str]:
    """Write ``posterior_<model>.npz`` and ``mcmc_diagnostics.csv`` of a calibration run.

    Parameters
    ----------
    out : pathlib.Path
        Output folder.
    posteriors : list of Posterior
        The chunks' posteriors (any order; a pair in several keeps the last).
    batch : PairBatch
        The run's pairs (their order is the files' order).
    models : list of str
        Model names, in order.

    Returns
    -------
    files : list of pathlib.Path
        The files written.
    section : str
        The markdown section of ``summary.md``: convergence shares per model and parameter.
    """
    from ..report import write_atomic

    files = []
    per = _by_model(posteriors, batch, models)
    for m, post in per.items():
        files.append(save_posterior(out / f"posterior_{m}.npz", post))
    diag = pd.concat([p.diagnostics for p in per.values()], ignore_index=True) if per else \
        pd.DataFrame(columns=list(DIAGNOSTIC_COLUMNS))
    write_atomic(out / "mcmc_diagnostics.csv", diag.to_csv(index=False, float_format="%.6g"))
    files.append(out / "mcmc_diagnostics.csv")
    defined = diag[diag["rhat"].notna() & diag["ess"].notna()]
    ok = (defined["rhat"] <= RHAT_MAX) & (defined["ess"] >= ESS_MIN)
    section = ("## Posterior sampling (MCMC)\n\n"
               "Posterior draws of every pair's parameters (uniform prior on the bounds, the "
               "AR(1) likelihood of the profile intervals), emcee ensemble sampler; "
               f"rank-normalised split R-hat and bulk ESS per pair and parameter in "
               f"mcmc_diagnostics.csv, draws in posterior_<model>.npz. R-hat <= {RHAT_MAX:g} "
               f"and ESS >= {ESS_MIN:g} on {int(ok.sum())} of {len(defined)} pair-parameters "
               f"({100 * ok.mean() if len(defined) else 0:.0f} %); "
               f"{len(diag) - len(defined)} with all draws equal (no diagnostics). "
               "With --population-from posterior, population_<model>.yaml holds "
               f"{POPULATION_DRAWS} posterior draws of every pair instead of its calibrated "
               "set.\n\n"
               + convergence_markdown(diag))
    return files, section


def write_posterior_populations(out: Path, posteriors: list[Posterior], batch: PairBatch,
                                models: list[str], settings: CalibrationSettings, path: Path,
                                used: str) -> list[Path]:
    """Write ``population_<model>.yaml`` of IDM+ and IDMTS from posterior draws.

    Parameters
    ----------
    out : pathlib.Path
        Output folder.
    posteriors : list of Posterior
        The chunks' posteriors.
    batch : PairBatch
        The run's pairs.
    models : list of str
        Model names; IDM gets no population.
    settings : CalibrationSettings
        The run's settings.
    path : pathlib.Path
        The data file.
    used : str
        How the pairs were selected.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from ...models import IDM
    from ..report import write_population

    written = []
    for m, post in _by_model(posteriors, batch, models).items():
        if model_id(m) == IDM:
            continue
        f = out / f"population_{m}.yaml"
        write_population(f, population_posterior(
            post, name=f"posterior_{m.replace('+', 'plus')}",
            source=f"idmts calibrate --uncertainty mcmc on {path.name} ({used}, {len(post)} "
                   f"pairs), {settings.mcmc_walkers} walkers x {settings.mcmc_steps} steps "
                   f"(burn-in {settings.mcmc_burn}), {POPULATION_DRAWS} draws per pair",
            seed=settings.seed, categorical_gamma=settings.gamma == "categorical",
            gamma_max=settings.gamma_max))
        written.append(f)
    return written
