"""Gymnasium wrappers that bring IDMTS drivers, distraction and workload into any highway-env scene.

- ``IDMTSTraffic`` turns the traffic of any highway-env environment (``highway-v0``,
  ``merge-v1``, ``roundabout-v1``, ``intersection-v2``, ``racetrack-v0``, ...) into law-driven
  drivers from a population, applies a distraction schedule and task impairment at every
  simulation frame and adds the traffic metrics to ``info``. Spaces are unchanged.
- ``WorkloadControl`` adds an in-vehicle workload manager's decision (deliver or hold the
  oldest pending secondary task of each controlled driver) to the agent's action, alone or
  beside the driving action, with its reward terms and observation entries.
- ``make_wrapped`` builds a wrapped stock environment from plain arguments (picklable, for
  ``SubprocVecEnv`` workers).

``idmts/highway-v1`` is ``IDMTSTraffic`` over ``highway-v0``; ``idmts/distraction-v1`` is
``WorkloadControl`` (the ego alone, driving by its own IDMTS law) over it.

How the frame loop is hooked
----------------------------
highway-env runs ``simulation_frequency / policy_frequency`` frames per agent step, each
``road.act()`` then ``road.step(dt)``. After every reset (a reset builds a new road) the
wrappers install ``FrameHooks`` on the road: instance attributes ``act`` and ``step`` that
call the registered callbacks before ``act`` (at the frame's start time ``env.steps / f``, s)
and after ``step`` (at its end). The scene's own ``_simulate``, rewards and spawning code are
untouched, so the hook works in every scene, including scenes that spawn vehicles during the
episode (``intersection-v2``). Callbacks run in ``order``: ``IDMTSTraffic`` (order 0) writes a
driver's scheduled demand, parameter set and impairment, ``WorkloadControl`` (order 10) adds its
delivered tasks on top.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .config import (
    driver_overrides,
    hard_braking_threshold,
    number,
    paired_drivers,
    resolve_population,
)
from .distraction import (
    DEFAULT_TASKS,
    MODES,
    TASK_KEYS,
    DistractionSchedule,
    NoDistraction,
    TaskQueue,
    make_schedule,
    parse_tasks,
)
from .impairment import Impairment, TaskImpairments, impairment_from_config
from .models import IDMTS, DriverParams, model_name
from .population import DriverPopulation
from .safety import HARD_BRAKING
from .traffic import SafetyMetrics, TrafficDistraction, ttc_to_front
from .vehicles import DriverVehicle, IDMTSVehicle, class_path, population_class

WORKLOAD_OBS_NAMES: tuple[str, ...] = (
    "speed", "gap", "approach_rate", "task_saturation", "inv_ttc", "demand", "queue_fill",
    "pending_demand", "pending_wait", "task_remaining")
"""Observation entries of ``WorkloadControl``, per controlled driver, in order: speed / 30 m/s,
gap / 100 m (at most 2; 2 without a leader), approach rate / 10 m/s, task saturation (at most
5), 1 / TTC in 1/s (at most 5; 0 when not closing in), current secondary-task demand, queue
fill (pending / max_pending), demand of the oldest pending task, its waiting time / max_wait,
remaining time of the current task / 60 s (at most 2). Float32, clipped to [-10, 10]."""

TRAFFIC_INFO_EXTRAS: dict[str, str] = {
    "mean_task_saturation": "mean task saturation of the law-driven vehicle-frames "
                            "(dimensionless)",
    "hard_braking_frames": "vehicle-frames below the hard-braking threshold (count)",
    "episode_min_ttc": "minimum TTC since reset (s)",
    "distracted": "traffic drivers on a secondary task at the end of the step (count)",
    "impaired": "traffic drivers whose perception is impaired at the end of the step (count)",
    "glancing": "traffic drivers glancing away from the road at the end of the step (count)",
}
"""``info`` keys ``IDMTSTraffic`` adds beside ``idmts_env.traffic.INFO_KEYS``."""

WORKLOAD_INFO_KEYS: dict[str, str] = {
    "delivered": "tasks delivered this step (count, all controlled drivers)",
    "expired": "tasks that expired or found the queue full this step (count)",
    "arrived": "tasks that arrived this step (count)",
    "pending": "tasks waiting (count; a list, one per driver, for several drivers)",
    "demand": "demand of the delivered tasks a driver is doing now (units of nominal task "
              "capacity; a list for several drivers)",
    "regime": "the controlled driver's regime (0 FDR, 1 CFR, 2 BAR, -1 before its first "
              "frame; a list for several drivers)",
    "task_saturation": "the controlled driver's task saturation (dimensionless; a list for "
                       "several drivers)",
    "reward_terms": "the workload reward terms of the step (dict of str to float)",
    "episode_delivered": "tasks delivered since reset (count)",
    "episode_expired": "tasks expired since reset (count)",
    "episode_arrived": "tasks arrived since reset (count)",
}
"""``info`` keys ``WorkloadControl`` adds."""

_ORDER_TRAFFIC = 0
_ORDER_WORKLOAD = 10


def _reject(unknown: Mapping[str, Any], owner: str) -> None:
    if unknown:
        raise ValueError(f"unknown {owner} keyword(s) {sorted(unknown)}")


def _highway_env(env: gym.Env) -> Any:
    base = env.unwrapped
    if not (hasattr(base, "road") and hasattr(base, "controlled_vehicles")
            and hasattr(base, "config")):
        raise ValueError(f"{type(base).__name__} is not a highway-env environment (it lacks "
                         "road, controlled_vehicles or config)")
    return base


class FrameHooks:
    """Callbacks around every simulation frame of one highway-env road.

    Installed by ``FrameHooks.of(env)`` (once per road: a reset builds a new road). The road's
    ``act`` and ``step`` become instance attributes that call the ``before`` callbacks with the
    frame's start time (s) and then the road's own ``act``, and the road's own ``step`` and then
    the ``after`` callbacks with the frame's end time (s).

    Parameters
    ----------
    env : highway_env.envs.common.abstract.AbstractEnv
        The unwrapped environment (its ``steps`` counts frames, its config gives the
        simulation frequency).

    Attributes
    ----------
    written : dict
        ``id(vehicle)`` -> the driver attributes (``"demand"``, ``"distracted"``,
        ``"impairment"``) that a callback of a lower order rewrites at every frame; higher
        orders add to them instead of replacing them.
    """

    ATTR = "_idmts_frame_hooks"

    def __init__(self, env: Any) -> None:
        self.env = env
        road = env.road
        self._before: list[tuple[int, int, Callable[[float], None]]] = []
        self._after: list[tuple[int, int, Callable[[float], None]]] = []
        self.written: dict[int, set[str]] = {}
        act, step = road.act, road.step

        def hooked_act() -> None:
            t = env.steps * (1.0 / env.config["simulation_frequency"])
            for _, _, fn in self._before:
                fn(t)
            act()

        def hooked_step(dt: float) -> None:
            step(dt)
            t = (env.steps + 1) * (1.0 / env.config["simulation_frequency"])
            for _, _, fn in self._after:
                fn(t)

        road.act = hooked_act
        road.step = hooked_step

    @classmethod
    def of(cls, env: Any) -> FrameHooks:
        """The hooks of the environment's current road (installed on first use).

        Parameters
        ----------
        env : highway_env.envs.common.abstract.AbstractEnv
            The unwrapped environment, after ``reset``.

        Returns
        -------
        FrameHooks
        """
        hooks = env.road.__dict__.get(cls.ATTR)
        if hooks is None:
            hooks = cls(env)
            env.road.__dict__[cls.ATTR] = hooks
        return hooks

    def add(self, order: int, before: Callable[[float], None] | None = None,
            after: Callable[[float], None] | None = None) -> None:
        """Register callbacks.

        Parameters
        ----------
        order : int
            Lower orders run first.
        before : callable or None
            Called with the frame's start time (s) before the road's ``act``.
        after : callable or None
            Called with the frame's end time (s) after the road's ``step``.
        """
        n = len(self._before) + len(self._after)
        if before is not None:
            self._before.append((order, n, before))
            self._before.sort(key=lambda e: e[:2])
        if after is not None:
            self._after.append((order, n + 1, after))
            self._after.sort(key=lambda e: e[:2])


# -- IDMTS traffic ------------------------------------------------------------------------------
class IDMTSTraffic(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Law-driven (IDMTS or IDM+) traffic, distraction and traffic metrics for a highway-env env.

    On every reset the wrapper sets the scene's ``config["other_vehicles_type"]`` to the class
    bound to ``population`` (so the scene spawns law-driven drivers, also during the episode),
    then re-classes any other behavioural vehicle (a highway-env ``IDMVehicle`` that is not a
    ``DriverVehicle``, e.g. racetrack's hard-coded traffic) with ``create_from``, keeping its
    position, speed, target lane and route. Vehicles without a behaviour (parked cars) and the
    controlled vehicles are left alone. The distraction schedule and the impairment are applied
    at every simulation frame (module docstring); schedule index i is the i-th traffic vehicle
    in spawn order, and a vehicle spawned later takes the index of one that left the road.

    ``info`` (after ``reset`` and ``step``) gets the keys of ``idmts_env.traffic.INFO_KEYS``
    (over the frames of the step and the vehicles of ``metrics``) and ``TRAFFIC_INFO_EXTRAS``.
    Observation and action spaces are the wrapped env's. All randomness comes from the wrapped
    env's ``np_random``, so a reset seed fixes the episode.

    Parameters
    ----------
    env : gymnasium.Env
        A highway-env environment (any scene), possibly wrapped.
    population : str, Path, Mapping or DriverPopulation, default "ngsim_i80"
        The traffic's population (a name of ``configs/populations``, a path or a mapping of
        the population layout).
    distraction : Mapping, DistractionSchedule, str or None
        A ``idmts_env.distraction.make_schedule`` config; None: nobody distracted.
    impairment : None, str, Mapping or TaskImpairments
        ``idmts_env.impairment.impairment_from_config`` value: how each task kind of the
        schedule impairs perception (None: no impairment).
    hard_braking : float, default -3.0
        Acceleration below which a frame is a hard-braking event (m/s2, <= 0).
    other_vehicles_type : str, type or None
        None: the class bound to ``population``; else a vehicle class or its dotted path,
        given to the scene as is (a ``DriverVehicle`` class also re-classes hard-coded
        traffic).
    metrics : {"all", "ego"}, default "all"
        Vehicles the metrics cover: every vehicle on the road (``min_ttc`` includes the ego's
        TTC to its leader) or the ego vehicle alone.

    Raises
    ------
    ValueError
        For an unknown keyword or a bad value, naming it.
    """

    def __init__(self, env: gym.Env, *, population: Any = "ngsim_i80",
                 distraction: Mapping[str, Any] | DistractionSchedule | str | None = None,
                 impairment: Any = None, hard_braking: float = HARD_BRAKING,
                 other_vehicles_type: str | type | None = None, metrics: str = "all",
                 **unknown: Any) -> None:
        _reject(unknown, "IDMTSTraffic")
        gym.utils.RecordConstructorArgs.__init__(
            self, population=population, distraction=distraction, impairment=impairment,
            hard_braking=hard_braking, other_vehicles_type=other_vehicles_type, metrics=metrics)
        gym.Wrapper.__init__(self, env)
        self._base = _highway_env(env)
        self.population: DriverPopulation = resolve_population(population, "population")
        try:
            self.schedule = make_schedule(distraction)
        except (ValueError, FileNotFoundError) as exc:
            raise ValueError(f"distraction: {exc}") from None
        if self.schedule.switches and not isinstance(self.schedule.distracted, DriverParams):
            resolve_population(self.schedule.distracted, "distraction")
        self.impairment: TaskImpairments | None = impairment_from_config(impairment)
        self.hard_braking = hard_braking_threshold({"hard_braking": hard_braking})
        if metrics not in ("all", "ego"):
            raise ValueError(f"metrics must be 'all' or 'ego', got {metrics!r}")
        self.metrics_over = metrics
        from highway_env import utils

        if other_vehicles_type is None:
            cls = population_class(population if isinstance(population, str)
                                   else self.population)
        elif isinstance(other_vehicles_type, type):
            cls = other_vehicles_type
        else:
            try:
                cls = utils.class_from_path(other_vehicles_type)
            except (ImportError, AttributeError, ValueError) as exc:
                raise ValueError(f"other_vehicles_type: {exc}") from None
        # a class bound to this population draws its drivers from it (the schedule's draws too)
        self._bound = issubclass(cls, DriverVehicle) and cls.POPULATION is self.population
        self.traffic_path = class_path(cls)
        self.traffic_class: type = cls
        self._law_driven = isinstance(cls, type) and issubclass(cls, DriverVehicle)
        self._distraction: TrafficDistraction | None = None
        self._metrics: SafetyMetrics | None = None
        self._step_info: dict[str, Any] = {}

    # -- public state -------------------------------------------------------------------------
    @property
    def distraction(self) -> TrafficDistraction:
        """The schedule applied to the traffic and the vehicles it drives (after reset)."""
        if self._distraction is None:
            raise RuntimeError("call reset() first")
        return self._distraction

    @property
    def traffic(self) -> list[DriverVehicle]:
        """The law-driven, non-controlled vehicles on the road now, in road order."""
        base = self._base
        if base.road is None:
            return []
        controlled = {id(v) for v in base.controlled_vehicles}
        return [v for v in base.road.vehicles
                if isinstance(v, DriverVehicle) and id(v) not in controlled]

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        """Reset the scene with law-driven traffic and start the schedule.

        Parameters
        ----------
        seed : int or None
            Seed of the wrapped env's generator (traffic, drivers, schedule).
        options : dict or None
            Passed to the wrapped env.

        Returns
        -------
        observation : Any
            The wrapped env's observation.
        info : dict
            The wrapped env's info and the traffic metrics (class docstring).
        """
        base = self._base
        base.config["other_vehicles_type"] = self.traffic_path
        obs, info = self.env.reset(seed=seed, options=options)
        self._reclass()
        traffic = self.traffic
        rng = base.np_random
        self._distraction = TrafficDistraction(
            self.schedule if traffic else NoDistraction(), traffic, rng,
            population=self.population if self._bound else None,
            impairment=self.impairment if traffic else None)
        self._slot_rng = rng
        self._seen = tuple(map(id, base.road.vehicles))
        self._metrics = SafetyMetrics(self.hard_braking)
        hooks = FrameHooks.of(base)
        self._hooks = hooks
        self._mark_written()
        hooks.add(_ORDER_TRAFFIC, before=self._before_frame, after=self._after_frame)
        self._distraction.apply(0.0)
        self._step_info = self._metrics.end(self._tracked())
        return obs, self._add_info(info)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the wrapped env; the hooks apply the schedule and collect the metrics.

        Parameters
        ----------
        action : Any
            The wrapped env's action.

        Returns
        -------
        tuple
            The wrapped env's ``(observation, reward, terminated, truncated, info)``, with the
            traffic metrics of the step in ``info``.
        """
        if self._metrics is None:
            raise RuntimeError("call reset() before step()")
        self._metrics.begin()
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._step_info = self._metrics.end()
        self._sync()  # vehicles the scene spawned after its frames (intersection-v2)
        return obs, reward, terminated, truncated, self._add_info(info)

    # -- frames -------------------------------------------------------------------------------
    def _tracked(self) -> list[Any]:
        base = self._base
        if self.metrics_over == "ego":
            return [base.vehicle] if base.vehicle is not None else []
        return list(base.road.vehicles)

    def _before_frame(self, t: float) -> None:
        self._sync()
        self._distraction.apply(t)

    def _after_frame(self, t: float) -> None:
        base = self._base
        ego = base.vehicle
        if self.metrics_over == "ego":
            if ego is None:
                return
            extra = math.inf if isinstance(ego, DriverVehicle) else ttc_to_front(ego)
            self._metrics.frame([ego], extra)
        else:
            extra = ttc_to_front(ego) if ego is not None else math.inf
            self._metrics.frame(base.road.vehicles, extra)

    def _reclass(self) -> bool:
        """Re-class behavioural non-controlled vehicles that are not law-driven yet."""
        if not self._law_driven:
            return False
        from highway_env.vehicle.behavior import IDMVehicle

        base = self._base
        controlled = {id(v) for v in base.controlled_vehicles}
        changed = False
        vehicles = base.road.vehicles
        for i, v in enumerate(vehicles):
            if isinstance(v, IDMVehicle) and not isinstance(v, DriverVehicle) \
                    and id(v) not in controlled:
                new = self.traffic_class.create_from(v)
                new.enable_lane_change = getattr(v, "enable_lane_change", True)
                vehicles[i] = new
                changed = True
        return changed

    def _sync(self) -> None:
        """Give vehicles that appeared since the last frame a schedule index, if one is free."""
        base = self._base
        ids = tuple(map(id, base.road.vehicles))
        if ids == self._seen:
            return
        self._reclass()
        self._seen = tuple(map(id, base.road.vehicles))
        dist = self._distraction
        if not dist.vehicles:
            return
        on_road = set(self._seen)
        slotted = {id(v) for v in dist.vehicles}
        free = [i for i, v in enumerate(dist.vehicles) if id(v) not in on_road]
        for v in self.traffic:
            if not free:
                break
            if id(v) not in slotted:
                dist.replace(free.pop(0), v, self._slot_rng)
        self._mark_written()

    def _mark_written(self) -> None:
        keys = {"demand"}
        if self.schedule.switches:
            keys.add("distracted")
        if self.impairment is not None:
            keys.add("impairment")
        for v in self._distraction.vehicles:
            self._hooks.written[id(v)] = keys

    def _add_info(self, info: dict[str, Any]) -> dict[str, Any]:
        info = dict(info)
        info.update(self._step_info)
        ego = self._base.vehicle
        info["crashed"] = bool(ego.crashed) if ego is not None else False
        traffic = self.traffic
        info["distracted"] = sum(bool(v.distracted or v.demand > 0) for v in traffic)
        info["impaired"] = sum(v.impairment is not None for v in traffic)
        info["glancing"] = sum(bool(v.glancing) for v in traffic)
        return info


# -- workload -----------------------------------------------------------------------------------
class _Queue(TaskQueue):
    """One controlled driver's task queue, with the values the frame's other writers set
    (the base its tasks add to)."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.base_demand = 0.0
        self.base_distracted = False
        self.base_impairment: Impairment | None = None


class WorkloadControl(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """An in-vehicle workload manager's decision for IDMTS drivers, as an agent's action.

    Secondary tasks arrive for each controlled driver at random (Poisson, ``task_rate`` per s,
    drawn at every simulation frame) and wait in a queue of at most ``max_pending``; a task not
    delivered within ``max_wait`` s expires, and one arriving at a full queue is lost (counted
    as expired). At every agent step the agent delivers (1) or holds (0) the oldest pending
    task of each controlled driver. A delivered task is an active task of that driver for its
    duration (lognormal, drawn at arrival): its demand adds to the driver's task demand
    (``mode: additive``) and/or the driver switches to a parameter set of
    ``distracted_population`` (``mode: switch``), and with ``impairment`` the task's kind
    impairs the driver's perception (``TaskImpairments.of(kind)``).

    Action space: with ``drive=False`` the decision alone, ``Discrete(2)`` for one driver,
    ``MultiBinary(n)`` for n; with ``drive=True`` a ``Dict`` ``{"drive": <the wrapped env's
    action space>, "workload": <the decision>}``. Observation space: ``observation="replace"``
    gives the workload entries alone (``WORKLOAD_OBS_NAMES``; shape (10,) for one driver, (n,
    10) for n); ``"concat"`` (the default, ``"auto"``, when the wrapped observation is a Box)
    the wrapped observation flattened, then the workload entries, as one float32 Box;
    ``"dict"`` (the default otherwise) a ``Dict`` ``{"obs": <wrapped>, "workload": Box}``.

    Reward: ``env_reward`` times the wrapped env's reward, plus, summed over the controlled
    drivers, ``delivery_reward * delivered - ttc_penalty * [min TTC < ttc_threshold] -
    hard_braking_penalty * [a frame below hard_braking] - collision_penalty * [crashed this
    step] - expiry_penalty * expired``. ``info`` gets ``WORKLOAD_INFO_KEYS``.

    Parameters
    ----------
    env : gymnasium.Env
        A highway-env environment, usually ``IDMTSTraffic``-wrapped.
    drivers : "ego" or sequence of int, default "ego"
        ``"ego"``: the ego vehicle becomes an ``IDMTSVehicle`` drawn from ``ego_population``
        (with ``ego_driver`` overrides) that drives by its own law (needs ``drive=False``);
        indices: these law-driven traffic vehicles (road order after reset, as the schedule
        indices of ``IDMTSTraffic``).
    drive : bool, default False
        Keep the driving action beside the decision (a ``Dict`` action).
    tasks : sequence of Mapping, default ``DEFAULT_TASKS``
        Task kinds (``parse_tasks``).
    task_rate : float, default 0.1
        Arrivals per s and driver.
    max_pending : int, default 3
        Queue length.
    max_wait : float, default 30.0
        Waiting time after which a pending task expires (s).
    mode : {"additive", "switch", "both"}, default "additive"
        How a delivered task acts.
    distracted_population : str or Mapping, default "simulator_distracted_idmts"
        Distracted parameter sets of the switch modes.
    ego_population : str or Mapping, default "ngsim_i80"
        Population of the ego driver (IDMTS), with ``drivers="ego"``.
    ego_driver : Mapping or None
        ``DriverParams`` fields overriding the ego's draw, e.g. ``{"delta": 0.8}``.
    impairment : None, str, Mapping or TaskImpairments
        How a delivered task's kind impairs perception (``impairment_from_config``).
    delivery_reward, ttc_penalty, hard_braking_penalty, collision_penalty, expiry_penalty
        Reward weights (>= 0); defaults 1, 1, 1, 10, 0.
    ttc_threshold : float, default 2.0
        TTC below which the TTC penalty applies (s).
    hard_braking : float, default -3.0
        Hard-braking threshold (m/s2, <= 0).
    env_reward : float or None
        Weight of the wrapped env's reward; None: 0 with ``drive=False``, 1 with ``drive=True``.
    terminate_on_collision : bool or None
        None: the wrapped env's ``terminated``; True: also when a controlled driver crashed;
        False: never terminated (episodes end by truncation).
    observation : {"auto", "concat", "dict", "replace"}, default "auto"
        Observation layout (above).

    Raises
    ------
    ValueError
        For an unknown keyword or a bad value, naming it.
    """

    def __init__(self, env: gym.Env, *, drivers: str | Sequence[int] = "ego",
                 drive: bool = False, tasks: Sequence[Mapping[str, Any]] = DEFAULT_TASKS,
                 task_rate: float = 0.1, max_pending: int = 3, max_wait: float = 30.0,
                 mode: str = "additive",
                 distracted_population: Any = "simulator_distracted_idmts",
                 ego_population: Any = "ngsim_i80", ego_driver: Mapping[str, float] | None = None,
                 impairment: Any = None, delivery_reward: float = 1.0, ttc_threshold: float = 2.0,
                 ttc_penalty: float = 1.0, hard_braking: float = HARD_BRAKING,
                 hard_braking_penalty: float = 1.0, collision_penalty: float = 10.0,
                 expiry_penalty: float = 0.0, env_reward: float | None = None,
                 terminate_on_collision: bool | None = None, observation: str = "auto",
                 **unknown: Any) -> None:
        _reject(unknown, "WorkloadControl")
        gym.utils.RecordConstructorArgs.__init__(
            self, drivers=drivers, drive=drive, tasks=tasks, task_rate=task_rate,
            max_pending=max_pending, max_wait=max_wait, mode=mode,
            distracted_population=distracted_population, ego_population=ego_population,
            ego_driver=ego_driver, impairment=impairment, delivery_reward=delivery_reward,
            ttc_threshold=ttc_threshold, ttc_penalty=ttc_penalty, hard_braking=hard_braking,
            hard_braking_penalty=hard_braking_penalty, collision_penalty=collision_penalty,
            expiry_penalty=expiry_penalty, env_reward=env_reward,
            terminate_on_collision=terminate_on_collision, observation=observation)
        gym.Wrapper.__init__(self, env)
        self._base = _highway_env(env)
        if drivers == "ego":
            if drive:
                raise ValueError("drivers='ego' needs drive=False: the ego then drives by its "
                                 "own IDMTS law; pass traffic indices to manage followers "
                                 "beside a driving action")
            self._ego = True
            self.n_drivers = 1
            self._indices: tuple[int, ...] = ()
        else:
            if isinstance(drivers, str) or not isinstance(drivers, Sequence) or not drivers:
                raise ValueError(f"drivers must be 'ego' or a non-empty sequence of traffic "
                                 f"indices, got {drivers!r}")
            idx = []
            for d in drivers:
                if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 0:
                    raise ValueError(f"drivers: {d!r} is not a traffic index (int >= 0)")
                idx.append(int(d))
            if len(set(idx)) != len(idx):
                raise ValueError(f"drivers: repeated index in {list(drivers)}")
            self._ego = False
            self.n_drivers = len(idx)
            self._indices = tuple(idx)
        self.drive = bool(drive)
        self.tasks, self.shares = parse_tasks(tasks)
        self.task_rate = number({"task_rate": task_rate}, "task_rate", low=0.0)
        if isinstance(max_pending, bool) or not isinstance(max_pending, (int, np.integer)) \
                or max_pending < 1:
            raise ValueError(f"max_pending must be an integer >= 1, got {max_pending!r}")
        self.max_pending = int(max_pending)
        self.max_wait = number({"max_wait": max_wait}, "max_wait", low=0.0, strict=True)
        if mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}, got {mode!r}")
        self.mode = mode
        idmts = model_name(IDMTS)
        self._dist_pop = (resolve_population(distracted_population, "distracted_population",
                                             idmts) if mode != "additive" else None)
        self._ego_pop = resolve_population(ego_population, "ego_population", idmts) \
            if self._ego else None
        ego_driver = driver_overrides(ego_driver, "ego_driver") or None
        if ego_driver is not None:
            if self._ego_pop is not None:
                probe = self._ego_pop.sample(1, np.random.default_rng(0))[0].to_dict()
                try:
                    DriverParams(**{**probe, **ego_driver})
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"ego_driver: {exc}") from None
        self.ego_driver = dict(ego_driver) if ego_driver else None
        self.impairment = impairment_from_config(impairment)
        self.weights = {}
        for key, val in (("delivery_reward", delivery_reward), ("ttc_penalty", ttc_penalty),
                         ("hard_braking_penalty", hard_braking_penalty),
                         ("collision_penalty", collision_penalty),
                         ("expiry_penalty", expiry_penalty)):
            self.weights[key] = number({key: val}, key, low=0.0)
        self.ttc_threshold = number({"ttc_threshold": ttc_threshold}, "ttc_threshold", low=0.0)
        self.hard_braking = hard_braking_threshold({"hard_braking": hard_braking})
        self.env_reward = (float(self.drive) if env_reward is None else
                           number({"env_reward": env_reward}, "env_reward"))
        if terminate_on_collision not in (None, True, False):
            raise ValueError(f"terminate_on_collision must be None or a bool, got "
                             f"{terminate_on_collision!r}")
        self.terminate_on_collision = terminate_on_collision
        if observation not in ("auto", "concat", "dict", "replace"):
            raise ValueError(f"observation must be 'auto', 'concat', 'dict' or 'replace', got "
                             f"{observation!r}")
        inner_obs = env.observation_space
        if observation == "auto":
            observation = "concat" if isinstance(inner_obs, spaces.Box) else "dict"
        if observation == "concat" and not isinstance(inner_obs, spaces.Box):
            raise ValueError("observation='concat' needs a Box observation; use 'dict'")
        self.observation_layout = observation
        shape = (len(WORKLOAD_OBS_NAMES),) if self.n_drivers == 1 else \
            (self.n_drivers, len(WORKLOAD_OBS_NAMES))
        self.workload_space = spaces.Box(-10.0, 10.0, shape=shape, dtype=np.float32)
        if observation == "replace":
            self.observation_space = self.workload_space
        elif observation == "dict":
            self.observation_space = spaces.Dict({"obs": inner_obs,
                                                  "workload": self.workload_space})
        else:
            n = int(np.prod(self.workload_space.shape))
            low = np.concatenate([np.asarray(inner_obs.low, np.float32).ravel(),
                                  np.full(n, -10.0, np.float32)])
            high = np.concatenate([np.asarray(inner_obs.high, np.float32).ravel(),
                                   np.full(n, 10.0, np.float32)])
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.decision_space = spaces.Discrete(2) if self.n_drivers == 1 else \
            spaces.MultiBinary(self.n_drivers)
        self.action_space = (spaces.Dict({"drive": env.action_space,
                                          "workload": self.decision_space})
                             if self.drive else self.decision_space)
        self.drivers: list[DriverVehicle] = []
        self._queues: list[_Queue] = []

    # -- scene --------------------------------------------------------------------------------
    def _start(self) -> None:
        base = self._base
        rng = base.np_random
        if self._ego:
            old = base.vehicle
            normal, distracted = paired_drivers(self._ego_pop, self._dist_pop, 1, rng)
            normal = normal[0]
            if self.ego_driver:
                normal = normal.replace(**self.ego_driver)
            ego = IDMTSVehicle(base.road, old.position, old.heading, old.speed)
            ego.set_driver(normal, distracted[0] if distracted is not None else None)
            vehicles = base.road.vehicles
            vehicles[next(i for i, v in enumerate(vehicles) if v is old)] = ego
            base.controlled_vehicles[0] = ego
            self.drivers = [ego]
        else:
            controlled = {id(v) for v in base.controlled_vehicles}
            traffic = [v for v in base.road.vehicles
                       if isinstance(v, DriverVehicle) and id(v) not in controlled]
            over = [i for i in self._indices if i >= len(traffic)]
            if over:
                raise ValueError(f"drivers: index(es) {over} but the scene has "
                                 f"{len(traffic)} law-driven traffic vehicles")
            self.drivers = [traffic[i] for i in self._indices]
            if self._dist_pop is not None:
                dparams = self._dist_pop.sample(len(self.drivers), rng)
                for k, v in enumerate(self.drivers):
                    v.set_driver(v.normal_driver, dparams[k])
        self._hooks = FrameHooks.of(base)
        if self.impairment is not None:
            for v, child in zip(self.drivers, rng.spawn(len(self.drivers)), strict=True):
                if "impairment" not in self._hooks.written.get(id(v), ()):
                    v.enable_impairment(child)
        self._queues = [_Queue(self.tasks, self.shares, self.max_pending, self.max_wait)
                        for _ in self.drivers]
        self._metrics = [SafetyMetrics(self.hard_braking) for _ in self.drivers]
        self._ep = {"delivered": 0, "expired": 0, "arrived": 0}
        self._frame_counts = {"expired": 0, "arrived": 0}
        self._hooks.add(_ORDER_WORKLOAD, before=self._before_frame, after=self._after_frame)
        self._apply(0.0, fresh=True)

    # -- tasks --------------------------------------------------------------------------------
    def _apply(self, t: float, fresh: bool) -> None:
        """Expire finished tasks and set each driver's demand, parameter set and impairment.

        ``fresh``: a lower-order callback may just have rewritten the drivers (frame start),
        so their current values are the base the tasks add to.
        """
        for v, q in zip(self.drivers, self._queues, strict=True):
            q.finish(t)
            written = self._hooks.written.get(id(v), ())
            if fresh:
                q.base_demand = float(v.demand) if "demand" in written else 0.0
                q.base_distracted = bool(v.distracted) if "distracted" in written else False
                q.base_impairment = v.impairment if "impairment" in written else None
            v.demand = q.base_demand + (q.demand() if self.mode != "switch" else 0.0)
            if self.mode != "additive":
                v.set_distracted(q.base_distracted or bool(q.active))
            if self.impairment is not None:
                imp = q.base_impairment
                for _, k in q.active:
                    ti = self.impairment.of(self.tasks[k].name)
                    if ti is not None:
                        imp = ti if imp is None else imp.combine(ti)
                v.impairment = imp if imp is not None and imp.impairs else None

    def _before_frame(self, t: float) -> None:
        self._apply(t, fresh=True)

    def _after_frame(self, t: float) -> None:
        rng = self._base.np_random
        dt = 1.0 / self._base.config["simulation_frequency"]
        p_arrive = 1.0 - math.exp(-self.task_rate * dt)
        for v, q, m in zip(self.drivers, self._queues, self._metrics, strict=True):
            m.frame([v])
            self._frame_counts["expired"] += q.expire(t)
            arrived, lost = q.arrive(t, p_arrive if self.task_rate > 0 else 0.0, rng)
            self._frame_counts["arrived"] += arrived
            self._frame_counts["expired"] += lost

    def current_demand(self, i: int = 0) -> float:
        """Demand of the delivered tasks driver ``i`` is doing now.

        Parameters
        ----------
        i : int
            Index among the controlled drivers.

        Returns
        -------
        float
            Units of nominal task capacity.
        """
        return self._queues[i].demand()

    def pending(self, i: int = 0) -> int:
        """Tasks waiting for driver ``i`` (count).

        Parameters
        ----------
        i : int
            Index among the controlled drivers.

        Returns
        -------
        int
        """
        return len(self._queues[i].pending)

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        """Reset the wrapped env and the task queues.

        Parameters
        ----------
        seed : int or None
            Seed of the wrapped env's generator.
        options : dict or None
            Passed to the wrapped env.

        Returns
        -------
        observation : Any
            As the observation space says.
        info : dict
            The wrapped env's info and ``WORKLOAD_INFO_KEYS``.
        """
        obs, info = self.env.reset(seed=seed, options=options)
        self._start()
        self._last = {"delivered": 0, "expired": 0, "arrived": 0, "reward_terms": {}}
        return self._observation(obs), self._add_info(info)

    def _decisions(self, action: Any) -> tuple[Any, np.ndarray]:
        if self.drive:
            if not isinstance(action, Mapping) or set(action) != {"drive", "workload"}:
                raise ValueError("action must be a mapping {'drive': ..., 'workload': ...}")
            drive, work = action["drive"], action["workload"]
        else:
            drive, work = None, action
        dec = np.asarray(work).reshape(-1)
        if dec.size != self.n_drivers or not np.all((dec == 0) | (dec == 1)):
            raise ValueError(f"workload action must be 0 (hold) or 1 (deliver) for each of "
                             f"the {self.n_drivers} driver(s), got {work!r}")
        return drive, dec.astype(np.int64)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Deliver or hold each driver's oldest pending task, then step the wrapped env.

        Parameters
        ----------
        action : Any
            As the action space says: 1 delivers the oldest pending task (nothing happens when
            none waits), 0 holds it.

        Returns
        -------
        tuple
            ``(observation, reward, terminated, truncated, info)`` (class docstring).

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For a malformed action.
        """
        if not self._queues:
            raise RuntimeError("call reset() before step()")
        drive, dec = self._decisions(action)
        base = self._base
        t0 = base.steps * (1.0 / base.config["simulation_frequency"])
        delivered = 0
        for q, d in zip(self._queues, dec, strict=True):
            if d == 1 and q.deliver(t0):
                delivered += 1
        self._frame_counts = {"expired": 0, "arrived": 0}
        for m in self._metrics:
            m.begin()
        obs, reward, terminated, truncated, info = self.env.step(drive)
        t1 = base.steps * (1.0 / base.config["simulation_frequency"])
        self._apply(t1, fresh=False)
        ends = [m.end() for m in self._metrics]
        expired, arrived = self._frame_counts["expired"], self._frame_counts["arrived"]
        w = self.weights
        terms = {
            "delivery": w["delivery_reward"] * delivered,
            "ttc": -w["ttc_penalty"] * sum(float(e["min_ttc"] < self.ttc_threshold)
                                           for e in ends),
            "hard_braking": -w["hard_braking_penalty"] * sum(
                float(e["hard_braking_frames"] > 0) for e in ends),
            "collision": -w["collision_penalty"] * sum(float(e["collisions"] > 0)
                                                       for e in ends),
            "expiry": -w["expiry_penalty"] * expired,
        }
        total = float(sum(terms.values()))
        if self.env_reward:
            total += self.env_reward * float(reward)
        self._ep["delivered"] += delivered
        self._ep["expired"] += expired
        self._ep["arrived"] += arrived
        self._last = {"delivered": delivered, "expired": expired, "arrived": arrived,
                      "reward_terms": terms}
        if self.terminate_on_collision is False:
            terminated = False
        elif self.terminate_on_collision:
            terminated = bool(terminated) or any(bool(v.crashed) for v in self.drivers)
        return self._observation(obs), total, bool(terminated), bool(truncated), \
            self._add_info(info)

    # -- observation and info -----------------------------------------------------------------
    def _workload_obs(self) -> np.ndarray:
        t = self._base.steps * (1.0 / self._base.config["simulation_frequency"])
        rows = []
        for i, (v, q) in enumerate(zip(self.drivers, self._queues, strict=True)):
            gap = v.gap if math.isfinite(v.gap) else 200.0
            dv = v.gap / v.ttc if math.isfinite(v.ttc) and v.ttc > 0 else 0.0
            inv_ttc = 0.0 if not math.isfinite(v.ttc) else (5.0 if v.ttc <= 0.2 else 1 / v.ttc)
            rows.append([
                v.speed / 30.0, min(gap / 100.0, 2.0), dv / 10.0, min(v.task_saturation, 5.0),
                inv_ttc, self.current_demand(i), *q.features(t)])
        obs = np.array(rows, dtype=np.float64).reshape(self.workload_space.shape)
        obs = np.nan_to_num(obs, nan=0.0, posinf=10.0, neginf=-10.0)
        return np.clip(obs, -10.0, 10.0).astype(np.float32)

    def _observation(self, inner: Any) -> Any:
        work = self._workload_obs()
        if self.observation_layout == "replace":
            return work
        if self.observation_layout == "dict":
            return {"obs": inner, "workload": work}
        return np.concatenate([np.asarray(inner, np.float32).ravel(), work.ravel()])

    def _add_info(self, info: dict[str, Any]) -> dict[str, Any]:
        info = dict(info)
        info.update(self._last)
        one = self.n_drivers == 1
        per = {
            "pending": [len(q.pending) for q in self._queues],
            "demand": [self.current_demand(i) for i in range(self.n_drivers)],
            "regime": [int(v.regime) for v in self.drivers],
            "task_saturation": [float(v.task_saturation) for v in self.drivers],
        }
        for key, vals in per.items():
            info[key] = vals[0] if one else vals
        info.update({f"episode_{k}": n for k, n in self._ep.items()})
        return info


# -- factory ------------------------------------------------------------------------------------
def make_wrapped(env_id: str, config: Mapping[str, Any] | None = None,
                 traffic: Mapping[str, Any] | None = None,
                 workload: Mapping[str, Any] | None = None,
                 render_mode: str | None = None) -> gym.Env:
    """``gym.make`` a highway-env scene and wrap it in ``IDMTSTraffic`` (and ``WorkloadControl``).

    A module-level function, so ``functools.partial(make_wrapped, "merge-v1", ...)`` pickles
    into ``SubprocVecEnv`` workers.

    Parameters
    ----------
    env_id : str
        A highway-env id, e.g. ``"merge-v1"`` (highway-env is imported first).
    config : Mapping or None
        The scene's config (``gym.make(env_id, config=...)``).
    traffic : Mapping or None
        Keywords of ``IDMTSTraffic``.
    workload : Mapping or None
        Keywords of ``WorkloadControl``; None: no workload control.
    render_mode : str or None
        Passed to ``gym.make``.

    Returns
    -------
    gymnasium.Env
        The wrapped environment.

    Raises
    ------
    ValueError
        For an unknown keyword of either wrapper, naming it.
    """
    import highway_env  # noqa: F401  (registers the stock ids)

    for name, value in (("traffic", traffic), ("workload", workload)):
        if value is not None and not isinstance(value, Mapping):
            raise ValueError(f"{name} must be a mapping of keywords, got {value!r}")
    kwargs: dict[str, Any] = {"render_mode": render_mode}
    if config is not None:
        kwargs["config"] = dict(config)
    env = IDMTSTraffic(gym.make(env_id, **kwargs), **dict(traffic or {}))
    if workload is not None:
        env = WorkloadControl(env, **dict(workload))
    return env


__all__ = ["DEFAULT_TASKS", "TASK_KEYS", "TRAFFIC_INFO_EXTRAS", "WORKLOAD_INFO_KEYS",
           "WORKLOAD_OBS_NAMES", "FrameHooks", "IDMTSTraffic", "WorkloadControl",
           "make_wrapped", "parse_tasks"]
