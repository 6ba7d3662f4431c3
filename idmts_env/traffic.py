"""What every scene of the package shares: the ``info`` schema, the safety metrics, the
baseline policies and the delivery of a distraction schedule's tasks to law-driven vehicles.

Nothing here imports highway-env at module level, so the ring environment stays free of it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .config import paired_drivers
from .distraction import DistractionSchedule
from .impairment import TaskImpairments
from .models import REGIME_NAMES, DriverParams
from .population import DriverPopulation, load_population
from .safety import SHARE_KEYS, HardBrakingEvents, regime_shares

if TYPE_CHECKING:  # pragma: no cover
    from .vehicles import DriverVehicle

INFO_KEYS: dict[str, str] = {
    "collisions": "vehicles that collided during the agent step (count)",
    "crashed": "whether the agent's vehicle has collided (bool)",
    "min_ttc": "minimum time-to-collision over the step's frames and tracked vehicles (s; "
               "inf when nobody closes in)",
    "hard_braking": "hard-braking events during the step: a tracked vehicle's acceleration "
                    "falling below the env's hard-braking threshold (count)",
    "mean_speed": "mean speed over the step's frames and tracked vehicles (m/s)",
    "share_fdr": "share of law-driven vehicle-frames in the free-driving regime (dimensionless)",
    "share_cfr": "share of law-driven vehicle-frames in the car-following regime "
                 "(dimensionless)",
    "share_bar": "share of law-driven vehicle-frames in the behaviour-adaptation regime "
                 "(dimensionless)",
    "episode_collisions": "collisions since reset (count)",
    "episode_hard_braking": "hard-braking events since reset (count)",
}
"""The ``info`` keys every environment of the package reports after ``reset`` and ``step``,
with their meaning and unit. The tracked vehicles are the whole traffic in
``idmts/highway-v1`` and ``idmts/platoon-v1`` and the ego vehicle in ``idmts/distraction-v1``;
each environment adds its own extras (documented in its module)."""

Policy = Callable[[Any], Any]
"""A policy: a callable ``obs -> action`` or an object with an SB3-like ``predict(obs)``."""


class Predictor:
    """``obs -> action`` through an SB3-like ``predict``, carrying a recurrent policy's state.

    The hidden state ``predict`` returns is passed back at the next call, and
    ``episode_start`` is True at the first call after ``reset`` (``run_episode`` resets at
    every episode), so a recurrent policy (``sb3_contrib.RecurrentPPO``) acts as it was
    trained; for a feed-forward policy both are ignored.

    Parameters
    ----------
    p : Any
        An object with ``predict(obs, state, episode_start, deterministic)``.
    deterministic : bool
        Take the mode of the action distribution.
    """

    def __init__(self, p: Any, deterministic: bool = True) -> None:
        self.p = p
        self.deterministic = bool(deterministic)
        self.reset()

    def reset(self) -> None:
        """Start an episode: no hidden state, ``episode_start`` True at the next call."""
        self.state: Any = None
        self._start = np.ones(1, dtype=bool)

    def __call__(self, obs: Any) -> Any:
        out = self.p.predict(obs, state=self.state, episode_start=self._start,
                             deterministic=self.deterministic)
        self._start = np.zeros(1, dtype=bool)
        if isinstance(out, tuple):
            self.state = out[1] if len(out) > 1 else None
            return out[0]
        return out


def as_policy(p: Any, deterministic: bool = True) -> Policy:
    """A callable ``obs -> action`` from a callable or an object with an SB3-like ``predict``.

    ``predict`` is called with ``deterministic=True`` by default: a learned policy is
    evaluated by the mode of its action distribution (SB3's own default samples), so that an
    evaluation is reproducible and measures the policy rather than its exploration. A
    recurrent policy's state is carried between calls (``Predictor``).

    Parameters
    ----------
    p : Any
        The policy.
    deterministic : bool
        Passed to ``predict``.

    Returns
    -------
    Callable
        ``obs -> action`` (a ``Predictor`` for an object with ``predict``).

    Raises
    ------
    TypeError
        If ``p`` is neither callable nor has ``predict``.
    """
    if hasattr(p, "predict"):
        return Predictor(p, deterministic)
    if callable(p):
        return p
    raise TypeError(f"baseline policy {p!r} is neither callable nor has predict()")


@dataclass(frozen=True)
class Baseline:
    """A non-learning baseline policy of an environment.

    Parameters
    ----------
    factory : Callable
        Called with the unwrapped environment (built with ``overrides``); returns the policy.
    overrides : dict
        Config entries the baseline needs, merged over the evaluated config.
    """

    factory: Callable[[Any], Policy]
    overrides: Mapping[str, Any] = field(default_factory=dict)


class SaturationGate:
    """Deliver a pending task (1) only while the driver's task saturation is at most
    ``threshold``, else hold (0): the task-saturation threshold baseline of the workload
    environments, for any observation layout.

    Parameters
    ----------
    threshold : float
        Largest task saturation at which a task is delivered (dimensionless, > 0).
    ts_index, queue_index : int
        Observation entries of the task saturation and of the queue fill (> 0: a task is
        pending).

    Raises
    ------
    ValueError
        If ``threshold`` is not finite and positive.
    """

    def __init__(self, threshold: float, ts_index: int, queue_index: int) -> None:
        if not (threshold > 0 and math.isfinite(threshold)):
            raise ValueError(f"threshold must be finite and > 0, got {threshold!r}")
        self.threshold = float(threshold)
        self.ts_index = int(ts_index)
        self.queue_index = int(queue_index)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        """1 (deliver) where a task is pending and the task saturation is at most the threshold.

        Parameters
        ----------
        obs : ArrayLike
            One observation or a batch (last axis: the observation).
        state, episode_start, deterministic : Any
            SB3 API; ``state`` is returned unchanged.

        Returns
        -------
        action : numpy.ndarray or numpy.int64
            1 or 0, shape ``obs.shape[:-1]`` (a scalar for one observation).
        state : Any
        """
        obs = np.asarray(obs, dtype=float)
        act = ((obs[..., self.ts_index] <= self.threshold)
               & (obs[..., self.queue_index] > 0)).astype(np.int64)
        return (act if act.shape else np.int64(act)), state

    def __call__(self, obs: Any) -> int:
        """The action for one observation (0 or 1)."""
        return int(self.predict(obs)[0])


class ConstantPolicy:
    """A policy that always returns the same action.

    Parameters
    ----------
    action : Any
        The action returned for every observation.
    """

    def __init__(self, action: Any) -> None:
        self.action = action

    def __call__(self, obs: Any) -> Any:
        """Return ``action`` whatever ``obs`` is.

        Parameters
        ----------
        obs : Any
            The observation (ignored).

        Returns
        -------
        Any
            The constant action.
        """
        return self.action


class TrafficDistraction:
    """Apply a distraction schedule to law-driven vehicles (schedule index i = vehicle i).

    ``apply`` sets each vehicle's ``demand`` (additive modes) and switches its parameter
    set (switch modes).

    Parameters
    ----------
    schedule : DistractionSchedule
        The schedule; reset here for ``len(vehicles)`` drivers.
    vehicles : list of DriverVehicle
        The vehicles it drives.
    rng : numpy.random.Generator
        Generator of the schedule and of the distracted draws.
    population : DriverPopulation or None
        The vehicles' population: when given, normal and distracted drivers are redrawn as
        quantile-coupled pairs (``paired_drivers``).
    impairment : TaskImpairments or None
        How each task kind impairs the drivers (``idmts_env.impairment``); None: the
        population's own ``impairment`` if it has one, else no impairment. Each vehicle then
        gets its own generator, spawned from ``rng``.
    """

    def __init__(self, schedule: DistractionSchedule, vehicles: list[DriverVehicle],
                 rng: np.random.Generator, population: DriverPopulation | None = None,
                 impairment: TaskImpairments | None = None) -> None:
        self.schedule = schedule
        self.vehicles = vehicles
        if impairment is None and population is not None:
            impairment = population.impairment
        self.impairment = impairment
        schedule.reset(len(vehicles), rng)
        if impairment is not None:
            for v, child in zip(vehicles, rng.spawn(len(vehicles)), strict=True):
                v.enable_impairment(child)
        if schedule.switches and vehicles:
            dist = schedule.distracted
            if isinstance(dist, DriverParams):
                batch = dist if dist.shape else None
                for i, v in enumerate(vehicles):
                    v.set_driver(v.normal_driver, batch[i % len(batch)] if batch is not None
                                 else dist)
            else:
                dpop = load_population(dist)
                pop = population
                if pop is None:
                    normal = DriverParams.stack([v.normal_driver for v in vehicles])
                    dparams = dpop.sample(len(vehicles), rng)
                else:
                    normal, dparams = paired_drivers(pop, dpop, len(vehicles), rng)
                for i, v in enumerate(vehicles):
                    v.set_driver(normal[i], dparams[i])
        self.n_distracted = 0
        self.n_impaired = 0
        self.n_glancing = 0

    def apply(self, t: float) -> None:
        """Set the vehicles' demand and parameter sets for a time.

        Parameters
        ----------
        t : float
            Simulation time (s).
        """
        if not self.vehicles:
            return
        sched = self.schedule
        demand = sched.demand(t)
        active = sched.active(t) if sched.switches else None
        n = 0
        for i, v in enumerate(self.vehicles):
            v.demand = float(demand[i])
            if active is not None:
                v.set_distracted(bool(active[i]))
                n += bool(active[i])
            else:
                n += demand[i] > 0
        self.n_distracted = int(n)
        if self.impairment is not None:
            imps = self.impairment.of_active(sched.task_names, sched.active_tasks(t))
            for v, imp in zip(self.vehicles, imps, strict=True):
                v.impairment = imp
            self.n_impaired = sum(imp is not None for imp in imps)
            self.n_glancing = sum(bool(v.glancing) for v in self.vehicles)

    def replace(self, i: int, vehicle: DriverVehicle, rng: np.random.Generator) -> None:
        """Give schedule index ``i`` to another vehicle (one spawned after reset).

        The vehicle gets its own impairment generator (spawned from ``rng``) when impairment
        is on, and in switch modes a distracted parameter set drawn from the schedule's.

        Parameters
        ----------
        i : int
            Schedule index, ``0 <= i < len(vehicles)``.
        vehicle : DriverVehicle
            The vehicle taking it.
        rng : numpy.random.Generator
            Generator of the draws.
        """
        self.vehicles[i] = vehicle
        if self.impairment is not None:
            vehicle.enable_impairment(rng.spawn(1)[0])
        if self.schedule.switches:
            dist = self.schedule.distracted
            if isinstance(dist, DriverParams):
                dparams = dist[i % len(dist)] if dist.shape else dist
            else:
                dparams = load_population(dist).sample(1, rng)[0]
            vehicle.set_driver(vehicle.normal_driver, dparams)


class SafetyMetrics:
    """Per-step and per-episode statistics over the simulation frames of one agent step.

    Regime shares and task saturation over law-driven vehicles; mean speed (m/s), minimum TTC
    (s), hard-braking events (a vehicle's applied acceleration falling below ``hard_braking``)
    and collisions (vehicles that became crashed) over all vehicles tracked. ``end``
    returns the ``INFO_KEYS`` entries (``crashed`` aside) plus extras.

    Parameters
    ----------
    hard_braking : float
        Acceleration threshold of a hard-braking event (m/s2, negative).
    """

    def __init__(self, hard_braking: float) -> None:
        from .vehicles import DriverVehicle

        self._driver_cls = DriverVehicle
        self.hard_braking = hard_braking
        self.episode_hard_braking = 0
        self.episode_collisions = 0
        self.episode_min_ttc = math.inf
        self._crashed: set[int] = set()
        self._events = HardBrakingEvents(hard_braking)
        self.begin()

    def begin(self) -> None:
        """Start an agent step (clear the per-step counts)."""
        self.regimes = np.zeros(len(REGIME_NAMES), dtype=np.int64)
        self.min_ttc = math.inf
        self.hard = 0
        self.hard_frames = 0
        self.collisions = 0
        self.ts_sum = 0.0
        self.ts_n = 0
        self.speed_sum = 0.0
        self.speed_n = 0

    def frame(self, vehicles: Iterable[Any], extra_ttc: float = math.inf) -> None:
        """Account for one simulation frame (after ``road.step``).

        Parameters
        ----------
        vehicles : Iterable
            The tracked highway-env vehicles.
        extra_ttc : float
            A further time-to-collision to include in the minimum (s).
        """
        min_ttc = extra_ttc
        for v in vehicles:
            if isinstance(v, self._driver_cls):
                if v.regime >= 0:
                    self.regimes[v.regime] += 1
                    self.ts_sum += v.task_saturation
                    self.ts_n += 1
                if v.ttc < min_ttc:
                    min_ttc = v.ttc
            self.speed_sum += float(v.speed)
            self.speed_n += 1
            acc = v.action.get("acceleration", 0.0) if isinstance(v.action, dict) else 0.0
            self.hard += self._events.update(id(v), acc, counts=not v.crashed)
            self.hard_frames += acc < self.hard_braking and not v.crashed
            if v.crashed and id(v) not in self._crashed:
                self._crashed.add(id(v))
                self.collisions += 1
        self.min_ttc = min(self.min_ttc, min_ttc)
        self.episode_min_ttc = min(self.episode_min_ttc, min_ttc)

    def end(self, vehicles: Iterable[Any] = ()) -> dict[str, float]:
        """Close the agent step.

        Parameters
        ----------
        vehicles : Iterable
            The tracked vehicles: their current mean speed (m/s) is reported when the step had
            no frame (after reset).

        Returns
        -------
        dict
            ``share_*``, ``mean_task_saturation``, ``mean_speed`` (m/s), ``min_ttc`` (s),
            ``hard_braking``, ``hard_braking_frames`` (vehicle-frames below the threshold),
            ``collisions`` and their ``episode_*`` totals.
        """
        self.episode_hard_braking += self.hard
        self.episode_collisions += self.collisions
        if self.speed_n:
            mean_speed = self.speed_sum / self.speed_n
        else:
            speeds = [float(v.speed) for v in vehicles]
            mean_speed = float(np.mean(speeds)) if speeds else 0.0
        out: dict[str, float] = regime_shares(self.regimes)
        out.update({
            "mean_task_saturation": float(self.ts_sum / self.ts_n) if self.ts_n else 0.0,
            "mean_speed": float(mean_speed),
            "min_ttc": float(self.min_ttc),
            "hard_braking": int(self.hard),
            "hard_braking_frames": int(self.hard_frames),
            "collisions": int(self.collisions),
            "episode_min_ttc": float(self.episode_min_ttc),
            "episode_hard_braking": int(self.episode_hard_braking),
            "episode_collisions": int(self.episode_collisions),
        })
        return out


def ttc_to_front(vehicle: Any) -> float:
    """Time-to-collision of a vehicle to the leader in its lane.

    Parameters
    ----------
    vehicle : highway_env.vehicle.kinematics.Vehicle
        Any highway-env vehicle.

    Returns
    -------
    float
        Bumper gap / closing speed (s); inf when not closing in or without a leader.
    """
    if vehicle.road is None or vehicle.lane_index is None:
        return math.inf
    front, _ = vehicle.road.neighbour_vehicles(vehicle, vehicle.lane_index)
    if front is None:
        return math.inf
    s = float(vehicle.lane_distance_to(front)) - 0.5 * (vehicle.LENGTH + front.LENGTH)
    dv = float(vehicle.speed) - float(front.speed) * math.cos(front.heading - vehicle.heading)
    if dv <= 0.0 or s != s:
        return math.inf
    return max(s, 0.0) / dv


__all__ = ["INFO_KEYS", "SHARE_KEYS", "Baseline", "ConstantPolicy", "Policy", "Predictor",
           "SafetyMetrics",
           "SaturationGate", "TrafficDistraction", "as_policy", "ttc_to_front"]
