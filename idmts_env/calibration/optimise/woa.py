"""Whale Optimization Algorithm (Mirjalili & Lewis 2016), batched, and ``minimize``.

``woa`` advances a batch of independent problems in lockstep: calibration fits P
leader-follower pairs at once, one ``idmts_env.sim.batch_gap_sse`` call per iteration (the
calling conventions are those of ``idmts_env.calibration.optimise.problem``). Integer dimensions are
searched as continuous positions in [lo - 0.5, hi + 0.5] and evaluated rounded. ``minimize``
runs WOA or the differential-evolution baseline (``idmts_env.calibration.optimise.baselines``),
optionally followed by the local polish of ``idmts_env.calibration.optimise.polish``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .baselines import differential_evolution
from .polish import polish
from .problem import Evaluator, OptimizeResult, SeedLike, child_seeds, make_rngs, parse_bounds

METHODS: tuple[str, ...] = ("woa", "woa+polish", "de", "de+polish")
"""Optimisers ``minimize`` offers."""


def woa(
    f: Callable,
    bounds: ArrayLike,
    *,
    n_pop: int = 200,
    n_iter: int = 100,
    seed: SeedLike = None,
    integer: ArrayLike | None = None,
    batch: int | None = None,
    spiral_b: float = 1.0,
    x0: ArrayLike | None = None,
    greedy: bool = False,
    islands: int = 1,
) -> OptimizeResult:
    """Minimise ``f`` with the Whale Optimization Algorithm (Mirjalili & Lewis 2016).

    ``n_pop`` whales, ``n_iter`` iterations (``n_pop * n_iter`` evaluations per problem: the
    random initial population, then ``n_iter - 1`` moves). In each move ``a`` decreases
    linearly from 2 to 0; per whale A = 2 a r1 - a and C = 2 r2 (drawn once per whale and
    iteration) and p, l uniform in [0, 1] and [-1, 1]. With p < 0.5 a whale encircles the best
    whale X* (``X* - A |C X* - X|``) when |A| < 1 and searches around a random whale otherwise;
    with p >= 0.5 it spirals towards X* (``|X* - X| e^(b l) cos(2 pi l) + X*``). Positions
    leaving the bounds are clipped back; X* is the best position found so far (elitist).

    Options beyond the original algorithm (the defaults reproduce it): ``greedy=True`` keeps a
    whale where it was when its move made it worse (per-whale elitism); ``islands=I`` splits
    the population into I pods of ``n_pop // I`` whales that each follow their own X* and pick
    random whales among themselves (independent searches in the same vectorised call; every
    pod's best is a starting point of ``idmts_env.calibration.optimise.polish.polish``).

    Parameters
    ----------
    f : callable
        Vectorised objective (see ``idmts_env.calibration.optimise.problem``).
    bounds : array_like
        (dim, 2) or (B, dim, 2) lower and upper bounds.
    n_pop : int
        Whales (dimensionless).
    n_iter : int
        Iterations, the first being the initial population (dimensionless).
    seed : int, SeedSequence, Generator, sequence of them, or None
        Seed; with ``batch`` one per problem.
    integer : array_like of bool or None
        (dim,) True for integer dimensions.
    batch : int or None
        Number of problems (None: ``f`` is one unbatched problem).
    spiral_b : float
        Shape constant b of the logarithmic spiral (dimensionless).
    x0 : array_like or None
        (dim,) or (B, dim): replaces whale 0 of the initial population.
    greedy : bool
        Per-whale elitist variant.
    islands : int
        Pods of whales searching independently (dimensionless; 1: the original algorithm).

    Returns
    -------
    OptimizeResult
        Best point and value per problem; ``starts_x`` holds every pod's best and the best
        point at each value of a single integer dimension.

    Raises
    ------
    ValueError
        For ``n_pop < 2``, ``n_iter < 1`` or ``n_pop`` not a multiple of ``islands`` with at
        least 2 whales per island, or bad bounds.
    """
    B = 1 if batch is None else int(batch)
    I = int(islands)
    if n_pop < 2 or n_iter < 1 or I < 1 or n_pop % I or n_pop // I < 2:
        raise ValueError("woa needs n_pop >= 2, n_iter >= 1 and n_pop a multiple of islands "
                         "with >= 2 whales per island")
    lo, hi, imask = parse_bounds(bounds, B, integer)
    slo, shi = lo - 0.5 * imask, hi + 0.5 * imask   # search box (integer cells of width 1)
    shi = np.where(imask, np.nextafter(shi, slo), shi)
    ev = Evaluator(f, batch is not None, lo, hi, imask)
    rngs = make_rngs(seed, batch)
    K, dim = int(n_pop), lo.shape[1]
    Ki = K // I
    pod = np.arange(K) // Ki                         # island of each whale
    L, H = slo[:, None, :], shi[:, None, :]
    X = L + np.stack([r.random((K, dim)) for r in rngs]) * (H - L)
    if x0 is not None:
        X[:, 0, :] = np.clip(np.broadcast_to(np.asarray(x0, float), (B, dim)), slo, shi)
    fit = ev(X)
    best_x = np.zeros((B, I, dim))
    best_f = np.full((B, I), np.inf)

    def update_best(Xn: np.ndarray, fn: np.ndarray) -> None:
        fi = fn.reshape(B, I, Ki)
        j = np.argmin(fi, axis=2)                    # (B, I)
        fj = np.take_along_axis(fi, j[..., None], axis=2)[..., 0]
        better = fj < best_f
        xj = np.take_along_axis(Xn.reshape(B, I, Ki, dim), j[..., None, None], axis=2)[:, :, 0]
        best_x[better] = xj[better]
        best_f[better] = fj[better]

    update_best(X, fit)
    hist = np.empty((B, n_iter))
    hist[:, 0] = best_f.min(axis=1)
    levels = _Levels(lo, hi, imask, ev)
    levels.update(X, fit)
    for it in range(n_iter - 1):
        a = 2.0 * (1.0 - it / max(n_iter - 1, 1))
        U = np.stack([r.random((K, 5)) for r in rngs])          # (B, K, 5)
        A = (2.0 * a * U[..., 0] - a)[..., None]
        C = (2.0 * U[..., 1])[..., None]
        p = U[..., 2][..., None]
        lsp = (2.0 * U[..., 3] - 1.0)[..., None]
        ridx = pod * Ki + np.minimum((U[..., 4] * Ki).astype(np.int64), Ki - 1)
        Xs = best_x[:, pod, :]
        Xr = np.take_along_axis(X, ridx[..., None], axis=1)
        lead = np.where(np.abs(A) < 1.0, Xs, Xr)
        shrink = lead - A * np.abs(C * lead - X)
        spiral = np.abs(Xs - X) * np.exp(spiral_b * lsp) * np.cos(2.0 * np.pi * lsp) + Xs
        Xn = np.clip(np.where(p < 0.5, shrink, spiral), L, H)
        fn = ev(Xn)
        levels.update(Xn, fn)
        if greedy:
            keep = fn < fit
            X = np.where(keep[..., None], Xn, X)
            fit = np.where(keep, fn, fit)
        else:
            X, fit = Xn, fn
        update_best(Xn, fn)
        hist[:, it + 1] = best_f.min(axis=1)
    rows = np.arange(B)
    g = np.argmin(best_f, axis=1)
    xb = ev.decode(best_x[rows, g][:, None, :])[:, 0, :]
    sx, sf = best_x, best_f
    if levels.x is not None:
        sx = np.concatenate([sx, levels.x], axis=1)
        sf = np.concatenate([sf, levels.f], axis=1)
    res = OptimizeResult(x=xb, fun=best_f[rows, g], history=hist, n_evals=ev.n.copy(),
                         method="woa", starts_x=ev.decode(sx), starts_fun=sf)
    return res if batch is not None else res[0]


class _Levels:
    """Best position per value of the (single) integer dimension, for a multi-start polish."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, imask: np.ndarray, ev: Evaluator):
        self.ev = ev
        self.dim = int(np.flatnonzero(imask)[0]) if imask.sum() == 1 else None
        if self.dim is None:
            self.x = self.f = None
            return
        self.vals = np.arange(int(lo[:, self.dim].min()), int(hi[:, self.dim].max()) + 1)
        B, L = lo.shape[0], len(self.vals)
        self.x = np.zeros((B, L, lo.shape[1]))
        self.f = np.full((B, L), np.inf)

    def update(self, X: np.ndarray, fit: np.ndarray) -> None:
        if self.dim is None:
            return
        lev = self.ev.decode(X)[..., self.dim]
        rows = np.arange(X.shape[0])
        for i, v in enumerate(self.vals):
            f = np.where(lev == v, fit, np.inf)
            j = np.argmin(f, axis=1)
            better = f[rows, j] < self.f[:, i]
            self.x[better, i] = X[rows[better], j[better]]
            self.f[better, i] = f[rows[better], j[better]]


def minimize(
    f: Callable,
    bounds: ArrayLike,
    *,
    method: str = "woa",
    n_pop: int = 200,
    n_iter: int = 100,
    seed: SeedLike = None,
    integer: ArrayLike | None = None,
    batch: int | None = None,
    polish_method: str = "pattern",
    polish_maxfev: int = 1500,
    polish_starts: int = 4,
    polish_kicks: int = 0,
    kick_size: float = 0.15,
    polish_finish: int = 0,
    greedy: bool = False,
    islands: int = 1,
) -> OptimizeResult:
    """Minimise ``f`` with one of ``METHODS``.

    ``"woa"`` is ``woa``, ``"de"`` the baseline
    ``idmts_env.calibration.optimise.baselines.differential_evolution``; ``"+polish"`` adds
    ``idmts_env.calibration.optimise.polish.polish`` (by default the lockstep pattern search), whose
    random stream is a child of ``seed``.

    Parameters
    ----------
    f : callable
        Vectorised objective (see ``idmts_env.calibration.optimise.problem``).
    bounds : array_like
        (dim, 2) or (B, dim, 2) lower and upper bounds.
    method : str
        One of ``METHODS``.
    n_pop : int
        Population size (dimensionless).
    n_iter : int
        Iterations (dimensionless).
    seed : int, SeedSequence, Generator, sequence of them, or None
        Seed; with ``batch`` one per problem.
    integer : array_like of bool or None
        (dim,) True for integer dimensions.
    batch : int or None
        Number of problems (None: ``f`` is one unbatched problem).
    polish_method : str
        Local search of the polish (see ``idmts_env.calibration.optimise.polish.POLISH_METHODS``).
    polish_maxfev : int
        Evaluations per polish start (dimensionless).
    polish_starts : int
        Distinct starting points polished per problem (dimensionless).
    polish_kicks : int
        Pattern polish: restart rounds around each problem's best (dimensionless).
    kick_size : float
        Pattern polish: scale of the restart draws, share of each bound's width
        (dimensionless).
    polish_finish : int
        Pattern polish: evaluations of the final lockstep BFGS per start (dimensionless).
    greedy : bool
        Passed to ``woa``.
    islands : int
        Passed to ``woa`` (dimensionless).

    Returns
    -------
    OptimizeResult
        The (polished) result.

    Raises
    ------
    ValueError
        For an unknown method.
    """
    base, _, extra = method.partition("+")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {list(METHODS)}")
    kw = dict(n_pop=n_pop, n_iter=n_iter, seed=seed, integer=integer, batch=batch)
    res = woa(f, bounds, greedy=greedy, islands=islands, **kw) if base == "woa" else \
        differential_evolution(f, bounds, **kw)
    if extra == "polish":
        res = polish(f, res, bounds, integer=integer, batch=batch, method=polish_method,
                     maxfev=polish_maxfev, n_starts=polish_starts, kicks=polish_kicks,
                     kick_size=kick_size, seed=child_seeds(seed, batch, 1),
                     finish_maxfev=polish_finish)
    return res
