"""``idmts/highway-v1``: highway-env's multi-lane highway with IDMTS traffic.

A thin composition: highway-env's ``HighwayEnv`` (``highway-v0``) wrapped in
``idmts_env.wrappers.IDMTSTraffic``; ``IDMTSHighwayEnv`` holds the description in
Gymnasium's sections. ``ComposedHighwayEnv`` is the base of the envs composed of wrappers
over ``HighwayEnv``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from highway_env.envs.highway_env import HighwayEnv

from ..config import (
    check_traffic_config,
    hard_braking_threshold,
    population_from_config,
    schedule_from_config,
)
from ..impairment import impairment_from_config
from ..traffic import Baseline, ConstantPolicy, TrafficDistraction
from ..vehicles import class_path
from .spec import HARD_BRAKING_KEY, IMPAIRMENT_KEY, EnvSpec, Key

POPULATION_KEY = Key("population", "ngsim_i80", "the traffic's drivers: a population name "
                     "(configs/populations), a path, or a mapping of that layout", kind="any",
                     values="name, path or mapping")
"""The traffic's population, of both composed highway envs."""
TRAFFIC_CLASS_KEY = Key("other_vehicles_type", None, "null: the IDMTS (or IDM+) class bound to "
                        "population; else any dotted vehicle class path", kind="any",
                        values="null or dotted path")
"""The traffic's vehicle class, of both composed highway envs."""


def highway_keys(vehicles: int, duration: int) -> tuple[Key, ...]:
    """highway-env keys whose defaults the composed envs change (smaller, to keep them fast).

    Parameters
    ----------
    vehicles : int
        Default ``vehicles_count``.
    duration : int
        Default ``duration`` (s).

    Returns
    -------
    tuple of Key
    """
    return (
        Key("lanes_count", 3, "lanes (highway-v0: 4)", kind="int", low=1),
        Key("vehicles_count", vehicles, "traffic vehicles (highway-v0: 50)", kind="int", low=0),
        Key("simulation_frequency", 10, "simulation frames per s (highway-v0: 15)", "Hz",
            kind="int", low=1),
        Key("policy_frequency", 1, "agent steps per s", "Hz", kind="int", low=1),
        Key("duration", duration, "episode length (highway-v0: 40)", "s", low=0.0, strict=True),
    )


SPEC = EnvSpec("idmts/highway-v1", "highway-env's highway with IDMTS traffic; the agent drives "
               "the ego as in highway-v0.", (
    POPULATION_KEY, TRAFFIC_CLASS_KEY,
    Key("distraction", None, "the traffic's schedule: a make_schedule config (e.g. {type: "
        "fixed, intervals: [[20, 60]], demand: 0.3}, {type: stochastic}) or a "
        "DistractionSchedule; index i is the i-th traffic vehicle in spawn order", kind="any",
        values="null, mapping or DistractionSchedule"),
    IMPAIRMENT_KEY,
    HARD_BRAKING_KEY, *highway_keys(20, 40)),
    base=HighwayEnv.default_config, yaml_name="highway.yaml")
"""The config keys of ``idmts/highway-v1`` (and every key of highway-env's ``highway-v0``)."""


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

    config_spec: ClassVar[EnvSpec]

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        self.config = self.config_spec.merge(type(self).__name__, config)
        self.render_mode = render_mode
        self._validate()
        inner = {key: self.config[key] for key in HighwayEnv.default_config()}
        inner["other_vehicles_type"] = class_path(self._traffic_class)
        self.highway = HighwayEnv(config=inner, render_mode=render_mode)
        self.wrapped = self._compose(self.highway)
        self.observation_space = self.wrapped.observation_space
        self.action_space = self.wrapped.action_space

    @classmethod
    def default_config(cls) -> dict:
        """The default configuration: highway-v0's, with the spec's keys and defaults.

        Returns
        -------
        dict
            A fresh dict.
        """
        return cls.config_spec.defaults()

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

    ## Description

    highway-env's ``highway-v0`` with ``IDMTSTraffic`` over its ``HighwayEnv``: the other
    vehicles are ``IDMTSVehicle`` drivers (IDM+ drivers for an ``idm+`` population) drawn
    from ``population``, with the distraction schedule ``distraction`` (schedule index i =
    the i-th traffic vehicle in spawn order) and the task impairment ``impairment`` applied
    at every simulation frame. Defaults differ from ``highway-v0`` to keep it fast: 3 lanes,
    20 vehicles, 10 Hz simulation.

    ## Action Space

    highway-env's (``action`` config; default ``DiscreteMetaAction``: ``Discrete(5)``,
    LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER).

    ## Observation Space

    highway-env's (``observation`` config; default ``Kinematics``, ``Box(5, 5)``).

    ``info`` holds highway-env's keys and those of ``idmts_env.traffic.INFO_KEYS``, over the
    simulation frames of the step and all vehicles (``min_ttc`` includes the ego), plus
    ``mean_task_saturation``, ``hard_braking_frames`` (vehicle-frames below ``hard_braking``),
    ``episode_min_ttc`` (s), ``distracted``, ``impaired`` and ``glancing`` (traffic drivers
    on a task, with impaired perception, glancing away now; counts).

    ## Rewards

    highway-env's ``highway-v0`` reward (``collision_reward``, ``right_lane_reward``,
    ``high_speed_reward``, ``reward_speed_range``, ``normalize_reward``).

    ## Starting State

    highway-env's: ``vehicles_count`` vehicles spawned ahead of and behind the ego at
    ``vehicles_density``; each traffic driver drawn from ``population`` as it is spawned.

    ## Episode End

    Terminated when the ego crashes; truncated after ``duration`` s (highway-env's rules).

    ## Arguments

    ``gym.make("idmts/highway-v1", config={...})``, merged over ``default_config()``
    (highway-v0's keys and these); unknown keys are rejected by name. Keys (default, unit;
    allowed):

    <!-- keys idmts/highway-v1 -->
    - `population` (ngsim_i80; name, path or mapping): the traffic's drivers: a population name
      (configs/populations), a path, or a mapping of that layout
    - `other_vehicles_type` (null; null or dotted path): null: the IDMTS (or IDM+) class bound
      to population; else any dotted vehicle class path
    - `distraction` (null; null, mapping or DistractionSchedule): the traffic's schedule: a
      make_schedule config (e.g. {type: fixed, intervals: [[20, 60]], demand: 0.3}, {type:
      stochastic}) or a DistractionSchedule; index i is the i-th traffic vehicle in spawn order
    - `impairment` (null; null, "default" or mapping): how the schedule's task kinds impair
      perception (impairment_from_config): null off, "default" per task kind, or a mapping
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `lanes_count` (3; integer >= 1): lanes (highway-v0: 4)
    - `vehicles_count` (20; integer >= 0): traffic vehicles (highway-v0: 50)
    - `simulation_frequency` (10 Hz; integer >= 1): simulation frames per s (highway-v0: 15)
    - `policy_frequency` (1 Hz; integer >= 1): agent steps per s
    - `duration` (40 s; > 0): episode length (highway-v0: 40)
    - every other key of highway-env's `highway-v0`, with its default.
    <!-- /keys -->

    ## Version History

    - v1: the IDMTS law's corrected demand floor (a task never makes a driver brake less);
      perception errors start stationary at a driver's first task. Without ``distraction``
      the traffic equals v0's.
    - v0: first version.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/highway-v1", config={"duration": 2, "vehicles_count": 5})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(5)
    True
    >>> env.close()
    """

    config_spec = SPEC

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: keep lane at the current speed (IDLE).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"keep lane (IDLE)": Baseline(keep_lane)}

    def _validate(self) -> None:
        cfg = self.config
        self.config_spec.check(cfg)
        self._population = population_from_config(cfg)
        self._schedule = schedule_from_config(cfg)
        self._impairment = impairment_from_config(cfg["impairment"], "config['impairment']")
        self._hard_braking = hard_braking_threshold(cfg)
        self._traffic_class = check_traffic_config(
            cfg, self._population, ("vehicles_count", "lanes_count", "controlled_vehicles",
                                    "simulation_frequency", "policy_frequency"))

    def _compose(self, env: gym.Env) -> gym.Env:
        from ..wrappers import IDMTSTraffic

        return IDMTSTraffic(env, population=self._population, distraction=self._schedule,
                            impairment=self._impairment, hard_braking=self._hard_braking,
                            other_vehicles_type=self._traffic_class)

    @property
    def distraction(self) -> TrafficDistraction:
        """The schedule applied to the traffic and the vehicles it drives."""
        return self.wrapped.distraction
