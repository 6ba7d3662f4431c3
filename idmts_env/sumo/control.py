"""Vehicles of chosen SUMO types driven by the package's laws through libsumo (or TraCI).

Each step (``SumoSimulation.step``):

1. vehicles that entered get subscribed (speed, odometer, acceleration, lane, leader); those of
   a controlled type get a driver (``DriverParams`` from a population or fixed parameters);
   those that left are dropped;
2. the controlled vehicles' gaps, speeds and leader speeds at t_k come from the batched
   subscription results, and ONE compiled call (a numba loop over the vehicles calling
   ``idmts_env.models.law``) gives every acceleration, regime and task saturation;
3. the speeds at t_k+1, v + acc dt (the package's ballistic scheme), go back with
   ``vehicle.setSpeed``; with ``--step-method.ballistic`` SUMO then moves each vehicle by
   (v + v_new) dt / 2 = v dt + acc dt^2 / 2, which is ``idmts_env.sim.integrator.ballistic``.
   A vehicle that stops inside the step (v + acc dt < 0) stops at the exact stopping point
   v^2 / (2 |acc|): its speed at t_k is set to v^2 / (|acc| dt) with
   ``vehicle.setPreviousSpeed`` before the step, so that SUMO's mean-speed update lands there;
4. ``simulationStep``.

Lane changes stay SUMO's (LC2013 or SL2015, with the vehicle type's own car-following model in
its gap checks), and so do SUMO's speed-mode safety checks: ``setSpeed`` is bounded by the
type's safe speed, accel and decel unless the speed mode (``speed_mode``) turns them off.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import repeat
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from ..distraction import DistractionSchedule, make_schedule
from ..models.laws import (
    MODEL_NAMES,
    REGIME_NAMES,
    kernel_model_id,
    law,
    model_name,
    task_saturation_scalar,
)
from ..models.params import FIELDS, DriverParams
from ..population import DriverPopulation, check_population, load_population

HARD_BRAKING = -3.0
DRIVER_BLOCK = 256
"""Drivers per distraction schedule: driver ``i`` (the ``i``-th controlled vehicle to enter)
belongs to schedule ``i // DRIVER_BLOCK``, drawn when its first driver enters."""
"""Acceleration (m/s2) below which a vehicle's braking counts as a hard-braking event."""


@dataclass(frozen=True)
class Control:
    """How the vehicles of one SUMO vehicle type are driven.

    Parameters
    ----------
    vtype : str
        SUMO vehicle-type id.
    model : {"idm", "idm+", "idmts"}
        The law.
    params : DriverParams, optional
        Fixed parameters (scalar fields, SI) of every vehicle of the type.
    population : str, Path or DriverPopulation, optional
        Population each vehicle's parameters are drawn from (exactly one of ``params`` and
        ``population``).
    """

    vtype: str
    model: str
    params: DriverParams | None = None
    population: str | Path | DriverPopulation | None = None

    def __post_init__(self) -> None:
        name = model_name(self.model)  # raises on an unknown model, naming it
        object.__setattr__(self, "model", name)
        if (self.params is None) == (self.population is None):
            raise ValueError(f"control {self.vtype!r}: give exactly one of params, population")
        if self.population is not None:
            pop = load_population(self.population)
            check_population(pop, name, where=f"control {self.vtype!r}")
            object.__setattr__(self, "population", pop)
        elif any(np.ndim(getattr(self.params, f)) for f in FIELDS):
            raise ValueError(f"control {self.vtype!r}: params must have scalar fields")

    def draw(self, rng: np.random.Generator) -> DriverParams:
        """Parameters of one new vehicle.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of the population draw.

        Returns
        -------
        DriverParams
            Scalar fields, SI.
        """
        if self.params is not None:
            return self.params
        return self.population.sample_one(rng)  # type: ignore[union-attr]


def parse_control(text: str) -> Control:
    """Parse ``VTYPE=MODEL:SOURCE``: a population (``car=idmts:ngsim_i80``, a name under
    ``configs/populations`` or a YAML path) or parameters (``car=idm:a=1.5,b=2,s0=2,v0=30,T=1.2``,
    SI; delta, gamma and capacity default as in ``DriverParams``).

    Parameters
    ----------
    text : str
        The specification.

    Returns
    -------
    Control

    Raises
    ------
    ValueError
        Naming the malformed part, the unknown model or the bad parameter.
    FileNotFoundError
        For an unknown population.
    """
    vtype, sep, rest = text.partition("=")
    model, sep2, source = rest.partition(":")
    if not sep or not sep2 or not vtype.strip() or not source.strip():
        raise ValueError(f"--control {text!r}: expected VTYPE=MODEL:SOURCE")
    vtype, model, source = vtype.strip(), model.strip().lower(), source.strip()
    if model not in MODEL_NAMES:
        raise ValueError(f"--control {text!r}: unknown model {model!r}; expected one of "
                         f"{list(MODEL_NAMES)}")
    if "=" in source:
        kw: dict[str, float] = {}
        for item in source.split(","):
            key, eq, value = item.partition("=")
            key = key.strip()
            if not eq or key not in FIELDS:
                raise ValueError(f"--control {text!r}: bad parameter {item!r}; expected "
                                 f"NAME=VALUE with NAME in {list(FIELDS)}")
            try:
                kw[key] = float(value)
            except ValueError:
                raise ValueError(f"--control {text!r}: {key}={value!r} is not a number") from None
        missing = [f for f in ("a", "b", "s0", "v0", "T") if f not in kw]
        if missing:
            raise ValueError(f"--control {text!r}: missing parameter(s) {missing}")
        try:
            params = DriverParams(**kw)
        except ValueError as exc:
            raise ValueError(f"--control {text!r}: {exc}") from None
        return Control(vtype, model, params=params)
    return Control(vtype, model, population=source)


@nb.njit(cache=True, error_model="numpy")
def control_step(slot, MODEL, A, B, S0, V0, TT, DL, GM, CAP, s, v, vl, dem, dt,
                 acc, reg, ts, v_new, v_prev):  # pragma: no cover - compiled
    """Accelerations of every controlled vehicle at t_k and their speeds at t_k+1 (one call).

    Parameters
    ----------
    slot : int64 array (n,)
        Driver slot of each vehicle (index into the parameter arrays).
    MODEL : int64 array
        Kernel model id of each slot (``kernel_model_id``).
    A, B, S0, V0, TT, DL, GM, CAP : float64 arrays
        Parameters of each slot, SI (``DriverParams`` fields).
    s, v, vl, dem : float64 arrays (n,)
        Gap (m; inf without a leader), speed (m/s), leader speed (m/s), secondary-task demand
        (units of nominal task capacity) of each vehicle.
    dt : float
        Step (s).
    acc, reg, ts, v_new, v_prev : arrays (n,)
        Out: acceleration (m/s2), regime id, task saturation (-), speed at t_k+1 (m/s), and the
        speed at t_k to give SUMO so that its mean-speed position update equals the ballistic
        one (v, or v^2 / (|acc| dt) for a vehicle that stops inside the step).
    """
    for i in range(slot.shape[0]):
        j = slot[i]
        a_i, r_i = law(MODEL[j], s[i], v[i], v[i] - vl[i], A[j], B[j], S0[j], V0[j], TT[j],
                       DL[j], GM[j], dem[i], CAP[j])
        acc[i] = a_i
        reg[i] = r_i
        ts[i] = task_saturation_scalar(max(s[i], 1e-9), max(v[i], 0.0), TT[j], dem[i], CAP[j])
        vn = v[i] + a_i * dt
        if vn < 0.0:
            v_new[i] = 0.0
            v_prev[i] = v[i] * v[i] / (max(-a_i, 1e-12) * dt)
        else:
            v_new[i] = vn
            v_prev[i] = v[i]


def backend_module(backend: str = "libsumo") -> Any:
    """The libsumo or TraCI module (same API).

    Parameters
    ----------
    backend : {"libsumo", "traci"}, default "libsumo"

    Returns
    -------
    module
    """
    if backend == "libsumo":
        import libsumo

        return libsumo
    if backend == "traci":
        import traci

        return traci
    raise ValueError(f"backend must be 'libsumo' or 'traci', got {backend!r}")


def sumo_args(net: str | Path | None = None,
              routes: str | Path | Sequence[str | Path] | None = None,
              sumocfg: str | Path | None = None, step_length: float = 0.1,
              end: float | None = None, extra: Iterable[str] = ()) -> list[str]:
    """Command line of a headless SUMO run with the ballistic position update.

    Parameters
    ----------
    net : str or Path, optional
        Network (.net.xml).
    routes : str, Path or sequence, optional
        Route file(s) (.rou.xml).
    sumocfg : str or Path, optional
        Configuration; ``net`` and ``routes`` override its files.
    step_length : float, default 0.1
        Step (s).
    end : float, optional
        End time (s).
    extra : iterable of str
        More SUMO options.

    Returns
    -------
    list of str
        Arguments, the first being the ``sumo`` executable.

    Raises
    ------
    FileNotFoundError
        Naming a missing input file.
    ValueError
        If neither a configuration nor a network is given.
    """
    from .scenarios import sumo_binary

    args = [sumo_binary("sumo")]
    if sumocfg is not None:
        args += ["-c", _existing(sumocfg, "--sumocfg")]
    elif net is None:
        raise ValueError("give a --sumocfg or a --net")
    if net is not None:
        args += ["-n", _existing(net, "--net")]
    if routes is not None:
        files = [routes] if isinstance(routes, (str, Path)) else list(routes)
        args += ["-r", ",".join(_existing(f, "--routes") for f in files)]
    args += ["--step-length", f"{step_length:g}", "--step-method.ballistic", "true",
             "--no-step-log", "true", "--no-warnings", "true", "--seed", "42"]
    if end is not None:
        args += ["--end", f"{end:g}"]
    return args + list(extra)


def _existing(path: str | Path, what: str) -> str:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{what}: no such file {str(path)!r}")
    return str(p)


class SumoSimulation:
    """A SUMO run in which the vehicles of the ``controls`` types follow the package's laws.

    Parameters
    ----------
    args : sequence of str
        SUMO command line (``sumo_args``); must use ``--step-method.ballistic``.
    controls : mapping or sequence of Control, optional
        The driven vehicle types; none: plain SUMO (same outputs, regime -1).
    distraction : mapping, str or DistractionSchedule, optional
        Secondary-task demand of the controlled drivers (``make_schedule``; "additive" mode),
        driver ``i`` being the ``i``-th controlled vehicle to enter; one copy of the schedule
        covers each block of ``DRIVER_BLOCK`` drivers (a fraction or "all" applies per block,
        indices count from the first driver).
    seed : int, default 0
        Seed of the parameter draws and of the schedule.
    speed_mode : int, optional
        SUMO speed mode of the controlled vehicles (``vehicle.setSpeedMode``); None keeps
        SUMO's (31: safe speed, accel, decel, right of way and red lights respected).
    lookahead : float, default 250
        Leader search distance (m); no leader within it is an infinite gap.
    exact_stop : bool, default True
        Land a vehicle that stops inside a step at the exact stopping point (see the module
        docstring).
    record : bool, default False
        Collect every vehicle's state after each step in ``frame`` (needed for FCD and the
        summary).
    backend : {"libsumo", "traci"}, default "libsumo"
    """

    def __init__(self, args: Sequence[str], controls: Mapping[str, Control] | Sequence[Control]
                 | None = None, distraction: Any = None, seed: int = 0,
                 speed_mode: int | None = None, lookahead: float = 250.0,
                 exact_stop: bool = True, record: bool = False, backend: str = "libsumo") -> None:
        if controls is None:
            controls = {}
        if not isinstance(controls, Mapping):
            controls = {c.vtype: c for c in controls}
        self.controls: dict[str, Control] = dict(controls)
        self.schedule: DistractionSchedule | None = None
        self.rng = np.random.default_rng(seed)
        self.seed = int(seed)
        self._blocks: dict[int, DistractionSchedule] = {}
        if distraction is not None:
            sched = make_schedule(distraction)
            if sched.switches:
                raise ValueError("distraction: only 'additive' mode is supported under SUMO")
            self.schedule = sched
        self.speed_mode = speed_mode
        self.lookahead = float(lookahead)
        self.exact_stop = bool(exact_stop)
        self.record = bool(record)
        self.ts = backend_module(backend)
        self.ts.start(list(args))
        self._tc = getattr(self.ts, "constants", self.ts)  # TraCI keeps them in .constants
        self.dt = float(self.ts.simulation.getDeltaT())
        raw = getattr(self.ts, "_libsumo", None)  # libsumo's SWIG functions: no wrapper call
        self._get_speed = getattr(raw, "vehicle_getSpeed", self.ts.vehicle.getSpeed)
        if raw is not None:
            self._get_leader = raw.vehicle_getLeader
        else:  # TraCI answers None where libsumo answers ("", -1)
            get = self.ts.vehicle.getLeader
            self._get_leader = lambda vid, dist: get(vid, dist) or ("", -1.0)
        self._set_speed = getattr(raw, "vehicle_setSpeed", self.ts.vehicle.setSpeed)
        self._check_types()
        n0 = 64
        self._P = {f: np.zeros(n0) for f in FIELDS}
        self._M = np.zeros(n0, dtype=np.int64)
        self.n_drivers = 0
        self.driver: dict[str, int] = {}     # controlled vehicle id -> driver slot
        self.vehicle_type: dict[str, str] = {}
        self.min_gap: dict[str, float] = {}
        self.x0: dict[str, float] = {}       # route position at entry (m)
        self.controlled: list[str] = []
        self._acc_prev: dict[str, float] = {}
        self._cmd: dict[str, float] = {}
        self.time = float(self.ts.simulation.getTime())
        self.last: dict[str, Any] = self._empty()
        self.frame: dict[str, Any] | None = None
        self.metrics = _Metrics()
        # recording subscribes every vehicle to what the records need; otherwise the
        # controlled vehicles' states are read by direct calls
        self._vars = [self._tc.VAR_SPEED, self._tc.VAR_LEADER, self._tc.VAR_DISTANCE,
                      self._tc.VAR_ACCELERATION, self._tc.VAR_LANE_ID]
        self._enter(self.ts.vehicle.getIDList())

    # -- setup --------------------------------------------------------------------------------
    def _check_types(self) -> None:
        known = set(self.ts.vehicletype.getIDList())
        # types defined in the route files but not yet loaded are known only once used: check
        # what SUMO reports now and again at each entry
        self._known_types = known
        if self.controls and known:
            unknown = [t for t in self.controls if t not in known]
            if unknown:
                self.close()
                raise ValueError(f"--control: unknown vehicle type(s) {unknown}; the scenario "
                                 f"has {sorted(known)}")

    def _empty(self) -> dict[str, Any]:
        return {"id": [], "acc": np.zeros(0), "regime": np.zeros(0, dtype=np.int64),
                "task_saturation": np.zeros(0), "demand": np.zeros(0), "gap": np.zeros(0),
                "speed": np.zeros(0)}

    def _new_driver(self, control: Control) -> int:
        j = self.n_drivers
        if j >= self._M.shape[0]:
            m = 2 * self._M.shape[0]
            self._M = np.resize(self._M, m)
            self._P = {f: np.resize(a, m) for f, a in self._P.items()}
        p = control.draw(self.rng)
        for f in FIELDS:
            self._P[f][j] = float(getattr(p, f))
        self._M[j] = kernel_model_id(control.model, float(p.gamma))
        self.n_drivers += 1
        return j

    def _enter(self, ids: Iterable[str]) -> None:
        veh = self.ts.vehicle
        lead = {self._tc.VAR_LEADER: self.lookahead}
        for vid in ids:
            vt = veh.getTypeID(vid)
            if self.record:
                veh.subscribe(vid, self._vars, parameters=lead)
            self.vehicle_type[vid] = vt
            self.min_gap[vid] = veh.getMinGap(vid)
            self.x0[vid] = veh.getLanePosition(vid) - veh.getDistance(vid)
            if vt in self.controls:
                self.driver[vid] = self._new_driver(self.controls[vt])
                self.controlled.append(vid)
                if self.speed_mode is not None:
                    veh.setSpeedMode(vid, int(self.speed_mode))

    def _leave(self, ids: Iterable[str]) -> None:
        gone = set(ids)
        if not gone:
            return
        for vid in gone:
            self.driver.pop(vid, None)
            self.vehicle_type.pop(vid, None)
            self.min_gap.pop(vid, None)
            self.x0.pop(vid, None)
            self._acc_prev.pop(vid, None)
        self.controlled = [v for v in self.controlled if v not in gone]

    # -- stepping -----------------------------------------------------------------------------
    def _block(self, b: int) -> DistractionSchedule:
        """The schedule of drivers ``b * DRIVER_BLOCK`` .. ``(b + 1) * DRIVER_BLOCK - 1``."""
        sched = self._blocks.get(b)
        if sched is None:
            sched = copy.deepcopy(self.schedule)
            drivers = sched.drivers
            if not isinstance(drivers, (str, float, np.floating)):  # indices: this block's
                lo = b * DRIVER_BLOCK
                sched.drivers = [int(i) - lo for i in drivers
                                 if lo <= int(i) < lo + DRIVER_BLOCK]
            sched.reset(DRIVER_BLOCK, np.random.default_rng([self.seed, 1, b]))
            self._blocks[b] = sched
        return sched

    def _demand(self, slot: np.ndarray) -> np.ndarray:
        """Secondary-task demand at t_k of the drivers in ``slot``."""
        dem = np.zeros(slot.shape[0])
        block = slot // DRIVER_BLOCK
        for b in np.unique(block).tolist():
            m = block == b
            dem[m] = self._block(b).demand(self.time)[slot[m] - b * DRIVER_BLOCK]
        for b in [b for b in self._blocks if b < block.min()]:
            del self._blocks[b]  # every driver of it has left
        return dem

    def _read_subscribed(self, res: Mapping[str, Mapping[int, Any]]
                         ) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """Controlled ids, speeds, gaps and leader speeds from the subscription results."""
        SP, LD = self._tc.VAR_SPEED, self._tc.VAR_LEADER
        ids = [v for v in self.controlled if v in res]
        n = len(ids)
        s = np.empty(n)
        v = np.empty(n)
        vl = np.empty(n)
        mg = self.min_gap
        for i, vid in enumerate(ids):
            r = res[vid]
            v[i] = vi = r[SP]
            lid, dist = r[LD] or ("", -1.0)
            if lid and lid in res:
                s[i] = dist + mg[vid]
                vl[i] = res[lid][SP]
            else:
                s[i] = math.inf
                vl[i] = vi
        return ids, s, v, vl

    def _read_direct(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """The same by direct calls (cheaper than subscriptions in libsumo: a subscription is
        evaluated and converted for every vehicle at every step)."""
        ids = self.controlled
        gs, gl, la = self._get_speed, self._get_leader, self.lookahead
        try:
            speeds = list(map(gs, ids))
            leaders = [gl(vid, la) for vid in ids]
        except Exception:  # noqa: BLE001 - a vehicle off the road (teleporting): skip it
            on = set(self.ts.vehicle.getIDList())
            ids = [vid for vid in ids if vid in on]
            speeds = list(map(gs, ids))
            leaders = [gl(vid, la) for vid in ids]
        n = len(ids)
        if not n:
            return [], np.zeros(0), np.zeros(0), np.zeros(0)
        lids, dists = zip(*leaders, strict=True)
        has = np.fromiter(map(bool, lids), dtype=bool, count=n)
        v = np.array(speeds)
        known = dict(zip(ids, speeds, strict=True))
        vl = np.fromiter(map(known.get, lids, repeat(math.nan)), dtype=float, count=n)
        for i in np.flatnonzero(has & np.isnan(vl)).tolist():  # a leader SUMO drives
            vl[i] = gs(lids[i])
        mg = np.fromiter(map(self.min_gap.__getitem__, ids), dtype=float, count=n)
        s = np.where(has, np.array(dists) + mg, math.inf)
        vl = np.where(has, vl, v)
        return ids, s, v, vl

    def step(self) -> None:
        """Drive the controlled vehicles from t_k to t_k+1 and advance SUMO one step."""
        ts = self.ts
        if self.record:
            res = ts.vehicle.getAllSubscriptionResults()
            self._record(res)
            ids, s, v, vl = self._read_subscribed(res)
        else:
            ids, s, v, vl = self._read_direct()
        n = len(ids)
        if n:
            slot = np.array(list(map(self.driver.__getitem__, ids)), dtype=np.int64)
            if self.record:
                cmd = np.fromiter((self._cmd.get(vid, np.nan) for vid in ids), float, count=n)
                known = ~np.isnan(cmd)
                self.metrics.commanded += int(known.sum())
                self.metrics.clipped += int(np.sum(np.abs(cmd[known] - v[known]) > 1e-9))
            dem = self._demand(slot) if self.schedule is not None else np.zeros(n)
            acc = np.empty(n)
            reg = np.empty(n, dtype=np.int64)
            tsat = np.empty(n)
            v_new = np.empty(n)
            v_prev = np.empty(n)
            P = self._P
            control_step(slot, self._M, P["a"], P["b"], P["s0"], P["v0"], P["T"], P["delta"],
                         P["gamma"], P["capacity"], s, v, vl, dem, self.dt,
                         acc, reg, tsat, v_new, v_prev)
            for _ in map(self._set_speed, ids, v_new.tolist()):
                pass
            if self.exact_stop:
                for i in np.flatnonzero(v_prev != v).tolist():
                    ts.vehicle.setPreviousSpeed(ids[i], float(v_prev[i]))
            if self.record:
                self._cmd = dict(zip(ids, v_new.tolist(), strict=True))
            self.last = {"id": ids, "acc": acc, "regime": reg,
                         "task_saturation": tsat, "demand": dem, "gap": s, "speed": v}
        else:
            self.last = self._empty()
        if self.record:
            self._attach_regimes()
        ts.simulationStep()
        self.time = float(ts.simulation.getTime())
        self._leave(ts.simulation.getArrivedIDList())
        departed = ts.simulation.getDepartedIDList()
        if departed and self.controls:
            for vt in {ts.vehicle.getTypeID(v) for v in departed}:
                self._known_types.add(vt)
        self._enter(departed)

    def run(self, end: float, fcd: Any = None) -> dict[str, Any]:
        """Step until ``end`` (or until no vehicle is left or expected).

        Parameters
        ----------
        end : float
            End time (s).
        fcd : callable, optional
            Called with each recorded frame (needs ``record=True``).

        Returns
        -------
        dict
            The summary (``summary``).
        """
        if fcd is not None and not self.record:
            raise ValueError("fcd needs a SumoSimulation made with record=True")
        while self.time < end - 1e-9:
            if self.ts.simulation.getMinExpectedNumber() <= 0:
                break
            self.step()
            if fcd is not None and self.frame is not None:
                fcd(self.frame)
        return self.summary()

    def driver_state(self) -> dict[str, Any]:
        """The controlled vehicles' state at the last step's t_k.

        Returns
        -------
        dict
            ``id`` (list of str) and arrays in its order: ``acc`` (m/s2), ``regime`` (id;
            ``REGIME_NAMES``), ``task_saturation`` (-), ``demand`` (units of nominal task
            capacity), ``gap`` (m), ``speed`` (m/s).
        """
        return self.last

    def params_of(self, vehicle_id: str) -> DriverParams:
        """Parameters of a controlled vehicle now on the road.

        Parameters
        ----------
        vehicle_id : str

        Returns
        -------
        DriverParams
            Scalar fields, SI.
        """
        j = self.driver[vehicle_id]
        return DriverParams(**{f: float(self._P[f][j]) for f in FIELDS})

    # -- records ------------------------------------------------------------------------------
    def _record(self, res: Mapping[str, Mapping[int, Any]]) -> None:
        SP, LD, DI, AC, LA = (self._tc.VAR_SPEED, self._tc.VAR_LEADER, self._tc.VAR_DISTANCE,
                              self._tc.VAR_ACCELERATION, self._tc.VAR_LANE_ID)
        ids = [vid for vid in res if vid in self.vehicle_type]
        n = len(ids)
        x = np.empty(n)
        v = np.empty(n)
        gap = np.full(n, np.nan)
        vl = np.full(n, np.nan)
        acc = np.empty(n)
        lane = []
        for i, vid in enumerate(ids):
            r = res[vid]
            x[i] = self.x0.get(vid, 0.0) + r[DI]
            v[i] = r[SP]
            acc[i] = r[AC]
            lane.append(r[LA])
            lid, dist = r[LD] or ("", -1.0)
            if lid and lid in res:
                gap[i] = dist + self.min_gap.get(vid, 0.0)
                vl[i] = res[lid][SP]
        self.frame = {"t": self.time, "id": ids, "x": x, "v": v, "gap": gap, "lane": lane,
                      "acc": acc, "leader_v": vl}
        self.metrics.add(self.time, ids, v, gap, vl, acc, self._acc_prev)

    def _attach_regimes(self) -> None:
        """Regime and task saturation of the frame's controlled vehicles (after the law)."""
        if self.frame is None:
            return
        pos = {vid: i for i, vid in enumerate(self.frame["id"])}
        n = len(pos)
        reg = np.full(n, -1, dtype=np.int64)
        tsat = np.full(n, np.nan)
        for vid, r, t in zip(self.last["id"], self.last["regime"], self.last["task_saturation"],
                             strict=True):
            i = pos.get(vid)
            if i is not None:
                reg[i] = r
                tsat[i] = t
        self.frame["regime"] = reg
        self.frame["task_saturation"] = tsat
        self.metrics.add_regimes(self.last["regime"])

    def summary(self) -> dict[str, Any]:
        """Flow, mean speed, hard braking, minimum TTC and regime shares of the recorded steps.

        Returns
        -------
        dict
            ``duration`` (s), ``vehicles`` (entered, count), ``arrived`` (count), ``flow``
            (arrivals per hour, veh/h), ``mean_speed`` (m/s), ``hard_braking`` (events: a
            vehicle's acceleration falling below ``HARD_BRAKING``), ``min_ttc`` (s; inf when
            nobody closes in), ``share_fdr`` / ``share_cfr`` / ``share_bar`` (of controlled
            vehicle-steps), ``clipped`` (share of controlled vehicle-steps whose commanded speed
            SUMO's speed-mode checks changed), ``controlled`` (vehicles driven by the laws,
            count).
        """
        out = self.metrics.summary()
        out["controlled"] = self.n_drivers
        return out

    def close(self) -> None:
        """End the SUMO run (safe to call twice)."""
        try:  # libsumo keeps subscriptions across runs: drop ours
            for vid in list(self.vehicle_type) if self.record else ():
                self.ts.vehicle.unsubscribe(vid)
        except Exception:  # noqa: BLE001 - already closed
            pass
        self.vehicle_type = {}
        try:
            self.ts.close()
        except Exception:  # noqa: BLE001 - already closed
            pass

    def __enter__(self) -> SumoSimulation:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _Metrics:
    """Running sums of the summary."""

    def __init__(self) -> None:
        self.t0: float | None = None
        self.t1 = 0.0
        self.seen: set[str] = set()
        self.speed_sum = 0.0
        self.samples = 0
        self.hard = 0
        self.min_ttc = math.inf
        self.regimes = np.zeros(len(REGIME_NAMES), dtype=np.int64)
        self.prev_ids: set[str] = set()
        self.arrived = 0
        self.commanded = 0
        self.clipped = 0

    def add(self, t: float, ids: list[str], v: np.ndarray, gap: np.ndarray, vl: np.ndarray,
            acc: np.ndarray, acc_prev: dict[str, float]) -> None:
        if self.t0 is None:
            self.t0 = t
        self.t1 = t
        now = set(ids)
        self.arrived += len(self.prev_ids - now)
        self.prev_ids = now
        self.seen |= now
        self.speed_sum += float(v.sum())
        self.samples += len(ids)
        closing = (v - vl) > 1e-9
        if np.any(closing):
            self.min_ttc = min(self.min_ttc, float(np.min(gap[closing] / (v - vl)[closing])))
        hard = acc < HARD_BRAKING
        for vid, h in zip(ids, hard.tolist(), strict=True):
            if h and acc_prev.get(vid, 0.0) >= HARD_BRAKING:
                self.hard += 1
        for vid, a in zip(ids, acc.tolist(), strict=True):
            acc_prev[vid] = a

    def add_regimes(self, reg: np.ndarray) -> None:
        if len(reg):
            self.regimes += np.bincount(reg, minlength=len(REGIME_NAMES))[:len(REGIME_NAMES)]

    def summary(self) -> dict[str, Any]:
        dur = 0.0 if self.t0 is None else self.t1 - self.t0
        tot = int(self.regimes.sum())
        out: dict[str, Any] = {
            "duration": dur, "vehicles": len(self.seen), "arrived": self.arrived,
            "flow": self.arrived / dur * 3600.0 if dur > 0 else 0.0,
            "mean_speed": self.speed_sum / self.samples if self.samples else float("nan"),
            "hard_braking": self.hard, "min_ttc": self.min_ttc,
            "clipped": self.clipped / self.commanded if self.commanded else 0.0,
        }
        for k, name in enumerate(REGIME_NAMES):
            out[f"share_{name.lower()}"] = float(self.regimes[k] / tot) if tot else 0.0
        return out
