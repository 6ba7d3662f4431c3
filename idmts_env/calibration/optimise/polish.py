"""Local polish of optimiser results: a lockstep pattern search and scipy's local methods.

``pattern_polish`` (the default) refines several starting points of every problem of a
batch in lockstep, one objective call per iteration, optionally followed by a lockstep
projected BFGS; ``polish`` dispatches to it or to a per-problem
``scipy.optimize.minimize`` (``"L-BFGS-B"``, ``"Nelder-Mead"``). Both search in coordinates
scaled to [0, 1] by the bounds and keep integer dimensions on integers.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .problem import Evaluator, OptimizeResult, SeedLike, make_rngs, parse_bounds

POLISH_METHODS: tuple[str, ...] = ("pattern", "L-BFGS-B", "Nelder-Mead")
"""Local searches ``polish`` offers."""


def polish(
    f: Callable,
    result: OptimizeResult,
    bounds: ArrayLike,
    *,
    integer: ArrayLike | None = None,
    batch: int | None = None,
    method: str = "L-BFGS-B",
    maxfev: int = 600,
    rel_step: float = 1e-6,
    n_starts: int = 4,
    kicks: int = 0,
    kick_size: float = 0.15,
    seed: SeedLike = None,
    finish_maxfev: int = 0,
) -> OptimizeResult:
    """Refine each problem's best solution locally, from several starting points.

    ``"pattern"`` is ``pattern_polish``. Otherwise ``scipy.optimize.minimize`` runs in
    the bounds, per problem and start, with integer dimensions held at their value:
    ``"L-BFGS-B"`` gets the objective and a forward-difference gradient (step ``rel_step``
    times the bound width) from one vectorised call of dim + 1 points; ``"Nelder-Mead"`` uses
    scalar calls. Up to ``n_starts`` distinct starting points are polished: the best solution,
    then the best of ``result.starts_x`` (island bests, the best point at each value of an
    integer dimension such as gamma's categories). The best outcome replaces the start only if
    it is better; ``n_evals`` and ``history`` include the polish.

    Parameters
    ----------
    f : callable
        Vectorised objective (see ``idmts_env.calibration.optimise.problem``).
    result : OptimizeResult
        The result to refine.
    bounds : array_like
        (dim, 2) or (B, dim, 2) lower and upper bounds.
    integer : array_like of bool or None
        (dim,) True for integer dimensions.
    batch : int or None
        Number of problems (None: one unbatched problem).
    method : str
        One of ``POLISH_METHODS``.
    maxfev : int
        Objective evaluations per start (dimensionless).
    rel_step : float
        L-BFGS-B finite-difference step, share of each bound's width (dimensionless).
    n_starts : int
        Distinct starting points per problem (dimensionless).
    kicks : int
        ``"pattern"`` only: restart rounds (see ``pattern_polish``).
    kick_size : float
        ``"pattern"`` only: scale of the restart draws, share of each bound's width
        (dimensionless).
    seed : int, SeedSequence, Generator, sequence of them, or None
        ``"pattern"`` only: seed of the restart draws.
    finish_maxfev : int
        ``"pattern"`` only: evaluations of the final lockstep BFGS per start.

    Returns
    -------
    OptimizeResult
        The refined result, method ``result.method + "+polish"``.

    Raises
    ------
    ValueError
        For an unknown method, or ``kicks`` with a method other than ``"pattern"``.
    """
    if method == "pattern":
        return pattern_polish(f, result, bounds, integer=integer, batch=batch,
                              n_starts=n_starts, maxfev=maxfev, kicks=kicks,
                              kick_size=kick_size, seed=seed, finish_maxfev=finish_maxfev)
    if kicks:
        raise ValueError("kicks need the 'pattern' polish")
    B = 1 if batch is None else int(batch)
    lo, hi, imask = parse_bounds(bounds, B, integer)
    ev = Evaluator(f, batch is not None, lo, hi, imask)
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


def _polish_one(ev: Evaluator, b: int, base: np.ndarray, lo: np.ndarray, hi: np.ndarray,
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
    bounds: ArrayLike,
    *,
    integer: ArrayLike | None = None,
    batch: int | None = None,
    n_starts: int = 8,
    maxfev: int = 1500,
    step: float = 0.1,
    min_step: float = 1e-4,
    extra_starts: ArrayLike | None = None,
    kicks: int = 0,
    kick_size: float = 0.15,
    seed: SeedLike = None,
    finish_maxfev: int = 0,
) -> OptimizeResult:
    """Bounded pattern search from several starting points of every problem, all in lockstep.

    Every start (chosen as in ``polish``, plus ``extra_starts``) is refined by a compass
    search with a pattern move, in coordinates scaled to [0, 1] by the bounds: each iteration
    probes ``x +- h e_i`` for every continuous dimension, ``x +- 1`` for every integer
    dimension (clipped to the bounds) and, after a successful move ``d``, the point ``x + d``;
    the best probe replaces ``x`` if it is better (then ``h`` doubles, up to ``step``),
    otherwise ``h`` halves. A start stops when ``h < min_step`` or after ``maxfev``
    evaluations. The probes of all active starts of all problems form one objective call per
    iteration; problems with fewer active starts are padded, and padding is not counted in
    ``n_evals``, so a problem's result and count do not depend on the batch it is in.

    ``kicks`` rounds of restarts follow (iterated local search): each round searches again
    from ``n_starts`` points drawn around each problem's best so far (scaled normal steps of
    ``kick_size``; an integer dimension takes a random value with probability 1/2). With
    ``finish_maxfev > 0`` the points are finally refined by a lockstep projected BFGS
    (forward-difference gradients, integer dimensions held), which converges faster than the
    compass steps in narrow curved valleys.

    Parameters
    ----------
    f : callable
        Vectorised objective (see ``idmts_env.calibration.optimise.problem``).
    result : OptimizeResult
        The result to refine.
    bounds : array_like
        (dim, 2) or (B, dim, 2) lower and upper bounds.
    integer : array_like of bool or None
        (dim,) True for integer dimensions.
    batch : int or None
        Number of problems (None: one unbatched problem).
    n_starts : int
        Distinct starting points per problem, and points per restart round (dimensionless).
    maxfev : int
        Objective evaluations per start (dimensionless).
    step : float
        Initial and largest step, share of each bound's width (dimensionless).
    min_step : float
        Step below which a start stops (dimensionless).
    extra_starts : array_like or None
        (B, E, dim) further starting points.
    kicks : int
        Restart rounds around each problem's best (dimensionless).
    kick_size : float
        Scale of the restart draws, share of each bound's width (dimensionless).
    seed : int, SeedSequence, Generator, sequence of them, or None
        Seed of the restart draws, one stream per problem.
    finish_maxfev : int
        Evaluations of the final lockstep BFGS per start (0: none).

    Returns
    -------
    OptimizeResult
        The best point found, or the start if nothing was better; ``n_evals`` counts every
        evaluated point and ``history`` gains the polished value; ``starts_x`` and
        ``starts_fun`` hold the local optimum reached from every start and restart (B, S', dim)
        (other modes of the objective, which profiles start from).
    """
    B = 1 if batch is None else int(batch)
    lo, hi, imask = parse_bounds(bounds, B, integer)
    ev = Evaluator(f, batch is not None, lo, hi, imask)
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

    started = active.copy()
    Xf, F = search(X, active)
    if finish_maxfev > 0:
        Xf, F = _lockstep_bfgs(ev, Xf, F, lo, hi, imask, finish_maxfev)
    optima_x, optima_f = [Xf], [np.where(started, F, np.inf)]   # padding: no optimum
    g = np.argmin(F, axis=1)
    rows = np.arange(B)
    bx, bf = Xf[rows, g], F[rows, g]
    if kicks > 0:
        rngs = make_rngs(seed, batch)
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
            optima_x.append(Xf)
            optima_f.append(F)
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
                         method=f"{result.method}+polish",
                         starts_x=np.concatenate(optima_x, axis=1),
                         starts_fun=np.concatenate(optima_f, axis=1))
    return res if batch is not None else res[0]

def _lockstep_bfgs(ev: Evaluator, X: np.ndarray, F: np.ndarray, lo: np.ndarray,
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
    """Initial Nelder-Mead simplex around ``u0`` inside [0, 1]^d."""
    d = len(u0)
    S = np.repeat(u0[None], d + 1, axis=0)
    for i in range(d):
        S[i + 1, i] += size if u0[i] + size <= 1.0 else -size
    return S
