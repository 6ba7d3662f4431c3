"""``idmts/workload-v0``: a fast in-vehicle workload manager behind real NGSIM I-80 leaders.

``NGSIMWorkloadEnv`` holds the description in Gymnasium's sections, ``NGSIMWorkloadVectorEnv``
is its native vector environment, and the guide (``docs/guide/workload.md``) says how the
defaults were chosen.

Everything that moves is compiled: one numba call advances the platoon of every environment
of a batch by one agent step (``law``, ``ballistic``, ``perceive``), draws the arrivals,
durations, glances and noise from a per-environment splitmix64 generator whose state is an
array entry (so each environment is deterministic per seed and independent of numba's global
random state), accounts for the safety measures, computes the reward and the observation,
and, in the vector environment, resets the environments that ended on the previous step.
The vector kernel advances blocks of ``_BLOCK`` environments integration step by integration
step (environments innermost), which lets the processor overlap independent environments'
chains of divisions while their state stays in cache; it runs without numba's
reference-counting runtime (``_NO_NRT``). Each environment's sequence of states and random
draws is the same as the single environment's.
Drivers are drawn per episode from a pool of ``driver_pool`` parameter sets sampled once from
the population with ``driver_pool_seed`` (``population.sample(n, rng)``), which keeps resets
compiled; the pool is part of the environment's definition, like the pairs data.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numba as nb
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numba.core.cpu import CPUTargetOptions
from numpy.typing import ArrayLike

from ..config import (
    driver_overrides,
    resolve_population,
)
from ..distraction import DEFAULT_TASKS, Task, parse_tasks
from ..impairment import impairment_from_config
from ..models import FIELDS, DriverParams
from ..models.laws import S_MIN, kernel_model_id, law, task_saturation_scalar
from ..paths import PACKAGE_DIR
from ..sim.integrator import ballistic
from ..sim.perception import (
    GAP_CV,
    LAG,
    MEM_WIDTH,
    RATE_SD,
    RHO,
    history_length,
    perceive,
)
from ..stats import lognormal_params
from ..traffic import Baseline, ConstantPolicy
from .spec import HARD_BRAKING_KEY, EnvSpec, Key, task_keys

ENV_ID = "idmts/workload-v0"
"""The Gymnasium id ``register`` registers."""

DT = 0.1
"""Integration step (s): the sampling step of the NGSIM pairs, which the leader replays."""

DATA_PATH = PACKAGE_DIR.parent / "data" / "ngsim_i80_pairs.csv.gz"
"""The 228 NGSIM I-80 pairs of the project checkout (``data: null`` uses them; the bundled
24-pair sample where they are absent)."""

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
NF = OEP + N_EP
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
 CI_MAXACT) = range(10)
N_CI = 10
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


# -- generator -----------------------------------------------------------------------------
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, inline="always", error_model="numpy")
def _next_u64(rng, e):  # pragma: no cover - compiled
    """splitmix64 (Steele, Lea & Flood 2014): advance ``rng[e]`` and return 64 random bits."""
    z = rng[e] + _GOLDEN
    rng[e] = z
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True, inline="always", error_model="numpy")
def _uniform(rng, e):  # pragma: no cover - compiled
    """Uniform draw in [0, 1) from the top 53 bits."""
    return np.float64(np.int64(_next_u64(rng, e) >> np.uint64(11))) * (1.0 / 9007199254740992.0)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _normal(rng, e):  # pragma: no cover - compiled
    """Standard normal draw (Box-Muller, one of the pair)."""
    u1 = 1.0 - _uniform(rng, e)
    u2 = _uniform(rng, e)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _randint(rng, e, n):  # pragma: no cover - compiled
    """Uniform integer in [0, n)."""
    return min(np.int64(_uniform(rng, e) * n), n - 1)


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
        ``STREAMS`` splitmix64 states (uint64, from ``numpy.random.SeedSequence``); the first
        is ``seed_state(seed)``.
    """
    return np.random.SeedSequence(int(seed)).generate_state(STREAMS, np.uint64)


def seed_state(seed: int) -> np.uint64:
    """Generator state of an environment seeded with ``seed``.

    Parameters
    ----------
    seed : int
        Any non-negative integer.

    Returns
    -------
    numpy.uint64
        The splitmix64 state (from ``numpy.random.SeedSequence``).
    """
    return np.random.SeedSequence(int(seed)).generate_state(1, np.uint64)[0]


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
def _observe(e, F, I, obs, LA, NP, TK, CF, CI):  # pragma: no cover - compiled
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


@nb.njit(**_KERNEL)
def _reset_env(e, at, F, I, R, MEM, obs, LX, LV, LA, FX, FV, LLEN, NP, SPLIT, POOL, TK, CF,
               CI):  # pragma: no cover - compiled
    """Start a new episode of environment e from its generator state ``R[e]``: on a pair of
    the split drawn at random from a random start, or (``at`` >= 0) on pair ``SPLIT[at]``
    from the start of its record."""
    nv = CI[CI_V]
    sub = CI[CI_SUB]
    re = _rs(e, ST_EPISODE, CI)
    pair = SPLIT[at] if at >= 0 else SPLIT[_randint(R, re, SPLIT.shape[0])]
    avail = NP[pair] - 1
    span = CI[CI_MAXSTEPS] * sub
    warm = min(CI[CI_WARMUP], max(avail - sub, 0) // 2)
    start = 0 if at >= 0 else _randint(R, re, max(avail - span - warm, 0) + 1)
    F[e, :] = 0.0
    I[e, :] = 0
    I[e, IPAIR] = pair
    I[e, ISTART] = start
    I[e, IEND] = max(min(span, avail - start - warm) // sub, 1)
    npool = CI[CI_NPOOL]
    for j in range(1, nv):
        idx = _randint(R, re, npool)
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
    _observe(e, F, I, obs, LA, NP, TK, CF, CI)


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
        xi_s = _normal(R, rn)
        xi_r = _normal(R, rn)
        rho = math.exp(-DT / tau)
    if gl >= 0:
        if F[e, OGL] <= 0.0:
            off = 1 - I[e, IOFF]
            I[e, IOFF] = off
            rg = _rs(e, ST_GLANCE, CI)
            if off == 1:
                dur = math.exp(TK[gl, TK_OFF_MU] + TK[gl, TK_OFF_SIG] * _normal(R, rg))
            else:
                dur = math.exp(TK[gl, TK_ON_MU] + TK[gl, TK_ON_SIG] * _normal(R, rg))
            F[e, OGL] += dur
        F[e, OGL] -= DT
    else:
        I[e, IOFF] = 0
        F[e, OGL] = 0.0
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
    if rate > 0.0 and _uniform(R, ra) < p_arr:
        stats[e, S_ARR] += 1.0
        if m < q or CI[CI_VERSION] >= 1:  # v1 draws kind and duration always (fixed arrivals)
            u = _uniform(R, ra)
            kd = ntk - 1
            for c in range(ntk):
                if u < TK[c, TK_CUM]:
                    kd = c
                    break
            dur = math.exp(TK[kd, TK_MU] + TK[kd, TK_SIG] * _normal(R, ra))
        if m < q:
            F[e, OPT + m] = t
            F[e, OPD + m] = dur
            I[e, IPK + m] = kd
            I[e, INP] = m + 1
        else:
            stats[e, S_EXP] += 1.0


@nb.njit(cache=True, inline="always", error_model="numpy")
def _finish_step(e, F, I, obs, stats, terms, rew, LA, NP, TK, CF,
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
    _observe(e, F, I, obs, LA, NP, TK, CF, CI)


@nb.njit(**_KERNEL)
def _agent_step(e, action, F, I, R, H, MEM, PIN, GLA, XI, obs, stats, terms, rew, LX, LV, LA,
                NP, TK, CF, CI):  # pragma: no cover - compiled
    """Advance environment e by one agent step (deliver if ``action`` == 1, else hold)."""
    _begin_step(e, action, F, I, stats, CI)
    for _ in range(CI[CI_SUB]):
        _substep(e, F, I, R, H, MEM, PIN, GLA, XI, stats, LX, LV, TK, NP, CF, CI)
    _finish_step(e, F, I, obs, stats, terms, rew, LA, NP, TK, CF, CI)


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
            _finish_step(e, F, I, obs, stats, terms, rew, LA, NP, TK, CF, CI)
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
            ret = 0.0
            act = a
            n = 0
            while True:
                _agent_step(0, act, F2, I2, R2, H2, MEM2, PIN2, GLA2, XI2, obs2,
                            stats2, terms2, rew2, LX, LV, LA, NP, TK, CF, CI)
                ret += rew2[0]
                n += 1
                if I2[0, IDONE] != 0 or (horizon > 0 and n >= horizon):
                    break
                act = _policy(heuristics[hh], obs2, 0, PF)
            if ret > best:
                best = ret
                best_a = a
    return best_a


# -- data and configuration ------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def _load_data(path: str, paper_filter: bool) -> dict[str, Any]:
    from ..calibration import load_pairs

    b = load_pairs(path, paper_filter=paper_filter)
    n = b.n.astype(np.int64)
    cols = max(int(n.max()), 2)

    def filled(a: np.ndarray) -> np.ndarray:
        out = np.array(a[:, :cols], dtype=float)
        for p in range(out.shape[0]):
            out[p, n[p]:] = out[p, n[p] - 1]
        return np.ascontiguousarray(out)

    lv = filled(b.leader_v)
    la = np.zeros_like(lv)
    la[:, 1:] = np.diff(lv, axis=1) / DT
    la[:, 0] = la[:, 1]
    for p in range(la.shape[0]):
        la[p, n[p]:] = 0.0
    out = {"LX": filled(b.leader_x), "LV": lv, "LA": la, "FX": filled(b.follower_x),
           "FV": filled(b.follower_v), "LLEN": np.asarray(b.leader_length, float),
           "NP": n, "keys": b.driver_keys(), "pair_id": np.asarray(b.pair_id, np.int64)}
    # what a split by recording time needs: each pair's period, vehicles and start time
    import pandas as pd

    head = pd.read_csv(path, nrows=0).columns
    if {"period", "leader_id", "follower_id", "t_src"} <= set(head) and len(b.meta):
        start = pd.read_csv(path, usecols=["pair_id", "t_src"]).groupby("pair_id")["t_src"].min()
        per = b.meta["period"].astype(str).to_numpy()
        out["start"] = start.reindex(b.pair_id).to_numpy(float)
        out["leaders"] = np.char.add(np.char.add(per, ":"),
                                     b.meta["leader_id"].astype(str).to_numpy())
        out["followers"] = np.char.add(np.char.add(per, ":"),
                                       b.meta["follower_id"].astype(str).to_numpy())
        out["period"] = per
    return out


def split_pairs(keys: Sequence[str], split: str, seed: int = 0,
                test_fraction: float = 0.3) -> np.ndarray:
    """Indices of the pairs of a split, the pairs split by follower vehicle.

    Parameters
    ----------
    keys : sequence of str
        One follower key per pair (``PairBatch.driver_keys``).
    split : {"train", "test", "all"}
        Which pairs.
    seed : int, default 0
        Seed of the shuffle of the distinct keys.
    test_fraction : float, default 0.3
        Share of the distinct follower vehicles in the test set (dimensionless).

    Returns
    -------
    numpy.ndarray
        Sorted pair indices (int64).
    """
    keys = np.asarray(keys).astype(str)
    idx = np.arange(len(keys), dtype=np.int64)
    if split == "all":
        return idx
    uniq = np.unique(keys)
    perm = np.random.default_rng(int(seed)).permutation(len(uniq))
    n_test = int(round(test_fraction * len(uniq)))
    n_test = min(max(n_test, 1), len(uniq) - 1) if len(uniq) > 1 else 0
    test_keys = set(uniq[perm[:n_test]].tolist())
    in_test = np.array([k in test_keys for k in keys], bool)
    return idx[in_test] if split == "test" else idx[~in_test]


SPEC = EnvSpec("idmts/workload-v0", "deliver (1) or hold (0) the oldest pending secondary task "
               "of an IDMTS driver behind a recorded NGSIM I-80 leader, with IDMTS followers "
               "behind it.", (
    Key("data", None, "pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the bundled sample)",
        kind="any", values="null or path"),
    Key("paper_filter", True, "keep the pairs of the paper's filter (passenger-car leader, >= "
        "60 s)", kind="bool"),
    Key("split", "train", "pairs split by follower vehicle", kind="choice",
        choices=("train", "test", "all")),
    Key("split_seed", 0, "seed of the split", kind="int", low=0),
    Key("test_fraction", 0.3, "share of the follower vehicles in the test set", low=0.0,
        high=1.0, strict=True),
    Key("duration", 60.0, "episode length (less where the pair's record is shorter)", "s",
        low=0.0, strict=True),
    Key("action_repeat", 5, "integration steps of 0.1 s per agent step", kind="int", low=1),
    Key("n_followers", 3, "IDMTS drivers behind the managed driver", kind="int", low=0,
        high=MAX_FOLLOWERS),
    Key("vehicle_length", 5.0, "length of the simulated vehicles (the leader's is recorded)",
        "m", low=0.0, strict=True),
    Key("population", "ngsim_i80", "the drivers (managed and followers)", kind="any",
        values="name, path or mapping"),
    Key("driver", None, "DriverParams fields set on every driver, e.g. {delta: 0.8}",
        kind="any", values="null or mapping"),
    Key("driver_pool", 4096, "parameter sets drawn once from the population ...", kind="int",
        low=1),
    Key("driver_pool_seed", 0, "... with this seed; each episode draws its drivers from them",
        kind="int", low=0),
    *task_keys(0.2, MAX_PENDING),
    Key("impairment", "default", "how each task kind impairs perception "
        "(impairment_from_config): \"default\" the per-kind defaults, null none", kind="any",
        values="null, \"default\" or mapping"),
    Key("delivery_reward", 1.0, "reward per delivered task", low=0.0),
    Key("ttc_threshold", 4.0, "TTC* of TET and TIT", "s", low=0.0, strict=True),
    Key("tet_penalty", 1.0, "reward weight of the time exposed to TTC <= TTC* (vehicle-s)",
        low=0.0),
    Key("tit_penalty", 1.0, "reward weight of the time-integrated TTC deficit (s2)", low=0.0),
    Key("drac_threshold", 3.35, "DRAC above which braking counts as a conflict", "m/s2",
        low=0.0, strict=True),
    Key("drac_penalty", 1.0, "reward weight of the DRAC conflict time (vehicle-s)", low=0.0),
    HARD_BRAKING_KEY,
    Key("hard_braking_penalty", 1.0, "reward weight per hard-braking event", low=0.0),
    Key("collision_penalty", 50.0, "reward weight per collision", low=0.0),
    Key("expiry_penalty", 0.0, "reward weight per expired task", low=0.0),
    Key("terminate_on_collision", True, "end the episode at a collision", kind="bool"),
    Key("ts_threshold", 0.8, "task saturation of the threshold rules", low=0.0, strict=True),
    Key("calm_decel", 0.5, "deceleration of the leader below which traffic counts as calm "
        "(calm-traffic rule)", "m/s2", low=0.0),
    Key("calm_ttc", 8.0, "TTC above which traffic counts as calm (calm-traffic rule)", "s",
        low=0.0),
    Key("oracle_horizon", 0, "look-ahead of the clairvoyant oracle in agent steps (0: to the "
        "end of the longest task)", kind="int", low=0),
    Key("warmup", 5.0, "driving before the agent acts, without tasks", "s", low=0.0),
), yaml_name="workload_ngsim.yaml")
"""The config keys of ``idmts/workload-v0``."""

SPEC_V1 = EnvSpec("idmts/workload-v1", SPEC.summary + " Fixed arrivals per seed, a delivery "
                  "credited when its task ends, one task at a time.", (
    *SPEC.keys,
    Key("max_active", 1, "tasks active at once (a delivery beyond is a no-op; concurrent "
        "tasks' impairments combine as Impairment.combine)", kind="int", low=1,
        high=MAX_ACTIVE),
    Key("split_by", "time", "time: the test set is the last test_fraction of each recording "
        "period and no vehicle (leader or follower) is on both sides; follower: v0's split "
        "by follower vehicle", kind="choice", choices=("time", "follower")),
), yaml_name="workload_v1.yaml")
"""The config keys of ``idmts/workload-v1``."""


def split_pairs_by_time(period: Sequence[str], leaders: Sequence[str],
                        followers: Sequence[str], start: ArrayLike, split: str,
                        test_fraction: float = 0.3) -> np.ndarray:
    """Indices of the pairs of a split by recording time: the test set is the last
    ``test_fraction`` of each period's time window, and no vehicle is on both sides.

    A pair is in the test set when its record starts in the last ``test_fraction`` of the
    span of its period's start times; a pair of the rest joins the train set only if neither
    its leader nor its follower appears in a test pair (as leader or follower), so that no
    recorded vehicle is seen in training and testing.

    Parameters
    ----------
    period : sequence of str
        Recording period of each pair.
    leaders, followers : sequence of str
        Vehicle keys of each pair's leader and follower (unique across periods).
    start : ArrayLike
        Start time of each pair's record within its period (s).
    split : {"train", "test", "all"}
        Which pairs.
    test_fraction : float, default 0.3
        Share of each period's time window in the test set (dimensionless).

    Returns
    -------
    numpy.ndarray
        Sorted pair indices (int64).
    """
    period = np.asarray(period).astype(str)
    start = np.asarray(start, float)
    idx = np.arange(len(period), dtype=np.int64)
    if split == "all":
        return idx
    test = np.zeros(len(period), bool)
    for per in np.unique(period):
        m = period == per
        lo, hi = np.nanmin(start[m]), np.nanmax(start[m])
        test |= m & (start >= lo + (1.0 - test_fraction) * (hi - lo))
    seen = set(np.asarray(leaders)[test].tolist()) | set(np.asarray(followers)[test].tolist())
    train = ~test & np.array([a not in seen and b not in seen
                              for a, b in zip(leaders, followers, strict=True)], bool)
    return idx[test] if split == "test" else idx[train]


def default_config() -> dict[str, Any]:
    """The default configuration of ``idmts/workload-v0`` (``SPEC``).

    Returns
    -------
    dict
        A fresh dict of every key and its default.
    """
    return SPEC.defaults()


class _Setup:
    """The validated configuration, compiled-kernel tables and data of an environment."""

    def __init__(self, config: Mapping[str, Any] | None, kwargs: Mapping[str, Any],
                 owner: str, spec: EnvSpec = SPEC, version: int = 0) -> None:
        cfg = spec.merge(owner, config, kwargs)
        self.config = cfg
        self.version = version
        v = spec.check(cfg)
        path = cfg["data"]
        if path is None and version >= 1 and not DATA_PATH.exists():
            raise ValueError(f"{spec.env_id} needs the NGSIM I-80 pairs {str(DATA_PATH)!r} "
                             "(in a checkout of the repository), or config['data'] = a pairs "
                             "CSV written by `idmts data`; the bundled 24-pair sample is not "
                             "a benchmark")
        if path is None:
            from ..calibration.data import SAMPLE_PATH

            path = DATA_PATH if DATA_PATH.exists() else SAMPLE_PATH
        if not Path(path).exists():
            raise ValueError(f"config['data']: no such file {str(path)!r}")
        self.data = _load_data(str(path), cfg["paper_filter"])
        frac = v["test_fraction"]
        if frac >= 1.0:
            raise ValueError(f"config['test_fraction'] must be < 1, got {frac!r}")
        if cfg.get("split_by", "follower") == "time":
            d = self.data
            if "start" not in d:
                raise ValueError(f"config['split_by']='time' needs the columns period, "
                                 f"leader_id, follower_id and t_src in {str(path)!r}; use "
                                 "split_by 'follower'")
            self.split = split_pairs_by_time(d["period"], d["leaders"], d["followers"],
                                             d["start"], cfg["split"], frac)
        else:
            self.split = split_pairs(self.data["keys"], cfg["split"], cfg["split_seed"], frac)
        if not len(self.split):
            raise ValueError("the split has no pairs")
        duration, sub, nf = v["duration"], v["action_repeat"], v["n_followers"]
        length = v["vehicle_length"]
        pop = resolve_population(cfg["population"], "config['population']", model="idmts")
        npool = v["driver_pool"]
        # v1: the train and test splits draw their drivers from pools of their own
        pool_seed = (cfg["driver_pool_seed"] if version == 0 else
                     [cfg["driver_pool_seed"], ("train", "test", "all").index(cfg["split"])])
        params = pop.sample(npool, np.random.default_rng(pool_seed))
        drv = driver_overrides(cfg["driver"], "config['driver']")
        if drv:
            try:
                params = params.replace(**drv)
            except ValueError as exc:
                raise ValueError(f"config['driver']: {exc}") from None
        self.params: DriverParams = params
        self.pool = np.ascontiguousarray(
            np.stack([np.broadcast_to(np.asarray(getattr(params, f), float), (npool,))
                      for f in FIELDS]))
        model = kernel_model_id("idmts", self.pool[FIELDS.index("gamma")])
        self.tasks, self.tk = self._tasks(cfg)
        rate, mp, max_wait = v["task_rate"], v["max_pending"], v["max_wait"]
        ttc, drac, hb = v["ttc_threshold"], v["drac_threshold"], v["hard_braking"]
        self.pf = np.array([v["ts_threshold"], v["calm_decel"], v["calm_ttc"]])
        warmup = int(round(v["warmup"] / DT))
        self.max_steps = max(1, int(round(duration / (DT * sub))))
        self.cf = np.zeros(N_CF)
        self.cf[[CF_RATE, CF_MAX_WAIT, CF_TTC, CF_DRAC, CF_HB, CF_LEN, CF_DURATION,
                 CF_P_ARRIVE]] = (rate, max_wait, ttc, drac, hb, length, duration,
                                  -math.expm1(-rate * DT))
        self.cf[[CF_W_DELIV, CF_W_TET, CF_W_TIT, CF_W_DRAC, CF_W_HB, CF_W_COLL, CF_W_EXP]] = [
            float(cfg[k]) for k in ("delivery_reward", "tet_penalty", "tit_penalty",
                                    "drac_penalty", "hard_braking_penalty",
                                    "collision_penalty", "expiry_penalty")]
        self.ci = np.zeros(N_CI, np.int64)
        self.ci[[CI_V, CI_Q, CI_SUB, CI_MAXSTEPS, CI_MODEL, CI_TERM, CI_NPOOL, CI_WARMUP,
                 CI_VERSION, CI_MAXACT]] = (
            nf + 2, mp, sub, self.max_steps, model, int(cfg["terminate_on_collision"]), npool,
            warmup, version, v.get("max_active", MAX_ACTIVE))
        d = self.data
        self.tables = (d["LX"], d["LV"], d["LA"], d["FX"], d["FV"], d["LLEN"], d["NP"],
                       self.split, self.pool, self.tk, self.cf, self.ci)

    @staticmethod
    def _tasks(cfg: Mapping[str, Any]) -> tuple[list[Task], np.ndarray]:
        out, shares = parse_tasks(cfg["tasks"], "config['tasks']")
        imps = impairment_from_config(cfg["impairment"], "config['impairment']")
        tk = np.zeros((len(out), N_TK))
        tk[:, TK_TAU] = math.inf
        cum = np.cumsum(shares)
        for k, task in enumerate(out):
            tk[k, TK_DEMAND] = task.demand
            tk[k, TK_MU], tk[k, TK_SIG] = task.lognormal
            tk[k, TK_MEAN] = task.mean_duration
            tk[k, TK_CUM] = cum[k]
            imp = imps.of(task.name) if imps is not None else None
            if imp is None:
                continue
            tk[k, TK_DELAY] = imp.reaction_delay
            if imp.glances is not None:
                g = imp.glances
                tk[k, TK_GLANCE] = 1.0
                for (mean, sd), cols in (((g.off_mean, g.off_sd), (TK_OFF_MU, TK_OFF_SIG)),
                                         ((g.on_mean, g.on_sd), (TK_ON_MU, TK_ON_SIG))):
                    tk[k, cols[0]], tk[k, cols[1]] = lognormal_params(mean, sd)
            if imp.noise is not None:
                tk[k, TK_NOISE] = 1.0
                tk[k, TK_GAPCV] = imp.noise.gap_cv
                tk[k, TK_RATESD] = imp.noise.rate_sd
                tk[k, TK_TAU] = imp.noise.correlation_time
        tk[-1, TK_CUM] = 1.0
        return out, tk


class _Batch:
    """State arrays of ``n`` environments and the compiled calls on them."""

    def __init__(self, setup: _Setup, n: int) -> None:
        self.setup = setup
        self.n = n
        self.F = np.zeros((n, NF))
        self.I = np.zeros((n, NI), np.int64)
        self.R = np.zeros(n * STREAMS, np.uint64)
        self.H = np.zeros((n, history_length(DT), 3))
        self.MEM = np.zeros((n, MEM_WIDTH))
        self.PIN = np.zeros((n, 4))
        self.GLA = np.zeros(n, np.bool_)
        self.XI = np.zeros((n, 2))
        self.obs = np.zeros((n, len(OBS_NAMES)), np.float32)
        self.stats = np.zeros((n, N_STEP))
        self.terms = np.zeros((n, N_TERMS))
        self.rew = np.zeros(n)
        self.term = np.zeros(n, np.bool_)
        self.trunc = np.zeros(n, np.bool_)
        self.reset_mask = np.zeros(n, np.bool_)
        self.stats[:, S_MIN_TTC:S_MIN_TTC_M + 1] = math.inf

    def reset(self, mask: np.ndarray, at: np.ndarray | None = None) -> None:
        s = self.setup.tables
        if at is None:
            at = np.full(self.n, -1, np.int64)
        _reset_batch(mask, at, self.F, self.I, self.R, self.MEM, self.obs, *s)
        self.stats[mask] = 0.0
        self.stats[mask, S_MIN_TTC:S_MIN_TTC_M + 1] = math.inf
        self.terms[mask] = 0.0

    def step(self, actions: np.ndarray, autoreset: bool) -> None:
        (lx, lv, la, fx, fv, llen, npair, split, pool, tk, cf, ci) = self.setup.tables
        _step_batch(actions, autoreset, self.F, self.I, self.R, self.H,
                    self.MEM, self.PIN, self.GLA, self.XI, self.obs, self.stats, self.terms,
                    self.rew, self.term, self.trunc, self.reset_mask, lx, lv, la, fx, fv, llen,
                    npair, split, pool, tk, cf, ci)

    def info(self, e: int) -> dict[str, Any]:
        """The ``info`` dict of environment e (module docstring)."""
        st = self.stats[e]
        out: dict[str, Any] = {k: float(st[c]) for c, k in enumerate(STEP_NAMES)}
        for key in ("delivered", "expired", "arrived", "hard_braking", "collisions"):
            out[key] = int(out[key])
        ep = self.F[e, OEP:OEP + N_EP]
        out.update({k: float(ep[c]) for c, k in enumerate(EPISODE_NAMES)})
        for key in ("episode_delivered", "episode_expired", "episode_arrived",
                    "episode_hard_braking", "episode_collisions"):
            out[key] = int(out[key])
        out["reward_terms"] = {k: float(self.terms[e, c]) for c, k in enumerate(TERM_NAMES)}
        i = self.I[e]
        out.update({"crashed": bool(i[ICR + 1]), "pending": int(i[INP]),
                    "active_tasks": int(i[INA]), "speed": float(self.F[e, OV + 1]),
                    "pair_id": int(self.setup.data["pair_id"][i[IPAIR]]),
                    "start_time": float(i[ISTART] * DT), "time": float(i[IK] * DT)})
        return out


def _check_action(action: Any) -> int:
    a = np.asarray(action)
    if a.size != 1:
        raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
    val = a.reshape(-1)[0]
    if val not in (0, 1):
        raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
    return int(val)


class NGSIMWorkloadEnv(gym.Env):
    """Deliver or hold secondary tasks of an IDMTS driver behind a real NGSIM I-80 leader.

    ## Description

    A single lane. Vehicle 0 is a recorded NGSIM I-80 leader, replayed from the pairs data
    (``data/ngsim_i80_pairs.csv.gz``, loaded by ``idmts_env.calibration.load_pairs``); vehicle 1
    is the *managed* IDMTS driver, starting where the recorded follower was; vehicles 2 ..
    ``n_followers + 1`` are IDMTS drivers behind it, starting at their equilibrium gaps at the
    managed driver's speed. Every driver's parameters come from ``population`` (NGSIM I-80, the
    paper's Table 5, by default). Each episode samples a pair of the ``split`` and a start time
    uniformly among those that leave ``warmup`` + ``duration`` seconds of record (shorter pairs
    give shorter episodes). During the ``warmup`` (5 s by default) the drivers follow the record
    undistracted, with no task arriving and nothing measured; the episode starts from the state
    they reach. Without it the placement (the managed driver at the recorded follower's gap and
    speed, with parameters of its own) is braked off in the episode's first two seconds: with
    never a task delivered it caused 0.6 hard-braking onsets per episode, 0.015 with the
    warm-up (200 train episodes). Pairs are split into train and test sets *by follower vehicle*
    (``PairBatch.driver_keys``): a shuffle by ``split_seed`` puts ``test_fraction`` of the
    vehicles in the test set, so no recorded driver's trajectories appear in both.

    Secondary tasks arrive, queue and expire as in ``idmts/distraction-v1``: arrivals are Poisson
    (``task_rate`` per s, one draw per 0.1 s integration step), a task kind is drawn by ``share``
    with a lognormal duration (``mean_duration``, ``sd_duration``), at most ``max_pending`` wait
    (an arrival at a full queue is lost and counted as expired) and a task not delivered within
    ``max_wait`` s expires. A delivered task is
    active for its duration: its demand adds to the managed driver's task demand (compensation,
    through ``idmts_env.models.laws.law``) and its kind's impairment (``impairment``, read by
    ``idmts_env.impairment.impairment_from_config``; ``"default"``:
    ``idmts_env.impairment.TASK_IMPAIRMENTS``) acts through
    ``idmts_env.sim.perception.perceive``: the reaction delay, glances away with lognormal
    durations (a task starts with a glance away; off- and on-road glances then alternate) and the
    HDM perception noise. Concurrent tasks combine as ``Impairment.combine``: the longest delay,
    the glances of the first kind (in ``tasks`` order) that has them, the larger noise. Up to
    ``MAX_ACTIVE`` tasks can be active at once (a delivery beyond that is a no-op). The followers
    are never distracted.

    ## Action Space

    Each agent step (``action_repeat`` = 5 integration steps = 0.5 s) the
    agent delivers the oldest pending task (1) or holds (0) (``Discrete(2)``).

    ## Observation Space

    ``Box(-10, 10, (16,), float32)`` (``OBS_NAMES``), finite in every state: own speed /
    30 m/s, gap / 100 m (at most 2), approach rate / 10 m/s, task saturation (at most 5), inverse
    TTC (1/s, at most 5, 0 when not closing in), the leader's recorded acceleration / 3 m/s2, the
    leader's speed / 30 m/s, current demand, queue fill, the oldest pending task's demand and
    waiting time / max_wait, the active tasks' remaining time / 60 s (at most 2), whether the
    driver glances away now, the largest inverse TTC among the followers, the first follower's
    gap / 100 m and the share of the episode left.

    ## Rewards

    Reward per agent step (surrogate safety measures over the managed driver and its followers,
    evaluated after every integration step of length dt = 0.1 s):

    ```text
        delivery_reward * delivered
      - tet_penalty * TET          sum over vehicles and steps of dt [0 <= TTC <= ttc_threshold] (s)
      - tit_penalty * TIT          sum of dt (ttc_threshold - TTC) over the same (s^2)
      - drac_penalty * DRAC_exp    sum of dt [DRAC > drac_threshold] (s)
      - hard_braking_penalty * hard-braking onsets (a driver's acceleration falls below
                                   hard_braking)
      - collision_penalty * collisions (vehicles whose gap reaches 0)
      - expiry_penalty * expired
    ```

    TTC = s / dv while closing in (dv = v - v_leader > 0; s the bumper-to-bumper gap, 0 at
    contact), TET and TIT as Minderhoud & Bovy (2001), DRAC = dv^2 / (2 s) (Almqvist et al.
    1991; the threshold 3.35 m/s2 of Archer 2005).

    ## Starting State

    A pair of the ``split`` and a start time drawn uniformly among those leaving ``warmup`` +
    ``duration`` s of record; drivers drawn from the pool; the state reached after the
    undistracted ``warmup``, with an empty task queue.

    ## Episode End

    Truncated after ``duration`` s (or at the end of a shorter record); terminated at a
    collision when ``terminate_on_collision``.

    ## Arguments

    ``gym.make("idmts/workload-v0", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/workload-v0 -->
    - `data` (null; null or path): pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the
      bundled sample)
    - `paper_filter` (true; true | false): keep the pairs of the paper's filter (passenger-car
      leader, >= 60 s)
    - `split` (train; train | test | all): pairs split by follower vehicle
    - `split_seed` (0; integer >= 0): seed of the split
    - `test_fraction` (0.3; (0, 1]): share of the follower vehicles in the test set
    - `duration` (60.0 s; > 0): episode length (less where the pair's record is shorter)
    - `action_repeat` (5; integer >= 1): integration steps of 0.1 s per agent step
    - `n_followers` (3; integer in [0, 8]): IDMTS drivers behind the managed driver
    - `vehicle_length` (5.0 m; > 0): length of the simulated vehicles (the leader's is recorded)
    - `population` (ngsim_i80; name, path or mapping): the drivers (managed and followers)
    - `driver` (null; null or mapping): DriverParams fields set on every driver, e.g. {delta:
      0.8}
    - `driver_pool` (4096; integer >= 1): parameter sets drawn once from the population ...
    - `driver_pool_seed` (0; integer >= 0): ... with this seed; each episode draws its drivers
      from them
    - `tasks` (see default_config(); list of mappings): task kinds (name, demand in units of
      task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals);
      default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
    - `task_rate` (0.2 1/s; >= 0): Poisson arrival rate of tasks
    - `max_pending` (3; integer in [1, 16]): tasks waiting at most (an arrival at a full queue
      expires)
    - `max_wait` (30.0 s; > 0): waiting time after which a pending task expires
    - `impairment` (default; null, "default" or mapping): how each task kind impairs perception
      (impairment_from_config): "default" the per-kind defaults, null none
    - `delivery_reward` (1.0; >= 0): reward per delivered task
    - `ttc_threshold` (4.0 s; > 0): TTC* of TET and TIT
    - `tet_penalty` (1.0; >= 0): reward weight of the time exposed to TTC <= TTC* (vehicle-s)
    - `tit_penalty` (1.0; >= 0): reward weight of the time-integrated TTC deficit (s2)
    - `drac_threshold` (3.35 m/s2; > 0): DRAC above which braking counts as a conflict
    - `drac_penalty` (1.0; >= 0): reward weight of the DRAC conflict time (vehicle-s)
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `hard_braking_penalty` (1.0; >= 0): reward weight per hard-braking event
    - `collision_penalty` (50.0; >= 0): reward weight per collision
    - `expiry_penalty` (0.0; >= 0): reward weight per expired task
    - `terminate_on_collision` (true; true | false): end the episode at a collision
    - `ts_threshold` (0.8; > 0): task saturation of the threshold rules
    - `calm_decel` (0.5 m/s2; >= 0): deceleration of the leader below which traffic counts as
      calm (calm-traffic rule)
    - `calm_ttc` (8.0 s; >= 0): TTC above which traffic counts as calm (calm-traffic rule)
    - `oracle_horizon` (0; integer >= 0): look-ahead of the clairvoyant oracle in agent steps
      (0: to the end of the longest task)
    - `warmup` (5.0 s; >= 0): driving before the agent acts, without tasks
    <!-- /keys -->

    ## Baselines

    Baselines (``NGSIMWorkloadEnv.baselines``): never deliver, always deliver, a task-saturation
    threshold (deliver while TS <= 0.8), a calm-traffic rule (hold while the leader decelerates
    harder than 0.5 m/s2 or any TTC in the platoon is below 8 s) and a foresight oracle
    (``ForesightOracle``). The oracle is a parallel rollout (Bertsekas' rollout algorithm with
    several base heuristics): at every decision with a task pending it copies the environment's
    full state (the recorded leader's future, the generator state and hence the future arrivals,
    durations and glances), simulates both actions followed by each of the four simple rules
    until the episode ends (or for ``horizon`` agent steps) with the compiled kernel, and takes
    the action of the best simulated return. The system is deterministic given the copied state,
    so with the full horizon its return is at least that of every one of the rules on every
    episode (the rollout's sequential-improvement property). It is a *clairvoyant* reference,
    neither realisable (it knows the future arrivals, durations and glances, which a manager
    cannot) nor optimal nor a bound: a rollout improves on its base rules, nothing more.

    ## Version History

    - v0: first version. Its committed results were computed with the IDMTS law before its
      demand floor was corrected and before perception errors started stationary; the
      benchmark is re-run with its next version.

    Parameters
    ----------
    config : Mapping or None
        Configuration keys overriding the defaults.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render`` returns a picture of the lane (``render``).
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/workload-v0", config={})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}
    config_spec: EnvSpec = SPEC
    version: int = 0
    """The env's version: the semantics of its kernel (``CI_VERSION``)."""
    obs_names: tuple[str, ...] = OBS_NAMES
    """Components of the observation, in order."""

    def __init__(self, config: Mapping[str, Any] | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.setup = _Setup(config, kwargs, type(self).__name__, self.config_spec, self.version)
        self.config = self.setup.config
        self.observation_space = spaces.Box(-10.0, 10.0, (len(self.obs_names),), np.float32)
        self.action_space = spaces.Discrete(2)
        self._b = _Batch(self.setup, 1)
        self._act = np.zeros(1, np.int64)
        self._seeded = False

    default_config = staticmethod(default_config)

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines and the foresight oracle.

        Returns
        -------
        dict
            Baseline name -> ``Baseline``: "never deliver", "always deliver", "TS threshold"
            (``ts_threshold``), "calm traffic" (``calm_decel``, ``calm_ttc``) and "oracle"
            (``ForesightOracle``; it reads the environment's state, not the observation).
        """
        return {"never deliver": Baseline(lambda env: ConstantPolicy(0)),
                "always deliver": Baseline(lambda env: ConstantPolicy(1)),
                "TS threshold": Baseline(lambda env: HeuristicPolicy(P_TS, env)),
                "calm traffic": Baseline(lambda env: HeuristicPolicy(P_CALM, env)),
                "oracle": Baseline(lambda env: ForesightOracle(env))}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: draw a pair of the split, a start time and the drivers.

        Parameters
        ----------
        seed : int or None
            Seed of the episode's generator; None continues the current stream (a fresh
            environment draws one from ``np_random``).
        options : dict or None
            ``{"pair": k}``: run on the split's k-th pair (``setup.split[k]``) from the start
            of its record, for an evaluation over every pair; else a random pair and start.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (16,), ``OBS_NAMES``.
        info : dict
            As after ``step`` (zero step counts).
        """
        super().reset(seed=seed)
        if seed is not None:
            self._b.R[:STREAMS] = seed_states(seed)
        elif not self._seeded:
            self._b.R[:STREAMS] = seed_states(int(self.np_random.integers(0, 2**63 - 1)))
        self._seeded = True
        at = -1
        if options and "pair" in options:
            n = len(self.setup.split)
            k = options["pair"]
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < n:
                raise ValueError(f"options['pair'] must be an index of the split's pairs in "
                                 f"[0, {n}), got {k!r}")
            at = int(k)
        unknown = sorted(set(options or {}) - {"pair"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; expected 'pair'")
        self._b.reset(np.ones(1, np.bool_), np.full(1, at, np.int64))
        return self._b.obs[0].copy(), self._b.info(0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Deliver the oldest pending task (1) or hold (0), then simulate one agent step.

        Parameters
        ----------
        action : int or numpy.ndarray
            0 or 1.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (16,), ``OBS_NAMES``.
        reward : float
            The sum of ``info["reward_terms"]``.
        terminated : bool
            A collision in the platoon (with ``terminate_on_collision``).
        truncated : bool
            The episode's time (``duration``, or the pair's record) is over.
        info : dict
            ``STEP_KEYS``, ``EPISODE_NAMES``, ``reward_terms`` (``TERM_NAMES`` -> float),
            ``crashed`` (the managed driver collided), ``pending``, ``active_tasks`` (counts),
            ``speed`` (managed driver, m/s), ``pair_id``, ``start_time`` (s into the record)
            and ``time`` (s since reset).

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For an action other than 0 or 1.
        """
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        self._act[0] = _check_action(action)
        b = self._b
        b.step(self._act, False)
        return (b.obs[0].copy(), float(b.rew[0]), bool(b.term[0]), bool(b.trunc[0]),
                b.info(0))

    def render(self) -> np.ndarray | None:
        """A picture of the lane now (600 x 150 pixels).

        The lane runs left to right over 120 m ending 15 m ahead of the leader: the leader
        (black), the managed driver (coloured from green, task saturation 0, to red, 1.5 or
        more; a yellow bar above it while it glances away) and its followers (grey). Under
        the lane: the managed driver's task saturation as a bar on a 0-1.5 scale (the tick
        marks 1), then one square per queue slot (``max_pending``: filled while a task waits)
        and one per active task (blue).

        Returns
        -------
        numpy.ndarray or None
            RGB, shape (150, 600, 3), uint8; None unless ``render_mode`` is ``"rgb_array"``.
        """
        if self.render_mode != "rgb_array":
            return None
        W, H, span = 600, 150, 120.0
        img = np.full((H, W, 3), 255, np.uint8)
        img[40:80] = (175, 175, 175)                                   # the lane
        img[59:61, ::20] = (255, 255, 255)
        F, i = self._b.F[0], self._b.I[0]
        nv = int(self.setup.ci[CI_V])
        x, length = F[OX:OX + nv], F[OL:OL + nv]
        right = x[0] + 15.0
        px = lambda m: int(round(W * (1.0 - (right - m) / span)))  # noqa: E731
        ts = float(self._b.obs[0, _O_TS])
        frac = min(max(ts / 1.5, 0.0), 1.0)
        colour = (int(255 * frac), int(200 * (1.0 - frac)), 0)
        for v in range(nv - 1, -1, -1):
            a, b = max(px(x[v] - length[v]), 0), min(px(x[v]), W)
            if b <= 0 or a >= W:
                continue
            img[47:73, a:b] = (20, 20, 20) if v == 0 else colour if v == 1 else (110, 110, 110)
            if v == 1 and i[IOFF]:
                img[30:36, a:b] = (240, 200, 0)
        img[95:105, 10:10 + int(round(frac * 400))] = colour          # task saturation
        img[92:108, 10 + int(round(400 / 1.5)) - 1:10 + int(round(400 / 1.5)) + 1] = (0, 0, 0)
        slots = int(self.setup.ci[CI_Q])
        for q in range(slots):
            a = 10 + 22 * q
            img[118:134, a:a + 16] = (200, 200, 200)
            if q < i[INP]:
                img[120:132, a + 2:a + 14] = (90, 90, 90)
        for q in range(min(int(i[INA]), 10)):
            a = 10 + 22 * (slots + 1 + q)
            img[118:134, a:a + 16] = (40, 90, 220)
        return img

    # -- state access (the oracle, tests) ------------------------------------------------------
    @property
    def batch(self) -> _Batch:
        """The state arrays of this environment (a batch of one)."""
        return self._b

    @property
    def positions(self) -> np.ndarray:
        """Front positions of the leader, the managed driver and the followers (m)."""
        return self._b.F[0, OX:OX + self.setup.ci[CI_V]].copy()

    @property
    def speeds(self) -> np.ndarray:
        """Speeds of the leader, the managed driver and the followers (m/s)."""
        return self._b.F[0, OV:OV + self.setup.ci[CI_V]].copy()

    @property
    def demand(self) -> float:
        """Demand of the managed driver's active tasks (units of nominal task capacity)."""
        i = self._b.I[0]
        return float(sum(self.setup.tk[i[IAK + a], TK_DEMAND] for a in range(i[INA])))

    @staticmethod
    def probe(config: Mapping[str, Any] | None = None, episodes: int = 20, seed: int = 0
              ) -> dict[str, dict[str, float]]:
        """Mean episode figures of the simple baselines (how the defaults were chosen).

        Parameters
        ----------
        config : Mapping or None
            Configuration.
        episodes : int, default 20
            Episodes per baseline (seeds ``seed`` .. ``seed + episodes - 1``).
        seed : int, default 0
            First seed.

        Returns
        -------
        dict
            Baseline name -> mean ``episode_return``, ``episode_tet``, ``episode_tit``,
            ``episode_min_ttc`` (median), ``episode_delivered``.
        """
        from ..episodes import run_episode

        out = {}
        env = NGSIMWorkloadEnv(config)
        for name, base in NGSIMWorkloadEnv.baselines().items():
            if name == "oracle":
                continue
            pol = base.factory(env)
            rows = [run_episode(env, pol, seed + k).info for k in range(episodes)]
            out[name] = {k: float(np.mean([r[k] for r in rows])) for k in (
                "episode_return", "episode_tet", "episode_tit", "episode_delivered")}
            out[name]["episode_min_ttc"] = float(np.median([r["episode_min_ttc"]
                                                            for r in rows]))
        return out


class HeuristicPolicy:
    """A compiled simple rule: task-saturation threshold or calm traffic (module docstring).

    Parameters
    ----------
    pid : int
        ``P_NEVER``, ``P_ALWAYS``, ``P_TS`` or ``P_CALM``.
    env : NGSIMWorkloadEnv or None
        Supplies ``ts_threshold``, ``calm_decel`` and ``calm_ttc``; None: the defaults.
    """

    def __init__(self, pid: int, env: Any = None) -> None:
        self.pid = int(pid)
        cfg = getattr(getattr(env, "unwrapped", env), "config", None) or default_config()
        self.params = np.array([float(cfg["ts_threshold"]), float(cfg["calm_decel"]),
                                float(cfg["calm_ttc"])])

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        """The rule's action: 1 deliver, 0 hold (0 whenever no task is pending).

        Parameters
        ----------
        obs : ArrayLike
            One observation (16,) or a batch (n, 16) (``OBS_NAMES``).
        state, episode_start, deterministic : Any
            SB3 API; ``state`` is returned unchanged.

        Returns
        -------
        action : numpy.ndarray or numpy.int64
            Shape ``obs.shape[:-1]``.
        state : Any
        """
        o = np.asarray(obs, np.float32)
        acts = policy_actions(self.pid, np.ascontiguousarray(o.reshape(-1, o.shape[-1])),
                              self.params)
        return (acts.reshape(o.shape[:-1]) if o.ndim > 1 else np.int64(acts[0])), state


class ForesightOracle:
    """The foresight oracle: parallel rollout over copies of the environment's state.

    At each call it returns ``oracle_action`` for the environment's current state (module
    docstring); the observation passed is ignored, so call it with the observation of the
    state the environment is in, as an evaluation loop does.

    Parameters
    ----------
    env : NGSIMWorkloadEnv
        The environment it acts in (its state is read, never changed).
    horizon : int or None
        Agent steps simulated per branch; None: ``oracle_horizon`` (0: to the episode's end).
    """

    def __init__(self, env: Any, horizon: int | None = None) -> None:
        self.env = env.unwrapped
        self.horizon = int(self.env.config["oracle_horizon"] if horizon is None else horizon)
        self.heuristics = np.array([P_NEVER, P_ALWAYS, P_TS, P_CALM], np.int64)
        self.params = HeuristicPolicy(P_TS, self.env).params
        self._scratch = _Batch(self.env.setup, 1)

    def action(self, e: int = 0, batch: _Batch | None = None) -> int:
        """Oracle action of environment e of a batch (default: the env's own).

        Parameters
        ----------
        e : int
            Environment index in ``batch``.
        batch : _Batch or None
            The state arrays; None: the environment's.

        Returns
        -------
        int
            0 hold or 1 deliver.
        """
        b = self.env.batch if batch is None else batch
        s = self._scratch
        lx, lv, la, _, _, _, npair, _, _, tk, cf, ci = self.env.setup.tables
        return int(oracle_action(e, self.horizon, self.heuristics, self.params, b.F, b.I, b.R,
                                 b.H, b.MEM, s.F, s.I, s.R, s.H,
                                 s.MEM, s.PIN, s.GLA, s.XI, s.obs, s.stats, s.terms, s.rew, lx,
                                 lv, la, npair, tk, cf, ci))

    def predict(self, obs: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        """The oracle's action for the environment's current state (SB3 API).

        Parameters
        ----------
        obs : ArrayLike
            Ignored (the state is read from the environment).
        state, episode_start, deterministic : Any
            SB3 API; ``state`` is returned unchanged.

        Returns
        -------
        action : numpy.int64
        state : Any
        """
        return np.int64(self.action()), state


class NGSIMWorkloadVectorEnv(VectorEnv):
    """``num_envs`` copies of ``idmts/workload-v0`` advanced in one compiled call per step.

    Autoreset follows Gymnasium's ``AutoresetMode``. In next-step mode (the default) the step
    after an environment terminates or truncates ignores its action and resets it, returning
    the reset observation, reward 0 and terminated = truncated = False (``info["_reset"]``
    marks it). In same-step mode (``autoreset_mode="same_step"``, what Stable-Baselines3's
    vectorised environments expect; ``idmts_env.rl.vec_env.SB3VecEnv``) an environment that
    ends is reset within the same step: the step returns its reward and termination flags with
    the reset observation, and its last observation and infos go to ``info["final_obs"]``
    and ``info["final_info"]`` (masked by ``info["_final_obs"]``, ``info["_final_info"]``).
    Environment i reset with seed s + i (``reset(seed=s)``) follows exactly the single
    environment reset with seed s + i, episode after episode, in either mode.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    config : Mapping or None
        Configuration (as ``NGSIMWorkloadEnv``).
    autoreset_mode : AutoresetMode or str, default "next_step"
        ``"next_step"`` or ``"same_step"`` (above).
    **kwargs : Any
        More configuration keys; ``max_episode_steps`` and ``render_mode`` (None) are
        accepted for ``gym.make_vec``.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    _MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
    single_env_class: type[NGSIMWorkloadEnv] = NGSIMWorkloadEnv
    """The single environment this one batches (its spec and version)."""

    def __init__(self, num_envs: int = 1, config: Mapping[str, Any] | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **kwargs: Any) -> None:
        names = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
        try:
            mode = names.get(autoreset_mode) if isinstance(autoreset_mode, str) \
                and autoreset_mode in names else AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode not in self._MODES:
            raise ValueError(f"autoreset_mode must be 'next_step' or 'same_step', got "
                             f"{autoreset_mode!r}")
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        kwargs = dict(kwargs)
        kwargs.pop("max_episode_steps", None)
        if kwargs.pop("render_mode", None) is not None:
            raise ValueError("render_mode must be None")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        single = self.single_env_class
        self.setup = _Setup(config, kwargs, single.__name__, single.config_spec, single.version)
        self.config = self.setup.config
        self.num_envs = int(num_envs)
        self.single_observation_space = spaces.Box(-10.0, 10.0, (len(single.obs_names),),
                                                   np.float32)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._b = _Batch(self.setup, self.num_envs)
        self._actions = np.zeros(self.num_envs, np.int64)
        self._seeded = False
        self._all = np.ones(self.num_envs, np.bool_)

    @property
    def batch(self) -> _Batch:
        """The state arrays of the environments."""
        return self._b

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every environment.

        Parameters
        ----------
        seed : int, sequence or None
            An int s seeds environment i with s + i; a sequence gives one seed (or None)
            per environment; None continues each environment's stream.
        options : dict or None
            Unused.

        Returns
        -------
        observations : numpy.ndarray
            Float32, shape (num_envs, 16).
        infos : dict
            Vector infos (``_infos``).
        """
        if seed is not None:
            self._np_random, _ = gym.utils.seeding.np_random(
                seed if isinstance(seed, (int, np.integer)) else None)
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"expected {self.num_envs} seeds, got {len(seeds)}")
        fresh = np.random.SeedSequence()
        for i, s in enumerate(seeds):
            if s is not None:
                self._b.R[STREAMS * i:STREAMS * (i + 1)] = seed_states(s)
            elif not self._seeded:
                self._b.R[STREAMS * i:STREAMS * (i + 1)] = \
                    fresh.spawn(1)[0].generate_state(STREAMS, np.uint64)
        self._seeded = True
        self._b.reset(self._all)
        self._b.I[:, IDONE] = 0
        return self._b.obs.copy(), self._infos(False)

    def step(self, actions: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        """One agent step of every environment (next-step autoreset).

        Parameters
        ----------
        actions : ArrayLike
            Shape (num_envs,), 0 hold or 1 deliver.

        Returns
        -------
        observations : numpy.ndarray
            Float32, shape (num_envs, 16).
        rewards : numpy.ndarray
            Float64, shape (num_envs,).
        terminations, truncations : numpy.ndarray
            Bool, shape (num_envs,).
        infos : dict
            Arrays of ``STEP_KEYS``, ``EPISODE_NAMES``, ``reward_terms`` (a dict of arrays)
            and ``_reset`` (environments reset this step), each with its ``_key`` mask.

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For actions of the wrong shape or values other than 0 and 1.
        """
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {a.shape}")
        np.copyto(self._actions, a, casting="unsafe")
        if np.any((self._actions != 0) & (self._actions != 1)):
            raise ValueError("actions must be 0 (hold) or 1 (deliver)")
        b = self._b
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            b.step(self._actions, True)
            return (b.obs.copy(), b.rew.copy(), b.term.copy(), b.trunc.copy(),
                    self._infos(True))
        b.step(self._actions, False)
        out = (b.rew.copy(), b.term.copy(), b.trunc.copy())
        done = out[1] | out[2]
        if not done.any():
            return (b.obs.copy(), *out, self._infos(True))
        final_obs = np.empty(self.num_envs, object)
        final_obs[:] = None
        for e in np.flatnonzero(done):
            final_obs[e] = b.obs[e].copy()
        final_info = self._infos(True)
        b.reset(done)
        infos = self._infos(True)
        infos.update({"final_obs": final_obs, "_final_obs": done, "final_info": final_info,
                      "_final_info": done})
        return (b.obs.copy(), *out, infos)

    def _infos(self, stepped: bool) -> dict[str, Any]:
        b = self._b
        mask = self._all
        st = b.stats.copy()
        ep = b.F[:, OEP:OEP + N_EP].copy()
        out: dict[str, Any] = {}
        for c, k in enumerate(STEP_NAMES):
            out[k] = st[:, c]
            out["_" + k] = mask
        for c, k in enumerate(EPISODE_NAMES):
            out[k] = ep[:, c]
            out["_" + k] = mask
        terms = b.terms.copy()
        out["reward_terms"] = {k: terms[:, c] for c, k in enumerate(TERM_NAMES)}
        out["reward_terms"].update({"_" + k: mask for k in TERM_NAMES})
        out["_reward_terms"] = mask
        out["_reset"] = b.reset_mask.copy() if stepped else mask.copy()
        out["pair_id"] = self.setup.data["pair_id"][b.I[:, IPAIR]]
        out["_pair_id"] = mask
        return out


class WorkloadV1Env(NGSIMWorkloadEnv):
    """``idmts/workload-v1``: v0's scene with common random numbers, one objective, one task at
    a time.

    ## Description

    The scene, drivers, tasks and impairment of ``NGSIMWorkloadEnv`` (``idmts/workload-v0``),
    with three changes that make its numbers comparable across policies. Arrivals (times,
    kinds and durations), glances and perception noise come from separate generator streams
    per environment (``STREAMS``), and an arrival's kind and duration are drawn even when the
    queue is full: every policy meets the same arrivals on the same seed. At most
    ``max_active`` tasks are active (default 1). The train and test splits draw their
    drivers from pools of their own, and the full NGSIM pairs are required.

    ## Action Space

    ``Discrete(2)``: deliver the oldest pending task (1; a no-op while ``max_active`` tasks
    are active) or hold (0), every ``action_repeat`` integration steps of 0.1 s.

    ## Observation Space

    ``Box(-10, 10, (16,), float32)`` (``OBS_NAMES_V1``): v0's, with the active task's
    expected time left (its kind's mean duration less its elapsed time, / 60 s) in place of
    the drawn time left, which a manager cannot know.

    ## Rewards

    v0's terms, with a delivery credited when its task ends (``delivery_reward`` per
    completed task): a task still running when the episode ends earns nothing, so delivering
    whatever is queued just before the end does not pay.

    ## Starting State

    As v0.

    ## Episode End

    The horizon (``duration`` s, or a shorter record) is observed (``time_left``) and ends
    the episode as a terminal state (``terminated``), so learners, rules and references
    optimise one finite-horizon objective; a collision terminates it too (with
    ``terminate_on_collision``). ``truncated`` is always False.

    ## Arguments

    ``gym.make("idmts/workload-v1", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/workload-v1 -->
    - `data` (null; null or path): pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the
      bundled sample)
    - `paper_filter` (true; true | false): keep the pairs of the paper's filter (passenger-car
      leader, >= 60 s)
    - `split` (train; train | test | all): pairs split by follower vehicle
    - `split_seed` (0; integer >= 0): seed of the split
    - `test_fraction` (0.3; (0, 1]): share of the follower vehicles in the test set
    - `duration` (60.0 s; > 0): episode length (less where the pair's record is shorter)
    - `action_repeat` (5; integer >= 1): integration steps of 0.1 s per agent step
    - `n_followers` (3; integer in [0, 8]): IDMTS drivers behind the managed driver
    - `vehicle_length` (5.0 m; > 0): length of the simulated vehicles (the leader's is recorded)
    - `population` (ngsim_i80; name, path or mapping): the drivers (managed and followers)
    - `driver` (null; null or mapping): DriverParams fields set on every driver, e.g. {delta:
      0.8}
    - `driver_pool` (4096; integer >= 1): parameter sets drawn once from the population ...
    - `driver_pool_seed` (0; integer >= 0): ... with this seed; each episode draws its drivers
      from them
    - `tasks` (see default_config(); list of mappings): task kinds (name, demand in units of
      task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals);
      default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
    - `task_rate` (0.2 1/s; >= 0): Poisson arrival rate of tasks
    - `max_pending` (3; integer in [1, 16]): tasks waiting at most (an arrival at a full queue
      expires)
    - `max_wait` (30.0 s; > 0): waiting time after which a pending task expires
    - `impairment` (default; null, "default" or mapping): how each task kind impairs perception
      (impairment_from_config): "default" the per-kind defaults, null none
    - `delivery_reward` (1.0; >= 0): reward per delivered task
    - `ttc_threshold` (4.0 s; > 0): TTC* of TET and TIT
    - `tet_penalty` (1.0; >= 0): reward weight of the time exposed to TTC <= TTC* (vehicle-s)
    - `tit_penalty` (1.0; >= 0): reward weight of the time-integrated TTC deficit (s2)
    - `drac_threshold` (3.35 m/s2; > 0): DRAC above which braking counts as a conflict
    - `drac_penalty` (1.0; >= 0): reward weight of the DRAC conflict time (vehicle-s)
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `hard_braking_penalty` (1.0; >= 0): reward weight per hard-braking event
    - `collision_penalty` (50.0; >= 0): reward weight per collision
    - `expiry_penalty` (0.0; >= 0): reward weight per expired task
    - `terminate_on_collision` (true; true | false): end the episode at a collision
    - `ts_threshold` (0.8; > 0): task saturation of the threshold rules
    - `calm_decel` (0.5 m/s2; >= 0): deceleration of the leader below which traffic counts as
      calm (calm-traffic rule)
    - `calm_ttc` (8.0 s; >= 0): TTC above which traffic counts as calm (calm-traffic rule)
    - `oracle_horizon` (0; integer >= 0): look-ahead of the clairvoyant oracle in agent steps
      (0: to the end of the longest task)
    - `warmup` (5.0 s; >= 0): driving before the agent acts, without tasks
    - `max_active` (1; integer in [1, 8]): tasks active at once (a delivery beyond is a no-op;
      concurrent tasks' impairments combine as Impairment.combine)
    - `split_by` (time; time | follower): time: the test set is the last test_fraction of each
      recording period and no vehicle (leader or follower) is on both sides; follower: v0's
      split by follower vehicle
    <!-- /keys -->

    ## Version History

    - v1: common random numbers, delivery credited at completion, a terminal horizon, one
      active task by default, the expected time left observed, pools per split, the full data
      required.
    - v0: ``NGSIMWorkloadEnv``.

    Parameters
    ----------
    config : Mapping or None
        Configuration keys overriding the defaults.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render`` returns a picture of the lane.
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/workload-v1")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
    """

    config_spec = SPEC_V1
    version = 1
    obs_names = OBS_NAMES_V1

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines and the clairvoyant rollout reference.

        Returns
        -------
        dict
            Baseline name -> ``Baseline``: v0's rules, and "clairvoyant rollout"
            (``ForesightOracle``: it knows the future arrivals, durations and glances, so it
            is a reference no manager can realise, not a bound).
        """
        out = dict(super().baselines())
        out["clairvoyant rollout"] = out.pop("oracle")
        return out

    @staticmethod
    def default_config() -> dict[str, Any]:
        """The default configuration of ``idmts/workload-v1`` (``SPEC_V1``).

        Returns
        -------
        dict
            A fresh dict of every key and its default.
        """
        return SPEC_V1.defaults()


class WorkloadV1VectorEnv(NGSIMWorkloadVectorEnv):
    """The native vector environment of ``idmts/workload-v1`` (as ``NGSIMWorkloadVectorEnv``).

    Parameters
    ----------
    num_envs : int
        Number of environments.
    config : Mapping or None
        Configuration (as ``WorkloadV1Env``).
    autoreset_mode : AutoresetMode or str, default "next_step"
        ``"next_step"`` or ``"same_step"``.
    **kwargs : Any
        More configuration keys.
    """

    single_env_class = WorkloadV1Env


__all__ = ["DEFAULT_TASKS", "ENV_ID", "EPISODE_NAMES", "OBS_NAMES", "OBS_NAMES_V1", "SPEC",
           "SPEC_V1", "STEP_KEYS", "STREAMS", "TERM_NAMES", "ForesightOracle", "HeuristicPolicy",
           "NGSIMWorkloadEnv", "NGSIMWorkloadVectorEnv", "WorkloadV1Env", "WorkloadV1VectorEnv",
           "combined_impairment", "default_config", "oracle_action", "policy_actions",
           "seed_state", "seed_states", "split_pairs", "split_pairs_by_time",
           "surrogate_measures"]
