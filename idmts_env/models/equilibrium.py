"""Steady states of IDM, IDM+ and IDMTS: equilibrium speed, gap, flow (corrected Eqs. 13-16)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .laws import _capacity, _demand, model_id
from .params import DriverParams


def adaptation_level(params: DriverParams, demand: Any = 0.0, capacity: Any = None) -> Any:
    """kappa = capacity (1 - delta)^(1/gamma) - demand: the BAR steady state has v T / s = kappa.

    With demand = 0 and capacity = 1 this is the corrected (1 - delta)^(1/gamma) of Eq. (13).
    kappa <= 0 means the driver cannot satisfy BAR at any positive speed (standstill)."""
    cap = _capacity(params, capacity)
    return cap * (1.0 - params.delta) ** (1.0 / params.gamma) - _demand(demand)


def _idm_speed(s: np.ndarray, p: DriverParams, iters: int = 64) -> np.ndarray:
    """Root in [0, v0] of 1 - (v/v0)^4 - ((s0 + v T)/s)^2 = 0 by vectorised bisection."""
    lo = np.zeros(np.broadcast_shapes(np.shape(s), p.shape))
    hi = np.broadcast_to(np.asarray(p.v0, float), lo.shape).copy()
    ok = s > p.s0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        f = 1.0 - (mid / p.v0) ** 4 - ((p.s0 + mid * p.T) / s) ** 2
        lo = np.where(f > 0, mid, lo)
        hi = np.where(f > 0, hi, mid)
    return np.where(ok, 0.5 * (lo + hi), 0.0)


def equilibrium_speed(
    s: Any,
    params: DriverParams,
    model: str = "idmts",
    demand: Any = 0.0,
    capacity: Any = None,
) -> np.ndarray:
    """Steady-state speed V_e(s) (m/s) at gap ``s`` (m), homogeneous traffic, dv = 0.

    IDMTS (corrected Eq. 13): min[v0, (s - s0)/T, kappa s / T], kappa = capacity
    (1-delta)^(1/gamma) - demand, and 0 where negative. IDM+: the first two terms. IDM: the root
    of 1 - (v/v0)^4 = ((s0 + vT)/s)^2."""
    s = np.asarray(s, dtype=float)
    m = model_id(model)
    if m == 0:
        return _idm_speed(s, params)
    v = np.minimum(params.v0, (s - params.s0) / params.T)
    if m == 2:
        kappa = adaptation_level(params, demand, capacity)
        with np.errstate(invalid="ignore"):
            v = np.minimum(v, np.where(kappa > 0, kappa * s / params.T, 0.0))
    return np.maximum(v, 0.0)


def equilibrium_gap(
    v: Any,
    params: DriverParams,
    model: str = "idmts",
    demand: Any = 0.0,
    capacity: Any = None,
) -> np.ndarray:
    """Steady-state gap s_e(v) (m) at speed ``v`` (m/s): the inverse of :func:`equilibrium_speed`
    for 0 <= v < v0 (inf at and above v0, and where BAR forbids the speed)."""
    v = np.asarray(v, dtype=float)
    m = model_id(model)
    with np.errstate(divide="ignore", invalid="ignore"):
        if m == 0:
            s = (params.s0 + v * params.T) / np.sqrt(1.0 - (v / params.v0) ** 4)
            return np.where(v < params.v0, s, np.inf)
        s = params.s0 + v * params.T
        if m == 2:
            kappa = adaptation_level(params, demand, capacity)
            s_bar = np.where(kappa > 0, v * params.T / np.where(kappa > 0, kappa, 1.0), np.inf)
            s = np.maximum(s, np.where(v > 0, s_bar, 0.0))
    return np.where(v < params.v0, s, np.inf)


def equilibrium_flow(
    rho: Any,
    params: DriverParams,
    model: str = "idmts",
    demand: Any = 0.0,
    capacity: Any = None,
    vehicle_length: float = 0.0,
) -> np.ndarray:
    """Steady-state flow Q_e(rho) = rho V_e(1/rho - length) (veh/s) at density ``rho`` (veh/m).

    ``vehicle_length=0`` is the paper's convention rho = 1/s (Eqs. 15-16), where IDMTS gives
    min[v0 rho, (1 - rho s0)/T, kappa / T] (corrected: kappa = (1-delta)^(1/gamma) q_max T).
    Pass a length (m) for density in vehicles per metre of road."""
    rho = np.asarray(rho, dtype=float)
    with np.errstate(divide="ignore"):
        s = 1.0 / rho - vehicle_length
    return rho * equilibrium_speed(s, params, model, demand, capacity)


def equilibrium_speed_as_printed(s: Any, params: DriverParams) -> np.ndarray:
    """Eq. (13) exactly as printed, min[v0, (s-s0)/T, (1-delta) s/T]: right for gamma = 1 only.
    Kept to show the erratum next to :func:`equilibrium_speed`."""
    s = np.asarray(s, dtype=float)
    v = np.minimum(np.minimum(params.v0, (s - params.s0) / params.T),
                   (1.0 - params.delta) * s / params.T)
    return np.where(s > params.s0, np.maximum(v, 0.0), 0.0)


def capacity_flow(params: DriverParams, model: str = "idmts", demand: Any = 0.0,
                  capacity: Any = None, vehicle_length: float = 0.0,
                  rho_max: float | None = None, n: int = 4001) -> np.ndarray:
    """Maximum of the equilibrium flow over density (veh/s), found on a fine density grid."""
    upper = rho_max if rho_max is not None else 1.0 / (np.min(params.s0) + vehicle_length + 1e-9)
    rho = np.linspace(1e-6, upper, n).reshape((n,) + (1,) * len(params.shape))
    return np.max(equilibrium_flow(rho, params, model, demand, capacity, vehicle_length), axis=0)
