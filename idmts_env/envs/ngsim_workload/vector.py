"""The native vector environments of ``idmts/workload-v0`` and ``idmts/workload-v1``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike

from .env import NGSIMWorkloadEnv, WorkloadV1Env
from .kernel import (
    EPISODE_NAMES,
    IDONE,
    IPAIR,
    N_EP,
    OEP,
    STEP_NAMES,
    STREAMS,
    TERM_NAMES,
    seed_states,
)
from .state import _Batch, _Setup


class NGSIMWorkloadVectorEnv(VectorEnv):
    """``num_envs`` copies of ``idmts/workload-v0`` advanced in one compiled call per step.

    Autoreset follows Gymnasium's ``AutoresetMode``. In next-step mode (the default) the step
    after an environment terminates or truncates ignores its action and resets it, returning
    the reset observation, reward 0 and terminated = truncated = False (``info["_reset"]``
    marks it). In same-step mode (``autoreset_mode="same_step"``, what Stable-Baselines3's
    vectorised environments expect; ``idmts_env.rl.vec_env.SB3VecEnv``) an environment that
    ends is reset within the same step: the step returns its reward and termination flags with
    the reset observation, and its last observation and infos go to ``info["final_obs"]``
    and ``info["final_info"]`` (masked by ``info["_final_obs"]``, ``info["_final_info"]``).
    Environment i reset with seed s + i (``reset(seed=s)``) follows exactly the single
    environment reset with seed s + i, episode after episode, in either mode.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    config : Mapping or None
        Configuration (as ``NGSIMWorkloadEnv``).
    autoreset_mode : AutoresetMode or str, default "next_step"
        ``"next_step"`` or ``"same_step"`` (above).
    **kwargs : Any
        More configuration keys; ``max_episode_steps`` and ``render_mode`` (None) are
        accepted for ``gym.make_vec``.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    _MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
    single_env_class: type[NGSIMWorkloadEnv] = NGSIMWorkloadEnv
    """The single environment this one batches (its spec and version)."""

    def __init__(self, num_envs: int = 1, config: Mapping[str, Any] | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs: Any) -> None:
        names = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
        try:
            mode = names.get(autoreset_mode) if isinstance(autoreset_mode, str) \
                and autoreset_mode in names else AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode not in self._MODES:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got "
                             f"{autoreset_mode!r}")
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        kwargs = dict(kwargs)
        kwargs.pop("max_episode_steps", None)
        if kwargs.pop("render_mode", None) is not None:
            raise ValueError("render_mode must be None")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        single = self.single_env_class
        self.setup = _Setup(config, kwargs, single.__name__, single.config_spec, single.version)
        self.config = self.setup.config
        self.num_envs = int(num_envs)
        self.single_observation_space = spaces.Box(-10.0, 10.0, (len(self.setup.obs_names),),
                                                   np.float32)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._b = _Batch(self.setup, self.num_envs)
        self._actions = np.zeros(self.num_envs, np.int64)
        self._seeded = False
        self._all = np.ones(self.num_envs, np.bool_)

    @property
    def batch(self) -> _Batch:
        """The state arrays of the environments."""
        return self._b

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every environment.

        Parameters
        ----------
        seed : int, sequence or None
            An int s seeds environment i with s + i; a sequence gives one seed (or None)
            per environment; None continues each environment's stream.
        options : dict or None
            Unused.

        Returns
        -------
        observations : numpy.ndarray
            Float32, shape (num_envs, 16).
        infos : dict
            Vector infos (``_infos``).
        """
        if seed is not None:
            self._np_random, _ = gym.utils.seeding.np_random(
                seed if isinstance(seed, (int, np.integer)) else None)
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"expected {self.num_envs} seeds, got {len(seeds)}")
        fresh = np.random.SeedSequence()
        for i, s in enumerate(seeds):
            if s is not None:
                self._b.R[STREAMS * i:STREAMS * (i + 1)] = seed_states(s)
            elif not self._seeded:
                self._b.R[STREAMS * i:STREAMS * (i + 1)] = \
                    fresh.spawn(1)[0].generate_state(STREAMS, np.uint64)
        self._seeded = True
        self._b.reset(self._all)
        self._b.I[:, IDONE] = 0
        return self._b.obs.copy(), self._infos(False)

    def step(self, actions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        """One agent step of every environment (next-step autoreset).

        Parameters
        ----------
        actions : ArrayLike
            Shape (num_envs,), 0 hold or 1 deliver.

        Returns
        -------
        observations : numpy.ndarray
            Float32, shape (num_envs, 16).
        rewards : numpy.ndarray
            Float64, shape (num_envs,).
        terminations, truncations : numpy.ndarray
            Bool, shape (num_envs,).
        infos : dict
            Arrays of ``STEP_KEYS``, ``EPISODE_NAMES``, ``reward_terms`` (a dict of arrays)
            and ``_reset`` (environments reset this step), each with its ``_key`` mask.

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For actions of the wrong shape or values other than 0 and 1.
        """
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {a.shape}")
        np.copyto(self._actions, a, casting="unsafe")
        if np.any((self._actions != 0) & (self._actions != 1)):
            raise ValueError("actions must be 0 (hold) or 1 (deliver)")
        b = self._b
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            b.step(self._actions, True)
            return (b.obs.copy(), b.rew.copy(), b.term.copy(), b.trunc.copy(),
                    self._infos(True))
        b.step(self._actions, False)
        out = (b.rew.copy(), b.term.copy(), b.trunc.copy())
        done = out[1] | out[2]
        if not done.any():
            return (b.obs.copy(), *out, self._infos(True))
        final_obs = np.empty(self.num_envs, object)
        final_obs[:] = None
        for e in np.flatnonzero(done):
            final_obs[e] = b.obs[e].copy()
        final_info = self._infos(True)
        b.reset(done)
        infos = self._infos(True)
        infos.update({"final_obs": final_obs, "_final_obs": done, "final_info": final_info,
                      "_final_info": done})
        return (b.obs.copy(), *out, infos)

    def _infos(self, stepped: bool) -> dict[str, Any]:
        b = self._b
        mask = self._all
        st = b.stats.copy()
        ep = b.F[:, OEP:OEP + N_EP].copy()
        out: dict[str, Any] = {}
        for c, k in enumerate(STEP_NAMES):
            out[k] = st[:, c]
            out["_" + k] = mask
        for c, k in enumerate(EPISODE_NAMES):
            out[k] = ep[:, c]
            out["_" + k] = mask
        terms = b.terms.copy()
        out["reward_terms"] = {k: terms[:, c] for c, k in enumerate(TERM_NAMES)}
        out["reward_terms"].update({"_" + k: mask for k in TERM_NAMES})
        out["_reward_terms"] = mask
        out["_reset"] = b.reset_mask.copy() if stepped else mask.copy()
        out["pair_id"] = self.setup.data["pair_id"][b.I[:, IPAIR]]
        out["_pair_id"] = mask
        return out



class WorkloadV1VectorEnv(NGSIMWorkloadVectorEnv):
    """The native vector environment of ``idmts/workload-v1`` (as ``NGSIMWorkloadVectorEnv``).

    Parameters
    ----------
    num_envs : int
        Number of environments.
    config : Mapping or None
        Configuration (as ``WorkloadV1Env``).
    autoreset_mode : AutoresetMode or str, default "next_step"
        ``"next_step"`` or ``"same_step"``.
    **kwargs : Any
        More configuration keys.
    """

    single_env_class = WorkloadV1Env
