"""Whale Optimization Algorithm (Mirjalili & Lewis 2016), batched, plus baselines and a polish.

Every optimiser here minimises a *vectorised* objective: the whole population is evaluated in
one call. Two calling conventions:

* one problem: ``f(X)`` with ``X`` of shape (K, dim) returns (K,);
* a batch of B independent problems advanced in lockstep (``batch=B``): ``f(X)`` with ``X``
  of shape (B, K, dim) returns (B, K). Calibration uses this to fit P leader-follower pairs
  at once, one :func:`idmts_env.sim.batch_gap_sse` call per iteration. Each problem has its
  own random stream (one seed per problem), so a problem's result does not depend on which
  other problems share its batch. The default polish (:func:`pattern_polish`, with a lockstep
  BFGS finish) also advances all problems and all their starting points in lockstep; it and
  the per-problem methods (differential evolution, the scipy polishes) call
  ``f(X, index=idx)`` with ``X`` of shape (len(idx), K, dim) for the problems ``idx``.

Integer dimensions (e.g. IDMTS's gamma in {1, 2, 3, 4}) are searched as continuous positions in
[lo - 0.5, hi + 0.5] and evaluated rounded to the nearest integer (clipped to [lo, hi]).
Non-finite objective values count as +inf.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

Seed = int | np.random.SeedSequence | np.random.Generator | None


@dataclass
class OptimizeResult:
    """Result of a minimisation (batched results carry a leading problem axis B).

    Attributes: ``x`` best solution (dim,) or (B, dim) (integer dimensions rounded); ``fun``
    best objective value, float or (B,); ``history`` best value so far after each iteration,
    (n_iter,) or (B, n_iter); ``n_evals`` objective evaluations per problem (int or (B,));
    ``method`` what ran ("woa", "de", "woa+polish", ...); ``starts_x`` (B, S, dim) and
    ``starts_fun`` (B, S): further good points (best of each island, best at each value of a
    single integer dimension), the starting points of :func:`polish`; None if there are none.
    """

    x: np.ndarray
    fun: Any
    history: np.ndarray
    n_evals: Any
    method: str
    starts_x: np.ndarray | None = None
    starts_fun: np.ndarray | None = None

    def __getitem__(self, b: int) -> OptimizeResult:
        """The result of problem ``b`` of a batched run."""
        return OptimizeResult(x=self.x[b], fun=float(self.fun[b]), history=self.history[b],
                              n_evals=int(np.broadcast_to(self.n_evals, self.fun.shape)[b]),
                              method=self.method,
                              starts_x=None if self.starts_x is None else self.starts_x[b:b + 1],
                              starts_fun=None if self.starts_fun is None
                              else self.starts_fun[b:b + 1])


def _rngs(seed: Any, B: int | None) -> list[np.random.Generator]:
    n = 1 if B is None else B
    if isinstance(seed, Sequence) and not isinstance(seed, (str, bytes)):
        if len(seed) != n:
            raise ValueError(f"got {len(seed)} seeds for {n} problem(s)")
        return [s if isinstance(s, np.random.Generator) else np.random.default_rng(s)
                for s in seed]
    if isinstance(seed, np.random.Generator):
        if n == 1:
            return [seed]
        return [np.random.default_rng(s) for s in seed.bit_generator.seed_seq.spawn(n)]
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    if n == 1:
        return [np.random.default_rng(ss)]
    return [np.random.default_rng(s) for s in ss.spawn(n)]


def child_seeds(seed: Any, batch: int | None, key: int) -> Any:
    """Independent seeds (one per problem with ``batch``) for a later stage of a run seeded
    with ``seed``: SeedSequences get ``key`` appended to their spawn key."""
    n = 1 if batch is None else batch
    if isinstance(seed, Sequence) and not isinstance(seed, (str, bytes)):
        seqs = list(seed)
    elif isinstance(seed, np.random.Generator):
        return seed
    else:
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        seqs = [ss] if n == 1 else list(ss.spawn(n))
    out = [np.random.SeedSequence(entropy=s.entropy, spawn_key=tuple(s.spawn_key) + (key,))
           if isinstance(s, np.random.SeedSequence) else s for s in seqs]
    return out if batch is not None else out[0]


def _bounds(bounds: Any, B: int, integer: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    bd = np.asarray(bounds, dtype=float)
    if bd.ndim == 2:
        bd = np.broadcast_to(bd, (B,) + bd.shape)
    if bd.ndim != 3 or bd.shape[0] != B or bd.shape[2] != 2:
        raise ValueError(f"bounds must have shape (dim, 2) or ({B}, dim, 2), got {bd.shape}")
    lo, hi = bd[..., 0].copy(), bd[..., 1].copy()
    if np.any(~np.isfinite(lo)) or np.any(~np.isfinite(hi)) or np.any(hi < lo):
        raise ValueError("bounds must be finite with lower <= upper")
    dim = lo.shape[1]
    imask = np.zeros(dim, bool) if integer is None else np.asarray(integer, bool).reshape(dim)
    return lo, hi, imask


class _Evaluator:
    """Rounds integer dimensions, calls the objective, counts evaluations."""

    def __init__(self, f: Callable, batched: bool, lo: np.ndarray, hi: np.ndarray,
                 imask: np.ndarray):
        self.f, self.batched, self.lo, self.hi, self.imask = f, batched, lo, hi, imask
        self.n = np.zeros(lo.shape[0], np.int64)

    def decode(self, X: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        if not self.imask.any():
            return X
        X = X.copy()
        lo = self.lo if index is None else self.lo[index]
        hi = self.hi if index is None else self.hi[index]
        m = self.imask
        X[..., m] = np.clip(np.rint(X[..., m]), lo[:, None, m], hi[:, None, m])
        return X

    def __call__(self, X: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        Xd = self.decode(X, index)
        if self.batched:
            out = self.f(Xd) if index is None else self.f(Xd, index=index)
        else:
            out = np.asarray(self.f(Xd[0]))[None]
        out = np.asarray(out, dtype=float).reshape(X.shape[:2])
        self.n[slice(None) if index is None else index] += X.shape[1]
        return np.where(np.isfinite(out), out, np.inf)


def woa(
    f: Callable,
    bounds: Any,
    *,
    n_pop: int = 200,
    n_iter: int = 100,
    seed: Any = None,
    integer: Any = None,
    batch: int | None = None,
    spiral_b: float = 1.0,
    x0: Any = None,
    greedy: bool = False,
    islands: int = 1,
) -> OptimizeResult:
    """Minimise ``f`` with the Whale Optimization Algorithm (Mirjalili & Lewis 2016).

    ``n_pop`` whales, ``n_iter`` iterations (``n_pop * n_iter`` evaluations per problem: the
    random initial population, then ``n_iter - 1`` moves). In each move ``a`` decreases
    linearly from 2 to 0; per whale A = 2 a r1 - a and C = 2 r2 (drawn once per whale and
    iteration) and p, l uniform in [0, 1] and [-1, 1]. With p < 0.5 a whale encircles the best
    whale X* (``X* - A |C X* - X|``) when |A| < 1 and searches around a random whale otherwise;
    with p >= 0.5 it spirals towards X* (``|X* - X| e^(b l) cos(2 pi l) + X*``, b =
    ``spiral_b``). Positions leaving ``bounds`` are clipped back. X* is the best position found
    so far (elitist). ``seed`` is an int, SeedSequence or Generator, or with ``batch`` one
    seed per problem; ``x0`` (dim,) or (B, dim) replaces whale 0 of the initial population.

    Options beyond the original algorithm (defaults reproduce it): ``greedy=True`` keeps a
    whale where it was when its move made it worse (per-whale elitism); ``islands=I`` splits
    the population into I pods of ``n_pop // I`` whales that each follow their own X* and
    pick random whales among themselves (independent searches in the same vectorised call;
    every pod's best is a starting point of :func:`polish`).
    """
    B = 1 if batch is None else int(batch)
    I = int(islands)
    if n_pop < 2 or n_iter < 1 or I < 1 or n_pop % I or n_pop // I < 2:
        raise ValueError("woa needs n_pop >= 2, n_iter >= 1 and n_pop a multiple of islands "
                         "with >= 2 whales per island")
    lo, hi, imask = _bounds(bounds, B, integer)
    slo, shi = lo - 0.5 * imask, hi + 0.5 * imask   # search box (integer cells of width 1)
    shi = np.where(imask, np.nextafter(shi, slo), shi)
    ev = _Evaluator(f, batch is not None, lo, hi, imask)
    rngs = _rngs(seed, batch)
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

    def __init__(self, lo: np.ndarray, hi: np.ndarray, imask: np.ndarray, ev: _Evaluator):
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


def differential_evolution(
    f: Callable,
    bounds: Any,
    *,
    n_pop: int = 200,
    n_iter: int = 100,
    seed: Any = None,
    integer: Any = None,
    batch: int | None = None,
    strategy: str = "best1bin",
    polish: bool = False,
) -> OptimizeResult:
    """Baseline: :func:`scipy.optimize.differential_evolution` with ``vectorized=True``, one
    run per problem, behind the interface of :func:`woa` (about ``n_pop * n_iter``
    evaluations; scipy's ``popsize`` is ``n_pop / dim``). Integer dimensions use scipy's
    ``integrality``. History: best value after each generation (padded with the last)."""
    from scipy.optimize import differential_evolution as sp_de

    B = 1 if batch is None else int(batch)
    lo, hi, imask = _bounds(bounds, B, integer)
    ev = _Evaluator(f, batch is not None, lo, hi, imask)
    rngs = _rngs(seed, batch)
    dim = lo.shape[1]
    popsize = max(int(round(n_pop / dim)), 2)
    xs, fs, hs = [], [], []
    for b in range(B):
        idx = np.array([b])
        trace: list[float] = []

        def fun(x: np.ndarray, idx=idx) -> np.ndarray:
            return ev(np.asarray(x, float).T[None], idx)[0]

        cb = _tracer(trace)

        r = sp_de(fun, list(zip(lo[b], hi[b], strict=True)), maxiter=max(n_iter - 1, 1),
                  popsize=popsize, seed=rngs[b], vectorized=True, updating="deferred",
                  polish=polish, tol=0.0, atol=0.0, strategy=strategy,
                  integrality=imask if imask.any() else None, callback=cb)
        h = np.full(n_iter, float(r.fun))
        h[: min(len(trace), n_iter)] = trace[:n_iter]
        xs.append(np.asarray(r.x, float))
        fs.append(float(r.fun))
        hs.append(h)
    res = OptimizeResult(x=np.array(xs), fun=np.array(fs), history=np.array(hs),
                         n_evals=ev.n.copy(), method="de")
    return res if batch is not None else res[0]


def _tracer(trace: list[float]) -> Callable:
    def callback(intermediate_result: Any) -> None:
        trace.append(float(intermediate_result.fun))

    return callback


def polish(
    f: Callable,
    result: OptimizeResult,
    bounds: Any,
    *,
    integer: Any = None,
    batch: int | None = None,
    method: str = "L-BFGS-B",
    maxfev: int = 600,
    rel_step: float = 1e-6,
    n_starts: int = 4,
    kicks: int = 0,
    kick_size: float = 0.15,
    seed: Any = None,
    finish_maxfev: int = 0,
) -> OptimizeResult:
    """Local refinement of each problem's best solution with :func:`scipy.optimize.minimize`
    in the bounds (integer dimensions held at their value). ``"L-BFGS-B"`` gets the objective
    and a forward-difference gradient (step ``rel_step`` times the bound width) from one
    vectorised call of dim + 1 points; ``"Nelder-Mead"`` uses scalar calls. The refined point
    replaces the start only if it is better; ``n_evals`` and ``history`` include the polish.
    Up to ``n_starts`` distinct starting points are polished: the best solution, then the
    best of ``result.starts_x`` (island bests, the best point at each value of an integer
    dimension such as gamma's categories); the best outcome is kept."""
    if method == "pattern":
        return pattern_polish(f, result, bounds, integer=integer, batch=batch,
                              n_starts=n_starts, maxfev=maxfev, kicks=kicks,
                              kick_size=kick_size, seed=seed, finish_maxfev=finish_maxfev)
    if kicks:
        raise ValueError("kicks need the 'pattern' polish")
    B = 1 if batch is None else int(batch)
    lo, hi, imask = _bounds(bounds, B, integer)
    ev = _Evaluator(f, batch is not None, lo, hi, imask)
    X0 = np.atleast_2d(np.asarray(result.x, float))
    F0 = np.atleast_1d(np.asarray(result.fun, float))
    free = ~imask
    xs, fs = X0.copy(), F0.copy()
    starts = _select_starts(result, B, n_starts)
    for b in range(B):
        for base in starts[b]:
            xr, fr = _polish_one(ev, b, base.copy(), lo, hi, free, method, maxfev, rel_step)
            if fr < fs[b]:
                xs[b], fs[b] = xr, fr
    hist = np.atleast_2d(result.history)
    hist = np.concatenate([hist, fs[:, None]], axis=1)
    n = np.atleast_1d(result.n_evals) + ev.n
    res = OptimizeResult(x=xs, fun=fs, history=hist, n_evals=n,
                         method=f"{result.method}+polish")
    return res if batch is not None else res[0]


def _polish_one(ev: _Evaluator, b: int, base: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                free: np.ndarray, method: str, maxfev: int, rel_step: float
                ) -> tuple[np.ndarray, float]:
    """Polish problem ``b`` from ``base`` (free dimensions only); returns (x, f)."""
    from scipy.optimize import minimize

    idx = np.array([b])
    span = np.maximum(hi[b, free] - lo[b, free], 1e-12)
    # optimise u in [0, 1]^d (the scaled free dimensions), well-conditioned for L-BFGS-B
    u0 = np.clip((base[free] - lo[b, free]) / span, 0.0, 1.0)
    d = int(free.sum())

    def full(U: np.ndarray) -> np.ndarray:
        Xf = np.broadcast_to(base, U.shape[:-1] + base.shape).copy()
        Xf[..., free] = lo[b, free] + np.clip(U, 0.0, 1.0) * span
        return Xf

    if method == "L-BFGS-B":
        def fg(u: np.ndarray) -> tuple[float, np.ndarray]:
            steps = np.where(u + rel_step <= 1.0, rel_step, -rel_step)
            U = np.repeat(u[None], d + 1, axis=0)
            U[1 + np.arange(d), np.arange(d)] += steps
            vals = ev(full(U)[None], idx)[0]
            if not np.isfinite(vals[0]):
                return 1e300, np.zeros(d)
            g = np.where(np.isfinite(vals[1:]), (vals[1:] - vals[0]) / steps, 0.0)
            return float(vals[0]), g

        r = minimize(fg, u0, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * d,
                     options={"maxfun": max(maxfev // (d + 1), 2)})
    elif method == "Nelder-Mead":
        def f1(u: np.ndarray) -> float:
            return float(ev(full(u[None])[None], idx)[0, 0])

        r = minimize(f1, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * d,
                     options={"maxfev": maxfev, "xatol": 1e-6, "fatol": 1e-9,
                              "initial_simplex": _simplex(u0)})
    else:
        raise ValueError(f"unknown polish method {method!r}; use 'L-BFGS-B' or 'Nelder-Mead'")
    xr = full(np.asarray(r.x, float)[None])[0]
    return xr, float(ev(xr[None, None], idx)[0, 0])


def _select_starts(result: OptimizeResult, B: int, n_starts: int) -> list[list[np.ndarray]]:
    """Up to ``n_starts`` distinct starting points per problem: the best solution, then the
    best of ``result.starts_x`` in order of their objective value."""
    X0 = np.atleast_2d(np.asarray(result.x, float))
    starts = [[X0[b]] for b in range(B)]
    if result.starts_x is not None and n_starts > 1:
        sx = np.asarray(result.starts_x, float).reshape(B, -1, X0.shape[1])
        sf = np.asarray(result.starts_fun, float).reshape(B, -1)
        for b in range(B):
            for i in np.argsort(sf[b], kind="stable"):
                if len(starts[b]) >= n_starts:
                    break
                if np.isfinite(sf[b, i]) and not any(
                        np.allclose(sx[b, i], s0, rtol=0, atol=1e-9) for s0 in starts[b]):
                    starts[b].append(sx[b, i])
    return starts


def pattern_polish(
    f: Callable,
    result: OptimizeResult,
    bounds: Any,
    *,
    integer: Any = None,
    batch: int | None = None,
    n_starts: int = 8,
    maxfev: int = 1500,
    step: float = 0.1,
    min_step: float = 1e-4,
    extra_starts: Any = None,
    kicks: int = 0,
    kick_size: float = 0.15,
    seed: Any = None,
    finish_maxfev: int = 0,
) -> OptimizeResult:
    """Bounded pattern search from several starting points of every problem, all in lockstep.

    Every start (chosen as in :func:`polish`, plus ``extra_starts`` (B, E, dim) if given) is
    refined by a compass search with a pattern move, in coordinates scaled to [0, 1] by the
    bounds: each iteration probes ``x +- h e_i`` for every continuous dimension, ``x +- 1``
    for every integer dimension (clipped to the bounds) and, after a successful move ``d``, the
    point ``x + d``; the best probe replaces ``x`` if it is better (then ``h`` doubles, up to
    ``step``), otherwise ``h`` halves. A start stops when ``h < min_step`` or after ``maxfev``
    evaluations. The probes of all active starts of all problems form one objective call per
    iteration (``f(X)`` with ``X`` of shape (B, K, dim)): a batch of problems is polished with
    a few hundred vectorised calls instead of one optimiser run per problem and start (problems
    with fewer active starts are padded; padding is not counted in ``n_evals``, so a problem's
    result and count do not depend on the batch it is in).

    ``kicks`` rounds of restarts follow (iterated local search): each round searches again
    from ``n_starts`` points drawn around each problem's best so far (scaled normal steps of
    ``kick_size``; an integer dimension takes a random value with probability 1/2), with one
    random stream per problem from ``seed``. With ``finish_maxfev > 0`` the best point of each
    problem is finally refined by bounded L-BFGS-B (scipy, forward-difference gradients from
    one vectorised call of dim + 1 points, integer dimensions held), which converges faster
    than the compass steps in narrow curved valleys. ``n_evals`` counts every evaluated point;
    the best point found (or the start, if nothing was better) is returned."""
    B = 1 if batch is None else int(batch)
    lo, hi, imask = _bounds(bounds, B, integer)
    ev = _Evaluator(f, batch is not None, lo, hi, imask)
    X0 = np.atleast_2d(np.asarray(result.x, float))
    F0 = np.atleast_1d(np.asarray(result.fun, float)).copy()
    dim = X0.shape[1]
    starts = _select_starts(result, B, n_starts)
    if extra_starts is not None:
        ex = np.asarray(extra_starts, float).reshape(B, -1, dim)
        starts = [sb + list(ex[b]) for b, sb in enumerate(starts)]
    S = max(len(s) for s in starts)
    X = np.empty((B, S, dim))
    active = np.zeros((B, S), bool)
    for b, sb in enumerate(starts):
        X[b, :len(sb)] = sb
        X[b, len(sb):] = sb[0]
        active[b, :len(sb)] = True
    free = np.flatnonzero(~imask)
    ints = np.flatnonzero(imask)
    span = np.maximum(hi - lo, 1e-300)
    nf, ni = len(free), len(ints)
    # probes: +-h along each continuous dimension, +-1 along each integer one, pattern move
    E = np.zeros((2 * nf + 2 * ni + 1, dim))
    E[2 * np.arange(nf), free] = 1.0
    E[2 * np.arange(nf) + 1, free] = -1.0
    E[2 * nf + 2 * np.arange(ni), ints] = 1.0
    E[2 * nf + 2 * np.arange(ni) + 1, ints] = -1.0
    Kp = E.shape[0]
    Ec = E * ~imask                                            # continuous part (scaled)
    Ei = E * imask                                             # integer part (values)

    def search(X: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pattern search from X (B, S, dim) for the active starts; returns (X, F)."""
        S = X.shape[1]
        X = ev.decode(X)
        U = (X - lo[:, None, :]) / span[:, None, :]
        U[..., ints] = X[..., ints]                            # integer dims hold values
        F = np.full((B, S), np.inf)
        F[active] = ev(X)[active]
        h = np.full((B, S), float(step))
        D = np.zeros((B, S, dim))
        used = np.zeros((B, S), np.int64)
        while True:
            active &= (h >= min_step) & (used + Kp <= maxfev)
            rows = np.flatnonzero(active.any(axis=1))
            if len(rows) == 0:
                break
            cnt = active[rows].sum(axis=1)
            M = int(cnt.max())
            order = np.argsort(~active[rows], axis=1, kind="stable")[:, :M]   # (R, M)
            valid = np.arange(M)[None, :] < cnt[:, None]
            Ur = np.take_along_axis(U[rows], order[..., None], axis=1)        # (R, M, dim)
            hr = np.take_along_axis(h[rows], order, axis=1)
            Dr = np.take_along_axis(D[rows], order[..., None], axis=1)
            Up = Ur[:, :, None, :] + hr[..., None, None] * Ec + Ei            # (R, M, Kp, dim)
            Up[:, :, -1, :] = Ur + Dr
            Up[..., free] = np.clip(Up[..., free], 0.0, 1.0)
            Up[..., ints] = np.clip(Up[..., ints], lo[rows][:, None, None, ints],
                                    hi[rows][:, None, None, ints])
            Xp = Up.copy()
            Xp[..., free] = lo[rows][:, None, None, free] + Up[..., free] * \
                span[rows][:, None, None, free]
            R = len(rows)
            vals = ev(Xp.reshape(R, M * Kp, dim), rows).reshape(R, M, Kp)
            ev.n[rows] -= (M - cnt) * Kp      # padding slots: not this problem's evaluations
            k = np.argmin(vals, axis=2)
            fb = np.take_along_axis(vals, k[..., None], axis=2)[..., 0]
            ub = np.take_along_axis(Up, k[..., None, None], axis=2)[:, :, 0]
            r_s = np.repeat(rows[:, None], M, axis=1)[valid]
            o_s = order[valid]
            ok = fb[valid] < F[r_s, o_s]
            D[r_s, o_s] = np.where(ok[:, None], ub[valid] - U[r_s, o_s], 0.0)
            D[r_s[:, None], o_s[:, None], ints[None, :]] = 0.0
            U[r_s, o_s] = np.where(ok[:, None], ub[valid], U[r_s, o_s])
            F[r_s, o_s] = np.where(ok, fb[valid], F[r_s, o_s])
            h[r_s, o_s] = np.where(ok, np.minimum(2.0 * hr[valid], step), 0.5 * hr[valid])
            used[r_s, o_s] += Kp
        Xf = U.copy()
        Xf[..., free] = lo[:, None, free] + U[..., free] * span[:, None, free]
        return Xf, F

    Xf, F = search(X, active)
    if finish_maxfev > 0:
        Xf, F = _lockstep_bfgs(ev, Xf, F, lo, hi, imask, finish_maxfev)
    g = np.argmin(F, axis=1)
    rows = np.arange(B)
    bx, bf = Xf[rows, g], F[rows, g]
    if kicks > 0:
        rngs = _rngs(seed, batch)
        J = max(int(n_starts), 1)
        for _ in range(int(kicks)):
            Z = np.stack([r.standard_normal((J, dim)) for r in rngs])
            Uk = (bx - lo)[:, None, :] / span[:, None, :] + kick_size * Z
            Xk = lo[:, None, :] + np.clip(Uk, 0.0, 1.0) * span[:, None, :]
            if ni:
                W = np.stack([r.random((J, 2 * ni)) for r in rngs])
                lev = lo[:, None, ints] + np.floor(W[..., ni:] * (hi - lo + 1)[:, None, ints])
                Xk[..., ints] = np.where(W[..., :ni] < 0.5, lev, bx[:, None, ints])
            Xf, F = search(Xk, np.ones((B, J), bool))
            if finish_maxfev > 0:
                Xf, F = _lockstep_bfgs(ev, Xf, F, lo, hi, imask, finish_maxfev)
            g = np.argmin(F, axis=1)
            better = F[rows, g] < bf
            bx[better], bf[better] = Xf[rows, g][better], F[rows, g][better]
    fs, xs = F0.copy(), X0.copy()
    better = bf < F0
    xs[better], fs[better] = bx[better], bf[better]
    hist = np.atleast_2d(result.history)
    hist = np.concatenate([hist, fs[:, None]], axis=1)
    n = np.atleast_1d(result.n_evals) + ev.n
    res = OptimizeResult(x=xs, fun=fs, history=hist, n_evals=n,
                         method=f"{result.method}+polish")
    return res if batch is not None else res[0]

def _lockstep_bfgs(ev: _Evaluator, X: np.ndarray, F: np.ndarray, lo: np.ndarray,
                   hi: np.ndarray, imask: np.ndarray, maxfev: int, rel_step: float = 1e-6,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Projected BFGS from every point X (B, S, dim) with values F (B, S), all in lockstep.

    In coordinates scaled to [0, 1] by the bounds (integer dimensions held): forward-difference
    gradients (step ``rel_step``, backwards at the upper bound) from one call of dim points per
    start, the direction -H g with components pushing out of the box dropped, and a line
    search of 7 step lengths (1 to 1e-3; along -g scaled to a longest step of 0.1 while H is
    the identity) in one call; H is the BFGS inverse-Hessian estimate
    (reset to the identity when a step fails; a failure from the identity ends the start).
    Each start ends after ``maxfev`` evaluations. Returns the refined (X, F)."""
    B, S, dim = X.shape
    free = np.flatnonzero(~imask)
    d = len(free)
    span = np.maximum(hi - lo, 1e-300)[:, None, free]                 # (B, 1, d)
    U = (X[..., free] - lo[:, None, free]) / span
    X = X.copy()
    F = F.copy()
    alpha = np.array([1.0, 0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3])
    H = np.broadcast_to(np.eye(d), (B, S, d, d)).copy()
    ident = np.ones((B, S), bool)
    used = np.zeros((B, S), np.int64)
    active = np.isfinite(F)
    eye = np.eye(d)

    def full(Ur: np.ndarray, rows: np.ndarray, base: np.ndarray) -> np.ndarray:
        Xr = np.broadcast_to(base[:, :, None, :], Ur.shape[:3] + (dim,)).copy()
        Xr[..., free] = lo[rows][:, None, None, free] + Ur * span[rows][:, :, None, :]
        return Xr

    def call(points: np.ndarray, act: np.ndarray) -> tuple:
        """Evaluate points (B, S, k, d) of the active starts: compacted per problem."""
        rows = np.flatnonzero(act.any(axis=1))
        cnt = act[rows].sum(axis=1)
        M = int(cnt.max())
        order = np.argsort(~act[rows], axis=1, kind="stable")[:, :M]
        valid = np.arange(M)[None, :] < cnt[:, None]
        P = np.take_along_axis(points[rows], order[..., None, None], axis=1)
        base = np.take_along_axis(X[rows], order[..., None], axis=1)
        k = P.shape[2]
        vals = ev(full(P, rows, base).reshape(len(rows), M * k, dim), rows).reshape(
            len(rows), M, k)
        ev.n[rows] -= (M - cnt) * k           # padding slots are not counted
        out = np.full(points.shape[:3], np.inf)
        r_s = np.repeat(rows[:, None], M, axis=1)[valid]
        out[r_s, order[valid]] = vals[valid]
        used[r_s, order[valid]] += k
        return out

    def gradient(act: np.ndarray) -> np.ndarray:
        h = np.where(U + rel_step <= 1.0, rel_step, -rel_step)        # (B, S, d)
        P = U[:, :, None, :] + h[:, :, None, :] * eye                   # (B, S, d, d)
        vals = call(P, act)
        with np.errstate(invalid="ignore"):
            g = (vals - F[..., None]) / h
        return np.where(np.isfinite(g), g, 0.0)

    if d == 0 or not active.any():
        return X, F
    G = gradient(active)
    while True:
        active &= used + len(alpha) + d <= maxfev
        if not active.any():
            break
        p = -np.einsum("bsij,bsj->bsi", H, G)
        p = np.where(((U <= 0.0) & (p < 0)) | ((U >= 1.0) & (p > 0)), 0.0, p)
        pmax = np.abs(p).max(axis=-1)
        active &= pmax > 1e-12
        # from the identity (no curvature known yet): longest step 0.1 of the box
        p = np.where(ident[..., None], p * (0.1 / np.maximum(pmax, 1e-300))[..., None], p)
        if not active.any():
            break
        P = np.clip(U[:, :, None, :] + alpha[:, None] * p[:, :, None, :], 0.0, 1.0)
        vals = call(P, active)
        k = np.argmin(vals, axis=2)
        fb = np.take_along_axis(vals, k[..., None], axis=2)[..., 0]
        ok = active & (fb < F)
        fail = active & ~ok
        active &= ~(fail & ident)                   # no progress along -g: converged
        H[fail] = eye
        ident |= fail
        if not ok.any():
            continue
        Un = np.take_along_axis(P, k[..., None, None], axis=2)[:, :, 0]
        s = np.where(ok[..., None], Un - U, 0.0)
        U = np.where(ok[..., None], Un, U)
        F = np.where(ok, fb, F)
        Gn = gradient(ok)
        y = Gn - G
        G = np.where(ok[..., None], Gn, G)
        sy = (s * y).sum(-1)
        upd = ok & (sy > 1e-12)
        if upd.any():
            rho = np.where(upd, 1.0 / np.where(upd, sy, 1.0), 0.0)
            first = upd & ident
            yy = np.maximum((y * y).sum(-1), 1e-300)
            H[first] = eye * (sy[first] / yy[first])[:, None, None]
            V = eye - rho[..., None, None] * s[..., :, None] * y[..., None, :]
            Hn = V @ H @ np.swapaxes(V, -1, -2) + rho[..., None, None] * s[..., :, None] * \
                s[..., None, :]
            H = np.where(upd[..., None, None], Hn, H)
            ident &= ~upd
    X[..., free] = lo[:, None, free] + U * span
    return X, F


def _simplex(u0: np.ndarray, size: float = 0.05) -> np.ndarray:
    d = len(u0)
    S = np.repeat(u0[None], d + 1, axis=0)
    for i in range(d):
        S[i + 1, i] += size if u0[i] + size <= 1.0 else -size
    return S


METHODS = ("woa", "woa+polish", "de", "de+polish")
"""Optimisers :func:`minimize` offers."""


def minimize(
    f: Callable,
    bounds: Any,
    *,
    method: str = "woa",
    n_pop: int = 200,
    n_iter: int = 100,
    seed: Any = None,
    integer: Any = None,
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
    """Minimise with ``method`` in :data:`METHODS` (``"+polish"`` adds :func:`polish`, by
    default the lockstep :func:`pattern_polish` with ``polish_kicks`` restart rounds and a
    lockstep BFGS of ``polish_finish`` evaluations per start; its random stream is a child of
    ``seed``); ``greedy`` and ``islands`` are passed to :func:`woa`."""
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
