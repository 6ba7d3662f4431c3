"""One episode runner for every environment, learned policy and baseline.

``run_episode`` rolls a policy out for one episode and returns its ``EpisodeStats``: return,
collisions, minimum time-to-collision (s), hard-braking events, mean speed (m/s) and the
share of time in each regime (FDR/CFR/BAR), read from the shared ``info`` keys of
``idmts_env.traffic.INFO_KEYS``; the numeric per-step keys of ``EXTRA_SUM_KEYS`` are summed
and those of ``EXTRA_MEAN_KEYS`` averaged when an env reports them, and the last step's
``info`` is kept (an env's own episode totals). Learned policies act deterministically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from .traffic import SHARE_KEYS, Policy, as_policy

EXTRA_SUM_KEYS: tuple[str, ...] = ("delivered", "expired")
"""Per-step counters summed over the episode when an env reports them."""

EXTRA_MEAN_KEYS: tuple[str, ...] = ("speed_std", "mean_task_saturation", "ego_gap")
"""Per-step values averaged over the episode when an env reports them."""


class EnvPolicy:
    """A policy built for the environment it runs in, from a ``Baseline`` factory.

    ``run_episode`` binds it to its environment before the episode, so a policy that reads
    the environment's state (the foresight oracle) reads the one it acts in.

    Parameters
    ----------
    factory : Callable
        Called with the unwrapped environment; returns a callable or an object with
        ``predict``.
    """

    def __init__(self, factory: Any) -> None:
        self.factory = factory

    def bind(self, env: gym.Env) -> Policy:
        """The policy for ``env`` (``obs -> action``)."""
        return as_policy(self.factory(env.unwrapped))

    def __call__(self, obs: Any) -> Any:
        raise TypeError("an EnvPolicy acts once bound to an environment: use bind(env) or "
                        "run_episode")


@dataclass
class EpisodeStats:
    """Statistics of one episode (see the module docstring).

    Parameters
    ----------
    ret : float
        Undiscounted return.
    length : int
        Agent steps.
    collisions : float
        Collisions (count).
    min_ttc : float
        Minimum time-to-collision (s).
    hard_braking : float
        Hard-braking events (count).
    mean_speed : float
        Mean of the per-step mean speeds (m/s).
    shares : tuple of float
        Mean regime shares FDR, CFR, BAR (dimensionless).
    extra : dict
        Totals of ``EXTRA_SUM_KEYS`` and means of ``EXTRA_MEAN_KEYS``.
    trace : list of dict
        Numeric ``info`` entries of every step, when recorded.
    info : dict
        The last step's ``info`` (an env's own episode totals, e.g. ``episode_return``).
    """

    ret: float = 0.0
    length: int = 0
    collisions: float = 0.0
    min_ttc: float = math.inf
    hard_braking: float = 0.0
    mean_speed: float = math.nan
    shares: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    extra: dict[str, float] = field(default_factory=dict)
    trace: list[dict[str, float]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


def _num(x: Any) -> float | None:
    if isinstance(x, (bool, np.bool_, int, float, np.integer, np.floating)):
        return float(x)
    return None


def run_episode(env: gym.Env, policy: Policy, seed: int, record_trace: bool = False,
                frames: list[np.ndarray] | None = None, max_steps: int = 100_000
                ) -> EpisodeStats:
    """Roll out a policy for one episode.

    Parameters
    ----------
    env : gymnasium.Env
        The environment.
    policy : Callable, EnvPolicy or object with ``predict``
        ``obs -> action``; an ``EnvPolicy`` is bound to ``env`` first; an object with an
        SB3-like ``predict`` acts deterministically (``idmts_env.traffic.as_policy``).
    seed : int
        Seed of ``env.reset``.
    record_trace : bool
        Keep the numeric ``info`` entries of every step in ``EpisodeStats.trace``.
    frames : list or None
        Append ``env.render()`` of every step to it.
    max_steps : int
        Cap on the episode length (agent steps).

    Returns
    -------
    EpisodeStats
        The episode's statistics.
    """
    policy = policy.bind(env) if isinstance(policy, EnvPolicy) else as_policy(policy)
    obs, info = env.reset(seed=seed)
    if callable(getattr(policy, "reset", None)):
        policy.reset()                # a recurrent policy's state starts afresh
    st = EpisodeStats()
    speeds: list[float] = []
    shares: list[tuple[float, ...]] = []
    sums = dict.fromkeys(EXTRA_SUM_KEYS + EXTRA_MEAN_KEYS, 0.0)
    seen: set[str] = set()
    if frames is not None:
        frames.append(env.render())
    for _ in range(max_steps):
        action = policy(obs)
        obs, reward, term, trunc, info = env.step(action)
        st.ret += float(reward)
        st.length += 1
        c = _num(info.get("collisions"))
        if c is not None:
            st.collisions += c
        ttc = _num(info.get("min_ttc"))
        if ttc is not None and ttc < st.min_ttc:
            st.min_ttc = ttc
        hb = _num(info.get("hard_braking"))
        if hb is not None:
            st.hard_braking += hb
        sp = _num(info.get("mean_speed"))
        if sp is not None:
            speeds.append(sp)
        if all(key in info for key in SHARE_KEYS):
            shares.append(tuple(float(info[key]) for key in SHARE_KEYS))
        for key in EXTRA_SUM_KEYS + EXTRA_MEAN_KEYS:
            val = _num(info.get(key))
            if val is not None:
                sums[key] += val
                seen.add(key)
        if record_trace:
            row = {"step": float(st.length), "reward": float(reward)}
            for key, val in info.items():
                v = _num(val)
                if v is not None:
                    row[key] = v
            st.trace.append(row)
        if frames is not None:
            frames.append(env.render())
        if term or trunc:
            break
    if speeds:
        st.mean_speed = float(np.mean(speeds))
    if shares:
        st.shares = tuple(float(x) for x in np.nanmean(np.array(shares), axis=0))
    st.extra = {k: sums[k] / (st.length if k in EXTRA_MEAN_KEYS else 1) for k in seen}
    st.info = info
    return st


__all__ = ["EXTRA_MEAN_KEYS", "EXTRA_SUM_KEYS", "EnvPolicy", "EpisodeStats", "run_episode"]
