"""The compiled rules, the clairvoyant rollout and the present-state planner of the workload
env's baselines."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .kernel import (
    DT,
    IDONE,
    IK,
    INP,
    IPAIR,
    ISTART,
    P_ALWAYS,
    P_CALM,
    P_NEVER,
    P_TS,
    STREAMS,
    _agent_step,
    _copy_env,
    oracle_action,
    oracle_value,
    planner_action,
    policy_actions,
)
from .state import _Batch, default_config


class HeuristicPolicy:
    """A compiled simple rule: task-saturation threshold or calm traffic (module docstring).

    Parameters
    ----------
    pid : int
        ``P_NEVER``, ``P_ALWAYS``, ``P_TS`` or ``P_CALM``.
    env : NGSIMWorkloadEnv or None
        Supplies ``ts_threshold``, ``calm_decel`` and ``calm_ttc``; None: the defaults.
    """

    def __init__(self, pid: int, env: Any = None) -> None:
        self.pid = int(pid)
        cfg = getattr(getattr(env, "unwrapped", env), "config", None) or default_config()
        self.params = np.array([float(cfg["ts_threshold"]), float(cfg["calm_decel"]),
                                float(cfg["calm_ttc"])])

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        """The rule's action: 1 deliver, 0 hold (0 whenever no task is pending).

        Parameters
        ----------
        obs : ArrayLike
            One observation (16,) or a batch (n, 16) (``OBS_NAMES``).
        state, episode_start, deterministic : Any
            SB3 API; ``state`` is returned unchanged.

        Returns
        -------
        action : numpy.ndarray or numpy.int64
            Shape ``obs.shape[:-1]``.
        state : Any
        """
        o = np.asarray(obs, np.float32)
        acts = policy_actions(self.pid, np.ascontiguousarray(o.reshape(-1, o.shape[-1])),
                              self.params)
        return (acts.reshape(o.shape[:-1]) if o.ndim > 1 else np.int64(acts[0])), state


class _StateRollout:
    """A reference that reads the environment's state, not the observation, and simulates
    branches on scratch copies of it (``ForesightOracle``, ``PresentStatePlanner``); call it
    with the observation of the state the environment is in, as an evaluation loop does."""

    env: Any

    def action(self, e: int = 0, batch: _Batch | None = None) -> int:  # pragma: no cover
        raise NotImplementedError

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        """The action for the environment's current state (SB3 API).

        Parameters
        ----------
        obs : ArrayLike
            Ignored (the state is read from the environment).
        state, episode_start, deterministic : Any
            SB3 API; ``state`` is returned unchanged.

        Returns
        -------
        action : numpy.int64
        state : Any
        """
        return np.int64(self.action()), state


class ForesightOracle(_StateRollout):
    """The foresight oracle: parallel rollout over copies of the environment's state.

    At each call it returns ``oracle_action`` for the environment's current state (module
    docstring); the observation passed is ignored, so call it with the observation of the
    state the environment is in, as an evaluation loop does.

    Parameters
    ----------
    env : NGSIMWorkloadEnv
        The environment it acts in (its state is read, never changed).
    horizon : int or None
        Agent steps simulated per branch; None: ``oracle_horizon`` (0: to the episode's end).
    depth : int
        Decisions enumerated before the rules take over: 1 is the rollout above; 2 also tries
        both actions at the next decision (a check of how far the rollout is from better
        clairvoyant play; ``experiments/rl/workload_planner.py --depth``).
    """

    def __init__(self, env: Any, horizon: int | None = None, depth: int = 1) -> None:
        if depth not in (1, 2):
            raise ValueError(f"depth must be 1 or 2, got {depth!r}")
        self.env = env.unwrapped
        self.horizon = int(self.env.config["oracle_horizon"] if horizon is None else horizon)
        self.depth = depth
        self.heuristics = np.array([P_NEVER, P_ALWAYS, P_TS, P_CALM], np.int64)
        self.params = HeuristicPolicy(P_TS, self.env).params
        self._scratch = _Batch(self.env.setup, 1)
        self._first = _Batch(self.env.setup, 1) if depth == 2 else None

    def action(self, e: int = 0, batch: _Batch | None = None) -> int:
        """Oracle action of environment e of a batch (default: the env's own).

        Parameters
        ----------
        e : int
            Environment index in ``batch``.
        batch : _Batch or None
            The state arrays; None: the environment's.

        Returns
        -------
        int
            0 hold or 1 deliver.
        """
        b = self.env.batch if batch is None else batch
        s = self._scratch
        lx, lv, la, _, _, _, npair, _, _, tk, cf, ci = self.env.setup.tables
        if self.depth == 2:
            return self._two_step(e, b, s, (lx, lv, la, npair, tk, cf, ci))
        return int(oracle_action(e, self.horizon, self.heuristics, self.params, b.F, b.I, b.R,
                                 b.H, b.MEM, s.F, s.I, s.R, s.H,
                                 s.MEM, s.PIN, s.GLA, s.XI, s.obs, s.stats, s.terms, s.rew, lx,
                                 lv, la, npair, tk, cf, ci))

    def _two_step(self, e: int, b: _Batch, s: _Batch, tables: tuple) -> int:
        """Each first action, then the best of the rollout's branches at the next decision."""
        if b.I[e, INP] == 0:
            return 0
        lx, lv, la, npair, tk, cf, ci = tables
        f = self._first
        inner = self.horizon - 1 if self.horizon > 0 else 0
        best, best_a = -np.inf, 0
        for a in (0, 1):
            _copy_env(e, 0, b.F, b.I, b.R, b.H, b.MEM, f.F, f.I, f.R, f.H, f.MEM)
            _agent_step(0, a, f.F, f.I, f.R, f.H, f.MEM, f.PIN, f.GLA, f.XI, f.obs, f.stats,
                        f.terms, f.rew, lx, lv, la, npair, tk, cf, ci)
            ret = float(f.rew[0])
            if f.I[0, IDONE] == 0 and not (self.horizon == 1):
                ret += oracle_value(0, inner, self.heuristics, self.params, f.F, f.I, f.R, f.H,
                                    f.MEM, s.F, s.I, s.R, s.H, s.MEM, s.PIN, s.GLA, s.XI,
                                    s.obs, s.stats, s.terms, s.rew, lx, lv, la, npair, tk, cf,
                                    ci)
            if ret > best:
                best, best_a = ret, a
        return best_a



class PresentStatePlanner(_StateRollout):
    """A planner that knows the present state, not the future: a realisable reference.

    The same rollout as ``ForesightOracle`` (each first action followed by each of the four
    rules until the episode ends or for ``horizon`` agent steps), with what a manager cannot
    know replaced by forecasts: the leader drives on at its present speed, and the task
    futures (arrivals, kinds and durations, the pending tasks' durations, the active tasks'
    ends, glances and perception noise) are ``samples`` draws of the env's own processes,
    shared by every branch (common random numbers); the branch of the best mean return wins.
    What it does know is the model: the drivers' parameters and the state of the platoon, the
    queue (kinds and arrival times) and the glance under way. It is realisable in the sense
    that it uses no information from the future; a manager with a model of its drivers could
    run it.

    Parameters
    ----------
    env : NGSIMWorkloadEnv
        The environment it acts in (its state is read, never changed).
    samples : int
        Sampled futures per branch (the cost grows in proportion; what more samples gain is
        in ``experiments/rl/workload_planner.md``).
    horizon : int or None
        Agent steps simulated per branch; None: ``oracle_horizon`` (0: to the episode's end).
    seed : int
        Seed of the sampled futures. Each decision draws new ones from (seed, pair, start,
        time), so a decision's samples do not depend on the episodes before it and owe
        nothing to the env's own generator.
    """

    def __init__(self, env: Any, samples: int = 16, horizon: int | None = None,
                 seed: int = 0) -> None:
        if isinstance(samples, bool) or int(samples) < 1:
            raise ValueError(f"samples must be an integer >= 1, got {samples!r}")
        self.env = env.unwrapped
        self.samples = int(samples)
        self.horizon = int(self.env.config["oracle_horizon"] if horizon is None else horizon)
        self.heuristics = np.array([P_NEVER, P_ALWAYS, P_TS, P_CALM], np.int64)
        self.params = HeuristicPolicy(P_TS, self.env).params
        self._scratch = _Batch(self.env.setup, 1)
        self.seed = int(seed)

    def _forecast(self, b: _Batch, e: int) -> tuple[np.ndarray, ...]:
        """The leader's record up to now and a constant-speed drive after, as one row."""
        lx, lv, la, _, _, _, npair, *_ = self.env.setup.tables
        pair = int(b.I[e, IPAIR])
        n = int(npair[pair])
        r = min(int(b.I[e, ISTART] + b.I[e, IK]), n - 1)
        x, v, a = lx[pair:pair + 1].copy(), lv[pair:pair + 1].copy(), la[pair:pair + 1].copy()
        ahead = np.arange(1, n - r) * DT
        x[0, r + 1:n] = x[0, r] + v[0, r] * ahead
        v[0, r + 1:n] = v[0, r]
        a[0, r + 1:n] = 0.0
        return x, v, a, npair[pair:pair + 1].copy()

    def action(self, e: int = 0, batch: _Batch | None = None) -> int:
        """The planner's action for environment e of a batch (default: the env's own).

        Parameters
        ----------
        e : int
            Environment index in ``batch``.
        batch : _Batch or None
            The state arrays; None: the environment's.

        Returns
        -------
        int
            0 hold or 1 deliver.
        """
        b = self.env.batch if batch is None else batch
        s = self._scratch
        x, v, a, n = self._forecast(b, e)
        key = [self.seed, int(b.I[e, IPAIR]), int(b.I[e, ISTART]), int(b.I[e, IK])]
        seeds = np.random.SeedSequence(key).generate_state(self.samples * STREAMS, np.uint64)
        *_, tk, cf, ci = self.env.setup.tables
        return int(planner_action(e, self.horizon, seeds.reshape(self.samples, STREAMS),
                                  self.heuristics, self.params, b.F, b.I, b.R, b.H, b.MEM,
                                  s.F, s.I, s.R, s.H, s.MEM, s.PIN, s.GLA, s.XI, s.obs,
                                  s.stats, s.terms, s.rew, x, v, a, n, tk, cf, ci))

