"""Single-lane chains of N vehicles: a ring road (Sugiyama-style) or an open platoon behind a
prescribed head vehicle; per-vehicle parameters, task demand and optional acceleration override.

Vehicles are ordered front to back: vehicle i follows vehicle i-1. On a ring of length L,
vehicle 0 follows vehicle N-1 one lap ahead (positions are kept unwrapped). In a platoon,
vehicle 0 follows the head trajectory. Same law and integrator as everywhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from ..impairment import Impairment
from ..models.laws import law, model_id
from ..models.params import FIELDS, DriverParams
from .follow import FASTMATH
from .integrator import ballistic
from .perception import PerceptionPlan, new_state, perceive


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _chain_core(perceived, model, x, v, length, ring_length, head_rear, head_v, dem, override,
                dt, P, acc_out, reg_out, gap_out, k, pin, glance, xi, hist,
                mem):  # pragma: no cover - compiled
    """One step of ``chain_step`` (``perceived`` False, a constant of each call site) or of
    ``chain_step_perceived`` (True); see those two for the arguments."""
    n = x.shape[0]
    for i in range(n):
        if i == 0:
            if ring_length > 0.0:
                rear = x[n - 1] + ring_length - length[n - 1]
                vl = v[n - 1]
            else:
                rear = head_rear
                vl = head_v
        else:
            rear = x[i - 1] - length[i - 1]
            vl = v[i - 1]
        gap = rear - x[i]
        s, vi, dvi = gap, v[i], v[i] - vl
        if perceived:
            s, vi, dvi = perceive(i, k, gap, v[i], v[i] - vl, pin, glance, xi, hist, mem)
        acc, reg = law(model, s, vi, dvi, P[0, i], P[1, i], P[2, i], P[3, i], P[4, i], P[5, i],
                       P[6, i], dem[i], P[7, i])
        if not np.isnan(override[i]):
            acc = override[i]
        acc_out[i] = acc
        reg_out[i] = reg
        gap_out[i] = gap
    for i in range(n):
        x[i], v[i] = ballistic(x[i], v[i], acc_out[i], dt)


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def chain_step(model, x, v, length, ring_length, head_rear, head_v, dem, override, dt, P,
               acc_out, reg_out, gap_out):  # pragma: no cover - compiled
    """Advance every vehicle of a chain by one ballistic step, in place.

    Parameters
    ----------
    model : int
        Model id (``IDM``, ``IDM_PLUS`` or ``IDMTS``).
    x, v, length : numpy.ndarray
        Front positions (m, unwrapped), speeds (m/s, both updated) and lengths (m).
    ring_length : float
        Circumference of the ring (m); 0 for a platoon behind a head vehicle.
    head_rear, head_v : float
        Rear position (m) and speed (m/s) of the platoon's head vehicle.
    dem : numpy.ndarray
        Task demand of each vehicle (units of nominal task capacity).
    override : numpy.ndarray
        Acceleration replacing vehicle i's law when not NaN (m/s2): an automated vehicle.
    dt : float
        Time step (s).
    P : numpy.ndarray
        Driver parameters, shape (len(FIELDS), N), rows in ``FIELDS`` order: a (m/s2), b
        (m/s2), s0 (m), v0 (m/s), T (s), delta, gamma and capacity (dimensionless).
    acc_out, reg_out, gap_out : numpy.ndarray
        Output accelerations (m/s2), regimes and gaps (m) at the start of the step.
    """
    none = np.empty((0, 0))
    _chain_core(False, model, x, v, length, ring_length, head_rear, head_v, dem, override, dt,
                P, acc_out, reg_out, gap_out, 0, none, np.empty(0, np.bool_), none,
                np.empty((0, 0, 3)), none)


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def chain_step_perceived(model, x, v, length, ring_length, head_rear, head_v, dem, override, dt,
                         P, acc_out, reg_out, gap_out, k, pin, glance, xi, hist,
                         mem):  # pragma: no cover - compiled
    """``chain_step`` with impaired drivers: the law acts on what each one perceives.

    Parameters
    ----------
    model, x, v, length, ring_length, head_rear, head_v, dem, override, dt, P
        As in ``chain_step``.
    acc_out, reg_out, gap_out
        As in ``chain_step``.
    k : int
        Step number of the perception state (0 at its first step).
    pin, glance, xi : numpy.ndarray
        This step's inputs of ``idmts_env.sim.perception.perceive`` (shapes (N, 4), (N,),
        (N, 2); ``idmts_env.sim.perception.PerceptionPlan.step``).
    hist, mem : numpy.ndarray
        Perception state of the vehicles (``new_state``), updated in place.
    """
    _chain_core(True, model, x, v, length, ring_length, head_rear, head_v, dem, override, dt,
                P, acc_out, reg_out, gap_out, k, pin, glance, xi, hist, mem)


RING_STAT_NAMES: tuple[str, ...] = (
    "sum_mean_speed", "sum_speed_std", "min_gap", "min_ttc", "hard_braking", "collisions",
    "steps_fdr", "steps_cfr", "steps_bar", "steps", "ego_acc", "contacts", "human_steps")
"""Entries of the statistics vector that ``advance_ring`` fills, in order (index constants
``RS_*``): sums over the integration steps of the mean speed (m/s) and of the speed spread
(m/s) across vehicles, minimum gap (m) and time-to-collision (s), hard-braking events and new
collisions (counts), human vehicle-steps in each regime, integration steps, the controlled
vehicle's last acceleration (m/s2), vehicle-steps in contact and human vehicle-steps."""

(RS_SUM_SPEED, RS_SUM_STD, RS_MIN_GAP, RS_MIN_TTC, RS_HARD_BRAKING, RS_COLLISIONS, RS_FDR,
 RS_CFR, RS_BAR, RS_STEPS, RS_EGO_ACC, RS_CONTACTS, RS_HUMAN_STEPS) = range(len(RING_STAT_NAMES))


@nb.njit(cache=True, error_model="numpy")
def _advance_core(perceived, model, x, v, length, ring_length, dem, override, dt, n_sub, P, acc,
                  reg, gap, vs, ctrl, cmd, safe, b_safe, hb_thr, hb_state, coll_state, stats,
                  k0, pin, glance, xi, hist, mem):  # pragma: no cover - compiled
    n = x.shape[0]
    stats[:] = 0.0
    stats[RS_MIN_GAP] = np.inf
    stats[RS_MIN_TTC] = np.inf
    for sub in range(n_sub):
        if ctrl >= 0:
            u = cmd
            if safe > 0:
                j = n - 1 if ctrl == 0 else ctrl - 1
                rear = x[j] - length[j] + (ring_length if ctrl == 0 else 0.0)
                s = rear - x[ctrl]
                if safe == 1:
                    human, _r = law(model, s, v[ctrl], v[ctrl] - v[j], P[0, ctrl], P[1, ctrl],
                                    P[2, ctrl], P[3, ctrl], P[4, ctrl], P[5, ctrl],
                                    P[6, ctrl], dem[ctrl], P[7, ctrl])
                    u = min(u, human)
                else:  # Gipps (1981) safe speed with braking b_safe and reaction time dt
                    arg = (b_safe * dt) ** 2 + v[j] * v[j] + 2.0 * b_safe * (s - P[2, ctrl])
                    v_safe = -b_safe * dt + math.sqrt(max(arg, 0.0))
                    u = min(u, (v_safe - v[ctrl]) / dt)
            override[ctrl] = u
        sv = 0.0
        sv2 = 0.0
        for i in range(n):
            vs[i] = v[i]
            sv += v[i]
            sv2 += v[i] * v[i]
        m = sv / n
        var = max(sv2 / n - m * m, 0.0)
        stats[RS_SUM_SPEED] += m
        stats[RS_SUM_STD] += math.sqrt(var)
        if perceived:
            chain_step_perceived(model, x, v, length, ring_length, np.inf, 0.0, dem, override,
                                 dt, P, acc, reg, gap, k0 + sub, pin[sub], glance[sub], xi[sub],
                                 hist, mem)
        else:
            chain_step(model, x, v, length, ring_length, np.inf, 0.0, dem, override, dt, P, acc,
                       reg, gap)
        # gap/acc/reg (and vs) are those at the start of the step
        for i in range(n):
            g = gap[i]
            if g < stats[RS_MIN_GAP]:
                stats[RS_MIN_GAP] = g
            j = n - 1 if i == 0 else i - 1
            closing = vs[i] - vs[j]
            if closing > 1e-9 and g > 0.0:
                ttc = g / closing
                if ttc < stats[RS_MIN_TTC]:
                    stats[RS_MIN_TTC] = ttc
            if acc[i] <= -hb_thr:
                if hb_state[i] == 0:
                    stats[RS_HARD_BRAKING] += 1.0
                    hb_state[i] = 1
            else:
                hb_state[i] = 0
            if g <= 0.0:
                stats[RS_CONTACTS] += 1.0
                if coll_state[i] == 0:
                    stats[RS_COLLISIONS] += 1.0
                    coll_state[i] = 1
            else:
                coll_state[i] = 0
            if i != ctrl:
                stats[RS_FDR + reg[i]] += 1.0
                stats[RS_HUMAN_STEPS] += 1.0
        stats[RS_STEPS] += 1.0
    if ctrl >= 0:
        stats[RS_EGO_ACC] = acc[ctrl]


@nb.njit(cache=True, error_model="numpy")
def advance_ring(model, x, v, length, ring_length, dem, override, dt, n_sub, P, acc, reg, gap,
                 vs, ctrl, cmd, safe, b_safe, hb_thr, hb_state, coll_state,
                 stats):  # pragma: no cover - compiled
    """Advance a ring by ``n_sub`` steps of ``chain_step`` and accumulate statistics.

    ``stats`` (see ``RING_STAT_NAMES``) is reset here; its entries refer to the state at
    the start of each integration step. Vehicle ``ctrl`` (if >= 0) applies ``cmd``, capped by
    its own driver law (``safe == 1``) or by the Gipps (1981) safe speed for braking
    ``b_safe`` (``safe == 2``).

    Parameters
    ----------
    model : int
        Model id (``IDM``, ``IDM_PLUS`` or ``IDMTS``).
    x, v, length : numpy.ndarray
        Front positions (m, unwrapped), speeds (m/s) and lengths (m), updated in place.
    ring_length : float
        Circumference of the ring (m).
    dem : numpy.ndarray
        Task demand of each vehicle (dimensionless).
    override : numpy.ndarray
        Work array of accelerations (m/s2; NaN: none), shape (N,).
    dt : float
        Integration step (s).
    n_sub : int
        Number of integration steps.
    P : numpy.ndarray
        Driver parameters, shape (len(FIELDS), N), rows in ``FIELDS`` order.
    acc, reg, gap, vs : numpy.ndarray
        Work arrays: accelerations (m/s2), regimes, gaps (m) and speeds (m/s) at the start of
        the last step.
    ctrl : int
        Index of the controlled vehicle, -1 for none.
    cmd : float
        Commanded acceleration of the controlled vehicle (m/s2).
    safe : int
        Safety filter: 0 none, 1 the driver's own law, 2 Gipps.
    b_safe : float
        Braking of the Gipps filter (m/s2).
    hb_thr : float
        Deceleration threshold of a hard-braking event (m/s2, positive).
    hb_state, coll_state : numpy.ndarray
        Per-vehicle flags (int): braking hard / in contact at the last step.
    stats : numpy.ndarray
        Output statistics, shape (len(RING_STAT_NAMES),).
    """
    f3 = np.empty((0, 0, 0))
    _advance_core(False, model, x, v, length, ring_length, dem, override, dt, n_sub, P, acc,
                  reg, gap, vs, ctrl, cmd, safe, b_safe, hb_thr, hb_state, coll_state, stats,
                  0, f3, np.empty((0, 0), np.bool_), f3, f3, np.empty((0, 0)))


@nb.njit(cache=True, error_model="numpy")
def advance_ring_perceived(model, x, v, length, ring_length, dem, override, dt, n_sub, P, acc,
                           reg, gap, vs, ctrl, cmd, safe, b_safe, hb_thr, hb_state, coll_state,
                           stats, k0, pin, glance, xi, hist, mem):  # pragma: no cover
    """``advance_ring`` with impaired drivers (``chain_step_perceived`` at every sub-step).

    Parameters
    ----------
    model, x, v, length, ring_length, dem, override, dt, n_sub, P
        As in ``advance_ring``.
    acc, reg, gap, vs, ctrl, cmd, safe, b_safe, hb_thr, hb_state, coll_state, stats
        As in ``advance_ring``.
    k0 : int
        Perception step number at the first sub-step.
    pin, glance, xi : numpy.ndarray
        Perception inputs of each sub-step, shapes (n_sub, N, 4), (n_sub, N), (n_sub, N, 2).
    hist, mem : numpy.ndarray
        Perception state of the vehicles, updated in place.
    """
    _advance_core(True, model, x, v, length, ring_length, dem, override, dt, n_sub, P, acc,
                  reg, gap, vs, ctrl, cmd, safe, b_safe, hb_thr, hb_state, coll_state, stats,
                  k0, pin, glance, xi, hist, mem)


@nb.njit(cache=True, error_model="numpy")
def observe_ring(x, v, length, ring_length, k, last_acc, speed_scale, gap_scale, acc_scale,
                 min_gap, t_min, obs):  # pragma: no cover - compiled
    """Write the ring observation of vehicle ``k`` into ``obs``, clipped to [-10, 10].

    The nine entries are those of ``idmts_env.envs.platoon.OBS_NAMES``; NaN becomes 0.

    Parameters
    ----------
    x, v, length : numpy.ndarray
        Front positions (m, unwrapped), speeds (m/s) and lengths (m).
    ring_length : float
        Circumference of the ring (m).
    k : int
        Index of the observing vehicle.
    last_acc : float
        Its last acceleration (m/s2).
    speed_scale, gap_scale, acc_scale : float
        Divisors of speeds (m/s), gaps (m) and the acceleration (m/s2).
    min_gap : float
        Standstill gap of the headway margin (m).
    t_min : float
        Time headway of the headway margin (s).
    obs : numpy.ndarray
        Output, shape (9,).
    """
    n = x.shape[0]
    lead = n - 1 if k == 0 else k - 1
    foll = 0 if k == n - 1 else k + 1
    lead_rear = x[lead] - length[lead] + (ring_length if k == 0 else 0.0)
    own_rear = x[k] - length[k] + (ring_length if foll == 0 else 0.0)
    sv = 0.0
    sv2 = 0.0
    for i in range(n):
        sv += v[i]
        sv2 += v[i] * v[i]
    m = sv / n
    std = math.sqrt(max(sv2 / n - m * m, 0.0))
    gap = lead_rear - x[k]
    closing = max(v[k] - v[lead], 0.0) / max(gap, 0.01)
    vals = (v[k] / speed_scale, gap / gap_scale, v[lead] / speed_scale,
            (own_rear - x[foll]) / gap_scale, m / speed_scale, std / speed_scale,
            last_acc / acc_scale, (gap - min_gap - v[k] * t_min) / gap_scale, closing)
    for i in range(9):
        val = vals[i]
        if not (val == val):
            val = 0.0
        obs[i] = min(max(val, -10.0), 10.0)


@dataclass
class ChainState:
    """Mutable state of a chain.

    Parameters
    ----------
    x : numpy.ndarray
        Front positions (m, unwrapped).
    v : numpy.ndarray
        Speeds (m/s).
    length : numpy.ndarray
        Vehicle lengths (m).
    gap : numpy.ndarray
        Gaps at the start of the last step (m).
    acc : numpy.ndarray
        Accelerations of the last step (m/s2).
    regime : numpy.ndarray
        Regime ids of the last step (``REGIME_NAMES`` order).
    """

    x: np.ndarray
    v: np.ndarray
    length: np.ndarray
    gap: np.ndarray
    acc: np.ndarray
    regime: np.ndarray


class Chain:
    """N vehicles of one model on a ring road or behind a head vehicle.

    Use ``step`` for interactive use (environments) and ``simulate_ring`` /
    ``simulate_platoon`` for whole runs.

    Parameters
    ----------
    model : str
        Model name (``MODEL_NAMES``).
    params : DriverParams
        Drivers; fields broadcast to (N,).
    x : ArrayLike
        Front positions, strictly decreasing (m).
    v : ArrayLike
        Speeds (m/s).
    length : ArrayLike
        Vehicle lengths (m).
    ring_length : float
        Circumference of the ring (m); 0 for a platoon.

    Raises
    ------
    ValueError
        If positions or speeds are not finite, speeds negative, or vehicles out of order.
    """

    def __init__(self, model: str, params: DriverParams, x: ArrayLike, v: ArrayLike,
                 length: ArrayLike = 5.0, ring_length: float = 0.0,
                 impairment: Impairment | None = None,
                 seed: int | np.random.Generator | None = 0) -> None:
        x = np.array(x, dtype=float)
        n = x.shape[0]
        self.model = model_id(model)
        self.n = n
        self.ring_length = float(ring_length)
        self.set_params(params)
        vv = np.array(np.broadcast_to(np.asarray(v, float), (n,)))
        if np.any(~np.isfinite(x)) or np.any(~np.isfinite(vv)) or np.any(vv < 0):
            raise ValueError("positions must be finite and speeds finite and >= 0")
        if n > 1 and np.any(np.diff(x) >= 0):
            raise ValueError("vehicles must be ordered front to back (x strictly decreasing)")
        self.state = ChainState(x=x, v=vv, length=np.array(np.broadcast_to(length, (n,)), float),
                                gap=np.zeros(n), acc=np.zeros(n), regime=np.zeros(n, np.int64))
        self._nan = np.full(n, np.nan)
        self.impairment = impairment if impairment is not None and impairment.impairs else None
        self._k = 0
        self._perception: tuple[np.ndarray, ...] | None = None
        if self.impairment is not None:

            rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            self._plan = PerceptionPlan(n, rng)

    def set_params(self, params: DriverParams) -> None:
        """Replace the drivers' parameters.

        Parameters
        ----------
        params : DriverParams
            The drivers; fields broadcast to (N,).
        """
        self.params = params
        cols = params.arrays((self.n,))
        self._P = np.ascontiguousarray(np.stack([cols[f] for f in FIELDS]))

    def step(self, dt: float, demand: ArrayLike = 0.0, override: ArrayLike | None = None,
             head_rear: float = np.inf, head_v: float = 0.0,
             impaired: ArrayLike | None = None) -> ChainState:
        """Advance the chain by one step.

        Parameters
        ----------
        dt : float
            Time step (s).
        demand : ArrayLike
            Task demand per vehicle (dimensionless).
        override : ArrayLike or None
            Accelerations replacing the law (m/s2; NaN or None: none).
        head_rear : float
            Rear position of the platoon's head vehicle (m).
        head_v : float
            Speed of the head vehicle (m/s).
        impaired : ArrayLike of bool, optional
            Which drivers the chain's ``impairment`` acts on now; default those with
            demand > 0.

        Returns
        -------
        ChainState
            The updated state (gaps, accelerations and regimes of the step).
        """
        s = self.state
        dem = np.ascontiguousarray(np.broadcast_to(np.asarray(demand, float), (self.n,)))
        ov = self._nan if override is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(override, float), (self.n,)))
        args = (self.model, s.x, s.v, s.length, self.ring_length, float(head_rear),
                float(head_v), dem, ov, float(dt), self._P, s.acc, s.regime, s.gap)
        if self.impairment is None:
            chain_step(*args)
        else:
            if self._perception is None:
                self._perception = new_state(self.n, dt if dt > 0 else 0.1)
            on = dem > 0 if impaired is None else np.broadcast_to(
                np.asarray(impaired, bool), (self.n,))
            inputs = self._plan.step([self.impairment if a else None for a in on],
                                     dt if dt > 0 else 0.1)
            chain_step_perceived(*args, self._k, *inputs, *self._perception)
            self._k += 1
        return s


@dataclass(frozen=True)
class ChainRun:
    """Recorded chain run; arrays of shape (n_steps + 1, N).

    Parameters
    ----------
    t : numpy.ndarray
        Times (s), shape (n_steps + 1,).
    x : numpy.ndarray
        Front positions (m).
    v : numpy.ndarray
        Speeds (m/s).
    gap : numpy.ndarray
        Gaps (m); the last row is that of the final state, as for ``acc`` and ``regime``.
    acc : numpy.ndarray
        Accelerations (m/s2).
    regime : numpy.ndarray
        Regime ids.
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    gap: np.ndarray
    acc: np.ndarray
    regime: np.ndarray

    @property
    def collided(self) -> bool:
        """Whether any gap reached zero."""
        return bool(np.any(self.gap <= 0.0))


def _run(chain: Chain, dt: float, n_steps: int, demand, head) -> ChainRun:
    n = chain.n
    X = np.empty((n_steps + 1, n))
    V = np.empty_like(X)
    G = np.empty_like(X)
    A = np.empty_like(X)
    R = np.empty((n_steps + 1, n), np.int64)
    dem = np.broadcast_to(np.asarray(demand, float), (n_steps + 1, n))
    for k in range(n_steps + 1):
        X[k] = chain.state.x
        V[k] = chain.state.v
        hr, hv = head(k)
        st = chain.step(dt if k < n_steps else 0.0, dem[k], head_rear=hr, head_v=hv)
        G[k], A[k], R[k] = st.gap, st.acc, st.regime
    return ChainRun(t=np.arange(n_steps + 1) * dt, x=X, v=V, gap=G, acc=A, regime=R)


def simulate_ring(model: str, params: DriverParams, ring_length: float, x0: ArrayLike,
                  v0: ArrayLike, dt: float = 0.1, n_steps: int = 1000, length: ArrayLike = 5.0,
                  demand: ArrayLike = 0.0) -> ChainRun:
    """Simulate N vehicles on a ring road.

    Parameters
    ----------
    model : str
        Model name.
    params : DriverParams
        Drivers; fields broadcast to (N,).
    ring_length : float
        Circumference (m).
    x0 : ArrayLike
        Front positions, strictly decreasing within one lap (m).
    v0 : ArrayLike
        Speeds (m/s).
    dt : float
        Time step (s).
    n_steps : int
        Number of steps.
    length : ArrayLike
        Vehicle lengths (m).
    demand : ArrayLike
        Task demand (dimensionless), shape (N,) or (n_steps + 1, N).

    Returns
    -------
    ChainRun
        The recorded run.
    """
    chain = Chain(model, params, x0, v0, length, ring_length)
    return _run(chain, dt, n_steps, demand, lambda k: (np.inf, 0.0))


def simulate_platoon(model: str, params: DriverParams, head_x: ArrayLike, head_v: ArrayLike,
                     head_length: float, x0: ArrayLike, v0: ArrayLike, dt: float = 0.1,
                     length: ArrayLike = 5.0, demand: ArrayLike = 0.0) -> ChainRun:
    """Simulate N followers behind a prescribed head vehicle.

    Parameters
    ----------
    model : str
        Model name.
    params : DriverParams
        Drivers; fields broadcast to (N,).
    head_x : ArrayLike
        Front position of the head at every step (m), shape (n_steps + 1,).
    head_v : ArrayLike
        Speed of the head at every step (m/s).
    head_length : float
        Length of the head vehicle (m).
    x0 : ArrayLike
        Front positions of the followers, strictly decreasing (m).
    v0 : ArrayLike
        Speeds (m/s).
    dt : float
        Time step (s).
    length : ArrayLike
        Vehicle lengths (m).
    demand : ArrayLike
        Task demand (dimensionless), shape (N,) or (n_steps + 1, N).

    Returns
    -------
    ChainRun
        The recorded run.
    """
    hx = np.asarray(head_x, float)
    hv = np.asarray(head_v, float)
    chain = Chain(model, params, x0, v0, length, 0.0)
    return _run(chain, dt, hx.shape[0] - 1, demand,
                lambda k: (hx[k] - head_length, hv[k]))


def uniform_ring(n: int, ring_length: float, speed: float = 0.0, length: float = 5.0,
                 jitter: float = 0.0, rng: np.random.Generator | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Evenly spaced start positions (front to back) and speeds on a ring.

    Parameters
    ----------
    n : int
        Number of vehicles.
    ring_length : float
        Circumference (m).
    speed : float
        Common speed (m/s).
    length : float
        Vehicle length (m; unused by the spacing, kept for symmetry with the simulators).
    jitter : float
        Half-width of uniform position noise (m), the small perturbation of ring experiments.
    rng : numpy.random.Generator or None
        Generator of the jitter (None: seed 0).

    Returns
    -------
    tuple of numpy.ndarray
        Positions (m) and speeds (m/s).

    Raises
    ------
    ValueError
        If the jitter reorders the vehicles.
    """
    x = ring_length - ring_length * np.arange(n) / n
    if jitter:
        rng = rng or np.random.default_rng(0)
        x = x + rng.uniform(-jitter, jitter, n)
    if np.any(np.diff(x) >= 0):
        raise ValueError("jitter too large for the spacing")
    return x, np.full(n, float(speed))


__all__ = ["RING_STAT_NAMES", "Chain", "ChainRun", "ChainState", "advance_ring", "chain_step",
           "observe_ring", "simulate_platoon", "simulate_ring", "uniform_ring"]
