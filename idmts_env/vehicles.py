"""highway-env vehicle behaviours driven by the IDM+ and IDMTS laws of ``idmts_env.models``.

``IDMPlusVehicle`` and ``IDMTSVehicle`` subclass highway-env's ``IDMVehicle``: lane changes stay
MOBIL's, the longitudinal acceleration is the package's compiled scalar law
(``idmts_env.models.law``) on the bumper-to-bumper gap. They drop into any stock highway-env
environment::

    gym.make("highway-v0", config={"other_vehicles_type": "idmts_env.vehicles.IDMTSVehicle"})

Differences from ``IDMVehicle`` (all deliberate):

- Parameters are per instance (``vehicle.driver``, a scalar DriverParams), drawn from the
  class's population (``POPULATION``, a name under ``configs/populations``, a path, a mapping
  or a DriverPopulation; an instance may set ``vehicle.population``). ``randomize_behavior()``
  draws a new driver from that population unless the driver was preset
  (``driver=...`` or ``DriverVehicle.set_driver``).
- The desired speed is the driver's v0 from the population, not the spawn speed highway-env
  writes into ``target_speed``; ``target_speed`` is overwritten with v0 so that highway-env
  code that reads it (rewards, rendering) sees the driver's desired speed. As in
  ``IDMVehicle``, v0 is capped by the lane's speed limit where the lane has one.
- When MOBIL asks for the acceleration of another vehicle, a vehicle of these classes is
  predicted with its own parameters and current demand; any other vehicle with the asking
  driver's parameters and the other vehicle's ``target_speed``.
- Speed never becomes negative: highway-env integrates with forward Euler (x += v dt,
  v += a dt), so the commanded deceleration is limited to v / dt over each step.
- The command is clipped to [-MAX_BRAKING, ACC_MAX] (9 and 6 m/s2); IDMVehicle clips at +-6.

After every ``act()`` a vehicle exposes ``regime`` (0 FDR, 1 CFR, 2 BAR; the binding one when a
lane change makes the target lane's leader binding), ``task_saturation`` (TS of
``idmts_env.models.task_saturation``), ``gap`` (m, bumper to bumper, to the leader in its lane; inf
without one), ``ttc`` (s, gap / closing speed; inf when not closing in) and
``commanded_acceleration``. ``demand`` (secondary-task demand, units of nominal task capacity) is
set from outside, e.g. by a distraction schedule; ``DriverVehicle.set_distracted`` switches to a
distracted parameter set. After ``DriverVehicle.enable_impairment`` the law acts on what the
driver perceives while ``impairment`` (an ``idmts_env.impairment.Impairment``, set for the task
being done) is not None: delayed, noisy, frozen during glances away (``glancing``).

Bound classes: ``population_class`` returns a subclass bound to a population;
dotted paths ``idmts_env.vehicles.NGSIMIDMTSVehicle`` etc. name the shipped ones, and
``idmts_env.vehicles.IDMTSVehicle__<population name>`` resolves any population name of
``configs/populations``, also in a fresh process.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

from .impairment import Impairment
from .models import S_MIN, DriverParams, law, model_id, model_name
from .models.laws import desired_gap_scalar, task_saturation_scalar
from .population import DriverPopulation, check_population, load_population
from .sim.perception import PerceptionPlan, new_state, perceive_one


class DriverVehicle(IDMVehicle):
    """Base of the law-driven vehicles (use ``IDMPlusVehicle`` or ``IDMTSVehicle``)."""

    MODEL = "idm+"
    POPULATION: Any = "ngsim_i80_idmplus"
    """Population the class draws drivers from (name, path, mapping or DriverPopulation)."""
    MAX_BRAKING = 9.0
    """Largest deceleration commanded, m/s2 (about a tyre's limit on dry asphalt)."""

    def __init__(self, road, position, heading: float = 0, speed: float = 0,
                 target_lane_index=None, target_speed: float | None = None, route=None,
                 enable_lane_change: bool = True, timer: float | None = None,
                 driver: DriverParams | None = None, demand: float = 0.0) -> None:
        super().__init__(road, position, heading, speed, target_lane_index, target_speed,
                         route, enable_lane_change, timer)
        self._model_id = model_id(self.MODEL)
        self._driver: DriverParams | None = None
        self._normal: DriverParams | None = None
        self._distracted_driver: DriverParams | None = None
        self._values: tuple[float, ...] | None = None
        self._preset = False
        self.distracted = False
        self.demand = float(demand)
        self.regime = -1
        self.task_saturation = 0.0
        self.gap = math.inf
        self.ttc = math.inf
        self.commanded_acceleration = 0.0
        self.impairment: Impairment | None = None
        self.glancing = False
        self._plan: PerceptionPlan | None = None
        self._perception: tuple[np.ndarray, np.ndarray] | None = None
        self._k = 0
        self._dt = 1.0 / 15.0  # highway-env's default frame; replaced by the first step's dt
        if driver is not None:
            self.set_driver(driver)

    # -- drivers ------------------------------------------------------------------------------
    @classmethod
    def get_population(cls) -> DriverPopulation:
        """The class's population (loaded once).

        Returns
        -------
        DriverPopulation
            ``POPULATION`` loaded and checked against the class's ``MODEL``.

        Raises
        ------
        ValueError
            If the population does not fit the class's model.
        """
        pop = load_population(cls.POPULATION)
        check_population(pop, cls.MODEL, f"{cls.__name__}.POPULATION")
        return pop

    def _population(self) -> DriverPopulation:
        own = self.__dict__.get("population")
        if own is None:
            return self.get_population()
        pop = load_population(own)
        check_population(pop, self.MODEL, "population")
        return pop

    def _rng(self) -> np.random.Generator:
        rng = getattr(self.road, "np_random", None) if self.road is not None else None
        return rng if isinstance(rng, np.random.Generator) else np.random.default_rng()

    @property
    def driver(self) -> DriverParams:
        """This driver's parameters now (the distracted set while switched), SI."""
        if self._driver is None:
            self._assign(self._population().sample_one(self._rng()), preset=False)
        return self._driver

    @driver.setter
    def driver(self, params: DriverParams) -> None:
        self.set_driver(params)

    @property
    def normal_driver(self) -> DriverParams:
        """The driver's own (undistracted) parameters."""
        self.driver  # noqa: B018 - draws one if needed
        return self._normal

    @property
    def distracted_driver(self) -> DriverParams | None:
        """The parameters used while distracted (None: no switching)."""
        return self._distracted_driver

    def set_driver(self, params: DriverParams, distracted: DriverParams | None = None,
                   preset: bool = True) -> None:
        """Give this vehicle a driver.

        Parameters
        ----------
        params : DriverParams
            The driver's own parameters (scalar fields, SI).
        distracted : DriverParams, optional
            Parameters used while distracted (``set_distracted``), e.g. paper Table 4.
        preset : bool, default True
            Keep this driver through ``randomize_behavior()`` (highway-env calls it on spawn).

        Raises
        ------
        ValueError
            If a parameter set is not a scalar DriverParams.
        """
        if not isinstance(params, DriverParams) or params.shape != ():
            raise ValueError("driver must be a scalar DriverParams")
        if distracted is not None and (not isinstance(distracted, DriverParams)
                                       or distracted.shape != ()):
            raise ValueError("distracted driver must be a scalar DriverParams")
        self._distracted_driver = distracted
        self._assign(params, preset)

    def _assign(self, params: DriverParams, preset: bool) -> None:
        self._normal = params
        self._preset = preset
        self._use(self._distracted_driver if self.distracted and self._distracted_driver
                  is not None else params)

    def _use(self, p: DriverParams) -> None:
        self._driver = p
        self._values = (float(p.a), float(p.b), float(p.s0), float(p.v0), float(p.T),
                        float(p.delta), float(p.gamma), float(p.capacity))
        self.target_speed = float(p.v0)

    def set_distracted(self, flag: bool) -> None:
        """Switch to (``True``) or back from (``False``) the distracted parameter set, if any.

        Parameters
        ----------
        flag : bool
            Whether the driver is distracted now.
        """
        flag = bool(flag)
        if flag == self.distracted:
            return
        self.distracted = flag
        if self._driver is None:
            self.driver  # noqa: B018
        target = self._distracted_driver if flag and self._distracted_driver is not None \
            else self._normal
        if target is not self._driver:
            self._use(target)

    def randomize_behavior(self) -> None:
        """Draw a new driver from this vehicle's population (a preset driver is kept)."""
        if self._preset:
            return
        self._assign(self._population().sample_one(self._rng()), preset=False)

    @classmethod
    def create_from(cls, vehicle) -> DriverVehicle:
        """A vehicle of this class with another vehicle's dynamic state.

        Parameters
        ----------
        vehicle : highway_env.vehicle.kinematics.Vehicle
            The vehicle to copy; a ``DriverVehicle`` hands on its driver, distraction state,
            demand and population too.

        Returns
        -------
        DriverVehicle
            The copy.
        """
        v = super().create_from(vehicle)
        if isinstance(vehicle, DriverVehicle):
            if vehicle._normal is not None:
                v._distracted_driver = vehicle._distracted_driver
                v.distracted = vehicle.distracted
                v._assign(vehicle._normal, vehicle._preset)
            v.demand = vehicle.demand
            v.population = vehicle.__dict__.get("population")
        return v

    # -- longitudinal law ---------------------------------------------------------------------
    def _law(self, ego, front, perceived: bool = False) -> tuple[float, int, float, float]:
        """(acceleration m/s2, regime, gap m, approach rate m/s) of ``ego`` behind ``front``;
        with ``perceived`` the law acts on what this impaired driver perceives (true gap and
        approach rate returned)."""
        if isinstance(ego, DriverVehicle):
            if ego._values is None:
                ego.driver  # noqa: B018
            a, b, s0, v0, T, delta, gamma, cap = ego._values
            demand = ego.demand
            mid = ego._model_id
        else:
            if self._values is None:
                self.driver  # noqa: B018
            a, b, s0, v0, T, delta, gamma, cap = self._values
            v0 = float(getattr(ego, "target_speed", v0) or 0.0)
            demand = 0.0
            mid = self._model_id
        lane = ego.lane
        if lane is not None and lane.speed_limit is not None and v0 > lane.speed_limit:
            v0 = lane.speed_limit
        if v0 < 0.01:
            v0 = 0.01
        v = float(ego.speed)
        if front is not None:
            s = float(ego.lane_distance_to(front)) - 0.5 * (ego.LENGTH + front.LENGTH)
            dv = v - float(front.speed) * math.cos(front.heading - ego.heading)
            if s != s:  # NaN (no lane): treat as contact
                s = S_MIN
        else:
            s, dv = math.inf, 0.0
        if perceived:
            ps, pv, pdv = self._perceive(s, v, dv)
            acc, reg = law(mid, ps, pv, pdv, a, b, s0, v0, T, delta, gamma, demand, cap)
        else:
            acc, reg = law(mid, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, cap)
        return acc, reg, s, dv

    # -- impairment ---------------------------------------------------------------------------
    def enable_impairment(self, rng: np.random.Generator) -> None:
        """Start recording what this driver sees, so that ``impairment`` can act.

        From now on the vehicle keeps a short history of its stimulus (gap, own speed,
        approach rate to the leader in its lane); whenever ``impairment`` is set (by a
        distraction controller, each frame, for the task the driver is doing) the law acts on
        the perceived stimulus of ``idmts_env.impairment`` instead of the true one. Lane
        changes (MOBIL) and the target lane's leader keep the true stimulus.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of this driver's glance durations and perception errors.
        """
        self._plan = PerceptionPlan(1, rng)
        self._perception = None
        self._k = 0

    def _perceive(self, s: float, v: float, dv: float) -> tuple[float, float, float]:
        if self._plan is None or self._perception is None:  # the state starts at the first step
            return s, v, dv
        pin, glancing, xi = self._plan.step([self.impairment], self._dt)
        hist, mem = self._perception
        out = perceive_one(0, self._k, s, v, dv, pin, glancing, xi, hist, mem)
        self._k += 1
        self.glancing = bool(glancing[0])
        return out

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        """Acceleration command of ``ego_vehicle`` behind ``front_vehicle``.

        highway-env's signature; MOBIL also calls it to predict neighbours.

        Parameters
        ----------
        ego_vehicle : Vehicle
            The vehicle whose acceleration is wanted (this one, or a neighbour).
        front_vehicle : Vehicle, optional
            Its leader; ``None`` for a free road.
        rear_vehicle : Vehicle, optional
            Ignored (part of highway-env's signature).

        Returns
        -------
        float
            Acceleration (m/s2), before the clipping of ``act``.
        """
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0.0
        return self._law(ego_vehicle, front_vehicle)[0]

    def desired_gap(self, ego_vehicle, front_vehicle=None, projected: bool = True) -> float:
        """Desired centre-to-centre distance: s* of Eq. (8) with the max, plus half of both lengths.

        highway-env compares it with ``lane_distance_to``, a centre-to-centre distance.

        Parameters
        ----------
        ego_vehicle : Vehicle
            The following vehicle.
        front_vehicle : Vehicle, optional
            Its leader.
        projected : bool, default True
            Ignored (part of highway-env's signature).

        Returns
        -------
        float
            Distance (m).
        """
        p = ego_vehicle.driver if isinstance(ego_vehicle, DriverVehicle) else self.driver
        v = max(float(ego_vehicle.speed), 0.0)
        dv = v - float(front_vehicle.speed) if front_vehicle is not None else 0.0
        half = 0.5 * (ego_vehicle.LENGTH + (front_vehicle.LENGTH if front_vehicle else 0.0))
        return desired_gap_scalar(v, dv, float(p.a), float(p.b), float(p.s0), float(p.T)) + half

    def act(self, action: dict | str | None = None) -> None:
        """Choose this frame's lane, steering and acceleration.

        Lane change (MOBIL) and steering as ``IDMVehicle``; the acceleration from the driver's
        law, clipped to [-MAX_BRAKING, ACC_MAX] (m/s2). Updates ``regime``, ``gap``, ``ttc``,
        ``task_saturation`` and ``commanded_acceleration``; a crashed vehicle does nothing.

        Parameters
        ----------
        action : dict or str or None
            Ignored: the driver decides.
        """
        if self.crashed:
            return
        self.follow_road()
        if self.enable_lane_change:
            self.change_lane_policy()
        steering = float(self.steering_control(self.target_lane_index))
        steering = min(max(steering, -self.MAX_STEERING_ANGLE), self.MAX_STEERING_ANGLE)
        front, _ = self.road.neighbour_vehicles(self, self.lane_index)
        acc, reg, s, dv = self._law(self, front, perceived=self._plan is not None)
        if self.lane_index != self.target_lane_index:
            front2, _ = self.road.neighbour_vehicles(self, self.target_lane_index)
            acc2, reg2, _, _ = self._law(self, front2)
            if acc2 < acc:
                acc, reg = acc2, reg2
        acc = min(max(acc, -self.MAX_BRAKING), self.ACC_MAX)
        _, _, _, _, T, _, _, cap = self._values
        v = max(float(self.speed), 0.0)
        self.regime = int(reg)
        self.gap = s
        self.ttc = s / dv if (front is not None and dv > 0.0) else math.inf
        self.task_saturation = task_saturation_scalar(max(s, S_MIN), v, T, self.demand, cap)
        self.commanded_acceleration = acc
        Vehicle.act(self, {"steering": steering, "acceleration": acc})

    def step(self, dt: float) -> None:
        """Advance by ``dt`` with highway-env's integrator, never below zero speed.

        Parameters
        ----------
        dt : float
            Time step (s).
        """
        if dt > 0:
            self._dt = float(dt)
            if self._plan is not None and self._perception is None:
                self._perception = new_state(1, self._dt)
        if not self.crashed and dt > 0:
            floor = -max(float(self.speed), 0.0) / dt
            if self.action["acceleration"] < floor:
                self.action["acceleration"] = floor
        super().step(dt)


class IDMPlusVehicle(DriverVehicle):
    """IDM+ driver (Schakel et al. 2010): a min[free road, interaction]; no adaptation."""

    MODEL = "idm+"
    POPULATION: Any = "ngsim_i80_idmplus"


class IDMTSVehicle(DriverVehicle):
    """IDMTS driver (Eq. 10, extended with secondary-task demand): IDM+ plus the
    task-saturation behaviour-adaptation regime."""

    MODEL = "idmts"
    POPULATION: Any = "ngsim_i80"


_BASES: dict[str, type[DriverVehicle]] = {"idm+": IDMPlusVehicle, "idmts": IDMTSVehicle}
_BOUND: dict[Any, type[DriverVehicle]] = {}


def class_path(cls: type) -> str:
    """The dotted path of a class, as highway-env's ``other_vehicles_type`` takes it.

    Parameters
    ----------
    cls : type

    Returns
    -------
    str
        ``module.QualifiedName``.
    """
    return f"{cls.__module__}.{cls.__qualname__}"


def _ident(text: str) -> str:
    return re.sub(r"\W", "_", text)


def population_class(population: Any, model: str | None = None) -> type[DriverVehicle]:
    """A vehicle class drawing its drivers from ``population``.

    For a population name of ``configs/populations`` the class is also reachable by dotted
    path ``idmts_env.vehicles.<IDMTSVehicle|IDMPlusVehicle>__<name>``, e.g. as highway-env's
    ``other_vehicles_type``.

    Parameters
    ----------
    population : str, Path, mapping or DriverPopulation
        Anything ``idmts_env.population.load_population`` accepts.
    model : {"idm+", "idmts"}, optional
        The vehicles' law; default the population's own.

    Returns
    -------
    type
        A subclass of ``IDMPlusVehicle`` or ``IDMTSVehicle`` (one per population).

    Raises
    ------
    ValueError
        For another model, or an IDMTS class on an IDM+ population.
    """
    pop = load_population(population)
    model = model_name(model or pop.model)
    if model not in _BASES:
        raise ValueError(f"model must be 'idm+' or 'idmts', got {model!r}")
    check_population(pop, model)
    key = (model, str(population) if isinstance(population, (str, Path)) else id(pop))
    cls = _BOUND.get(key)
    if cls is None:
        base = _BASES[model]
        if isinstance(population, str) and re.fullmatch(r"\w+", population):
            name = f"{base.__name__}__{population}"
        else:
            name = f"{base.__name__}__{_ident(pop.name)}_{len(_BOUND)}"
        cls = type(name, (base,), {"POPULATION": pop, "__module__": __name__,
                                   "__qualname__": name,
                                   "__doc__": f"{base.__doc__} Population: {pop.name}."})
        _BOUND[key] = cls
        globals()[name] = cls
    return cls


class NGSIMIDMTSVehicle(IDMTSVehicle):
    """IDMTS drivers of NGSIM I-80 (paper Table 5)."""

    POPULATION = "ngsim_i80"


class NGSIMIDMPlusVehicle(IDMPlusVehicle):
    """IDM+ drivers of NGSIM I-80 (paper Table 5)."""

    POPULATION = "ngsim_i80_idmplus"


class SimulatorNormalIDMTSVehicle(IDMTSVehicle):
    """IDMTS drivers of the driving-simulator study, normal driving (paper Table 3)."""

    POPULATION = "simulator_normal_idmts"


class SimulatorDistractedIDMTSVehicle(IDMTSVehicle):
    """IDMTS drivers of the driving-simulator study, distracted driving (paper Table 4)."""

    POPULATION = "simulator_distracted_idmts"


class SimulatorNormalIDMPlusVehicle(IDMPlusVehicle):
    """IDM+ drivers of the driving-simulator study, normal driving (paper Table 3)."""

    POPULATION = "simulator_normal_idmplus"


class SimulatorDistractedIDMPlusVehicle(IDMPlusVehicle):
    """IDM+ drivers of the driving-simulator study, distracted driving (paper Table 4)."""

    POPULATION = "simulator_distracted_idmplus"


def __getattr__(name: str) -> Any:
    """Resolve ``IDMTSVehicle__<population>`` / ``IDMPlusVehicle__<population>`` on demand."""
    m = re.fullmatch(r"(IDMTSVehicle|IDMPlusVehicle)__(\w+)", name)
    if m is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    model = "idmts" if m.group(1) == "IDMTSVehicle" else "idm+"
    try:
        return population_class(m.group(2), model)
    except FileNotFoundError as exc:
        raise AttributeError(str(exc)) from None


__all__ = [
    "DriverVehicle", "IDMPlusVehicle", "IDMTSVehicle", "NGSIMIDMPlusVehicle",
    "NGSIMIDMTSVehicle", "SimulatorDistractedIDMPlusVehicle", "SimulatorDistractedIDMTSVehicle",
    "SimulatorNormalIDMPlusVehicle", "SimulatorNormalIDMTSVehicle", "class_path",
    "population_class",
]
