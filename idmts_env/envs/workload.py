"""``idmts/distraction-v0``: an in-vehicle workload manager for an IDMTS driver.

A thin composition: ``idmts_env.wrappers.WorkloadControl`` (the ego alone, observation
replaced) over ``idmts_env.wrappers.IDMTSTraffic`` (metrics over the ego) over highway-env's
``HighwayEnv``. The ego vehicle is an ``IDMTSVehicle`` (its own IDMTS longitudinal law
and MOBIL lane changes) in highway-env traffic on a multi-lane highway. Secondary tasks (phone
calls, messages) arrive at random (Poisson, ``task_rate`` per s) and wait in a queue of at most
``max_pending`` tasks; a task not delivered within ``max_wait`` s expires. At every agent step
the agent chooses (``Discrete(2)``) whether to deliver the oldest pending task to the driver
now (1) or hold (0). A delivered task occupies the driver for its duration (drawn at arrival,
lognormal with the task's mean and sd): its demand adds to the driver's task demand
(``mode: additive``, Table 1 / Eq. 1 of the paper) and/or the driver switches to a distracted
parameter set (``mode: switch``; ``distracted_population``, quantile-coupled to the driver's
own draw); with ``impairment`` the task's kind (phone call, message) also impairs the
driver's perception.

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

from typing import Any

import gymnasium as gym
import numpy as np
from highway_env import utils
from highway_env.envs.highway_env import HighwayEnv
from numpy.typing import ArrayLike

from ..config import (
    check_traffic_config,
    driver_overrides,
    hard_braking_threshold,
    number,
    population_from_config,
)
from ..distraction import DEFAULT_TASKS, MODES, parse_tasks
from ..impairment import impairment_from_config
from ..models import IDMTS, DriverParams, model_name
from ..traffic import Baseline, ConstantPolicy, SaturationGate
from ..wrappers import WORKLOAD_OBS_NAMES
from .highway import ComposedHighwayEnv

OBS_NAMES: tuple[str, ...] = WORKLOAD_OBS_NAMES
"""Components of the observation, in order (``idmts_env.wrappers.WORKLOAD_OBS_NAMES``)."""
TS_INDEX = OBS_NAMES.index("task_saturation")
QUEUE_INDEX = OBS_NAMES.index("queue_fill")


class DistractionEnv(ComposedHighwayEnv):
    """Decide when to deliver secondary tasks to an IDMTS driver in highway traffic.

    ``WorkloadControl`` over ``IDMTSTraffic`` over highway-env's ``HighwayEnv``. Constructed as
    highway-env's environments (``config``, a dict or None, and ``render_mode``),
    e.g. ``gym.make("idmts/distraction-v0", config={...})``; ``config`` is merged over
    ``default_config``: highway-v0's keys plus ``population`` (traffic drivers),
    ``ego_population``, ``ego_driver`` (DriverParams fields overriding the ego's draw),
    ``tasks`` (like ``DEFAULT_TASKS``), ``task_rate`` (1/s), ``max_pending``, ``max_wait`` (s),
    ``mode`` ("additive" | "switch" | "both"), ``distracted_population``, ``impairment``, the
    reward weights (module docstring), ``ttc_threshold`` (s), ``hard_braking`` (m/s2,
    negative) and ``terminate_on_collision``.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/distraction-v0", config={"duration": 2, "vehicles_count": 5})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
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
        config = HighwayEnv.default_config()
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
            "impairment": None,               # impairment_from_config value; None: off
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
        ego = driver_overrides(cfg["ego_driver"], "config['ego_driver']")
        if ego:
            probe = DriverParams(**{**self._ego_population.sample(1, np.random.default_rng(0))[0]
                                    .to_dict(), **ego})
            del probe
        self._tasks, self._shares = parse_tasks(cfg["tasks"], "config['tasks']")
        self._impairment = impairment_from_config(cfg["impairment"], "config['impairment']")
        self._rate = number(cfg, "task_rate", low=0.0)
        mp = cfg["max_pending"]
        if isinstance(mp, bool) or not isinstance(mp, int) or mp < 1:
            raise ValueError(f"config['max_pending'] must be an integer >= 1, got {mp!r}")
        self._max_wait = number(cfg, "max_wait", low=0.0, strict=True)
        for key in ("delivery_reward", "ttc_penalty", "hard_braking_penalty",
                    "collision_penalty", "expiry_penalty"):
            number(cfg, key, low=0.0)
        self._ttc_threshold = number(cfg, "ttc_threshold", low=0.0)
        self._hard_braking = hard_braking_threshold(cfg)
        if cfg["controlled_vehicles"] != 1:
            raise ValueError("config['controlled_vehicles'] must be 1 (one ego driver)")
        self._traffic_path = check_traffic_config(
            cfg, self._population, ("vehicles_count", "lanes_count", "simulation_frequency",
                                    "policy_frequency"))

    def _compose(self, env: gym.Env) -> gym.Env:
        from ..wrappers import IDMTSTraffic, WorkloadControl

        cfg = self.config
        traffic = IDMTSTraffic(env, population=cfg["population"], hard_braking=self._hard_braking,
                               other_vehicles_type=cfg["other_vehicles_type"], metrics="ego")
        return WorkloadControl(
            traffic, drivers="ego", tasks=cfg["tasks"], task_rate=self._rate,
            max_pending=cfg["max_pending"], max_wait=self._max_wait, mode=cfg["mode"],
            distracted_population=self._distracted_population,
            ego_population=self._ego_population, ego_driver=cfg["ego_driver"],
            impairment=self._impairment, delivery_reward=cfg["delivery_reward"],
            ttc_threshold=self._ttc_threshold, ttc_penalty=cfg["ttc_penalty"],
            hard_braking=self._hard_braking, hard_braking_penalty=cfg["hard_braking_penalty"],
            collision_penalty=cfg["collision_penalty"], expiry_penalty=cfg["expiry_penalty"],
            env_reward=0.0, terminate_on_collision=bool(cfg["terminate_on_collision"]),
            observation="replace")

    @property
    def current_demand(self) -> float:
        """Demand of the tasks the driver is busy with now (units of nominal task capacity)."""
        return self.wrapped.current_demand(0)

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
            The keys of ``idmts_env.traffic.INFO_KEYS`` for the ego vehicle, plus ``delivered``,
            ``expired``, ``arrived`` (tasks, count), ``reward_terms`` (dict of str to float),
            ``speed`` (m/s), ``action``, ``regime``, ``task_saturation`` (dimensionless),
            ``demand`` (units of nominal task capacity), ``pending`` (count) and
            ``episode_delivered``, ``episode_expired``, ``episode_arrived``; the traffic
            counts ``distracted``, ``impaired`` and ``glancing`` of ``IDMTSTraffic``.

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For an action other than 0 or 1.
        """
        if self.highway.road is None or self.highway.vehicle is None:
            raise RuntimeError("call reset() before step()")
        a = int(np.asarray(action).reshape(-1)[0]) if np.ndim(action) else int(action)
        if a not in (0, 1):
            raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
        obs, reward, terminated, truncated, info = self.wrapped.step(a)
        info["action"] = a
        return obs, reward, terminated, truncated, info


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


class SaturationThreshold(SaturationGate):
    """Baseline: deliver a pending task only while the task saturation is at most ``threshold``
    (``SaturationGate`` on this environment's observation, ``OBS_NAMES``).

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
        super().__init__(threshold, TS_INDEX, QUEUE_INDEX)
