"""Linear stability of the laws: analytic partial derivatives, rational driving constraints,
local and string stability at equilibrium, and the grids behind the paper's Figs. 2-5.

Sign convention: derivatives are taken with respect to ``dv = v - v_leader`` (approach rate),
so ``f_dv <= 0``. The paper's stability section uses ``Delta v = v_leader - v``: its
``f_{Delta v}`` equals ``-f_dv`` here. In these terms the paper's criteria read
local (Eq. 19): f_v + f_dv < 0; string (Eq. 37): 1/2 + f_dv / f_v - f_s / f_v^2 > 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .equilibrium import equilibrium_gap, equilibrium_speed
from .laws import BAR, CFR, FDR, S_MIN, _capacity, _demand, model_id, regime
from .params import KMH, DriverParams


def partial_derivatives(
    model: str,
    s: Any,
    v: Any,
    dv: Any,
    params: DriverParams,
    demand: Any = 0.0,
    capacity: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Analytic (f_s, f_v, f_dv) of the acceleration at (s, v, dv), units 1/s2, 1/s, 1/s.

    For IDM+ and IDMTS the derivative of the active term (the regime of :func:`regime`);
    f_dv is with respect to dv = v - v_leader (see the module docstring)."""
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
    if m == 0:
        return zero + cf_s, zero + cf_v + fr_v, zero + cf_dv
    # behaviour-adaptation term a (1 - TS^gamma / (1 - delta))
    ts = np.maximum((v * p.T / s + dem) / cap, 1e-300)
    k = p.a * p.gamma * ts ** (p.gamma - 1.0) / (1.0 - p.delta)
    ba_s = k * v * p.T / (cap * s**2)
    ba_v = -k * p.T / (cap * s)
    reg = regime(s, v, dv, p, demand, capacity, model=model)
    f_s = np.select([reg == FDR, reg == CFR, reg == BAR], [zero, zero + cf_s, zero + ba_s])
    f_v = np.select([reg == FDR, reg == CFR, reg == BAR], [zero + fr_v, zero + cf_v, zero + ba_v])
    f_dv = np.where(reg == CFR, zero + cf_dv, zero)
    return f_s, f_v, f_dv


def rational_driving(f_s: Any, f_v: Any, f_dv: Any, tol: float = 0.0) -> np.ndarray:
    """Wilson & Ward (2011) constraints (Eqs. 21-22), relaxed to allow zeros: f_s >= 0,
    f_v <= 0 and, with dv = v - v_leader, f_dv <= 0 (the paper's f_{Delta v} >= 0)."""
    return (np.asarray(f_s) >= -tol) & (np.asarray(f_v) <= tol) & (np.asarray(f_dv) <= tol)


def equilibrium_derivatives(
    model: str, v_e: Any, params: DriverParams, demand: Any = 0.0, capacity: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(s_e, f_s, f_v, f_dv) at the steady state of speed ``v_e`` (m/s)."""
    s_e = equilibrium_gap(v_e, params, model, demand, capacity)
    f = partial_derivatives(model, s_e, v_e, 0.0, params, demand, capacity)
    return (s_e, *f)


def local_stability_margin(
    model: str, v_e: Any, params: DriverParams, demand: Any = 0.0, capacity: Any = None
) -> np.ndarray:
    """-(f_v + f_dv) at the steady state of speed ``v_e``: > 0 means locally stable (Eq. 19)."""
    _, _, f_v, f_dv = equilibrium_derivatives(model, v_e, params, demand, capacity)
    return -(f_v + f_dv)


def string_stability_margin(
    model: str, v_e: Any, params: DriverParams, demand: Any = 0.0, capacity: Any = None
) -> np.ndarray:
    """f_v^2 / 2 + f_v f_dv - f_s at the steady state of speed ``v_e`` (1/s2).

    This is Eq. (37) multiplied by f_v^2 (same sign, finite where f_v = 0): > 0 means a small
    perturbation shrinks along a platoon (string stable), < 0 that it grows. In BAR at
    equilibrium this is > 0 iff a gamma T / (v kappa) > 2 (corrected Eq. 39)."""
    _, f_s, f_v, f_dv = equilibrium_derivatives(model, v_e, params, demand, capacity)
    return 0.5 * f_v**2 + f_v * f_dv - f_s


def equilibrium_regime(
    model: str, v_e: Any, params: DriverParams, demand: Any = 0.0, capacity: Any = None
) -> np.ndarray:
    """Regime governing the steady state of speed ``v_e``: the term that vanishes there
    (the larger of the CFR and BAR equilibrium gaps decides; FDR where v_e >= v0)."""
    v_e = np.asarray(v_e, dtype=float)
    m = model_id(model)
    s_cf = params.s0 + v_e * params.T
    s_e = equilibrium_gap(v_e, params, model, demand, capacity)
    reg = np.where(s_e > s_cf * (1 + 1e-12), BAR, CFR) if m == 2 else np.full(s_e.shape, CFR)
    return np.where(v_e >= params.v0, FDR, reg)


# -- grids behind the paper's figures -----------------------------------------------------------
def phase_diagram(
    params: DriverParams,
    speeds: Any = None,
    gaps: Any = None,
    demand: Any = 0.0,
    capacity: Any = None,
    model: str = "idmts",
) -> dict[str, np.ndarray]:
    """Regime and task saturation over a speed x gap grid at dv = 0 (paper Fig. 3).

    Defaults: 50 speeds 1-25 m/s x 50 gaps 10-100 m (the paper's 2,500 combinations). Returns
    ``speed`` (n_v,), ``gap`` (n_s,), ``regime`` and ``ts`` of shape (n_v, n_s), and ``share``
    (fraction of the grid in FDR, CFR, BAR)."""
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
    deltas: Any = None,
    rho: Any = None,
    demand: Any = 0.0,
    vehicle_length: float = 0.0,
) -> dict[str, np.ndarray]:
    """Equilibrium flow (veh/h) and speed (km/h) over density x delta (paper Fig. 2), in the
    corrected form and as printed (Eqs. 15-16 with (1 - delta) in place of
    (1 - delta)^(1/gamma)). Density in veh/km; the paper's rho = 1/s when vehicle_length = 0."""
    from .equilibrium import equilibrium_flow, equilibrium_speed_as_printed

    deltas = np.linspace(0.0, 0.9, 46) if deltas is None else np.asarray(deltas, float)
    rho = np.linspace(1.0, 500.0, 500) if rho is None else np.asarray(rho, float)  # veh/km
    p = params.replace(delta=deltas[:, None])
    r = rho[None, :] / 1000.0
    q = equilibrium_flow(r, p, "idmts", demand, None, vehicle_length) * 3600.0
    with np.errstate(divide="ignore"):
        s = 1.0 / r - vehicle_length
    v = equilibrium_speed(s, p, "idmts", demand) / KMH
    v_pr = equilibrium_speed_as_printed(s, p) / KMH
    return {"rho": rho, "delta": deltas, "flow": q, "speed": v,
            "flow_printed": r * v_pr * KMH * 3600.0, "speed_printed": v_pr}


def stability_grid(
    params: DriverParams,
    x: tuple[str, Any],
    y: tuple[str, Any],
    v_e: Any,
    model: str = "idmts",
    demand: Any = 0.0,
) -> dict[str, np.ndarray]:
    """String-stability margin over a grid of two parameters at equilibrium speed ``v_e``.

    ``x = ("T", values)``, ``y = ("a", values)`` (paper Fig. 4) or ``("gamma", ...)``,
    ``("delta", ...)`` (Fig. 5). Returns the axes, ``margin`` of shape (n_y, n_x) (> 0 stable),
    the ``regime`` at equilibrium and ``stable``."""
    (xn, xv), (yn, yv) = x, y
    xv = np.asarray(xv, float)
    yv = np.asarray(yv, float)
    p = params.replace(**{xn: xv[None, :], yn: yv[:, None]})
    margin = string_stability_margin(model, v_e, p, demand)
    reg = equilibrium_regime(model, v_e, p, demand)
    return {xn: xv, yn: yv, "margin": margin, "regime": reg, "stable": margin > 0}
