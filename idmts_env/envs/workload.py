"""``idmts/distraction-v0``: an in-vehicle workload manager for an IDMTS driver.

The ego vehicle is an ``IDMTSVehicle`` (its own IDMTS longitudinal law
and MOBIL lane changes) in highway-env traffic on a multi-lane highway. Secondary tasks (phone
calls, messages) arrive at random (Poisson, ``task_rate`` per s) and wait in a queue of at most
``max_pending`` tasks; a task not delivered within ``max_wait`` s expires. At every agent step
the agent chooses (``Discrete(2)``) whether to deliver the oldest pending task to the driver
now (1) or hold (0). A delivered task occupies the driver for its duration (drawn at arrival,
lognormal with the task's mean and sd): its demand adds to the driver's task demand
(``mode: additive``, Table 1 / Eq. 1 of the paper) and/or the driver switches to a distracted
parameter set (``mode: switch``; ``distracted_population``, quantile-coupled to the driver's
own draw).

Reward per agent step (``[c]`` is 1 where ``c`` holds during the step, else 0):

```text
    delivery_reward * delivered
  - ttc_penalty * [min TTC < ttc_threshold]
  - hard_braking_penalty * [a frame with applied acceleration < hard_braking]
  - collision_penalty * [ego crashed]
  - expiry_penalty * expired
```

Observation (float32, 10 values, clipped to [-10, 10], always finite), see ``OBS_NAMES``:
speed / 30 m/s, gap / 100 m (at most 2; 2 without a leader), approach rate / 10 m/s, task
saturation TS (at most 5), 1 / TTC in 1/s (at most 5; 0 when not closing in), current
secondary-task demand, queue fill (pending / max_pending), demand of the oldest pending task,
its waiting time / max_wait, remaining time of the current task / 60 s (at most 2).

Baselines: ``AlwaysDeliver`` and ``SaturationThreshold`` (deliver only while TS is at most a
threshold), with an SB3-like ``predict(obs)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from highway_env import utils
from highway_env.envs.highway_env import HighwayEnv
from highway_env.vehicle.kinematics import Vehicle
from numpy.typing import ArrayLike

from ..distraction import MODES, Task
from ..models import FIELDS, IDMTS, DriverParams, model_name
from ..vehicles import IDMTSVehicle
from .common import (
    Baseline,
    CheckedConfig,
    ConstantPolicy,
    SafetyMetrics,
    check_traffic_config,
    number,
    paired_drivers,
    population_from_config,
)

OBS_NAMES: tuple[str, ...] = ("speed", "gap", "approach_rate", "task_saturation", "inv_ttc",
                              "demand", "queue_fill", "pending_demand", "pending_wait",
                              "task_remaining")
"""Components of the observation, in order."""
TS_INDEX = OBS_NAMES.index("task_saturation")
QUEUE_INDEX = OBS_NAMES.index("queue_fill")

DEFAULT_TASKS = (
    {"name": "phone_call", "demand": 0.3, "mean_duration": 20.0, "sd_duration": 10.0,
     "share": 0.5},
    {"name": "message", "demand": 0.5, "mean_duration": 5.0, "sd_duration": 2.0, "share": 0.5},
)
"""Task kinds (demand in units of nominal task capacity, durations in s, share of arrivals).
Durations are shortened from naturalistic phone calls (mean 92.7 s) to fit 60 s episodes."""
_TASK_KEYS = ("name", "demand", "mean_duration", "sd_duration", "share")


class DistractionEnv(CheckedConfig, HighwayEnv):
    """Decide when to deliver secondary tasks to an IDMTS driver in highway traffic.

    Constructed as highway-env's environments (``config``, a dict or None, and ``render_mode``),
    e.g. ``gym.make("idmts/distraction-v0", config={...})``; ``config`` is merged over
    ``default_config``: highway-v0's keys plus ``population`` (traffic drivers),
    ``ego_population``, ``ego_driver`` (DriverParams fields overriding the ego's draw),
    ``tasks`` (like ``DEFAULT_TASKS``), ``task_rate`` (1/s), ``max_pending``, ``max_wait`` (s),
    ``mode`` ("additive" | "switch" | "both"), ``distracted_population``, the reward weights
    (module docstring), ``ttc_threshold`` (s), ``hard_braking`` (m/s2, negative) and
    ``terminate_on_collision``.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.
    """

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: never deliver, always deliver, deliver at low saturation.

        The last delivers while the task saturation is at most 0.8 (``SaturationThreshold``).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"never deliver": Baseline(lambda env: ConstantPolicy(0)),
                "always deliver": Baseline(lambda env: AlwaysDeliver()),
                "TS threshold 0.8": Baseline(lambda env: SaturationThreshold(0.8))}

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
            "population": "ngsim_i80",        # traffic drivers
            "other_vehicles_type": None,      # None: IDMTS class bound to "population"
            "ego_population": "ngsim_i80",    # the ego driver is drawn from it ...
            "ego_driver": None,               # ... then these DriverParams fields override
            "tasks": [dict(t) for t in DEFAULT_TASKS],
            "task_rate": 0.1,                 # arrivals per s
            "max_pending": 3,
            "max_wait": 30.0,                 # s
            "mode": "additive",               # additive | switch | both
            "distracted_population": "simulator_distracted_idmts",
            "delivery_reward": 1.0,
            "ttc_threshold": 2.0,             # s
            "ttc_penalty": 1.0,
            "hard_braking": -3.0,             # m/s2
            "hard_braking_penalty": 1.0,
            "collision_penalty": 10.0,
            "expiry_penalty": 0.0,
            "terminate_on_collision": True,
            "lanes_count": 3,
            "vehicles_count": 15,
            "simulation_frequency": 10,
            "policy_frequency": 1,
            "duration": 60,
        })
        return config

    def _validate(self) -> None:
        cfg = self.config
        self._population = population_from_config(cfg, "population")
        self._ego_population = population_from_config(cfg, "ego_population",
                                                      model=model_name(IDMTS))
        if cfg["mode"] not in MODES:
            raise ValueError(f"config['mode'] must be one of {list(MODES)}, got {cfg['mode']!r}")
        self._distracted_population = (
            population_from_config(cfg, "distracted_population", model=model_name(IDMTS))
            if cfg["mode"] != "additive" else None)
        ego = cfg["ego_driver"]
        if ego is not None:
            if not isinstance(ego, Mapping):
                raise ValueError("config['ego_driver'] must be a mapping of DriverParams fields")
            bad = sorted(set(ego) - set(FIELDS))
            if bad:
                raise ValueError(f"config['ego_driver']: unknown field(s) {bad}")
            probe = DriverParams(**{**self._ego_population.sample(1, np.random.default_rng(0))[0]
                                    .to_dict(), **ego})
            del probe
        tasks = cfg["tasks"]
        if not isinstance(tasks, (list, tuple)) or not tasks:
            raise ValueError("config['tasks'] must be a non-empty list of task mappings")
        self._tasks: list[Task] = []
        shares = []
        for k, t in enumerate(tasks):
            if not isinstance(t, Mapping):
                raise ValueError(f"config['tasks'][{k}] must be a mapping")
            bad = sorted(set(t) - set(_TASK_KEYS))
            if bad:
                raise ValueError(f"config['tasks'][{k}]: unknown key(s) {bad}; allowed "
                                 f"{list(_TASK_KEYS)}")
            missing = [key for key in ("demand", "mean_duration") if key not in t]
            if missing:
                raise ValueError(f"config['tasks'][{k}]: missing {missing}")
            share = number(t, "share", low=0.0) if "share" in t else 1.0
            try:
                self._tasks.append(Task(name=str(t.get("name", f"task{k}")), exposure=1.0,
                                        rate=1.0, mean_duration=float(t["mean_duration"]),
                                        sd_duration=t.get("sd_duration"),
                                        demand=float(t["demand"])))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"config['tasks'][{k}]: {exc}") from None
            shares.append(share)
        total = sum(shares)
        if not total > 0:
            raise ValueError("config['tasks']: shares must not all be zero")
        self._shares = np.array(shares) / total
        self._rate = number(cfg, "task_rate", low=0.0)
        mp = cfg["max_pending"]
        if isinstance(mp, bool) or not isinstance(mp, int) or mp < 1:
            raise ValueError(f"config['max_pending'] must be an integer >= 1, got {mp!r}")
        self._max_wait = number(cfg, "max_wait", low=0.0, strict=True)
        for key in ("delivery_reward", "ttc_penalty", "hard_braking_penalty",
                    "collision_penalty", "expiry_penalty"):
            number(cfg, key, low=0.0)
        self._ttc_threshold = number(cfg, "ttc_threshold", low=0.0)
        self._hard_braking = number(cfg, "hard_braking", high=0.0)
        if cfg["controlled_vehicles"] != 1:
            raise ValueError("config['controlled_vehicles'] must be 1 (one ego driver)")
        self._traffic_path = check_traffic_config(
            cfg, self._population, ("vehicles_count", "lanes_count", "simulation_frequency",
                                    "policy_frequency"))

    # -- spaces -------------------------------------------------------------------------------
    def define_spaces(self) -> None:
        """Set the observation space (``Box`` over ``OBS_NAMES``) and ``Discrete(2)`` actions."""
        self.observation_type = _Observer(self)
        self.action_type = None
        self.observation_space = spaces.Box(-10.0, 10.0, shape=(len(OBS_NAMES),),
                                            dtype=np.float32)
        self.action_space = spaces.Discrete(2)

    # -- scene --------------------------------------------------------------------------------
    def _create_vehicles(self) -> None:
        cfg = self.config
        road = self.road
        rng = self.np_random
        base = Vehicle.create_random(road, speed=25.0, lane_id=cfg["initial_lane_id"],
                                     spacing=cfg["ego_spacing"])
        normal, distracted = paired_drivers(self._ego_population, self._distracted_population,
                                            1, rng)
        normal = normal[0]
        if cfg["ego_driver"]:
            normal = normal.replace(**cfg["ego_driver"])
        ego = IDMTSVehicle(road, base.position, base.heading, base.speed)
        ego.set_driver(normal, distracted[0] if distracted is not None else None)
        self.controlled_vehicles = [ego]
        road.vehicles.append(ego)
        traffic_cls = utils.class_from_path(self._traffic_path)
        for _ in range(cfg["vehicles_count"]):
            v = traffic_cls.create_random(road, spacing=1 / cfg["vehicles_density"])
            v.randomize_behavior()
            road.vehicles.append(v)
        self._pending: list[tuple[float, int, float]] = []  # (arrival time, task, duration)
        self._active: list[tuple[float, int]] = []  # (end time, task)
        self._metrics = SafetyMetrics(self._hard_braking)
        self._ep = {"delivered": 0, "expired": 0, "arrived": 0}
        self._sim_time = 0.0
        self._apply_tasks()
        self._last = {"delivered": 0, "expired": 0, "arrived": 0, "reward_terms": {}}
        self._last.update(self._metrics.end([ego]))

    # -- tasks --------------------------------------------------------------------------------
    def _draw_task(self, t: float) -> None:
        k = int(self.np_random.choice(len(self._tasks), p=self._shares))
        mu, sigma = self._tasks[k].lognormal
        self._pending.append((t, k, float(self.np_random.lognormal(mu, sigma))))

    def _apply_tasks(self) -> None:
        ego = self.vehicle
        t = self._sim_time
        self._active = [(end, k) for end, k in self._active if end > t]
        demand = sum(self._tasks[k].demand for _, k in self._active)
        mode = self.config["mode"]
        ego.demand = float(demand) if mode != "switch" else 0.0
        if mode != "additive":
            ego.set_distracted(bool(self._active))

    @property
    def current_demand(self) -> float:
        """Demand of the tasks the driver is busy with now (units of nominal task capacity)."""
        return float(sum(self._tasks[k].demand for _, k in self._active))

    # -- stepping -----------------------------------------------------------------------------
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Deliver the oldest pending task or hold, then simulate one policy period.

        Parameters
        ----------
        action : int or numpy.ndarray
            1 to deliver the oldest pending task (nothing happens when none waits), 0 to hold.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (10,), the components ``OBS_NAMES`` (module docstring).
        reward : float
            The sum of the reward terms.
        terminated : bool
            Whether the ego crashed (with ``terminate_on_collision``).
        truncated : bool
            Whether ``duration`` seconds have passed.
        info : dict
            The keys of ``envs.common.INFO_KEYS`` for the ego vehicle, plus ``delivered``,
            ``expired``, ``arrived`` (tasks, count), ``reward_terms`` (dict of str to float),
            ``speed`` (m/s), ``action``, ``regime``, ``task_saturation`` (dimensionless),
            ``demand`` (units of nominal task capacity), ``pending`` (count) and
            ``episode_delivered``, ``episode_expired``, ``episode_arrived``.

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For an action other than 0 or 1.
        """
        if self.road is None or self.vehicle is None:
            raise RuntimeError("call reset() before step()")
        a = int(np.asarray(action).reshape(-1)[0]) if np.ndim(action) else int(action)
        if a not in (0, 1):
            raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
        cfg = self.config
        freq = cfg["simulation_frequency"]
        frames = int(freq // cfg["policy_frequency"])
        dt = 1.0 / freq
        self.time += 1 / cfg["policy_frequency"]
        delivered = expired = arrived = 0
        if a == 1 and self._pending:
            _, k, dur = self._pending.pop(0)
            self._active.append((self._sim_time + dur, k))
            delivered = 1
        self._metrics.begin()
        ego = self.vehicle
        for frame in range(frames):
            self._apply_tasks()
            self.road.act()
            self.road.step(dt)
            self.steps += 1
            self._sim_time = self.steps * dt
            self._metrics.frame([ego])
            t = self._sim_time
            n_before = len(self._pending)
            self._pending = [p for p in self._pending if t - p[0] < self._max_wait]
            expired += n_before - len(self._pending)
            if self._rate > 0 and self.np_random.random() < 1.0 - math.exp(-self._rate * dt):
                arrived += 1
                if len(self._pending) < cfg["max_pending"]:
                    self._draw_task(t)
                else:
                    expired += 1
            if frame < frames - 1:
                self._automatic_rendering()
        self._apply_tasks()
        self.enable_auto_render = False
        m = self._metrics.end()
        crashed = bool(ego.crashed)
        terms = {
            "delivery": cfg["delivery_reward"] * delivered,
            "ttc": -cfg["ttc_penalty"] * float(m["min_ttc"] < self._ttc_threshold),
            "hard_braking": -cfg["hard_braking_penalty"] * float(m["hard_braking_frames"] > 0),
            "collision": -cfg["collision_penalty"] * float(m["collisions"] > 0),
            "expiry": -cfg["expiry_penalty"] * expired,
        }
        reward = float(sum(terms.values()))
        self._ep["delivered"] += delivered
        self._ep["expired"] += expired
        self._ep["arrived"] += arrived
        self._last = {"delivered": delivered, "expired": expired, "arrived": arrived,
                      "reward_terms": terms, **m}
        obs = self._observe()
        terminated = crashed and bool(cfg["terminate_on_collision"])
        truncated = self.time >= cfg["duration"]
        info = self._info(obs, a)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _observe(self) -> np.ndarray:
        ego = self.vehicle
        t = self._sim_time
        gap = ego.gap if math.isfinite(ego.gap) else 200.0
        dv = 0.0
        if math.isfinite(ego.ttc) and ego.ttc > 0:
            dv = ego.gap / ego.ttc
        inv_ttc = 0.0 if not math.isfinite(ego.ttc) else (5.0 if ego.ttc <= 0.2 else 1 / ego.ttc)
        oldest = self._pending[0] if self._pending else None
        remaining = max((end - t for end, _ in self._active), default=0.0)
        obs = np.array([
            ego.speed / 30.0,
            min(gap / 100.0, 2.0),
            dv / 10.0,
            min(ego.task_saturation, 5.0),
            inv_ttc,
            self.current_demand,
            len(self._pending) / self.config["max_pending"],
            self._tasks[oldest[1]].demand if oldest else 0.0,
            (t - oldest[0]) / self._max_wait if oldest else 0.0,
            min(remaining / 60.0, 2.0),
        ], dtype=np.float64)
        obs = np.nan_to_num(obs, nan=0.0, posinf=10.0, neginf=-10.0)
        return np.clip(obs, -10.0, 10.0).astype(np.float32)

    def _info(self, obs: Any, action: Any = None) -> dict:
        if not hasattr(self, "_last"):
            return {}
        ego = self.vehicle
        info = dict(self._last)
        info.update({
            "speed": float(ego.speed), "crashed": bool(ego.crashed), "action": action,
            "regime": int(ego.regime), "task_saturation": float(ego.task_saturation),
            "demand": self.current_demand, "pending": len(self._pending),
            "episode_delivered": self._ep["delivered"], "episode_expired": self._ep["expired"],
            "episode_arrived": self._ep["arrived"],
        })
        return info


class _Observer:
    """Minimal observation type (what highway-env's reset and viewer call)."""

    def __init__(self, env: DistractionEnv) -> None:
        self.env = env

    def space(self) -> spaces.Space:
        return self.env.observation_space

    def observe(self) -> np.ndarray:
        return self.env._observe()


class AlwaysDeliver:
    """Baseline: deliver every pending task at once."""

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """Always 1 (deliver).

        Parameters
        ----------
        obs : ArrayLike
            One observation, shape (10,), or a batch, shape (n, 10) (``OBS_NAMES``).
        state : Any
            Returned unchanged (SB3 API).
        episode_start : Any
            Ignored (SB3 API).
        deterministic : bool
            Ignored: the policy is deterministic.

        Returns
        -------
        action : numpy.ndarray or numpy.int64
            1, shape ``obs.shape[:-1]`` (a scalar for one observation).
        state : Any
            ``state``.
        """
        obs = np.asarray(obs)
        shape = obs.shape[:-1]
        return np.ones(shape, dtype=np.int64) if shape else np.int64(1), state


class SaturationThreshold:
    """Baseline: deliver a pending task only while the task saturation is at most ``threshold``.

    Parameters
    ----------
    threshold : float
        Largest task saturation at which a task is delivered (dimensionless, > 0).

    Raises
    ------
    ValueError
        If ``threshold`` is not finite and positive.
    """

    def __init__(self, threshold: float = 0.8) -> None:
        if not (threshold > 0 and math.isfinite(threshold)):
            raise ValueError(f"threshold must be finite and > 0, got {threshold!r}")
        self.threshold = float(threshold)

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """1 (deliver) where a task is pending and the task saturation is at most ``threshold``.

        Parameters
        ----------
        obs : ArrayLike
            One observation, shape (10,), or a batch, shape (n, 10) (``OBS_NAMES``).
        state : Any
            Returned unchanged (SB3 API).
        episode_start : Any
            Ignored (SB3 API).
        deterministic : bool
            Ignored: the policy is deterministic.

        Returns
        -------
        action : numpy.ndarray or numpy.int64
            1 or 0, shape ``obs.shape[:-1]`` (a scalar for one observation).
        state : Any
            ``state``.
        """
        obs = np.asarray(obs, dtype=float)
        act = ((obs[..., TS_INDEX] <= self.threshold) & (obs[..., QUEUE_INDEX] > 0))
        act = act.astype(np.int64)
        return (act if act.shape else np.int64(act)), state
