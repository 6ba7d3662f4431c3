"""The native vector environments of ``idmts/workload-v0`` and ``idmts/workload-v1``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike

from ..vector import NativeVectorEnv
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


class NGSIMWorkloadVectorEnv(NativeVectorEnv):
    """``num_envs`` copies of ``idmts/workload-v0`` advanced in one compiled call per step.

    Autoreset in either of Gymnasium's modes, as ``idmts_env.envs.vector.NativeVectorEnv``
    describes. Environment i reset with seed s + i (``reset(seed=s)``) follows exactly the
    single environment reset with seed s + i, episode after episode, in either mode.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    config : Mapping or None
        Configuration (as ``NGSIMWorkloadEnv``).
    autoreset_mode : AutoresetMode or str, default "next_step"
        ``"next_step"`` or ``"same_step"`` (``NativeVectorEnv``).
    **kwargs : Any
        More configuration keys; ``max_episode_steps`` and ``render_mode`` (None) are
        accepted for ``gym.make_vec``.
    """

    single_env_class: type[NGSIMWorkloadEnv] = NGSIMWorkloadEnv
    """The single environment this one batches (its spec and version)."""

    def __init__(self, num_envs: int = 1, config: Mapping[str, Any] | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs: Any) -> None:
        kwargs = self._init_vector(num_envs, autoreset_mode, kwargs)
        single = self.single_env_class
        self.setup = _Setup(config, kwargs, single.__name__, single.config_spec, single.version)
        self.config = self.setup.config
        self.single_observation_space = spaces.Box(-10.0, 10.0, (len(self.setup.obs_names),),
                                                   np.float32)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._b = _Batch(self.setup, self.num_envs)
        self._actions = np.zeros(self.num_envs, np.int64)
        b = self._b
        self._obs, self._rew, self._term, self._trunc = b.obs, b.rew, b.term, b.trunc
        self._reset_mask = b.reset_mask

    def step(self, actions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        """One agent step of every environment (autoreset as ``NativeVectorEnv``).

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
        if not np.issubdtype(a.dtype, np.integer) and not np.all(np.isin(a, (0, 1))):
            raise ValueError("actions must be 0 (hold) or 1 (deliver)")  # no silent cast
        np.copyto(self._actions, a, casting="unsafe")
        if np.any((self._actions != 0) & (self._actions != 1)):
            raise ValueError("actions must be 0 (hold) or 1 (deliver)")
        return self._autoreset_step()

    def _seed_env(self, i: int, seed: int | None) -> None:
        self._b.R[STREAMS * i:STREAMS * (i + 1)] = (
            seed_states(seed) if seed is not None
            else np.random.SeedSequence().generate_state(STREAMS, np.uint64))

    def _reset_all(self) -> None:
        self._b.reset(self._all)
        self._b.I[:, IDONE] = 0

    def _reset_envs(self, mask: np.ndarray) -> None:
        self._b.reset(mask)

    def _step_envs(self, autoreset: bool) -> None:
        self._b.step(self._actions, autoreset)

    def _infos(self, reset: np.ndarray) -> dict[str, Any]:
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
        out["_reset"] = reset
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
