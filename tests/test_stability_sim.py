"""String stability: the linear criterion (Eq. 37, corrected Eq. 39) against simulation.

(i) ring roads of identical drivers started near equilibrium settle on the equilibrium speed
where the criterion says stable and develop growing waves where it says unstable;
(ii) a head-vehicle speed dip grows or decays along a platoon of 20 followers as the criterion
says, on grids in CFR and BAR (FDR: the followers do not react at all)."""

from __future__ import annotations

import numpy as np
import pytest

from idmts_env.analysis.stability import head_trajectory, platoon_growth, platoon_response
from idmts_env.models import (
    BAR,
    CFR,
    KMH,
    DriverParams,
    equilibrium_derivatives,
    equilibrium_regime,
    equilibrium_speed,
    string_stability_margin,
)
from idmts_env.sim import simulate_platoon, simulate_ring, uniform_ring

LENGTH = 5.0


def _ring(p: DriverParams, gap: float, n: int = 30, steps: int = 4000, jitter: float = 0.3):
    L = n * (gap + LENGTH)
    v_e = float(equilibrium_speed(gap, p))
    x, v = uniform_ring(n, L, v_e, LENGTH, jitter=jitter, rng=np.random.default_rng(1))
    run = simulate_ring("idmts", p, L, x, v, dt=0.1, n_steps=steps, length=LENGTH)
    return v_e, run


# (params, ring gap s_e in m): the regime and the sign of the margin are read from the model,
# the test checks that the simulation matches them
RING_CASES = [
    (DriverParams(a=1.5, b=1.5, s0=2.0, v0=30.0, T=1.5, delta=0.8, gamma=2.0), 10.0),
    (DriverParams(a=1.5, b=1.5, s0=2.0, v0=30.0, T=1.5, delta=0.7, gamma=1.5), 7.0),
    (DriverParams(a=1.5, b=1.5, s0=2.0, v0=30.0, T=1.5, delta=0.9, gamma=1.0), 20.0),
    (DriverParams(a=2.0, b=1.5, s0=2.0, v0=30.0, T=1.5, delta=0.1, gamma=3.0), 30.0),
    (DriverParams(a=1.5, b=1.5, s0=2.0, v0=30.0, T=1.5, delta=0.8, gamma=2.0), 60.0),
    (DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.2, delta=0.7, gamma=3.0), 40.0),
    (DriverParams(a=0.5, b=1.5, s0=2.0, v0=40.0, T=1.0, delta=0.0, gamma=3.0), 30.0),
]


@pytest.mark.parametrize("p, gap", RING_CASES)
def test_ring_settles_or_grows_as_the_criterion_says(p: DriverParams, gap: float) -> None:
    v_e = float(equilibrium_speed(gap, p))
    margin = float(string_stability_margin("idmts", v_e, p))
    _, _, f_v, _ = equilibrium_derivatives("idmts", v_e, p)
    assert abs(margin) > 0.1 * float(f_v) ** 2  # clearly on one side of the boundary
    v_e, run = _ring(p, gap)
    spread = [float(np.std(run.v[k])) for k in (50, 2000, 4000)]
    if margin > 0:  # the waves die out and every vehicle ends at the equilibrium speed
        assert spread[2] < spread[1] < spread[0]
        assert spread[2] < 0.1 * spread[0]
        assert np.all(np.abs(run.v[-1] - v_e) < 0.01 * v_e)
    else:
        assert spread[2] > 5 * spread[0]


def test_ring_cases_cover_both_regimes_stable_and_unstable() -> None:
    seen = set()
    for p, gap in RING_CASES:
        v_e = float(equilibrium_speed(gap, p))
        reg = int(equilibrium_regime("idmts", v_e, p))
        seen.add((reg, bool(string_stability_margin("idmts", v_e, p) > 0)))
    assert {(BAR, True), (BAR, False), (CFR, True), (CFR, False)} <= seen
    gammas = {float(p.gamma) for p, g in RING_CASES
              if equilibrium_regime("idmts", float(equilibrium_speed(g, p)), p) == BAR}
    assert gammas - {1.0}


def test_batched_platoon_equals_simulate_platoon() -> None:
    p = DriverParams(a=0.8, b=1.5, s0=2.0, v0=33.0, T=1.0, delta=0.7, gamma=2.0)
    v_e = 15.0
    r = platoon_response("idmts", p, v_e, sigma=5.0)
    n = int(np.ceil(float(r["duration"]) / 0.1))
    hx, hv = head_trajectory(v_e, 0.2, 5.0, n)
    s_e = float(r["s_e"])
    x0 = -LENGTH - s_e - np.arange(20) * (s_e + LENGTH)
    run = simulate_platoon("idmts", p, hx, hv, LENGTH, x0, v_e)
    l2 = np.sqrt(np.sum((run.v - v_e) ** 2, axis=0) * 0.1)
    np.testing.assert_allclose(r["l2"], l2, rtol=1e-9, atol=1e-12)
    assert np.isclose(float(r["head_l2"]), np.sqrt(np.sum((hv - v_e) ** 2) * 0.1))


def _check_grid(model: str, p: DriverParams, v_e: float, min_rel: float = 0.1) -> tuple[int, int]:
    growth = platoon_growth(model, p, v_e)
    margin = string_stability_margin(model, v_e, p)
    _, _, f_v, _ = equilibrium_derivatives(model, v_e, p)
    rel = margin / f_v**2  # Eq. (37) itself (dimensionless)
    use = np.isfinite(growth) & (np.abs(rel) > min_rel)
    agree = (growth > 1.0) == (margin < 0)
    bad = np.argwhere(use & ~agree)
    assert not len(bad), f"simulation disagrees at {bad.tolist()}: rel {rel[use & ~agree]}"
    return int(use.sum()), int((use & (margin < 0)).sum())


def test_platoon_agrees_with_criterion_in_cfr() -> None:
    T = np.linspace(0.3, 3.5, 7)
    a = np.linspace(0.3, 3.5, 7)
    for v0_kmh in (50.0, 120.0):
        p = DriverParams(a=a[:, None], b=1.5, s0=2.0, v0=v0_kmh * KMH, T=T[None, :])
        v_e = 0.8 * v0_kmh * KMH
        assert np.all(equilibrium_regime("idm+", v_e, p) == CFR)
        n, n_unstable = _check_grid("idm+", p, v_e)
        assert n >= 30 and 5 <= n_unstable <= n - 5  # both outcomes are tested


def test_platoon_agrees_with_criterion_in_bar() -> None:
    gamma = np.linspace(0.4, 4.0, 7)
    delta = np.linspace(0.3, 0.9, 7)
    v_e = 50.0 * KMH
    p = DriverParams(a=4.0, b=1.5, s0=2.0, v0=v_e / 0.8, T=2.0, delta=delta[:, None],
                     gamma=gamma[None, :])
    reg = equilibrium_regime("idmts", v_e, p)
    assert np.mean(reg == BAR) > 0.8
    n, n_unstable = _check_grid("idmts", p, v_e)
    assert n >= 30 and 3 <= n_unstable <= n - 3


def test_platoon_in_free_driving_does_not_propagate() -> None:
    # followers 1 km apart at their desired speed: the FDR term governs, f_s = 0
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=25.0, T=1.2, delta=0.5, gamma=3.0)
    n = 1500
    hx, hv = head_trajectory(25.0, 0.5, 5.0, n)
    x0 = -LENGTH - 1000.0 - np.arange(20) * (1000.0 + LENGTH)
    run = simulate_platoon("idmts", p, hx, hv, LENGTH, x0, 25.0)
    assert np.all(run.regime[:, 0] == 0)
    assert np.max(np.abs(run.v - 25.0)) < 1e-3
