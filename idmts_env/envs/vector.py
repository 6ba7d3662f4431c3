"""What the package's native vector environments share: arguments, seeding and autoreset.

A native vector environment advances all its environments in one compiled call. Its
subclasses hold the state arrays and the kernels; ``NativeVectorEnv`` holds Gymnasium's
protocol once: the ``autoreset_mode`` and ``num_envs`` arguments, one seed (or None) per
environment, and the two autoreset modes.

In next-step mode (the default) the step after an environment terminates or truncates
ignores its action and resets it (the kernel does so when asked to autoreset), returning the
reset observation, reward 0 and terminated = truncated = False (``info["_reset"]`` marks it).
In same-step mode (``autoreset_mode="same_step"``, what Stable-Baselines3's vectorised
environments expect; ``idmts_env.rl.vec_env.SB3VecEnv``) an environment that ends is reset
within the same step: the step returns its reward and termination flags with the reset
observation, and its last observation and infos go to ``info["final_obs"]`` and
``info["final_info"]`` (masked by ``info["_final_obs"]``, ``info["_final_info"]``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

AUTORESET_NAMES: dict[str, AutoresetMode] = {"next_step": AutoresetMode.NEXT_STEP,
                                              "same_step": AutoresetMode.SAME_STEP}
"""The autoreset modes a native vector environment supports, by name."""


class NativeVectorEnv(VectorEnv):
    """Base of the compiled vector environments (module docstring).

    A subclass sets its spaces and state (``self._b``) in ``__init__`` after ``_init_vector``
    and provides ``_seed_env(i, seed)`` (a generator state for environment i; None: a fresh
    one), ``_reset_all()`` (every environment, done flags cleared), ``_reset_envs(mask)``,
    ``_step_envs(autoreset)`` (the kernel's step; its outputs in
    ``self._obs``, ``self._rew``, ``self._term``, ``self._trunc``, ``self._reset_mask``) and
    ``_infos(reset)``.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def _init_vector(self, num_envs: Any, autoreset_mode: Any,
                     kwargs: Mapping[str, Any]) -> dict[str, Any]:
        """Check the common arguments and set ``num_envs`` and ``autoreset_mode``.

        Parameters
        ----------
        num_envs : Any
            Number of environments (an integer >= 1).
        autoreset_mode : AutoresetMode or str
            ``"next_step"`` or ``"same_step"``.
        kwargs : Mapping
            The constructor's further keys; ``max_episode_steps`` and ``render_mode`` (None)
            are accepted for ``gym.make_vec``.

        Returns
        -------
        dict
            ``kwargs`` without those two: configuration keys.

        Raises
        ------
        ValueError
            For another autoreset mode, a render mode or a bad ``num_envs``.
        """
        try:
            mode = AUTORESET_NAMES.get(autoreset_mode) if isinstance(autoreset_mode, str) \
                and autoreset_mode in AUTORESET_NAMES else AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode not in AUTORESET_NAMES.values():
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got "
                             f"{autoreset_mode!r}")
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        rest = dict(kwargs)
        rest.pop("max_episode_steps", None)
        if rest.pop("render_mode", None) is not None:
            raise ValueError("render_mode must be None")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.render_mode = None
        self._seeded = False
        self._all = np.ones(self.num_envs, np.bool_)
        return rest

    @property
    def batch(self) -> Any:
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
            Float32, shape (num_envs, *single observation shape).
        infos : dict
            Vector infos (``_infos``).
        """
        self._seed_all(seed)
        self._reset_all()
        return self._obs.copy(), self._infos(self._all.copy())

    # -- what a subclass provides --------------------------------------------------------------
    def _reset_all(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _seed_env(self, i: int, seed: int | None) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _reset_envs(self, mask: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _step_envs(self, autoreset: bool) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _infos(self, reset: np.ndarray) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- the protocol ----------------------------------------------------------------------------
    def _seed_all(self, seed: int | Sequence[int | None] | None) -> None:
        """Seed every environment: an int s gives environment i the seed s + i; a sequence one
        seed (or None) each; None continues each stream (fresh ones before the first reset)."""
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
        for i, s in enumerate(seeds):
            if s is not None or not self._seeded:
                self._seed_env(i, s)
        self._seeded = True

    def _autoreset_step(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                       dict[str, Any]]:
        """Step every environment (actions already set) under the autoreset mode."""
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._step_envs(True)
            return (self._obs.copy(), self._rew.copy(), self._term.copy(), self._trunc.copy(),
                    self._infos(self._reset_mask.copy()))
        self._step_envs(False)
        out = (self._rew.copy(), self._term.copy(), self._trunc.copy())
        done = out[1] | out[2]
        none = np.zeros(self.num_envs, np.bool_)
        if not done.any():
            return (self._obs.copy(), *out, self._infos(none))
        final_obs = np.empty(self.num_envs, object)
        final_obs[:] = None
        for e in np.flatnonzero(done):
            final_obs[e] = self._obs[e].copy()
        final_info = self._infos(none)
        self._reset_envs(done)
        infos = self._infos(done)
        infos.update({"final_obs": final_obs, "_final_obs": done, "final_info": final_info,
                      "_final_info": done})
        return (self._obs.copy(), *out, infos)


__all__ = ["AUTORESET_NAMES", "NativeVectorEnv"]
