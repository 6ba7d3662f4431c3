"""Compiled kernel of ``idmts/highway-fast-v0``: highway-env's straight highway, re-stated in numba.

One call advances every environment of a batch by one agent step: all simulation frames, the
ego's action, every traffic driver's lane change (MOBIL) and acceleration (the package's law,
``idmts_env.models.laws.law``), the kinematic bicycle of every vehicle, the collisions, the
safety metrics, the observation and the reward. The semantics are those of highway-env 1.12's
``HighwayEnv`` with ``idmts_env.vehicles.DriverVehicle`` traffic (``idmts/highway-v1``); the
constants below carry highway-env's names.

State of a batch (``e`` environment, ``j`` vehicle, 0 the ego, 1.. the traffic in spawn order,
which is highway-env's ``road.vehicles`` order):

- ``VF[e, row, j]`` float64 rows ``X`` .. ``TSAT`` and the driver's parameters from ``PA``
  (``FIELDS`` order: a, b, s0, v0, T, delta, gamma, capacity);
- ``VI[e, row, j]`` int64 rows ``LANE`` .. ``COUNTED``;
- ``EF[e, col]`` and ``EI[e, col]``: the env's clock, the ego's target speed, the step's and
  episode's statistics and the reward terms;
- ``R[e]``: a splitmix64 generator state per environment;
- ``PP``: the traffic's perception (``idmts_env.sim.perception``) when the drivers are impaired,
  driver ``e * vehicles + j``: ``(hist, mem, pin, glancing, xi, RP)``, ``mem`` with the glance
  process in its last two columns (``G_OFF``, ``G_LEFT``) and ``RP[e]`` the perception's own
  generator (glance durations, error draws), so that impairment leaves the traffic's and the
  schedule's draws unchanged.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba.core.cpu import CPUTargetOptions

from ..models.laws import S_MIN, desired_gap_scalar, law, task_saturation_scalar
from ..sim.perception import GAP_CV, LAG, MEM_WIDTH, RATE_SD, RHO, perceive
from ..sim.random import normal, randint, uniform
from ..sim.random import seed_state as seed_state

# -- highway-env's constants (names as in highway-env) ------------------------------------------
LENGTH = 5.0
"""Vehicle length (m), ``Vehicle.LENGTH``."""
WIDTH = 2.0
"""Vehicle width (m), ``Vehicle.WIDTH``."""
MAX_SPEED = 40.0
"""``Vehicle.MAX_SPEED`` (m/s)."""
MIN_SPEED = -40.0
"""``Vehicle.MIN_SPEED`` (m/s)."""
LANE_WIDTH = 4.0
"""``AbstractLane.DEFAULT_WIDTH`` (m)."""
LANE_LENGTH = 10000.0
"""Length of ``RoadNetwork.straight_road_network``'s lanes (m)."""
SPEED_LIMIT = 30.0
"""Speed limit of highway-v0's lanes (m/s); caps the drivers' v0 as ``DriverVehicle`` does."""
TAU_ACC = 0.6
TAU_HEADING = 0.2
TAU_LATERAL = 0.6
TAU_PURSUIT = 0.5 * TAU_HEADING
KP_A = 1.0 / TAU_ACC
"""``ControlledVehicle.KP_A`` (1/s)."""
KP_HEADING = 1.0 / TAU_HEADING
"""``ControlledVehicle.KP_HEADING`` (1/s)."""
KP_LATERAL = 1.0 / TAU_LATERAL
"""``ControlledVehicle.KP_LATERAL`` (1/s)."""
MAX_STEERING_ANGLE = math.pi / 3.0
"""``ControlledVehicle.MAX_STEERING_ANGLE`` (rad)."""
ACC_MAX = 6.0
"""``IDMVehicle.ACC_MAX`` (m/s2): the traffic's largest acceleration command."""
MAX_BRAKING = 9.0
"""``DriverVehicle.MAX_BRAKING`` (m/s2): the traffic's largest deceleration command."""
POLITENESS = 0.0
"""``IDMVehicle.POLITENESS``: with 0 the followers' terms of MOBIL drop out."""
LANE_CHANGE_MIN_ACC_GAIN = 0.2
"""``IDMVehicle.LANE_CHANGE_MIN_ACC_GAIN`` (m/s2)."""
LANE_CHANGE_MAX_BRAKING_IMPOSED = 2.0
"""``IDMVehicle.LANE_CHANGE_MAX_BRAKING_IMPOSED`` (m/s2)."""
LANE_CHANGE_DELAY = 1.0
"""``IDMVehicle.LANE_CHANGE_DELAY`` (s)."""
PERCEPTION_DISTANCE = 5.0 * MAX_SPEED
"""``AbstractEnv.PERCEPTION_DISTANCE`` (m)."""
_DIAGONAL = math.sqrt(LENGTH ** 2 + WIDTH ** 2)
_EPS = 1e-2  # utils.not_zero
_TWO_PI = 2.0 * math.pi

# -- state layout --------------------------------------------------------------------------------
X, Y, HD, SP, TIMER, STEER, ACC, IMPX, IMPY, TTC, TSAT, DEM, PA = range(13)
NVF = PA + 8
LANE, TLANE, CRASHED, HASIMP, REG, MID, BRAKING, COUNTED, DSEL = range(9)
NVI = 9
(E_TIME, E_TSPD, S_FDR, S_CFR, S_BAR, S_MTS, S_MSPD, S_MTTC, S_HARD, S_HFR, S_COLL,
 P_HARD, P_COLL, P_MTTC, W_COLL, W_RIGHT, W_SPEED, W_ONROAD, S_DIST, S_IMP, S_GLN) = range(21)
NEF = 21
I_SPIDX, I_DONE, I_RESET, I_STEPS = range(4)
NEI = 4

# config arrays
(C_DT, C_DURATION, C_POLICY_DT, C_SPACING, C_EGO_SPACING, C_COLL_R, C_RIGHT_R, C_SPEED_R,
 C_RANGE_LO, C_RANGE_HI, C_HARD, C_ACC_LO, C_ACC_HI, C_STEER_LO, C_STEER_HI, C_EGO_VMIN,
 C_EGO_VMAX, C_DLEVEL, C_DFRAC) = range(19)
NCF = 19
"""Length of the fixed part of ``CF``; ``CF[NCF:]`` holds the schedule's intervals (t_start,
t_end pairs, s)."""
(K_N, K_LANES, K_FRAMES, K_ACTION, K_NTS, K_LONG, K_LAT, K_CLIP_ACT, K_OBS_VC, K_OBS_NF,
 K_OBS_NORM, K_OBS_ABS, K_OBS_BEHIND, K_OBS_CLIP, K_OFFROAD, K_NORM_REW, K_INIT_LANE,
 K_POOL, K_DSEL, K_NIV, K_NDRV, K_SCHED, K_IMP, K_OBS_TYPE, K_OBS_H) = range(25)
NCI = 25
"""Length of the fixed part of ``CI``; ``CI[NCI:]`` holds the schedule's driver indices."""
D_NONE, D_ALL, D_LIST, D_FRACTION = range(4)
"""How a schedule picks its drivers (``CI[K_DSEL]``): none, all, listed, a fraction."""
SCHED_NONE, SCHED_FIXED, SCHED_STOCHASTIC = range(3)
"""The schedule (``CI[K_SCHED]``): none, ``FixedIntervals``, ``StochasticEpisodes``; a fixed
schedule's intervals, or a stochastic one's tasks (``NTK`` numbers each: exposure, time share,
lognormal mu and sigma of the durations (s), mean gap (s), demand), follow ``NCF`` in ``CF``
(``CI[K_NIV]`` of them)."""
NTK = 6
NIP = 10
"""Numbers per task kind of the impairment blocks, at ``CF[CI[K_IMP]:]`` (``CI[K_IMP]`` 0: no
impairment), one block per task column of the schedule: reaction delay (s), glances (1/0),
lognormal mu and sigma of the off-road and of the on-road glances (s), noise (1/0), V_s,
sigma_r (1/s), correlation time (s); all zero: the kind does not impair."""
I_DELAY, I_GLANCE, I_OFF_MU, I_OFF_SIG, I_ON_MU, I_ON_SIG, I_NOISE, I_GAP_CV, I_RATE_SD, \
    I_CORR = range(NIP)
G_OFF, G_LEFT = MEM_WIDTH, MEM_WIDTH + 1
"""Columns of the perception memory beyond ``perceive``'s: looking away (1/0) and the time
left in the current glance (s), ``PerceptionPlan.off_road`` and ``.left``."""
DS_EXPOSED, DS_START, DS_END, DS_HORIZON = range(4)
"""Columns of ``DS[e, j, task]``, a driver's renewal process per task (``StochasticEpisodes``):
exposed (1/0), start and end of the latest episode (s), start of the next (s)."""

DISCRETE, CONTINUOUS = 0, 1
"""Action types: ``DiscreteMetaAction`` and ``ContinuousAction``."""
KINEMATICS, TIME_TO_COLLISION = 0, 1
"""Observation types (``CI[K_OBS_TYPE]``): ``KinematicObservation`` (``CI[K_OBS_VC]`` rows of
``CI[K_OBS_NF]`` features) and ``TimeToCollisionObservation`` (3 speeds x 3 lanes x
``CI[K_OBS_H]`` time cells); the batch holds either flat, one row per environment."""
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)
"""Meta-action codes (``DiscreteMetaAction.ACTIONS_ALL`` order)."""
FEATURES: tuple[str, ...] = ("presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h",
                             "cos_d", "sin_d", "long_off", "lat_off", "ang_off")
"""Kinematics features (``Vehicle.to_dict``), indexed by their kernel code."""

_NO_NRT: dict[str, bool] = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
_KERNEL: dict = {"cache": True, "error_model": "numpy", **_NO_NRT}
"""Options of the kernel's called functions: without numba's reference counting, a call with
array arguments costs no atomic increments (the batch's scratch arrays come from Python)."""

# -- highway-env's helpers -----------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def _not_zero(x):  # pragma: no cover - compiled
    if abs(x) > _EPS:
        return x
    return _EPS if x >= 0.0 else -_EPS


@nb.njit(cache=True, inline="always", error_model="numpy")
def _wrap_to_pi(x):  # pragma: no cover - compiled
    return ((x + math.pi) % _TWO_PI) - math.pi


@nb.njit(cache=True, inline="always", error_model="numpy")
def _clip(x, lo, hi):  # pragma: no cover - compiled
    return min(max(x, lo), hi)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _cos(x):  # pragma: no cover - compiled
    """cos x, without the library call for x = 0 (lane-keeping vehicles), where it is 1."""
    return 1.0 if x == 0.0 else math.cos(x)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _closest_lane(y, lanes):  # pragma: no cover - compiled
    """``RoadNetwork.get_closest_lane_index`` on parallel straight lanes: the lane whose centre
    is nearest to y, the lower index on a tie."""
    best = 0
    bd = abs(y)
    for i in range(1, lanes):
        d = abs(y - LANE_WIDTH * i)
        if d < bd:
            best = i
            bd = d
    return best


@nb.njit(cache=True, inline="always", error_model="numpy")
def _reachable(x, y, lane):  # pragma: no cover - compiled
    """``AbstractLane.is_reachable_from`` of a straight lane."""
    return abs(y - LANE_WIDTH * lane) <= 2.0 * LANE_WIDTH and 0.0 <= x < LANE_LENGTH + LENGTH


@nb.njit(cache=True, inline="always", error_model="numpy")
def _on_road(x, y, lane):  # pragma: no cover - compiled
    """``AbstractLane.on_lane`` (margin 0) of a straight lane."""
    return abs(y - LANE_WIDTH * lane) <= LANE_WIDTH / 2.0 and -LENGTH <= x < LANE_LENGTH + LENGTH


@nb.njit(cache=True, inline="always", error_model="numpy")
def _round_half_even(x):  # pragma: no cover - compiled
    f = math.floor(x)
    d = x - f
    if d > 0.5:
        return f + 1.0
    if d < 0.5:
        return f
    return f + 1.0 if f % 2.0 != 0.0 else f


@nb.njit(cache=True, inline="always", error_model="numpy")
def _speed_to_index(speed, TSP, nts):  # pragma: no cover - compiled
    """``MDPVehicle.speed_to_index``."""
    x = (speed - TSP[0]) / (TSP[nts - 1] - TSP[0])
    return np.int64(_clip(_round_half_even(x * (nts - 1)), 0.0, nts - 1.0))


# -- neighbours ----------------------------------------------------------------------------------
@nb.njit(**_KERNEL)
def build_lanes(e, VF, n, lanes, LL, LC):  # pragma: no cover - compiled
    """The vehicles on each lane as ``Road.neighbour_vehicles`` sees them (``on_lane`` with a
    1 m margin), in road order: ``LL[lane, :LC[lane]]``."""
    for ln in range(lanes):
        c = 0
        yc = LANE_WIDTH * ln
        for k in range(n):
            x = VF[e, X, k]
            if abs(VF[e, Y, k] - yc) <= LANE_WIDTH / 2.0 + 1.0 and \
                    -LENGTH <= x < LANE_LENGTH + LENGTH:
                LL[ln, c] = k
                c += 1
        LC[ln] = c


@nb.njit(cache=True, inline="always", error_model="numpy")
def neighbours(e, j, ln, VF, LL, LC):  # pragma: no cover - compiled
    """``Road.neighbour_vehicles(vehicle j, lane ln)``: (front, rear), -1 for none."""
    s = VF[e, X, j]
    front = -1
    rear = -1
    sf = 0.0
    sr = 0.0
    for idx in range(LC[ln]):
        k = LL[ln, idx]
        if k == j:
            continue
        sv = VF[e, X, k]
        if s <= sv and (front < 0 or sv <= sf):
            front = k
            sf = sv
        if sv < s and (rear < 0 or sv > sr):
            rear = k
            sr = sv
    return front, rear


# -- the law of a driver -------------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def law_of(e, asker, ego, front, VF, VI, EF, discrete):  # pragma: no cover - compiled
    """``DriverVehicle._law``: (acceleration m/s2, regime, gap m, approach rate m/s) of vehicle
    ``ego`` behind ``front`` as driver ``asker`` predicts it (-1: none; acceleration 0 without
    ``ego``). A traffic vehicle is predicted with its own parameters; the ego with the asker's
    parameters and the ego's target speed (``ControlledVehicle``) or the asker's v0."""
    if ego < 0:
        return 0.0, -1, math.inf, 0.0
    s, v, dv = stimulus(e, ego, front, VF)
    return law_on(e, asker, ego, s, v, dv, VF, VI, EF, discrete)


@nb.njit(cache=True, inline="always", error_model="numpy")
def stimulus(e, ego, front, VF):  # pragma: no cover - compiled
    """(bumper-to-bumper gap m, speed m/s, approach rate m/s) of vehicle ``ego`` behind
    ``front`` (-1: none; an infinite gap)."""
    v = VF[e, SP, ego]
    if front >= 0:
        s = (VF[e, X, front] - VF[e, X, ego]) - 0.5 * (LENGTH + LENGTH)
        dv = v - VF[e, SP, front] * _cos(VF[e, HD, front] - VF[e, HD, ego])
        return s, v, dv
    return math.inf, v, 0.0


@nb.njit(cache=True, inline="always", error_model="numpy")
def law_on(e, asker, ego, s, v, dv, VF, VI, EF, discrete):  # pragma: no cover - compiled
    """``law_of`` on a given stimulus (the true one, or what an impaired driver perceives);
    the gap and approach rate returned are those given."""
    p = asker if ego == 0 else ego
    a = VF[e, PA, p]
    b = VF[e, PA + 1, p]
    s0 = VF[e, PA + 2, p]
    v0 = VF[e, PA + 3, p]
    T = VF[e, PA + 4, p]
    delta = VF[e, PA + 5, p]
    gamma = VF[e, PA + 6, p]
    cap = VF[e, PA + 7, p]
    mid = VI[e, MID, p]
    demand = VF[e, DEM, ego] if ego > 0 else 0.0
    if ego == 0 and discrete:
        v0 = EF[e, E_TSPD]
    if v0 > SPEED_LIMIT:
        v0 = SPEED_LIMIT
    if v0 < 0.01:
        v0 = 0.01
    acc, reg = law(mid, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, cap)
    return acc, reg, s, dv


@nb.njit(**_KERNEL)
def mobil(e, j, ln, VF, VI, EF, LL, LC, discrete):  # pragma: no cover - compiled
    """``IDMVehicle.mobil(lane ln)`` of traffic vehicle j (no route, ``POLITENESS`` 0)."""
    new_front, new_rear = neighbours(e, j, ln, VF, LL, LC)
    new_following_pred_a = law_of(e, j, new_rear, j, VF, VI, EF, discrete)[0]
    if new_following_pred_a < -LANE_CHANGE_MAX_BRAKING_IMPOSED:
        return False
    old_front, old_rear = neighbours(e, j, VI[e, LANE, j], VF, LL, LC)
    self_pred_a = law_of(e, j, j, new_front, VF, VI, EF, discrete)[0]
    self_a = law_of(e, j, j, old_front, VF, VI, EF, discrete)[0]
    jerk = self_pred_a - self_a
    if POLITENESS != 0.0:  # pragma: no cover - compiled out
        new_following_a = law_of(e, j, new_rear, new_front, VF, VI, EF, discrete)[0]
        old_following_a = law_of(e, j, old_rear, j, VF, VI, EF, discrete)[0]
        old_following_pred_a = law_of(e, j, old_rear, old_front, VF, VI, EF, discrete)[0]
        jerk += POLITENESS * (new_following_pred_a - new_following_a + old_following_pred_a
                              - old_following_a)
    return not jerk < LANE_CHANGE_MIN_ACC_GAIN


@nb.njit(cache=True, inline="always", error_model="numpy")
def change_lane_policy(e, j, n, lanes, VF, VI, EF, LL, LC, discrete):  # pragma: no cover
    """``IDMVehicle.change_lane_policy`` of traffic vehicle j."""
    lane = VI[e, LANE, j]
    tl = VI[e, TLANE, j]
    if lane != tl:
        # abort if someone else is already changing into the same lane close ahead
        for k in range(n):
            if k == j or VI[e, LANE, k] == tl or (k == 0 and not discrete):
                continue
            if VI[e, TLANE, k] == tl:
                d = VF[e, X, k] - VF[e, X, j]
                v = max(VF[e, SP, j], 0.0)
                dv = v - VF[e, SP, k]
                d_star = desired_gap_scalar(v, dv, VF[e, PA, j], VF[e, PA + 1, j],
                                            VF[e, PA + 2, j], VF[e, PA + 4, j]) \
                    + 0.5 * (LENGTH + LENGTH)
                if 0.0 < d < d_star:
                    VI[e, TLANE, j] = lane
                    break
        return
    if not LANE_CHANGE_DELAY < VF[e, TIMER, j]:
        return
    VF[e, TIMER, j] = 0.0
    for ln in (lane - 1, lane + 1):
        if ln < 0 or ln >= lanes:
            continue
        if not _reachable(VF[e, X, j], VF[e, Y, j], ln):
            continue
        if abs(VF[e, SP, j]) < 1.0:
            continue
        if mobil(e, j, ln, VF, VI, EF, LL, LC, discrete):
            VI[e, TLANE, j] = ln


@nb.njit(cache=True, inline="always", error_model="numpy")
def steering_control(x, y, heading, speed, ln):  # pragma: no cover - compiled
    """``ControlledVehicle.steering_control`` towards the centre of straight lane ln (rad)."""
    lat = y - LANE_WIDTH * ln
    if lat == 0.0 and heading == 0.0:
        return 0.0  # the chain below gives exactly 0 here
    lateral_speed_command = -KP_LATERAL * lat
    heading_command = math.asin(_clip(lateral_speed_command / _not_zero(speed), -1.0, 1.0))
    heading_ref = 0.0 + _clip(heading_command, -math.pi / 4.0, math.pi / 4.0)
    heading_rate_command = KP_HEADING * _wrap_to_pi(heading_ref - heading)
    slip_angle = math.asin(_clip(LENGTH / 2.0 / _not_zero(speed) * heading_rate_command,
                                 -1.0, 1.0))
    steering_angle = math.atan(2.0 * math.tan(slip_angle))
    return _clip(steering_angle, -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE)


# -- collisions ----------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def _corners(x, y, h):  # pragma: no cover - compiled
    """``RoadObject.polygon`` without the closing point: 4 corners (x0, y0, ..., x3, y3)."""
    c = math.cos(h)
    s = math.sin(h)
    hl = LENGTH / 2.0
    hw = WIDTH / 2.0
    return (c * -hl - s * -hw + x, s * -hl + c * -hw + y,
            c * -hl - s * hw + x, s * -hl + c * hw + y,
            c * hl - s * hw + x, s * hl + c * hw + y,
            c * hl - s * -hw + x, s * hl + c * -hw + y)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _project(P, nx, ny):  # pragma: no cover - compiled
    lo = math.inf
    hi = -math.inf
    for i in range(4):
        p = P[2 * i] * nx + P[2 * i + 1] * ny
        lo = min(lo, p)
        hi = max(hi, p)
    return lo, hi


@nb.njit(cache=True, inline="always", error_model="numpy")
def _interval_distance(min_a, max_a, min_b, max_b):  # pragma: no cover - compiled
    return min_b - max_a if min_a < min_b else min_a - max_b


@nb.njit(**_KERNEL)
def polygons_intersecting(A, B, dax, day, dbx, dby):  # pragma: no cover - compiled
    """``utils.are_polygons_intersecting`` of two rectangles (corner tuples of ``_corners``)
    moving by (dax, day) and (dbx, dby): (intersecting, will intersect, translation x, y)."""
    intersecting = True
    will = True
    min_distance = math.inf
    tx = 0.0
    ty = 0.0
    cax = (A[0] + A[2] + A[4] + A[6]) / 4.0
    cay = (A[1] + A[3] + A[5] + A[7]) / 4.0
    cbx = (B[0] + B[2] + B[4] + B[6]) / 4.0
    cby = (B[1] + B[3] + B[5] + B[7]) / 4.0
    for poly in range(2):
        P = A if poly == 0 else B
        for i in range(4):
            i2 = (i + 1) % 4
            nx = -P[2 * i2 + 1] + P[2 * i + 1]
            ny = P[2 * i2] - P[2 * i]
            norm = math.sqrt(nx * nx + ny * ny)
            nx /= norm
            ny /= norm
            min_a, max_a = _project(A, nx, ny)
            min_b, max_b = _project(B, nx, ny)
            if _interval_distance(min_a, max_a, min_b, max_b) > 0.0:
                intersecting = False
            vp = nx * (dax - dbx) + ny * (day - dby)
            if vp < 0.0:
                min_a += vp
            else:
                max_a += vp
            distance = _interval_distance(min_a, max_a, min_b, max_b)
            if distance > 0.0:
                will = False
            if not intersecting and not will:
                return False, False, 0.0, 0.0
            if abs(distance) < min_distance:
                min_distance = abs(distance)
                if (cax - cbx) * nx + (cay - cby) * ny > 0.0:
                    tx, ty = nx, ny
                else:
                    tx, ty = -nx, -ny
    return intersecting, will, min_distance * tx, min_distance * ty


@nb.njit(**_KERNEL)
def handle_collisions(e, i, k, dt, VF, VI):  # pragma: no cover - compiled
    """``RoadObject.handle_collisions`` of vehicles i and k (both solid, both checked)."""
    dx = VF[e, X, k] - VF[e, X, i]
    dy = VF[e, Y, k] - VF[e, Y, i]
    thr = _DIAGONAL + VF[e, SP, i] * dt
    if abs(dx) > thr or abs(dy) > thr or math.sqrt(dx * dx + dy * dy) > thr:
        return
    hi = VF[e, HD, i]
    hk = VF[e, HD, k]
    A = _corners(VF[e, X, i], VF[e, Y, i], hi)
    B = _corners(VF[e, X, k], VF[e, Y, k], hk)
    vi = VF[e, SP, i]
    vk = VF[e, SP, k]
    inter, will, tx, ty = polygons_intersecting(
        A, B, vi * math.cos(hi) * dt, vi * math.sin(hi) * dt,
        vk * math.cos(hk) * dt, vk * math.sin(hk) * dt)
    if will:
        VF[e, IMPX, i] = tx / 2.0
        VF[e, IMPY, i] = ty / 2.0
        VF[e, IMPX, k] = -tx / 2.0
        VF[e, IMPY, k] = -ty / 2.0
        VI[e, HASIMP, i] = 1
        VI[e, HASIMP, k] = 1
    if inter:
        VI[e, CRASHED, i] = 1
        VI[e, CRASHED, k] = 1


@nb.njit(**_KERNEL)
def collisions(e, n, dt, VF, VI, SEL):  # pragma: no cover - compiled
    """``Road.step``'s collision checks: ``handle_collisions(i, k)`` for every pair i < k, in
    that order, of the pairs that can touch. A sweep along x (vehicles sorted by x in ``SEL``,
    mostly in spawn order already) finds the candidates; ``SEL[n:]`` holds their keys i n + k,
    sorted, so the checks run in highway-env's order."""
    top = 0.0
    for j in range(n):
        SEL[j] = j
        top = max(top, VF[e, SP, j])
    for a in range(1, n):  # insertion sort by x
        j = SEL[a]
        x = VF[e, X, j]
        b = a - 1
        while b >= 0 and VF[e, X, SEL[b]] > x:
            SEL[b + 1] = SEL[b]
            b -= 1
        SEL[b + 1] = j
    reach_max = _DIAGONAL + max(top, 0.0) * dt
    m = 0
    for a in range(n):
        i = SEL[a]
        xi = VF[e, X, i]
        for b in range(a + 1, n):
            kk = SEL[b]
            if VF[e, X, kk] - xi > reach_max:
                break
            lo = min(i, kk)
            hi = max(i, kk)
            reach = _DIAGONAL + VF[e, SP, lo] * dt
            if abs(VF[e, X, hi] - VF[e, X, lo]) <= reach and \
                    abs(VF[e, Y, hi] - VF[e, Y, lo]) <= reach:
                key = lo * n + hi
                c = n + m
                while c > n and SEL[c - 1] > key:
                    SEL[c] = SEL[c - 1]
                    c -= 1
                SEL[c] = key
                m += 1
    for c in range(n, n + m):
        handle_collisions(e, SEL[c] // n, SEL[c] % n, dt, VF, VI)


# -- one vehicle's frame -------------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def traffic_act(e, j, n, lanes, VF, VI, EF, LL, LC, discrete, kk, PP):  # pragma: no cover
    """``DriverVehicle.act`` of traffic vehicle j: lane change, steering, law, clipping; with
    ``kk`` >= 0 (the driver's perception step) the law on its own lane acts on what it
    perceives (``perceive``), lane changes and the target lane's leader on the truth."""
    if VI[e, CRASHED, j]:
        return
    change_lane_policy(e, j, n, lanes, VF, VI, EF, LL, LC, discrete)
    tl = VI[e, TLANE, j]
    steer = steering_control(VF[e, X, j], VF[e, Y, j], VF[e, HD, j], VF[e, SP, j], tl)
    lane = VI[e, LANE, j]
    front = neighbours(e, j, lane, VF, LL, LC)[0]
    s, v, dv = stimulus(e, j, front, VF)
    if kk >= 0:
        hist, mem, pin, glancing, xi, _ = PP
        ps, pv, pdv = perceive(e * n + j, kk, s, v, dv, pin, glancing, xi, hist, mem)
        acc, reg, _, _ = law_on(e, j, j, ps, pv, pdv, VF, VI, EF, discrete)
    else:
        acc, reg, _, _ = law_on(e, j, j, s, v, dv, VF, VI, EF, discrete)
    if lane != tl:
        front2 = neighbours(e, j, tl, VF, LL, LC)[0]
        acc2, reg2, _, _ = law_of(e, j, j, front2, VF, VI, EF, discrete)
        if acc2 < acc:
            acc = acc2
            reg = reg2
    acc = min(max(acc, -MAX_BRAKING), ACC_MAX)
    v = max(VF[e, SP, j], 0.0)
    VI[e, REG, j] = reg
    VF[e, TTC, j] = max(s, 0.0) / dv if (front >= 0 and dv > 0.0) else math.inf
    VF[e, TSAT, j] = task_saturation_scalar(max(s, S_MIN), v, VF[e, PA + 4, j],
                                            VF[e, DEM, j], VF[e, PA + 7, j])
    VF[e, STEER, j] = steer
    VF[e, ACC, j] = acc


@nb.njit(cache=True, inline="always", error_model="numpy")
def vehicle_step(e, j, dt, vmin, vmax, lanes, VF, VI):  # pragma: no cover - compiled
    """``Vehicle.step``: clip the action, integrate the kinematic bicycle, apply an impact."""
    sp = VF[e, SP, j]
    if VI[e, CRASHED, j]:
        VF[e, STEER, j] = 0.0
        VF[e, ACC, j] = -1.0 * sp
    if sp > vmax:
        VF[e, ACC, j] = min(VF[e, ACC, j], 1.0 * (vmax - sp))
    elif sp < vmin:
        VF[e, ACC, j] = max(VF[e, ACC, j], 1.0 * (vmin - sp))
    delta_f = VF[e, STEER, j]
    h = VF[e, HD, j]
    if delta_f == 0.0:
        beta = 0.0
        sb = 0.0
    else:
        beta = math.atan(0.5 * math.tan(delta_f))
        sb = math.sin(beta)
    if h + beta == 0.0:
        VF[e, X, j] += sp * dt
    else:
        VF[e, X, j] += sp * math.cos(h + beta) * dt
        VF[e, Y, j] += sp * math.sin(h + beta) * dt
    if VI[e, HASIMP, j]:
        VF[e, X, j] += VF[e, IMPX, j]
        VF[e, Y, j] += VF[e, IMPY, j]
        VI[e, CRASHED, j] = 1
        VI[e, HASIMP, j] = 0
    if sb != 0.0:
        VF[e, HD, j] = h + sp * sb / (LENGTH / 2.0) * dt
    VF[e, SP, j] = sp + VF[e, ACC, j] * dt
    VI[e, LANE, j] = _closest_lane(VF[e, Y, j], lanes)


@nb.njit(**_KERNEL)
def ego_ttc(e, VF, VI, LL, LC):  # pragma: no cover - compiled
    """``idmts_env.traffic.ttc_to_front`` of the ego (s)."""
    front = neighbours(e, 0, VI[e, LANE, 0], VF, LL, LC)[0]
    if front < 0:
        return math.inf
    s = (VF[e, X, front] - VF[e, X, 0]) - 0.5 * (LENGTH + LENGTH)
    dv = VF[e, SP, 0] - VF[e, SP, front] * _cos(VF[e, HD, front] - VF[e, HD, 0])
    if dv <= 0.0:
        return math.inf
    return max(s, 0.0) / dv


# -- observation and reward ----------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def _feature(e, k, code, VF, VI):  # pragma: no cover - compiled
    """``Vehicle.to_dict()[FEATURES[code]]`` of vehicle k (absolute; no route, so the
    destination features are 0)."""
    h = VF[e, HD, k]
    if code == 0:
        return 1.0
    if code == 1:
        return VF[e, X, k]
    if code == 2:
        return VF[e, Y, k]
    if code == 3:
        return VF[e, SP, k] * math.cos(h)
    if code == 4:
        return VF[e, SP, k] * math.sin(h)
    if code == 5:
        return h
    if code == 6:
        return math.cos(h)
    if code == 7:
        return math.sin(h)
    if code == 10:
        return VF[e, X, k]
    if code == 11:
        return VF[e, Y, k] - LANE_WIDTH * VI[e, LANE, k]
    if code == 12:
        return _wrap_to_pi(h)
    return 0.0


@nb.njit(**_KERNEL)
def observe(e, VF, VI, EI, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, SEL):  # pragma: no cover
    """The configured observation of the ego into ``obs[e]`` (flat, float32)."""
    if CI[K_OBS_TYPE] == TIME_TO_COLLISION:
        observe_ttc(e, VF, VI, EI, obs, CF, CI, TSP)
    else:
        observe_kinematics(e, VF, VI, obs, CI, OFEAT, FRLO, FRHI, FRHAS, SEL)


@nb.njit(**_KERNEL)
def observe_ttc(e, VF, VI, EI, obs, CF, CI, TSP):  # pragma: no cover - compiled
    """``TimeToCollisionObservation.observe`` of the ego into ``obs[e]`` (flat 3 x 3 x H).

    ``compute_ttc_grid`` on the straight road: for each target speed u of the ego and each
    other vehicle, the times to reach it at the points (0, cost 1) and (-+5 m, cost 0.5)
    (half the two lengths) with its speed projected on the ego's heading, quantised down and
    up to the agent's step (``CF[C_POLICY_DT]``; ``CI[K_OBS_H]`` cells over the horizon),
    raised to the cost in the vehicle's lane; then the ego's lane and its neighbours (1
    beyond the road) and its speed index and the neighbouring ones (clamped to the target
    speeds)."""
    n = CI[K_N]
    nts = CI[K_NTS]
    lanes = CI[K_LANES]
    hcells = CI[K_OBS_H]
    x0 = VF[e, X, 0]
    h0 = VF[e, HD, 0]
    si = EI[e, I_SPIDX]
    lane0 = VI[e, LANE, 0]
    for q in range(9 * hcells):
        obs[e, q] = 0.0
    for a in range(3):                      # the observed speed rows: index si - 1 .. si + 1
        h = min(max(si - 1 + a, 0), nts - 1)
        u = TSP[h]
        for c in range(3):                  # the observed lanes: lane0 - 1 .. lane0 + 1
            ln = lane0 - 1 + c
            base = (a * 3 + c) * hcells
            if ln < 0 or ln >= lanes:
                for t in range(hcells):
                    obs[e, base + t] = 1.0
                continue
            for k in range(1, n):
                if VI[e, LANE, k] != ln or u == VF[e, SP, k]:
                    continue
                proj = VF[e, SP, k] * math.cos(VF[e, HD, k] - h0)
                rel = _not_zero(u - proj)
                for m in range(3):
                    off = 0.0 if m == 0 else (-LENGTH if m == 1 else LENGTH)
                    cost = 1.0 if m == 0 else 0.5
                    ttc = (VF[e, X, k] - x0 + off) / rel
                    if ttc < 0.0:
                        continue
                    cell = ttc / CF[C_POLICY_DT]
                    for t in (np.int64(cell), np.int64(math.ceil(cell))):
                        if 0 <= t < hcells and obs[e, base + t] < cost:
                            obs[e, base + t] = cost


@nb.njit(**_KERNEL)
def observe_kinematics(e, VF, VI, obs, CI, OFEAT, FRLO, FRHI, FRHAS, SEL):  # pragma: no cover
    """``KinematicObservation.observe`` of the ego into ``obs[e]`` (rows of features, flat)."""
    n = CI[K_N]
    vc = CI[K_OBS_VC]
    nf = CI[K_OBS_NF]
    absolute = CI[K_OBS_ABS] != 0
    behind = CI[K_OBS_BEHIND] != 0
    x0 = VF[e, X, 0]
    y0 = VF[e, Y, 0]
    # candidates: within PERCEPTION_DISTANCE, and not behind unless see_behind
    nc = 0
    for k in range(1, n):
        dx = VF[e, X, k] - x0
        dy = VF[e, Y, k] - y0
        if math.sqrt(dx * dx + dy * dy) < PERCEPTION_DISTANCE and (behind or -2.0 * LENGTH < dx):
            SEL[nc] = k
            nc += 1
    count = min(nc, vc - 1)
    # stable selection of the `count` closest by |longitudinal distance|
    for r in range(count):
        best = r
        bd = abs(VF[e, X, SEL[r]] - x0)
        for q in range(r + 1, nc):
            d = abs(VF[e, X, SEL[q]] - x0)
            if d < bd or (d == bd and SEL[q] < SEL[best]):
                best = q
                bd = d
        if best != r:
            tmp = SEL[best]
            for q in range(best, r, -1):  # keep the others' order (stable)
                SEL[q] = SEL[q - 1]
            SEL[r] = tmp
    for row in range(vc):
        for f in range(nf):
            if row > count:
                obs[e, row * nf + f] = 0.0
                continue
            code = OFEAT[f]
            k = 0 if row == 0 else SEL[row - 1]
            val = _feature(e, k, code, VF, VI)
            if row > 0 and not absolute and 1 <= code <= 4:
                val -= _feature(e, 0, code, VF, VI)
            if CI[K_OBS_NORM] and FRHAS[f]:
                val = -1.0 + (val - FRLO[f]) * 2.0 / (FRHI[f] - FRLO[f])
                if CI[K_OBS_CLIP]:
                    val = _clip(val, -1.0, 1.0)
            obs[e, row * nf + f] = val


@nb.njit(**_KERNEL)
def reward_terms(e, VF, VI, EF, CF, CI):  # pragma: no cover - compiled
    """``HighwayEnv._rewards`` into ``EF[e, W_COLL:W_ONROAD + 1]``; returns ``_reward``."""
    lanes = CI[K_LANES]
    lane = VI[e, TLANE, 0] if CI[K_ACTION] == DISCRETE else VI[e, LANE, 0]
    fwd = VF[e, SP, 0] * math.cos(VF[e, HD, 0])
    lo = CF[C_RANGE_LO]
    hi = CF[C_RANGE_HI]
    scaled = 0.0 + (fwd - lo) * (1.0 - 0.0) / (hi - lo)
    coll = 1.0 if VI[e, CRASHED, 0] else 0.0
    right = lane / max(lanes - 1, 1)
    speed = _clip(scaled, 0.0, 1.0)
    onroad = 1.0 if _on_road(VF[e, X, 0], VF[e, Y, 0], VI[e, LANE, 0]) else 0.0
    EF[e, W_COLL] = coll
    EF[e, W_RIGHT] = right
    EF[e, W_SPEED] = speed
    EF[e, W_ONROAD] = onroad
    r = 0.0 + CF[C_COLL_R] * coll
    r = r + CF[C_RIGHT_R] * right
    r = r + CF[C_SPEED_R] * speed
    if CI[K_NORM_REW]:
        lo = CF[C_COLL_R]
        hi = CF[C_SPEED_R] + CF[C_RIGHT_R]
        r = 0.0 + (r - lo) * (1.0 - 0.0) / (hi - lo)
    return r * onroad


# -- the distraction schedules ------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def _push(e, j, q, start, R, DS, CF):  # pragma: no cover - compiled
    """``StochasticEpisodes._push``: an episode of task q from ``start``, then the next start."""
    o = NCF + NTK * q
    end = start + math.exp(CF[o + 2] + CF[o + 3] * normal(R, e))
    DS[e, j, q, DS_START] = start
    DS[e, j, q, DS_END] = end
    DS[e, j, q, DS_HORIZON] = end + CF[o + 4] * -math.log(1.0 - uniform(R, e))


@nb.njit(cache=True, inline="always", error_model="numpy")
def start_episodes(e, n, VI, R, DS, CF, CI):  # pragma: no cover - compiled
    """``StochasticEpisodes._reset`` for the schedule's drivers: exposure per task, and a
    stationary start (in an episode with probability of the task's time share)."""
    for j in range(1, n):
        for q in range(CI[K_NIV]):
            o = NCF + NTK * q
            DS[e, j, q, DS_EXPOSED] = 0.0
            DS[e, j, q, DS_START] = -math.inf
            DS[e, j, q, DS_END] = -math.inf
            DS[e, j, q, DS_HORIZON] = math.inf
            if not VI[e, DSEL, j]:
                continue
            if uniform(R, e) < CF[o]:
                DS[e, j, q, DS_EXPOSED] = 1.0
                if uniform(R, e) < CF[o + 1]:
                    _push(e, j, q, 0.0, R, DS, CF)
                else:
                    DS[e, j, q, DS_HORIZON] = CF[o + 4] * -math.log(1.0 - uniform(R, e))


# -- the schedules' drivers and demand ---------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def select_drivers(e, n, VI, R, CF, CI, SEL):  # pragma: no cover - compiled
    """The schedule's drivers (``DistractionSchedule.reset``): ``VI[e, DSEL, 1:]``; schedule
    index i is traffic vehicle i + 1 (spawn order). A fraction picks round(fraction n) drivers
    at random without replacement (a partial Fisher-Yates shuffle)."""
    mode = CI[K_DSEL]
    m = n - 1
    if mode == D_ALL:
        for j in range(1, n):
            VI[e, DSEL, j] = 1
    elif mode == D_LIST:
        for q in range(CI[K_NDRV]):
            i = CI[NCI + q]
            if 0 <= i < m:
                VI[e, DSEL, i + 1] = 1
    elif mode == D_FRACTION:
        kk = min(np.int64(_round_half_even(CF[C_DFRAC] * m)), m)
        for i in range(m):
            SEL[i] = i
        for q in range(kk):
            r = q + randint(R, e, m - q)
            tmp = SEL[q]
            SEL[q] = SEL[r]
            SEL[r] = tmp
            VI[e, DSEL, SEL[q] + 1] = 1


@nb.njit(cache=True, inline="always", error_model="numpy")
def set_demand(e, t, n, VF, VI, EF, R, DS, CF, CI):  # pragma: no cover - compiled
    """``TrafficDistraction.apply(t)`` of the schedule (additive) for the schedule's drivers:
    a fixed schedule's level times the intervals holding t; a stochastic one's demands of the
    tasks in an episode at t (episodes drawn as time reaches them), times ``C_DLEVEL`` (its
    ``demand_scale``)."""
    d = 0.0
    if CI[K_SCHED] == SCHED_FIXED:
        for q in range(CI[K_NIV]):
            if CF[NCF + 2 * q] <= t < CF[NCF + 2 * q + 1]:
                d += CF[C_DLEVEL]
    c = 0
    for j in range(1, n):
        dj = d if VI[e, DSEL, j] else 0.0
        if CI[K_SCHED] == SCHED_STOCHASTIC and VI[e, DSEL, j]:
            dj = 0.0
            for q in range(CI[K_NIV]):
                if DS[e, j, q, DS_EXPOSED] == 0.0:
                    continue
                while DS[e, j, q, DS_HORIZON] <= t:
                    _push(e, j, q, DS[e, j, q, DS_HORIZON], R, DS, CF)
                if DS[e, j, q, DS_START] <= t < DS[e, j, q, DS_END]:
                    dj += CF[NCF + NTK * q + 5]
            dj *= CF[C_DLEVEL]
        VF[e, DEM, j] = dj
        c += dj > 0.0
    EF[e, S_DIST] = c


@nb.njit(cache=True, inline="always", error_model="numpy")
def _task_active(e, j, q, t, VF, VI, DS, CI):  # pragma: no cover - compiled
    """Whether traffic driver j does task column q at t (``active_tasks``; after
    ``set_demand`` at t)."""
    if CI[K_SCHED] == SCHED_FIXED:
        return VF[e, DEM, j] > 0.0
    return (VI[e, DSEL, j] != 0 and DS[e, j, q, DS_EXPOSED] != 0.0
            and DS[e, j, q, DS_START] <= t < DS[e, j, q, DS_END])


@nb.njit(cache=True, inline="always", error_model="numpy")
def plan_step(e, t, n, dt, VF, VI, EF, DS, CF, CI, PP):  # pragma: no cover - compiled
    """``PerceptionPlan.step`` of every traffic driver at t: the impairment of the tasks it
    does (``TaskImpairments.of_active``: the longest delay, the first active kind's glances,
    the errors combined as ``Impairment.combine``) as ``perceive``'s inputs, the glance
    process advanced by dt, and the error draws; counts the impaired and glancing drivers."""
    hist, mem, pin, glancing, xi, RP = PP
    o0 = CI[K_IMP]
    n_imp = 0
    n_gln = 0
    for j in range(1, n):
        i = e * n + j
        delay = 0.0
        go = -1
        noisy = False
        gcv = 0.0
        rsd = 0.0
        corr = math.inf
        if CI[K_SCHED] != SCHED_NONE:
            for q in range(CI[K_NIV] if CI[K_SCHED] == SCHED_STOCHASTIC else 1):
                if not _task_active(e, j, q, t, VF, VI, DS, CI):
                    continue
                o = o0 + NIP * q
                delay = max(delay, CF[o + I_DELAY])
                if go < 0 and CF[o + I_GLANCE] != 0.0:
                    go = o
                if CF[o + I_NOISE] != 0.0:
                    if noisy:
                        gcv = max(gcv, CF[o + I_GAP_CV])
                        rsd = max(rsd, CF[o + I_RATE_SD])
                        corr = min(corr, CF[o + I_CORR])
                    else:
                        gcv = CF[o + I_GAP_CV]
                        rsd = CF[o + I_RATE_SD]
                        corr = CF[o + I_CORR]
                    noisy = True
        pin[i, LAG] = delay / dt
        pin[i, RHO] = math.exp(-dt / corr) if noisy else 1.0
        pin[i, GAP_CV] = gcv
        pin[i, RATE_SD] = rsd
        if noisy:
            xi[i, 0] = normal(RP, e)
            xi[i, 1] = normal(RP, e)
        if go < 0:
            mem[i, G_OFF] = 0.0
            mem[i, G_LEFT] = 0.0
        else:
            if mem[i, G_LEFT] <= 0.0:   # a task starts with a glance away, then alternates
                off = mem[i, G_OFF] == 0.0
                mem[i, G_OFF] = 1.0 if off else 0.0
                c = go + (I_OFF_MU if off else I_ON_MU)
                mem[i, G_LEFT] += math.exp(CF[c] + CF[c + 1] * normal(RP, e))
            mem[i, G_LEFT] -= dt
        glancing[i] = mem[i, G_OFF]
        n_imp += delay > 0.0 or go >= 0 or noisy
        n_gln += mem[i, G_OFF] != 0.0
    EF[e, S_IMP] = n_imp
    EF[e, S_GLN] = n_gln


# -- reset and step ------------------------------------------------------------------------------
@nb.njit(**_KERNEL)
def reset_env(e, VF, VI, EF, EI, R, DS, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, POOL, PMID,
              LL, LC, SEL, PP):  # pragma: no cover - compiled
    """Place the ego and the traffic as ``HighwayEnv._create_vehicles`` does."""
    n = CI[K_N]
    lanes = CI[K_LANES]
    shrink = math.exp(-5.0 / 40.0 * lanes)
    for j in range(n):
        VF[e, HD, j] = 0.0
        VF[e, STEER, j] = 0.0
        VF[e, ACC, j] = 0.0
        VF[e, IMPX, j] = 0.0
        VF[e, IMPY, j] = 0.0
        VF[e, TTC, j] = math.inf
        VF[e, TSAT, j] = 0.0
        VI[e, CRASHED, j] = 0
        VI[e, HASIMP, j] = 0
        VI[e, REG, j] = -1
        VI[e, BRAKING, j] = 0
        VI[e, COUNTED, j] = 0
        VF[e, DEM, j] = 0.0
        VI[e, DSEL, j] = 0
    if CI[K_IMP]:            # fresh drivers: no stimulus seen, no glance, the true stimulus
        _, mem, pin, glancing, _, _ = PP
        for j in range(n):
            i = e * n + j
            for c in range(mem.shape[1]):
                mem[i, c] = 0.0
            pin[i, LAG] = 0.0
            pin[i, RHO] = 1.0
            pin[i, GAP_CV] = 0.0
            pin[i, RATE_SD] = 0.0
            glancing[i] = 0.0
        EF[e, S_IMP] = 0.0
        EF[e, S_GLN] = 0.0
    # the ego: Vehicle.create_random(speed=25, lane_id=initial_lane_id, spacing=ego_spacing)
    lane = CI[K_INIT_LANE] if CI[K_INIT_LANE] >= 0 else randint(R, e, lanes)
    speed = 25.0
    offset = CF[C_EGO_SPACING] * (12.0 + 1.0 * speed) * shrink
    x0 = 3.0 * offset + offset * (0.9 + 0.2 * uniform(R, e))
    VF[e, X, 0] = x0
    VF[e, Y, 0] = LANE_WIDTH * lane
    VF[e, SP, 0] = speed
    VF[e, TIMER, 0] = 0.0
    VI[e, LANE, 0] = lane
    VI[e, TLANE, 0] = lane
    for f in range(8):
        VF[e, PA + f, 0] = POOL[0, f]  # unused: the ego has no driver
    VI[e, MID, 0] = PMID[0]
    if CI[K_ACTION] == DISCRETE:
        idx = _speed_to_index(speed, TSP, CI[K_NTS])
        EI[e, I_SPIDX] = idx
        EF[e, E_TSPD] = TSP[idx]
    else:
        EI[e, I_SPIDX] = 0
        EF[e, E_TSPD] = speed
    xmax = x0
    # the traffic: create_random(spacing=1 / vehicles_density), then a driver
    for j in range(1, n):
        lane = randint(R, e, lanes)
        speed = 0.7 * SPEED_LIMIT + (0.8 * SPEED_LIMIT - 0.7 * SPEED_LIMIT) * uniform(R, e)
        offset = CF[C_SPACING] * (12.0 + 1.0 * speed) * shrink
        x = xmax + offset * (0.9 + 0.2 * uniform(R, e))
        xmax = max(xmax, x)
        y = LANE_WIDTH * lane
        VF[e, X, j] = x
        VF[e, Y, j] = y
        VF[e, SP, j] = speed
        VF[e, TIMER, j] = ((x + y) * math.pi) % LANE_CHANGE_DELAY
        VI[e, LANE, j] = lane
        VI[e, TLANE, j] = lane
        d = randint(R, e, CI[K_POOL])
        for f in range(8):
            VF[e, PA + f, j] = POOL[d, f]
        VI[e, MID, j] = PMID[d]
    select_drivers(e, n, VI, R, CF, CI, SEL)
    if CI[K_SCHED] == SCHED_STOCHASTIC:
        start_episodes(e, n, VI, R, DS, CF, CI)
    set_demand(e, 0.0, n, VF, VI, EF, R, DS, CF, CI)
    EF[e, E_TIME] = 0.0
    for c in range(S_FDR, P_MTTC + 1):
        EF[e, c] = 0.0
    EF[e, S_MTTC] = math.inf
    EF[e, P_MTTC] = math.inf
    tot = 0.0
    for j in range(n):
        tot += VF[e, SP, j]
    EF[e, S_MSPD] = tot / n
    EI[e, I_DONE] = 0
    EI[e, I_STEPS] = 0
    build_lanes(e, VF, n, lanes, LL, LC)
    observe(e, VF, VI, EI, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, SEL)
    reward_terms(e, VF, VI, EF, CF, CI)


@nb.njit(**_KERNEL)
def _apply_action(e, act, VF, VI, EF, EI, CF, CI, TSP, ACODES):  # pragma: no cover
    """``action_type.act(action)`` of the ego at the first frame of a step."""
    if CI[K_ACTION] == DISCRETE:
        code = ACODES[np.int64(act[0])]
        nts = CI[K_NTS]
        if code == FASTER or code == SLOWER:
            idx = _speed_to_index(VF[e, SP, 0], TSP, nts) + (1 if code == FASTER else -1)
            idx = min(max(idx, 0), nts - 1)
            EI[e, I_SPIDX] = idx
            EF[e, E_TSPD] = TSP[idx]
        elif code == LANE_LEFT or code == LANE_RIGHT:
            tl = VI[e, TLANE, 0] + (-1 if code == LANE_LEFT else 1)
            tl = min(max(tl, 0), CI[K_LANES] - 1)
            if _reachable(VF[e, X, 0], VF[e, Y, 0], tl):
                VI[e, TLANE, 0] = tl
        return
    a0 = act[0]
    a1 = act[1]
    if CI[K_CLIP_ACT]:
        a0 = _clip(a0, -1.0, 1.0)
        a1 = _clip(a1, -1.0, 1.0)
    acc = 0.0
    steer = 0.0
    if CI[K_LONG] and CI[K_LAT]:
        acc = CF[C_ACC_LO] + (a0 + 1.0) * (CF[C_ACC_HI] - CF[C_ACC_LO]) / 2.0
        steer = CF[C_STEER_LO] + (a1 + 1.0) * (CF[C_STEER_HI] - CF[C_STEER_LO]) / 2.0
    elif CI[K_LONG]:
        acc = CF[C_ACC_LO] + (a0 + 1.0) * (CF[C_ACC_HI] - CF[C_ACC_LO]) / 2.0
    else:
        steer = CF[C_STEER_LO] + (a0 + 1.0) * (CF[C_STEER_HI] - CF[C_STEER_LO]) / 2.0
    VF[e, ACC, 0] = acc
    VF[e, STEER, 0] = steer


@nb.njit(**_KERNEL)
def step_env(e, act, VF, VI, EF, EI, R, DS, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, ACODES,
             LL, LC, SEL, PP):  # pragma: no cover - compiled
    """One agent step of environment e (``AbstractEnv.step``); returns (reward, terminated,
    truncated)."""
    n = CI[K_N]
    lanes = CI[K_LANES]
    dt = CF[C_DT]
    discrete = CI[K_ACTION] == DISCRETE
    thr = CF[C_HARD]
    build_lanes(e, VF, n, lanes, LL, LC)
    n_reg0 = 0
    n_reg1 = 0
    n_reg2 = 0
    ts_sum = 0.0
    ts_n = 0
    sp_sum = 0.0
    sp_n = 0
    min_ttc = math.inf
    hard = 0
    hard_frames = 0
    coll = 0
    for frame in range(CI[K_FRAMES]):
        if frame == 0:
            _apply_action(e, act, VF, VI, EF, EI, CF, CI, TSP, ACODES)
        t = (EI[e, I_STEPS] + frame) * dt
        if CI[K_DSEL] != D_NONE:
            set_demand(e, t, n, VF, VI, EF, R, DS, CF, CI)
        # the drivers perceive from their second frame on, as DriverVehicle records its
        # stimuli from its first step
        kk = EI[e, I_STEPS] + frame - 1 if CI[K_IMP] else -1
        if kk >= 0:
            plan_step(e, t, n, dt, VF, VI, EF, DS, CF, CI, PP)
        # road.act()
        if discrete:
            VF[e, STEER, 0] = steering_control(VF[e, X, 0], VF[e, Y, 0], VF[e, HD, 0],
                                               VF[e, SP, 0], VI[e, TLANE, 0])
            VF[e, ACC, 0] = KP_A * (EF[e, E_TSPD] - VF[e, SP, 0])
        for j in range(1, n):
            traffic_act(e, j, n, lanes, VF, VI, EF, LL, LC, discrete, kk, PP)
        # road.step(dt)
        for j in range(n):
            if j > 0:
                if not VI[e, CRASHED, j]:
                    floor = -max(VF[e, SP, j], 0.0) / dt
                    if VF[e, ACC, j] < floor:
                        VF[e, ACC, j] = floor
                VF[e, TIMER, j] += dt
                vehicle_step(e, j, dt, MIN_SPEED, MAX_SPEED, lanes, VF, VI)
            else:
                vehicle_step(e, j, dt, CF[C_EGO_VMIN], CF[C_EGO_VMAX], lanes, VF, VI)
        collisions(e, n, dt, VF, VI, SEL)
        build_lanes(e, VF, n, lanes, LL, LC)
        # the frame's metrics (idmts_env.traffic.SafetyMetrics.frame over all vehicles)
        mt = ego_ttc(e, VF, VI, LL, LC)
        for j in range(n):
            if j > 0:
                reg = VI[e, REG, j]
                if reg >= 0:
                    if reg == 0:
                        n_reg0 += 1
                    elif reg == 1:
                        n_reg1 += 1
                    else:
                        n_reg2 += 1
                    ts_sum += VF[e, TSAT, j]
                    ts_n += 1
                if VF[e, TTC, j] < mt:
                    mt = VF[e, TTC, j]
            sp_sum += VF[e, SP, j]
            sp_n += 1
            if VF[e, ACC, j] < thr and not VI[e, CRASHED, j]:
                hard_frames += 1
                if not VI[e, BRAKING, j]:
                    VI[e, BRAKING, j] = 1
                    hard += 1
            else:
                VI[e, BRAKING, j] = 0
            if VI[e, CRASHED, j] and not VI[e, COUNTED, j]:
                VI[e, COUNTED, j] = 1
                coll += 1
        min_ttc = min(min_ttc, mt)
    EI[e, I_STEPS] += CI[K_FRAMES]
    EF[e, E_TIME] += CF[C_POLICY_DT]
    tot = max(n_reg0 + n_reg1 + n_reg2, 1)
    EF[e, S_FDR] = n_reg0 / tot
    EF[e, S_CFR] = n_reg1 / tot
    EF[e, S_BAR] = n_reg2 / tot
    EF[e, S_MTS] = ts_sum / ts_n if ts_n else 0.0
    EF[e, S_MSPD] = sp_sum / sp_n if sp_n else 0.0
    EF[e, S_MTTC] = min_ttc
    EF[e, S_HARD] = hard
    EF[e, S_HFR] = hard_frames
    EF[e, S_COLL] = coll
    EF[e, P_HARD] += hard
    EF[e, P_COLL] += coll
    EF[e, P_MTTC] = min(EF[e, P_MTTC], min_ttc)
    observe(e, VF, VI, EI, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, SEL)
    rew = reward_terms(e, VF, VI, EF, CF, CI)
    term = VI[e, CRASHED, 0] != 0 or (CI[K_OFFROAD] != 0 and EF[e, W_ONROAD] == 0.0)
    trunc = EF[e, E_TIME] >= CF[C_DURATION]
    return rew, term, trunc


@nb.njit(**_KERNEL)
def step_batch(actions, autoreset, VF, VI, EF, EI, R, DS, obs, rew, term, trunc, CF, CI, TSP,
               OFEAT, FRLO, FRHI, FRHAS, ACODES, POOL, PMID, LL, LC, SEL,
               PP):  # pragma: no cover - compiled
    """One agent step of every environment; with ``autoreset`` an environment that ended on the
    previous call is reset instead (reward 0, not terminated or truncated; ``EI[e, I_RESET]``).
    ``LL`` (lanes, vehicles), ``LC`` (lanes,) and ``SEL`` (vehicles (vehicles + 1) / 2,) are
    int64 scratch; ``PP`` the perception state (module docstring)."""
    for e in range(VF.shape[0]):
        if autoreset and EI[e, I_DONE]:
            reset_env(e, VF, VI, EF, EI, R, DS, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, POOL,
                      PMID, LL, LC, SEL, PP)
            EI[e, I_RESET] = 1
            rew[e] = 0.0
            term[e] = False
            trunc[e] = False
            continue
        EI[e, I_RESET] = 0
        r, te, tr = step_env(e, actions[e], VF, VI, EF, EI, R, DS, obs, CF, CI, TSP, OFEAT, FRLO,
                             FRHI, FRHAS, ACODES, LL, LC, SEL, PP)
        rew[e] = r
        term[e] = te
        trunc[e] = tr
        EI[e, I_DONE] = 1 if (te or tr) else 0


@nb.njit(**_KERNEL)
def reset_batch(mask, VF, VI, EF, EI, R, DS, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, POOL,
                PMID, LL, LC, SEL, PP):  # pragma: no cover - compiled
    """Reset the environments of ``mask`` (scratch as ``step_batch``)."""
    for e in range(VF.shape[0]):
        if mask[e]:
            reset_env(e, VF, VI, EF, EI, R, DS, obs, CF, CI, TSP, OFEAT, FRLO, FRHI, FRHAS, POOL,
                      PMID, LL, LC, SEL, PP)
            EI[e, I_RESET] = 1
