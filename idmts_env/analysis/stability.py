"""String stability in simulation next to the linear criterion (paper §4.2, Figs. 4-5).

A platoon test: a head vehicle drives at the equilibrium speed ``v_e`` and makes a small
Gaussian speed dip (amplitude ``amplitude`` m/s, width ``sigma`` s); ``n_followers`` identical
drivers start at the equilibrium gap. The L2 norm of the speed deviation,
||v_i - v_e||_2, is computed for the head and every follower. For a linear chain the
follower-to-follower transfer function G satisfies ||v_N|| <= ||v_head|| for every input iff
|G(i w)| <= 1 at every frequency, which is the string-stability criterion of Eq. (37)
(``idmts_env.models.string_stability_margin``). When the chain is unstable only
frequencies below w_c = sqrt(-2 margin) grow, so the test uses several dip widths and calls the
platoon unstable when the perturbation energy grows from the head to the last follower for any
of them.

Every step uses ``idmts_env.sim.chain_step`` (the kernel behind
``idmts_env.sim.simulate_platoon``): K independent platoons are advanced in one compiled
loop. Step 0.1 s, ballistic update.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from ..models import (
    KMH,
    DriverParams,
    equilibrium_gap,
    equilibrium_regime,
    model_id,
    stability_grid,
    string_stability_margin,
)
from ..sim import chain_step

SIGMAS: tuple[float, ...] = (5.0, 15.0, 40.0)
"""Widths (s) of the head's Gaussian speed dip tried by ``platoon_growth``."""


@nb.njit(cache=True)
def _platoon_kernel(model, v_e, s_e, n_steps, dt, amp, sigma, t_peak, length,
                    A, B, S0, V0, TT, DL, GM, CAP, head_l2, l2, peak):  # pragma: no cover
    K, N = A.shape
    x = np.empty(N)
    v = np.empty(N)
    lens = np.full(N, length)
    dem = np.zeros(N)
    ov = np.full(N, np.nan)
    acc = np.empty(N)
    gap = np.empty(N)
    reg = np.empty(N, np.int64)
    P = np.empty((8, N))
    for k in range(K):
        for i, row in enumerate((A, B, S0, V0, TT, DL, GM, CAP)):
            P[i] = row[k]
        for i in range(N):
            x[i] = -length - s_e[k] - i * (s_e[k] + length)
            v[i] = v_e[k]
        hx = 0.0
        hv = v_e[k]
        for step in range(n_steps[k] + 1):
            t = step * dt
            u = (t - t_peak[k]) / sigma[k]
            hv = v_e[k] - amp * math.exp(-0.5 * u * u)
            head_l2[k] += (hv - v_e[k]) ** 2 * dt
            for i in range(N):
                d = v[i] - v_e[k]
                l2[k, i] += d * d * dt
                peak[k, i] = max(peak[k, i], abs(d))
            if step == n_steps[k]:
                break
            chain_step(model, x, v, lens, 0.0, hx - length, hv, dem, ov, dt, P, acc, reg, gap)
            u1 = (t + dt - t_peak[k]) / sigma[k]
            hv1 = v_e[k] - amp * math.exp(-0.5 * u1 * u1)
            hx += 0.5 * (hv + hv1) * dt
        head_l2[k] = math.sqrt(head_l2[k])
        for i in range(N):
            l2[k, i] = math.sqrt(l2[k, i])


def head_trajectory(v_e: float, amplitude: float, sigma: float, n_steps: int,
                    dt: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Head vehicle of the platoon test: a Gaussian speed dip centred at 4 sigma.

    Parameters
    ----------
    v_e : float
        Equilibrium speed (m/s).
    amplitude : float
        Depth of the dip (m/s).
    sigma : float
        Width of the dip (s).
    n_steps : int
        Time steps.
    dt : float
        Time step (s).

    Returns
    -------
    x, v : numpy.ndarray
        Front position (m, 0 at t = 0) and speed (m/s), n_steps + 1 samples.
    """
    t = np.arange(n_steps + 1) * dt
    hv = v_e - amplitude * np.exp(-0.5 * ((t - 4.0 * sigma) / sigma) ** 2)
    hx = np.concatenate([[0.0], np.cumsum(0.5 * (hv[1:] + hv[:-1]) * dt)])
    return hx, hv


def platoon_response(model: str, params: DriverParams, v_e: ArrayLike, sigma: ArrayLike = 15.0,
                     amplitude: float = 0.2, n_followers: int = 20, dt: float = 0.1,
                     length: float = 5.0, max_time: float = 3000.0) -> dict[str, np.ndarray]:
    """Simulate platoon tests at once, one per broadcast entry of ``params``, ``v_e``, ``sigma``.

    A run lasts 8 sigma + 2 n_followers s_e / v_e + 30 s, long enough for the dip to pass
    the platoon.

    Parameters
    ----------
    model : str
        Model name.
    params : DriverParams
        The drivers (SI units; fields may be arrays).
    v_e : array_like
        Equilibrium speed (m/s).
    sigma : array_like
        Width of the head's speed dip (s).
    amplitude : float
        Depth of the dip (m/s).
    n_followers : int
        Followers behind the head.
    dt : float
        Time step (s).
    length : float
        Vehicle length (m).
    max_time : float
        Longest run simulated (s); longer tests give NaN.

    Returns
    -------
    dict of str to numpy.ndarray
        ``head_l2``, ``l2`` and ``peak`` (..., n_followers) of the speed deviation (m s^0.5
        and m/s), ``s_e`` the equilibrium gap (m), ``duration`` (s) and ``ratio`` =
        l2[..., -1] / head_l2 (dimensionless; NaN beyond ``max_time``).

    Raises
    ------
    ValueError
        For an equilibrium speed <= 0.
    """
    shape = np.broadcast_shapes(params.shape, np.shape(v_e), np.shape(sigma))
    K = int(np.prod(shape, dtype=int))
    ve = np.ascontiguousarray(np.broadcast_to(np.asarray(v_e, float), shape).reshape(K))
    sg = np.ascontiguousarray(np.broadcast_to(np.asarray(sigma, float), shape).reshape(K))
    p = params.broadcast_to(shape)
    s_e = np.asarray(equilibrium_gap(ve.reshape(shape), p, model=model), float).reshape(K)
    if np.any(ve <= 0):
        raise ValueError("platoon tests need an equilibrium speed v_e > 0")
    with np.errstate(divide="ignore", invalid="ignore"):
        duration = 8.0 * sg + 2.0 * n_followers * s_e / ve + 30.0
    ok = np.isfinite(duration) & (duration <= max_time)
    n_steps = np.where(ok, np.ceil(np.where(ok, duration, 0.0) / dt), 0).astype(np.int64)
    cols = {f: np.ascontiguousarray(np.repeat(a.reshape(K, 1), n_followers, axis=1))
            for f, a in p.arrays(shape).items()}
    head_l2 = np.zeros(K)
    l2 = np.zeros((K, n_followers))
    peak = np.zeros((K, n_followers))
    _platoon_kernel(model_id(model), ve, np.where(ok, s_e, 1.0), n_steps, float(dt),
                    float(amplitude), sg, 4.0 * sg, float(length), cols["a"], cols["b"],
                    cols["s0"], cols["v0"], cols["T"], cols["delta"], cols["gamma"],
                    cols["capacity"], head_l2, l2, peak)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(ok, l2[:, -1] / head_l2, np.nan)
    return {"head_l2": head_l2.reshape(shape), "l2": l2.reshape(shape + (n_followers,)),
            "peak": peak.reshape(shape + (n_followers,)), "s_e": s_e.reshape(shape),
            "duration": np.where(ok, duration, np.nan).reshape(shape),
            "ratio": ratio.reshape(shape)}


def platoon_growth(model: str, params: DriverParams, v_e: ArrayLike,
                   sigmas: tuple[float, ...] = SIGMAS, **kwargs: Any) -> np.ndarray:
    """Largest energy ratio ||v_last - v_e|| / ||v_head - v_e|| over several dip widths.

    Parameters
    ----------
    model : str
        Model name.
    params : DriverParams
        The drivers (SI units; fields may be arrays).
    v_e : array_like
        Equilibrium speed (m/s).
    sigmas : tuple of float
        Dip widths tried (s).
    **kwargs : Any
        Options of ``platoon_response``.

    Returns
    -------
    numpy.ndarray
        The ratio (dimensionless; > 1: string unstable in simulation; NaN: too slow to
        simulate), shape of ``params`` broadcast with ``v_e``.
    """
    shape = np.broadcast_shapes(params.shape, np.shape(v_e))
    sg = np.asarray(sigmas, float).reshape((-1,) + (1,) * len(shape))
    r = platoon_response(model, params.broadcast_to(shape), v_e, sg, **kwargs)["ratio"]
    return np.max(r, axis=0)


# -- Figs. 4 and 5 ------------------------------------------------------------------------------
FIG_V_RATIO = 0.8
"""Equilibrium speed over desired speed at which Figs. 4-5 are evaluated (the paper does not say;
IDM+/IDMTS car following has no equilibrium at v_e = v0 itself)."""


def printed_eq39(params: DriverParams, v_e: ArrayLike) -> np.ndarray:
    """Left side minus right side of the printed Eq. (39), a g v^(2g-3) T^g / (1 - delta) - 2.

    The printed form is dimensionally inconsistent (see the README's Corrections section).

    Parameters
    ----------
    params : DriverParams
        The drivers (SI units).
    v_e : array_like
        Equilibrium speed (m/s).

    Returns
    -------
    numpy.ndarray
        > 0: 'stable' as printed.
    """
    p = params
    return p.a * p.gamma * np.asarray(v_e, float) ** (2 * p.gamma - 3) * p.T ** p.gamma / (
        1.0 - p.delta) - 2.0


def bar_criterion(params: DriverParams, v_e: ArrayLike) -> np.ndarray:
    """Corrected Eq. (39) at the BAR equilibrium: a gamma T / (v kappa) - 2.

    kappa = (1 - delta)^(1/gamma); the margin of Eq. (37) with the BAR derivatives
    f_s = a gamma / s_e, f_v = -a gamma / v_e, f_dv = 0, rescaled.

    Parameters
    ----------
    params : DriverParams
        The drivers (SI units).
    v_e : array_like
        Equilibrium speed (m/s).

    Returns
    -------
    numpy.ndarray
        > 0: string stable (dimensionless).
    """
    p = params
    kappa = (1.0 - p.delta) ** (1.0 / p.gamma)
    return p.a * p.gamma * p.T / (np.asarray(v_e, float) * kappa) - 2.0


def _sim_grid(model: str, p: DriverParams, v_e: float, n_sim: int, xname: str, xs: np.ndarray,
              yname: str, ys: np.ndarray, **kwargs: Any) -> dict[str, np.ndarray]:
    """Platoon growth, Eq. (37) margin and regime on a coarse grid inside the axes."""
    xv = np.linspace(xs[0], xs[-1], n_sim + 2)[1:-1]
    yv = np.linspace(ys[0], ys[-1], n_sim + 2)[1:-1]
    ps = p.replace(**{xname: xv[None, :], yname: yv[:, None]})
    growth = platoon_growth(model, ps, v_e, **kwargs)
    margin = string_stability_margin(model, v_e, ps)
    reg = equilibrium_regime(model, v_e, ps)
    return {xname: xv, yname: yv, "growth": growth, "margin": margin, "regime": reg}


def _agreement(sim: dict[str, np.ndarray], rel: np.ndarray) -> dict[str, Any]:
    """Counts of platoon points where simulation and Eq. (37) agree."""
    g, m = sim["growth"], sim["margin"]
    done = np.isfinite(g)
    unstable_sim = g > 1.0
    agree = done & (unstable_sim == (m < 0))
    far = done & (np.abs(rel) > 0.05)
    return {"n": int(done.sum()), "n_skipped": int((~done).sum()), "agree": int(agree.sum()),
            "n_far": int(far.sum()), "agree_far": int((agree & far).sum()),
            "disagree_points": np.argwhere(done & ~agree)}


def fig4_data(v0_kmh: tuple[float, ...] = (50.0, 120.0), n: int = 50, n_sim: int = 12,
              simulate: bool = True, b: float = 1.5, s0: float = 2.0) -> dict[str, Any]:
    """CFR string stability over T (0.1-4 s) x a (0.1-4 m/s2) (paper Fig. 4).

    Model IDM+ (IDMTS with delta = 0, whose equilibrium is CFR), vehicle length 5 m, at
    v_e = 0.8 v0.

    Parameters
    ----------
    v0_kmh : tuple of float
        Desired speeds of the panels (km/h).
    n : int
        Grid points per axis.
    n_sim : int
        Platoon simulations per axis.
    simulate : bool
        Whether to run the platoon simulations.
    b : float
        Comfortable deceleration (m/s2).
    s0 : float
        Jam distance (m).

    Returns
    -------
    dict of str to Any
        ``panels`` with the analytic ``grid`` (``margin`` of Eq. 37 (n, n), ``eq38`` the
        printed Eq. 38 left side) and, with ``simulate``, the platoon grid ``sim`` (``growth``
        > 1 unstable) and ``agreement`` counts; ``v_ratio``.
    """
    T = np.linspace(0.1, 4.0, n)
    a = np.linspace(0.1, 4.0, n)
    panels = []
    for vk in v0_kmh:
        p = DriverParams(a=1.0, b=b, s0=s0, v0=vk * KMH, T=1.0, delta=0.0, gamma=1.0)
        v_e = FIG_V_RATIO * vk * KMH
        g = stability_grid(p, ("T", T), ("a", a), v_e, model="idm+")
        pa = p.replace(T=T[None, :], a=a[:, None])
        s_e = equilibrium_gap(v_e, pa, model="idm+")
        g["eq38"] = 1 + v_e / pa.T * np.sqrt(1 / (pa.a * pa.b)) - s_e / (pa.a * pa.T**2)
        panel = {"v0_kmh": vk, "v_e": v_e, "grid": g, "params": p}
        if simulate:
            sim = _sim_grid("idm+", p, v_e, n_sim, "T", T, "a", a)
            _, fv = _fv(sim, "idm+", p, v_e, "T", "a")
            panel["sim"] = sim
            panel["agreement"] = _agreement(sim, sim["margin"] / fv**2)
        panels.append(panel)
    return {"panels": panels, "v_ratio": FIG_V_RATIO}


def _fv(sim: dict[str, np.ndarray], model: str, p: DriverParams, v_e: float, xn: str,
        yn: str) -> tuple[np.ndarray, np.ndarray]:
    """Equilibrium derivatives f_s and f_v on the simulation grid."""
    from ..models import equilibrium_derivatives

    ps = p.replace(**{xn: sim[xn][None, :], yn: sim[yn][:, None]})
    _, f_s, f_v, _ = equilibrium_derivatives(model, v_e, ps)
    return f_s, f_v


def fig5_data(v_kmh: tuple[float, ...] = (50.0, 120.0), n: int = 50, n_sim: int = 12,
              simulate: bool = True, a: float = 1.0, b: float = 1.5, s0: float = 2.0,
              T: float = 1.2, max_time: float = 3000.0) -> dict[str, Any]:
    """BAR string stability over gamma (0.1-4) x delta (0-0.9) (paper Fig. 5), v0 = v_e / 0.8.

    Parameters
    ----------
    v_kmh : tuple of float
        Equilibrium speeds of the panels (km/h).
    n : int
        Grid points per axis.
    n_sim : int
        Platoon simulations per axis.
    simulate : bool
        Whether to run the platoon simulations.
    a : float
        Maximum acceleration (m/s2).
    b : float
        Comfortable deceleration (m/s2).
    s0 : float
        Jam distance (m).
    T : float
        Desired time headway (s).
    max_time : float
        Longest platoon run simulated (s).

    Returns
    -------
    dict of str to Any
        Per panel the analytic ``grid`` (margin at the equilibrium's own regime; ``regime``
        shows where BAR governs), ``bar`` (corrected Eq. 39), ``printed`` (printed Eq. 39)
        and, with ``simulate``, the platoon grid ``sim`` with ``agreement``; ``v_ratio``.
    """
    gam = np.linspace(0.1, 4.0, n)
    dl = np.linspace(0.0, 0.9, n)
    panels = []
    for vk in v_kmh:
        v_e = vk * KMH
        p = DriverParams(a=a, b=b, s0=s0, v0=v_e / FIG_V_RATIO, T=T, delta=0.0, gamma=1.0)
        g = stability_grid(p, ("gamma", gam), ("delta", dl), v_e, model="idmts")
        pg = p.replace(gamma=gam[None, :], delta=dl[:, None])
        panel = {"v_kmh": vk, "v_e": v_e, "grid": g, "params": p,
                 "bar": bar_criterion(pg, v_e), "printed": printed_eq39(pg, v_e)}
        if simulate:
            sim = _sim_grid("idmts", p, v_e, n_sim, "gamma", gam, "delta", dl,
                            max_time=max_time)
            _, fv = _fv(sim, "idmts", p, v_e, "gamma", "delta")
            panel["sim"] = sim
            panel["agreement"] = _agreement(sim, sim["margin"] / fv**2)
        panels.append(panel)
    return {"panels": panels, "v_ratio": FIG_V_RATIO}
