"""The state layout, the per-environment generator and the compiled kernel of the workload env.

One numba call advances the platoon of every environment of a batch by one agent step
(``law``, ``ballistic``, ``perceive``), draws the arrivals, durations, glances and noise from a
per-environment splitmix64 generator whose state is an array entry (so each environment is
deterministic per seed and independent of numba's global random state), accounts for the
safety measures, computes the reward and the observation, and, in the vector environment,
resets the environments that ended on the previous step. The vector kernel advances blocks of
``_BLOCK`` environments integration step by integration step (environments innermost), which
lets the processor overlap independent environments' chains of divisions while their state
stays in cache; it runs without numba's reference-counting runtime (``_NO_NRT``). Each
environment's sequence of states and random draws is the same as the single environment's.

The layout's constants live here with the kernels that compile them in: numba caches a
kernel per source file.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numba.core.cpu import CPUTargetOptions

from ...models import FIELDS
from ...models.laws import S_MIN, law, task_saturation_scalar
from ...sim.integrator import ballistic
from ...sim.perception import (
    GAP_CV,
    LAG,
    RATE_SD,
    RHO,
    perceive,
)
from ...sim.random import normal, randint, uniform
from ...sim.random import seed_state as seed_state
from ...sim.random import seed_states as _seed_states

ENV_ID = "idmts/workload-v0"
"""The Gymnasium id ``register`` registers."""

DT = 0.1
"""Integration step (s): the sampling step of the NGSIM pairs, which the leader replays."""

MAX_FOLLOWERS = 8
"""Largest ``n_followers``."""
MAX_PENDING = 16
"""Largest ``max_pending``."""
MAX_ACTIVE = 8
"""Most tasks active at once (``max_active`` of v1 at most; v0: always); a delivery beyond is
a no-op."""
STREAMS = 4
"""Generator streams per environment: episode draws (pair, start, drivers; in v0 every draw),
and in v1 arrivals (time, kind, duration), glances and perception noise, so that every policy
sees the same arrivals on the same seed."""
ST_EPISODE, ST_ARRIVAL, ST_GLANCE, ST_NOISE = range(STREAMS)

OBS_NAMES: tuple[str, ...] = (
    "speed", "gap", "approach_rate", "task_saturation", "inv_ttc", "leader_accel",
    "leader_speed", "demand", "queue_fill", "pending_demand", "pending_wait", "task_remaining",
    "glancing", "platoon_inv_ttc", "follower_gap", "time_left")
"""Components of the observation of v0, in order (``NGSIMWorkloadEnv``)."""
OBS_NAMES_V1: tuple[str, ...] = tuple("task_expected_left" if n == "task_remaining" else n
                                      for n in OBS_NAMES)
"""Components of the observation of v1: the active task's expected time left (its kind's mean
duration less its elapsed time) replaces the drawn time left, which no manager could know."""
HISTORY_S = 5
"""Seconds of the leader's past in the extended observation, one sample per second."""
OBS_EXTENDED: tuple[str, ...] = (
    *(f"leader_speed_{k}s_ago" for k in range(1, HISTORY_S + 1)),
    *(f"leader_accel_{k}s_ago" for k in range(1, HISTORY_S + 1)),
    *(f"follower_{j}_{q}" for j in range(1, MAX_FOLLOWERS + 1) for q in ("gap", "speed")),
    "glance_elapsed")
"""What ``observation: extended`` appends to ``OBS_NAMES_V1``: the leader's speed (/30 m/s) and
acceleration (/3 m/s2) 1 .. 5 s ago, every follower's gap (/100 m, at most 2; 2 without one)
and speed (/30 m/s; 0 without one) and the time since the glance under way began (/10 s)."""
_O_TS, _O_INV_TTC, _O_LACC, _O_QUEUE, _O_PLATOON = 3, 4, 5, 8, 13

STEP_KEYS: dict[str, str] = {
    "delivered": "tasks delivered this step (count)",
    "expired": "tasks expired or lost at a full queue this step (count)",
    "arrived": "tasks that arrived this step (count)",
    "completed": "delivered tasks that ended this step (count)",
    "tet": "time exposed TTC: vehicle-seconds with 0 <= TTC <= ttc_threshold (s)",
    "tit": "time integrated TTC: sum of dt (ttc_threshold - TTC) over those (s^2)",
    "drac_max": "largest DRAC = dv^2 / (2 s) in the platoon (m/s2)",
    "drac_exposure": "vehicle-seconds with DRAC > drac_threshold (s)",
    "hard_braking": "hard-braking onsets in the platoon (count)",
    "collisions": "vehicles that collided (count)",
    "min_ttc": "minimum TTC in the platoon (s; inf when nobody closes in)",
    "min_ttc_managed": "minimum TTC of the managed driver (s; inf when not closing in)",
    "mean_speed": "mean speed of the platoon (managed driver and followers) (m/s)",
    "task_saturation": "mean task saturation of the managed driver (dimensionless)",
    "demand": "mean secondary-task demand of the managed driver (nominal task capacity)",
    "glancing": "share of the step the managed driver looked away (dimensionless)",
    "impaired": "share of the step the managed driver was impaired (dimensionless)",
    "share_fdr": "share of driver-steps in free driving (dimensionless)",
    "share_cfr": "share of driver-steps in car following (dimensionless)",
    "share_bar": "share of driver-steps in behaviour adaptation (dimensionless)",
}
"""Per-step ``info`` keys, with meaning and unit."""
STEP_NAMES: tuple[str, ...] = tuple(STEP_KEYS)
(S_DELIV, S_EXP, S_ARR, S_COMPL, S_TET, S_TIT, S_DRAC_MAX, S_DRAC_EXP, S_HB, S_COLL,
 S_MIN_TTC, S_MIN_TTC_M, S_SPEED, S_TS, S_DEMAND, S_GLANCE, S_IMPAIRED, S_FDR, S_CFR,
 S_BAR) = range(20)
N_STEP = len(STEP_NAMES)

TERM_NAMES: tuple[str, ...] = ("delivery", "tet", "tit", "drac", "hard_braking", "collision",
                               "expiry")
"""Reward terms (``info["reward_terms"]``), in order; the reward is their sum."""
N_TERMS = len(TERM_NAMES)

EPISODE_NAMES: tuple[str, ...] = (
    "episode_delivered", "episode_expired", "episode_arrived", "episode_tet", "episode_tit",
    "episode_drac_exposure", "episode_drac_max", "episode_hard_braking", "episode_collisions",
    "episode_min_ttc", "episode_return", "episode_completed")
"""Episode totals in ``info`` (units as the step keys; ``episode_min_ttc`` a minimum,
``episode_drac_max`` a maximum)."""
N_EP = len(EPISODE_NAMES)

# -- layout of the per-environment state -------------------------------------------------------
_V = MAX_FOLLOWERS + 2
_NFLD = len(FIELDS)
OX, OV, OA, OL = 0, _V, 2 * _V, 3 * _V                  # positions, speeds, accelerations, lengths
OP = 4 * _V                                             # params: OP + field * _V + vehicle
OPT = OP + _NFLD * _V                                   # pending arrival times (s)
OPD = OPT + MAX_PENDING                                 # pending durations (s)
OAE = OPD + MAX_PENDING                                 # active tasks' end times (s)
OAS = OAE + MAX_ACTIVE                                  # active tasks' start times (s)
OGL = OAS + MAX_ACTIVE                                  # glance time left (s)
OEP = OGL + 1                                           # episode totals (EPISODE_NAMES)
OGE = OEP + N_EP                                        # time into the glance phase (s)
NF = OGE + 1
IPAIR, ISTART, IK, ISTEP, IEND, INP, INA, IOFF, IDONE = range(9)
IPK = 9                                                 # pending kinds
IAK = IPK + MAX_PENDING                                 # active kinds
IHB = IAK + MAX_ACTIVE                                  # braking-hard flags
ICR = IHB + _V                                          # crashed flags
NI = ICR + _V
_A_F = FIELDS.index("a")
_B_F, _S0_F, _V0_F, _T_F = (FIELDS.index(f) for f in ("b", "s0", "v0", "T"))
_DL_F, _G_F, _C_F = (FIELDS.index(f) for f in ("delta", "gamma", "capacity"))

# task table columns
(TK_DEMAND, TK_MU, TK_SIG, TK_CUM, TK_DELAY, TK_GLANCE, TK_OFF_MU, TK_OFF_SIG, TK_ON_MU,
 TK_ON_SIG, TK_NOISE, TK_GAPCV, TK_RATESD, TK_TAU, TK_MEAN) = range(15)
N_TK = 15
# float config
(CF_RATE, CF_MAX_WAIT, CF_TTC, CF_DRAC, CF_HB, CF_W_DELIV, CF_W_TET, CF_W_TIT, CF_W_DRAC,
 CF_W_HB, CF_W_COLL, CF_W_EXP, CF_LEN, CF_DURATION, CF_P_ARRIVE) = range(15)
N_CF = 15
# int config
(CI_V, CI_Q, CI_SUB, CI_MAXSTEPS, CI_MODEL, CI_TERM, CI_NPOOL, CI_WARMUP, CI_VERSION,
 CI_MAXACT, CI_OBS) = range(11)
N_CI = 11
# policies (compiled heuristics; the oracle's base policies)
P_NEVER, P_ALWAYS, P_TS, P_CALM = range(4)
PF_TS, PF_CALM_DECEL, PF_CALM_TTC = range(3)


# -- compilation ----------------------------------------------------------------------------
_NO_NRT: dict[str, bool] = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
"""numba option of the kernels that allocate nothing: without numba's reference-counting
runtime, the state arrays handed to the inlined helpers (``perceive`` above all) are not
reference-counted at every call. With it, each call costs two atomic operations per array,
about half the run time of a step; the kernels only read and write arrays owned by the
Python objects, so nothing is leaked or freed early."""
_KERNEL: dict[str, Any] = {"cache": True, "error_model": "numpy", **_NO_NRT}


_BLOCK = 16
"""Environments advanced together, integration step by integration step, in
``_step_batch``: enough independent work to overlap, few enough for their state to stay in
the core's caches."""


# -- generator: ``idmts_env.sim.random`` -----------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def _perceive(e, k, s, v, dv, lag, glancing, xs, xr, rho, gcv, rsd, H, MEM, PIN, GLA,
              XI):  # pragma: no cover - compiled
    """``perceive`` of environment e's managed driver: this step's inputs into row e of
    ``PIN``, ``GLA`` and ``XI`` (lag in steps, glancing, the two standard normal draws, the
    errors' autocorrelation, V_s, sigma_r), then the one implementation."""
    PIN[e, LAG] = lag
    PIN[e, RHO] = rho
    PIN[e, GAP_CV] = gcv
    PIN[e, RATE_SD] = rsd
    GLA[e] = glancing
    XI[e, 0] = xs
    XI[e, 1] = xr
    return perceive(e, k, s, v, dv, PIN, GLA, XI, H, MEM)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _rs(e, stream, CI):  # pragma: no cover - compiled
    """Index in ``R`` of environment e's generator ``stream`` (v0: one stream for all)."""
    return STREAMS * e + (stream if CI[CI_VERSION] >= 1 else ST_EPISODE)


def seed_states(seed: int) -> np.ndarray:
    """Generator states of an environment seeded with ``seed``, one per stream.

    Parameters
    ----------
    seed : int
        Any non-negative integer.

    Returns
    -------
    numpy.ndarray
        ``STREAMS`` splitmix64 states (``idmts_env.sim.random.seed_states``); the first is
        ``seed_state(seed)``.
    """
    return _seed_states(seed, STREAMS)


# -- kernel --------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always", error_model="numpy")
def _eq_gap(F, e, j, v):  # pragma: no cover - compiled
    """IDMTS equilibrium gap at speed v without demand: max(s0 + v T, v T / kappa) (m)."""
    s0 = F[e, OP + _S0_F * _V + j]
    T = F[e, OP + _T_F * _V + j]
    dl = F[e, OP + _DL_F * _V + j]
    g = F[e, OP + _G_F * _V + j]
    kappa = max((1.0 - dl) ** (1.0 / g), 1e-6)
    return max(s0 + v * T, v * T / kappa)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _prune(e, t, F, I, stats):  # pragma: no cover - compiled
    """Drop the active tasks that ended by time t (s), counting them as completed."""
    n = I[e, INA]
    m = 0
    for a in range(n):
        if F[e, OAE + a] > t:
            F[e, OAE + m] = F[e, OAE + a]
            F[e, OAS + m] = F[e, OAS + a]
            I[e, IAK + m] = I[e, IAK + a]
            m += 1
    stats[e, S_COMPL] += n - m
    I[e, INA] = m


@nb.njit(**_KERNEL)
def _observe(e, F, I, obs, LV, LA, NP, TK, CF, CI):  # pragma: no cover - compiled
    """Write the observation of environment e (``OBS_NAMES``) into ``obs[e]``."""
    nv = CI[CI_V]
    s = F[e, OX] - F[e, OL] - F[e, OX + 1]
    v = F[e, OV + 1]
    dv = v - F[e, OV]
    pair = I[e, IPAIR]
    r = min(I[e, ISTART] + I[e, IK], NP[pair] - 1)
    t = I[e, IK] * 0.1
    demand = 0.0
    remaining = 0.0
    v1 = CI[CI_VERSION] >= 1
    for a in range(I[e, INA]):
        kd = I[e, IAK + a]
        demand += TK[kd, TK_DEMAND]
        left = (max(TK[kd, TK_MEAN] - (t - F[e, OAS + a]), 0.0) if v1
                else F[e, OAE + a] - t)
        remaining = max(remaining, left)
    sp = max(s, S_MIN)
    ts = task_saturation_scalar(sp, v, F[e, OP + _T_F * _V + 1], demand,
                                F[e, OP + _C_F * _V + 1])
    inv = max(dv, 0.0) / sp
    pinv = 0.0
    for j in range(2, nv):
        sj = max(F[e, OX + j - 1] - F[e, OL + j - 1] - F[e, OX + j], S_MIN)
        pinv = max(pinv, max(F[e, OV + j] - F[e, OV + j - 1], 0.0) / sj)
    fgap = 2.0
    if nv > 2:
        fgap = min((F[e, OX + 1] - F[e, OL + 1] - F[e, OX + 2]) / 100.0, 2.0)
    npend = I[e, INP]
    q = CI[CI_Q]
    vals = (v / 30.0, min(s / 100.0, 2.0), dv / 10.0, min(ts, 5.0), min(inv, 5.0),
            LA[pair, r] / 3.0, F[e, OV] / 30.0, demand, npend / q,
            TK[I[e, IPK], TK_DEMAND] if npend > 0 else 0.0,
            (t - F[e, OPT]) / CF[CF_MAX_WAIT] if npend > 0 else 0.0,
            min(remaining / 60.0, 2.0), float(I[e, IOFF]), min(pinv, 5.0), fgap,
            1.0 - I[e, ISTEP] / max(I[e, IEND], 1))
    k = 0
    for x in vals:
        if not math.isfinite(x):
            x = 0.0 if x != x else (10.0 if x > 0 else -10.0)
        obs[e, k] = min(max(x, -10.0), 10.0)
        k += 1
    if CI[CI_OBS] == 1:
        per_s = int(round(1.0 / DT))
        for h in range(1, HISTORY_S + 1):          # the leader's record: its past is seen
            rh = max(r - h * per_s, 0)
            obs[e, k] = min(max(LV[pair, rh] / 30.0, -10.0), 10.0)
            obs[e, k + HISTORY_S] = min(max(LA[pair, rh] / 3.0, -10.0), 10.0)
            k += 1
        k += HISTORY_S
        for j in range(2, MAX_FOLLOWERS + 2):
            if j < nv:
                obs[e, k] = min((F[e, OX + j - 1] - F[e, OL + j - 1] - F[e, OX + j]) / 100.0,
                                2.0)
                obs[e, k + 1] = min(F[e, OV + j] / 30.0, 10.0)
            else:
                obs[e, k] = 2.0
                obs[e, k + 1] = 0.0
            k += 2
        obs[e, k] = min(F[e, OGE] / 10.0, 10.0)


@nb.njit(**_KERNEL)
def _reset_env(e, at, F, I, R, MEM, obs, LX, LV, LA, FX, FV, LLEN, NP, SPLIT, POOL, TK, CF,
               CI):  # pragma: no cover - compiled
    """Start a new episode of environment e from its generator state ``R[e]``: on a pair of
    the split drawn at random from a random start, or (``at`` >= 0) on pair ``SPLIT[at]``
    from the start of its record."""
    nv = CI[CI_V]
    sub = CI[CI_SUB]
    re = _rs(e, ST_EPISODE, CI)
    pair = SPLIT[at] if at >= 0 else SPLIT[randint(R, re, SPLIT.shape[0])]
    avail = NP[pair] - 1
    span = CI[CI_MAXSTEPS] * sub
    warm = min(CI[CI_WARMUP], max(avail - sub, 0) // 2)
    start = 0 if at >= 0 else randint(R, re, max(avail - span - warm, 0) + 1)
    F[e, :] = 0.0
    I[e, :] = 0
    I[e, IPAIR] = pair
    I[e, ISTART] = start
    I[e, IEND] = max(min(span, avail - start - warm) // sub, 1)
    npool = CI[CI_NPOOL]
    for j in range(1, nv):
        idx = randint(R, re, npool)
        for f in range(_NFLD):
            F[e, OP + f * _V + j] = POOL[f, idx]
    F[e, OX] = LX[pair, start]
    F[e, OV] = LV[pair, start]
    F[e, OL] = LLEN[pair]
    F[e, OX + 1] = FX[pair, start]
    F[e, OV + 1] = FV[pair, start]
    for j in range(1, nv):
        F[e, OL + j] = CF[CF_LEN]
    for j in range(2, nv):
        v = F[e, OV + 1]
        F[e, OV + j] = v
        F[e, OX + j] = F[e, OX + j - 1] - F[e, OL + j - 1] - _eq_gap(F, e, j, v)
    # warm-up: the drivers follow the record undistracted and unmeasured for ``warm`` steps,
    # so the episode starts from the platoon's own state, not from the initial placement
    model = CI[CI_MODEL]
    for k in range(warm):
        for j in range(1, nv):
            s = F[e, OX + j - 1] - F[e, OL + j - 1] - F[e, OX + j]
            v = F[e, OV + j]
            F[e, OA + j] = law(model, s, v, v - F[e, OV + j - 1],
                               F[e, OP + _A_F * _V + j], F[e, OP + _B_F * _V + j],
                               F[e, OP + _S0_F * _V + j], F[e, OP + _V0_F * _V + j],
                               F[e, OP + _T_F * _V + j], F[e, OP + _DL_F * _V + j],
                               F[e, OP + _G_F * _V + j], 0.0, F[e, OP + _C_F * _V + j])[0]
        for j in range(1, nv):
            F[e, OX + j], F[e, OV + j] = ballistic(F[e, OX + j], F[e, OV + j], F[e, OA + j],
                                                   DT)
        r = start + k + 1
        F[e, OX] = LX[pair, r]
        F[e, OV] = LV[pair, r]
    I[e, ISTART] = start + warm
    for j in range(1, nv):
        F[e, OA + j] = 0.0
    F[e, OEP + 9] = math.inf  # episode_min_ttc
    for c in range(MEM.shape[1]):
        MEM[e, c] = 0.0
    _observe(e, F, I, obs, LV, LA, NP, TK, CF, CI)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _combine(kinds, TK):  # pragma: no cover - compiled
    """Demand and combined impairment of the active task kinds ``kinds``: the summed demand,
    the longest delay (s), the glances of the first kind in ``tasks`` order that has them
    (its index; -1: none), whether any perception noise acts, the larger V_s and sigma_r and
    the shorter correlation time; ``Impairment.combine`` over the kinds in ``tasks`` order,
    compiled."""
    demand = 0.0
    delay = 0.0
    gl = -1
    noisy = False
    gcv = 0.0
    rsd = 0.0
    tau = math.inf
    for a in range(kinds.shape[0]):
        kd = kinds[a]
        demand += TK[kd, TK_DEMAND]
        delay = max(delay, TK[kd, TK_DELAY])
        if TK[kd, TK_GLANCE] > 0.0 and (gl < 0 or kd < gl):
            gl = kd
        if TK[kd, TK_NOISE] > 0.0:
            noisy = True
            gcv = max(gcv, TK[kd, TK_GAPCV])
            rsd = max(rsd, TK[kd, TK_RATESD])
            tau = min(tau, TK[kd, TK_TAU])
    return demand, delay, gl, noisy, gcv, rsd, tau


@nb.njit(cache=True, error_model="numpy")
def combined_impairment(kinds, TK):  # pragma: no cover - compiled
    """``_combine`` callable from Python (the tests hold it against ``Impairment.combine``).

    Parameters
    ----------
    kinds : numpy.ndarray
        Active task kinds (int64 indices into ``TK``'s rows).
    TK : numpy.ndarray
        The task table (``_Setup.tk``).

    Returns
    -------
    tuple
        Demand, delay (s), glancing kind (-1: none), noisy, V_s, sigma_r (1/s), correlation
        time (s; inf without noise).
    """
    return _combine(kinds, TK)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _surrogate(s, dv, thr, drac_thr, dt):  # pragma: no cover - compiled
    """Surrogate safety measures of one vehicle at one instant, over a step of ``dt`` (s).

    ``s`` gap (m; <= 0 is contact), ``dv`` approach rate (m/s), ``thr`` TTC threshold (s),
    ``drac_thr`` DRAC threshold (m/s2). Returns TTC = max(s, 0) / dv (s; inf unless closing
    in), the TET and TIT increments dt [0 <= TTC <= thr] (s) and dt (thr - TTC) [same] (s^2),
    DRAC = dv^2 / (2 max(s, 0)) (m/s2, 0 unless closing in; at contact evaluated at 1 mm)
    and the DRAC-exposure increment dt [DRAC > drac_thr] (s)."""
    if dv <= 0.0:
        return math.inf, 0.0, 0.0, 0.0, 0.0
    sp = max(s, 0.0)
    ttc = sp / dv
    in_tet = ttc <= thr
    drac = dv * dv / (2.0 * max(sp, S_MIN))
    return (ttc, dt if in_tet else 0.0, dt * (thr - ttc) if in_tet else 0.0, drac,
            dt if drac > drac_thr else 0.0)


@nb.njit(**_KERNEL)
def surrogate_measures(s, dv, thr, drac_thr, dt):  # pragma: no cover - compiled
    """Totals of ``_surrogate`` over a sampled trajectory of one vehicle.

    Parameters
    ----------
    s, dv : numpy.ndarray
        Gap (m) and approach rate (m/s) at each sample.
    thr, drac_thr, dt : float
        TTC threshold (s), DRAC threshold (m/s2), sampling step (s).

    Returns
    -------
    tuple of float
        Minimum TTC (s), TET (s), TIT (s^2), maximum DRAC (m/s2), DRAC exposure (s).
    """
    mn = math.inf
    tet = 0.0
    tit = 0.0
    dmax = 0.0
    dexp = 0.0
    for i in range(s.shape[0]):
        ttc, a, b, d, x = _surrogate(s[i], dv[i], thr, drac_thr, dt)
        mn = min(mn, ttc)
        tet += a
        tit += b
        dmax = max(dmax, d)
        dexp += x
    return mn, tet, tit, dmax, dexp


@nb.njit(cache=True, inline="always", error_model="numpy")
def _begin_step(e, action, F, I, stats, CI):  # pragma: no cover - compiled
    """Start an agent step of environment e: clear its step statistics and deliver the
    oldest pending task if ``action`` == 1 (and one is pending and fewer than
    ``CI[CI_MAXACT]`` are active)."""
    for c in range(N_STEP):
        stats[e, c] = 0.0
    stats[e, S_MIN_TTC] = math.inf
    stats[e, S_MIN_TTC_M] = math.inf
    if action == 1 and I[e, INP] > 0:
        _prune(e, I[e, IK] * DT, F, I, stats)
        if I[e, INA] < CI[CI_MAXACT]:
            na = I[e, INA]
            F[e, OAE + na] = I[e, IK] * DT + F[e, OPD]
            F[e, OAS + na] = I[e, IK] * DT
            I[e, IAK + na] = I[e, IPK]
            I[e, INA] = na + 1
            n = I[e, INP]
            for p in range(1, n):
                F[e, OPT + p - 1] = F[e, OPT + p]
                F[e, OPD + p - 1] = F[e, OPD + p]
                I[e, IPK + p - 1] = I[e, IPK + p]
            I[e, INP] = n - 1
            stats[e, S_DELIV] = 1.0


@nb.njit(cache=True, inline="always", error_model="numpy")
def _substep(e, F, I, R, H, MEM, PIN, GLA, XI, stats, LX, LV, TK, NP, CF,
             CI):  # pragma: no cover - compiled
    """One integration step (``DT``) of environment e: the active tasks' demand and
    impairment, the glances, the accelerations (the managed driver through ``perceive``),
    the ballistic update, the leader's record, the surrogate safety measures and the queue
    (expiry, arrivals). Counts and sums go into ``stats[e]`` (``_finish_step`` turns them into
    the step's figures)."""
    nv = CI[CI_V]
    q = CI[CI_Q]
    model = CI[CI_MODEL]
    ntk = TK.shape[0]
    pair = I[e, IPAIR]
    last = NP[pair] - 1
    thr = CF[CF_TTC]
    drac_thr = CF[CF_DRAC]
    hb = CF[CF_HB]
    rate = CF[CF_RATE]
    p_arr = CF[CF_P_ARRIVE]
    k = I[e, IK]
    t = k * DT
    _prune(e, t, F, I, stats)
    # demand and combined impairment of the active tasks
    demand, delay, gl, noisy, gcv, rsd, tau = _combine(I[e, IAK:IAK + I[e, INA]], TK)
    xi_s = 0.0
    xi_r = 0.0
    rho = 1.0
    if noisy:
        rn = _rs(e, ST_NOISE, CI)
        xi_s = normal(R, rn)
        xi_r = normal(R, rn)
        rho = math.exp(-DT / tau)
    if gl >= 0:
        if F[e, OGL] <= 0.0:
            off = 1 - I[e, IOFF]
            I[e, IOFF] = off
            rg = _rs(e, ST_GLANCE, CI)
            if off == 1:
                dur = math.exp(TK[gl, TK_OFF_MU] + TK[gl, TK_OFF_SIG] * normal(R, rg))
            else:
                dur = math.exp(TK[gl, TK_ON_MU] + TK[gl, TK_ON_SIG] * normal(R, rg))
            F[e, OGL] += dur
            F[e, OGE] = 0.0
        F[e, OGL] -= DT
        F[e, OGE] += DT
    else:
        I[e, IOFF] = 0
        F[e, OGL] = 0.0
        F[e, OGE] = 0.0
    glancing = I[e, IOFF] == 1
    stats[e, S_GLANCE] += glancing
    stats[e, S_IMPAIRED] += delay > 0.0 or gl >= 0 or noisy
    stats[e, S_DEMAND] += demand
    # accelerations
    for j in range(1, nv):
        s = F[e, OX + j - 1] - F[e, OL + j - 1] - F[e, OX + j]
        v = F[e, OV + j]
        dv = v - F[e, OV + j - 1]
        pa = F[e, OP + _A_F * _V + j]
        pb = F[e, OP + _B_F * _V + j]
        ps0 = F[e, OP + _S0_F * _V + j]
        pv0 = F[e, OP + _V0_F * _V + j]
        pT = F[e, OP + _T_F * _V + j]
        pdl = F[e, OP + _DL_F * _V + j]
        pg = F[e, OP + _G_F * _V + j]
        pc = F[e, OP + _C_F * _V + j]
        if j == 1:
            ps, pv, pdv = _perceive(e, k, s, v, dv, delay * (1.0 / DT), glancing, xi_s,
                                    xi_r, rho, gcv, rsd, H, MEM, PIN, GLA, XI)
            acc, reg = law(model, ps, pv, pdv, pa, pb, ps0, pv0, pT, pdl, pg, demand, pc)
            stats[e, S_TS] += task_saturation_scalar(max(s, S_MIN), v, pT, demand, pc)
        else:
            acc, reg = law(model, s, v, dv, pa, pb, ps0, pv0, pT, pdl, pg, 0.0, pc)
        F[e, OA + j] = acc
        if reg == 0:
            stats[e, S_FDR] += 1.0
        elif reg == 1:
            stats[e, S_CFR] += 1.0
        else:
            stats[e, S_BAR] += 1.0
        if acc < hb and I[e, ICR + j] == 0:
            if I[e, IHB + j] == 0:
                stats[e, S_HB] += 1.0
                I[e, IHB + j] = 1
        else:
            I[e, IHB + j] = 0
    # integrate: the leader from the record, the drivers ballistically
    for j in range(1, nv):
        x_new, v_new = ballistic(F[e, OX + j], F[e, OV + j], F[e, OA + j], DT)
        F[e, OX + j] = x_new
        F[e, OV + j] = v_new
    k += 1
    I[e, IK] = k
    r = min(I[e, ISTART] + k, last)
    F[e, OA] = (LV[pair, r] - F[e, OV]) * (1.0 / DT)
    F[e, OX] = LX[pair, r]
    F[e, OV] = LV[pair, r]
    # surrogate safety measures on the new state
    for j in range(1, nv):
        s = F[e, OX + j - 1] - F[e, OL + j - 1] - F[e, OX + j]
        v = F[e, OV + j]
        dv = v - F[e, OV + j - 1]
        stats[e, S_SPEED] += v
        if s <= 0.0 and I[e, ICR + j] == 0:
            I[e, ICR + j] = 1
            stats[e, S_COLL] += 1.0
        ttc, d_tet, d_tit, drac, d_drac = _surrogate(s, dv, thr, drac_thr, DT)
        stats[e, S_MIN_TTC] = min(stats[e, S_MIN_TTC], ttc)
        if j == 1:
            stats[e, S_MIN_TTC_M] = min(stats[e, S_MIN_TTC_M], ttc)
        stats[e, S_TET] += d_tet
        stats[e, S_TIT] += d_tit
        stats[e, S_DRAC_MAX] = max(stats[e, S_DRAC_MAX], drac)
        stats[e, S_DRAC_EXP] += d_drac
    # queue: expiry, then arrivals
    t = k * DT
    n = I[e, INP]
    m = 0
    for p in range(n):
        if t - F[e, OPT + p] < CF[CF_MAX_WAIT]:
            F[e, OPT + m] = F[e, OPT + p]
            F[e, OPD + m] = F[e, OPD + p]
            I[e, IPK + m] = I[e, IPK + p]
            m += 1
    stats[e, S_EXP] += n - m
    I[e, INP] = m
    ra = _rs(e, ST_ARRIVAL, CI)
    kd = 0
    dur = 0.0
    if rate > 0.0 and uniform(R, ra) < p_arr:
        stats[e, S_ARR] += 1.0
        if m < q or CI[CI_VERSION] >= 1:  # v1 draws kind and duration always (fixed arrivals)
            u = uniform(R, ra)
            kd = ntk - 1
            for c in range(ntk):
                if u < TK[c, TK_CUM]:
                    kd = c
                    break
            dur = math.exp(TK[kd, TK_MU] + TK[kd, TK_SIG] * normal(R, ra))
        if m < q:
            F[e, OPT + m] = t
            F[e, OPD + m] = dur
            I[e, IPK + m] = kd
            I[e, INP] = m + 1
        else:
            stats[e, S_EXP] += 1.0


@nb.njit(cache=True, inline="always", error_model="numpy")
def _finish_step(e, F, I, obs, stats, terms, rew, LV, LA, NP, TK, CF,
                 CI):  # pragma: no cover - compiled
    """End an agent step of environment e: the step's means and shares, the reward terms,
    the episode totals, termination / truncation (``I[e, IDONE]``) and the observation."""
    nv = CI[CI_V]
    sub = CI[CI_SUB]
    _prune(e, I[e, IK] * DT, F, I, stats)
    nd = max((nv - 1) * sub, 1)
    stats[e, S_SPEED] /= nd
    stats[e, S_TS] /= sub
    stats[e, S_DEMAND] /= sub
    stats[e, S_GLANCE] /= sub
    stats[e, S_IMPAIRED] /= sub
    stats[e, S_FDR] /= nd
    stats[e, S_CFR] /= nd
    stats[e, S_BAR] /= nd
    delivered = stats[e, S_DELIV]
    expired = stats[e, S_EXP]
    n_hb = stats[e, S_HB]
    n_coll = stats[e, S_COLL]
    v1 = CI[CI_VERSION] >= 1
    terms[e, 0] = CF[CF_W_DELIV] * (stats[e, S_COMPL] if v1 else delivered)
    terms[e, 1] = -CF[CF_W_TET] * stats[e, S_TET]
    terms[e, 2] = -CF[CF_W_TIT] * stats[e, S_TIT]
    terms[e, 3] = -CF[CF_W_DRAC] * stats[e, S_DRAC_EXP]
    terms[e, 4] = -CF[CF_W_HB] * n_hb
    terms[e, 5] = -CF[CF_W_COLL] * n_coll
    terms[e, 6] = -CF[CF_W_EXP] * expired
    total = 0.0
    for c in range(N_TERMS):
        total += terms[e, c]
    rew[e] = total
    F[e, OEP + 0] += delivered
    F[e, OEP + 1] += expired
    F[e, OEP + 2] += stats[e, S_ARR]
    F[e, OEP + 3] += stats[e, S_TET]
    F[e, OEP + 4] += stats[e, S_TIT]
    F[e, OEP + 5] += stats[e, S_DRAC_EXP]
    F[e, OEP + 6] = max(F[e, OEP + 6], stats[e, S_DRAC_MAX])
    F[e, OEP + 7] += n_hb
    F[e, OEP + 8] += n_coll
    F[e, OEP + 9] = min(F[e, OEP + 9], stats[e, S_MIN_TTC])
    F[e, OEP + 10] += total
    F[e, OEP + 11] += stats[e, S_COMPL]
    I[e, ISTEP] += 1
    term = CI[CI_TERM] == 1 and F[e, OEP + 8] > 0
    trunc = I[e, ISTEP] >= I[e, IEND]
    if v1 and trunc:  # v1: a finite horizon, observed (time_left), ends in a terminal state
        term, trunc = True, False
    I[e, IDONE] = 1 if term else (2 if trunc else 0)
    _observe(e, F, I, obs, LV, LA, NP, TK, CF, CI)


@nb.njit(**_KERNEL)
def _agent_step(e, action, F, I, R, H, MEM, PIN, GLA, XI, obs, stats, terms, rew, LX, LV, LA,
                NP, TK, CF, CI):  # pragma: no cover - compiled
    """Advance environment e by one agent step (deliver if ``action`` == 1, else hold)."""
    _begin_step(e, action, F, I, stats, CI)
    for _ in range(CI[CI_SUB]):
        _substep(e, F, I, R, H, MEM, PIN, GLA, XI, stats, LX, LV, TK, NP, CF, CI)
    _finish_step(e, F, I, obs, stats, terms, rew, LV, LA, NP, TK, CF, CI)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _policy(pid, obs, e, PF):  # pragma: no cover - compiled
    """Action of compiled heuristic ``pid`` (P_NEVER, P_ALWAYS, P_TS, P_CALM) on ``obs[e]``."""
    if pid == P_NEVER or obs[e, _O_QUEUE] <= 0.0:
        return 0
    if pid == P_ALWAYS:
        return 1
    if pid == P_TS:
        return 1 if obs[e, _O_TS] <= PF[PF_TS] else 0
    calm = (obs[e, _O_LACC] * 3.0 >= -PF[PF_CALM_DECEL]
            and max(obs[e, _O_INV_TTC], obs[e, _O_PLATOON]) * PF[PF_CALM_TTC] < 1.0)
    return 1 if calm else 0


@nb.njit(cache=True, error_model="numpy")
def policy_actions(pid, obs, PF):  # pragma: no cover - compiled
    """Actions of compiled heuristic ``pid`` on a batch of observations, shape (n, OBS)."""
    out = np.zeros(obs.shape[0], np.int64)
    for e in range(obs.shape[0]):
        out[e] = _policy(pid, obs, e, PF)
    return out


@nb.njit(**_KERNEL)
def _step_batch(actions, autoreset, F, I, R, H, MEM, PIN, GLA, XI, obs, stats, terms, rew, term,
                trunc, reset_mask, LX, LV, LA, FX, FV, LLEN, NP, SPLIT, POOL, TK, CF,
                CI):  # pragma: no cover - compiled
    """One agent step of every environment; with ``autoreset`` those that ended are reset.

    The integration steps run with the environments innermost (every environment's first
    integration step, then every environment's second, ...): consecutive iterations are
    independent, so the processor overlaps their long chains of divisions; each
    environment's own sequence, random draws included, is that of ``_agent_step``."""
    n = actions.shape[0]
    for e in range(n):
        reset_mask[e] = autoreset and I[e, IDONE] != 0
        if reset_mask[e]:
            _reset_env(e, -1, F, I, R, MEM, obs, LX, LV, LA, FX, FV, LLEN, NP, SPLIT, POOL, TK,
                       CF, CI)
            for c in range(N_STEP):
                stats[e, c] = 0.0
            stats[e, S_MIN_TTC] = math.inf
            stats[e, S_MIN_TTC_M] = math.inf
            for c in range(N_TERMS):
                terms[e, c] = 0.0
            rew[e] = 0.0
            term[e] = False
            trunc[e] = False
        else:
            _begin_step(e, actions[e], F, I, stats, CI)
    for e0 in range(0, n, _BLOCK):
        e1 = min(e0 + _BLOCK, n)
        for _ in range(CI[CI_SUB]):
            for e in range(e0, e1):
                if not reset_mask[e]:
                    _substep(e, F, I, R, H, MEM, PIN, GLA, XI, stats, LX, LV, TK, NP, CF, CI)
    for e in range(n):
        if not reset_mask[e]:
            _finish_step(e, F, I, obs, stats, terms, rew, LV, LA, NP, TK, CF, CI)
            term[e] = I[e, IDONE] == 1
            trunc[e] = I[e, IDONE] == 2


@nb.njit(**_KERNEL)
def _reset_batch(mask, at, F, I, R, MEM, obs, LX, LV, LA, FX, FV, LLEN, NP, SPLIT, POOL, TK,
                 CF, CI):  # pragma: no cover - compiled
    """Reset the environments where ``mask`` is true (``at[e]``: see ``_reset_env``)."""
    for e in range(mask.shape[0]):
        if mask[e]:
            _reset_env(e, at[e], F, I, R, MEM, obs, LX, LV, LA, FX, FV, LLEN, NP, SPLIT, POOL,
                       TK, CF, CI)


@nb.njit(**_KERNEL)
def _copy_env(e, d, F, I, R, H, MEM, F2, I2, R2, H2,
              MEM2):  # pragma: no cover - compiled
    """Copy the full state of environment e of one batch into slot d of another."""
    for c in range(F.shape[1]):
        F2[d, c] = F[e, c]
    for c in range(I.shape[1]):
        I2[d, c] = I[e, c]
    for c in range(STREAMS):
        R2[STREAMS * d + c] = R[STREAMS * e + c]
    for m in range(H.shape[1]):
        for c in range(H.shape[2]):
            H2[d, m, c] = H[e, m, c]
    for c in range(MEM.shape[1]):
        MEM2[d, c] = MEM[e, c]


@nb.njit(cache=True, inline="always", error_model="numpy")
def _branch(a, pid, horizon, PF, F2, I2, R2, H2, MEM2, PIN2, GLA2, XI2, obs2, stats2, terms2,
            rew2, LX, LV, LA, NP, TK, CF, CI):  # pragma: no cover - compiled
    """The return of one rollout branch from the state in slot 0: action ``a``, then rule
    ``pid``, until the episode ends or for ``horizon`` agent steps (<= 0: to the end)."""
    ret = 0.0
    act = a
    n = 0
    while True:
        _agent_step(0, act, F2, I2, R2, H2, MEM2, PIN2, GLA2, XI2, obs2, stats2, terms2, rew2,
                    LX, LV, LA, NP, TK, CF, CI)
        ret += rew2[0]
        n += 1
        if I2[0, IDONE] != 0 or (horizon > 0 and n >= horizon):
            return ret
        act = _policy(pid, obs2, 0, PF)


@nb.njit(**_KERNEL)
def oracle_value(e, horizon, heuristics, PF, F, I, R, H, MEM, F2, I2, R2, H2, MEM2, PIN2,
                 GLA2, XI2, obs2, stats2, terms2, rew2, LX, LV, LA, NP, TK, CF,
                 CI):  # pragma: no cover - compiled
    """The best return of ``oracle_action``'s branches from environment e's state (hold only
    when nothing is pending: delivering is then holding): the value a deeper clairvoyant
    lookahead compares."""
    best = -math.inf
    for a in range(2 if I[e, INP] > 0 else 1):
        for hh in range(heuristics.shape[0]):
            _copy_env(e, 0, F, I, R, H, MEM, F2, I2, R2, H2, MEM2)
            ret = _branch(a, heuristics[hh], horizon, PF, F2, I2, R2, H2, MEM2, PIN2, GLA2,
                          XI2, obs2, stats2, terms2, rew2, LX, LV, LA, NP, TK, CF, CI)
            best = max(best, ret)
    return best


@nb.njit(cache=True, inline="always", error_model="numpy")
def _resample_futures(d, seeds, m, F2, I2, R2, TK, CI):  # pragma: no cover - compiled
    """Give the copy in slot d futures of its own: the generator streams of sample m
    (``seeds[m]``), new durations of the pending tasks and new ends of the active ones (each
    drawn from its kind's lognormal, an active task's given the time it has run, by
    rejection; after 64 rejections it ends in the next step)."""
    for c in range(STREAMS):
        R2[STREAMS * d + c] = seeds[m, c]
    rn = _rs(d, ST_NOISE, CI)
    t = I2[d, IK] * DT
    for p in range(I2[d, INP]):
        kd = I2[d, IPK + p]
        F2[d, OPD + p] = math.exp(TK[kd, TK_MU] + TK[kd, TK_SIG] * normal(R2, rn))
    for a in range(I2[d, INA]):
        kd = I2[d, IAK + a]
        ran = t - F2[d, OAS + a]
        end = t + DT
        for _ in range(64):
            dur = math.exp(TK[kd, TK_MU] + TK[kd, TK_SIG] * normal(R2, rn))
            if dur > ran:
                end = F2[d, OAS + a] + dur
                break
        F2[d, OAE + a] = end


@nb.njit(**_KERNEL)
def planner_action(e, horizon, seeds, heuristics, PF, F, I, R, H, MEM, F2, I2, R2, H2,
                   MEM2, PIN2, GLA2, XI2, obs2, stats2, terms2, rew2, LX, LV, LA, NP, TK,
                   CF, CI):  # pragma: no cover - compiled
    """The present-state planner's action for environment e (``PresentStatePlanner``).

    As ``oracle_action``, but each branch is simulated on ``seeds.shape[0]`` copies whose
    futures are sampled (``_resample_futures``; the same samples for every branch) and on the
    leader's forecast in ``LX``, ``LV``, ``LA`` (row 0, with ``NP[0]`` samples); the branch of
    the best mean return is taken (hold on ties)."""
    if I[e, INP] == 0:
        return 0
    best = -math.inf
    best_a = 0
    for a in range(2):
        for hh in range(heuristics.shape[0]):
            ret = 0.0
            for m in range(seeds.shape[0]):
                _copy_env(e, 0, F, I, R, H, MEM, F2, I2, R2, H2, MEM2)
                I2[0, IPAIR] = 0
                _resample_futures(0, seeds, m, F2, I2, R2, TK, CI)
                ret += _branch(a, heuristics[hh], horizon, PF, F2, I2, R2, H2, MEM2, PIN2,
                               GLA2, XI2, obs2, stats2, terms2, rew2, LX, LV, LA, NP, TK, CF,
                               CI)
            if ret > best:
                best = ret
                best_a = a
    return best_a


@nb.njit(**_KERNEL)
def oracle_action(e, horizon, heuristics, PF, F, I, R, H, MEM, F2, I2, R2, H2,
                  MEM2, PIN2, GLA2, XI2, obs2, stats2, terms2, rew2, LX, LV, LA, NP, TK,
                  CF, CI):  # pragma: no cover - compiled
    """The foresight oracle's action for environment e (module docstring).

    For each first action (hold, deliver) and each base heuristic, a copy of the state is
    simulated until the episode ends or for ``horizon`` agent steps (``horizon`` <= 0: to the
    end); returns the first action of the best simulated return (hold on ties) and 0 when no
    task is pending (both actions are then the same)."""
    if I[e, INP] == 0:
        return 0
    best = -math.inf
    best_a = 0
    for a in range(2):
        for hh in range(heuristics.shape[0]):
            _copy_env(e, 0, F, I, R, H, MEM, F2, I2, R2, H2, MEM2)
            ret = _branch(a, heuristics[hh], horizon, PF, F2, I2, R2, H2, MEM2, PIN2, GLA2,
                          XI2, obs2, stats2, terms2, rew2, LX, LV, LA, NP, TK, CF, CI)
            if ret > best:
                best = ret
                best_a = a
    return best_a
