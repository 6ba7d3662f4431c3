"""Linear stability of the laws: analytic partial derivatives, rational driving constraints,
local and string stability at equilibrium, and the grids behind the paper's Figs. 2-5.

Sign convention: derivatives are taken with respect to ``dv = v - v_leader`` (approach rate),
so ``f_dv <= 0``. The paper's stability section uses ``Delta v = v_leader - v``: its
``f_{Delta v}`` equals ``-f_dv`` here. In these terms the paper's criteria read
local (Eq. 19): f_v + f_dv < 0; string (Eq. 37): 1/2 + f_dv / f_v - f_s / f_v^2 > 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .equilibrium import equilibrium_gap, equilibrium_speed, free_road_speed
from .laws import (
    _FREE_ROAD_TERM,
    BAR,
    CFR,
    FDR,
    FOLLOWING_HEADWAY,
    IDM,
    IDMTS,
    S_MIN,
    _capacity,
    _demand,
    accepts_model_first,
    model_id,
    regime,
    task_saturation,
)
from .params import KMH, DriverParams


@accepts_model_first
def partial_derivatives(
    s: ArrayLike,
    v: ArrayLike,
    dv: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Analytic partial derivatives of the acceleration.

    For IDM+ and IDMTS the derivative of the active term (the regime of ``regime``); f_dv
    is with respect to dv = v - v_leader (see the module docstring).

    Parameters
    ----------
    s, v, dv, params, demand, capacity, model
        As in ``idmts_env.models.acceleration``: gap (m), speed (m/s), approach rate
        (m/s), parameters, demand and capacity (units of nominal task capacity), law.

    Returns
    -------
    tuple of numpy.ndarray
        (f_s (1/s2), f_v (1/s), f_dv (1/s)).
    """
    m = model_id(model)
    p = params
    s = np.maximum(np.asarray(s, dtype=float), S_MIN)
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    dv = np.asarray(dv, dtype=float)
    cap = _capacity(p, capacity)
    dem = _demand(demand)
    sq = np.sqrt(p.a * p.b)
    z = v * p.T + v * dv / (2.0 * sq)
    on = z > 0
    s_star = p.s0 + np.where(on, z, 0.0)
    # car-following term a (1 - (s*/s)^2)
    cf_s = 2.0 * p.a * s_star**2 / s**3
    cf_v = -2.0 * p.a * s_star / s**2 * np.where(on, p.T + dv / (2.0 * sq), 0.0)
    cf_dv = -2.0 * p.a * s_star / s**2 * np.where(on, v / (2.0 * sq), 0.0)
    # free term a (1 - (v/v0)^4)
    fr_v = -4.0 * p.a * v**3 / p.v0**4
    zero = np.zeros(np.broadcast_shapes(s.shape, v.shape, dv.shape, p.shape))
    if m == IDM:
        return zero + cf_s, zero + cf_v + fr_v, zero + cf_dv
    # behaviour-adaptation term a (1 - TS^gamma / (1 - delta)); TS = v T_w / (cap s) with
    # T_w = T + demand H where the demand is headway-weighted (H v / s < 1), else T + demand s / v
    weighted = FOLLOWING_HEADWAY * v / s < 1.0
    t_w = p.T + np.where(weighted, dem * FOLLOWING_HEADWAY, 0.0)
    ts = np.maximum(task_saturation(s, v, p, demand, capacity), 1e-300)
    k = p.a * p.gamma * ts ** (p.gamma - 1.0) / (1.0 - p.delta)
    ba_s = k * v * t_w / (cap * s**2)
    ba_v = -k * t_w / (cap * s)
    # with demand (see idmts_env.models.law) the BAR term is max(TS term, min(TS term at
    # demand 0, -b/a)) and competes with the lowered free-road term max(free - psi,
    # min(free, -b/a)): pick the active piece
    distracted = np.asarray(dem) > 0
    floor = -p.b / p.a
    ts_term = 1.0 - ts**p.gamma / (1.0 - p.delta)
    ts0 = np.maximum(v * p.T / (cap * s), 1e-300)
    ts0_term = 1.0 - ts0**p.gamma / (1.0 - p.delta)
    k0 = p.a * p.gamma * ts0 ** (p.gamma - 1.0) / (1.0 - p.delta)
    lower = np.minimum(ts0_term, floor)
    free = 1.0 - (v / p.v0) ** 4
    psi = np.minimum(p.b / p.a, _FREE_ROAD_TERM * np.minimum(dem / cap, 1.0))
    slow_free = free - psi >= np.minimum(free, floor)  # slope of the free term, else flat
    slow = np.maximum(free - psi, np.minimum(free, floor))
    slow_v = np.where(slow_free | (free < floor), fr_v, 0.0)
    use_slow = distracted & (slow < np.maximum(ts_term, lower))
    floored = distracted & ~use_slow & (ts_term < lower)
    undistracted = floored & (ts0_term < floor)    # the floor is the demand-0 term itself
    ba_s = np.where(use_slow | floored, 0.0, ba_s)
    ba_v = np.where(use_slow, slow_v, np.where(floored, 0.0, ba_v))
    ba_s = np.where(undistracted, k0 * v * p.T / (cap * s**2), ba_s)
    ba_v = np.where(undistracted, -k0 * p.T / (cap * s), ba_v)
    reg = regime(s, v, dv, p, demand, capacity, model=model)
    f_s = np.select([reg == FDR, reg == CFR, reg == BAR], [zero, zero + cf_s, zero + ba_s])
    f_v = np.select([reg == FDR, reg == CFR, reg == BAR], [zero + fr_v, zero + cf_v, zero + ba_v])
    f_dv = np.where(reg == CFR, zero + cf_dv, zero)
    return f_s, f_v, f_dv


def rational_driving(
    f_s: ArrayLike, f_v: ArrayLike, f_dv: ArrayLike, tol: float = 0.0
) -> np.ndarray:
    """Wilson & Ward (2011) rational-driving constraints (Eqs. 21-22), zeros allowed.

    f_s >= 0, f_v <= 0 and, with dv = v - v_leader, f_dv <= 0 (the paper's f_{Delta v} >= 0).

    Parameters
    ----------
    f_s, f_v, f_dv : array_like
        Partial derivatives (1/s2, 1/s, 1/s), e.g. from ``partial_derivatives``.
    tol : float, default 0
        Slack allowed on each inequality (same units).

    Returns
    -------
    numpy.ndarray of bool
        True where all three hold.
    """
    return (np.asarray(f_s) >= -tol) & (np.asarray(f_v) <= tol) & (np.asarray(f_dv) <= tol)


@accepts_model_first
def equilibrium_derivatives(
    v_e: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Equilibrium gap and partial derivatives at the steady state of speed ``v_e``.

    Parameters
    ----------
    v_e : array_like
        Equilibrium speed (m/s).
    params, demand, capacity, model
        As in ``idmts_env.models.equilibrium_speed``: parameters (SI), demand and capacity
        (units of nominal task capacity), law.

    Returns
    -------
    tuple of numpy.ndarray
        (s_e (m), f_s (1/s2), f_v (1/s), f_dv (1/s)).
    """
    s_e = equilibrium_gap(v_e, params, demand, capacity, model=model)
    f = partial_derivatives(s_e, v_e, 0.0, params, demand, capacity, model=model)
    return (s_e, *f)


@accepts_model_first
def local_stability_margin(
    v_e: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Local-stability margin -(f_v + f_dv) at the steady state of speed ``v_e`` (Eq. 19).

    Parameters
    ----------
    v_e : array_like
        Equilibrium speed (m/s).
    params, demand, capacity, model
        As in ``idmts_env.models.equilibrium_speed``: parameters (SI), demand and capacity
        (units of nominal task capacity), law.

    Returns
    -------
    numpy.ndarray
        Margin (1/s); > 0 means locally stable.
    """
    _, _, f_v, f_dv = equilibrium_derivatives(v_e, params, demand, capacity, model=model)
    return -(f_v + f_dv)


@accepts_model_first
def string_stability_margin(
    v_e: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """String-stability margin f_v^2 / 2 + f_v f_dv - f_s at the steady state of speed ``v_e``.

    This is Eq. (37) multiplied by f_v^2 (same sign, finite where f_v = 0). In BAR at
    equilibrium TS = (1 - delta)^(1/gamma), so it is > 0 iff
    a gamma T' / (v c (1 - delta)^(1/gamma)) > 2 (corrected Eq. 39), with c the capacity and
    T' = T while the headway is within ``FOLLOWING_HEADWAY`` (independent of demand),
    T + demand H beyond it.

    Parameters
    ----------
    v_e : array_like
        Equilibrium speed (m/s).
    params, demand, capacity, model
        As in ``idmts_env.models.equilibrium_speed``: parameters (SI), demand and capacity
        (units of nominal task capacity), law.

    Returns
    -------
    numpy.ndarray
        Margin (1/s2); > 0 means a small perturbation shrinks along a platoon (string stable),
        < 0 that it grows.
    """
    _, f_s, f_v, f_dv = equilibrium_derivatives(v_e, params, demand, capacity, model=model)
    return 0.5 * f_v**2 + f_v * f_dv - f_s


@accepts_model_first
def equilibrium_regime(
    v_e: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Regime governing the steady state of speed ``v_e``: the term that vanishes there.

    The larger of the CFR and BAR equilibrium gaps decides; FDR where v_e >= v0.

    Parameters
    ----------
    v_e : array_like
        Equilibrium speed (m/s).
    params, demand, capacity, model
        As in ``idmts_env.models.equilibrium_speed``: parameters (SI), demand and capacity
        (units of nominal task capacity), law.

    Returns
    -------
    numpy.ndarray of int
        0 FDR, 1 CFR, 2 BAR.
    """
    v_e = np.asarray(v_e, dtype=float)
    m = model_id(model)
    s_cf = params.s0 + v_e * params.T
    s_e = equilibrium_gap(v_e, params, demand, capacity, model=model)
    if m != IDMTS:
        return np.where(v_e >= params.v0, FDR, np.full(s_e.shape, CFR))
    reg = np.where(s_e > s_cf * (1 + 1e-12), BAR, CFR)
    # at the free-road speed: FDR without demand, BAR (the lowered free-road term) with it
    v_free = free_road_speed(params, demand, capacity)
    return np.where(v_e >= v_free, np.where(v_free < params.v0, BAR, FDR), reg)


# -- grids behind the paper's figures -----------------------------------------------------------
@accepts_model_first
def phase_diagram(
    params: DriverParams,
    speeds: ArrayLike | None = None,
    gaps: ArrayLike | None = None,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> dict[str, np.ndarray]:
    """Regime and task saturation over a speed x gap grid at dv = 0 (paper Fig. 3).

    Parameters
    ----------
    params : DriverParams
        One driver (SI).
    speeds : array_like, optional
        Speeds (m/s); default 50 values 1-25 m/s.
    gaps : array_like, optional
        Gaps (m); default 50 values 10-100 m (the paper's 2,500 combinations).
    demand, capacity, model
        As in ``idmts_env.models.regime``.

    Returns
    -------
    dict of numpy.ndarray
        ``speed`` (n_v,), ``gap`` (n_s,), ``regime`` and ``ts`` of shape (n_v, n_s), and
        ``share`` (fraction of the grid in FDR, CFR, BAR).
    """
    from .laws import task_saturation

    speeds = np.linspace(1.0, 25.0, 50) if speeds is None else np.asarray(speeds, float)
    gaps = np.linspace(10.0, 100.0, 50) if gaps is None else np.asarray(gaps, float)
    v, s = np.meshgrid(speeds, gaps, indexing="ij")
    reg = regime(s, v, 0.0, params, demand, capacity, model=model)
    share = np.array([np.mean(reg == r) for r in (FDR, CFR, BAR)])
    ts = task_saturation(s, v, params, demand, capacity)
    return {"speed": speeds, "gap": gaps, "regime": reg, "ts": ts, "share": share}


def fundamental_diagram_grid(
    params: DriverParams,
    deltas: ArrayLike | None = None,
    rho: ArrayLike | None = None,
    demand: ArrayLike = 0.0,
    vehicle_length: float = 0.0,
) -> dict[str, np.ndarray]:
    """IDMTS equilibrium flow and speed over density x delta (paper Fig. 2).

    Both in the corrected form and as printed (Eqs. 15-16 with (1 - delta) in place of
    (1 - delta)^(1/gamma)).

    Parameters
    ----------
    params : DriverParams
        One driver (SI); its delta is replaced by ``deltas``.
    deltas : array_like, optional
        Risk sensitivities (dimensionless); default 46 values 0-0.9.
    rho : array_like, optional
        Densities (veh/km); default 1-500 veh/km. The paper's rho = 1/s when
        ``vehicle_length = 0``.
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity).
    vehicle_length : float, default 0
        Vehicle length (m).

    Returns
    -------
    dict of numpy.ndarray
        ``rho`` (veh/km), ``delta``, ``flow`` (veh/h) and ``speed`` (km/h) of shape
        (n_delta, n_rho), and ``flow_printed``, ``speed_printed`` from the printed equations.
    """
    from .equilibrium import equilibrium_flow, equilibrium_speed_as_printed

    deltas = np.linspace(0.0, 0.9, 46) if deltas is None else np.asarray(deltas, float)
    rho = np.linspace(1.0, 500.0, 500) if rho is None else np.asarray(rho, float)  # veh/km
    p = params.replace(delta=deltas[:, None])
    r = rho[None, :] / 1000.0
    q = equilibrium_flow(r, p, demand, None, vehicle_length, model="idmts") * 3600.0
    with np.errstate(divide="ignore"):
        s = 1.0 / r - vehicle_length
    v = equilibrium_speed(s, p, demand, model="idmts") / KMH
    v_pr = equilibrium_speed_as_printed(s, p) / KMH
    return {"rho": rho, "delta": deltas, "flow": q, "speed": v,
            "flow_printed": r * v_pr * KMH * 3600.0, "speed_printed": v_pr}


@accepts_model_first
def stability_grid(
    params: DriverParams,
    x: tuple[str, ArrayLike],
    y: tuple[str, ArrayLike],
    v_e: ArrayLike,
    demand: ArrayLike = 0.0,
    *,
    model: str = "idmts",
) -> dict[str, np.ndarray]:
    """String-stability margin over a grid of two parameters at equilibrium speed ``v_e``.

    Parameters
    ----------
    params : DriverParams
        One driver (SI); the two gridded fields are replaced.
    x, y : tuple of (str, array_like)
        Field name and values (SI), e.g. ``("T", ...)`` and ``("a", ...)`` (paper Fig. 4) or
        ``("gamma", ...)`` and ``("delta", ...)`` (Fig. 5).
    v_e : array_like
        Equilibrium speed (m/s).
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity).
    model : {"idm", "idm+", "idmts"}, default "idmts"
        The law.

    Returns
    -------
    dict of numpy.ndarray
        The two axes, ``margin`` (1/s2) of shape (n_y, n_x) (> 0 stable), the ``regime`` at
        equilibrium and ``stable``.
    """
    (xn, xv), (yn, yv) = x, y
    xv = np.asarray(xv, float)
    yv = np.asarray(yv, float)
    p = params.replace(**{xn: xv[None, :], yn: yv[:, None]})
    margin = string_stability_margin(v_e, p, demand, model=model)
    reg = equilibrium_regime(v_e, p, demand, model=model)
    return {xn: xv, yn: yv, "margin": margin, "regime": reg, "stable": margin > 0}
