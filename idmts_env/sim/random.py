"""The compiled kernels' random numbers: one splitmix64 generator per environment (or stream).

A generator's state is one uint64 entry of an array, so that every compiled environment is
deterministic per seed, independent of numba's global random state, and can be copied with
its state (the rollout references do). The functions inline into the kernels.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, inline="always", error_model="numpy")
def next_u64(rng, e):  # pragma: no cover - compiled
    """splitmix64 (Steele, Lea & Flood 2014): advance ``rng[e]`` and return 64 random bits."""
    z = rng[e] + _GOLDEN
    rng[e] = z
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True, inline="always", error_model="numpy")
def uniform(rng, e):  # pragma: no cover - compiled
    """Uniform draw in [0, 1) from the top 53 bits of ``rng[e]``'s next output."""
    return np.float64(np.int64(next_u64(rng, e) >> np.uint64(11))) * (1.0 / 9007199254740992.0)


@nb.njit(cache=True, inline="always", error_model="numpy")
def normal(rng, e):  # pragma: no cover - compiled
    """Standard normal draw (Box-Muller, one of the pair)."""
    u1 = 1.0 - uniform(rng, e)
    u2 = uniform(rng, e)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


@nb.njit(cache=True, inline="always", error_model="numpy")
def randint(rng, e, n):  # pragma: no cover - compiled
    """Uniform integer in [0, n)."""
    return min(np.int64(uniform(rng, e) * n), n - 1)


def seed_states(seed: int, n: int = 1) -> np.ndarray:
    """Generator states of an environment seeded with ``seed``.

    Parameters
    ----------
    seed : int
        Any non-negative integer.
    n : int
        Streams of the environment.

    Returns
    -------
    numpy.ndarray
        ``n`` splitmix64 states (uint64, from ``numpy.random.SeedSequence``).

    Examples
    --------
    >>> seed_states(7, 2).shape
    (2,)
    """
    return np.random.SeedSequence(int(seed)).generate_state(n, np.uint64)


def seed_state(seed: int) -> np.uint64:
    """The first state of ``seed_states(seed)``: one generator's.

    Parameters
    ----------
    seed : int
        Any non-negative integer.

    Returns
    -------
    numpy.uint64
    """
    return seed_states(seed, 1)[0]


__all__ = ["next_u64", "normal", "randint", "seed_state", "seed_states", "uniform"]
