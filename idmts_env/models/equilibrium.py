"""Steady states of IDM, IDM+ and IDMTS: equilibrium speed, gap and flow (corrected Eqs. 13-16).

Homogeneous traffic, every vehicle at the same speed and gap, ``dv = 0``. The paper prints the
BAR branch with ``(1 - delta)``; the exact steady state of ``1 - TS^gamma / (1 - delta) = 0`` has
``(1 - delta)^(1/gamma)`` (the two agree for gamma = 1 only). ``equilibrium_speed_as_printed``
keeps the printed form to show the difference.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .laws import (
    _FREE_ROAD_TERM,
    FOLLOWING_HEADWAY,
    IDM,
    IDMTS,
    _capacity,
    _demand,
    accepts_model_first,
    model_id,
)
from .params import DriverParams


def adaptation_level(
    params: DriverParams, demand: ArrayLike = 0.0, capacity: ArrayLike | None = None
) -> Any:
    """kappa, the value of v T / s at which the BAR term of a steady state vanishes.

    With K = capacity (1 - delta)^(1/gamma) and H = ``FOLLOWING_HEADWAY``, the steady state of
    1 - TS^gamma / (1 - delta) = 0 with TS = (v T / s + demand min(1, H v / s)) / capacity is
    kappa = max(K - demand, K T / (T + demand H)): the paper's additive form K - demand while
    the headway stays within H, and a headway-weighted one beyond. kappa > 0 for every
    admissible driver, so demand alone never brings traffic to a standstill.

    Parameters
    ----------
    params : DriverParams
        Driver parameters; ``T`` (s), ``delta``, ``gamma`` and ``capacity`` are used.
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity).
    capacity : array_like, optional
        Task capacity; ``None`` takes ``params.capacity``.

    Returns
    -------
    array_like
        kappa (dimensionless); with demand 0 the corrected (1 - delta)^(1/gamma) of Eq. (13)
        times the capacity.
    """
    cap = _capacity(params, capacity)
    d = _demand(demand)
    k = cap * (1.0 - params.delta) ** (1.0 / params.gamma)
    return np.maximum(k - d, k * params.T / (params.T + np.multiply(d, FOLLOWING_HEADWAY)))


def free_road_speed(
    params: DriverParams, demand: ArrayLike = 0.0, capacity: ArrayLike | None = None
) -> Any:
    """Speed an IDMTS driver settles at on an empty road: v0 (1 - psi)^(1/4).

    psi = min(b / a, psi_1 min(1, demand / capacity)) with (1 - psi_1)^(1/4) = 1 -
    ``FREE_ROAD_SLOWDOWN`` (see ``idmts_env.models.law``); v0 without demand, at least
    (1 - ``FREE_ROAD_SLOWDOWN``) v0 with any.

    Parameters
    ----------
    params : DriverParams
        Driver parameters (SI).
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity).
    capacity : array_like, optional
        Task capacity; ``None`` takes ``params.capacity``.

    Returns
    -------
    array_like
        Speed (m/s).
    """
    cap = _capacity(params, capacity)
    psi = np.minimum(params.b / params.a,
                     _FREE_ROAD_TERM * np.minimum(np.divide(_demand(demand), cap), 1.0))
    return params.v0 * (1.0 - psi) ** 0.25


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


@accepts_model_first
def equilibrium_speed(
    s: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Steady-state speed V_e(s).

    IDMTS (corrected Eq. 13): min[v_free, (s - s0)/T, kappa s / T] with kappa from
    ``adaptation_level`` and v_free from ``free_road_speed`` (v0 without demand), and
    0 where negative. IDM+: min[v0, (s - s0)/T]. IDM: the root of 1 - (v/v0)^4 =
    ((s0 + v T)/s)^2. Demand acts on IDMTS only.

    Parameters
    ----------
    s : array_like
        Bumper-to-bumper gap (m).
    params : DriverParams
        Driver parameters (SI); fields broadcast with ``s``.
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity).
    capacity : array_like, optional
        Task capacity; ``None`` takes ``params.capacity``.
    model : {"idm", "idm+", "idmts"}, default "idmts"
        The law.

    Returns
    -------
    numpy.ndarray
        V_e (m/s).
    """
    s = np.asarray(s, dtype=float)
    m = model_id(model)
    if m == IDM:
        return _idm_speed(s, params)
    if m == IDMTS:
        v = np.minimum(free_road_speed(params, demand, capacity), (s - params.s0) / params.T)
        v = np.minimum(v, adaptation_level(params, demand, capacity) * s / params.T)
    else:
        v = np.minimum(params.v0, (s - params.s0) / params.T)
    return np.maximum(v, 0.0)


@accepts_model_first
def equilibrium_gap(
    v: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Steady-state gap s_e(v): the inverse of ``equilibrium_speed`` below the free speed.

    Parameters
    ----------
    v : array_like
        Speed (m/s).
    params, demand, capacity, model
        As in ``equilibrium_speed``.

    Returns
    -------
    numpy.ndarray
        s_e (m); inf at and above the free-road speed (v0, or ``free_road_speed`` for
        IDMTS).
    """
    v = np.asarray(v, dtype=float)
    m = model_id(model)
    with np.errstate(divide="ignore", invalid="ignore"):
        if m == IDM:
            s = (params.s0 + v * params.T) / np.sqrt(1.0 - (v / params.v0) ** 4)
            return np.where(v < params.v0, s, np.inf)
        s = params.s0 + v * params.T
        v_free = params.v0
        if m == IDMTS:
            s = np.maximum(s, v * params.T / adaptation_level(params, demand, capacity))
            v_free = free_road_speed(params, demand, capacity)
    return np.where(v < v_free, s, np.inf)


@accepts_model_first
def equilibrium_flow(
    rho: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    vehicle_length: float = 0.0,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Steady-state flow Q_e(rho) = rho V_e(1/rho - length).

    With ``vehicle_length = 0`` density is the paper's rho = 1/s (Eqs. 15-16), where IDMTS gives
    min[v0 rho, (1 - rho s0)/T, kappa / T] (corrected: (1 - delta)^(1/gamma), not (1 - delta)).

    Parameters
    ----------
    rho : array_like
        Density (veh/m).
    params, demand, capacity, model
        As in ``equilibrium_speed``.
    vehicle_length : float, default 0
        Vehicle length (m): density then counts vehicles per metre of road.

    Returns
    -------
    numpy.ndarray
        Q_e (veh/s).
    """
    rho = np.asarray(rho, dtype=float)
    with np.errstate(divide="ignore"):
        s = 1.0 / rho - vehicle_length
    return rho * equilibrium_speed(s, params, demand, capacity, model=model)


def equilibrium_speed_as_printed(s: ArrayLike, params: DriverParams) -> np.ndarray:
    """Eq. (13) exactly as printed, min[v0, (s - s0)/T, (1 - delta) s / T]; right for gamma = 1.

    Kept to show the erratum next to ``equilibrium_speed``.

    Parameters
    ----------
    s : array_like
        Bumper-to-bumper gap (m).
    params : DriverParams
        Driver parameters (SI).

    Returns
    -------
    numpy.ndarray
        Speed (m/s).
    """
    s = np.asarray(s, dtype=float)
    v = np.minimum(np.minimum(params.v0, (s - params.s0) / params.T),
                   (1.0 - params.delta) * s / params.T)
    return np.where(s > params.s0, np.maximum(v, 0.0), 0.0)


@accepts_model_first
def capacity_flow(
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    vehicle_length: float = 0.0,
    rho_max: float | None = None,
    n: int = 4001,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Maximum of the equilibrium flow over density, found on a fine density grid.

    Parameters
    ----------
    params, demand, capacity, model
        As in ``equilibrium_speed``.
    vehicle_length : float, default 0
        Vehicle length (m), as in ``equilibrium_flow``.
    rho_max : float, optional
        Largest density searched (veh/m); default 1 / (s0 + vehicle_length).
    n : int, default 4001
        Grid points.

    Returns
    -------
    numpy.ndarray
        Capacity flow (veh/s), one value per parameter set.
    """
    upper = rho_max if rho_max is not None else 1.0 / (np.min(params.s0) + vehicle_length + 1e-9)
    rho = np.linspace(1e-6, upper, n).reshape((n,) + (1,) * len(params.shape))
    flow = equilibrium_flow(rho, params, demand, capacity, vehicle_length, model=model)
    return np.max(flow, axis=0)
