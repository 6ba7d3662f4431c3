"""Helpers shared by the highway-env based environments: config checks, distraction of traffic,
safety metrics."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..distraction import DistractionSchedule, make_schedule
from ..models import DriverParams
from ..population import DriverPopulation
from ..vehicles import DriverVehicle, check_population, load_population


def check_keys(config: Mapping[str, Any] | None, allowed: Iterable[str], env_name: str) -> None:
    """Raise ValueError naming every key of ``config`` that ``allowed`` lacks."""
    if not config:
        return
    if not isinstance(config, Mapping):
        raise ValueError(f"{env_name} config must be a mapping, got {type(config).__name__}")
    unknown = sorted(set(config) - set(allowed))
    if unknown:
        raise ValueError(f"unknown {env_name} config key(s) {unknown}; see "
                         f"{env_name}.default_config() for the allowed keys")


class CheckedConfig:
    """Mixin for highway-env environments: ``configure`` rejects keys that
    ``default_config()`` lacks (ValueError naming them), then calls the subclass's
    ``_validate()`` on the merged config."""

    def configure(self, config: dict | None) -> None:
        check_keys(config, self.default_config(), type(self).__name__)
        super().configure(config)
        self._validate()

    def _validate(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


def number(config: Mapping[str, Any], key: str, low: float | None = None,
           high: float | None = None, strict: bool = False) -> float:
    """config[key] as a finite float in [low, high] (open at ``low`` if strict)."""
    raw = config[key]
    try:
        val = float(raw)
    except (TypeError, ValueError):
        raise ValueError(f"config[{key!r}] must be a number, got {raw!r}") from None
    if not math.isfinite(val):
        raise ValueError(f"config[{key!r}] must be finite, got {raw!r}")
    if low is not None and (val <= low if strict else val < low):
        raise ValueError(f"config[{key!r}]={raw!r} must be {'>' if strict else '>='} {low}")
    if high is not None and val > high:
        raise ValueError(f"config[{key!r}]={raw!r} must be <= {high}")
    return val


def check_traffic_config(config: Mapping[str, Any], population: DriverPopulation,
                         integer_keys: Iterable[str]) -> str:
    """Check the highway-env keys both highway-env based environments share and return the
    dotted path of the traffic's vehicle class (``other_vehicles_type`` if given, else a class
    bound to ``population``)."""
    from highway_env import utils

    from ..vehicles import population_class

    for key in integer_keys:
        low = 0 if key == "vehicles_count" else 1
        val = config[key]
        if isinstance(val, bool) or not isinstance(val, int) or val < low:
            raise ValueError(f"config[{key!r}] must be an integer >= {low}, got {val!r}")
    if config["simulation_frequency"] < config["policy_frequency"]:
        raise ValueError("config['simulation_frequency'] must be >= policy_frequency")
    number(config, "duration", low=0.0, strict=True)
    number(config, "vehicles_density", low=0.0, strict=True)
    if config["other_vehicles_type"] is not None:
        try:
            utils.class_from_path(config["other_vehicles_type"])
        except (ImportError, AttributeError, ValueError) as exc:
            raise ValueError(f"config['other_vehicles_type']: {exc}") from None
        return config["other_vehicles_type"]
    cls = population_class(config["population"] if isinstance(config["population"], str)
                           else population)
    return f"{cls.__module__}.{cls.__name__}"


def population_from_config(config: Mapping[str, Any], key: str = "population",
                           model: str | None = None) -> DriverPopulation:
    """Load config[key] as a population; errors name the key."""
    try:
        pop = load_population(config[key])
        if model is not None:
            check_population(pop, model, key)
    except (ValueError, FileNotFoundError) as exc:
        raise ValueError(f"config[{key!r}]: {exc}") from None
    return pop


def schedule_from_config(config: Mapping[str, Any], key: str = "distraction"
                         ) -> DistractionSchedule:
    """Build config[key] as a distraction schedule; errors name the key."""
    try:
        sched = make_schedule(config[key])
        if sched.switches and not isinstance(sched.distracted, DriverParams):
            load_population(sched.distracted)
    except (ValueError, FileNotFoundError) as exc:
        raise ValueError(f"config[{key!r}]: {exc}") from None
    return sched


def paired_drivers(normal: DriverPopulation, distracted: DriverPopulation | None, n: int,
                   rng: np.random.Generator) -> tuple[DriverParams, DriverParams | None]:
    """Draw ``n`` drivers from ``normal`` and, with the same uniforms, from ``distracted``:
    with identical parameter lists both draws are quantile-coupled (a driver keeps its rank in
    every parameter when distracted), as one driver calibrated twice in the paper (Tables 3-4).
    """
    seed = int(rng.integers(0, 2**63 - 1))
    base = normal.sample(n, np.random.default_rng(seed))
    if distracted is None:
        return base, None
    return base, distracted.sample(n, np.random.default_rng(seed))


class TrafficDistraction:
    """Applies a schedule to a list of law-driven vehicles (index i of the schedule = vehicle i).

    ``apply(t)`` sets each vehicle's ``demand`` (additive modes) and switches its parameter set
    (switch modes) for simulation time ``t`` (s).
    """

    def __init__(self, schedule: DistractionSchedule, vehicles: list[DriverVehicle],
                 rng: np.random.Generator, population: DriverPopulation | None = None) -> None:
        self.schedule = schedule
        self.vehicles = vehicles
        schedule.reset(len(vehicles), rng)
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

    def apply(self, t: float) -> None:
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


class SafetyMetrics:
    """Per-step and per-episode counts over the simulation frames of one agent step.

    Regime shares and task saturation over law-driven vehicles; minimum TTC (s), hard-braking
    events (frames with an applied acceleration below ``hard_braking`` m/s2, per vehicle) and
    collisions (vehicles that became crashed) over all vehicles tracked.
    """

    def __init__(self, hard_braking: float) -> None:
        self.hard_braking = hard_braking
        self.episode_hard_braking = 0
        self.episode_collisions = 0
        self.episode_min_ttc = math.inf
        self._crashed: set[int] = set()
        self.begin()

    def begin(self) -> None:
        self.regimes = np.zeros(3, dtype=np.int64)
        self.min_ttc = math.inf
        self.hard = 0
        self.collisions = 0
        self.ts_sum = 0.0
        self.ts_n = 0

    def frame(self, vehicles: Iterable[Any], extra_ttc: float = math.inf) -> None:
        """Account for one simulation frame (after ``road.step``)."""
        min_ttc = extra_ttc
        for v in vehicles:
            if isinstance(v, DriverVehicle):
                if v.regime >= 0:
                    self.regimes[v.regime] += 1
                    self.ts_sum += v.task_saturation
                    self.ts_n += 1
                if v.ttc < min_ttc:
                    min_ttc = v.ttc
            acc = v.action.get("acceleration", 0.0) if isinstance(v.action, dict) else 0.0
            if acc < self.hard_braking and not v.crashed:
                self.hard += 1
            if v.crashed and id(v) not in self._crashed:
                self._crashed.add(id(v))
                self.collisions += 1
        self.min_ttc = min(self.min_ttc, min_ttc)
        self.episode_min_ttc = min(self.episode_min_ttc, min_ttc)

    def end(self) -> dict[str, float]:
        """Close the agent step: the info entries."""
        self.episode_hard_braking += self.hard
        self.episode_collisions += self.collisions
        tot = max(int(self.regimes.sum()), 1)
        return {
            "share_fdr": float(self.regimes[0] / tot),
            "share_cfr": float(self.regimes[1] / tot),
            "share_bar": float(self.regimes[2] / tot),
            "mean_task_saturation": float(self.ts_sum / self.ts_n) if self.ts_n else 0.0,
            "min_ttc": float(self.min_ttc),
            "hard_braking": int(self.hard),
            "collisions": int(self.collisions),
            "episode_min_ttc": float(self.episode_min_ttc),
            "episode_hard_braking": int(self.episode_hard_braking),
            "episode_collisions": int(self.episode_collisions),
        }


def ttc_to_front(vehicle: Any) -> float:
    """TTC (s) of any vehicle to the leader in its lane: bumper gap / closing speed; inf when
    not closing in or without a leader."""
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
