"""``idmts/distraction-v1``: an in-vehicle workload manager for an IDMTS driver.

A thin composition of ``idmts_env.wrappers.WorkloadControl`` over
``idmts_env.wrappers.IDMTSTraffic`` over highway-env's ``HighwayEnv``; ``DistractionEnv``
holds the description in Gymnasium's sections.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from highway_env.envs.highway_env import HighwayEnv
from numpy.typing import ArrayLike

from ..config import (
    check_traffic_config,
    driver_overrides,
    population_from_config,
)
from ..distraction import MODES, parse_tasks
from ..impairment import impairment_from_config
from ..models import IDMTS, DriverParams, model_name
from ..traffic import Baseline, ConstantPolicy, SaturationGate
from ..wrappers import WORKLOAD_OBS_NAMES
from .highway import POPULATION_KEY, TRAFFIC_CLASS_KEY, ComposedHighwayEnv, highway_keys
from .spec import HARD_BRAKING_KEY, EnvSpec, Key, task_keys

OBS_NAMES: tuple[str, ...] = WORKLOAD_OBS_NAMES
"""Components of the observation, in order (``idmts_env.wrappers.WORKLOAD_OBS_NAMES``)."""
TS_INDEX = OBS_NAMES.index("task_saturation")
QUEUE_INDEX = OBS_NAMES.index("queue_fill")


SPEC = EnvSpec("idmts/distraction-v1", "deliver (1) or hold (0) the oldest pending secondary "
               "task of an IDMTS ego driver in highway traffic.", (
    POPULATION_KEY, TRAFFIC_CLASS_KEY,
    Key("ego_population", "ngsim_i80", "the ego driver is drawn from this population ...",
        kind="any", values="name, path or mapping"),
    Key("ego_driver", None, "... then these DriverParams fields override the draw, e.g. "
        "{delta: 0.8}", kind="any", values="null or mapping"),
    *task_keys(0.1),
    Key("mode", "additive", "how a task acts: its demand adds to the driver's (additive), the "
        "driver takes a distracted parameter set (switch), or both", kind="choice",
        choices=MODES),
    Key("distracted_population", "simulator_distracted_idmts", "the distracted parameter sets "
        "of switch and both (quantile-coupled to the ego's draw)", kind="any",
        values="name, path or mapping"),
    Key("impairment", None, "how a delivered task's kind impairs the driver's perception "
        "(impairment_from_config): null off, \"default\" per task kind, or a mapping",
        kind="any", values="null, \"default\" or mapping"),
    Key("delivery_reward", 1.0, "reward per delivered task", low=0.0),
    Key("ttc_threshold", 2.0, "TTC below which the TTC penalty applies", "s", low=0.0),
    Key("ttc_penalty", 1.0, "reward weight of a step with a TTC below ttc_threshold", low=0.0),
    HARD_BRAKING_KEY,
    Key("hard_braking_penalty", 1.0, "reward weight of a step with hard braking", low=0.0),
    Key("collision_penalty", 10.0, "reward weight of the ego's crash", low=0.0),
    Key("expiry_penalty", 0.0, "reward weight per expired task", low=0.0),
    Key("terminate_on_collision", True, "end the episode when the ego crashes", kind="bool"),
    *highway_keys(15, 60)), base=HighwayEnv.default_config, yaml_name="distraction.yaml")
"""The config keys of ``idmts/distraction-v1`` (and every key of highway-env's ``highway-v0``)."""


class DistractionEnv(ComposedHighwayEnv):
    """Decide when to deliver secondary tasks to an IDMTS driver in highway traffic.

    ## Description

    A thin composition: ``idmts_env.wrappers.WorkloadControl`` (the ego alone, observation
    replaced) over ``idmts_env.wrappers.IDMTSTraffic`` (metrics over the ego) over highway-env's
    ``HighwayEnv``. The ego vehicle is an ``IDMTSVehicle`` (its own IDMTS longitudinal law and
    MOBIL lane changes) in highway-env traffic on a multi-lane highway. Secondary tasks (phone
    calls, messages) arrive at random (Poisson, ``task_rate`` per s) and wait in a queue of at
    most ``max_pending`` tasks; a task not delivered within ``max_wait`` s expires. A delivered
    task occupies the driver for its duration (drawn at arrival, lognormal with the task's mean
    and sd): its demand adds to the driver's task demand (``mode: additive``, Table 1 / Eq. 1 of
    the paper) and/or the driver switches to a distracted parameter set (``mode: switch``;
    ``distracted_population``, quantile-coupled to the driver's own draw); with ``impairment``
    the task's kind (phone call, message) also impairs the driver's perception.

    ## Action Space

    At every agent step
    the agent chooses (``Discrete(2)``) whether to deliver the oldest pending task to the driver
    now (1) or hold (0).

    ## Observation Space

    ``Box(-10, 10, (10,), float32)``, always finite, see ``OBS_NAMES``:
    speed / 30 m/s, gap / 100 m (at most 2; 2 without a leader), approach rate / 10 m/s, task
    saturation TS (at most 5), 1 / TTC in 1/s (at most 5; 0 when not closing in), current
    secondary-task demand, queue fill (pending / max_pending), demand of the oldest pending task,
    its waiting time / max_wait, remaining time of the current task / 60 s (at most 2).

    ## Rewards

    Reward per agent step (``[c]`` is 1 where ``c`` holds during the step, else 0):

    ```text
        delivery_reward * delivered
      - ttc_penalty * [min TTC < ttc_threshold]
      - hard_braking_penalty * [a frame with applied acceleration < hard_braking]
      - collision_penalty * [ego crashed]
      - expiry_penalty * expired
    ```

    ## Starting State

    highway-env's traffic (``vehicles_count``, 3 lanes) with the ego's driver drawn from
    ``ego_population`` (``ego_driver`` fields set) and an empty task queue.

    ## Episode End

    Terminated when the ego crashes (with ``terminate_on_collision``); truncated after
    ``duration`` s.

    ## Arguments

    ``gym.make("idmts/distraction-v1", config={...})``, merged over ``default_config()``
    (highway-v0's keys and these); unknown keys are rejected by name. Keys (default, unit;
    allowed):

    <!-- keys idmts/distraction-v1 -->
    - `population` (ngsim_i80; name, path or mapping): the traffic's drivers: a population name
      (configs/populations), a path, or a mapping of that layout
    - `other_vehicles_type` (null; null or dotted path): null: the IDMTS (or IDM+) class bound
      to population; else any dotted vehicle class path
    - `ego_population` (ngsim_i80; name, path or mapping): the ego driver is drawn from this
      population ...
    - `ego_driver` (null; null or mapping): ... then these DriverParams fields override the
      draw, e.g. {delta: 0.8}
    - `tasks` (see default_config(); list of mappings): task kinds (name, demand in units of
      task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals);
      default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
    - `task_rate` (0.1 1/s; >= 0): Poisson arrival rate of tasks
    - `max_pending` (3; integer >= 1): tasks waiting at most (an arrival at a full queue
      expires)
    - `max_wait` (30.0 s; > 0): waiting time after which a pending task expires
    - `mode` (additive; additive | switch | both): how a task acts: its demand adds to the
      driver's (additive), the driver takes a distracted parameter set (switch), or both
    - `distracted_population` (simulator_distracted_idmts; name, path or mapping): the
      distracted parameter sets of switch and both (quantile-coupled to the ego's draw)
    - `impairment` (null; null, "default" or mapping): how a delivered task's kind impairs the
      driver's perception (impairment_from_config): null off, "default" per task kind, or a
      mapping
    - `delivery_reward` (1.0; >= 0): reward per delivered task
    - `ttc_threshold` (2.0 s; >= 0): TTC below which the TTC penalty applies
    - `ttc_penalty` (1.0; >= 0): reward weight of a step with a TTC below ttc_threshold
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `hard_braking_penalty` (1.0; >= 0): reward weight of a step with hard braking
    - `collision_penalty` (10.0; >= 0): reward weight of the ego's crash
    - `expiry_penalty` (0.0; >= 0): reward weight per expired task
    - `terminate_on_collision` (true; true | false): end the episode when the ego crashes
    - `lanes_count` (3; integer >= 1): lanes (highway-v0: 4)
    - `vehicles_count` (15; integer >= 0): traffic vehicles (highway-v0: 50)
    - `simulation_frequency` (10 Hz; integer >= 1): simulation frames per s (highway-v0: 15)
    - `policy_frequency` (1 Hz; integer >= 1): agent steps per s
    - `duration` (60 s; > 0): episode length (highway-v0: 40)
    - every other key of highway-env's `highway-v0`, with its default.
    <!-- /keys -->

    ## Baselines

    Baselines: ``AlwaysDeliver`` and ``SaturationThreshold`` (deliver only while TS is at most a
    threshold), with an SB3-like ``predict(obs)``.

    ## Version History

    - v1: the IDMTS law's corrected demand floor (a task never makes a close follower brake
      less); perception errors start stationary at a driver's first task.
    - v0: first version.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/distraction-v1", config={"duration": 2, "vehicles_count": 5})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
    """

    config_spec = SPEC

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

    def _validate(self) -> None:
        cfg = self.config
        v = self.config_spec.check(cfg)
        self._population = population_from_config(cfg, "population")
        self._ego_population = population_from_config(cfg, "ego_population",
                                                      model=model_name(IDMTS))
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
        self._rate, self._max_wait = v["task_rate"], v["max_wait"]
        self._ttc_threshold, self._hard_braking = v["ttc_threshold"], v["hard_braking"]
        if cfg["controlled_vehicles"] != 1:
            raise ValueError("config['controlled_vehicles'] must be 1 (one ego driver)")
        self._traffic_class = check_traffic_config(
            cfg, self._population, ("vehicles_count", "lanes_count", "simulation_frequency",
                                    "policy_frequency"))

    def _compose(self, env: gym.Env) -> gym.Env:
        from ..wrappers import IDMTSTraffic, WorkloadControl

        cfg = self.config
        traffic = IDMTSTraffic(env, population=self._population, hard_braking=self._hard_braking,
                               other_vehicles_type=self._traffic_class, metrics="ego")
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
