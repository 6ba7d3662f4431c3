"""Acceleration laws of IDM, IDM+ and IDMTS: one scalar implementation, compiled once.

Every caller (the NumPy API below, the batch simulators in :mod:`idmts_env.sim`, the highway-env
vehicles) evaluates the same compiled function :func:`law`, so the law exists exactly once.

Conventions (SI): ``s`` bumper-to-bumper gap to the leader (m), ``v`` own speed (m/s), ``dv`` =
v - v_leader, the approach rate (m/s, > 0 when closing in). ``demand`` is the secondary-task
demand and ``capacity`` the driver's task capacity, both in units of nominal task capacity.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from .params import DriverParams

MODELS: dict[str, int] = {"idm": 0, "idm+": 1, "idmts": 2}
"""Model names and the integer ids the compiled kernels use."""

FDR, CFR, BAR = 0, 1, 2
"""Regime ids: free driving, car following, behaviour adaptation (argmin of Eq. 10's terms)."""

REGIME_NAMES: tuple[str, ...] = ("FDR", "CFR", "BAR")

S_MIN = 1e-3
"""Smallest gap (m) the laws evaluate: a gap at or below contact is read as 1 mm, so that a
collision brakes as hard as possible instead of producing inf or NaN."""

_TS_MIN = 1e-300


def model_id(model: str | int) -> int:
    """Integer id of a model name (``"idm"``, ``"idm+"`` or ``"idmts"``)."""
    if isinstance(model, (int, np.integer)) and int(model) in MODELS.values():
        return int(model)
    key = str(model).lower().replace("plus", "+")
    if key not in MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {list(MODELS)}")
    return MODELS[key]

_LN2 = 0.6931471805599453
_SQRT2 = 1.4142135623730951


@nb.njit(cache=True, inline="always", error_model="numpy")
def _pow_pos(x, y):  # pragma: no cover - compiled
    """x**y for x > 0 from arithmetic and bit operations only (relative error ~1e-14).

    numba without Intel SVML calls scalar libm exp and log, which keeps loops over drivers
    from vectorising (half the speed of this form on the batch kernels). log: x = m 2^e with
    m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh((m-1)/(m+1)) by its series; exp: 2^n e^r with a
    degree-13 Taylor polynomial, r in [-ln2/2, ln2/2]."""
    bits = np.float64(x).view(np.int64)
    e = (bits >> 52) - 1023
    m = np.int64((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000).view(np.float64)
    big = m > _SQRT2
    m = m * 0.5 if big else m
    e = e + 1 if big else e
    u = (m - 1.0) / (m + 1.0)
    u2 = u * u
    s = 1.0 / 21.0
    for c in (19.0, 17.0, 15.0, 13.0, 11.0, 9.0, 7.0, 5.0, 3.0, 1.0):
        s = s * u2 + 1.0 / c
    z = y * (2.0 * u * s + e * _LN2)
    z = min(max(z, -708.0), 709.0)
    n = math.floor(z / _LN2 + 0.5)
    r = z - n * _LN2
    q = 1.0 / 6227020800.0
    for c in (479001600.0, 39916800.0, 3628800.0, 362880.0, 40320.0, 5040.0, 720.0, 120.0,
              24.0, 6.0, 2.0, 1.0, 1.0):
        q = q * r + 1.0 / c
    return q * np.int64((np.int64(n) + 1023) << 52).view(np.float64)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _pow_int(x, n):  # pragma: no cover - compiled
    """x**n for an integer 1 <= n <= 15 by selects on n's bits (vectorises, exact products)."""
    k = np.int64(n)
    x2 = x * x
    x4 = x2 * x2
    r = x if k & 1 else 1.0
    r = r * x2 if k & 2 else r
    r = r * x4 if k & 4 else r
    return r * (x4 * x4) if k & 8 else r


INTEGER_GAMMA_MAX = 15
"""Largest integer gamma served by the exact integer-power path of the kernels."""


def kernel_model_id(model: str | int, gamma: Any) -> int:
    """Id the compiled kernels use: IDMTS whose gamma values are all integers in
    [1, INTEGER_GAMMA_MAX] (categorical gamma) runs the same law with an exact integer power
    (internal id 3, about twice as fast)."""
    mid = model_id(model)
    if mid == MODELS["idmts"]:
        g = np.asarray(gamma, dtype=float)
        if g.size and np.all(g == np.round(g)) and np.all((g >= 1) & (g <= INTEGER_GAMMA_MAX)):
            return 3
    return mid


@nb.njit(cache=True, inline="always", error_model="numpy")
def law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # pragma: no cover
    """Acceleration (m/s2) and regime id of one driver; the single implementation of the laws.

    ``model``: 0 IDM, 1 IDM+, 2 IDMTS, 3 IDMTS with an integer gamma (see
    :func:`kernel_model_id`).

    IDM (Treiber et al. 2000): a [1 - (v/v0)^4 - (s*/s)^2]; IDM+ (Schakel et al. 2012, Eq. 4):
    a min[1 - (v/v0)^4, 1 - (s*/s)^2]; IDMTS (Eq. 10) adds the behaviour-adaptation term
    1 - TS^gamma / (1 - delta), TS = (v T / s + demand) / capacity. s* = s0 + max(0, v T +
    v dv / (2 sqrt(a b))) (Eq. 8 with the max of DESIGN.md §3).
    """
    s = max(s, S_MIN)
    v = max(v, 0.0)
    r = v / v0
    r2 = r * r
    free = 1.0 - r2 * r2
    z = v * T + v * dv / (2.0 * math.sqrt(a * b))
    q = (s0 + max(z, 0.0)) / s
    follow = 1.0 - q * q
    if model == 0:
        return a * (free + follow - 1.0), (CFR if q * q > r2 * r2 else FDR)
    # branch-free selects below, so that compiled loops over drivers vectorise
    reg = CFR if follow < free else FDR
    best = min(free, follow)
    if model >= 2:
        ts = max((v * T / s + demand) / capacity, _TS_MIN)
        power = _pow_int(ts, gamma) if model == 3 else _pow_pos(ts, gamma)
        adapt = 1.0 - power / (1.0 - delta)
        reg = BAR if adapt < best else reg
        best = min(best, adapt)
    return a * best, reg


@nb.vectorize(
    ["float64(int64, float64, float64, float64, float64, float64, float64, float64, float64,"
     " float64, float64, float64, float64)"],
    cache=True,
)
def _acc_ufunc(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # noqa: E501
    return law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity)[0]


@nb.vectorize(
    ["int64(int64, float64, float64, float64, float64, float64, float64, float64, float64,"
     " float64, float64, float64, float64)"],
    cache=True,
)
def _reg_ufunc(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # noqa: E501
    return law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity)[1]


def _capacity(params: DriverParams, capacity: Any) -> Any:
    if capacity is None:
        return params.capacity
    cap = np.asarray(capacity, dtype=float)
    if np.any(~(cap > 0)) or np.any(~np.isfinite(cap)):
        raise ValueError(f"capacity must be finite and > 0, got {capacity!r}")
    return capacity


def _demand(demand: Any) -> Any:
    d = np.asarray(demand, dtype=float)
    if np.any(~(d >= 0)) or np.any(~np.isfinite(d)):
        raise ValueError(f"demand must be finite and >= 0, got {demand!r}")
    return demand


def _args(model, s, v, dv, p: DriverParams, demand, capacity):
    return (model_id(model), s, v, dv, p.a, p.b, p.s0, p.v0, p.T, p.delta, p.gamma,
            _demand(demand), _capacity(p, capacity))


def acceleration(
    model: str,
    s: Any,
    v: Any,
    dv: Any,
    params: DriverParams,
    demand: Any = 0.0,
    capacity: Any = None,
) -> np.ndarray:
    """Acceleration (m/s2) of ``model`` ("idm" | "idm+" | "idmts") at gap ``s`` (m), speed ``v``
    (m/s) and approach rate ``dv = v - v_leader`` (m/s). All inputs and the parameter fields
    broadcast. ``capacity=None`` takes ``params.capacity`` (1 by default); demand = 0 with
    capacity 1 is the paper's Eq. (3). No leader: pass ``s=np.inf`` and ``dv=0``."""
    return _acc_ufunc(*_args(model, s, v, dv, params, demand, capacity))


def regime(
    s: Any,
    v: Any,
    dv: Any,
    params: DriverParams,
    demand: Any = 0.0,
    capacity: Any = None,
    model: str = "idmts",
) -> np.ndarray:
    """Active regime (0 FDR, 1 CFR, 2 BAR): the argmin of the terms of Eq. (10). For IDM+ only
    0/1; for IDM, 1 where the interaction term outweighs the free-road term."""
    return _reg_ufunc(*_args(model, s, v, dv, params, demand, capacity))


def task_saturation(
    s: Any, v: Any, params: DriverParams, demand: Any = 0.0, capacity: Any = None
) -> np.ndarray:
    """Task saturation TS = (v T / s + demand) / capacity (Eqs. 1-3), dimensionless."""
    s = np.maximum(np.asarray(s, dtype=float), S_MIN)
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    return (v * params.T / s + _demand(demand)) / _capacity(params, capacity)


def desired_gap(v: Any, dv: Any, params: DriverParams) -> np.ndarray:
    """Desired gap s* = s0 + max(0, v T + v dv / (2 sqrt(a b))) (m), Eq. (8) with the max."""
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    z = v * params.T + v * np.asarray(dv, dtype=float) / (2.0 * np.sqrt(params.a * params.b))
    return params.s0 + np.maximum(z, 0.0)


def max_admissible_delta(
    s: Any, v: Any, params: DriverParams, demand: Any = 0.0, capacity: Any = None
) -> np.ndarray:
    """Largest delta for which the BAR term stays above -b (corrected Eq. 12):
    delta < 1 - a TS^gamma / (a + b). Negative where no delta in [0, 1) keeps it so."""
    ts = task_saturation(s, v, params, demand, capacity)
    return 1.0 - params.a * ts**params.gamma / (params.a + params.b)
