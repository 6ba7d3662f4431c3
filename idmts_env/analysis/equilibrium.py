"""Data of the paper's Figs. 2 and 3: equilibrium surfaces and regime phase diagrams.

The equilibrium surfaces use the corrected Eqs. 13-16, next to the printed ones.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..models import KMH, PAPER_EXAMPLE, DriverParams, fundamental_diagram_grid, phase_diagram

FIG2_GAMMA = 3.0
"""gamma of Fig. 2: the paper does not state it; 3 is the mode of its calibrated gammas."""


def base_params(gamma: float = FIG2_GAMMA) -> DriverParams:
    """The paper's Fig. 3 driver (a 1.0, b 1.5, s0 2.0 m, v0 120 km/h, T 1.2 s).

    Parameters
    ----------
    gamma : float
        Smoothness exponent (dimensionless).

    Returns
    -------
    DriverParams
        The driver with that gamma.
    """
    return PAPER_EXAMPLE.replace(gamma=gamma)


def capacity_closed_form(params: DriverParams, demand: float = 0.0) -> np.ndarray:
    """Capacity of IDMTS with rho = 1/s (corrected Eq. 16): min[v0 / (v0 T + s0), kappa / T].

    v0 rho and (1 - rho s0)/T cross at rho = 1/(v0 T + s0) (IDM+'s capacity); the BAR branch
    kappa / T with kappa = (1 - delta)^(1/gamma) - demand is flat in rho, so it caps the
    flow where it is lower.

    Parameters
    ----------
    params : DriverParams
        The driver (SI units; fields may be arrays).
    demand : float
        Secondary-task demand (dimensionless, units of task capacity).

    Returns
    -------
    numpy.ndarray
        Capacity (veh/h).
    """
    p = params
    kappa = np.maximum((1.0 - np.asarray(p.delta)) ** (1.0 / np.asarray(p.gamma)) - demand, 0.0)
    q_idm = p.v0 / (p.v0 * p.T + p.s0)
    return np.minimum(q_idm, kappa / p.T) * 3600.0


def capacity_printed(params: DriverParams) -> np.ndarray:
    """Capacity of the printed Eq. (16): min[v0 / (v0 T + s0), (1 - delta) / T].

    Parameters
    ----------
    params : DriverParams
        The driver (SI units; fields may be arrays).

    Returns
    -------
    numpy.ndarray
        Capacity (veh/h).
    """
    p = params
    return np.minimum(p.v0 / (p.v0 * p.T + p.s0), (1.0 - np.asarray(p.delta)) / p.T) * 3600.0


def fig2_data(gamma: float = FIG2_GAMMA, deltas: ArrayLike | None = None,
              rho: ArrayLike | None = None, params: DriverParams | None = None
              ) -> dict[str, Any]:
    """Equilibrium flow and speed over density x delta (paper Fig. 2, Eqs. 13-16).

    Parameters
    ----------
    gamma : float
        Smoothness exponent (dimensionless).
    deltas : array_like or None
        Risk sensitivities (dimensionless); None: 46 values in [0, 0.9].
    rho : array_like or None
        Densities (veh/km, rho = 1/s); None: 600 values up to the jam density.
    params : DriverParams or None
        The driver; None: ``base_params``.

    Returns
    -------
    dict of str to Any
        The grid of ``idmts_env.models.fundamental_diagram_grid`` (flow in veh/h, speed
        in km/h, corrected and printed surfaces) plus per-delta capacities (veh/h):
        ``q_max`` (max of the corrected surface), ``q_max_cf`` (closed form),
        ``q_max_printed``; and ``gamma``, ``params``.
    """
    p = base_params(gamma) if params is None else params.replace(gamma=gamma)
    deltas = np.linspace(0.0, 0.9, 46) if deltas is None else np.asarray(deltas, float)
    rho = np.linspace(1.0, 1000.0 / p.s0, 600) if rho is None else np.asarray(rho, float)
    g = fundamental_diagram_grid(p, deltas, rho)
    pd_ = p.replace(delta=deltas)
    g.update(
        gamma=float(gamma), params=p,
        q_max=np.nanmax(g["flow"], axis=1), q_max_printed_grid=np.nanmax(g["flow_printed"], axis=1),
        q_max_cf=capacity_closed_form(pd_), q_max_printed=capacity_printed(pd_),
    )
    return g


def phase_boundaries(params: DriverParams, speeds: np.ndarray) -> dict[str, np.ndarray]:
    """Closed-form regime boundaries at dv = 0 as gap curves s(v).

    A boundary is where two terms of Eq. (10) are equal.

    Parameters
    ----------
    params : DriverParams
        The driver (SI units).
    speeds : numpy.ndarray
        Speeds (m/s).

    Returns
    -------
    dict of str to numpy.ndarray
        ``speed`` (m/s) and gaps (m): ``fdr_cfr`` where (s0 + vT)/s = (v/v0)^2; ``cfr_bar``
        where (vT/s)^gamma/(1-delta) = ((s0 + vT)/s)^2 (bisection, NaN where none);
        ``fdr_bar`` where (vT/s)^gamma/(1-delta) = (v/v0)^4.
    """
    p = params
    v = np.asarray(speeds, float)
    fdr_cfr = (p.s0 + v * p.T) / (v / p.v0) ** 2
    fdr_bar = v * p.T * ((1.0 - p.delta) * (v / p.v0) ** 4) ** (-1.0 / p.gamma)

    def h(s: np.ndarray) -> np.ndarray:  # > 0 where BAR term is below the CFR term
        return (v * p.T / s) ** p.gamma / (1.0 - p.delta) - ((p.s0 + v * p.T) / s) ** 2

    # h changes sign at most once on (s0 + vT, inf) for gamma > 2 and (0, ...) otherwise;
    # bisection on a log scale over a wide bracket, NaN where no sign change
    lo = np.full_like(v, 1e-3)
    hi = np.full_like(v, 1e6)
    ok = np.sign(h(lo)) != np.sign(h(hi))
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        same = np.sign(h(mid)) == np.sign(h(lo))
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    cfr_bar = np.where(ok, np.sqrt(lo * hi), np.nan)
    return {"speed": v, "fdr_cfr": fdr_cfr, "cfr_bar": cfr_bar, "fdr_bar": fdr_bar}


def fig3_data(deltas: tuple[float, ...] = (0.8, 0.2), gammas: tuple[float, ...] = (3.0, 1.0),
              n: int = 50, params: DriverParams | None = None) -> dict[str, Any]:
    """Regime phase diagrams (paper Fig. 3): speeds 1-25 m/s x gaps 10-100 m at dv = 0.

    Parameters
    ----------
    deltas : tuple of float
        Risk sensitivities (dimensionless).
    gammas : tuple of float
        Smoothness exponents (dimensionless).
    n : int
        Grid points per axis.
    params : DriverParams or None
        The driver; None: ``base_params``.

    Returns
    -------
    dict of str to Any
        ``panels``: per gamma and delta the grid of ``idmts_env.models.phase_diagram``
        (``regime`` (n, n), ``ts``, ``share`` of FDR/CFR/BAR) with ``delta``, ``gamma``,
        ``params`` and ``boundaries`` (``phase_boundaries``); ``v0_kmh`` (km/h).
    """
    base = base_params() if params is None else params
    speeds = np.linspace(1.0, 25.0, n)
    gaps = np.linspace(10.0, 100.0, n)
    panels = []
    for g in gammas:
        for d in deltas:
            p = base.replace(delta=d, gamma=g)
            ph = phase_diagram(p, speeds, gaps)
            ph.update(delta=d, gamma=g, params=p,
                      boundaries=phase_boundaries(p, np.linspace(1.0, 25.0, 200)))
            panels.append(ph)
    return {"panels": panels, "v0_kmh": base.v0 / KMH}
