"""Stable-Baselines3 on Gymnasium's native vector environments.

Stable-Baselines3 (2.x) trains on its own ``VecEnv`` interface: ``step`` resets an environment
that ended within the same step and hands its last observation over in
``info["terminal_observation"]`` (with ``info["TimeLimit.truncated"]`` for a time limit).
Gymnasium's vector environments can do the same (``AutoresetMode.SAME_STEP``, final
observation and infos under ``"final_obs"`` and ``"final_info"``). ``SB3VecEnv`` maps the one
onto the other, so a native vector environment such as ``idmts/workload-v0``'s, which
advances all its environments in one compiled call, trains SB3 agents without one Python
environment object per copy. ``make_native_vec_env`` builds it from an environment id.

Per step each environment's info dict is empty except where an episode ended: there it holds
``terminal_observation``, ``TimeLimit.truncated`` and the ended episode's scalar infos (for
``idmts/workload-v0`` the ``episode_*`` figures), which ``VecMonitor`` and the callbacks read.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.vec_env import VecEnv, VecMonitor


def _row(infos: dict[str, Any], e: int) -> dict[str, Any]:
    """Environment e's scalar entries of a Gymnasium vector info dict."""
    out: dict[str, Any] = {}
    for k, val in infos.items():
        if k.startswith("_") or isinstance(val, dict):
            continue
        mask = infos.get("_" + k)
        if mask is not None and not mask[e]:
            continue
        x = val[e]
        if isinstance(x, (np.generic, int, float, bool)):
            out[k] = x.item() if isinstance(x, np.generic) else x
    return out


class SB3VecEnv(VecEnv):
    """A Gymnasium ``VectorEnv`` with same-step autoreset as a Stable-Baselines3 ``VecEnv``.

    Parameters
    ----------
    env : gymnasium.vector.VectorEnv
        The vector environment; its ``metadata["autoreset_mode"]`` must be
        ``AutoresetMode.SAME_STEP``.

    Raises
    ------
    ValueError
        If ``env`` resets in another mode (SB3 would then train on the step that only resets).
    """

    def __init__(self, env: VectorEnv) -> None:
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"SB3VecEnv needs a vector env with autoreset_mode SAME_STEP, got "
                             f"{mode!r}")
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None
        self.render_mode = None

    def reset(self) -> np.ndarray:
        """Reset every environment (with the seed of ``seed()`` once, as SB3 does)."""
        obs, _ = self.env.reset(seed=self._seed)
        self._seed = None
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions of the next ``step_wait``."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every environment; those that ended are reset in the same step.

        Returns
        -------
        observations : numpy.ndarray
            Shape (num_envs, ...); the reset observation where an episode ended.
        rewards : numpy.ndarray
            Float32, shape (num_envs,).
        dones : numpy.ndarray
            Bool, terminated or truncated.
        infos : list of dict
            Empty, except where an episode ended (module docstring).
        """
        obs, rew, term, trunc, infos = self.env.step(self._actions)
        dones = term | trunc
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            final_obs = infos["final_obs"]
            final_info = infos.get("final_info", {})
            for e in np.flatnonzero(dones):
                d = _row(final_info, int(e))
                d["terminal_observation"] = final_obs[e]
                d["TimeLimit.truncated"] = bool(trunc[e] and not term[e])
                out[e] = d
        return obs, rew.astype(np.float32), dones, out

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Seed the next ``reset`` (environment i gets seed + i)."""
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        """Close the vector environment."""
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The vector environment's attribute, once per requested environment."""
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector environment."""
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of the vector environment, once per requested environment."""
        res = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [res] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """False: the copies are not Gymnasium wrapper stacks."""
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No rendering: one None per environment."""
        return [None] * self.num_envs


def make_native_vec_env(env_id: str, n_envs: int, seed: int | None = None,
                        config: dict[str, Any] | None = None) -> VecMonitor:
    """A native Gymnasium vector environment as a monitored SB3 ``VecEnv``.

    Parameters
    ----------
    env_id : str
        A registered id with a ``vector_entry_point`` (``idmts/workload-v0``).
    n_envs : int
        Number of environments.
    seed : int or None
        Seed of the first reset (environment i: seed + i).
    config : dict or None
        The environment's configuration.

    Returns
    -------
    stable_baselines3.common.vec_env.VecMonitor
        ``SB3VecEnv`` wrapped in ``VecMonitor`` (episode returns and lengths in ``info``).

    Raises
    ------
    ValueError
        If the id has no native vector environment.
    """
    import idmts_env  # noqa: F401  (registers the ids)

    spec = gym.spec(env_id)
    if spec.vector_entry_point is None:
        raise ValueError(f"{env_id} has no native vector environment (vector_entry_point); "
                         f"use vec_env: dummy or subproc")
    kwargs = {"config": dict(config)} if config else {}
    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
    sb3 = SB3VecEnv(venv)
    sb3.seed(seed)
    return VecMonitor(sb3)


__all__ = ["SB3VecEnv", "make_native_vec_env"]
