"""``idmts/highway-fast-v0``: highway-env's straight highway with IDMTS traffic, compiled.

``HighwayFastEnv`` holds the description in Gymnasium's sections and ``HighwayFastVectorEnv``
is its native vector environment; the kernel is ``idmts_env.envs.highway_fast_kernel``. The
scene is the one of ``idmts/highway-v1`` (highway-env's ``HighwayEnv`` with
``idmts_env.vehicles.DriverVehicle`` traffic), re-stated so that one numba call advances all
simulation frames of an agent step, of one environment or of a whole batch. highway-env is
not imported: its configs (``observation``, ``action``, reward keys) are read as highway-env
reads them.

Drivers are drawn per vehicle from a pool of ``driver_pool`` parameter sets sampled once from
the population with ``driver_pool_seed`` (``population.sample(n, rng)``), which keeps resets
compiled; each environment draws from its own splitmix64 generator, so an episode is fixed by
its reset seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike

from ..config import hard_braking_threshold, resolve_population, schedule_from_config
from ..distraction import FixedIntervals, NoDistraction, StochasticEpisodes
from ..impairment import impairment_from_config
from ..models import FIELDS
from ..models.laws import kernel_model_id
from ..sim.perception import MEM_WIDTH, history_length
from ..sim.random import seed_states
from ..stats import lognormal_params
from ..traffic import Baseline, ConstantPolicy
from . import highway_fast_kernel as k
from .spec import HARD_BRAKING_KEY, IMPAIRMENT_KEY, EnvSpec, Key
from .vector import NativeVectorEnv

ENV_ID = "idmts/highway-fast-v0"

OBS_DEFAULTS: dict[str, Any] = {
    "type": "Kinematics", "vehicles_count": 5, "features": ["presence", "x", "y", "vx", "vy"],
    "features_range": None, "absolute": False, "order": "sorted", "normalize": True,
    "clip": True, "see_behind": False, "observe_intentions": False, "include_obstacles": True}
"""highway-env's ``KinematicObservation`` arguments and defaults."""
TTC_OBS_DEFAULTS: dict[str, Any] = {"type": "TimeToCollision", "horizon": 10}
"""highway-env's ``TimeToCollisionObservation`` arguments and defaults (horizon, s)."""

ACTION_DEFAULTS: dict[str, dict[str, Any]] = {
    "DiscreteMetaAction": {"longitudinal": True, "lateral": True,
                           "target_speeds": [20.0, 25.0, 30.0]},
    "ContinuousAction": {"acceleration_range": [-5.0, 5.0],
                         "steering_range": [-math.pi / 4, math.pi / 4], "speed_range": None,
                         "longitudinal": True, "lateral": True, "dynamical": False,
                         "clip": True},
}
"""highway-env's action types and their defaults (``MDPVehicle.DEFAULT_TARGET_SPEEDS`` =
``np.linspace(20, 30, 3)``; ``ContinuousAction.ACCELERATION_RANGE``, ``STEERING_RANGE``)."""

META_ACTIONS: dict[tuple[bool, bool], tuple[str, ...]] = {
    (True, True): ("LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER"),
    (True, False): ("SLOWER", "IDLE", "FASTER"),
    (False, True): ("LANE_LEFT", "IDLE", "LANE_RIGHT"),
}
"""``DiscreteMetaAction``'s actions by (longitudinal, lateral), in index order."""

_CODES = {"LANE_LEFT": k.LANE_LEFT, "IDLE": k.IDLE, "LANE_RIGHT": k.LANE_RIGHT,
          "FASTER": k.FASTER, "SLOWER": k.SLOWER}

STEP_KEYS: tuple[str, ...] = ("share_fdr", "share_cfr", "share_bar", "mean_task_saturation",
                              "mean_speed", "min_ttc", "hard_braking", "hard_braking_frames",
                              "collisions", "episode_hard_braking", "episode_collisions",
                              "episode_min_ttc")
"""``info`` keys from the kernel's statistics, in the kernel's column order (``S_FDR`` on)."""
_COUNTS = ("hard_braking", "hard_braking_frames", "collisions", "episode_hard_braking",
           "episode_collisions")
REWARD_NAMES: tuple[str, ...] = ("collision_reward", "right_lane_reward", "high_speed_reward",
                                 "on_road_reward")
"""``info["rewards"]`` keys (``HighwayEnv._rewards``)."""


SPEC = EnvSpec(ENV_ID, "highway-env's highway-v0 with IDMTS traffic, compiled: the agent drives "
               "the ego as in highway-v0.", (
    Key("population", "ngsim_i80", "the traffic's drivers: a population name "
        "(configs/populations), a path, or a mapping of that layout", kind="any",
        values="name, path or mapping"),
    Key("driver_pool", 4096, "parameter sets drawn once from the population ...", kind="int",
        low=1),
    Key("driver_pool_seed", 0, "... with this seed; each vehicle draws its driver from them",
        kind="int", low=0),
    Key("distraction", None, "the traffic's schedule (additive demand): null, or a "
        "make_schedule config of type fixed (e.g. {type: fixed, intervals: [[20, 60]], demand: "
        "0.3}) or stochastic (e.g. {type: stochastic}); index i is the i-th traffic vehicle in "
        "spawn order", kind="any", values="null or {type: fixed | stochastic, ...}"),
    IMPAIRMENT_KEY,
    HARD_BRAKING_KEY,
    Key("lanes_count", 3, "lanes (highway-v0: 4, as idmts/highway-v1)", kind="int", low=1),
    Key("vehicles_count", 20, "traffic vehicles (highway-v0: 50, as idmts/highway-v1)",
        kind="int", low=0),
    Key("vehicles_density", 1.0, "traffic density: spacing at spawn 1 / density times "
        "highway-env's default", low=0.0, strict=True),
    Key("ego_spacing", 2.0, "the ego's spawn spacing ratio", low=0.0, strict=True),
    Key("initial_lane_id", None, "the ego's lane at spawn (0 leftmost); null random",
        kind="int", low=0, nullable=True),
    Key("duration", 40.0, "episode length", "s", low=0.0, strict=True),
    Key("simulation_frequency", 10, "simulation frames per s (highway-v0: 15, as "
        "idmts/highway-v1)", "Hz", kind="int", low=1),
    Key("policy_frequency", 1, "agent steps per s (at most simulation_frequency)", "Hz",
        kind="int", low=1),
    Key("collision_reward", -1.0, "reward weight of a collision", kind="float"),
    Key("right_lane_reward", 0.1, "reward weight of the (target) lane index / (lanes - 1)",
        kind="float"),
    Key("high_speed_reward", 0.4, "reward weight of the forward speed mapped from "
        "reward_speed_range to [0, 1]", kind="float"),
    Key("lane_change_reward", 0.0, "kept for highway-v0 configs: as in highway-v0 it is not "
        "part of the reward", kind="float"),
    Key("reward_speed_range", [20.0, 30.0], "forward speeds mapped to 0 and 1", "m/s",
        kind="any", values="[low, high], low < high"),
    Key("normalize_reward", True, "map the reward from [collision_reward, high_speed_reward + "
        "right_lane_reward] to [0, 1]", kind="bool"),
    Key("offroad_terminal", False, "terminate when the ego leaves the road", kind="bool"),
    Key("observation", {"type": "Kinematics"}, "highway-env's observation config: type "
        "Kinematics with its keys (vehicles_count, features, features_range, absolute, order "
        "sorted, normalize, clip, see_behind), or TimeToCollision (horizon, s; with "
        "DiscreteMetaAction)", kind="any", values="mapping"),
    Key("action", {"type": "DiscreteMetaAction"}, "highway-env's action config: "
        "DiscreteMetaAction (longitudinal, lateral, target_speeds) or ContinuousAction "
        "(acceleration_range, steering_range, speed_range, longitudinal, lateral, clip)",
        kind="any", values="mapping"),
    Key("screen_width", 600, "rendered picture width", "px", kind="int", low=100),
    Key("screen_height", 150, "rendered picture height", "px", kind="int", low=100),
    Key("scaling", 5.5, "rendered pixels per metre", "px/m", low=0.0, strict=True),
), yaml_name="highway_fast.yaml")
"""The config keys of ``idmts/highway-fast-v0``."""


def _sub(value: Any, defaults: Mapping[str, Any], where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"config[{where!r}] must be a mapping, got {value!r}")
    unknown = sorted(set(value) - set(defaults) - {"type"})
    if unknown:
        raise ValueError(f"config[{where!r}]: unknown key(s) {unknown}; expected "
                         f"{sorted(defaults)}")
    out = {key: val for key, val in defaults.items() if key != "type"}
    out.update({key: val for key, val in value.items() if key != "type"})
    return out


def _flag(cfg: Mapping[str, Any], key: str, where: str) -> bool:
    if not isinstance(cfg[key], bool):
        raise ValueError(f"config[{where!r}][{key!r}] must be a bool, got {cfg[key]!r}")
    return cfg[key]


def _pair(value: Any, where: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be [low, high], got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"{where} must be finite with low < high, got {value!r}")
    return lo, hi


class _Setup:
    """The checked config as the kernel's tables, and the spaces."""

    def __init__(self, config: Mapping[str, Any] | None, kwargs: Mapping[str, Any],
                 owner: str) -> None:
        cfg = SPEC.merge(owner, config, kwargs)
        v = SPEC.check(cfg)
        self.config = cfg
        lanes = v["lanes_count"]
        if v["initial_lane_id"] is not None and v["initial_lane_id"] >= lanes:
            raise ValueError(f"config['initial_lane_id'] must be a lane in [0, {lanes - 1}] "
                             f"or null, got {v['initial_lane_id']}")
        if v["policy_frequency"] > v["simulation_frequency"]:
            raise ValueError("config['policy_frequency'] must be at most "
                             f"simulation_frequency ({v['simulation_frequency']}), got "
                             f"{v['policy_frequency']}")
        speed_lo, speed_hi = _pair(cfg["reward_speed_range"], "config['reward_speed_range']")
        hard = hard_braking_threshold(cfg)
        pop = resolve_population(cfg["population"], "config['population']")
        self.population = pop
        pool = pop.sample(v["driver_pool"], np.random.default_rng(v["driver_pool_seed"]))
        self.pool = np.ascontiguousarray(np.stack(
            [np.broadcast_to(np.asarray(getattr(pool, f), float), (v["driver_pool"],))
             for f in FIELDS], axis=1))
        self.pool_model = np.array([kernel_model_id(pop.model, [g]) for g in self.pool[:, 6]],
                                   np.int64)
        self.schedule = self._schedule(cfg)
        self.impairment = impairment_from_config(cfg["impairment"], "config['impairment']")
        if self.impairment is None:
            self.impairment = getattr(pop, "impairment", None)
        self._action(cfg["action"])
        self._observation(cfg["observation"], lanes, v["policy_frequency"])
        ci = np.zeros(k.NCI, np.int64)
        cf = np.zeros(k.NCF)
        ci[k.K_N] = v["vehicles_count"] + 1
        ci[k.K_LANES] = lanes
        ci[k.K_FRAMES] = v["simulation_frequency"] // v["policy_frequency"]
        ci[k.K_ACTION] = self.action_kind
        ci[k.K_NTS] = len(self.target_speeds)
        ci[k.K_LONG] = self.longitudinal
        ci[k.K_LAT] = self.lateral
        ci[k.K_CLIP_ACT] = self.clip_action
        ci[k.K_OBS_VC] = self.obs_count
        ci[k.K_OBS_NF] = len(self.features)
        ci[k.K_OBS_NORM] = self.obs_cfg["normalize"]
        ci[k.K_OBS_ABS] = self.obs_cfg["absolute"]
        ci[k.K_OBS_BEHIND] = self.obs_cfg["see_behind"]
        ci[k.K_OBS_CLIP] = self.obs_cfg["clip"]
        ci[k.K_OBS_TYPE] = self.obs_type
        ci[k.K_OBS_H] = self.obs_cells
        ci[k.K_OFFROAD] = v["offroad_terminal"]
        ci[k.K_NORM_REW] = v["normalize_reward"]
        ci[k.K_INIT_LANE] = -1 if v["initial_lane_id"] is None else v["initial_lane_id"]
        ci[k.K_POOL] = v["driver_pool"]
        cf[k.C_DT] = 1.0 / v["simulation_frequency"]
        cf[k.C_DURATION] = v["duration"]
        cf[k.C_POLICY_DT] = 1.0 / v["policy_frequency"]
        cf[k.C_SPACING] = 1.0 / v["vehicles_density"]
        cf[k.C_EGO_SPACING] = v["ego_spacing"]
        cf[k.C_COLL_R] = v["collision_reward"]
        cf[k.C_RIGHT_R] = v["right_lane_reward"]
        cf[k.C_SPEED_R] = v["high_speed_reward"]
        cf[k.C_RANGE_LO], cf[k.C_RANGE_HI] = speed_lo, speed_hi
        cf[k.C_HARD] = hard
        cf[k.C_ACC_LO], cf[k.C_ACC_HI] = self.acc_range
        cf[k.C_STEER_LO], cf[k.C_STEER_HI] = self.steer_range
        cf[k.C_EGO_VMIN], cf[k.C_EGO_VMAX] = self.ego_speeds
        if v["normalize_reward"] and not (v["high_speed_reward"] + v["right_lane_reward"]
                                          != v["collision_reward"]):
            raise ValueError("normalize_reward needs high_speed_reward + right_lane_reward != "
                             "collision_reward")
        self.values = v
        cf, ci = self._encode_schedule(cf, ci)
        cf, ci = self._encode_impairment(cf, ci)
        self.cf, self.ci = cf, ci
        self.tables = (cf, ci, self.target_speeds, self.feature_codes, self.fr_lo, self.fr_hi,
                       self.fr_has, self.action_codes)

    @staticmethod
    def _schedule(cfg: Mapping[str, Any]) -> NoDistraction | FixedIntervals | StochasticEpisodes:
        sched = schedule_from_config(cfg)
        if type(sched) is NoDistraction:
            return sched
        if type(sched) not in (FixedIntervals, StochasticEpisodes) or sched.mode != "additive":
            raise ValueError(f"config['distraction']: only null or an additive schedule of type "
                             f"'fixed' or 'stochastic' is supported, got type {sched.kind!r}, "
                             f"mode {sched.mode!r}")
        return sched

    def _encode_schedule(self, cf: np.ndarray, ci: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sched = self.schedule
        self.n_tasks = 1
        if isinstance(sched, NoDistraction):
            return cf, ci
        drivers = sched.drivers
        idx = np.zeros(0, np.int64)
        if isinstance(drivers, str):
            ci[k.K_DSEL] = k.D_ALL
        elif isinstance(drivers, (float, np.floating)):
            ci[k.K_DSEL] = k.D_FRACTION
            cf[k.C_DFRAC] = float(drivers)
        else:
            ci[k.K_DSEL] = k.D_LIST
            idx = np.asarray(list(drivers), np.int64)
        ci[k.K_NDRV] = len(idx)
        if isinstance(sched, FixedIntervals):
            ci[k.K_SCHED] = k.SCHED_FIXED
            ci[k.K_NIV] = len(sched.intervals)
            cf[k.C_DLEVEL] = sched.level
            tail = np.asarray(sched.intervals, float).reshape(-1)
        else:
            ci[k.K_SCHED] = k.SCHED_STOCHASTIC
            ci[k.K_NIV] = len(sched.tasks)
            self.n_tasks = len(sched.tasks)
            cf[k.C_DLEVEL] = sched.demand_scale
            tail = np.array([[t.exposure, t.time_share, *t.lognormal, t.mean_off, t.demand]
                             for t in sched.tasks], float).reshape(-1)
        return np.concatenate([cf, tail]), np.concatenate([ci, idx])

    def _encode_impairment(self, cf: np.ndarray, ci: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
        """One ``NIP`` block per task column of the schedule (``FixedIntervals``: its task;
        ``StochasticEpisodes``: its tasks) after the schedule's numbers; ``CI[K_IMP]`` their
        offset (0: no impairment, and no perception kept)."""
        imps = self.impairment
        if imps is None:
            return cf, ci
        names = self.schedule.task_names if not isinstance(self.schedule, NoDistraction) \
            else ()
        blocks = np.zeros((max(len(names), 1), k.NIP))
        for q, name in enumerate(names):
            imp = imps.of(name)
            if imp is None or not imp.impairs:
                continue
            blocks[q, k.I_DELAY] = imp.reaction_delay
            if imp.glances is not None:
                g = imp.glances
                blocks[q, k.I_GLANCE] = 1.0
                blocks[q, k.I_OFF_MU:k.I_OFF_SIG + 1] = lognormal_params(g.off_mean, g.off_sd)
                blocks[q, k.I_ON_MU:k.I_ON_SIG + 1] = lognormal_params(g.on_mean, g.on_sd)
            if imp.noise is not None:
                blocks[q, k.I_NOISE] = 1.0
                blocks[q, k.I_GAP_CV] = imp.noise.gap_cv
                blocks[q, k.I_RATE_SD] = imp.noise.rate_sd
                blocks[q, k.I_CORR] = imp.noise.correlation_time
        ci[k.K_IMP] = len(cf)
        return np.concatenate([cf, blocks.reshape(-1)]), ci

    def _observation(self, value: Any, lanes: int, policy_frequency: int) -> None:
        kind = value.get("type") if isinstance(value, Mapping) else None
        if kind == "TimeToCollision":
            self._ttc_observation(value, policy_frequency)
            return
        if kind != "Kinematics":
            raise ValueError("config['observation'] must be {type: Kinematics, ...} or "
                             "{type: TimeToCollision, ...} (the supported observation types), "
                             f"got {value!r}")
        self.obs_type, self.obs_cells = k.KINEMATICS, 0
        o = _sub(value, OBS_DEFAULTS, "observation")
        for key in ("absolute", "normalize", "clip", "see_behind", "observe_intentions",
                    "include_obstacles"):
            _flag(o, key, "observation")
        vc = o["vehicles_count"]
        if isinstance(vc, bool) or not isinstance(vc, (int, np.integer)) or vc < 1:
            raise ValueError(f"config['observation']['vehicles_count'] must be an integer >= 1, "
                             f"got {vc!r}")
        if o["order"] != "sorted":
            raise ValueError("config['observation']['order'] must be 'sorted' (shuffled is not "
                             f"supported), got {o['order']!r}")
        feats = list(o["features"])
        bad = [f for f in feats if f not in k.FEATURES]
        if bad or not feats:
            raise ValueError(f"config['observation']['features']: unknown {bad}; expected "
                             f"some of {list(k.FEATURES)}")
        ranges = o["features_range"] or {
            "x": [-5.0 * k.MAX_SPEED, 5.0 * k.MAX_SPEED],
            "y": [-k.LANE_WIDTH * lanes, k.LANE_WIDTH * lanes],
            "vx": [-2 * k.MAX_SPEED, 2 * k.MAX_SPEED], "vy": [-2 * k.MAX_SPEED, 2 * k.MAX_SPEED]}
        if not isinstance(ranges, Mapping):
            raise ValueError("config['observation']['features_range'] must be a mapping "
                             f"feature -> [min, max], got {ranges!r}")
        n = len(feats)
        self.fr_lo, self.fr_hi = np.zeros(n), np.ones(n)
        self.fr_has = np.zeros(n, np.int64)
        for i, f in enumerate(feats):
            if f in ranges:
                self.fr_lo[i], self.fr_hi[i] = _pair(
                    ranges[f], f"config['observation']['features_range'][{f!r}]")
                self.fr_has[i] = 1
        self.obs_cfg = o
        self.features = tuple(feats)
        self.feature_codes = np.array([k.FEATURES.index(f) for f in feats], np.int64)
        self.obs_count = int(vc)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.obs_count, n), np.float32)

    def _ttc_observation(self, value: Mapping[str, Any], policy_frequency: int) -> None:
        o = _sub(value, TTC_OBS_DEFAULTS, "observation")
        if self.action_kind != k.DISCRETE:
            raise ValueError("config['observation'] TimeToCollision needs the ego's target "
                             "speeds: use it with action {type: DiscreteMetaAction}")
        horizon = o["horizon"]
        if isinstance(horizon, bool) or not isinstance(horizon, (int, float, np.integer)) or \
                not (0 < horizon < math.inf):
            raise ValueError(f"config['observation']['horizon'] must be a time > 0 (s), got "
                             f"{horizon!r}")
        cells = int(horizon * policy_frequency)     # TimeToCollisionObservation's time axis
        if cells < 1:
            raise ValueError(f"config['observation']['horizon'] {horizon!r} s holds no agent "
                             f"step at policy_frequency {policy_frequency}")
        self.obs_cfg = {**o, "normalize": False, "absolute": False, "see_behind": False,
                        "clip": False}
        self.obs_type, self.obs_cells = k.TIME_TO_COLLISION, cells
        self.features = ()
        self.feature_codes = np.zeros(1, np.int64)
        self.fr_lo, self.fr_hi, self.fr_has = np.zeros(1), np.ones(1), np.zeros(1, np.int64)
        self.obs_count = 0
        self.observation_space = spaces.Box(0.0, 1.0, (3, 3, cells), np.float32)

    def _action(self, value: Any) -> None:
        kind = value.get("type") if isinstance(value, Mapping) else None
        if kind not in ACTION_DEFAULTS:
            raise ValueError(f"config['action'] must be {{type: DiscreteMetaAction}} or "
                             f"{{type: ContinuousAction}} with their keys, got {value!r}")
        a = _sub(value, ACTION_DEFAULTS[kind], "action")
        self.action_cfg = {"type": kind, **a}
        self.longitudinal = _flag(a, "longitudinal", "action")
        self.lateral = _flag(a, "lateral", "action")
        self.acc_range, self.steer_range = (-5.0, 5.0), (-math.pi / 4, math.pi / 4)
        self.ego_speeds = (k.MIN_SPEED, k.MAX_SPEED)
        self.clip_action = True
        self.target_speeds = np.array([20.0, 25.0, 30.0])
        if kind == "DiscreteMetaAction":
            self.action_kind = k.DISCRETE
            if not (self.longitudinal or self.lateral):
                raise ValueError("config['action']: at least longitudinal or lateral actions "
                                 "must be included")
            ts = np.asarray(a["target_speeds"], float).reshape(-1)
            if ts.size < 2 or not np.all(np.isfinite(ts)) or ts[-1] == ts[0]:
                raise ValueError("config['action']['target_speeds'] must hold at least two "
                                 f"finite speeds, first != last, got {a['target_speeds']!r}")
            self.target_speeds = ts
            self.actions = META_ACTIONS[(self.longitudinal, self.lateral)]
            self.action_codes = np.array([_CODES[n] for n in self.actions], np.int64)
            self.action_space: spaces.Space = spaces.Discrete(len(self.actions))
            return
        self.action_kind = k.CONTINUOUS
        if a["dynamical"] is not False:
            raise ValueError("config['action']['dynamical'] must be false (BicycleVehicle is "
                             "not supported)")
        if not (self.longitudinal or self.lateral):
            raise ValueError("config['action']: either longitudinal and/or lateral control "
                             "must be enabled")
        self.clip_action = _flag(a, "clip", "action")
        self.acc_range = _pair(a["acceleration_range"], "config['action']['acceleration_range']")
        self.steer_range = _pair(a["steering_range"], "config['action']['steering_range']")
        if a["speed_range"] is not None:
            self.ego_speeds = _pair(a["speed_range"], "config['action']['speed_range']")
        self.actions = ()
        self.action_codes = np.zeros(1, np.int64)
        size = 2 if self.longitudinal and self.lateral else 1
        self.action_space = spaces.Box(-1.0, 1.0, (size,), np.float32)


class _Batch:
    """State arrays of ``n`` environments and the compiled calls on them."""

    def __init__(self, setup: _Setup, n: int) -> None:
        self.setup = setup
        self.n = n
        nv = int(setup.ci[k.K_N])
        self.VF = np.zeros((n, k.NVF, nv))
        self.VI = np.zeros((n, k.NVI, nv), np.int64)
        self.EF = np.zeros((n, k.NEF))
        self.EI = np.zeros((n, k.NEI), np.int64)
        self.R = np.zeros(n, np.uint64)
        self.DS = np.zeros((n, nv, setup.n_tasks, 4))
        shape = setup.observation_space.shape
        self.obs_flat = np.zeros((n, int(np.prod(shape))), np.float32)   # the kernel's
        self.obs = self.obs_flat.reshape(n, *shape)                       # a view of it
        self.rew = np.zeros(n)
        self.term = np.zeros(n, np.bool_)
        self.trunc = np.zeros(n, np.bool_)
        self.actions = np.zeros((n, 2))
        lanes = int(setup.ci[k.K_LANES])
        self.scratch = (np.zeros((lanes, nv), np.int64), np.zeros(lanes, np.int64),
                        np.zeros(nv * (nv + 1) // 2 + 1, np.int64))
        self.EF[:, k.S_MTTC] = math.inf
        self.EF[:, k.P_MTTC] = math.inf
        # the traffic's perception, driver e * vehicles + j (the kernel's PP); one row when
        # nobody is impaired
        m = n * nv if setup.ci[k.K_IMP] else 1
        depth = history_length(1.0 / setup.values["simulation_frequency"]) if m > 1 else 1
        self.PP = (np.zeros((m, depth, 3)), np.zeros((m, MEM_WIDTH + 2)), np.zeros((m, 4)),
                   np.zeros(m), np.zeros((m, 2)), np.zeros(n, np.uint64))

    def seed(self, e: int, seed: int) -> None:
        """Seed environment e's generators: the traffic's and the perception's."""
        self.R[e], self.PP[5][e] = seed_states(seed, 2)

    def reset(self, mask: np.ndarray) -> None:
        s = self.setup
        cf, ci, tsp, ofeat, frlo, frhi, frhas, _ = s.tables
        k.reset_batch(mask, self.VF, self.VI, self.EF, self.EI, self.R, self.DS, self.obs_flat,
                      cf, ci, tsp, ofeat, frlo, frhi, frhas, s.pool, s.pool_model,
                      *self.scratch, self.PP)

    def step(self, autoreset: bool) -> None:
        s = self.setup
        k.step_batch(self.actions, autoreset, self.VF, self.VI, self.EF, self.EI, self.R,
                     self.DS, self.obs_flat, self.rew, self.term, self.trunc, *s.tables, s.pool,
                     s.pool_model, *self.scratch, self.PP)

    def set_action(self, e: int, action: Any) -> None:
        self.actions[e, :] = 0.0
        self.actions[e, :np.size(action)] = np.asarray(action, float).reshape(-1)

    def info(self, e: int) -> dict[str, Any]:
        """The ``info`` dict of environment e (``HighwayFastEnv.step``)."""
        ef = self.EF[e]
        out: dict[str, Any] = {key: float(ef[k.S_FDR + c]) for c, key in enumerate(STEP_KEYS)}
        for key in _COUNTS:
            out[key] = int(out[key])
        out["crashed"] = bool(self.VI[e, k.CRASHED, 0])
        out["speed"] = float(self.VF[e, k.SP, 0])
        out["rewards"] = {key: float(ef[k.W_COLL + c]) for c, key in enumerate(REWARD_NAMES)}
        out["time"] = float(ef[k.E_TIME])
        out["distracted"] = int(ef[k.S_DIST])
        out["impaired"] = int(ef[k.S_IMP])
        out["glancing"] = int(ef[k.S_GLN])
        return out


def check_action(setup: _Setup, action: Any) -> np.ndarray:
    """An action as the kernel's row, checked against the action space.

    Parameters
    ----------
    setup : _Setup
        The env's setup.
    action : Any
        An element of the single action space.

    Returns
    -------
    numpy.ndarray
        Float64, shape (1,) or (2,).

    Raises
    ------
    ValueError
        For an action outside a discrete space, or a non-finite or mis-shaped continuous one.
    """
    a = np.asarray(action)
    if setup.action_kind == k.DISCRETE:
        n = setup.action_space.n
        ok = a.size == 1 and (np.issubdtype(a.dtype, np.integer) or (
            np.issubdtype(a.dtype, np.floating) and float(a.reshape(-1)[0]).is_integer()))
        val = int(a.reshape(-1)[0]) if ok else -1
        if not 0 <= val < n:
            raise ValueError(f"action must be an integer in [0, {n}), got {action!r}")
        return np.array([float(val)])
    size = setup.action_space.shape[0]
    a = a.astype(float).reshape(-1)
    if a.size != size:
        raise ValueError(f"action must have shape ({size},), got {np.shape(action)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Invalid action {action!r}: continuous actions must only contain "
                         "finite values (got NaN or infinity).")
    return a


def render_scene(VF: np.ndarray, VI: np.ndarray, lanes: int, width: int, height: int,
                 scaling: float) -> np.ndarray:
    """Top view of one environment's road centred on the ego, as highway-env frames it.

    Parameters
    ----------
    VF, VI : numpy.ndarray
        The environment's vehicle rows (``VF[e]``, ``VI[e]`` of the kernel's layout).
    lanes : int
        Lanes.
    width, height : int
        Picture size (px).
    scaling : float
        Pixels per metre.

    Returns
    -------
    numpy.ndarray
        RGB, shape (height, width, 3), uint8: grey road, white lane lines, yellow traffic,
        green ego, red crashed vehicles.
    """
    img = np.full((height, width, 3), (100, 100, 100), np.uint8)
    cx = VF[k.X, 0] - 0.3 * width / scaling      # highway-env's centering_position [0.3, 0.5]
    cy = VF[k.Y, 0] - 0.5 * height / scaling

    def px(x: float, y: float) -> tuple[int, int]:
        return int(round((x - cx) * scaling)), int(round((y - cy) * scaling))

    half = k.LANE_WIDTH / 2.0
    for ln in range(lanes + 1):
        _, r = px(0.0, ln * k.LANE_WIDTH - half)
        if 0 <= r < height:
            if ln in (0, lanes):
                img[r, :] = (255, 255, 255)
            else:
                cols = (np.arange(width) + int(round(-cx * scaling))) % 30 < 15
                img[r, cols] = (255, 255, 255)
    _, top = px(0.0, -half)
    _, bottom = px(0.0, lanes * k.LANE_WIDTH - half)
    img[:max(top, 0)] = (50, 150, 50)
    img[min(max(bottom + 1, 0), height):] = (50, 150, 50)
    for j in range(VF.shape[1] - 1, -1, -1):
        x0, y0 = px(VF[k.X, j] - k.LENGTH / 2, VF[k.Y, j] - k.WIDTH / 2)
        x1, y1 = px(VF[k.X, j] + k.LENGTH / 2, VF[k.Y, j] + k.WIDTH / 2)
        x0, x1 = max(x0, 0), min(x1, width)
        y0, y1 = max(y0, 0), min(y1, height)
        if x0 >= x1 or y0 >= y1:
            continue
        colour = (200, 0, 0) if VI[k.CRASHED, j] else (50, 200, 0) if j == 0 \
            else (200, 200, 0)
        img[y0:y1, x0:x1] = (60, 60, 60)
        img[y0 + 1:y1 - 1, x0 + 1:x1 - 1] = colour
    return img


def keep_lane_action(setup: _Setup) -> Any:
    """IDLE for ``DiscreteMetaAction``, a zero action for ``ContinuousAction``."""
    if setup.action_kind == k.DISCRETE:
        return setup.actions.index("IDLE")
    return np.zeros(setup.action_space.shape, np.float32)


class HighwayFastEnv(gym.Env):
    """Multi-lane straight highway amid IDMTS drivers, every frame of a step in one compiled call.

    ## Description

    The scene of highway-env's ``highway-v0`` with the traffic of ``idmts/highway-v1``,
    compiled with numba (``idmts_env.envs.highway_fast_kernel``). A straight road of
    ``lanes_count`` lanes (4 m wide, 10 km long, speed limit 30 m/s); vehicle 0 is the ego,
    driven by the agent; ``vehicles_count`` traffic vehicles are IDMTS drivers (IDM+ for an
    ``idm+`` population), each with its own parameters. Per simulation frame, as highway-env:
    the ego applies the action (first frame of a step), every vehicle acts in spawn order, then
    all move and collisions are checked.

    - Kinematics: highway-env's ``Vehicle.step`` (kinematic bicycle, length 5 m, speed
      clipped to [-40, 40] m/s, a crashed vehicle brakes to a stop); collisions as
      ``RoadObject.handle_collisions`` (rectangles, including the predicted impact).
    - Steering: ``ControlledVehicle.steering_control`` (KP_LATERAL 1/0.6, KP_HEADING 1/0.2,
      steering within +-pi/3) for the traffic and the ``DiscreteMetaAction`` ego.
    - Lane changes: ``IDMVehicle``'s MOBIL (politeness 0, minimum gain 0.2 m/s2, largest braking
      imposed 2 m/s2, a decision every 1 s by each driver's timer, a change aborted when another
      vehicle changes into the same lane close ahead).
    - Acceleration: the package's law (``idmts_env.models.law``) on the bumper-to-bumper gap,
      as ``idmts_env.vehicles.DriverVehicle``: v0 capped by the speed limit, the tighter of the
      current and target lane's leaders during a change, commands within [-9, 6] m/s2, never
      below zero speed. When a driver predicts the ego, it uses its own parameters with the
      ego's target speed.

    Distraction: ``distraction`` takes a fixed (``FixedIntervals``) or stochastic
    (``StochasticEpisodes``: each driver's on/off renewal process per task, stationary at the
    start) schedule in additive mode, as ``idmts/highway-v1`` does: its demand enters the
    drivers' law at every frame (the frame's start time). Impairment: ``impairment`` (as
    ``idmts/highway-v1``'s: null, "default" per task kind, or a mapping) makes the law on a
    driver's own lane act on what it perceives while its tasks impair it (delayed stimulus,
    glances away, estimation errors: ``idmts_env.sim.perception.perceive``, from the driver's
    second frame, as ``DriverVehicle``), lane changes and the target lane's leader on the truth;
    glance durations and error draws come from a second generator of the env, so the traffic
    and its tasks are the same with and without impairment on a seed. Not modelled (first
    version): agent-controlled and switching schedules, the road's end at 10 km (episodes end
    long before); observation types other than Kinematics and TimeToCollision, and the
    ``shuffled`` order; ``BicycleVehicle`` (``dynamical``) actions. Random draws (spawn
    lanes, speeds, positions, drivers, the schedule's drivers and episodes) follow
    highway-env's and the package's distributions from the env's own generator, so a seed
    gives another scene than in highway-env.

    ## Action Space

    highway-env's ``action`` config. ``DiscreteMetaAction`` (default): ``Discrete(5)``,
    LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER (``MDPVehicle``: target speeds 20, 25, 30
    m/s, a speed controller with KP_A 1/0.6); ``ContinuousAction``: ``Box(-1, 1, (2,))``
    acceleration in [-5, 5] m/s2 and steering in [-pi/4, pi/4] rad.

    ## Observation Space

    highway-env's ``Kinematics``: ``Box(-inf, inf, (5, 5), float32)`` by default, the ego's
    row then the nearest vehicles ahead (within 200 m, sorted by longitudinal distance;
    ``see_behind`` adds those behind), features presence, x, y, vx, vy relative to the ego
    and normalised to [-1, 1] (x by 200 m, y by 4 m times the lanes, speeds by 80 m/s).
    highway-env's ``TimeToCollision`` (``{type: TimeToCollision, horizon: 10}``, with
    ``DiscreteMetaAction``): ``Box(0, 1, (3, 3, horizon x policy_frequency), float32)``, the
    predicted collisions (1 at the vehicle, 0.5 at a length before or after it) per agent step
    ahead, for the ego's speed index and its neighbours and for its lane and its neighbours
    (1 beyond the road), as ``compute_ttc_grid`` on the straight road; tested equal to
    highway-env's on its scenes.

    ## Rewards

    highway-v0's: ``collision_reward`` times crashed + ``right_lane_reward`` times the target
    lane / (lanes - 1) + ``high_speed_reward`` times the forward speed mapped from
    ``reward_speed_range`` to [0, 1]; with ``normalize_reward`` mapped from [collision_reward,
    high_speed_reward + right_lane_reward] to [0, 1]; times 0 off the road.
    ``info["rewards"]`` holds the terms.

    ## Starting State

    highway-v0's placement: the ego at 25 m/s on ``initial_lane_id`` (random if null), then
    each traffic vehicle on a random lane at a speed uniform in [21, 24] m/s, ahead of the
    foremost vehicle by (12 m + speed x 1 s) exp(-5 lanes / 40) / ``vehicles_density`` times
    U(0.9, 1.1) (``Vehicle.create_random``); each with a driver drawn from the pool.

    ## Episode End

    Terminated when the ego crashes (or leaves the road, with ``offroad_terminal``); truncated
    after ``duration`` s.

    ## Arguments

    ``gym.make("idmts/highway-fast-v0", config={...})`` merged over ``default_config()``;
    unknown keys are rejected by name. ``info`` holds ``idmts_env.traffic.INFO_KEYS`` (over
    the step's frames and all vehicles; ``min_ttc`` includes the ego's TTC to its leader),
    ``mean_task_saturation``, ``hard_braking_frames``, ``episode_min_ttc`` (as
    ``idmts/highway-v1``), ``distracted`` (traffic drivers with demand at the step's last
    frame), highway-env's ``speed`` (m/s), ``crashed``, ``action`` and ``rewards``, and
    ``time`` (s). Keys (default, unit; allowed):

    <!-- keys idmts/highway-fast-v0 -->
    - `population` (ngsim_i80; name, path or mapping): the traffic's drivers: a population name
      (configs/populations), a path, or a mapping of that layout
    - `driver_pool` (4096; integer >= 1): parameter sets drawn once from the population ...
    - `driver_pool_seed` (0; integer >= 0): ... with this seed; each vehicle draws its driver
      from them
    - `distraction` (null; null or {type: fixed | stochastic, ...}): the traffic's schedule
      (additive demand): null, or a make_schedule config of type fixed (e.g. {type: fixed,
      intervals: [[20, 60]], demand: 0.3}) or stochastic (e.g. {type: stochastic}); index i is
      the i-th traffic vehicle in spawn order
    - `impairment` (null; null, "default" or mapping): how the schedule's task kinds impair
      perception (impairment_from_config): null off, "default" per task kind, or a mapping
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `lanes_count` (3; integer >= 1): lanes (highway-v0: 4, as idmts/highway-v1)
    - `vehicles_count` (20; integer >= 0): traffic vehicles (highway-v0: 50, as
      idmts/highway-v1)
    - `vehicles_density` (1.0; > 0): traffic density: spacing at spawn 1 / density times
      highway-env's default
    - `ego_spacing` (2.0; > 0): the ego's spawn spacing ratio
    - `initial_lane_id` (null; integer >= 0 or null): the ego's lane at spawn (0 leftmost); null
      random
    - `duration` (40.0 s; > 0): episode length
    - `simulation_frequency` (10 Hz; integer >= 1): simulation frames per s (highway-v0: 15, as
      idmts/highway-v1)
    - `policy_frequency` (1 Hz; integer >= 1): agent steps per s (at most simulation_frequency)
    - `collision_reward` (-1.0; any finite): reward weight of a collision
    - `right_lane_reward` (0.1; any finite): reward weight of the (target) lane index / (lanes -
      1)
    - `high_speed_reward` (0.4; any finite): reward weight of the forward speed mapped from
      reward_speed_range to [0, 1]
    - `lane_change_reward` (0.0; any finite): kept for highway-v0 configs: as in highway-v0 it
      is not part of the reward
    - `reward_speed_range` ([20.0, 30.0] m/s; [low, high], low < high): forward speeds mapped to
      0 and 1
    - `normalize_reward` (true; true | false): map the reward from [collision_reward,
      high_speed_reward + right_lane_reward] to [0, 1]
    - `offroad_terminal` (false; true | false): terminate when the ego leaves the road
    - `observation` ({type: Kinematics}; mapping): highway-env's observation config: type
      Kinematics with its keys (vehicles_count, features, features_range, absolute, order
      sorted, normalize, clip, see_behind), or TimeToCollision (horizon, s; with
      DiscreteMetaAction)
    - `action` ({type: DiscreteMetaAction}; mapping): highway-env's action config:
      DiscreteMetaAction (longitudinal, lateral, target_speeds) or ContinuousAction
      (acceleration_range, steering_range, speed_range, longitudinal, lateral, clip)
    - `screen_width` (600 px; integer >= 100): rendered picture width
    - `screen_height` (150 px; integer >= 100): rendered picture height
    - `scaling` (5.5 px/m; > 0): rendered pixels per metre
    <!-- /keys -->

    ## Version History

    - v0: first version.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/highway-fast-v0", config={"duration": 2, "vehicles_count": 5})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space
    ((5, 5), Discrete(5))
    >>> obs, reward, terminated, truncated, info = env.step(1)
    >>> sorted(info["rewards"])
    ['collision_reward', 'high_speed_reward', 'on_road_reward', 'right_lane_reward']
    >>> env.close()
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 2}
    config_spec: ClassVar[EnvSpec] = SPEC

    def __init__(self, config: Mapping[str, Any] | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.setup = _Setup(config, kwargs, type(self).__name__)
        self.config = self.setup.config
        self.metadata = {**self.metadata, "render_fps": 2 * self.setup.values["policy_frequency"]}
        self.observation_space = self.setup.observation_space
        self.action_space = self.setup.action_space
        self._b = _Batch(self.setup, 1)
        self._seeded = False

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration.

        Returns
        -------
        dict
            A fresh dict.
        """
        return SPEC.defaults()

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: keep lane at the current target speed (IDLE).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"keep lane (IDLE)": Baseline(lambda env: ConstantPolicy(
            keep_lane_action(env.unwrapped.setup)))}

    @property
    def batch(self) -> _Batch:
        """The state arrays (one environment)."""
        return self._b

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Place the ego and the traffic.

        Parameters
        ----------
        seed : int or None
            Seed of the episode's generator; None continues the current stream (a fresh
            environment draws one from ``np_random``).
        options : dict or None
            Unused.

        Returns
        -------
        observation : numpy.ndarray
            Float32, ``observation_space``.
        info : dict
            As after ``step`` (zero counts, ``action`` None).
        """
        super().reset(seed=seed)
        if seed is not None:
            self._b.seed(0, seed)
        elif not self._seeded:
            self._b.seed(0, int(self.np_random.integers(0, 2**63 - 1)))
        self._seeded = True
        self._b.reset(np.ones(1, np.bool_))
        info = self._b.info(0)
        info["action"] = None
        return self._b.obs[0].copy(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply the action and simulate ``simulation_frequency // policy_frequency`` frames.

        Parameters
        ----------
        action : int or numpy.ndarray
            An element of ``action_space``.

        Returns
        -------
        observation : numpy.ndarray
            Float32, ``observation_space``.
        reward : float
            highway-v0's reward.
        terminated : bool
            The ego crashed (or left the road with ``offroad_terminal``).
        truncated : bool
            ``duration`` is over.
        info : dict
            The keys of the class docstring.

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For an action outside the action space.
        """
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        b = self._b
        b.set_action(0, check_action(self.setup, action))
        b.step(False)
        info = b.info(0)
        info["action"] = action
        return b.obs[0].copy(), float(b.rew[0]), bool(b.term[0]), bool(b.trunc[0]), info

    def render(self) -> np.ndarray | None:
        """A top view centred on the ego (``screen_width`` x ``screen_height`` pixels).

        Returns
        -------
        numpy.ndarray or None
            RGB uint8 (``render_scene``); None unless ``render_mode`` is ``"rgb_array"``.
        """
        if self.render_mode != "rgb_array":
            return None
        v = self.setup.values
        return render_scene(self._b.VF[0], self._b.VI[0], v["lanes_count"], v["screen_width"],
                            v["screen_height"], v["scaling"])


class HighwayFastVectorEnv(NativeVectorEnv):
    """``num_envs`` copies of ``idmts/highway-fast-v0`` advanced in one compiled call per step.

    Autoreset in either of Gymnasium's modes, as ``idmts_env.envs.vector.NativeVectorEnv``
    describes. Environment i reset with seed s + i (``reset(seed=s)``) follows exactly the
    single environment reset with seed s + i, episode after episode, in either mode.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    config : Mapping or None
        Configuration (as ``HighwayFastEnv``).
    autoreset_mode : AutoresetMode or str, default "next_step"
        ``"next_step"`` or ``"same_step"`` (above).
    **kwargs : Any
        More configuration keys; ``max_episode_steps`` and ``render_mode`` (None) are
        accepted for ``gym.make_vec``.
    """


    def __init__(self, num_envs: int = 1, config: Mapping[str, Any] | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs: Any) -> None:
        kwargs = self._init_vector(num_envs, autoreset_mode, kwargs)
        self.setup = _Setup(config, kwargs, HighwayFastEnv.__name__)
        self.config = self.setup.config
        self.single_observation_space = self.setup.observation_space
        self.single_action_space = self.setup.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._b = _Batch(self.setup, self.num_envs)
        b = self._b
        self._obs, self._rew, self._term, self._trunc = b.obs, b.rew, b.term, b.trunc

    def step(self, actions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        """One agent step of every environment (autoreset as the class docstring).

        Parameters
        ----------
        actions : ArrayLike
            Shape (num_envs,) of meta-action indices, or (num_envs, action size) continuous.

        Returns
        -------
        observations : numpy.ndarray
            Float32.
        rewards : numpy.ndarray
            Float64, shape (num_envs,).
        terminations, truncations : numpy.ndarray
            Bool, shape (num_envs,).
        infos : dict
            Arrays of ``STEP_KEYS``, ``crashed``, ``speed``, ``time``, ``rewards`` (a dict of
            arrays) and ``_reset``, each with its ``_key`` mask.

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For actions of the wrong shape or outside the action space.
        """
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        b = self._b
        if self.setup.action_kind == k.DISCRETE:
            if a.shape != (self.num_envs,):
                raise ValueError(f"actions must have shape ({self.num_envs},), got {a.shape}")
            if not np.issubdtype(a.dtype, np.integer) and not np.all(np.mod(a, 1) == 0):
                raise ValueError("actions must be integers")
            if np.any((a < 0) | (a >= self.single_action_space.n)):
                raise ValueError(f"actions must be in [0, {self.single_action_space.n})")
            b.actions[:, 0] = a
        else:
            size = self.single_action_space.shape[0]
            if a.shape != (self.num_envs, size):
                raise ValueError(f"actions must have shape ({self.num_envs}, {size}), got "
                                 f"{a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError("continuous actions must only contain finite values")
            b.actions[:, :size] = a
        return self._autoreset_step()

    @property
    def _reset_mask(self) -> np.ndarray:
        return self._b.EI[:, k.I_RESET] != 0

    def _seed_env(self, i: int, seed: int | None) -> None:
        self._b.seed(i, seed if seed is not None
                     else int(np.random.SeedSequence().generate_state(1, np.uint64)[0] >> 1))

    def _reset_all(self) -> None:
        self._b.reset(self._all)
        self._b.EI[:, k.I_DONE] = 0

    def _reset_envs(self, mask: np.ndarray) -> None:
        self._b.reset(mask)

    def _step_envs(self, autoreset: bool) -> None:
        self._b.step(autoreset)

    def _infos(self, reset: np.ndarray | None = None) -> dict[str, Any]:
        b = self._b
        mask = self._all
        ef = b.EF.copy()
        out: dict[str, Any] = {}
        for c, key in enumerate(STEP_KEYS):
            col = ef[:, k.S_FDR + c]
            out[key] = col.astype(np.int64) if key in _COUNTS else col
            out["_" + key] = mask
        out["crashed"] = b.VI[:, k.CRASHED, 0] != 0
        out["speed"] = b.VF[:, k.SP, 0].copy()
        out["time"] = ef[:, k.E_TIME]
        out["distracted"] = ef[:, k.S_DIST].astype(np.int64)
        out["impaired"] = ef[:, k.S_IMP].astype(np.int64)
        out["glancing"] = ef[:, k.S_GLN].astype(np.int64)
        for key in ("crashed", "speed", "time", "distracted", "impaired", "glancing"):
            out["_" + key] = mask
        out["rewards"] = {key: ef[:, k.W_COLL + c] for c, key in enumerate(REWARD_NAMES)}
        out["rewards"].update({"_" + key: mask for key in REWARD_NAMES})
        out["_rewards"] = mask
        out["_reset"] = mask.copy() if reset is None else reset.copy()
        return out


__all__ = ["ACTION_DEFAULTS", "ENV_ID", "OBS_DEFAULTS", "REWARD_NAMES", "SPEC", "STEP_KEYS",
           "HighwayFastEnv", "HighwayFastVectorEnv", "check_action", "keep_lane_action",
           "render_scene"]
