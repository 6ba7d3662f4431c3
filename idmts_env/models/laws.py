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


@nb.njit(cache=True, inline="always", error_model="numpy")
def law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # pragma: no cover
    """Acceleration (m/s2) and regime id of one driver; the single implementation of the laws.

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
    if model == 2:
        ts = max((v * T / s + demand) / capacity, _TS_MIN)
        adapt = 1.0 - math.exp(gamma * math.log(ts)) / (1.0 - delta)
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
