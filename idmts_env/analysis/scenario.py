"""Data of the paper's Fig. 1: a merging leader and a phone call.

A risk-averse and a risk-taking driver, simulated with ``idmts_env.sim.follow_leader``.

Timeline (defaults): 0-t1 the ego drives alone at its desired speed (the leader is 10 km
ahead: free driving); at t1 a vehicle merges in 35 m ahead at 24 m/s and settles to 20 m/s
(decelerating 0.5 m/s2); a phone call from t2 to t4 adds ``demand`` to the task demand
(additive, Eq. 1); after t4 the driver recovers. The alternative ("switch") replaces the driver's
a, b, s0, v0 and T during the call by the same parameters scaled by the ratio of the paper's
Table 4 (distracted) to Table 3 (normal) IDMTS means, with no extra demand.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..calibration.paper import paper_mean_params
from ..models import (
    KMH,
    DriverParams,
    equilibrium_gap,
    task_saturation,
)
from ..sim import follow_leader

FIG1_DRIVER = DriverParams(a=1.0, b=1.5, s0=2.0, v0=90.0 * KMH, T=1.2, delta=0.8, gamma=3.0)
"""Fig. 1 driver: the Fig. 3 set (a 1.0, b 1.5, s0 2 m, T 1.2 s, gamma 3) with v0 90 km/h."""

TIMES = {"t1": 10.0, "t2": 50.0, "t4": 100.0, "end": 160.0}
"""Merge (t1), start (t2) and end (t4) of the phone call, end of the run (s)."""


def distracted_ratios() -> dict[str, float]:
    """Ratio of the paper's Table 4 to Table 3 IDMTS means (distracted over normal driving).

    Returns
    -------
    dict of str to float
        Ratio (dimensionless) for a, b, s0, v0 and T.
    """
    n, d = paper_mean_params("3"), paper_mean_params("4")
    return {k: d[k] / n[k] for k in ("a", "b", "s0", "v0", "T")}


def leader_trajectory(t: np.ndarray, t1: float, x_merge: float, v_merge: float = 24.0,
                      v_final: float = 20.0, decel: float = 0.5, far: float = 1e4,
                      v_free: float = 25.0) -> tuple[np.ndarray, np.ndarray]:
    """Leader of the Fig. 1 scenario: far ahead before ``t1``, then a merged vehicle slowing down.

    Parameters
    ----------
    t : numpy.ndarray
        Times (s).
    t1 : float
        Merge time (s).
    x_merge : float
        Front position of the merged vehicle at ``t1`` (m).
    v_merge : float
        Its speed at ``t1`` (m/s).
    v_final : float
        Speed it settles to (m/s).
    decel : float
        Its deceleration (m/s2).
    far : float
        Distance ahead of the ego's free-driving position before ``t1`` (m).
    v_free : float
        Speed before ``t1`` (m/s).

    Returns
    -------
    x, v : numpy.ndarray
        Front position (m) and speed (m/s) at ``t``.
    """
    tau = np.maximum(t - t1, 0.0)
    t_dec = (v_merge - v_final) / decel
    v = np.where(tau < t_dec, v_merge - decel * tau, v_final)
    dist = np.where(tau < t_dec, v_merge * tau - 0.5 * decel * tau**2,
                    v_merge * t_dec - 0.5 * decel * t_dec**2 + v_final * (tau - t_dec))
    x = np.where(t < t1, far + v_free * t, x_merge + dist)
    v = np.where(t < t1, v_free, v)
    return x, v


def _switch_run(p: DriverParams, pd_: DriverParams, t, lx, lv, ll, k2, k4):
    """Three follow_leader segments: normal until t2, distracted set t2-t4, normal after."""
    parts = []
    x0, v0 = 0.0, float(p.v0)
    for params, lo, hi in ((p, 0, k2), (pd_, k2, k4), (p, k4, len(t) - 1)):
        seg = follow_leader("idmts", params, t[lo:hi + 1], lx[lo:hi + 1], lv[lo:hi + 1], ll,
                            x0, v0)
        parts.append(seg)
        x0, v0 = float(seg.x[-1]), float(seg.v[-1])
    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(parts[0], name)[:-1], getattr(parts[1], name)[:-1],
                               getattr(parts[2], name)])
    return {k: cat(k) for k in ("x", "v", "gap", "acc", "regime")}


def fig1_data(deltas: tuple[float, ...] = (0.8, 0.2), demand: float = 0.3,
              driver: DriverParams = FIG1_DRIVER, dt: float = 0.1, merge_gap: float = 35.0,
              leader_length: float = 5.0, times: dict[str, float] | None = None
              ) -> dict[str, Any]:
    """Simulate the Fig. 1 scenario: additive demand during the call, or the distracted switch.

    Parameters
    ----------
    deltas : tuple of float
        Risk sensitivities (dimensionless).
    demand : float
        Secondary-task demand during the call (dimensionless, units of task capacity).
    driver : DriverParams
        The driver (SI units).
    dt : float
        Time step (s).
    merge_gap : float
        Gap to the merging leader at the merge (m).
    leader_length : float
        Leader length (m).
    times : dict of str to float or None
        Overrides of ``TIMES`` (s).

    Returns
    -------
    dict of str to Any
        ``t`` (s), ``demand`` (the profile), ``times``, ``leader_v`` (m/s), ``ratios``,
        ``driver``, ``v_final`` (m/s) and per delta in ``runs``: ``additive`` and ``switch``
        with ``v`` (m/s), ``gap`` (m), ``acc`` (m/s2), ``regime``, ``ts`` (task saturation
        incl. demand) and ``equilibrium``: closed-form gaps (m) at the leader's final speed.
    """
    tm = dict(TIMES, **(times or {}))
    t = np.arange(0.0, tm["end"] + 1e-9, dt)
    # the ego starts at v0 with no leader in range: x = v0 t exactly until t1
    x_merge = float(driver.v0) * tm["t1"] + merge_gap + leader_length
    lx, lv = leader_trajectory(t, tm["t1"], x_merge, far=1e4, v_free=float(driver.v0))
    call = (t >= tm["t2"]) & (t < tm["t4"])
    dem = np.where(call, demand, 0.0)
    k2 = int(np.argmax(t >= tm["t2"]))
    k4 = int(np.argmax(t >= tm["t4"]))
    ratios = distracted_ratios()
    runs = {}
    v_final = float(lv[-1])
    for d in deltas:
        p = driver.replace(delta=d)
        tr = follow_leader("idmts", p, t, lx, lv, leader_length, 0.0, float(p.v0), demand=dem)
        add = {"v": tr.v, "gap": tr.gap, "acc": tr.acc, "regime": tr.regime,
               "ts": task_saturation(tr.gap, tr.v, p, dem), "collided": bool(tr.collided)}
        pd_ = p.replace(**{k: getattr(p, k) * r for k, r in ratios.items()})
        sw = _switch_run(p, pd_, t, lx, lv, leader_length, k2, k4)
        sw["ts"] = np.where(call, task_saturation(sw["gap"], sw["v"], pd_),
                            task_saturation(sw["gap"], sw["v"], p))
        eq = {"cfr_gap": float(p.s0 + v_final * p.T),
              "gap_no_demand": float(equilibrium_gap(v_final, p)),
              "gap_demand": float(equilibrium_gap(v_final, p, demand=demand)),
              "gap_switch": float(equilibrium_gap(v_final, pd_))}
        runs[d] = {"params": p, "distracted": pd_, "additive": add, "switch": sw,
                   "equilibrium": eq}
    return {"t": t, "demand": dem, "demand_value": demand, "times": tm, "runs": runs,
            "leader_v": lv, "ratios": ratios, "driver": driver, "v_final": v_final}


def adaptation_table(deltas: tuple[float, ...] = (0.8, 0.2), demands: tuple[float, ...] = (
        0.0, 0.05, 0.1, 0.3), v: float = 20.0, driver: DriverParams = FIG1_DRIVER
        ) -> dict[str, Any]:
    """Closed-form equilibrium gaps for each delta and demand, and the onset of BAR.

    Corrected Eq. 13 with additive demand: BAR's v T / s = (1 - delta)^(1/gamma) - demand; BAR
    governs once kappa - demand < v T / (s0 + v T).

    Parameters
    ----------
    deltas : tuple of float
        Risk sensitivities (dimensionless).
    demands : tuple of float
        Secondary-task demands (dimensionless).
    v : float
        Equilibrium speed (m/s).
    driver : DriverParams
        The driver (SI units).

    Returns
    -------
    dict of str to Any
        ``gap`` (len(deltas), len(demands)) (m), ``cfr_gap`` (m), ``bar_onset_demand`` per
        delta (dimensionless) and the inputs.
    """
    gaps = np.array([[float(equilibrium_gap(v, driver.replace(delta=d), demand=q))
                      for q in demands] for d in deltas])
    kappa = np.array([(1 - d) ** (1 / driver.gamma) for d in deltas])
    onset = np.maximum(kappa - v * driver.T / (driver.s0 + v * driver.T), 0.0)
    return {"deltas": deltas, "demands": demands, "v": v, "gap": gaps,
            "cfr_gap": float(driver.s0 + v * driver.T), "bar_onset_demand": onset}
