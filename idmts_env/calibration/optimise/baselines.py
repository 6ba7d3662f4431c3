"""Baseline optimisers behind the interface of ``idmts_env.calibration.optimise.woa.woa``.

``differential_evolution`` wraps scipy's differential evolution (one run per problem of a
batch) for comparisons with the Whale Optimization Algorithm.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .problem import Evaluator, OptimizeResult, SeedLike, make_rngs, parse_bounds


def differential_evolution(
    f: Callable,
    bounds: ArrayLike,
    *,
    n_pop: int = 200,
    n_iter: int = 100,
    seed: SeedLike = None,
    integer: ArrayLike | None = None,
    batch: int | None = None,
    strategy: str = "best1bin",
    polish: bool = False,
) -> OptimizeResult:
    """Minimise ``f`` with scipy's differential evolution, one run per problem.

    ``scipy.optimize.differential_evolution`` runs with ``vectorized=True`` (about
    ``n_pop * n_iter`` evaluations; scipy's ``popsize`` is ``n_pop / dim``); integer dimensions
    use scipy's ``integrality``.

    Parameters
    ----------
    f : callable
        Vectorised objective (see ``idmts_env.calibration.optimise.problem``).
    bounds : array_like
        (dim, 2) or (B, dim, 2) lower and upper bounds.
    n_pop : int
        Population size (dimensionless).
    n_iter : int
        Generations, the first being the initial population (dimensionless).
    seed : int, SeedSequence, Generator, sequence of them, or None
        Seed; with ``batch`` one per problem.
    integer : array_like of bool or None
        (dim,) True for integer dimensions.
    batch : int or None
        Number of problems (None: ``f`` is one unbatched problem).
    strategy : str
        scipy's mutation strategy.
    polish : bool
        Whether scipy polishes the result with L-BFGS-B.

    Returns
    -------
    OptimizeResult
        ``history`` is the best value after each generation, padded with the last.
    """
    from scipy.optimize import differential_evolution as sp_de

    B = 1 if batch is None else int(batch)
    lo, hi, imask = parse_bounds(bounds, B, integer)
    ev = Evaluator(f, batch is not None, lo, hi, imask)
    rngs = make_rngs(seed, batch)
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
    """A scipy callback appending the best value of each generation to ``trace``."""
    def callback(intermediate_result: object) -> None:
        trace.append(float(intermediate_result.fun))

    return callback
