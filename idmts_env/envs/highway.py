"""``idmts/highway-v0``: highway-env's multi-lane highway with IDMTS traffic.

A thin composition: highway-env's ``HighwayEnv`` (``highway-v0``) wrapped in
``idmts_env.wrappers.IDMTSTraffic``. The agent drives the ego vehicle exactly as in
``highway-v0`` (any highway-env action and observation type; default DiscreteMetaAction and
Kinematics; highway-env's reward). The other vehicles are ``IDMTSVehicle`` drivers (IDM+
drivers for an ``idm+`` population) drawn from ``config["population"]`` (a name under
``configs/populations``, a path or a mapping of the population layout), with the distraction
schedule ``config["distraction"]`` (see ``idmts_env.distraction.make_schedule``; schedule
index i = the i-th traffic vehicle in spawn order) and the task impairment
``config["impairment"]`` (see ``idmts_env.impairment.impairment_from_config``) applied at every
simulation frame.

``info`` (after ``reset`` and ``step``) holds highway-env's keys and the keys of
``idmts_env.traffic.INFO_KEYS``, over the simulation frames of the step and all vehicles
(``min_ttc`` includes the ego; the hard-braking threshold is ``config["hard_braking"]``, m/s2), plus
``mean_task_saturation`` (dimensionless), ``hard_braking_frames`` (vehicle-frames below the
threshold), ``episode_min_ttc`` (s), ``distracted``, ``impaired`` and ``glancing`` (traffic
drivers on a secondary task, with impaired perception, glancing away now; counts).

Defaults differ from ``highway-v0`` to keep it fast: 3 lanes, 20 vehicles, 10 Hz simulation.
Unknown config keys raise ``ValueError`` naming them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from highway_env import utils
from highway_env.envs.highway_env import HighwayEnv

from ..config import (
    check_keys,
    check_traffic_config,
    hard_braking_threshold,
    population_from_config,
    schedule_from_config,
)
from ..impairment import impairment_from_config
from ..traffic import Baseline, ConstantPolicy, TrafficDistraction


def keep_lane(env: Any) -> ConstantPolicy:
    """The keep-lane baseline: always the IDLE meta-action.

    Parameters
    ----------
    env : IDMTSHighwayEnv or highway_env.envs.common.abstract.AbstractEnv
        The unwrapped environment (its action type gives the IDLE index).

    Returns
    -------
    ConstantPolicy
        IDLE when the action type has it; else action 1 of a discrete space (0 if it has one
        action) or a zero continuous action.
    """
    idx = getattr(getattr(env, "action_type", None), "actions_indexes", None)
    if isinstance(idx, Mapping) and "IDLE" in idx:
        return ConstantPolicy(idx["IDLE"])
    space = env.action_space
    if isinstance(space, spaces.Discrete):
        return ConstantPolicy(1 if space.n > 1 else 0)
    return ConstantPolicy(np.zeros(space.shape, space.dtype))


class ComposedHighwayEnv(gym.Env):
    """Base of the environments composed of wrappers over highway-env's ``HighwayEnv``.

    Checks the config (unknown keys rejected by name), builds ``HighwayEnv`` from the
    highway-env keys and ``_compose`` wraps it. The environment is its own ``unwrapped``;
    ``reset``, ``step``, ``render`` and ``close`` go to the wrapper chain, and attributes it
    lacks (``road``, ``vehicle``, ``controlled_vehicles``, ``action_type``, ``time``, ...) are
    read from the inner ``HighwayEnv``.

    Parameters
    ----------
    config : dict or None
        Keys merged over ``default_config()``.
    render_mode : str or None
        highway-env's render modes.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.
    """

    metadata: ClassVar[dict[str, Any]] = dict(HighwayEnv.metadata)

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        check_keys(config, self.default_config(), type(self).__name__)
        self.config = self.default_config()
        if config:
            self.config.update(config)
        self.render_mode = render_mode
        self._validate()
        inner = {key: self.config[key] for key in HighwayEnv.default_config()}
        inner["other_vehicles_type"] = self._traffic_path
        self.highway = HighwayEnv(config=inner, render_mode=render_mode)
        self.wrapped = self._compose(self.highway)
        self.observation_space = self.wrapped.observation_space
        self.action_space = self.wrapped.action_space

    @classmethod
    def default_config(cls) -> dict:  # pragma: no cover - overridden
        """The default configuration (a fresh dict)."""
        return HighwayEnv.default_config()

    def _validate(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _compose(self, env: gym.Env) -> gym.Env:  # pragma: no cover - overridden
        raise NotImplementedError

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("highway", "wrapped"):
            raise AttributeError(name)
        return getattr(self.highway, name)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        """Reset the scene.

        Parameters
        ----------
        seed : int or None
            Seed of the scene's generator (traffic, drivers, schedules, tasks).
        options : dict or None
            Passed to highway-env.

        Returns
        -------
        observation : Any
            The observation.
        info : dict
            The info (module docstring).
        """
        super().reset(seed=seed)
        return self.wrapped.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Simulate one policy period.

        Parameters
        ----------
        action : Any
            An element of ``action_space``.

        Returns
        -------
        tuple
            ``(observation, reward, terminated, truncated, info)``.
        """
        return self.wrapped.step(action)

    def render(self) -> Any:
        """Render with highway-env's viewer (``render_mode``)."""
        return self.wrapped.render()

    def close(self) -> None:
        """Close the viewer."""
        self.wrapped.close()


class IDMTSHighwayEnv(ComposedHighwayEnv):
    """Multi-lane highway whose traffic are IDMTS drivers from a population, optionally distracted.

    ``IDMTSTraffic`` over highway-env's ``HighwayEnv``. Constructed as highway-env's
    environments (``config``, a dict or None, and ``render_mode``), e.g.
    ``gym.make("idmts/highway-v0", config={...})``; ``config`` is merged over
    ``default_config``: highway-v0's keys plus ``population``, ``distraction`` (a
    ``make_schedule`` config, a ``DistractionSchedule`` or None), ``impairment`` (an
    ``impairment_from_config`` value, None: off) and ``hard_braking`` (m/s2, negative);
    ``other_vehicles_type`` None binds the IDMTS (or IDM+) class to ``population``.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/highway-v0", config={"duration": 2, "vehicles_count": 5})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(5)
    True
    >>> env.close()
    """

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: keep lane at the current speed (IDLE).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"keep lane (IDLE)": Baseline(keep_lane)}

    @classmethod
    def default_config(cls) -> dict:
        """The default configuration: highway-v0's, with this module's keys and defaults.

        Returns
        -------
        dict
            A fresh dict.
        """
        config = HighwayEnv.default_config()
        utils.update_config(config, {
            "population": "ngsim_i80",
            "distraction": None,
            "impairment": None,
            "hard_braking": -3.0,  # m/s2
            "other_vehicles_type": None,  # None: IDMTS/IDM+ class bound to "population"
            "lanes_count": 3,
            "vehicles_count": 20,
            "simulation_frequency": 10,
            "duration": 40,
        })
        return config

    def _validate(self) -> None:
        cfg = self.config
        self._population = population_from_config(cfg)
        self._schedule = schedule_from_config(cfg)
        self._impairment = impairment_from_config(cfg["impairment"], "config['impairment']")
        self._hard_braking = hard_braking_threshold(cfg)
        self._traffic_path = check_traffic_config(
            cfg, self._population, ("vehicles_count", "lanes_count", "controlled_vehicles",
                                    "simulation_frequency", "policy_frequency"))

    def _compose(self, env: gym.Env) -> gym.Env:
        from ..wrappers import IDMTSTraffic

        cfg = self.config
        return IDMTSTraffic(env, population=cfg["population"], distraction=self._schedule,
                            impairment=self._impairment, hard_braking=self._hard_braking,
                            other_vehicles_type=cfg["other_vehicles_type"])

    @property
    def distraction(self) -> TrafficDistraction:
        """The schedule applied to the traffic and the vehicles it drives."""
        return self.wrapped.distraction
