"""Vehicles of chosen SUMO types driven by the package's laws through libsumo (or TraCI).

Each step (``SumoSimulation.step``):

1. vehicles that entered get subscribed when recording FCD (speed, odometer, acceleration,
   lane, leader); those of a controlled type get a driver (``DriverParams`` from a population
   or fixed parameters) and, if a task is to impair them, a perception state; those that left
   are dropped;
2. the controlled vehicles' speeds and leaders at t_k come from direct libsumo calls (also
   when recording: a subscription answers for a vehicle only from the step after it entered),
   the summary takes them as they are, and ONE compiled call (``couple_step``, a numba loop
   over the vehicles) assembles gaps and leader speeds, lets impaired drivers perceive their
   stimulus (``idmts_env.sim.perception.perceive``) and calls ``idmts_env.models.law`` for
   every acceleration, regime and task saturation;
3. the speeds at t_k+1, v + acc dt (the package's ballistic scheme), go back with
   ``vehicle.setSpeed``; with ``--step-method.ballistic`` SUMO then moves each vehicle by
   (v + v_new) dt / 2 = v dt + acc dt^2 / 2, which is ``idmts_env.sim.integrator.ballistic``.
   A vehicle that stops inside the step (v + acc dt < 0) stops at the exact stopping point
   v^2 / (2 |acc|): its speed at t_k is set to v^2 / (|acc| dt) with
   ``vehicle.setPreviousSpeed`` before the step, so that SUMO's mean-speed update lands there;
4. ``simulationStep``.

The law decides: the controlled vehicles run under ``LAW_SPEED_MODE`` (SUMO's right of way
and red-light backstop, none of the checks of the type's own car-following model), and what
SUMO's safe speed did enters the law itself: the lane's speed limit caps v0 (and a slower lane
ahead, a turn or the road beyond a junction, caps it so that the free-road term slows the
driver to that limit braking at most at b, ``_slow_cap``), a light the driver must stop for, a
minor link or a turn's internal stop with a foe coming, the end of a lane it must leave and a
``<stop>`` of its route are standing virtual leaders, a neighbour SUMO's lane-change model asks
it to let in is a moving one, and braking is capped at the type's ``emergencyDecel``. Lane
changes stay SUMO's (LC2013 or SL2015, with the vehicle type's own car-following model in its
gap checks), judged by each vehicle's driver: its parameters become the vehicle's ``accel``,
``decel``, ``tau``, ``minGap`` and ``maxSpeed`` when SUMO loads it.
"""

from __future__ import annotations

import copy
import math
import time as _time
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import repeat
from operator import itemgetter
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from ..distraction import DistractionSchedule, make_schedule
from ..impairment import TaskImpairments, impairment_from_config
from ..models.laws import (
    FREE_ROAD_EXPONENT,
    MODEL_NAMES,
    REGIME_NAMES,
    kernel_model_id,
    law,
    law_acceleration,
    model_name,
    task_saturation_scalar,
)
from ..models.params import FIELDS, DriverParams
from ..population import DriverPopulation, check_population, load_population
from ..safety import HARD_BRAKING, regime_shares
from ..sim.perception import MEM_WIDTH, PerceptionPlan, history_length, perceive

DRIVER_BLOCK = 256
"""Drivers per distraction schedule: driver ``i`` (the ``i``-th controlled vehicle SUMO loads)
belongs to schedule ``i // DRIVER_BLOCK``, drawn when its first driver enters."""
DRAW_BATCH = 64
"""Drivers of a population drawn at once (``numpy.random.default_rng(seed)``, in entry order)."""
PERCEPTION_STREAM = 2
"""The glance durations and perception errors of drivers ``b * DRIVER_BLOCK`` ..
``(b + 1) * DRIVER_BLOCK - 1`` come from one ``idmts_env.sim.perception.PerceptionPlan`` of
``DRIVER_BLOCK`` rows (driver ``i`` is row ``i % DRIVER_BLOCK``) drawing from
``numpy.random.default_rng([seed, PERCEPTION_STREAM, b])``, made with the block's schedule and
stepped at every step one of its drivers is on the road (the schedules use stream 1)."""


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
    impairment : optional
        How the distraction schedule's tasks impair these drivers while they last (any value
        ``idmts_env.impairment.impairment_from_config`` reads: ``"default"`` for
        ``TASK_IMPAIRMENTS``, a task kind, a mapping); None: the simulation's ``impairment``,
        else the population's, else none; False: none.
    """

    vtype: str
    model: str
    params: DriverParams | None = None
    population: str | Path | DriverPopulation | None = None
    impairment: Any = None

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
        if self.impairment is not None and self.impairment is not False:
            object.__setattr__(self, "impairment", impairment_from_config(
                self.impairment, f"control {self.vtype!r}: impairment"))

    def task_impairments(self, default: TaskImpairments | None = None
                         ) -> TaskImpairments | None:
        """How tasks impair this type's drivers.

        Parameters
        ----------
        default : TaskImpairments, optional
            The simulation-wide impairment, used when the control sets none.

        Returns
        -------
        TaskImpairments or None
            None: the drivers perceive the true stimulus.
        """
        if self.impairment is False:
            return None
        if self.impairment is not None:
            return self.impairment
        if default is not None:
            return default
        if isinstance(self.population, DriverPopulation):
            return self.population.impairment
        return None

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


IDMTS_ONLY: tuple[str, ...] = ("delta", "gamma", "capacity")
"""Parameters only the IDMTS law reads (``--control`` rejects them for idm and idm+)."""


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
            if key in kw:
                raise ValueError(f"--control {text!r}: parameter {key!r} given twice")
            if key in IDMTS_ONLY and model != "idmts":
                raise ValueError(f"--control {text!r}: {key!r} is a parameter of idmts; "
                                 f"model {model!r} does not use it")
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


@nb.njit(cache=True, inline="always", error_model="numpy")
def _act(i, j, ps, pv, pdv, v, MODEL, A, B, S0, V0, TT, DL, GM, CAP, dem, dt,
         acc, reg, ts, v_new, v_prev):  # pragma: no cover - compiled
    """Law of vehicle ``i`` (driver slot ``j``) on the stimulus (ps, pv, pdv) it acts on, and its
    speeds for SUMO from its true speed ``v`` (see ``control_step``)."""
    a_i, r_i = law(MODEL[j], ps, pv, pdv, A[j], B[j], S0[j], V0[j], TT[j], DL[j], GM[j], dem[i],
                   CAP[j])
    acc[i] = a_i
    reg[i] = r_i
    ts[i] = task_saturation_scalar(max(ps, 1e-9), max(pv, 0.0), TT[j], dem[i], CAP[j])
    vn = v + a_i * dt
    if vn < 0.0:
        v_new[i] = 0.0
        v_prev[i] = v * v / (max(-a_i, 1e-12) * dt)
    else:
        v_new[i] = vn
        v_prev[i] = v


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
        _act(i, slot[i], s[i], v[i], v[i] - vl[i], v[i], MODEL, A, B, S0, V0, TT, DL, GM, CAP,
             dem, dt, acc, reg, ts, v_new, v_prev)


_FIRST, _SECOND = itemgetter(0), itemgetter(1)
LAW_SPEED_MODE = 24
"""Default SUMO speed mode of the controlled vehicles: right of way at intersections (bit 3)
and the hard brake for a red light (bit 4) kept, SUMO's safe speed, acceleration and
deceleration checks off (bits 0-2), so that the law decides and SUMO's own car-following model
never overrides it; the red light enters the law itself (``traffic_lights``)."""
STOP_STATES = "rRuyY"
"""Signal states a driver stops for (red, red-yellow; yellow when it can stop at b)."""

NO_LEADER = -2
"""Leader index of a vehicle without a leader within the lookahead (``couple_step``)."""
OTHER_LEADER = -1
"""Leader index of a vehicle whose leader is not a controlled vehicle (``couple_step``)."""


LCA_LEFT, LCA_RIGHT = 1 << 1, 1 << 2
"""SUMO's lane-change state bits (``vehicle.getLaneChangeState``): wants to change left,
right."""
LCA_STRATEGIC = 1 << 3
"""SUMO's lane-change state bit of a change the vehicle's route needs."""
LCA_BLOCKED = (1 << 9) | (1 << 10) | (1 << 11) | (1 << 12)
"""SUMO's lane-change state bits of a wanted change blocked by a leader or follower on the left
or right."""
LCA_AMBLOCKINGFOLLOWER = 1 << 17
"""SUMO's lane-change state bit of a vehicle asked by a neighbour that wants to change in front
of it to let it in (LC2013 and SL2015 ``informFollower``)."""
LANE_CHANGE_POLL = 0.5
"""How often each controlled vehicle's lane-change state is read when it is not being asked
to let a neighbour in (s): about a driver's reaction time, at a fifth of the cost of reading
it every 0.1 s step; a vehicle being asked is read every step until the request ends."""

LANE_CHANGE_SAFETY_POLL = 1.0
"""How often each controlled vehicle's neighbours are checked for ``lane_change_safety``, and
how long a vehicle found unsafe to change is held in its lane (s): the interval at which
highway-env's ``IDMVehicle`` takes its MOBIL decisions (``LANE_CHANGE_DELAY``)."""


def _slow_cap(v: float, vn: float, d: float, a: float, b: float) -> float:
    """The desired speed (m/s) that makes the free-road term a (1 - (v/v0)^4) slow a driver
    at speed ``v`` to a lower limit ``vn`` reached in ``d`` m, braking at most at b: on the
    profile w = sqrt(vn^2 + 2 b d) that reaches vn braking at b, w (1 + b/a)^(-1/4) (the v0 at
    which the term brakes at b there); on the last metres, where that falls below vn, the v0
    at which it brakes at the deceleration still needed, (v^2 - vn^2) / (2 d), at most b."""
    k = -1.0 / FREE_ROAD_EXPONENT
    cap = math.sqrt(vn * vn + 2.0 * b * d) * (1.0 + b / a) ** k
    if cap >= vn:
        return cap
    if v <= vn:
        return vn
    need = (v * v - vn * vn) / (2.0 * d) if d > 0.0 else b
    return v * (1.0 + min(need, b) / a) ** k


def _either(states: tuple[int, int]) -> int:
    """The bits of a vehicle's lane-change states to the right and to the left together."""
    return states[0] | states[1]


def _stand(i: int, g: float, li: np.ndarray, dist: np.ndarray, vx: np.ndarray,
           speed: float = 0.0) -> bool:
    """Make an obstacle at ``vehicle.getLeader`` distance ``g`` (m), moving at ``speed`` (m/s;
    standing by default), vehicle i's leader where it is nearer than the vehicle ahead (in
    place); whether it is."""
    if li[i] != NO_LEADER and g >= dist[i]:
        return False
    li[i] = OTHER_LEADER
    dist[i] = g
    vx[i] = speed
    return True


@nb.njit(cache=True, error_model="numpy")
def couple_step(slot, li, dist, mg, vx, v, MODEL, A, B, S0, V0, TT, DL, GM, CAP, dem, dt,
                prow, pk, pin, glance, xi, hist, mem,
                s, vl, acc, reg, ts, v_new, v_prev):  # pragma: no cover - compiled
    """``control_step`` from libsumo's raw leader answers, with impaired drivers (one call).

    Parameters
    ----------
    slot : int64 array (n,)
        Driver slot of each vehicle.
    li : int64 array (n,)
        Index of each vehicle's leader among the n (``OTHER_LEADER``: a vehicle SUMO drives,
        whose speed is ``vx``; ``NO_LEADER``: none within the lookahead).
    dist, mg : float64 arrays (n,)
        ``vehicle.getLeader``'s distance (m) and the vehicle's ``minGap`` (m): the gap is their
        sum.
    vx : float64 array (n,)
        Speed of a leader SUMO drives (m/s; read where ``li`` is ``OTHER_LEADER``).
    v : float64 array (n,)
        Speeds at t_k (m/s).
    MODEL, A, B, S0, V0, TT, DL, GM, CAP, dem, dt
        As in ``control_step``.
    prow : int64 array (n,)
        Perception row of each vehicle (-1: it perceives the true stimulus).
    pk : int64 array
        Steps recorded so far in each perception row (advanced here).
    pin, glance, xi, hist, mem : arrays
        Perception inputs of this step and perception state, by row
        (``idmts_env.sim.perception.perceive``).
    s, vl, acc, reg, ts, v_new, v_prev : arrays (n,)
        Out: true gap (m; inf without a leader), leader speed (m/s), then as in
        ``control_step`` (regime and task saturation of the perceived stimulus).
    """
    for i in range(slot.shape[0]):
        l_i = li[i]
        if l_i == NO_LEADER:
            s_i = np.inf
            vl_i = v[i]
        else:
            s_i = dist[i] + mg[i]
            vl_i = v[l_i] if l_i >= 0 else vx[i]
        s[i] = s_i
        vl[i] = vl_i
        r = prow[i]
        if r >= 0:
            ps, pv, pdv = perceive(r, pk[r], s_i, v[i], v[i] - vl_i, pin, glance, xi, hist, mem)
            pk[r] += 1
        else:
            ps, pv, pdv = s_i, v[i], v[i] - vl_i
        _act(i, slot[i], ps, pv, pdv, v[i], MODEL, A, B, S0, V0, TT, DL, GM, CAP, dem, dt,
             acc, reg, ts, v_new, v_prev)


@nb.njit(cache=True, error_model="numpy")
def measure_step(li, dist, mg, vx, v, acc, keys, below,
                 threshold):  # pragma: no cover - compiled
    """One step's safety measures of vehicles on the road, as ``idmts_env.safety`` defines
    them (``min_time_to_collision``, ``HardBrakingEvents``), in one compiled call.

    Parameters
    ----------
    li, dist, mg, vx, v : arrays (n,)
        As in ``couple_step`` (real leaders only); a vehicle with v < 0 (teleporting) is left
        out.
    acc : float64 array (n,)
        Applied accelerations (m/s2).
    keys : int64 array (n,)
        Each vehicle's index into ``below``.
    below : bool array
        Whether each vehicle's acceleration was below ``threshold`` at its last frame
        (updated in place).
    threshold : float
        Hard-braking threshold (m/s2, <= 0).

    Returns
    -------
    speed_sum : float
        Sum of the speeds (m/s).
    count : int
        Vehicles counted.
    min_ttc : float
        Smallest gap / closing speed over the followers closing in (s; inf if none).
    events : int
        Hard-braking events starting in this step.
    """
    speed_sum = 0.0
    count = 0
    min_ttc = np.inf
    events = 0
    for i in range(v.shape[0]):
        vi = v[i]
        if not vi >= 0.0:
            continue
        speed_sum += vi
        count += 1
        l_i = li[i]
        if l_i != NO_LEADER:
            dv = vi - (v[l_i] if l_i >= 0 else vx[i])
            if dv > 1e-9:
                min_ttc = min(min_ttc, max(dist[i] + mg[i], 0.0) / dv)
        k = keys[i]
        hard = acc[i] < threshold
        if hard and not below[k]:
            events += 1
        below[k] = hard
    return speed_sum, count, min_ttc, events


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

    SUMO's warnings (emergency braking, collisions, teleports) are not silenced: they go to
    the standard error, or to a file with ``extra=["--error-log", PATH]``. A collision is a
    physical overlap (``--collision.mingap-factor 0``): SUMO's default counts any gap below
    the follower type's ``minGap`` as one and removes the vehicle, although the package's
    drivers keep their own ``s0``, which may be smaller. Collisions inside junctions are
    counted too (``--collision.check-junctions``, off in SUMO by default).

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
             "--no-step-log", "true", "--collision.mingap-factor", "0",
             "--collision.check-junctions", "true", "--seed", "42"]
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
        driver ``i`` being the ``i``-th controlled vehicle SUMO loads; one copy of the schedule
        covers each block of ``DRIVER_BLOCK`` drivers (a fraction or "all" applies per block,
        indices count from the first driver).
    seed : int, default 0
        Seed of the parameter draws, of the schedule and of the impairments.
    speed_mode : int, optional
        SUMO speed mode of the controlled vehicles (``vehicle.setSpeedMode``); None:
        ``LAW_SPEED_MODE`` (24: right of way and the red-light backstop, no check of SUMO's
        own car-following model). SUMO's default, 31, lets the vehicle type's own model cap
        every command.
    lookahead : float, default 250
        Leader search distance (m); no leader within it is an infinite gap.
    exact_stop : bool, default True
        Land a vehicle that stops inside a step at the exact stopping point (see the module
        docstring).
    record : bool, default False
        Collect every vehicle's state after each step in ``frame`` (for FCD; subscribes every
        vehicle). The summary is kept either way, from the law's inputs and direct reads, and
        the dynamics do not depend on it.
    backend : {"libsumo", "traci"}, default "libsumo"
    traffic_lights : bool, default True
        A red or red-yellow light ahead within ``lookahead``, or a yellow one the driver can
        stop for at its b or cannot pass before it turns red, is a standing virtual leader
        at the stop line
        (``vehicle.getNextTLS``), so that the law itself stops for it (Treiber & Kesting
        2013, ch. 11) whatever the speed mode.
    entry_speed : bool, default True
        Lower the speed SUMO inserts a controlled vehicle at (``departSpeed``, judged by the
        vehicle type's own model) to the highest its own driver accepts behind its leader
        (the law's acceleration at least -b), so that a driver is not made to brake hard by
        where SUMO put it.
    lane_ends : bool, default True
        The end of a lane without a successor, on a vehicle's way when its route goes on
        (an acceleration lane), is a standing virtual leader, so that the law stops before
        it while the lane-change model looks for a gap.
    slow_links : bool, default True
        Where the next lane on a vehicle's way (a turn's internal lane, or the lane beyond
        the junction) is slower than its own, cap its driver's v0 so that the free-road term
        slows it to that limit v_n (times its ``speedFactor``) by then, braking at most at b
        (``_slow_cap``: on the profile sqrt(v_n^2 + 2 b d) that reaches v_n braking at b, the
        v0 at which the term brakes at b), as SUMO's own drivers slow down before a slower
        lane. Counted as ``slow_link_steps``.
    warmup : float, default 0
        Seconds from the start that the summary's ``flow`` leaves out (the road filling up):
        ``flow`` counts the arrivals after it, per hour of the run after it.
    lane_change_requests : bool, default True
        Honour the requests of SUMO's lane-change model to let a neighbour in: a controlled
        vehicle asked by a neighbour that wants to change in front of it
        (``LCA_AMBLOCKINGFOLLOWER``) takes that neighbour as its leader, at its gap and speed,
        where the driver can do so braking at most at b (its law's acceleration behind it at
        least -b; else the neighbour waits for the next gap, as SUMO's own drivers decide);
        each vehicle's state is read every ``LANE_CHANGE_POLL`` seconds, and every step while
        it is asked. Counted as ``lane_change_yields``.
    minor_links : bool, default True
        At a link without priority (a turn across oncoming traffic at a green light, a minor
        road) whose foe SUMO reports approaching (``vehicle.getNextLinks``), the stop line is
        a standing leader while the driver can still stop there at b, as SUMO's own drivers
        yield. Under the law's speed mode SUMO's right-of-way check alone let such vehicles
        enter in front of foes: collisions inside the junctions of the city grids
        (``experiments/sumo/grid_agreement.md``). Counted as ``minor_link_stops``.
    own_lane_change_requests : bool, default False
        Honour the lane-change model's requests of a vehicle to itself: while a controlled
        vehicle is blocked in a change its route needs (``LCA_STRATEGIC`` and a
        ``LCA_BLOCKED_*`` bit, read as for ``lane_change_requests``), its speed is at most the
        one SUMO would give it (``getSpeedWithoutTraCI``, one step old; its type's
        car-following model with LC2013's adjustments to reach a gap). Counted as
        ``own_request_steps``. Off by default: at the on-ramp of
        ``experiments/sumo/merge_agreement.md`` it moves the law away from SUMO's own IDM.
    lane_change_safety : bool, default True
        Hold a controlled vehicle in its lane where a change would make its own law brake
        harder than b (and than it brakes now) behind the leader on the target lane, or a
        controlled follower there brake so behind it, unless its route needs the change
        (MOBIL's safety criterion, with the laws): SUMO's lane-change model accepts a gap by
        the secure gap of the type's car-following model, about nil behind a faster leader,
        while the IDMTS law brakes at a short time headway whatever the closing speed. Each
        vehicle's neighbours are read every ``LANE_CHANGE_SAFETY_POLL`` s
        (``vehicle.getNeighbors``) and a vehicle held stays in its lane until its next read
        (``vehicle.changeLane`` to its own lane). Counted as ``lane_change_holds``; nothing
        is read on a network without a lane beside another.
    stops : bool, default True
        A ``<stop>`` of a controlled vehicle's route ahead within ``lookahead`` is a standing
        virtual leader placed so that the law halts the vehicle's front inside the stop's
        range (``vehicle.getStops``), where SUMO then holds it for the stop's duration;
        without it the law, which commands every speed, drives through the stop (SUMO does
        not stop a vehicle whose speed is set) and SUMO brakes it to an emergency stop at the
        end of its route or lane.
    driver_to_sumo : bool, default True
        Give each controlled vehicle its driver's a, b, T, s0 and v0 as SUMO's ``accel``,
        ``decel``, ``tau``, ``minGap`` and ``maxSpeed`` when SUMO loads it (a vehicle of a
        route file before it departs, a flow's in the step it departs), so that SUMO's
        insertion, lane-change gap checks and spacing judge the vehicle by its driver rather
        than by its type (``accel`` and ``decel`` stay the type's under a speed mode that
        bounds the command by them, bits 1 and 2; ``emergencyDecel`` stays the type's).
    speed_limits : bool, default True
        Cap each driver's desired speed v0 by the speed its lane allows it
        (``vehicle.getAllowedSpeed``: the lane's limit times the vehicle's ``speedFactor``),
        so that the law itself obeys speed limits whatever the speed mode.
    impairment : optional
        How the schedule's tasks impair the controlled drivers while they last
        (``idmts_env.impairment.impairment_from_config``: ``"default"``, a task kind or a
        mapping); a ``Control``'s own ``impairment`` overrides it, and without either a
        population's ``impairment:`` applies. Each impaired driver perceives through
        ``idmts_env.sim.perception.perceive`` (reaction delay, glances away, perception
        errors) with its own perception state (``PERCEPTION_STREAM``). Needs
        ``distraction``.

    Attributes
    ----------
    sumo_seconds : float
        Time spent inside SUMO's ``simulationStep`` so far (s): CPU time of this process with
        libsumo (robust to other load on the machine), wall-clock time with TraCI (SUMO runs in
        its own process).
    """

    def __init__(self, args: Sequence[str], controls: Mapping[str, Control] | Sequence[Control]
                 | None = None, distraction: Any = None, seed: int = 0,
                 speed_mode: int | None = None, lookahead: float = 250.0,
                 exact_stop: bool = True, record: bool = False, backend: str = "libsumo",
                 impairment: Any = None, speed_limits: bool = True,
                 traffic_lights: bool = True, lane_ends: bool = True,
                 driver_to_sumo: bool = True, entry_speed: bool = True,
                 stops: bool = True, lane_change_requests: bool = True,
                 own_lane_change_requests: bool = False, minor_links: bool = True,
                 warmup: float = 0.0, slow_links: bool = True,
                 lane_change_safety: bool = True) -> None:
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
        self.impairment = impairment_from_config(impairment, "impairment")
        if self.schedule is None and (self.impairment is not None or any(
                c.impairment not in (None, False) for c in self.controls.values())):
            raise ValueError("impairment acts while a secondary task lasts: give a distraction "
                             "schedule (distraction=..., --distraction)")
        self._impair: dict[str, TaskImpairments | None] = {}
        if self.schedule is not None:
            for vt, c in self.controls.items():
                timp = c.task_impairments(self.impairment)
                self._impair[vt] = timp if timp is not None and (
                    timp.other is not None or timp.by_task) else None
        self.speed_mode = speed_mode
        self.lookahead = float(lookahead)
        self.exact_stop = bool(exact_stop)
        self.speed_limits = bool(speed_limits)
        self.traffic_lights = bool(traffic_lights)
        self.lane_ends = bool(lane_ends)
        self.stops = bool(stops)
        self._stopping: set[str] = set()      # controlled vehicles with a <stop> ahead
        self.lane_change_requests = bool(lane_change_requests)
        self.slow_links = bool(slow_links)
        self._asked: set[str] = set()         # controlled vehicles asked to let one in
        self._blocked: set[str] = set()       # controlled vehicles blocked in a needed change
        self.own_lane_change_requests = bool(own_lane_change_requests)
        self.minor_links = bool(minor_links)
        self.lane_change_safety = bool(lane_change_safety)
        self._lc_states: dict[str, tuple[int, int]] = {}  # the last poll: vehicle -> (right, left)
        self._steps = 0
        self.driver_to_sumo = bool(driver_to_sumo)
        self.entry_speed = bool(entry_speed)
        self.record = bool(record)
        self.ts = backend_module(backend)
        self.ts.start(list(args))
        self._tc = getattr(self.ts, "constants", self.ts)  # TraCI keeps them in .constants
        self.dt = float(self.ts.simulation.getDeltaT())
        raw = getattr(self.ts, "_libsumo", None)  # libsumo's SWIG functions: no wrapper call
        self._get_speed = getattr(raw, "vehicle_getSpeed", self.ts.vehicle.getSpeed)
        self._get_allowed = getattr(raw, "vehicle_getAllowedSpeed",
                                    self.ts.vehicle.getAllowedSpeed)
        if raw is not None:
            self._get_leader = raw.vehicle_getLeader
        else:  # TraCI answers None where libsumo answers ("", -1)
            get = self.ts.vehicle.getLeader
            self._get_leader = lambda vid, dist: get(vid, dist) or ("", -1.0)
        self._set_speed = getattr(raw, "vehicle_setSpeed", self.ts.vehicle.setSpeed)
        self._get_tls = self.ts.vehicle.getNextTLS
        self._get_lc_state = getattr(raw, "vehicle_getLaneChangeState",
                                     self.ts.vehicle.getLaneChangeState)
        self._get_lane = getattr(raw, "vehicle_getLaneID", self.ts.vehicle.getLaneID)
        self._get_neighbors = getattr(raw, "vehicle_getNeighbors",
                                      self.ts.vehicle.getNeighbors)
        self._get_lane_index = getattr(raw, "vehicle_getLaneIndex",
                                       self.ts.vehicle.getLaneIndex)
        self._change_lane = getattr(raw, "vehicle_changeLane", self.ts.vehicle.changeLane)
        self._get_lane_pos = getattr(raw, "vehicle_getLanePosition",
                                     self.ts.vehicle.getLanePosition)
        # one pass over the lanes' links: lanes without a successor on edges that go on by
        # other lanes (an acceleration lane: a vehicle on one whose route goes on must leave
        # it), and lanes with a link into a slower lane (a turn's internal lane, or a slower
        # lane beyond the junction)
        lane = self.ts.lane
        ends: dict[str, list[tuple[str, bool]]] = {}
        limit = {ln: lane.getMaxSpeed(ln) for ln in lane.getIDList()}
        self._lane_length = {ln: lane.getLength(ln) for ln in limit}
        self._slow_next: set[str] = set()
        self._conflict: set[str] = set()     # lanes into a junction with crossing streams
        for ln, u in limit.items():
            links = lane.getLinks(ln)
            if not ln.startswith(":"):
                ends.setdefault(lane.getEdgeID(ln), []).append((ln, bool(links)))
            if not ln.startswith(":") and any(
                    link[4] and lane.getInternalFoes(link[4]) for link in links):
                self._conflict.add(ln)
            elif ln.startswith(":") and any(link[4] for link in links):
                self._conflict.add(ln)    # a turn's first part, before its internal stop
            if any(min(limit.get(link[0], u), limit.get(link[4], u)) < u - 1e-9
                   for link in links):
                self._slow_next.add(ln)
        self._limit = limit
        self._multi_lane = any(len(lanes) > 1 for lanes in ends.values())
        self._dead_ends = {ln: self._lane_length[ln] for lanes in ends.values()
                           if any(linked for _, linked in lanes)
                           for ln, linked in lanes if not linked}
        self._has_lights = self.ts.trafficlight.getIDCount() > 0
        self._next_links = self.ts.vehicle.getNextLinks
        self._speed_factor = self.ts.vehicle.getSpeedFactor
        self._through: dict[str, str] = {}  # vehicle -> the light it committed to pass
        self._entering: set[str] = set()     # controlled vehicles inserted at the last step
        self._next_switch = self.ts.trafficlight.getNextSwitch
        self.sumo_seconds = 0.0
        self._clock = _time.process_time if raw is not None else _time.perf_counter
        self._check_types()
        n0 = 64
        self._P = {f: np.zeros(n0) for f in FIELDS}
        self._M = np.zeros(n0, dtype=np.int64)
        self._acc_last = np.zeros(n0)         # by slot: the acceleration last applied (m/s2)
        self._cmd_last = np.full(n0, np.nan)  # by slot: the speed last commanded (m/s)
        self.n_drivers = 0
        self._key: dict[str, int] = {}       # every vehicle on the road -> its metrics key
        self._others: list[str] = []         # the vehicles SUMO drives, in entry order
        self._draws: dict[str, tuple[dict[str, np.ndarray], int]] = {}
        self.driver: dict[str, int] = {}     # controlled vehicle id -> driver slot
        self._loaded_type: dict[str, str] = {}   # loaded controlled vehicle -> its type
        self.vehicle_type: dict[str, str] = {}
        self.min_gap: dict[str, float] = {}
        self.emergency_decel: dict[str, float] = {}   # the types' emergencyDecel (m/s2)
        self._ed_min = math.inf                        # the smallest of them seen
        self.x0: dict[str, float] = {}       # route position at entry (m)
        self.controlled: list[str] = []
        # arrays aligned with ``controlled``, rebuilt when it changes
        self._stale = True
        self._ids: list[str] = []
        self._pos: dict[str, int] = {}
        self._slot = np.zeros(0, dtype=np.int64)
        self._keys = np.zeros(0, dtype=np.int64)
        self._mg = np.zeros(0)
        self._prow = np.zeros(0, dtype=np.int64)
        # perception rows of the impaired drivers (reused after a driver leaves)
        self._prow_of: dict[str, int] = {}
        self._plans: dict[int, tuple[TaskImpairments, int]] = {}  # row -> impairment, slot
        self._bplans: dict[int, PerceptionPlan] = {}  # block -> its drivers' draws
        self._free_rows: list[int] = []
        m = history_length(self.dt)
        self._pk = np.zeros(0, dtype=np.int64)
        self._row_slot = np.zeros(0, dtype=np.int64)
        self._pin = np.zeros((0, 4))
        self._glance = np.zeros(0, dtype=np.bool_)
        self._xi = np.zeros((0, 2))
        self._hist = np.zeros((0, m, 3))
        self._mem = np.zeros((0, MEM_WIDTH))
        self.time = float(self.ts.simulation.getTime())
        self.last: dict[str, Any] = self._empty()
        self.frame: dict[str, Any] | None = None
        if not (math.isfinite(warmup) and warmup >= 0.0):
            self.close()
            raise ValueError(f"warmup must be finite and >= 0 s, got {warmup!r}")
        self.metrics = _Metrics(self.time, float(warmup))
        # recording subscribes every vehicle to what the records need; otherwise the
        # controlled vehicles' states are read by direct calls
        self._vars = [self._tc.VAR_SPEED, self._tc.VAR_LEADER, self._tc.VAR_DISTANCE,
                      self._tc.VAR_ACCELERATION, self._tc.VAR_LANE_ID]
        self._load(self.ts.simulation.getLoadedIDList())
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
                "speed": np.zeros(0), "impaired": np.zeros(0, dtype=bool),
                "glancing": np.zeros(0, dtype=bool)}

    def _new_driver(self, control: Control) -> int:
        j = self.n_drivers
        if j >= self._M.shape[0]:
            m = 2 * self._M.shape[0]
            self._M = np.resize(self._M, m)
            self._P = {f: np.resize(a, m) for f, a in self._P.items()}
            self._acc_last = np.concatenate([self._acc_last, np.zeros(m - j)])
            self._cmd_last = np.concatenate([self._cmd_last, np.full(m - j, np.nan)])
        if isinstance(control.population, DriverPopulation):
            # drawn DRAW_BATCH at a time: one population draw costs about as much for 64
            # drivers as for one
            q = self._draws.get(control.vtype)
            if q is None or q[1] >= DRAW_BATCH:
                batch = control.population.sample(DRAW_BATCH, self.rng)
                q = ({f: np.asarray(getattr(batch, f), float) for f in FIELDS}, 0)
            cols, k = q
            self._draws[control.vtype] = (cols, k + 1)
            for f in FIELDS:
                self._P[f][j] = cols[f][k]
            gamma = float(cols["gamma"][k])
        else:
            p = control.draw(self.rng)
            for f in FIELDS:
                self._P[f][j] = float(getattr(p, f))
            gamma = float(p.gamma)
        self._M[j] = kernel_model_id(control.model, gamma)
        self.n_drivers += 1
        return j

    def _new_row(self, vid: str, j: int, timp: TaskImpairments) -> None:
        """A perception row (empty history) for driver slot ``j``."""
        if not self._free_rows:
            r0 = self._pk.shape[0]
            extra = max(16, r0)
            self._pk = np.concatenate([self._pk, np.zeros(extra, np.int64)])
            self._row_slot = np.concatenate([self._row_slot, np.zeros(extra, np.int64)])
            self._pin = np.concatenate([self._pin, np.zeros((extra, 4))])
            self._glance = np.concatenate([self._glance, np.zeros(extra, np.bool_)])
            self._xi = np.concatenate([self._xi, np.zeros((extra, 2))])
            self._hist = np.concatenate([self._hist,
                                         np.zeros((extra,) + self._hist.shape[1:])])
            self._mem = np.concatenate([self._mem, np.zeros((extra, MEM_WIDTH))])
            self._free_rows = list(range(r0 + extra - 1, r0 - 1, -1))
        r = self._free_rows.pop()
        self._pk[r] = 0
        self._row_slot[r] = j
        self._hist[r] = 0.0
        self._mem[r] = 0.0
        self._prow_of[vid] = r
        self._plans[r] = (timp, j)

    def _load(self, ids: Iterable[str]) -> None:
        """Give each controlled vehicle SUMO has just loaded its driver, its speed mode and
        (``driver_to_sumo``) its driver's parameters, so that SUMO's insertion checks judge it
        by its driver: a vehicle of a route file is loaded before it departs (a flow's in the
        step it departs)."""
        veh = self.ts.vehicle
        for vid in ids:
            if vid in self.driver:
                continue
            try:
                vt = veh.getTypeID(vid)
            except self.ts.TraCIException:   # loaded, then dropped (``--scale`` below 1)
                continue
            self._known_types.add(vt)
            if vt not in self.controls:
                continue
            j = self.driver[vid] = self._new_driver(self.controls[vt])
            self._loaded_type[vid] = vt   # own parameters make SUMO report "car@<id>"
            mode = LAW_SPEED_MODE if self.speed_mode is None else int(self.speed_mode)
            veh.setSpeedMode(vid, mode)
            if self.driver_to_sumo:  # SUMO's own checks see the driver, not the type
                P = self._P
                if not mode & 2:      # a speed mode that bounds by accel keeps the type's
                    veh.setAccel(vid, float(P["a"][j]))
                if not mode & 4:      # ... and one that bounds by decel keeps the type's
                    veh.setDecel(vid, float(P["b"][j]))
                veh.setTau(vid, float(P["T"][j]))
                veh.setMinGap(vid, float(P["s0"][j]))
                veh.setMaxSpeed(vid, float(P["v0"][j]))

    def _enter(self, ids: Iterable[str]) -> None:
        veh = self.ts.vehicle
        lead = {self._tc.VAR_LEADER: self.lookahead}
        for vid in ids:
            vt = self._loaded_type.pop(vid, None)
            if vt is None:
                vt = veh.getTypeID(vid)
                self._known_types.add(vt)
            if self.record:
                veh.subscribe(vid, self._vars, parameters=lead)
            self.vehicle_type[vid] = vt
            self._key[vid] = self.metrics.vehicles
            self.metrics.vehicles += 1
            if vt in self.controls and vid not in self.driver:
                self._load([vid])         # on the road before the run: not reported loaded
            self.min_gap[vid] = veh.getMinGap(vid)
            ed = self.emergency_decel[vid] = veh.getEmergencyDecel(vid)
            self._ed_min = min(self._ed_min, ed)
            self.x0[vid] = veh.getLanePosition(vid) - veh.getDistance(vid)
            if vt in self.controls:
                j = self.driver[vid]
                self.controlled.append(vid)
                self._entering.add(vid)
                self._stale = True
                timp = self._impair.get(vt)
                if timp is not None:
                    self._new_row(vid, j, timp)
                if self.stops and veh.getStops(vid, 1):
                    self._stopping.add(vid)
            else:
                self._others.append(vid)

    def _leave(self, ids: Iterable[str]) -> None:
        gone = set(ids)
        if not gone:
            return
        for vid in gone:
            if self.driver.pop(vid, None) is not None:
                self._stale = True
            self.vehicle_type.pop(vid, None)
            self._key.pop(vid, None)
            self.min_gap.pop(vid, None)
            self.emergency_decel.pop(vid, None)
            self.x0.pop(vid, None)
            self._stopping.discard(vid)
            self._through.pop(vid, None)
            r = self._prow_of.pop(vid, None)
            if r is not None:
                del self._plans[r]
                self._free_rows.append(r)
        if self._stale:
            self.controlled = [v for v in self.controlled if v not in gone]
        if self._others:
            self._others = [v for v in self._others if v not in gone]

    def _refresh(self) -> None:
        """Rebuild the arrays aligned with ``controlled``."""
        ids = self._ids = list(self.controlled)
        n = len(ids)
        self._pos = {vid: i for i, vid in enumerate(ids)}
        self._pos[""] = NO_LEADER  # libsumo's leader id when there is none
        self._slot = np.fromiter(map(self.driver.__getitem__, ids), np.int64, n)
        self._mg = np.fromiter(map(self.min_gap.__getitem__, ids), float, n)
        self._prow = np.fromiter(map(self._prow_of.get, ids, repeat(-1)), np.int64, n)
        self._keys = np.fromiter(map(self._key.__getitem__, ids), np.int64, n)
        self._stale = False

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
            if self._impair:
                self._bplans[b] = PerceptionPlan(
                    DRIVER_BLOCK, np.random.default_rng([self.seed, PERCEPTION_STREAM, b]))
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
            self._bplans.pop(b, None)
        return dem

    def _perception_inputs(self, prow: np.ndarray) -> np.ndarray:
        """Draw this step's perception inputs of the rows in ``prow`` (>= 0): each block's
        ``PerceptionPlan`` steps once, its rows impaired by the tasks their drivers do at t_k
        (through the driver's ``TaskImpairments``; rows without a driver on the road: none).
        Returns which perception rows act impaired now."""
        rows = prow[prow >= 0]
        impaired = np.zeros(self._pk.shape[0], dtype=bool)
        if not rows.size:
            return impaired
        slots = self._row_slot[rows]
        block = slots // DRIVER_BLOCK
        for b in np.unique(block).tolist():
            m = block == b
            rb, local = rows[m], slots[m] - b * DRIVER_BLOCK
            sched = self._block(b)
            act = sched.active_tasks(self.time)[local]
            imps: list[Any] = [None] * DRIVER_BLOCK
            on = np.flatnonzero(act.any(axis=1)).tolist()
            if on:
                groups: dict[int, list[int]] = {}
                for q in on:
                    groups.setdefault(id(self._plans[int(rb[q])][0]), []).append(q)
                for qs in groups.values():
                    timp = self._plans[int(rb[qs[0]])][0]
                    for q, imp in zip(qs, timp.of_active(sched.task_names, act[qs]),
                                      strict=True):
                        imps[int(local[q])] = imp
            pin, glancing, xi = self._bplans[b].step(imps, self.dt)
            self._pin[rb] = pin[local]
            self._glance[rb] = glancing[local]
            self._xi[rb] = xi[local]
            impaired[rb] = [imps[q] is not None for q in local.tolist()]
        return impaired

    def _read_direct(self) -> tuple[
            list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The same by direct calls (cheaper than subscriptions in libsumo: a subscription is
        evaluated and converted for every vehicle at every step): one ``getSpeed`` and one
        ``getLeader`` per controlled vehicle, the rest in arrays."""
        if self._stale:
            self._refresh()
        ids, pos, mg = self._ids, self._pos, self._mg
        gs, gl = self._get_speed, self._get_leader
        n = len(ids)
        try:
            v = np.fromiter(map(gs, ids), float, n)
            leaders = list(map(gl, ids, repeat(self.lookahead)))
        except Exception:  # noqa: BLE001 - a vehicle off the road (teleporting): skip it
            on = set(self.ts.vehicle.getIDList())
            keep = [i for i, vid in enumerate(ids) if vid in on]
            ids = [ids[i] for i in keep]
            n = len(ids)
            pos = {vid: i for i, vid in enumerate(ids)}
            pos[""] = NO_LEADER
            mg = mg[keep]
            v = np.fromiter(map(gs, ids), float, n)
            leaders = list(map(gl, ids, repeat(self.lookahead)))
        if not n:
            return [], np.zeros(0), np.zeros(0, np.int64), np.zeros(0), np.zeros(0), mg
        li = np.fromiter(map(pos.get, map(_FIRST, leaders), repeat(OTHER_LEADER)), np.int64, n)
        dist = np.fromiter(map(_SECOND, leaders), float, n)
        vx = np.zeros(n)
        for i in np.flatnonzero(li == OTHER_LEADER).tolist():  # a leader SUMO drives
            vx[i] = gs(leaders[i][0])
        return ids, v, li, dist, vx, mg

    def step(self) -> None:
        """Drive the controlled vehicles from t_k to t_k+1 and advance SUMO one step."""
        ts = self.ts
        if self.record:
            self._record(ts.vehicle.getAllSubscriptionResults())
        ids, v, li, dist, vx, mg = self._read_direct()
        if ids is self._ids:
            slot, prow, keys = self._slot, self._prow, self._keys
        else:
            slot = np.fromiter(map(self.driver.__getitem__, ids), np.int64, len(ids))
            prow = np.fromiter(map(self._prow_of.get, ids, repeat(-1)), np.int64, len(ids))
            keys = np.fromiter(map(self._key.__getitem__, ids), np.int64, len(ids))
        off = v < 0.0                # teleporting: SUMO reports a speed of about -1e9
        if off.any():
            keep = np.flatnonzero(~off)
            ids = [ids[i] for i in keep.tolist()]
            v, li, dist, vx, mg, slot, prow, keys = (
                a[keep] for a in (v, li, dist, vx, mg, slot, prow, keys))
            new = np.full(len(off), NO_LEADER, np.int64)   # a teleporting leader: none
            new[keep] = np.arange(len(keep))
            li = np.where(li >= 0, new[np.maximum(li, 0)], li)
            self.metrics.skipped += int(off.sum())
        self._measure(ids, v, li, dist, vx, mg, slot, keys)
        n = len(ids)
        if n:
            cmd = self._cmd_last[slot]
            known = ~np.isnan(cmd)
            self.metrics.commanded += int(known.sum())
            self.metrics.clipped += int(np.sum(np.abs(cmd[known] - v[known]) > 1e-9))
            dem = self._demand(slot) if self.schedule is not None else np.zeros(n)
            impaired = self._perception_inputs(prow) if self._plans else None
            s = np.empty(n)
            vl = np.empty(n)
            acc = np.empty(n)
            reg = np.empty(n, dtype=np.int64)
            tsat = np.empty(n)
            v_new = np.empty(n)
            v_prev = np.empty(n)
            P = self._P
            v0 = P["v0"]
            if self.speed_limits:        # the lane's limit caps the desired speed
                allowed = np.fromiter(map(self._get_allowed, ids), float, n)
                v0 = v0.copy()
                v0[slot] = np.minimum(v0[slot], allowed)
            lanes = (list(map(self._get_lane, ids))
                     if (self.lane_ends and self._dead_ends)
                     or (self.slow_links and self._slow_next)
                     or (self.minor_links and self._conflict) else None)
            reach = None              # the lowest limit ahead, where a slower lane is ahead
            if self.slow_links and self._slow_next:
                if v0 is P["v0"]:
                    v0 = v0.copy()
                reach = self._slow_ahead(ids, lanes, v, slot, v0)
            if self.traffic_lights and self._has_lights:
                self._red_lights(ids, v, slot, li, dist, vx, mg, reach)
            if self.lane_ends and self._dead_ends:
                self._lane_ends(ids, lanes, li, dist, vx, mg)
            if self._stopping:
                self._route_stops(ids, slot, li, dist, vx, mg)
            if self.minor_links and self._conflict:
                self._minor_links(ids, lanes, v, slot, li, dist, vx, mg)
            safety = self.lane_change_safety and self._multi_lane
            if self.lane_change_requests or self.own_lane_change_requests or safety:
                asked = self._poll_lane_changes(ids)
                if self.lane_change_requests:
                    self._let_in(ids, asked, v, slot, li, dist, vx, mg, v0, dem)
                if safety:
                    self._hold_unsafe_changes(ids, v, slot, mg, v0, dem)
            if self._entering and self.entry_speed:
                self._cap_entry_speed(ids, v, slot, li, dist, vx, mg, v0)
            couple_step(slot, li, dist, mg, vx, v, self._M, P["a"], P["b"], P["s0"], v0,
                        P["T"], P["delta"], P["gamma"], P["capacity"], dem, self.dt,
                        prow, self._pk, self._pin, self._glance, self._xi, self._hist,
                        self._mem, s, vl, acc, reg, tsat, v_new, v_prev)
            if self._blocked:
                self._own_requests(ids, v, acc, v_new, v_prev)
            self._cap_deceleration(ids, v, acc, v_new, v_prev)
            deque(map(self._set_speed, ids, v_new.tolist()), maxlen=0)
            if self.exact_stop:
                for i in np.flatnonzero(v_prev != v).tolist():
                    ts.vehicle.setPreviousSpeed(ids[i], float(v_prev[i]))
            self._cmd_last[slot] = v_new
            self._acc_last[slot] = acc
            if impaired is None:
                imp_now = glancing = np.zeros(n, dtype=bool)
            else:
                has = prow >= 0
                imp_now = np.where(has, impaired[prow], False)
                glancing = np.where(has, self._glance[prow], False) & imp_now
            self.last = {"id": ids, "acc": acc, "regime": reg, "task_saturation": tsat,
                         "demand": dem, "gap": s, "speed": v, "impaired": imp_now,
                         "glancing": glancing}
            self.metrics.add_regimes(reg)
            self.metrics.impaired += int(np.count_nonzero(imp_now))
            self.metrics.glancing += int(np.count_nonzero(glancing))
        else:
            self.last = self._empty()
        self._entering.clear()
        self._steps += 1
        if self.record:
            self._attach_regimes()
        t0 = self._clock()
        ts.simulationStep()
        self.sumo_seconds += self._clock() - t0
        self.time = float(ts.simulation.getTime())
        sim = ts.simulation
        self.metrics.collisions += int(sim.getCollidingVehiclesNumber())
        self.metrics.teleports += int(sim.getStartingTeleportNumber())
        self.metrics.emergency_stops += int(sim.getEmergencyStoppingVehiclesNumber())
        arrived = ts.simulation.getArrivedIDList()
        departed = ts.simulation.getDepartedIDList()
        self.metrics.trips(self.time, departed, arrived)
        self._leave(arrived)
        self._load(ts.simulation.getLoadedIDList())
        self._enter(departed)

    def _measure(self, ids: list[str], v: np.ndarray, li: np.ndarray, dist: np.ndarray,
                 vx: np.ndarray, mg: np.ndarray, slot: np.ndarray, keys: np.ndarray) -> None:
        """Add the state at t_k of every vehicle on the road to the summary: the controlled
        ones from the law's inputs (their real leaders, before any virtual one, and the
        acceleration last applied), those SUMO drives from direct libsumo reads."""
        m = self.metrics
        m.step(self.time, li, dist, mg, vx, v, self._acc_last[slot], keys)
        if self._others:
            m.step(self.time, *self._read_others(ids, v))

    def _read_others(self, ids: list[str], v_ctl: np.ndarray) -> tuple[np.ndarray, ...]:
        """``measure_step``'s inputs for the vehicles SUMO drives: leader indices (none or
        another), distances, minimum gaps, leader speeds, speeds, accelerations and keys
        (teleporting vehicles left out)."""
        veh = self.ts.vehicle
        gs = self._get_speed
        on = set(veh.getIDList())
        others = [vid for vid in self._others if vid in on]
        n = len(others)
        v = np.fromiter(map(gs, others), float, n)
        keep = [i for i in range(n) if v[i] >= 0.0]
        others = [others[i] for i in keep]
        v = v[keep]
        n = len(others)
        leaders = list(map(self._get_leader, others, repeat(self.lookahead)))
        acc = np.fromiter(map(veh.getAcceleration, others), float, n)
        pos = self._pos if ids is self._ids else {vid: i for i, vid in enumerate(ids)}
        li = np.full(n, NO_LEADER, np.int64)
        dist = np.zeros(n)
        vx = np.zeros(n)
        for i, (lid, d) in enumerate(leaders):
            if lid:
                k = pos.get(lid, -1)
                u = float(v_ctl[k]) if k >= 0 else gs(lid)
                if u >= 0.0:
                    li[i] = OTHER_LEADER
                    dist[i] = d
                    vx[i] = u
        mg = np.fromiter(map(self.min_gap.__getitem__, others), float, n)
        keys = np.fromiter(map(self._key.__getitem__, others), np.int64, n)
        return li, dist, mg, vx, v, acc, keys

    def _slow_ahead(self, ids: list[str], lanes: list[str], v: np.ndarray, slot: np.ndarray,
                    v0: np.ndarray) -> np.ndarray:
        """Cap the desired speed (in place on ``v0``) of a vehicle whose next lane on its way
        (a turn's internal lane, or the lane beyond the junction) is slower than its own,
        within reach of braking at b; return the lowest limit ahead of each vehicle (inf
        where none)."""
        reach = np.full(len(ids), np.inf)
        P, limit, length = self._P, self._limit, self._lane_length
        a, b = P["a"], P["b"]
        slow = self._slow_next
        for i, ln in enumerate(lanes):
            if ln not in slow:
                continue
            j = slot[i]
            root = math.sqrt(1.0 + b[j] / a[j])   # (1 + b/a)^(2/4): the cap's reach
            d = length[ln] - self._get_lane_pos(ids[i])
            if d > v[i] * v[i] * root / (2.0 * b[j]) + 5.0:
                continue                # too far for the cap to bind
            links = self._next_links(ids[i])
            if not links:
                continue
            via, target = links[0][4], links[0][0]
            u = limit[ln]
            f = self._speed_factor(ids[i])
            for nxt, at in ((via, d), (target, d + length.get(via, 0.0))):
                vn = limit.get(nxt, u)
                if vn >= u - 1e-9:
                    continue
                vn *= f
                cap = _slow_cap(v[i], vn, at, a[j], b[j])
                reach[i] = min(reach[i], vn)
                if cap < v0[j]:
                    v0[j] = cap
                    self.metrics.slow_link_steps += 1
        return reach

    def _red_lights(self, ids: list[str], v: np.ndarray, slot: np.ndarray, li: np.ndarray,
                    dist: np.ndarray, vx: np.ndarray, mg: np.ndarray,
                    reach: np.ndarray | None) -> None:
        """Make a light the driver must stop for a standing leader at its stop line where it
        is nearer than the vehicle ahead (in place on ``li``, ``dist``, ``vx``); on yellow a
        driver that cannot stop at b drives on if it passes before the red, slowing on the way
        to ``reach`` (the lowest limit ahead, ``_slow_ahead``; None: none)."""
        b = self._P["b"]
        look = self.lookahead
        go = self._through
        for i, tls in enumerate(map(self._get_tls, ids)):
            if not tls:
                continue
            tl, _, d, state = tls[0]
            passed = go.get(ids[i])
            if passed is not None and passed != tl:
                del go[ids[i]]        # past the light it committed to: decide afresh
            elif passed == tl:
                continue
            if d > look or state not in STOP_STATES:
                continue
            if state in "yY" and v[i] * v[i] > 2.0 * b[slot[i]] * d and \
                    d <= 0.5 * (v[i] + (v[i] if reach is None else min(v[i], reach[i]))
                                ) * (self._next_switch(tl) - self.time):
                go[ids[i]] = tl       # too near to stop at b, and through before the red
                continue              # (slowing to a slower turn on the way): it drives on
            # as vehicle.getLeader reports: the gap less minGap
            self.metrics.red_light_stops += _stand(i, d - mg[i], li, dist, vx)

    def _cap_entry_speed(self, ids: list[str], v: np.ndarray, slot: np.ndarray,
                         li: np.ndarray, dist: np.ndarray, vx: np.ndarray,
                         mg: np.ndarray, v0: np.ndarray) -> None:
        """Lower the speed a controlled vehicle was inserted at (SUMO's ``departSpeed``,
        judged by the type's own model) to the highest its own driver accepts behind its
        leader, or on a free road at its desired speed ``v0`` (capped by the lane's limit):
        the law's acceleration at least -b. SUMO moves it from that speed
        (``setPreviousSpeed``); counted as ``entry_capped``."""
        P, M = self._P, self._M
        pos = {vid: i for i, vid in enumerate(ids)}
        for vid in self._entering:
            i = pos.get(vid)
            if i is None:
                continue
            j = slot[i]
            if li[i] == NO_LEADER:
                s, vl = math.inf, float(v[i])
            else:
                s = dist[i] + mg[i]
                vl = v[li[i]] if li[i] >= 0 else vx[i]
            par = (P["a"][j], P["b"][j], P["s0"][j], v0[j], P["T"][j], P["delta"][j],
                   P["gamma"][j], 0.0, P["capacity"][j])

            def acc(u: float, m: int = M[j], s: float = max(s, 1e-3), vl: float = vl,
                    par: tuple = par) -> float:
                return law(m, s, u, u - vl, *par)[0]

            b = P["b"][j]
            if acc(v[i]) >= -b:
                continue
            lo, hi = 0.0, float(v[i])
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if acc(mid) >= -b else (lo, mid)
            v[i] = lo
            self.ts.vehicle.setPreviousSpeed(vid, lo)
            self.metrics.entry_capped += 1

    def _lane_ends(self, ids: list[str], lanes: list[str], li: np.ndarray, dist: np.ndarray,
                   vx: np.ndarray, mg: np.ndarray) -> None:
        """Make the end of a lane the vehicle must leave (it has no successor and the route
        goes on) a standing leader where it is nearer than the vehicle ahead."""
        veh = self.ts.vehicle
        ends = self._dead_ends
        for i, ln in enumerate(lanes):
            length = ends.get(ln)
            if length is None:
                continue
            vid = ids[i]
            if veh.getRouteIndex(vid) >= len(veh.getRoute(vid)) - 1:
                continue              # its route ends here: it arrives, no change needed
            g = length - veh.getLanePosition(vid) - mg[i]
            self.metrics.lane_end_stops += _stand(i, g, li, dist, vx)

    def _route_stops(self, ids: list[str], slot: np.ndarray, li: np.ndarray, dist: np.ndarray,
                     vx: np.ndarray, mg: np.ndarray) -> None:
        """Make the next ``<stop>`` of a vehicle's route a standing leader where it is nearer
        than the vehicle ahead: the driver's s0 beyond the middle of the stop's range
        (``startPos`` to ``endPos``), so that the law halts the front inside it; a vehicle
        halted at its stop stays until SUMO ends the stop."""
        veh = self.ts.vehicle
        s0 = self._P["s0"]
        pos = {vid: i for i, vid in enumerate(ids)}
        for vid in list(self._stopping):
            i = pos.get(vid)
            if i is None:
                continue
            nxt = veh.getStops(vid, 1)
            if not nxt:
                self._stopping.discard(vid)   # its last stop is done: no more look-ups
                continue
            st = nxt[0]
            if veh.isStopped(vid):
                g = 0.0
            else:
                edge, _, k = st.lane.rpartition("_")
                target = 0.5 * (st.startPos + st.endPos)
                d = veh.getDrivingDistance(vid, edge, target, int(k))
                if not 0.0 <= d <= self.lookahead:
                    continue                  # beyond the lookahead, or not on its way
                g = d + s0[slot[i]] - mg[i]
            self.metrics.stop_leader_steps += _stand(i, g, li, dist, vx)

    def _minor_links(self, ids: list[str], lanes: list[str], v: np.ndarray,
                     slot: np.ndarray, li: np.ndarray, dist: np.ndarray, vx: np.ndarray,
                     mg: np.ndarray) -> None:
        """Make the stop line a standing leader (in place) where the vehicle's next link has
        no priority and SUMO reports a foe approaching it (``vehicle.getNextLinks``: open,
        without priority, with a foe), and the driver can stop there at b, as SUMO's own
        drivers yield at a minor link; the same at a turn's internal stop inside a junction
        (the end of its first internal lane, ``lane.getLinks``). Checked within a second and
        10 m beyond the braking distance."""
        b = self._P["b"]
        conflict = self._conflict
        length = self._lane_length
        lane_links = self.ts.lane.getLinks
        for i, ln in enumerate(lanes):
            if ln not in conflict:
                continue
            vi = max(float(v[i]), 0.0)
            stop = vi * vi / (2.0 * b[slot[i]])
            d = length[ln] - self._get_lane_pos(ids[i])
            if not stop <= d <= stop + vi + 10.0:
                continue              # cannot stop at b any more (committed), or far yet
            if ln.startswith(":"):    # a turn's internal stop: the junction's own link
                link = lane_links(ln)[:1]
                wait = bool(link) and not link[0][1] and link[0][3]
            else:
                link = self._next_links(ids[i])[:1]
                wait = bool(link) and link[0][2] and not link[0][1] and link[0][3]
            if wait:
                self.metrics.minor_link_stops += _stand(i, d - mg[i], li, dist, vx)

    def _poll_lane_changes(self, ids: list[str]) -> list[str]:
        """Read the lane-change states of a fifth of the controlled vehicles (each every
        ``LANE_CHANGE_POLL`` s) and of those asked or blocked at the last read; keep the
        blocked ones (``_blocked``) and return the asked ones."""
        state = self._get_lc_state
        poll = max(1, int(round(LANE_CHANGE_POLL / self.dt)))
        cand: Iterable[str] = ids[self._steps % poll::poll]
        if self._asked or self._blocked:
            on = set(ids)
            self._asked &= on
            self._blocked &= on
            cand = set(cand) | self._asked | self._blocked
        states = {vid: (state(vid, -1)[0], state(vid, 1)[0]) for vid in cand}
        self._lc_states = states
        asked = [vid for vid, (r, le) in states.items() if (r | le) & LCA_AMBLOCKINGFOLLOWER]
        self._asked.difference_update(states)
        self._asked.update(asked)
        if self.own_lane_change_requests:
            self._blocked.difference_update(states)
            self._blocked.update(
                vid for vid, rl in states.items()
                if any(x & (LCA_LEFT | LCA_RIGHT) and x & LCA_STRATEGIC and x & LCA_BLOCKED
                       for x in rl))
        return asked

    def _let_in(self, ids: list[str], asked: list[str], v: np.ndarray, slot: np.ndarray,
                li: np.ndarray, dist: np.ndarray, vx: np.ndarray, mg: np.ndarray,
                v0: np.ndarray, dem: np.ndarray) -> None:
        """Make a neighbour that asks to change in front of a controlled vehicle (``asked``)
        its leader where the driver can let it in braking at most at b (in place)."""
        veh = self.ts.vehicle
        state = self._get_lc_state
        if not asked:
            return
        pos = self._pos if ids is self._ids else {vid: i for i, vid in enumerate(ids)}
        P, M = self._P, self._M
        for vid in asked:
            best = None                  # the nearest neighbour ahead changing into this lane
            for mode, side, bit in ((2, 1, LCA_RIGHT), (3, -1, LCA_LEFT)):
                for nid, d in veh.getNeighbors(vid, mode):   # 2: left leaders, 3: right
                    if state(nid, -side)[0] & bit and (best is None or d < best[1]):
                        best = (nid, d)
            if best is None:
                continue
            i = pos[vid]
            j = slot[i]
            u = self._get_speed(best[0])
            a, _ = law(M[j], max(best[1] + mg[i], 1e-3), v[i], v[i] - u, P["a"][j], P["b"][j],
                       P["s0"][j], v0[j], P["T"][j], P["delta"][j], P["gamma"][j], dem[i],
                       P["capacity"][j])
            if a >= -P["b"][j]:
                self.metrics.lane_change_yields += _stand(i, best[1], li, dist, vx, u)

    def _hold_unsafe_changes(self, ids: list[str], v: np.ndarray, slot: np.ndarray,
                             mg: np.ndarray, v0: np.ndarray, dem: np.ndarray) -> None:
        """Keep a vehicle polled this step (each every ``LANE_CHANGE_SAFETY_POLL`` s) in its
        lane until its next poll where, on a neighbouring lane, its law behind the leader
        there, or a controlled follower's law behind it, would brake harder than b and than
        it brakes now, unless its route needs the change (``LCA_STRATEGIC``): MOBIL's safety
        criterion, with the laws of the changer and of its new follower."""
        poll = max(1, int(round(LANE_CHANGE_SAFETY_POLL / self.dt)))
        pos = self._pos if ids is self._ids else {vid: i for i, vid in enumerate(ids)}
        nb, states = self._get_neighbors, self._lc_states
        polled = [vid for vid in ids[self._steps % poll::poll]
                  if not (_either(states.get(vid, (0, 0))) & LCA_STRATEGIC)]
        # (changer, the driver whose law is asked, its gap (m), its leader: a position or a
        # SUMO-driven vehicle's id); leaders on the left (mode 2) and right (3), then
        # followers there (0, 1), these only where the law drives them
        pairs = [(pos[vid], pos[vid], d, pos.get(nid, nid)) for vid in polled
                 for mode in (2, 3) for nid, d in nb(vid, mode)]
        pairs += [(pos[vid], k, d, pos[vid]) for vid in polled for mode in (0, 1)
                  for nid, d in nb(vid, mode) if (k := pos.get(nid, -1)) >= 0]
        if not pairs:
            return
        r, q, gap, lead = zip(*pairs, strict=True)
        q = np.array(q)
        u = np.array([float(v[x]) if isinstance(x, int) else self._get_speed(x) for x in lead])
        j = slot[q]
        P = self._P
        acc = law_acceleration(self._M[j], np.maximum(np.array(gap) + mg[q], 1e-3), v[q],
                               v[q] - u, P["a"][j], P["b"][j], P["s0"][j], v0[j], P["T"][j],
                               P["delta"][j], P["gamma"][j], dem[q], P["capacity"][j])
        worse = acc < np.minimum(-P["b"][j], self._acc_last[j])
        held = sorted(set(np.array(r)[worse].tolist()))
        for i in held:
            self._change_lane(ids[i], self._get_lane_index(ids[i]), poll * self.dt)
        self.metrics.lane_change_holds += len(held)

    def _own_requests(self, ids: list[str], v: np.ndarray, acc: np.ndarray,
                      v_new: np.ndarray, v_prev: np.ndarray) -> None:
        """Hold a vehicle blocked in a change its route needs at no more than the speed SUMO
        would give it (``vehicle.getSpeedWithoutTraCI``: its type's car-following model with
        the lane-change model's adjustments, from the last step), in place."""
        pos = self._pos if ids is self._ids else {vid: i for i, vid in enumerate(ids)}
        get = self.ts.vehicle.getSpeedWithoutTraCI
        for vid in self._blocked:
            i = pos.get(vid)
            if i is None:
                continue
            u = get(vid)
            if 0.0 <= u < v_new[i]:
                v_new[i] = u
                v_prev[i] = v[i]
                acc[i] = (u - v[i]) / self.dt
                self.metrics.own_request_steps += 1

    def _cap_deceleration(self, ids: list[str], v: np.ndarray, acc: np.ndarray,
                          v_new: np.ndarray, v_prev: np.ndarray) -> None:
        """Hold each command within the vehicle type's ``emergencyDecel`` (in place).

        Where the law asks for harder braking (after a close cut-in, say), the vehicle brakes
        at its emergency deceleration instead, stopping at the exact point that deceleration
        reaches if it stops inside the step, and the step is counted
        (``summary()["decel_capped"]``): no exact stop rewrites SUMO's previous speed into a
        physically impossible deceleration, and a collision that follows is SUMO's to report.
        """
        if not len(acc) or acc.min() >= -self._ed_min:      # the usual step: nothing to do
            return
        ed = np.fromiter(map(self.emergency_decel.__getitem__, ids), float, len(ids))
        over = acc < -ed
        if not over.any():
            return
        e, vv, dt = ed[over], v[over], self.dt
        stops = vv < e * dt
        d = np.where(stops, vv * vv / (2.0 * e), vv * dt - 0.5 * e * dt * dt)
        vn = np.where(stops, 0.0, vv - e * dt)
        acc[over] = -e
        v_new[over] = vn
        v_prev[over] = np.maximum(2.0 * d / dt - vn, 0.0)
        self.metrics.decel_capped += int(over.sum())

    def run(self, end: float, fcd: Any = None, on_step: Any = None) -> dict[str, Any]:
        """Step until ``end`` (or until no vehicle is left or expected).

        Parameters
        ----------
        end : float
            End time (s).
        fcd : callable, optional
            Called with each recorded frame (needs ``record=True``).
        on_step : callable, optional
            Called with the simulation after each step.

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
            if on_step is not None:
                on_step(self)
        return self.summary()

    def positions(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Every vehicle on the road now (none teleporting), by direct reads.

        Returns
        -------
        ids : list of str
        x : ndarray
            Position along the route since entry (m, SUMO's odometer from the entry position:
            continuous over lane changes and teleports).
        v : ndarray
            Speed (m/s).
        """
        on = set(self.ts.vehicle.getIDList())
        ids = [vid for vid in self.vehicle_type if vid in on]
        n = len(ids)
        v = np.fromiter(map(self._get_speed, ids), float, n)
        on = [i for i in range(n) if v[i] >= 0.0]
        ids = [ids[i] for i in on]
        dist = np.fromiter(map(self.ts.vehicle.getDistance, ids), float, len(ids))
        x0 = np.fromiter(map(self.x0.__getitem__, ids), float, len(ids))
        return ids, x0 + dist, v[on]

    def driver_state(self) -> dict[str, Any]:
        """The controlled vehicles' state at the last step's t_k.

        Returns
        -------
        dict
            ``id`` (list of str) and arrays in its order: ``acc`` (m/s2), ``regime`` (id;
            ``REGIME_NAMES``), ``task_saturation`` (-, of the stimulus the driver acts on),
            ``demand`` (units of nominal task capacity), ``gap`` (m, true), ``speed`` (m/s),
            ``impaired`` (bool: a task impairs the driver now) and ``glancing`` (bool: looking
            away from the road now, acting on the last stimulus seen).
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
            lane.append(r[LA])
            if r[SP] < 0.0:               # teleporting: no position, speed or acceleration
                x[i] = v[i] = acc[i] = np.nan
                continue
            x[i] = self.x0.get(vid, 0.0) + r[DI]
            v[i] = r[SP]
            acc[i] = r[AC]
            lid, dist = r[LD] or ("", -1.0)
            if lid and lid in res:
                gap[i] = dist + self.min_gap.get(vid, 0.0)
                vl[i] = res[lid][SP]
        self.frame = {"t": self.time, "id": ids, "x": x, "v": v, "gap": gap, "lane": lane,
                      "acc": acc, "leader_v": vl}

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

    def summary(self) -> dict[str, Any]:
        """Flow, mean speed, hard braking, minimum TTC and regime shares of the steps so far.

        Returns
        -------
        dict
            ``duration`` (s), ``vehicles`` (entered, count), ``arrived`` (count), ``flow``
            (arrivals per hour after the warm-up, veh/h), ``warmup`` (s), ``mean_speed``
            (m/s), ``hard_braking`` (events: a vehicle's acceleration falling below
            ``HARD_BRAKING``), ``min_ttc`` (s; inf when
            nobody closes in), ``share_fdr`` / ``share_cfr`` / ``share_bar`` (of controlled
            vehicle-steps), ``clipped`` (share of controlled vehicle-steps whose commanded speed
            SUMO's speed-mode checks changed), ``share_impaired`` / ``share_glancing`` (of
            controlled vehicle-steps: a task impairs the driver / the driver looks away),
            ``collisions``, ``teleports`` and ``emergency_stops`` (SUMO's own counts, summed
            over the steps: colliding vehicles, teleports started, vehicles stopping with an
            emergency stop), ``teleporting_steps`` (controlled vehicle-steps skipped by the
            law while SUMO teleported the vehicle), ``decel_capped`` (controlled vehicle-steps
            whose law asked for more than the type's ``emergencyDecel``, braked at it instead),
            ``red_light_stops`` (controlled vehicle-steps whose nearest obstacle was a light
            they stopped for), ``lane_end_stops`` (the same for the end of a lane they must
            leave), ``stop_leader_steps`` (the same for a ``<stop>`` of their route),
            ``entry_capped`` (controlled vehicles whose insertion speed was lowered to
            what their driver accepts), ``lane_change_yields`` (controlled vehicle-steps
            whose leader was a neighbour they let in), ``lane_change_holds`` (polls that held
            a controlled vehicle in its lane, ``lane_change_safety``), ``own_request_steps``
            (those held to
            SUMO's speed while blocked in a needed change), ``minor_link_stops`` (those
            waiting at a minor link for a foe), ``slow_link_steps`` (those whose v0 a
            slower turn ahead capped), ``mean_travel_time`` (s, over the
            vehicles that departed and arrived during the run),
            ``controlled`` (vehicles driven by the laws, count).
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

    def __init__(self, start: float = 0.0, warmup: float = 0.0) -> None:
        self.warmup = warmup
        self.warm = start + warmup         # flow counts arrivals after this time (s)
        self.arrived_warm = 0
        self.t_now = start                 # the time after the last step (s)
        self.t0: float | None = None
        self.t1 = 0.0
        self.vehicles = 0
        self.speed_sum = 0.0
        self.samples = 0
        self.hard_braking = HARD_BRAKING
        self.hard_braking_events = 0
        self._below = np.zeros(256, dtype=bool)   # by metrics key: braking hard at last frame
        self.min_ttc = math.inf
        self.regimes = np.zeros(len(REGIME_NAMES), dtype=np.int64)
        self.arrived = 0
        self.commanded = 0
        self.clipped = 0
        self.impaired = 0
        self.glancing = 0
        self.collisions = 0
        self.teleports = 0
        self.emergency_stops = 0
        self.skipped = 0
        self.decel_capped = 0
        self.red_light_stops = 0
        self.lane_end_stops = 0
        self.stop_leader_steps = 0
        self.entry_capped = 0
        self.lane_change_yields = 0
        self.lane_change_holds = 0
        self.own_request_steps = 0
        self.minor_link_stops = 0
        self.slow_link_steps = 0
        self.departs: dict[str, float] = {}
        self.travel_time = 0.0
        self.trips_done = 0

    def trips(self, t: float, departed: Iterable[str], arrived: Iterable[str]) -> None:
        """Count the arrivals of a step (every vehicle, the last step's included) and the
        travel times of those whose departure was seen."""
        self.t_now = t
        for vid in departed:
            self.departs[vid] = t
        for vid in arrived:
            self.arrived += 1
            self.arrived_warm += t > self.warm
            t0 = self.departs.pop(vid, None)
            if t0 is not None:
                self.travel_time += t - t0
                self.trips_done += 1

    def step(self, t: float, li: np.ndarray, dist: np.ndarray, mg: np.ndarray,
             vx: np.ndarray, v: np.ndarray, acc: np.ndarray, keys: np.ndarray) -> None:
        """One step's state of vehicles on the road (``measure_step``'s inputs: leader
        indices, distances and minimum gaps (m), leader speeds and speeds (m/s), applied
        accelerations (m/s2), metrics keys); a teleporting vehicle (a speed of about -1e9
        m/s) is left out."""
        if self.t0 is None:
            self.t0 = t
        self.t1 = t
        if len(keys) and keys.max() >= self._below.size:
            grown = np.zeros(max(int(keys.max()) + 1, 2 * self._below.size), dtype=bool)
            grown[:self._below.size] = self._below
            self._below = grown
        ssum, count, ttc, events = measure_step(li, dist, mg, vx, v, acc, keys, self._below,
                                                self.hard_braking)
        self.speed_sum += ssum
        self.samples += count
        self.min_ttc = min(self.min_ttc, ttc)
        self.hard_braking_events += events

    def add_regimes(self, reg: np.ndarray) -> None:
        if len(reg):
            self.regimes += np.bincount(reg, minlength=len(REGIME_NAMES))[:len(REGIME_NAMES)]

    def summary(self) -> dict[str, Any]:
        dur = 0.0 if self.t0 is None else self.t1 - self.t0
        tot = int(self.regimes.sum())
        out: dict[str, Any] = {
            "duration": dur, "vehicles": self.vehicles, "arrived": self.arrived,
            "flow": (self.arrived_warm / (self.t_now - self.warm) * 3600.0
                     if self.t_now > self.warm else 0.0),
            "warmup": self.warmup,
            "mean_speed": self.speed_sum / self.samples if self.samples else float("nan"),
            "hard_braking": self.hard_braking_events, "min_ttc": self.min_ttc,
            "clipped": self.clipped / self.commanded if self.commanded else 0.0,
            "share_impaired": self.impaired / tot if tot else 0.0,
            "share_glancing": self.glancing / tot if tot else 0.0,
            "collisions": self.collisions, "teleports": self.teleports,
            "emergency_stops": self.emergency_stops, "teleporting_steps": self.skipped,
            "decel_capped": self.decel_capped, "red_light_stops": self.red_light_stops,
            "lane_end_stops": self.lane_end_stops, "stop_leader_steps": self.stop_leader_steps,
            "entry_capped": self.entry_capped, "lane_change_yields": self.lane_change_yields,
            "lane_change_holds": self.lane_change_holds,
            "own_request_steps": self.own_request_steps,
            "minor_link_stops": self.minor_link_stops,
            "slow_link_steps": self.slow_link_steps,
            "mean_travel_time": (self.travel_time / self.trips_done if self.trips_done
                                 else float("nan")),
        }
        out.update(regime_shares(self.regimes))
        return out
