"""``idmts/platoon-v1``: a ring road of IDMTS drivers on which an agent damps stop-and-go waves.

``PlatoonEnv`` holds the description in Gymnasium's sections. The ring is simulated with the
vectorised chain integrator of ``idmts_env.sim`` (the same law and ballistic update as
everywhere in the package), not with highway-env objects.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import (
    driver_overrides,
    paired_drivers,
    resolve_population,
    schedule_from_config,
)
from ..impairment import impairment_from_config
from ..models import FIELDS, IDMTS, DriverParams, equilibrium_speed, model_id, model_name
from ..population import DriverPopulation
from ..sim.chain import (
    RING_STAT_NAMES,
    RS_COLLISIONS,
    RS_CONTACTS,
    RS_FDR,
    RS_HARD_BRAKING,
    RS_HUMAN_STEPS,
    RS_MIN_GAP,
    RS_MIN_TTC,
    RS_STEPS,
    RS_SUM_SPEED,
    RS_SUM_STD,
    advance_ring,
    advance_ring_perceived,
    observe_ring,
)
from ..sim.perception import PerceptionPlan, new_state
from ..traffic import SHARE_KEYS, Baseline, ConstantPolicy
from .spec import HARD_BRAKING_KEY, EnvSpec, Key

OBS_NAMES: tuple[str, ...] = ("speed", "gap", "leader_speed", "follower_gap", "mean_speed",
                              "speed_std", "last_acc", "headway_margin", "closing_rate")
"""Components of the observation vector, in order."""

DEFAULT_DRIVER = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.0, delta=0.5, gamma=3.0)
"""Default driver of the ring (SI): the IDM values of the Flow ring benchmark (Wu et al. 2017)
with IDMTS delta 0.5 and gamma 3. 22 such drivers on 230 m form stop-and-go waves."""

SAFETY: dict[Any, int] = {None: 0, "none": 0, "human": 1, "gipps": 2}
"""Safety filters of the commanded acceleration (config key ``safety``)."""

REWARD_KEYS: tuple[Key, ...] = (
    Key("max_accel", 1.5, "acceleration of action +1", "m/s2", low=0.0, strict=True),
    Key("max_decel", 3.0, "deceleration of action -1", "m/s2", low=0.0, strict=True),
    HARD_BRAKING_KEY,
    Key("speed_scale", 10.0, "speed normalisation of observation and reward", "m/s", low=0.0,
        strict=True),
    Key("speed_reward", 1.0, "reward weight of the mean speed (throughput)"),
    Key("speed_std_penalty", 1.0, "reward weight of the speed spread (wave size)"),
    Key("accel_penalty", 0.05, "reward weight of the squared ego acceleration"),
    Key("jerk_penalty", 0.1, "reward weight of the squared change of ego acceleration"),
    Key("headway_penalty", 1.0, "reward weight of a gap below min_gap + v min_time_headway"),
    Key("min_time_headway", 1.0, "time headway of the headway penalty", "s", low=0.0),
    Key("min_gap", 2.0, "standstill gap of the headway penalty", "m", low=0.0, strict=True),
    Key("ttc_penalty", 1.0, "reward weight of a TTC below ttc_threshold"),
    Key("ttc_threshold", 3.0, "TTC below which the TTC penalty applies", "s", low=0.0,
        strict=True),
    Key("hard_braking_penalty", 0.1, "reward weight per hard-braking event"),
    Key("collision_penalty", 10.0, "reward weight per new collision"),
    Key("collision_time_penalty", 2.0, "reward weight per s of control time a collision ends "
        "early", "1/s"),
)
"""The keys ``PlatoonEnv.reward_terms`` reads (the SUMO env's reward reads them too)."""

SPEC = EnvSpec("idmts/platoon-v1", "a Sugiyama-style ring road of IDMTS drivers; the agent "
               "drives vehicle 0 (continuous acceleration).", (
    Key("n_vehicles", 22, "vehicles on the ring", kind="int", low=2),
    Key("ring_length", 230.0, "ring circumference (Sugiyama et al. 2008)", "m", low=0.0,
        strict=True),
    Key("vehicle_length", 5.0, "length of every vehicle", "m", low=0.0, strict=True),
    Key("model", model_name(IDMTS), "the drivers' law (model_id)", kind="any",
        values="idmts \\| idm+ \\| idm"),
    Key("population", None, "null: every driver DEFAULT_DRIVER; a population name, path or "
        "mapping (sampled per episode); a DriverParams of one or n_vehicles drivers; or a "
        "mapping of DriverParams fields overriding DEFAULT_DRIVER", kind="any",
        values="null, name, path, mapping or DriverParams"),
    Key("driver_overrides", None, "DriverParams fields set on every sampled driver, e.g. "
        "{delta: 0.8}", kind="any", values="null or mapping"),
    Key("distraction", None, "a make_schedule config or DistractionSchedule (additive demand; "
        "switch/both modes swap in the distracted parameter set)", kind="any",
        values="null, mapping or DistractionSchedule"),
    Key("impairment", None, "how the schedule's tasks impair the drivers while they last "
        "(impairment_from_config; needs a distraction)", kind="any",
        values="null, \"default\" or mapping"),
    Key("controlled_vehicle", 0, "index of the agent's vehicle; null: an all-human ring whose "
        "actions are ignored", kind="int", low=0, nullable=True),
    Key("dt", 0.1, "integration step", "s", low=0.0, strict=True),
    Key("action_repeat", 5, "integration steps per agent step", kind="int", low=1),
    Key("duration", 300.0, "control time per episode", "s", low=0.0, strict=True),
    Key("warmup", 60.0, "all-human driving after reset, in which waves form", "s", low=0.0),
    Key("initial_jitter", 1.0, "uniform noise on the start positions (below half the mean "
        "gap)", "m", low=0.0),
    Key("initial_speed", None, "start speed; null: each driver's equilibrium speed at the "
        "mean gap", "m/s", low=0.0, nullable=True),
    *REWARD_KEYS,
    Key("terminate_on_collision", True, "end the episode at a collision", kind="bool"),
    Key("safety", None, "cap of the commanded acceleration: null none; \"human\" the "
        "vehicle's own driver law; \"gipps\" Gipps' (1981) safe speed with b = max_decel",
        kind="choice", choices=tuple(SAFETY)),
    Key("screen_size", 400, "side of the rgb_array picture", "px", kind="int", low=16),
), yaml_name="platoon.yaml")
"""The config keys of ``idmts/platoon-v1``."""


def _zero_action(env: gym.Env) -> ConstantPolicy:
    """A policy commanding zero acceleration (ignored on an all-human ring)."""
    space = env.action_space
    return ConstantPolicy(np.zeros(space.shape, space.dtype))


class PlatoonEnv(gym.Env):
    """Ring road of IDMTS drivers; the agent drives one vehicle (continuous acceleration).

    ## Description

    A single-lane ring (Sugiyama et al. 2008: 22 vehicles on 230 m); the agent drives one of
    its vehicles, every other vehicle follows its own IDMTS parameters, task demand
    (``distraction`` schedule, sampled at the start of each agent step) and its leader. Waves
    form during an all-human warm-up; the agent's task is to damp them without tailgating.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the controlled vehicle's acceleration, scaled by
    ``max_accel`` above 0 and ``max_decel`` below, held for ``action_repeat`` integration
    steps of ``dt`` (default 5 x 0.1 s); optionally capped by a ``safety`` filter. On an
    all-human ring (``controlled_vehicle: null``) the action is ignored.

    ## Observation Space

    ``Box(-10, 10, (9,), float32)``, always finite, see ``OBS_NAMES``: own speed,
    gap to the leader, leader speed, gap of the follower, mean and standard deviation of all
    speeds, own last acceleration, own headway margin
    ``gap - (min_gap + speed * min_time_headway)`` and own closing rate
    ``max(speed - leader_speed, 0) / gap`` (1/s, the inverse time-to-collision).
    Speeds are divided by ``speed_scale`` (m/s), gaps and the headway margin by the mean gap
    ``ring_length / n_vehicles - vehicle_length``, the acceleration by ``max_accel``.

    ## Rewards

    Reward per agent step (``PlatoonEnv.reward_terms``; every weight is a config key):

    ```text
        speed_reward * mean_speed / speed_scale                  throughput
      - speed_std_penalty * speed_std / speed_scale              wave size
      - accel_penalty * (ego_acc / max_decel)**2                 smoothness
      - jerk_penalty * ((ego_acc - last_acc) / (max_accel + max_decel))**2
      - headway_penalty * clip((s_safe - gap) / s_safe, 0, 1)    s_safe = min_gap + v T_min
      - ttc_penalty * clip(1 - ttc / ttc_threshold, 0, 1)        ttc = gap / (v - v_leader), closing
      - hard_braking_penalty * hard_braking_events
      - collision_penalty * new_collisions
      - collision_time_penalty * remaining_s                     once, when a collision ends it
    ```

    with T_min = ``min_time_headway``.

    mean_speed and speed_std (the spread of speeds across all vehicles) are averaged over the
    integration steps of the agent step; gap, v, v_leader and ego_acc are those of the controlled
    vehicle at the end of the agent step (ttc = 0 in contact, inf when not closing); remaining_s
    is the control time left (s) when a collision terminates the episode: the default 2 per s
    (1 per agent step of 0.5 s) makes a crash cost more than driving on with any per-step reward
    above -1 (the throughput term alone is about +0.35 on the default ring), so ending the
    episode early never pays. The headway and TTC terms (defaults: 1 s and 2 m, the human
    drivers' T and s0; 3 s) stop the controller from damping waves by tailgating, which the
    throughput term alone rewards: a vehicle that keeps a short gap hands its space to the
    others. Setting ``headway_penalty``, ``ttc_penalty``, ``accel_penalty`` and
    ``collision_time_penalty`` to 0 gives the earlier reward.

    ## Starting State

    Vehicles evenly spaced on the ring with uniform position noise of ``initial_jitter`` m,
    at ``initial_speed`` (default: each driver's equilibrium speed at the mean gap); drivers
    drawn from ``population`` per episode; then ``warmup`` s of all-human driving.

    ## Episode End

    Truncated after ``duration`` s under control; terminated at a collision when
    ``terminate_on_collision``.

    ## Arguments

    ``gym.make("idmts/platoon-v1", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/platoon-v1 -->
    - `n_vehicles` (22; integer >= 2): vehicles on the ring
    - `ring_length` (230.0 m; > 0): ring circumference (Sugiyama et al. 2008)
    - `vehicle_length` (5.0 m; > 0): length of every vehicle
    - `model` (idmts; idmts | idm+ | idm): the drivers' law (model_id)
    - `population` (null; null, name, path, mapping or DriverParams): null: every driver
      DEFAULT_DRIVER; a population name, path or mapping (sampled per episode); a DriverParams
      of one or n_vehicles drivers; or a mapping of DriverParams fields overriding
      DEFAULT_DRIVER
    - `driver_overrides` (null; null or mapping): DriverParams fields set on every sampled
      driver, e.g. {delta: 0.8}
    - `distraction` (null; null, mapping or DistractionSchedule): a make_schedule config or
      DistractionSchedule (additive demand; switch/both modes swap in the distracted parameter
      set)
    - `impairment` (null; null, "default" or mapping): how the schedule's tasks impair the
      drivers while they last (impairment_from_config; needs a distraction)
    - `controlled_vehicle` (0; integer >= 0 or null): index of the agent's vehicle; null: an
      all-human ring whose actions are ignored
    - `dt` (0.1 s; > 0): integration step
    - `action_repeat` (5; integer >= 1): integration steps per agent step
    - `duration` (300.0 s; > 0): control time per episode
    - `warmup` (60.0 s; >= 0): all-human driving after reset, in which waves form
    - `initial_jitter` (1.0 m; >= 0): uniform noise on the start positions (below half the mean
      gap)
    - `initial_speed` (null m/s; >= 0 or null): start speed; null: each driver's equilibrium
      speed at the mean gap
    - `max_accel` (1.5 m/s2; > 0): acceleration of action +1
    - `max_decel` (3.0 m/s2; > 0): deceleration of action -1
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `speed_scale` (10.0 m/s; > 0): speed normalisation of observation and reward
    - `speed_reward` (1.0; any finite): reward weight of the mean speed (throughput)
    - `speed_std_penalty` (1.0; any finite): reward weight of the speed spread (wave size)
    - `accel_penalty` (0.05; any finite): reward weight of the squared ego acceleration
    - `jerk_penalty` (0.1; any finite): reward weight of the squared change of ego acceleration
    - `headway_penalty` (1.0; any finite): reward weight of a gap below min_gap + v
      min_time_headway
    - `min_time_headway` (1.0 s; >= 0): time headway of the headway penalty
    - `min_gap` (2.0 m; > 0): standstill gap of the headway penalty
    - `ttc_penalty` (1.0; any finite): reward weight of a TTC below ttc_threshold
    - `ttc_threshold` (3.0 s; > 0): TTC below which the TTC penalty applies
    - `hard_braking_penalty` (0.1; any finite): reward weight per hard-braking event
    - `collision_penalty` (10.0; any finite): reward weight per new collision
    - `collision_time_penalty` (2.0 1/s; any finite): reward weight per s of control time a
      collision ends early
    - `terminate_on_collision` (true; true | false): end the episode at a collision
    - `safety` (null; null | none | human | gipps): cap of the commanded acceleration: null
      none; "human" the vehicle's own driver law; "gipps" Gipps' (1981) safe speed with b =
      max_decel
    - `screen_size` (400 px; integer >= 16): side of the rgb_array picture
    <!-- /keys -->

    ## Version History

    - v1: a task never makes a driver brake less (the law's demand floor acts on the braking
      a task adds, `idmts_env.models.laws`), perception errors start stationary at a
      driver's first task; `hard_braking` is an acceleration (-3.0 m/s2, was +3.0).
      Without `distraction` and `impairment` the dynamics and reward equal v0's.
    - v0: first version; its reward gained the headway, TTC and collision-time terms
      during v0 (set `headway_penalty`, `ttc_penalty`, `accel_penalty` and
      `collision_time_penalty` to 0 for the first reward).

    Parameters
    ----------
    config : Mapping or None
        Configuration keys (above) overriding the defaults.
    render_mode : {"rgb_array"} or None
        ``"rgb_array"`` to make ``render`` return images.
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Attributes
    ----------
    config : dict
        The merged configuration.
    params : DriverParams or None
        The drivers of the current episode, shape (``n_vehicles``,) (SI); None before
        ``reset``.
    controlled : int
        Index of the controlled vehicle; -1 on an all-human ring.
    mean_gap : float
        Mean bumper-to-bumper gap, ``ring_length / n_vehicles - vehicle_length`` (m).
    max_steps : int
        Agent steps per episode (``duration / (dt * action_repeat)``).

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/platoon-v1", config={"duration": 5.0, "warmup": 5.0})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space.shape == (1,)
    True
    >>> env.close()
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    config_spec = SPEC

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: the all-human ring (no controlled vehicle).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"all-human ring": Baseline(_zero_action, {"controlled_vehicle": None})}

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration.

        Returns
        -------
        dict
            A fresh dict of every key and its default (see the class docstring).
        """
        return SPEC.defaults()

    def __init__(self, config: Mapping[str, Any] | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__()
        cfg = SPEC.merge(type(self).__name__, config, kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.config = cfg
        self._validate()
        n = self.n
        self.observation_space = spaces.Box(-10.0, 10.0, (len(OBS_NAMES),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        # preallocated state (filled in reset)
        self._x = np.zeros(n)
        self._v = np.zeros(n)
        self._len = np.full(n, self._veh_len)
        self._acc = np.zeros(n)
        self._reg = np.zeros(n, np.int64)
        self._gap = np.zeros(n)
        self._dem = np.zeros(n)
        self._ov = np.full(n, np.nan)
        self._hb = np.zeros(n, np.int64)
        self._coll = np.zeros(n, np.int64)
        self._stats = np.zeros(len(RING_STAT_NAMES))
        self._vs = np.zeros(n)
        self._obs = np.zeros(len(OBS_NAMES), np.float32)
        self._P = np.zeros((len(FIELDS), n))
        self._P_normal = self._P.copy()
        self._P_distracted: np.ndarray | None = None
        self._t = 0.0
        self._steps = 0
        self._last_acc = 0.0
        self._ep = {"collisions": 0, "hard_braking": 0}
        self._crashed = False
        self._background: np.ndarray | None = None
        self.params: DriverParams | None = None

    # -- configuration ------------------------------------------------------------------------
    def _validate(self) -> None:
        cfg = self.config
        v = SPEC.check(cfg)
        self.n = v["n_vehicles"]
        self.ring_length, self._veh_len = v["ring_length"], v["vehicle_length"]
        if self.ring_length <= self.n * self._veh_len:
            raise ValueError(f"config['ring_length']={self.ring_length} m leaves no gap for "
                             f"{self.n} vehicles of {self._veh_len} m")
        try:
            self._model = model_id(cfg["model"])
        except ValueError as exc:
            raise ValueError(f"config['model']: {exc}") from None
        self.dt, self.action_repeat = v["dt"], v["action_repeat"]
        self.duration, self.warmup, self._jitter = v["duration"], v["warmup"], v["initial_jitter"]
        self.mean_gap = self.ring_length / self.n - self._veh_len
        if self._jitter >= 0.5 * self.mean_gap:
            raise ValueError(f"config['initial_jitter']={self._jitter} m must be below half the "
                             f"mean gap ({0.5 * self.mean_gap:.3g} m)")
        ctrl = v["controlled_vehicle"]
        if ctrl is not None and ctrl >= self.n:
            raise ValueError(f"config['controlled_vehicle'] must be None or an index in "
                             f"[0, {self.n}), got {ctrl!r}")
        self.controlled = -1 if ctrl is None else ctrl
        self._safe = SAFETY[cfg["safety"]]
        self.max_steps = max(1, int(round(self.duration / (self.dt * self.action_repeat))))
        self._warmup_steps = int(round(self.warmup / self.dt))
        self._overrides = driver_overrides(cfg["driver_overrides"], "config['driver_overrides']")
        self._population = self._drivers(cfg["population"], "config['population']")
        self._schedule = (None if cfg["distraction"] is None
                          else schedule_from_config(cfg, "distraction"))
        self._impairment = impairment_from_config(cfg["impairment"], "config['impairment']")
        if self._impairment is not None and self._schedule is None:
            raise ValueError("config['impairment'] acts while a task lasts: it needs a "
                             "config['distraction'] schedule")
        if (self._impairment is None and self._schedule is not None
                and isinstance(self._population, DriverPopulation)):
            self._impairment = self._population.impairment  # the population's own, if any
        self._distracted = None
        if self._schedule is not None and self._schedule.switches:
            self._distracted = self._drivers(self._schedule.distracted,
                                             "config['distraction']")
        self._fixed_params: DriverParams | None = None
        if isinstance(self._population, DriverParams):
            self._fixed_params = self._finish_params(self._population)

    def _drivers(self, value: Any, where: str) -> Any:
        """DriverParams (of one or ``n_vehicles`` drivers) or a population to sample from."""
        if value is None:
            return DEFAULT_DRIVER
        if isinstance(value, DriverParams):
            if value.shape not in ((), (self.n,)):
                raise ValueError(f"{where} DriverParams has shape {value.shape}; "
                                 f"expected () or ({self.n},)")
            return value
        if isinstance(value, Mapping) and set(value) <= set(FIELDS):
            try:
                return DEFAULT_DRIVER.replace(**value)
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
        return resolve_population(value, where)

    def _finish_params(self, p: DriverParams) -> DriverParams:
        if self._overrides:
            try:
                p = p.replace(**self._overrides)
            except ValueError as exc:
                raise ValueError(f"config['driver_overrides']: {exc}") from None
        return p.broadcast_to((self.n,))

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: draw the drivers, place them on the ring and run the warm-up.

        Parameters
        ----------
        seed : int or None
            Seed of the episode's generator (drivers, initial positions, distraction).
        options : dict or None
            Ignored.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (9,), the components ``OBS_NAMES`` (module docstring).
        info : dict
            The keys of ``idmts_env.traffic.INFO_KEYS`` plus ``t`` (s since reset), ``speed_std``
            (m/s), ``min_gap`` (m), ``ego_speed`` (m/s), ``ego_gap`` (m) and ``ego_acc``
            (m/s2).
        """
        super().reset(seed=seed)
        rng = self.np_random
        n = self.n
        # one seed for the normal and the distracted draw: with the same parameter layout the
        # two draws are quantile-coupled (a driver keeps its rank when distracted)
        normal, distracted = paired_drivers(self._population, self._distracted, n, rng)
        p = self._fixed_params if self._fixed_params is not None else self._finish_params(normal)
        self.params = p
        for k, name in enumerate(FIELDS):
            self._P[k] = getattr(p, name)
        self._P_normal = self._P.copy()
        self._P_distracted = None
        if distracted is not None:
            pd = self._finish_params(distracted)
            self._P_distracted = np.stack([np.asarray(getattr(pd, f), float) for f in FIELDS])
        spacing = self.ring_length / n
        self._x[:] = self.ring_length - spacing * np.arange(n)
        if self._jitter:
            self._x += rng.uniform(-self._jitter, self._jitter, n)
        v0 = self.config["initial_speed"]
        if v0 is None:
            self._v[:] = equilibrium_speed(self.mean_gap, p, model=self._model)
        else:
            self._v[:] = float(v0)
        self._acc[:] = 0.0
        self._gap[:] = self.mean_gap
        self._reg[:] = 0
        self._hb[:] = 0
        self._coll[:] = 0
        self._ov[:] = np.nan
        self._dem[:] = 0.0
        self._t = 0.0
        self._steps = 0
        self._last_acc = 0.0
        self._plan = None
        self._k = 0
        if self._impairment is not None:  # its own stream: the unimpaired draws stay the same
            self._plan = PerceptionPlan(n, rng.spawn(1)[0])
            self._perception = new_state(n, self.dt)
        self.n_impaired = 0
        self._ep = {"collisions": 0, "hard_braking": 0}
        self._stats[:] = 0.0
        self._stats[RS_MIN_GAP] = self._stats[RS_MIN_TTC] = np.inf
        if self._schedule is not None:
            self._schedule.reset(n, rng)
        if self._warmup_steps:
            if self._schedule is None:
                self._integrate(self._warmup_steps, control=False)
            else:  # sample the schedule as often as under control
                left = self._warmup_steps
                while left > 0:
                    k = min(left, self.action_repeat)
                    self._integrate(k, control=False)
                    left -= k
            self._ep = {"collisions": 0, "hard_braking": 0}
        ego = max(self.controlled, 0)
        self._crashed = bool(self._coll[ego])
        self._last_acc = float(self._acc[ego])
        return self._observation(), self._info()

    def _integrate(self, n_sub: int, control: bool, cmd: float = 0.0) -> None:
        if self._schedule is not None:
            self._dem[:] = self._schedule.demand(self._t)
            if self._P_distracted is not None:
                active = self._schedule.active(self._t)
                np.copyto(self._P, np.where(active, self._P_distracted, self._P_normal))
        ctrl = self.controlled if control else -1
        args = (self._model, self._x, self._v, self._len, self.ring_length, self._dem,
                self._ov, self.dt, n_sub, self._P, self._acc, self._reg, self._gap,
                self._vs, ctrl, cmd, self._safe, self.config["max_decel"],
                -self.config["hard_braking"], self._hb, self._coll, self._stats)
        if self._plan is None:
            advance_ring(*args)
        else:
            imps = self._impairment.of_active(self._schedule.task_names,
                                              self._schedule.active_tasks(self._t))
            self.n_impaired = sum(imp is not None for imp in imps)
            steps = [self._plan.step(imps, self.dt) for _ in range(n_sub)]
            inputs = (np.stack([st[j] for st in steps]) for j in range(3))
            advance_ring_perceived(*args, self._k, *inputs, *self._perception)
            self._k += n_sub
        self._t += n_sub * self.dt
        self._ep["collisions"] += int(self._stats[RS_COLLISIONS])
        self._ep["hard_braking"] += int(self._stats[RS_HARD_BRAKING])
        self._crashed = self._crashed or bool(self._coll[max(self.controlled, 0)])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Command the controlled vehicle for ``action_repeat`` integration steps.

        Parameters
        ----------
        action : numpy.ndarray
            Shape (1,), in [-1, 1] (dimensionless): the acceleration as a fraction of
            ``max_accel`` (positive) or of ``max_decel`` (negative); a non-finite value reads
            as 0. Ignored on an all-human ring.

        Returns
        -------
        observation : numpy.ndarray
            As from ``reset``.
        reward : float
            The sum of ``reward_terms``.
        terminated : bool
            Whether vehicles touched during the step (with ``terminate_on_collision``).
        truncated : bool
            Whether ``duration`` seconds of control have passed.
        info : dict
            As from ``reset``, over the step's integration steps, plus ``ego_ttc`` (s) and
            ``reward_terms`` (dict of str to float).
        """
        cfg = self.config
        ctrl = self.controlled
        if ctrl >= 0:
            u = float(np.asarray(action, dtype=float).reshape(-1)[0])
            if not math.isfinite(u):
                u = 0.0
            u = min(max(u, -1.0), 1.0)
            acc_cmd = u * (cfg["max_accel"] if u >= 0.0 else cfg["max_decel"])
        else:
            acc_cmd = 0.0
        self._integrate(self.action_repeat, control=True, cmd=acc_cmd)
        self._steps += 1
        st = self._stats
        nsub = st[RS_STEPS]
        mean_speed = st[RS_SUM_SPEED] / nsub
        speed_std = st[RS_SUM_STD] / nsub
        ego = max(ctrl, 0)
        ego_acc = float(self._acc[ego])
        terminated = bool(cfg["terminate_on_collision"] and st[RS_CONTACTS] > 0)
        truncated = self._steps >= self.max_steps
        lead = self.n - 1 if ego == 0 else ego - 1
        remaining = (self.max_steps - self._steps) * self.dt * self.action_repeat
        terms = self.reward_terms(cfg, mean_speed, speed_std, self._ego_gap(),
                                  float(self._v[ego]), float(self._v[lead]), ego_acc,
                                  self._last_acc, st[RS_HARD_BRAKING], st[RS_COLLISIONS],
                                  remaining if terminated else 0.0)
        self._last_acc = ego_acc
        reward = sum(terms.values())
        info = self._info()
        info["mean_speed"] = float(mean_speed)
        info["speed_std"] = float(speed_std)
        info["ego_ttc"] = self._ego_ttc()
        info["reward_terms"] = terms
        return self._observation(), float(reward), terminated, truncated, info

    @staticmethod
    def reward_terms(cfg: Mapping[str, Any], mean_speed: float, speed_std: float, gap: float,
                     v: float, v_leader: float, ego_acc: float, last_acc: float,
                     hard_braking: float, collisions: float, remaining_s: float
                     ) -> dict[str, float]:
        """The signed reward terms of one agent step; they sum to the reward (module docstring).

        Parameters
        ----------
        cfg : Mapping
            The configuration (reward weights, ``speed_scale``, ``max_accel``, ``max_decel``,
            ``min_gap``, ``min_time_headway``, ``ttc_threshold``).
        mean_speed : float
            Mean speed of all vehicles, averaged over the step's integration steps (m/s).
        speed_std : float
            Standard deviation of the speeds across vehicles, averaged likewise (m/s).
        gap : float
            Gap of the controlled vehicle to its leader at the end of the step (m).
        v : float
            Speed of the controlled vehicle (m/s).
        v_leader : float
            Speed of its leader (m/s).
        ego_acc : float
            Acceleration of the controlled vehicle at the end of the step (m/s2).
        last_acc : float
            Its acceleration at the end of the previous agent step (m/s2).
        hard_braking : float
            Hard-braking events during the step (count).
        collisions : float
            New collisions during the step (count).
        remaining_s : float
            Control time lost to a terminating collision (s); 0 otherwise.

        Returns
        -------
        dict of str to float
            The terms ``speed``, ``speed_std``, ``accel``, ``jerk``, ``headway``, ``ttc``,
            ``hard_braking`` and ``collision``, each weighted and signed.
        """
        scale = cfg["speed_scale"]
        jerk = (ego_acc - last_acc) / (cfg["max_accel"] + cfg["max_decel"])
        s_safe = cfg["min_gap"] + max(v, 0.0) * cfg["min_time_headway"]
        shortfall = min(max((s_safe - gap) / s_safe, 0.0), 1.0)
        closing = v - v_leader
        if gap <= 0.0:
            ttc = 0.0
        elif closing > 0.0:
            ttc = gap / closing
        else:
            ttc = math.inf
        ttc_short = min(max(1.0 - ttc / cfg["ttc_threshold"], 0.0), 1.0)
        terms = {
            "speed": cfg["speed_reward"] * mean_speed / scale,
            "speed_std": -cfg["speed_std_penalty"] * speed_std / scale,
            "accel": -cfg["accel_penalty"] * (ego_acc / cfg["max_decel"]) ** 2,
            "jerk": -cfg["jerk_penalty"] * jerk * jerk,
            "headway": -cfg["headway_penalty"] * shortfall,
            "ttc": -cfg["ttc_penalty"] * ttc_short,
            "hard_braking": -cfg["hard_braking_penalty"] * float(hard_braking),
            "collision": -(cfg["collision_penalty"] * float(collisions)
                           + cfg["collision_time_penalty"] * remaining_s),
        }
        return {k: float(val) for k, val in terms.items()}

    def _observation(self) -> np.ndarray:
        cfg = self.config
        observe_ring(self._x, self._v, self._len, self.ring_length, max(self.controlled, 0),
                 self._last_acc, cfg["speed_scale"], self.mean_gap, cfg["max_accel"],
                 cfg["min_gap"], cfg["min_time_headway"], self._obs)
        return self._obs.copy()

    def _info(self) -> dict[str, Any]:
        st = self._stats
        human = max(st[RS_HUMAN_STEPS], 1.0)
        v = self._v
        return {
            "t": self._t,
            "mean_speed": float(v.mean()),
            "speed_std": float(v.std()),
            **{key: float(st[RS_FDR + r] / human) for r, key in enumerate(SHARE_KEYS)},
            "min_gap": float(st[RS_MIN_GAP]),
            "min_ttc": float(st[RS_MIN_TTC]),
            "collisions": int(st[RS_COLLISIONS]),
            "crashed": self._crashed,
            "hard_braking": int(st[RS_HARD_BRAKING]),
            "episode_collisions": self._ep["collisions"],
            "episode_hard_braking": self._ep["hard_braking"],
            "ego_speed": float(v[max(self.controlled, 0)]),
            "impaired": int(self.n_impaired),
            "ego_gap": self._ego_gap(),
            "ego_acc": float(self._acc[max(self.controlled, 0)]),
        }

    def _ego_ttc(self) -> float:
        """Time-to-collision (s) of the controlled vehicle now (inf when not closing)."""
        k = max(self.controlled, 0)
        j = self.n - 1 if k == 0 else k - 1
        gap, closing = self._ego_gap(), float(self._v[k] - self._v[j])
        if gap <= 0.0:
            return 0.0
        return gap / closing if closing > 0.0 else math.inf

    def _ego_gap(self) -> float:
        k = max(self.controlled, 0)
        j = self.n - 1 if k == 0 else k - 1
        rear = self._x[j] - self._len[j] + (self.ring_length if k == 0 else 0.0)
        return float(rear - self._x[k])

    # -- helpers for analysis -----------------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """Front positions (m, unwrapped; vehicle i follows vehicle i-1)."""
        return self._x.copy()

    @property
    def speeds(self) -> np.ndarray:
        """Speeds (m/s)."""
        return self._v.copy()

    @property
    def gaps(self) -> np.ndarray:
        """Current bumper-to-bumper gaps (m) to each vehicle's leader."""
        lead_rear = np.roll(self._x - self._len, 1)
        lead_rear[0] += self.ring_length
        return lead_rear - self._x

    @property
    def time(self) -> float:
        """Simulated time since reset (s), warm-up included."""
        return self._t

    # -- rendering ----------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """An image of the ring.

        Vehicles are coloured from red (stopped) to green (``speed_scale`` or faster); the
        controlled vehicle is blue.

        Returns
        -------
        numpy.ndarray or None
            RGB, shape (``screen_size``, ``screen_size``, 3), uint8; None unless
            ``render_mode`` is ``"rgb_array"``.
        """
        if self.render_mode != "rgb_array":
            return None
        size = int(self.config["screen_size"])
        if self._background is None:
            yy, xx = np.mgrid[0:size, 0:size]
            r = np.hypot(xx - size / 2, yy - size / 2)
            img = np.full((size, size, 3), 255, np.uint8)
            radius = 0.4 * size
            road = np.abs(r - radius) < max(2.0, 0.03 * size)
            img[road] = (170, 170, 170)
            self._background = img
        img = self._background.copy()
        radius = 0.4 * size
        theta = 2 * np.pi * np.mod(self._x, self.ring_length) / self.ring_length
        cx = np.round(size / 2 + radius * np.cos(theta)).astype(int)
        cy = np.round(size / 2 - radius * np.sin(theta)).astype(int)
        frac = np.clip(self._v / self.config["speed_scale"], 0.0, 1.0)
        colours = np.stack([255 * (1 - frac), 200 * frac, np.zeros_like(frac)], 1).astype(np.uint8)
        if self.controlled >= 0:
            colours[self.controlled] = (0, 60, 255)
        half = max(1, int(0.012 * size)) if self.n <= 200 else 1
        for i in range(self.n):
            img[max(cy[i] - half, 0):cy[i] + half + 1, max(cx[i] - half, 0):cx[i] + half + 1] = \
                colours[i]
        return img


__all__ = ["DEFAULT_DRIVER", "OBS_NAMES", "SAFETY", "PlatoonEnv"]
