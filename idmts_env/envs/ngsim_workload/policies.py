"""The compiled rules and the clairvoyant rollout of the workload env's baselines."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .kernel import P_ALWAYS, P_CALM, P_NEVER, P_TS, oracle_action, policy_actions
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


class ForesightOracle:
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
    """

    def __init__(self, env: Any, horizon: int | None = None) -> None:
        self.env = env.unwrapped
        self.horizon = int(self.env.config["oracle_horizon"] if horizon is None else horizon)
        self.heuristics = np.array([P_NEVER, P_ALWAYS, P_TS, P_CALM], np.int64)
        self.params = HeuristicPolicy(P_TS, self.env).params
        self._scratch = _Batch(self.env.setup, 1)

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
        return int(oracle_action(e, self.horizon, self.heuristics, self.params, b.F, b.I, b.R,
                                 b.H, b.MEM, s.F, s.I, s.R, s.H,
                                 s.MEM, s.PIN, s.GLA, s.XI, s.obs, s.stats, s.terms, s.rew, lx,
                                 lv, la, npair, tk, cf, ci))

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        """The oracle's action for the environment's current state (SB3 API).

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
