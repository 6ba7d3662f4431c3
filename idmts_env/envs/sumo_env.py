"""``idmts/sumo-v2`` and ``idmts/sumo-workload-v2``: one vehicle inside a SUMO scenario amid
IDMTS drivers.

``SumoEnv`` (the agent drives the ego) and ``SumoWorkloadEnv`` (the agent manages the ego
driver's secondary tasks) hold the descriptions in Gymnasium's sections.
"""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import (
    driver_overrides,
    resolve_population,
)
from ..distraction import TaskQueue, parse_tasks
from ..models import FIELDS, DriverParams, model_name
from ..models.laws import REGIME_NAMES, kernel_model_id
from ..sim.integrator import ballistic
from ..traffic import SHARE_KEYS, Baseline, ConstantPolicy, SaturationGate
from .platoon import REWARD_KEYS
from .spec import HARD_BRAKING_KEY, EnvSpec, Key, task_keys

ENV_ID = "idmts/sumo-v2"
"""The Gymnasium id ``idmts_env.registration`` registers."""

EGO = "ego"
"""SUMO id and vehicle type of the agent's vehicle."""

SCENARIOS: tuple[str, ...] = ("ring", "road")
"""Values of ``scenario`` (``idmts_env.sumo.example``)."""

BACKENDS: tuple[str, ...] = ("auto", "libsumo", "traci")
"""Values of ``backend``."""

EGO_CONTROLS: tuple[str, ...] = ("agent", "idmts")
"""Values of ``ego_control``: the agent's actions, or the ego's own IDMTS driver."""

OBS_NAMES: tuple[str, ...] = ("speed", "gap", "approach_rate", "leader_speed", "inv_ttc",
                              "task_saturation", "last_acc", "follower_gap",
                              "follower_approach_rate", "time_left")
"""Components of the observation, in order (module docstring)."""

STEP_KEYS: dict[str, str] = {
    "t": "SUMO time (s)",
    "ego_speed": "ego speed (m/s)",
    "ego_gap": "ego bumper-to-bumper gap to its leader (m; inf without one)",
    "ego_acc": "ego acceleration over the last SUMO step (m/s2)",
    "ego_ttc": "ego time-to-collision now (s; inf when not closing in)",
    "ego_task_saturation": "task saturation of the ego's driver (dimensionless)",
    "speed_std": "spread of the drivers' speeds, averaged over the step (m/s)",
    "vehicles": "vehicles on the road (count)",
}
"""``info`` keys beside ``INFO_KEYS`` (``reward_terms`` after a step too)."""

_SPEED, _GAP, _RATE, _TTC_INV, _TS = 30.0, 100.0, 10.0, 5.0, 5.0


def _zero_action(env: gym.Env) -> ConstantPolicy:
    """A policy commanding zero acceleration."""
    space = env.action_space
    return ConstantPolicy(np.zeros(space.shape, space.dtype))


def _prepare(name: str, folder: Path, warmup: float) -> tuple[Path, Path, str]:
    """Generate the example into ``folder`` and add the ego; returns the network, the routes
    and the type of the IDMTS drivers."""
    from ..sumo import example

    sc = example(name, folder)
    tree = ET.parse(sc.routes)
    root = tree.getroot()
    vtypes = root.findall("vType")
    if len(vtypes) != 1:
        raise RuntimeError(f"the {name} example has {len(vtypes)} vehicle types; expected 1")
    car = vtypes[0]
    ego_type = ET.Element("vType", {**car.attrib, "id": EGO})
    root.insert(list(root).index(car) + 1, ego_type)
    if name == "ring":
        first = root.find("vehicle")
        first.set("id", EGO)
        first.set("type", EGO)
    else:
        flow = root.find("flow")
        ET.SubElement(root, "vehicle", {
            "id": EGO, "type": EGO, "route": flow.get("route"), "depart": f"{warmup:g}",
            "departLane": "0", "departSpeed": "max", "departPos": "base"})
    routes = folder / f"{name}_ego.rou.xml"
    tree.write(routes)
    return sc.net, routes, car.get("id")


def _lib_open() -> bool:
    try:
        import libsumo
    except ImportError:
        return False
    return bool(libsumo.isLoaded())


def _traci_open() -> bool:
    try:
        import traci
    except ImportError:
        return False
    return bool(traci.isLoaded())


_COMMON_KEYS: tuple[Key, ...] = (
    Key("scenario", "ring", "the SUMO scenario written for each env", kind="choice",
        choices=SCENARIOS),
    Key("step_length", 0.1, "SUMO's step", "s", low=0.0, strict=True),
    Key("action_repeat", 5, "SUMO steps per agent step", kind="int", low=1),
    Key("warmup", 20.0, "SUMO time before the agent acts (the ego follows its IDMTS driver)",
        "s", low=0.0),
    Key("duration", 60.0, "control time per episode", "s", low=0.0, strict=True),
    Key("model", "idmts", "the traffic's law (model_name)", kind="any",
        values="idmts \\| idm+ \\| idm"),
    Key("population", "ngsim_i80", "the traffic's drivers and the ego's draw: a population "
        "name, path or mapping", kind="any", values="name, path or mapping"),
    Key("distraction", None, "the traffic's schedule (a make_schedule config; additive only)",
        kind="any", values="null or mapping"),
    Key("ego_driver", None, "DriverParams fields overriding the ego's draw from population, "
        "e.g. {delta: 0.8}", kind="any", values="null or mapping"),
)
_DRIVE_KEYS: tuple[Key, ...] = (
    Key("ego_control", "agent", "who drives the ego: the agent's action or its own IDMTS "
        "driver", kind="choice", choices=EGO_CONTROLS),
)
_SPEED_KEYS: tuple[Key, ...] = (
    Key("ego_speed_mode", 0, "SUMO speed mode of the ego (0: no SUMO check)", kind="int",
        low=0),
    Key("traffic_speed_mode", None, "SUMO speed mode of the IDMTS drivers (null: "
        "LAW_SPEED_MODE 24, right of way and the red-light backstop only)", kind="int",
        low=0, high=127, nullable=True),
    Key("lookahead", 250.0, "leader and follower search distance", "m", low=0.0, strict=True),
)
_END_KEYS: tuple[Key, ...] = (
    Key("terminate_on_collision", True, "end the episode at a collision of the ego",
        kind="bool"),
    Key("backend", "auto", "libsumo, TraCI, or auto (libsumo when installed and free)",
        kind="choice", choices=BACKENDS),
)
_SAFETY_REWARD = ("ttc_penalty", "ttc_threshold", "hard_braking_penalty", "collision_penalty")
SPEC = EnvSpec("idmts/sumo-v2", "one ego vehicle's acceleration inside a SUMO scenario amid "
               "IDMTS drivers.", (*_COMMON_KEYS, *_DRIVE_KEYS, *_SPEED_KEYS, *REWARD_KEYS,
                                  *_END_KEYS), yaml_name="sumo.yaml")
"""The config keys of ``idmts/sumo-v2``."""

WORKLOAD_SPEC = EnvSpec("idmts/sumo-workload-v2", "deliver (1) or hold (0) the oldest pending "
                        "secondary task of the ego's IDMTS driver in a SUMO scenario.", (
    *_COMMON_KEYS, *_SPEED_KEYS, HARD_BRAKING_KEY,
    *(k for k in REWARD_KEYS if k.name in _SAFETY_REWARD), *task_keys(0.1),
    Key("delivery_reward", 1.0, "reward per delivered task"),
    Key("expiry_penalty", 0.0, "reward weight per expired task"),
    Key("ts_threshold", 0.8, "task saturation of the SaturationGate baseline"),
    *_END_KEYS), yaml_name="sumo_workload.yaml")
"""The config keys of ``idmts/sumo-workload-v2``."""


class SumoEnv(gym.Env):
    """One ego vehicle amid IDMTS drivers in a SUMO scenario; the agent sets its acceleration.

    ## Description

    The scenario is one of the generated examples of ``idmts_env.sumo`` (``scenario``): the
    ``ring`` (22 cars on a ~270 m one-lane ring, Sugiyama et al. 2008 scale) or the ``road`` (a
    2-lane 2 km road fed at 2,000 veh/h), written once per environment into a temporary folder
    with one vehicle turned into the *ego* (SUMO vehicle type ``ego``, a copy of the type
    ``car``): on the ring the first car, on the road a vehicle that departs on the right lane at
    ``warmup`` seconds. Every vehicle of type ``car`` is an IDMTS driver (``model``) whose
    parameters are drawn from ``population`` as it enters, driven through libsumo by
    ``idmts_env.sumo.SumoSimulation`` (with ``distraction``, a schedule of secondary-task demand
    of those drivers); SUMO keeps insertion, lane changes and its speed-mode checks for them.

    libsumo runs one simulation per process: with ``backend="auto"`` an environment uses libsumo
    unless another libsumo simulation is open in the process, then TraCI (a SUMO subprocess; one
    TraCI connection per process); a third simulation in one process is refused with a
    ``RuntimeError``. Vectorise with subprocesses (``SubprocVecEnv``, ``AsyncVectorEnv``).

    ## Action Space

    The agent sets the ego's acceleration (``Box(-1, 1, (1,))``: the fraction of ``max_accel``
    when positive, of ``max_decel`` when negative; a non-finite action reads as 0), held for
    ``action_repeat`` SUMO steps of ``step_length`` seconds. The ego's speed at t_k+1 is
    max(v + acc dt, 0), set with ``vehicle.setSpeed`` under the speed mode ``ego_speed_mode``
    (default 0: none of SUMO's checks, so the agent can collide); with SUMO's ballistic update
    (always on) the ego then moves v dt + acc dt^2 / 2, as the package's integrator
    (``idmts_env.sim.integrator.ballistic``), and a stop inside a step lands on the exact
    stopping point v^2 / (2 |acc|) (its speed at t_k is reset with ``setPreviousSpeed``, as
    ``SumoSimulation`` does for its drivers). The ego keeps its lane (lane-change mode 0).
    During the first ``warmup`` seconds, and throughout with ``ego_control="idmts"`` (the
    baseline), the ego follows its own IDMTS driver (a draw from ``population`` per episode
    with the ``ego_driver`` fields set) through the same compiled step as the traffic
    (``idmts_env.sumo.control_step``); the agent's actions are then ignored.

    ## Observation Space

    ``Box(-10, 10, (10,), float32)`` (``OBS_NAMES``), finite in every state: ego speed
    / 30 m/s, bumper-to-bumper gap to the leader within ``lookahead`` / 100 m (at most 2; 2
    without a leader), approach rate v - v_leader / 10 m/s (0 without a leader), leader speed /
    30 m/s (the ego's own without a leader), inverse TTC max(v - v_leader, 0) / gap (1/s, at most
    5), the ego driver's task saturation (paper Eq. 3 with demand 0, at most 5), the ego's last
    acceleration / ``max_accel``, the follower's gap / 100 m (at most 2; 2 without one), its
    approach rate v_follower - v / 10 m/s (0 without one) and the share of the episode left.

    ``info``: the keys of ``idmts_env.envs.INFO_KEYS`` (tracked vehicles for ``min_ttc``: the
    ego and its follower; ``mean_speed`` and the regime shares over the IDMTS drivers and, for the
    speed, the ego) and ``STEP_KEYS``.

    ## Rewards

    Reward per agent step: the terms of ``idmts/platoon-v1`` (``PlatoonEnv.reward_terms``, same
    keys and defaults), over the ego and the IDMTS drivers on the road:

    ```text
        speed_reward * mean_speed / speed_scale                    (all drivers, over the step)
      - speed_std_penalty * speed_std / speed_scale                (spread of their speeds)
      - accel_penalty * (ego_acc / max_decel)**2
      - jerk_penalty * ((ego_acc - last_acc) / (max_accel + max_decel))**2
      - headway_penalty * clip((s_safe - gap) / s_safe, 0, 1)      s_safe = min_gap + v T_min
      - ttc_penalty * clip(1 - ttc / ttc_threshold, 0, 1)          the ego's TTC at the step's end
      - hard_braking_penalty * hard-braking onsets (ego and IDMTS drivers, acceleration
                               below hard_braking)
      - collision_penalty * ego collisions - collision_time_penalty * control time lost (s)
    ```

    with T_min = ``min_time_headway``.

    ## Starting State

    SUMO restarted with a seed drawn from the episode's generator; the ego and the traffic
    drive by their IDMTS drivers for ``warmup`` s (on the road, from the ego's departure).

    ## Episode End

    An episode lasts ``duration`` seconds after the warm-up. It is terminated when the ego
    collides (SUMO's collision detection at zero gap, ``--collision.action warn``; or a gap to
    its leader that reaches 0) with ``terminate_on_collision``, and truncated at the end of
    ``duration``, when the ego leaves the network (the road's end) or when SUMO has nothing left
    to simulate. Each reset restarts SUMO with a seed drawn from the episode's generator (as
    are the traffic's draws and the ego's driver), so the same seed gives the same trajectory.

    ## Arguments

    ``gym.make("idmts/sumo-v2", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/sumo-v2 -->
    - `scenario` (ring; ring | road): the SUMO scenario written for each env
    - `step_length` (0.1 s; > 0): SUMO's step
    - `action_repeat` (5; integer >= 1): SUMO steps per agent step
    - `warmup` (20.0 s; >= 0): SUMO time before the agent acts (the ego follows its IDMTS
      driver)
    - `duration` (60.0 s; > 0): control time per episode
    - `model` (idmts; idmts | idm+ | idm): the traffic's law (model_name)
    - `population` (ngsim_i80; name, path or mapping): the traffic's drivers and the ego's draw:
      a population name, path or mapping
    - `distraction` (null; null or mapping): the traffic's schedule (a make_schedule config;
      additive only)
    - `ego_driver` (null; null or mapping): DriverParams fields overriding the ego's draw from
      population, e.g. {delta: 0.8}
    - `ego_control` (agent; agent | idmts): who drives the ego: the agent's action or its own
      IDMTS driver
    - `ego_speed_mode` (0; integer >= 0): SUMO speed mode of the ego (0: no SUMO check)
    - `traffic_speed_mode` (null; integer in [0, 127] or null): SUMO speed mode of the IDMTS
      drivers (null: LAW_SPEED_MODE 24, right of way and the red-light backstop only)
    - `lookahead` (250.0 m; > 0): leader and follower search distance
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
    - `terminate_on_collision` (true; true | false): end the episode at a collision of the ego
    - `backend` (auto; auto | libsumo | traci): libsumo, TraCI, or auto (libsumo when installed
      and free)
    <!-- /keys -->

    ## Version History

    - v2: the traffic's drivers are drawn when SUMO loads a vehicle, with maxSpeed from v0
      too; a neighbour SUMO's lane-change model asks a driver to let in becomes its leader
      where it can brake for it at b; a slower turn beyond a light caps v0; a free-road
      insertion faster than the driver's v0 is lowered; the traffic's law always reads its
      inputs directly (on the ring example the rollouts are unchanged).
    - v1: the IDMTS law's corrected demand floor; SUMO's warnings shown and collisions,
      teleports and emergency stops counted; speed limits cap every driver's v0; decelerations
      capped at the vehicle type's emergencyDecel; `hard_braking` is an acceleration (-3.0
      m/s2, was +3.0); `ego_driver` sets fields of the ego's draw (v0: a whole parameter set);
      the traffic runs under speed mode 24 with red lights and lane ends in the law (v0:
      SUMO's 31, whose own car-following model capped the law), each vehicle's SUMO
      accel, decel, tau and minGap are its driver's, and an insertion speed its driver
      would brake hard from is lowered.
    - v0: first version.

    Parameters
    ----------
    config : Mapping or None
        Configuration keys overriding the defaults.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render`` returns a top view around the ego (``render``; SUMO's own
        GUI shows the written scenario in full).
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Raises
    ------
    ValueError
        For an unknown key (all named) or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/sumo-v2", config={"duration": 5.0, "warmup": 2.0})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space.shape == (1,)
    True
    >>> env.close()
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}
    config_spec: EnvSpec = SPEC

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: the ego driven by its own IDMTS driver, and the ego
        holding its speed (zero acceleration).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"idmts ego": Baseline(_zero_action, {"ego_control": "idmts"}),
                "hold speed": Baseline(_zero_action)}

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration.

        Returns
        -------
        dict
            A fresh dict of every key and its default (see the class docstring).
        """
        return cls.config_spec.defaults()

    def __init__(self, config: Mapping[str, Any] | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__()
        cfg = self.config_spec.merge(type(self).__name__, config, kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.config = cfg
        self._validate()
        self.observation_space = spaces.Box(-10.0, 10.0, (len(self.obs_names),), np.float32)
        self.action_space = self._action_space()
        self.sim: Any = None
        self._lane_points: np.ndarray | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix=f"idmts_sumo_env_{cfg['scenario']}_")
        self.net, self.routes, self._vtype = _prepare(cfg["scenario"], Path(self._tmp.name),
                                                      self.warmup)
        self.ego_params: DriverParams | None = None
        self._reset_state()

    obs_names: tuple[str, ...] = OBS_NAMES
    """Components of this environment's observation."""

    def _action_space(self) -> spaces.Space:
        return spaces.Box(-1.0, 1.0, (1,), np.float32)

    # -- configuration ------------------------------------------------------------------------
    def _validate(self) -> None:
        self._validate_common()

    def _validate_common(self) -> None:
        """Check the keys both environments share."""
        from ..sumo import Control

        cfg = self.config
        v = self.config_spec.check(cfg)
        self.dt, self.action_repeat = v["step_length"], v["action_repeat"]
        self.warmup, self.duration = v["warmup"], v["duration"]
        self.max_steps = max(1, int(round(self.duration / (self.dt * self.action_repeat))))
        try:
            self._model = model_name(cfg["model"])
        except ValueError as exc:
            raise ValueError(f"config['model']: {exc}") from None
        self._population = resolve_population(cfg["population"], "config['population']",
                                              model=self._model)
        self._traffic = Control("car", self._model, population=self._population)
        if cfg["distraction"] is not None:
            from ..distraction import make_schedule

            try:
                sched = make_schedule(cfg["distraction"])
            except (ValueError, FileNotFoundError) as exc:
                raise ValueError(f"config['distraction']: {exc}") from None
            if sched.switches:
                raise ValueError("config['distraction']: only 'additive' schedules run under "
                                 "SUMO")
        self._ego_overrides = driver_overrides(cfg["ego_driver"], "config['ego_driver']")
        if self._ego_overrides:
            try:
                self._population.sample_one(np.random.default_rng(0)).replace(
                    **self._ego_overrides)
            except ValueError as exc:
                raise ValueError(f"config['ego_driver']: {exc}") from None

    # -- state --------------------------------------------------------------------------------
    def _reset_state(self) -> None:
        self._in_control = False
        self._steps = 0
        self._last_acc = 0.0
        self._acc = 0.0
        self._crashed = False
        self._left = False
        self._ep = {"collisions": 0, "hard_braking": 0}
        self._braking: set[str] = set()
        self._stats = self._empty_stats()
        self._ego = {"v": 0.0, "gap": math.inf, "vl": 0.0, "ts": 0.0, "fgap": math.inf,
                     "fv": 0.0}

    @staticmethod
    def _empty_stats() -> dict[str, Any]:
        return {"n": 0, "speed": 0.0, "std": 0.0, "regimes": np.zeros(len(REGIME_NAMES),
                                                                      np.int64),
                "hard": 0, "collisions": 0, "min_ttc": math.inf, "vehicles": 0}

    def _backend(self) -> str:
        want = self.config["backend"]
        lib, tra = _lib_open(), _traci_open()
        if want == "auto":
            import importlib.util

            if importlib.util.find_spec("libsumo") is None:
                if importlib.util.find_spec("traci") is None:
                    raise RuntimeError("idmts/sumo-v2 needs libsumo or traci; pip install "
                                       "'idmts-env[sumo]'")
                lib = True  # no libsumo: TraCI
            if not lib:
                return "libsumo"
            if not tra:
                return "traci"
            raise RuntimeError("idmts/sumo-v2: a libsumo and a TraCI simulation are already "
                               "open in this process (libsumo allows one per process, the "
                               "TraCI backend one connection); close one or run the "
                               "environments in subprocesses (SubprocVecEnv, AsyncVectorEnv)")
        if (want == "libsumo" and lib) or (want == "traci" and tra):
            raise RuntimeError(f"idmts/sumo-v2: a {want} simulation is already open in this "
                               "process (one per process); use backend='auto' or run the "
                               "environments in subprocesses")
        return want

    def _start(self, seed: int) -> None:
        from ..sumo import SumoSimulation, sumo_args
        from ..sumo.sweep import seeded_args

        cfg = self.config
        end = self.warmup + self.duration + 120.0
        args = seeded_args(sumo_args(self.net, self.routes, step_length=self.dt, end=end,
                                     extra=["--collision.action", "warn"]), seed)
        self.sim = SumoSimulation(args, {self._vtype: self._traffic},
                                  distraction=cfg["distraction"], seed=seed,
                                  speed_mode=cfg["traffic_speed_mode"],
                                  lookahead=cfg["lookahead"], backend=self._backend())
        self.ts = self.sim.ts
        p = self.ego_params
        self._ego_arrays = ({f: np.array([float(getattr(p, f))]) for f in FIELDS},
                            np.array([kernel_model_id("idmts", float(p.gamma))], np.int64))
        self._out = [np.zeros(1), np.zeros(1, np.int64), np.zeros(1), np.zeros(1),
                     np.zeros(1)]
        self._ego_in = False

    # -- the ego ------------------------------------------------------------------------------
    def _ego_present(self) -> bool:
        if not self._ego_in and EGO in self.ts.simulation.getDepartedIDList():
            self._ego_in = True
            self.ts.vehicle.setSpeedMode(EGO, int(self.config["ego_speed_mode"]))
            self.ts.vehicle.setLaneChangeMode(EGO, 0)
        if self._ego_in and EGO in self.ts.simulation.getArrivedIDList():
            self._left = True
        return self._ego_in and not self._left

    def _read_ego(self) -> None:
        """The ego's speed, leader, gap, follower and task saturation now."""
        veh = self.ts.vehicle
        la = float(self.config["lookahead"])
        v = float(veh.getSpeed(EGO))
        lid, dist = veh.getLeader(EGO, la) or ("", -1.0)
        if lid:
            gap = float(dist) + float(veh.getMinGap(EGO))
            vl = float(veh.getSpeed(lid))
        else:
            gap, vl = math.inf, v
        fid, fdist = veh.getFollower(EGO, la) or ("", -1.0)
        if fid:
            fgap = float(fdist) + float(veh.getMinGap(fid))
            fv = float(veh.getSpeed(fid))
        else:
            fgap, fv = math.inf, v
        law_acc, ts = self._ego_law(gap, v, vl, self._ego_demand())
        self._ego = {"v": v, "gap": gap, "vl": vl, "ts": ts, "fgap": fgap, "fv": fv,
                     "law_acc": law_acc}

    def _ego_demand(self) -> float:
        """Secondary-task demand of the ego's driver now (units of nominal task capacity)."""
        return 0.0

    def _after_substep(self) -> None:
        """Called after every SUMO step (task arrivals in the workload environment)."""

    def _ego_law(self, gap: float, v: float, vl: float, demand: float = 0.0
                 ) -> tuple[float, float]:
        """Acceleration (m/s2) and task saturation of the ego's own IDMTS driver (its v0
        capped by the speed its lane allows it, as the traffic's)."""
        from ..sumo import control_step

        P, M = self._ego_arrays
        acc, reg, ts, v_new, v_prev = self._out
        v0 = np.minimum(P["v0"], self.ts.vehicle.getAllowedSpeed(EGO))
        control_step(np.zeros(1, np.int64), M, P["a"], P["b"], P["s0"], v0, P["T"],
                     P["delta"], P["gamma"], P["capacity"], np.array([gap]), np.array([v]),
                     np.array([vl]), np.array([demand]), self.dt, acc, reg, ts, v_new, v_prev)
        return float(acc[0]), float(ts[0])

    def _substep(self, acc_cmd: float | None) -> None:
        """One SUMO step: the ego's command (None: its IDMTS driver), the traffic, the
        statistics."""
        ts = self.ts
        ego_on = self._ego_present()
        v_before = 0.0
        if ego_on:
            self._read_ego()
            acc = self._ego["law_acc"] if acc_cmd is None else acc_cmd
            v_before = self._ego["v"]
            # the package's ballistic step; SUMO moves (v_prev + v_new) dt / 2, so a stop
            # inside the step lands on the exact stopping point with v_prev = 2 d / dt - v_new
            d, v_new = ballistic(0.0, v_before, acc, self.dt)
            ts.vehicle.setSpeed(EGO, v_new)
            v_prev = max(2.0 * d / self.dt - v_new, 0.0)   # round-off near a standstill
            if v_prev != v_before:
                ts.vehicle.setPreviousSpeed(EGO, v_prev)
        self.sim.step()
        st = self.sim.driver_state()
        speeds = np.asarray(st["speed"], float)
        stats = self._stats
        coll = set(ts.simulation.getCollidingVehiclesIDList())
        on = self._ego_present()
        if on:
            self._read_ego()
            self._acc = (self._ego["v"] - v_before) / self.dt if ego_on else 0.0
            speeds = np.append(speeds, self._ego["v"])
            if EGO in coll or self._ego["gap"] <= 0.0:
                if not self._crashed:
                    stats["collisions"] += 1
                self._crashed = True
            e = self._ego
            for gap, closing in ((e["gap"], e["v"] - e["vl"]), (e["fgap"], e["fv"] - e["v"])):
                if closing > 1e-9:
                    stats["min_ttc"] = min(stats["min_ttc"], max(gap, 0.0) / closing)
        if len(speeds):
            stats["n"] += 1
            stats["speed"] += float(speeds.mean())
            stats["std"] += float(speeds.std())
        reg = np.asarray(st["regime"], np.int64)
        if len(reg):
            stats["regimes"] += np.bincount(reg, minlength=len(REGIME_NAMES))[:len(REGIME_NAMES)]
        accs = dict(zip(st["id"], np.asarray(st["acc"], float).tolist(), strict=True))
        if on:
            accs[EGO] = self._acc
        thr = float(self.config["hard_braking"])
        for vid, a in accs.items():
            if a < thr:
                if vid not in self._braking:
                    self._braking.add(vid)
                    stats["hard"] += 1
            else:
                self._braking.discard(vid)
        stats["vehicles"] = len(st["id"]) + int(on)
        self._after_substep()

    # -- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Restart SUMO with a seed of the episode's generator and run the warm-up.

        Parameters
        ----------
        seed : int or None
            Seed of the episode's generator (SUMO's seed, the traffic's drivers, the ego's
            driver).
        options : dict or None
            Ignored.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (10,), ``OBS_NAMES``.
        info : dict
            ``INFO_KEYS`` and ``STEP_KEYS``, over the last warm-up step.
        """
        super().reset(seed=seed)
        self._close_sim()
        rng = self.np_random
        sumo_seed = int(rng.integers(0, 2**31 - 1))
        self.ego_params = self._population.sample_one(rng).replace(**self._ego_overrides)
        self._reset_state()
        self._start(sumo_seed)
        limit = self.warmup + 120.0  # the ego must have entered by then
        while True:
            self._stats = self._empty_stats()
            self._substep(None)
            if self._left or (self._ego_in and self.sim.time >= self.warmup - 1e-9):
                break
            if self.sim.time > limit or self.ts.simulation.getMinExpectedNumber() <= 0:
                self._close_sim()
                name = self.config["scenario"]
                raise RuntimeError(f"idmts/sumo-v2: the ego did not enter the {name} "
                                   f"scenario within {limit:g} s")
        self._ep = {"collisions": 0, "hard_braking": 0}
        self._last_acc = self._acc
        self._in_control = True
        return self._observation(), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Command the ego for ``action_repeat`` SUMO steps.

        Parameters
        ----------
        action : numpy.ndarray
            Shape (1,), in [-1, 1]: the acceleration as a fraction of ``max_accel``
            (positive) or ``max_decel`` (negative); ignored with ``ego_control="idmts"``.

        Returns
        -------
        observation : numpy.ndarray
            As from ``reset``.
        reward : float
            The sum of ``info["reward_terms"]`` (module docstring).
        terminated : bool
            Whether the ego collided (with ``terminate_on_collision``).
        truncated : bool
            Whether ``duration`` has passed, the ego left the network or SUMO ended.
        info : dict
            ``INFO_KEYS``, ``STEP_KEYS`` and ``reward_terms`` over the step.
        """
        if self.sim is None:
            raise RuntimeError("idmts/sumo-v2: call reset() before step()")
        cfg = self.config
        self._stats = self._empty_stats()
        cmd = self._command(action)
        crashed_before = self._crashed
        for _ in range(self.action_repeat):
            if self._left or self.ts.simulation.getMinExpectedNumber() <= 0:
                break
            self._substep(cmd)
            if self._crashed and cfg["terminate_on_collision"]:
                break
        self._steps += 1
        st = self._stats
        self._ep["collisions"] += st["collisions"]
        self._ep["hard_braking"] += st["hard"]
        terminated = bool(cfg["terminate_on_collision"] and self._crashed
                          and not crashed_before)
        truncated = (not terminated) and (self._steps >= self.max_steps or self._left
                                          or self.ts.simulation.getMinExpectedNumber() <= 0)
        terms = self._reward_terms(terminated)
        self._last_acc = self._acc
        info = self._info()
        info["reward_terms"] = terms
        return self._observation(), float(sum(terms.values())), terminated, truncated, info

    def _command(self, action: Any) -> float | None:
        """The ego's acceleration over the step (m/s2); None: its own IDMTS driver."""
        cfg = self.config
        if cfg["ego_control"] != "agent":
            return None
        u = float(np.asarray(action, dtype=float).reshape(-1)[0])
        if not math.isfinite(u):
            u = 0.0
        u = min(max(u, -1.0), 1.0)
        return u * (cfg["max_accel"] if u >= 0.0 else cfg["max_decel"])

    def _reward_terms(self, terminated: bool) -> dict[str, float]:
        """The signed reward terms of the step just taken (module docstring)."""
        from .platoon import PlatoonEnv

        st, e = self._stats, self._ego
        n = max(st["n"], 1)
        remaining = (self.max_steps - self._steps) * self.dt * self.action_repeat
        return PlatoonEnv.reward_terms(self.config, st["speed"] / n, st["std"] / n, e["gap"],
                                       e["v"], e["vl"], self._acc, self._last_acc,
                                       st["hard"], st["collisions"],
                                       remaining if terminated else 0.0)

    def _acc_scale(self) -> float:
        return float(self.config["max_accel"])

    def _extra_obs(self) -> list[float]:
        return []

    # -- observation and info -----------------------------------------------------------------
    def _ttc(self) -> float:
        e = self._ego
        closing = e["v"] - e["vl"]
        if e["gap"] <= 0.0:
            return 0.0
        return e["gap"] / closing if closing > 1e-9 else math.inf

    def _observation(self) -> np.ndarray:
        e = self._ego
        has_leader = math.isfinite(e["gap"])
        gap = max(e["gap"], 0.0)
        dv = e["v"] - e["vl"] if has_leader else 0.0
        inv = max(dv, 0.0) / max(gap, 0.1) if has_leader else 0.0
        vals = [e["v"] / _SPEED, min(gap / _GAP, 2.0), dv / _RATE, e["vl"] / _SPEED,
                min(inv, _TTC_INV), min(e["ts"], _TS),
                self._last_acc / self._acc_scale(),
                min(max(e["fgap"], 0.0) / _GAP, 2.0),
                (e["fv"] - e["v"]) / _RATE if math.isfinite(e["fgap"]) else 0.0,
                1.0 - self._steps / self.max_steps, *self._extra_obs()]
        obs = np.nan_to_num(np.asarray(vals, dtype=np.float64), nan=0.0, posinf=10.0,
                            neginf=-10.0)
        return np.clip(obs, -10.0, 10.0).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        st = self._stats
        n = max(st["n"], 1)
        tot = max(int(st["regimes"].sum()), 1)
        e = self._ego
        out: dict[str, Any] = {
            "collisions": int(st["collisions"]), "crashed": bool(self._crashed),
            "min_ttc": float(st["min_ttc"]), "hard_braking": int(st["hard"]),
            "mean_speed": float(st["speed"] / n),
            **{k: float(st["regimes"][r] / tot) for r, k in enumerate(SHARE_KEYS)},
            "episode_collisions": self._ep["collisions"],
            "episode_hard_braking": self._ep["hard_braking"],
            "t": float(self.sim.time) if self.sim is not None else 0.0,
            "ego_speed": float(e["v"]), "ego_gap": float(e["gap"]),
            "ego_acc": float(self._acc), "ego_ttc": float(self._ttc()),
            "ego_task_saturation": float(e["ts"]), "speed_std": float(st["std"] / n),
            "vehicles": int(st["vehicles"]),
        }
        return out

    # -- closing ------------------------------------------------------------------------------
    def _close_sim(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    def render(self) -> np.ndarray | None:
        """A top view of the 160 m x 160 m around the ego (400 x 400 pixels, north up).

        Lanes are grey, the ego blue, the package's drivers (IDMTS, IDM+, IDM) green, SUMO's
        own vehicles dark grey, each a square of about 4 m.

        Returns
        -------
        numpy.ndarray or None
            RGB, shape (400, 400, 3), uint8; None unless ``render_mode`` is ``"rgb_array"``
            or before ``reset``.
        """
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        size, half = 400, 80.0
        ts = self.ts
        ids = list(ts.vehicle.getIDList())
        cx, cy = ts.vehicle.getPosition(EGO) if EGO in ids else (0.0, 0.0)
        scale = size / (2 * half)
        img = np.full((size, size, 3), 235, np.uint8)

        def pix(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return (np.round((x - cx + half) * scale).astype(int),
                    np.round((cy + half - y) * scale).astype(int))

        if self._lane_points is None:        # lane centre lines, sampled every 0.5 m
            pts = []
            for lane in ts.lane.getIDList():
                if lane.startswith(":"):
                    continue
                shape = np.asarray(ts.lane.getShape(lane), float)
                for a, b in zip(shape[:-1], shape[1:], strict=True):
                    k = max(int(np.hypot(*(b - a)) / 0.5), 1)
                    pts.append(a + (b - a) * np.linspace(0, 1, k + 1)[:, None])
            self._lane_points = np.concatenate(pts) if pts else np.zeros((0, 2))
        px, py = pix(self._lane_points[:, 0], self._lane_points[:, 1])
        w = max(int(1.6 * scale), 1)
        for dx in range(-w, w + 1):
            for dy in range(-w, w + 1):
                ok = (px + dx >= 0) & (px + dx < size) & (py + dy >= 0) & (py + dy < size)
                img[py[ok] + dy, px[ok] + dx] = (160, 160, 160)
        ours = set(self.sim.controlled)
        r = max(int(2.0 * scale), 2)
        for vid in ids:
            x, y = ts.vehicle.getPosition(vid)
            (i,), (j,) = pix(np.array([x]), np.array([y]))
            if not (0 <= i < size and 0 <= j < size):
                continue
            if vid == EGO:
                colour = (30, 80, 230)
            elif vid in ours:
                colour = (20, 170, 60)
            else:
                colour = (70, 70, 70)
            img[max(j - r, 0):j + r + 1, max(i - r, 0):i + r + 1] = colour
        return img

    def close(self) -> None:
        """End the SUMO run and remove the written scenario (safe to call twice)."""
        self._close_sim()
        tmp = getattr(self, "_tmp", None)
        if tmp is not None:
            tmp.cleanup()
            self._tmp = None
        super().close()


# -- the workload manager ----------------------------------------------------------------------
WORKLOAD_ENV_ID = "idmts/sumo-workload-v2"
"""The Gymnasium id of ``SumoWorkloadEnv``."""

DRIVE_KEYS: tuple[str, ...] = (
    "ego_control", "max_accel", "max_decel", "speed_scale", "speed_reward",
    "speed_std_penalty", "accel_penalty", "jerk_penalty", "headway_penalty",
    "min_time_headway", "min_gap", "collision_time_penalty")
"""Keys of ``SumoEnv`` that ``SumoWorkloadEnv`` does not have (the agent does not drive)."""

WORKLOAD_OBS_NAMES: tuple[str, ...] = (*OBS_NAMES, "demand", "queue_fill", "pending_demand",
                                       "pending_wait", "task_remaining")
"""Components of ``SumoWorkloadEnv``'s observation, in order."""

WORKLOAD_KEYS: dict[str, str] = {
    "delivered": "tasks delivered this step (count)",
    "expired": "tasks expired or lost at a full queue this step (count)",
    "arrived": "tasks that arrived this step (count)",
    "episode_delivered": "tasks delivered since reset (count)",
    "episode_expired": "tasks expired since reset (count)",
    "episode_arrived": "tasks arrived since reset (count)",
    "pending": "tasks waiting (count)",
    "demand": "demand of the tasks the ego's driver is doing now (nominal task capacity)",
}
"""``info`` keys ``SumoWorkloadEnv`` adds to those of ``SumoEnv``."""

_ACC = 3.0


def _never(env: gym.Env) -> ConstantPolicy:
    return ConstantPolicy(0)


def _always(env: gym.Env) -> ConstantPolicy:
    return ConstantPolicy(1)


def _gate(env: gym.Env) -> SaturationGate:
    return SaturationGate(env.unwrapped.config["ts_threshold"],
                          WORKLOAD_OBS_NAMES.index("task_saturation"),
                          WORKLOAD_OBS_NAMES.index("queue_fill"))


class SumoWorkloadEnv(SumoEnv):
    """The ego's in-vehicle workload manager in a SUMO scenario amid IDMTS drivers.

    ## Description

    The scenario, the traffic and the ego are those of ``SumoEnv``; the ego is always driven
    by its own IDMTS driver (a draw from ``population`` with the ``ego_driver`` fields set).
    Secondary tasks arrive as in ``idmts/distraction-v1`` and ``idmts/workload-v0``: Poisson
    arrivals (``task_rate`` per s, one draw per SUMO step with probability 1 - exp(-rate dt)),
    a kind drawn by ``share`` from ``tasks`` with a lognormal duration (``mean_duration``,
    ``sd_duration``), at most ``max_pending`` waiting (an arrival at a full queue is lost and
    counted as expired), and a task not delivered within ``max_wait`` s expires. Every agent
    step (``Discrete(2)``) the agent delivers the oldest pending task (1) or holds (0); a
    delivered task is active for its duration and its demand adds to the ego driver's demand
    in the IDMTS law (compensation: task saturation and behaviour adaptation). Impairment of
    perception (reaction delay, glances away) is not modelled here. Tasks arrive only after
    the warm-up.

    ## Action Space

    ``Discrete(2)``: every agent step deliver the oldest pending task (1) or hold (0).

    ## Observation Space

    ``Box(-10, 10, (15,), float32)`` (``WORKLOAD_OBS_NAMES``): those of ``SumoEnv`` (the last
    acceleration / 3 m/s2) and the current demand, the queue fill (pending / ``max_pending``),
    the oldest pending task's demand and waiting time / ``max_wait``, and the active tasks' longest
    remaining time / 60 s (at most 2).

    ## Rewards

    Reward per agent step:

    ```text
      delivery_reward * delivered
    - ttc_penalty * [min TTC of the ego and its follower < ttc_threshold]
    - hard_braking_penalty * hard-braking onsets (ego and IDMTS drivers)
    - collision_penalty * ego collisions
    - expiry_penalty * expired
    ```

    ## Starting State

    As ``SumoEnv``, with an empty task queue; tasks arrive after the warm-up.

    ## Episode End

    As ``SumoEnv``.

    ## Arguments

    ``gym.make("idmts/sumo-workload-v2", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/sumo-workload-v2 -->
    - `scenario` (ring; ring | road): the SUMO scenario written for each env
    - `step_length` (0.1 s; > 0): SUMO's step
    - `action_repeat` (5; integer >= 1): SUMO steps per agent step
    - `warmup` (20.0 s; >= 0): SUMO time before the agent acts (the ego follows its IDMTS
      driver)
    - `duration` (60.0 s; > 0): control time per episode
    - `model` (idmts; idmts | idm+ | idm): the traffic's law (model_name)
    - `population` (ngsim_i80; name, path or mapping): the traffic's drivers and the ego's draw:
      a population name, path or mapping
    - `distraction` (null; null or mapping): the traffic's schedule (a make_schedule config;
      additive only)
    - `ego_driver` (null; null or mapping): DriverParams fields overriding the ego's draw from
      population, e.g. {delta: 0.8}
    - `ego_speed_mode` (0; integer >= 0): SUMO speed mode of the ego (0: no SUMO check)
    - `traffic_speed_mode` (null; integer in [0, 127] or null): SUMO speed mode of the IDMTS
      drivers (null: LAW_SPEED_MODE 24, right of way and the red-light backstop only)
    - `lookahead` (250.0 m; > 0): leader and follower search distance
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `ttc_penalty` (1.0; any finite): reward weight of a TTC below ttc_threshold
    - `ttc_threshold` (3.0 s; > 0): TTC below which the TTC penalty applies
    - `hard_braking_penalty` (0.1; any finite): reward weight per hard-braking event
    - `collision_penalty` (10.0; any finite): reward weight per new collision
    - `tasks` (see default_config(); list of mappings): task kinds (name, demand in units of
      task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals);
      default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
    - `task_rate` (0.1 1/s; >= 0): Poisson arrival rate of tasks
    - `max_pending` (3; integer >= 1): tasks waiting at most (an arrival at a full queue
      expires)
    - `max_wait` (30.0 s; > 0): waiting time after which a pending task expires
    - `delivery_reward` (1.0; any finite): reward per delivered task
    - `expiry_penalty` (0.0; any finite): reward weight per expired task
    - `ts_threshold` (0.8; any finite): task saturation of the SaturationGate baseline
    - `terminate_on_collision` (true; true | false): end the episode at a collision of the ego
    - `backend` (auto; auto | libsumo | traci): libsumo, TraCI, or auto (libsumo when installed
      and free)
    <!-- /keys -->

    ## Version History

    - v2: as ``idmts/sumo-v2``'s.
    - v1: as ``idmts/sumo-v1``'s.
    - v0: first version.

    Parameters
    ----------
    config : Mapping or None
        Configuration keys overriding the defaults.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render`` returns a top view around the ego.
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/sumo-workload-v2", config={"duration": 5.0, "warmup": 2.0})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
    """

    obs_names = WORKLOAD_OBS_NAMES
    config_spec = WORKLOAD_SPEC

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines: never deliver, always deliver, and deliver while the
        driver's task saturation is at most ``ts_threshold`` (``SaturationGate``).

        Returns
        -------
        dict
            Baseline name -> ``Baseline``.
        """
        return {"never deliver": Baseline(_never), "always deliver": Baseline(_always),
                "saturation threshold": Baseline(_gate)}

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default configuration.

        Returns
        -------
        dict
            A fresh dict of every key and its default (see the class docstring).
        """
        return cls.config_spec.defaults()

    def _action_space(self) -> spaces.Space:
        return spaces.Discrete(2)

    def _validate(self) -> None:
        self._validate_common()
        cfg = self.config
        self.tasks, self.shares = parse_tasks(cfg["tasks"], "config['tasks']")
        self.task_rate, self.max_pending = cfg["task_rate"], cfg["max_pending"]
        self.max_wait = cfg["max_wait"]

    def _reset_state(self) -> None:
        super()._reset_state()
        self._queue = TaskQueue(self.tasks, self.shares, self.max_pending, self.max_wait)
        self._wep = {"delivered": 0, "expired": 0, "arrived": 0}

    def _empty_stats(self) -> dict[str, Any]:
        out = super()._empty_stats()
        out.update(delivered=0, expired=0, arrived=0)
        return out

    def _now(self) -> float:
        return float(self.sim.time) if self.sim is not None else 0.0

    def _command(self, action: Any) -> None:
        a = np.asarray(action).reshape(-1)
        if a.size != 1 or a[0] not in (0, 1):
            raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
        if int(a[0]) == 1 and self._queue.deliver(self._now()):
            self._stats["delivered"] += 1
        return None

    def _ego_demand(self) -> float:
        return self._queue.demand(self._now())

    def _after_substep(self) -> None:
        if not self._in_control:
            return
        t = self._now()
        st = self._stats
        q = self._queue
        q.finish(t)
        st["expired"] += q.expire(t)
        p_arrive = 1.0 - math.exp(-self.task_rate * self.dt) if self.task_rate > 0 else 0.0
        arrived, lost = q.arrive(t, p_arrive, self.np_random)
        st["arrived"] += arrived
        st["expired"] += lost

    def _reward_terms(self, terminated: bool) -> dict[str, float]:
        cfg, st = self.config, self._stats
        return {
            "delivery": float(cfg["delivery_reward"] * st["delivered"]),
            "ttc": -float(cfg["ttc_penalty"]) * float(st["min_ttc"] < cfg["ttc_threshold"]),
            "hard_braking": -float(cfg["hard_braking_penalty"] * st["hard"]),
            "collision": -float(cfg["collision_penalty"] * st["collisions"]),
            "expiry": -float(cfg["expiry_penalty"] * st["expired"]),
        }

    def _acc_scale(self) -> float:
        return _ACC

    def _extra_obs(self) -> list[float]:
        return [self._ego_demand(), *self._queue.features(self._now())]

    def _workload_info(self) -> dict[str, Any]:
        st = self._stats
        return {"delivered": int(st["delivered"]), "expired": int(st["expired"]),
                "arrived": int(st["arrived"]),
                **{f"episode_{k}": int(v) for k, v in self._wep.items()},
                "pending": len(self._queue.pending), "demand": self._ego_demand()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Restart SUMO and run the warm-up (as ``SumoEnv.reset``); the queue starts empty.

        Parameters
        ----------
        seed : int or None
            Seed of the episode's generator (SUMO, drivers, task arrivals and durations).
        options : dict or None
            Ignored.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (15,), ``WORKLOAD_OBS_NAMES``.
        info : dict
            ``INFO_KEYS``, ``STEP_KEYS`` and ``WORKLOAD_KEYS``.
        """
        obs, info = super().reset(seed=seed, options=options)
        info.update(self._workload_info())
        return obs, info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Deliver the oldest pending task (1) or hold (0), then ``action_repeat`` SUMO steps.

        Parameters
        ----------
        action : int
            0 or 1.

        Returns
        -------
        observation, reward, terminated, truncated, info
            As ``SumoEnv.step``; ``info`` adds ``WORKLOAD_KEYS``.

        Raises
        ------
        ValueError
            For an action other than 0 or 1.
        """
        obs, reward, terminated, truncated, info = super().step(action)
        for k in self._wep:
            self._wep[k] += int(self._stats[k])
        info.update(self._workload_info())
        return obs, reward, terminated, truncated, info


__all__ = ["BACKENDS", "DRIVE_KEYS", "EGO", "EGO_CONTROLS", "ENV_ID", "OBS_NAMES", "SCENARIOS",
           "STEP_KEYS", "WORKLOAD_ENV_ID", "WORKLOAD_KEYS", "WORKLOAD_OBS_NAMES",
           "SumoEnv", "SumoWorkloadEnv"]
