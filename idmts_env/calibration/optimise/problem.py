"""What every optimiser shares: the result type, seeding, bounds and the counting evaluator.

Every optimiser of ``idmts_env.calibration`` minimises a *vectorised* objective: the whole
population is evaluated in one call. Two calling conventions:

* one problem: ``f(X)`` with ``X`` of shape (K, dim) returns (K,);
* a batch of B independent problems advanced in lockstep (``batch=B``): ``f(X)`` with ``X``
  of shape (B, K, dim) returns (B, K); optimisers that work on some of the problems call
  ``f(X, index=idx)`` with ``X`` of shape (len(idx), K, dim) for the problems ``idx``.

Each problem has its own random stream (one seed per problem), so a problem's result does not
depend on which other problems share its batch. Integer dimensions (e.g. IDMTS's gamma in
{1, 2, 3, 4}) are evaluated rounded to the nearest integer and clipped to their bounds.
Non-finite objective values count as +inf.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

SeedLike = (int | np.random.SeedSequence | np.random.Generator | None
            | Sequence[int | np.random.SeedSequence | np.random.Generator])
"""A seed: an int, SeedSequence or Generator, or with a batch one of them per problem."""


@dataclass
class OptimizeResult:
    """Result of a minimisation (batched results carry a leading problem axis B).

    Attributes
    ----------
    x : numpy.ndarray
        Best solution, (dim,) or (B, dim); integer dimensions rounded.
    fun : float or numpy.ndarray
        Best objective value, float or (B,).
    history : numpy.ndarray
        Best value so far after each iteration, (n_iter,) or (B, n_iter).
    n_evals : int or numpy.ndarray
        Objective evaluations per problem, int or (B,).
    method : str
        What ran: ``"woa"``, ``"de"``, ``"woa+polish"``, ...
    starts_x : numpy.ndarray or None
        (B, S, dim): further good points (best of each island, best at each value of a single
        integer dimension), the starting points of ``idmts_env.calibration.optimise.polish.polish``.
    starts_fun : numpy.ndarray or None
        (B, S): objective values of ``starts_x``.
    """

    x: np.ndarray
    fun: float | np.ndarray
    history: np.ndarray
    n_evals: int | np.ndarray
    method: str
    starts_x: np.ndarray | None = None
    starts_fun: np.ndarray | None = None

    def __getitem__(self, b: int) -> OptimizeResult:
        """The result of problem ``b`` of a batched run.

        Parameters
        ----------
        b : int
            Problem index.

        Returns
        -------
        OptimizeResult
            The unbatched result of that problem.
        """
        return OptimizeResult(x=self.x[b], fun=float(self.fun[b]), history=self.history[b],
                              n_evals=int(np.broadcast_to(self.n_evals, self.fun.shape)[b]),
                              method=self.method,
                              starts_x=None if self.starts_x is None else self.starts_x[b:b + 1],
                              starts_fun=None if self.starts_fun is None
                              else self.starts_fun[b:b + 1])


def make_rngs(seed: SeedLike, batch: int | None) -> list[np.random.Generator]:
    """One random generator per problem.

    Parameters
    ----------
    seed : int, SeedSequence, Generator, sequence of them, or None
        With a sequence, one entry per problem; otherwise spawned into one stream per problem.
    batch : int or None
        Number of problems (None: a single unbatched problem).

    Returns
    -------
    list of numpy.random.Generator
        ``batch`` generators (one without a batch).

    Raises
    ------
    ValueError
        If a sequence of seeds has the wrong length.
    """
    n = 1 if batch is None else batch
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


def child_seeds(seed: SeedLike, batch: int | None, key: int) -> SeedLike:
    """Independent seeds for a later stage of a run seeded with ``seed``.

    Parameters
    ----------
    seed : int, SeedSequence, Generator, sequence of them, or None
        The run's seed (one per problem with ``batch``).
    batch : int or None
        Number of problems (None: one problem).
    key : int
        Appended to the spawn key of every SeedSequence, naming the stage.

    Returns
    -------
    SeedSequence, Generator or list of them
        One seed per problem with ``batch``, else one seed; a Generator is passed through.
    """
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


def parse_bounds(bounds: ArrayLike, batch: int, integer: ArrayLike | None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower and upper bounds per problem and the mask of integer dimensions.

    Parameters
    ----------
    bounds : array_like
        (dim, 2) shared by all problems, or (batch, dim, 2).
    batch : int
        Number of problems.
    integer : array_like of bool or None
        (dim,) True for integer dimensions; None: all continuous.

    Returns
    -------
    lo, hi : numpy.ndarray
        (batch, dim) lower and upper bounds.
    imask : numpy.ndarray
        (dim,) bool mask of integer dimensions.

    Raises
    ------
    ValueError
        For a wrong shape or non-finite bounds or a lower bound above the upper one.
    """
    B = batch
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


class Evaluator:
    """Rounds integer dimensions, calls the objective and counts evaluations per problem.

    Parameters
    ----------
    f : callable
        The vectorised objective (see the module's calling conventions).
    batched : bool
        Whether ``f`` takes (B, K, dim) arrays (else (K, dim) for one problem).
    lo, hi : numpy.ndarray
        (B, dim) bounds.
    imask : numpy.ndarray
        (dim,) bool mask of integer dimensions.
    """

    def __init__(self, f: Callable, batched: bool, lo: np.ndarray, hi: np.ndarray,
                 imask: np.ndarray):
        self.f, self.batched, self.lo, self.hi, self.imask = f, batched, lo, hi, imask
        self.n = np.zeros(lo.shape[0], np.int64)

    def decode(self, X: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        """Positions with integer dimensions rounded and clipped to their bounds.

        Parameters
        ----------
        X : numpy.ndarray
            (B, K, dim) positions, or (len(index), K, dim).
        index : numpy.ndarray or None
            The problems the rows of ``X`` belong to (None: all).

        Returns
        -------
        numpy.ndarray
            The decoded positions (``X`` itself when no dimension is integer).
        """
        if not self.imask.any():
            return X
        X = X.copy()
        lo = self.lo if index is None else self.lo[index]
        hi = self.hi if index is None else self.hi[index]
        m = self.imask
        X[..., m] = np.clip(np.rint(X[..., m]), lo[:, None, m], hi[:, None, m])
        return X

    def __call__(self, X: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        """Objective values of the decoded positions; counts the evaluations.

        Parameters
        ----------
        X : numpy.ndarray
            (B, K, dim) positions, or (len(index), K, dim).
        index : numpy.ndarray or None
            The problems the rows of ``X`` belong to (None: all).

        Returns
        -------
        numpy.ndarray
            (B, K) objective values, non-finite ones as +inf.
        """
        Xd = self.decode(X, index)
        if self.batched:
            out = self.f(Xd) if index is None else self.f(Xd, index=index)
        else:
            out = np.asarray(self.f(Xd[0]))[None]
        out = np.asarray(out, dtype=float).reshape(X.shape[:2])
        self.n[slice(None) if index is None else index] += X.shape[1]
        return np.where(np.isfinite(out), out, np.inf)
