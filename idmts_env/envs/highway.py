"""``idmts/highway-v0``: highway-env's multi-lane highway with IDMTS traffic.

The agent drives the ego vehicle exactly as in ``highway-v0`` (any highway-env action and
observation type; default DiscreteMetaAction and Kinematics; highway-env's reward). The other
vehicles are ``IDMTSVehicle`` drivers (IDM+ drivers for an ``idm+``
population) drawn from ``config["population"]`` (a name under ``configs/populations``, a path
or a mapping of the population layout), with the distraction schedule ``config["distraction"]``
(see ``idmts_env.distraction.make_schedule``; schedule index i = the i-th traffic vehicle
in spawn order) applied at every simulation frame.

``info`` (after ``reset`` and ``step``) holds highway-env's keys and the keys of
``envs.common.INFO_KEYS``, over the simulation frames of the step and all vehicles (``min_ttc``
includes the ego; the hard-braking threshold is ``config["hard_braking"]``, m/s2), plus
``mean_task_saturation`` (dimensionless), ``hard_braking_frames`` (vehicle-frames below the
threshold), ``episode_min_ttc`` (s) and ``distracted`` (drivers on a secondary task now, count).

Defaults differ from ``highway-v0`` to keep it fast: 3 lanes, 20 vehicles, 10 Hz simulation.
Unknown config keys raise ``ValueError`` naming them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from highway_env import utils
from highway_env.envs.highway_env import HighwayEnv

from ..distraction import NoDistraction
from ..vehicles import DriverVehicle
from .common import (
    Baseline,
    CheckedConfig,
    ConstantPolicy,
    SafetyMetrics,
    TrafficDistraction,
    check_traffic_config,
    number,
    population_from_config,
    schedule_from_config,
    ttc_to_front,
)


def keep_lane(env: HighwayEnv) -> ConstantPolicy:
    """The keep-lane baseline: always the IDLE meta-action.

    Parameters
    ----------
    env : HighwayEnv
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


class IDMTSHighwayEnv(CheckedConfig, HighwayEnv):
    """Multi-lane highway whose traffic are IDMTS drivers from a population, optionally distracted.

    Constructed as highway-env's environments (``config``, a dict or None, and ``render_mode``),
    e.g. ``gym.make("idmts/highway-v0", config={...})``; ``config`` is merged over
    ``default_config``: highway-v0's keys plus ``population``, ``distraction`` (a
    ``make_schedule`` config, a ``DistractionSchedule`` or None) and ``hard_braking`` (m/s2,
    negative); ``other_vehicles_type`` None binds the IDMTS (or IDM+) class to ``population``.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.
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
        config = super().default_config()
        utils.update_config(config, {
            "population": "ngsim_i80",
            "distraction": None,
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
        self._hard_braking = number(cfg, "hard_braking", high=0.0)
        self._traffic_path = check_traffic_config(
            cfg, self._population, ("vehicles_count", "lanes_count", "controlled_vehicles",
                                    "simulation_frequency", "policy_frequency"))

    # -- scene --------------------------------------------------------------------------------
    def _create_vehicles(self) -> None:
        original = self.config["other_vehicles_type"]
        self.config["other_vehicles_type"] = self._traffic_path
        try:
            super()._create_vehicles()
        finally:
            self.config["other_vehicles_type"] = original
        self._start_traffic()

    def _traffic(self) -> list[DriverVehicle]:
        controlled = {id(v) for v in self.controlled_vehicles}
        return [v for v in self.road.vehicles
                if isinstance(v, DriverVehicle) and id(v) not in controlled]

    def _start_traffic(self) -> None:
        traffic = self._traffic()
        bound = self.config["other_vehicles_type"] is None
        self._distraction = TrafficDistraction(
            self._schedule if traffic else NoDistraction(), traffic, self.np_random,
            population=self._population if bound else None)
        self._distraction.apply(0.0)
        self._metrics = SafetyMetrics(self._hard_braking)
        self._step_info = self._metrics.end(self.road.vehicles)

    @property
    def distraction(self) -> TrafficDistraction:
        """The schedule applied to the traffic and the vehicles it drives."""
        return self._distraction

    # -- dynamics -----------------------------------------------------------------------------
    def _simulate(self, action: Any = None) -> None:
        freq = self.config["simulation_frequency"]
        frames = int(freq // self.config["policy_frequency"])
        self._metrics.begin()
        for frame in range(frames):
            if action is not None and not self.config["manual_control"] \
                    and self.steps % frames == 0:
                self.action_type.act(action)
            self._distraction.apply(self.steps / freq)
            self.road.act()
            self.road.step(1 / freq)
            self.steps += 1
            ego_ttc = ttc_to_front(self.vehicle) if self.vehicle is not None else math.inf
            self._metrics.frame(self.road.vehicles, ego_ttc)
            if frame < frames - 1:
                self._automatic_rendering()
        self.enable_auto_render = False
        self._step_info = self._metrics.end()

    def _info(self, obs: Any, action: Any = None) -> dict:
        info = super()._info(obs, action)
        info.update(self._step_info)
        info["distracted"] = self._distraction.n_distracted
        return info
