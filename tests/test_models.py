"""The laws, equilibria and linear-stability quantities against independent derivations."""

import math

import numba as nb
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import reference_law as _reference
from idmts_env.models import (
    BAR,
    FDR,
    KMH,
    TABLE2_BOUNDS,
    DriverParams,
    acceleration,
    adaptation_level,
    equilibrium_flow,
    equilibrium_gap,
    equilibrium_speed,
    free_road_speed,
    fundamental_diagram_grid,
    max_admissible_delta,
    partial_derivatives,
    phase_diagram,
    rational_driving,
    regime,
    string_stability_margin,
    task_saturation,
)
from idmts_env.models.laws import _pow_int, _pow_pos

params_st = st.builds(
    DriverParams,
    a=st.floats(0.5, 4.0), b=st.floats(0.5, 4.5), s0=st.floats(1.0, 10.0),
    v0=st.floats(10.0, 33.4), T=st.floats(0.2, 3.0), delta=st.floats(0.0, 0.9),
    gamma=st.floats(1.0, 4.0),
)
state_st = st.tuples(st.floats(0.5, 150.0), st.floats(0.0, 35.0), st.floats(-10.0, 10.0))


@pytest.mark.parametrize(
    "field,value",
    [("a", 0.0), ("b", -1.0), ("s0", -0.1), ("v0", 0.0), ("T", -1.0), ("delta", 1.0),
     ("delta", -0.1), ("gamma", 0.0), ("capacity", 0.0), ("a", float("nan"))],
)
def test_params_validation_names_field(field, value):
    kw = dict(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.2, delta=0.5, gamma=2.0)
    kw[field] = value
    with pytest.raises(ValueError, match=rf"DriverParams\.{field}="):
        DriverParams(**kw)


def test_params_batch_and_helpers():
    p = DriverParams(a=np.array([1.0, 2.0]), b=1.5, s0=2.0, v0=30.0, T=1.2)
    assert p.shape == (2,) and p.size == 2 and len(p) == 2
    assert float(p[1].a) == 2.0
    with pytest.raises(ValueError, match="unknown"):
        DriverParams.from_dict({"a": 1, "b": 1, "s0": 1, "v0": 1, "T": 1, "DELTA": 4})
    with pytest.raises(ValueError, match=r"DriverParams\.a"):
        DriverParams(a=np.array([1.0, -1.0]), b=1.5, s0=2.0, v0=30.0, T=1.2)
    q = DriverParams.from_kmh(v0_kmh=120.0, a=1, b=1.5, s0=2, T=1.2)
    assert q.v0 == pytest.approx(33.333333, rel=1e-6)
    assert TABLE2_BOUNDS["v0"][1] == pytest.approx(120 * KMH)


@settings(max_examples=300, deadline=None)
@given(p=params_st, x=state_st, model=st.sampled_from(["idm", "idm+", "idmts"]))
def test_acceleration_matches_reference(p, x, model):
    s, v, dv = x
    got = float(acceleration(model, s, v, dv, p))
    assert got == pytest.approx(_reference(model, s, v, dv, p), rel=1e-9, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(p=params_st, x=state_st, demand=st.floats(0.0, 1.0), cap=st.floats(0.5, 2.0))
def test_idmts_equals_idm_plus_where_bar_not_minimum(p, x, demand, cap):
    s, v, dv = x
    a_ts = float(acceleration("idmts", s, v, dv, p, demand, cap))
    a_plus = float(acceleration("idm+", s, v, dv, p))
    reg = int(regime(s, v, dv, p, demand, cap))
    assert a_ts <= p.a + 1e-12 and a_plus <= p.a + 1e-12  # never above a
    assert a_ts <= a_plus + 1e-12
    if reg != BAR:
        assert a_ts == a_plus
    else:
        ref = _reference("idmts", s, v, dv, p, demand, cap)
        assert a_ts == pytest.approx(ref, rel=1e-9, abs=1e-9)
    # demand alone never asks for more braking than b (nor more than the undistracted law)
    a_calm = float(acceleration("idmts", s, v, dv, p, 0.0, cap))
    assert a_ts >= min(a_calm, -p.b) - 1e-9


# -- the law in demand: continuous at 0, non-increasing, bounded by b ------------------------------
def _table2_states(n, seed):
    """Random drivers in the paper's Table 2 bounds (integer and non-integer gamma) and states
    from close following to an empty road."""
    rng = np.random.default_rng(seed)
    lo = {k: v[0] for k, v in TABLE2_BOUNDS.items()}
    hi = {k: v[1] for k, v in TABLE2_BOUNDS.items()}
    draw = {k: rng.uniform(lo[k], hi[k], n) for k in ("a", "b", "s0", "v0", "T", "delta")}
    draw["gamma"] = np.where(rng.random(n) < 0.5, rng.integers(1, 5, n),
                             rng.uniform(1.0, 4.0, n))
    s = np.exp(rng.uniform(np.log(0.5), np.log(300.0), n))
    v = rng.uniform(0.0, 35.0, n)
    dv = rng.uniform(-10.0, 10.0, n)
    cap = rng.uniform(0.5, 2.0, n)
    return DriverParams(**draw), s, v, dv, cap


def test_fig3_driver_brakes_as_hard_with_a_tiny_task():
    """The paper's Fig. 3 driver at s 20 m, v 20 m/s, dv 0: by hand TS = 1.2, the BAR term is
    1 - 1.2^3 / 0.2 = -7.64 (and IDM+'s car-following term -0.69), so the law is -7.64 m/s2
    with or without a task of demand 1e-9; more demand never brakes less."""
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=120 * KMH, T=1.2, delta=0.8, gamma=3.0)
    calm = float(acceleration("idmts", 20.0, 20.0, 0.0, p))
    assert calm == pytest.approx(1.0 - 1.2**3 / 0.2, abs=1e-12)
    for d in (1e-9, 1e-3, 0.3, 1.0, 5.0):
        assert float(acceleration("idmts", 20.0, 20.0, 0.0, p, d)) <= calm + 1e-12
    assert float(acceleration("idmts", 20.0, 20.0, 0.0, p, 1e-9)) == pytest.approx(calm,
                                                                                    abs=1e-6)


def test_law_is_continuous_at_demand_zero():
    p, s, v, dv, cap = _table2_states(200_000, seed=11)
    a0 = acceleration("idmts", s, v, dv, p, 0.0, cap)
    for eps in (1e-9, 1e-7):
        a_eps = acceleration("idmts", s, v, dv, p, eps, cap)
        # Lipschitz in demand: gamma TS^(gamma-1)/(1-delta) a / cap is bounded on this domain
        bound = 1e6 * eps
        assert np.max(np.abs(a_eps - a0)) < bound, np.max(np.abs(a_eps - a0))


def test_law_is_non_increasing_in_demand_and_bounded_by_b():
    p, s, v, dv, cap = _table2_states(20_000, seed=12)
    demands = np.concatenate([[0.0, 1e-12, 1e-6], np.linspace(0.001, 1.0, 60), [1.5, 3.0]])
    acc = np.stack([acceleration("idmts", s, v, dv, p, d, cap) for d in demands])
    rise = np.diff(acc, axis=0) / np.maximum(1.0, np.abs(acc[1:]))  # round-off is relative
    assert np.all(rise <= 1e-12), np.max(rise)
    # a task never asks for more braking than b or than the undistracted law already does
    assert np.all(acc >= np.minimum(acc[0], -p.b) - 1e-12)
    # and against the plain-Python transcription on a subsample
    for i in range(0, 20_000, 997):
        pi = DriverParams(**{k: float(getattr(p, k)[i]) for k in
                             ("a", "b", "s0", "v0", "T", "delta", "gamma")})
        for j in (0, 2, 20, 62):
            ref = _reference("idmts", s[i], v[i], dv[i], pi, demands[j], cap[i])
            assert acc[j, i] == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_free_road_slowdown_is_capped_for_any_demand():
    from idmts_env.models import FREE_ROAD_SLOWDOWN

    p = DriverParams(a=0.5, b=4.5, s0=2.0, v0=30.0, T=1.2, delta=0.5, gamma=2.0)  # b > a
    v_free = free_road_speed(p, np.array([0.0, 0.5, 1.0, 3.0, 100.0]))
    assert np.all(np.isfinite(v_free))
    assert np.allclose(v_free[2:], (1 - FREE_ROAD_SLOWDOWN) * p.v0)
    assert np.all(np.diff(v_free) <= 0)
    # and the law settles there: zero acceleration at that speed on an empty road
    for d in (1.0, 3.0):
        assert float(acceleration("idmts", np.inf, v_free[2], 0.0, p, d)) == pytest.approx(
            0.0, abs=1e-9)


# -- demand on a free road ----------------------------------------------------------------------
def _table2_drivers(n, seed):
    rng = np.random.default_rng(seed)
    lo = {k: v[0] for k, v in TABLE2_BOUNDS.items()}
    hi = {k: v[1] for k, v in TABLE2_BOUNDS.items()}
    draw = {k: rng.uniform(lo[k], hi[k], n) for k in ("a", "b", "s0", "v0", "T", "delta")}
    draw["gamma"] = rng.choice([1.0, 2.0, 3.0, 4.0, 1.5, 2.5], n)
    return DriverParams(**draw), rng.uniform(0.0, 1.0, n)


def test_demand_on_an_empty_road_slows_gently_and_never_stops():
    from idmts_env.models import FREE_ROAD_SLOWDOWN, free_road_speed
    from idmts_env.sim import follow_leader

    p, demand = _table2_drivers(2000, seed=3)
    t = np.arange(0.0, 120.0 + 1e-9, 0.1)
    v_start = 0.9 * p.v0
    # a leader 5 km ahead driving at the follower's desired speed: an empty road
    lx = 5000.0 + np.multiply.outer(p.v0, t)
    lv = np.broadcast_to(p.v0[:, None], lx.shape)
    tr = follow_leader("idmts", p, t, lx, lv, 5.0, 0.0, v_start,
                       demand=np.broadcast_to(demand[:, None], lx.shape))
    calm = follow_leader("idmts", p, t, lx, lv, 5.0, 0.0, v_start)
    assert np.all(tr.v > 0.5 * v_start[:, None])  # nobody stops (the defect: 501 of 2000 did)
    assert np.all(tr.acc >= -p.b[:, None] - 1e-9)  # nobody brakes harder than b
    # without demand they reach v0; with it a lower, positive speed, at most 10 % lower
    assert np.allclose(calm.v[:, -1], p.v0, rtol=2e-3)
    v_free = free_road_speed(p, demand)
    assert np.allclose(tr.v[:, -1], v_free, rtol=2e-3)
    assert np.all(v_free >= (1 - FREE_ROAD_SLOWDOWN) * p.v0 - 1e-9)
    assert np.all(v_free[demand > 0.01] < p.v0[demand > 0.01])
    # closed form: (1 - psi)^(1/4) with psi = min(b/a, psi_1 demand)
    psi = np.minimum(p.b / p.a, (1 - (1 - FREE_ROAD_SLOWDOWN) ** 4) * demand)
    assert np.allclose(v_free, p.v0 * (1 - psi) ** 0.25)


@settings(max_examples=300, deadline=None)
@given(p=params_st, demand=st.floats(0.0, 1.0), cap=st.floats(0.5, 2.0))
def test_no_admissible_driver_is_stopped_by_demand(p, demand, cap):
    kappa = float(adaptation_level(p, demand, cap))
    k0 = cap * (1 - p.delta) ** (1 / p.gamma)
    assert kappa > 0  # a positive speed satisfies BAR at every gap
    # the paper's additive form while the headway stays within H, weighted beyond
    from idmts_env.models import FOLLOWING_HEADWAY as H

    assert kappa == pytest.approx(max(k0 - demand, k0 * p.T / (p.T + demand * H)))
    if k0 - demand >= p.T / H:
        assert kappa == pytest.approx(k0 - demand)
    s = 80.0
    v = float(equilibrium_speed(s, p, demand, cap))
    assert v > 0


def _numeric(model, s, v, dv, p, h=1e-6):
    f = lambda *z: float(acceleration(model, *z, p))  # noqa: E731
    return ((f(s + h, v, dv) - f(s - h, v, dv)) / (2 * h),
            (f(s, v + h, dv) - f(s, v - h, dv)) / (2 * h),
            (f(s, v, dv + h) - f(s, v, dv - h)) / (2 * h))


@settings(max_examples=300, deadline=None)
@given(p=params_st, x=state_st, model=st.sampled_from(["idm", "idm+", "idmts"]))
def test_partial_derivatives_match_finite_differences(p, x, model):
    s, v, dv = x
    assume(v > 0.05)
    # stay away from kinks: regime switches and the max(0, .) of s*
    h = 1e-4
    regs = {int(regime(s + a, v + b, dv + c, p, model=model))
            for a in (-h, h) for b in (-h, h) for c in (-h, h)}
    assume(len(regs) == 1)
    assume(abs(v * p.T + v * dv / (2 * math.sqrt(p.a * p.b))) > 1e-3)
    analytic = partial_derivatives(model, s, v, dv, p)
    numeric = _numeric(model, s, v, dv, p)
    for an, nu in zip(analytic, numeric, strict=True):
        assert float(an) == pytest.approx(nu, rel=1e-4, abs=1e-6 * max(1.0, abs(nu)))


@settings(max_examples=400, deadline=None)
@given(p=params_st, x=state_st, demand=st.floats(0.01, 1.0))
def test_partial_derivatives_with_demand_match_finite_differences(p, x, demand):
    s, v, dv = x
    assume(v > 0.05)
    h = 1e-4
    f = lambda *z: float(acceleration("idmts", *z, p, demand))  # noqa: E731
    # away from kinks: the piece of the law (regime and value of the 4 terms' argmin) must be
    # smooth around the point, so compare one-sided and central differences
    pieces = {int(regime(s + a, v + b, dv + c, p, demand))
              for a in (-h, h) for b in (-h, h) for c in (-h, h)}
    assume(len(pieces) == 1)
    assume(abs(v * p.T + v * dv / (2 * math.sqrt(p.a * p.b))) > 1e-3)
    assume(abs(5.0 * v / s - 1.0) > 1e-3)
    analytic = partial_derivatives("idmts", s, v, dv, p, demand)
    for k, an in enumerate(analytic):
        e = np.zeros(3)
        e[k] = 1e-6
        z = np.array([s, v, dv])
        central = (f(*(z + e)) - f(*(z - e))) / 2e-6
        right, left = (f(*(z + e)) - f(*z)) / 1e-6, (f(*z) - f(*(z - e))) / 1e-6
        assume(abs(right - left) < 1e-3 * max(1.0, abs(central)))  # no kink inside
        assert float(an) == pytest.approx(central, rel=1e-4, abs=1e-6 * max(1.0, abs(central)))


@settings(max_examples=300, deadline=None)
@given(p=params_st, x=state_st, model=st.sampled_from(["idm", "idm+", "idmts"]))
def test_rational_driving_constraints(p, x, model):
    s, v, dv = x
    f_s, f_v, f_dv = partial_derivatives(model, s, v, dv, p)
    # dv = v - v_leader: closing in faster must not increase acceleration (paper: f_dv >= 0
    # with its opposite sign)
    assert bool(rational_driving(f_s, f_v, f_dv))


def test_regimes_free_road_and_standstill_are_finite():
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.2, delta=0.8, gamma=3.0)
    assert int(regime(np.inf, 10.0, 0.0, p)) == FDR
    assert float(acceleration("idmts", np.inf, 30.0, 0.0, p)) == pytest.approx(0.0, abs=1e-12)
    a0 = acceleration("idmts", np.array([0.0, -3.0, 1e-9]), 0.0, 0.0, p)
    assert np.all(np.isfinite(a0)) and np.all(a0 < 0)  # at contact: brake, never NaN
    # a collision at speed brakes hard but finitely
    assert np.isfinite(acceleration("idmts", -1.0, 30.0, 30.0, p))


def test_task_saturation_is_eq3_for_nominal_driver():
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.2)
    assert float(task_saturation(24.0, 20.0, p)) == pytest.approx(1.0)
    assert float(task_saturation(24.0, 20.0, p, demand=0.3, capacity=0.5)) == pytest.approx(2.6)


@settings(max_examples=200, deadline=None)
@given(p=params_st, s=st.floats(0.5, 200.0), v=st.floats(0.0, 35.0))
def test_admissible_delta_bound_keeps_bar_term_above_minus_b(p, s, v):
    bound = float(max_admissible_delta(s, v, p))
    ts = v * p.T / s
    term = lambda d: p.a * (1 - ts**p.gamma / (1 - d))  # noqa: E731
    if bound > 0:
        for frac in (0.0, 0.5, 0.999):
            assert term(frac * bound) > -p.b - 1e-9
    if bound < 0.999:  # just above the bound the term falls below -b
        assert term(max(bound, 0.0) + 1e-3) < -p.b + 1e-9


# -- equilibrium --------------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(p=params_st, s=st.floats(2.0, 300.0), model=st.sampled_from(["idm", "idm+", "idmts"]),
       demand=st.floats(0.0, 0.5))
def test_equilibrium_speed_is_a_root_of_the_law(p, s, model, demand):
    from idmts_env.models import free_road_speed

    v = float(equilibrium_speed(s, p, demand, model=model))
    v_free = float(free_road_speed(p, demand)) if model == "idmts" else p.v0
    assume(0.01 < v < v_free - 1e-6)  # at the free-road speed any larger gap is a steady state
    acc = float(acceleration(model, s, v, 0.0, p, demand))
    assert acc == pytest.approx(0.0, abs=1e-6)
    # and the law accelerates below it, brakes above it
    assert float(acceleration(model, s, v * 0.98, 0.0, p, demand)) > 0
    assert float(acceleration(model, s, v * 1.02, 0.0, p, demand)) < 0
    assert float(equilibrium_gap(v, p, demand, model=model)) == pytest.approx(s, rel=1e-6)


def test_equilibrium_closed_forms_and_errata():
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=120 * KMH, T=1.2, delta=0.8, gamma=3.0)
    kappa = 0.2 ** (1 / 3)
    assert float(adaptation_level(p)) == pytest.approx(kappa)
    # BAR equilibrium, corrected Eq. (13)
    assert float(equilibrium_speed(50.0, p)) == pytest.approx(kappa * 50.0 / 1.2)
    # the printed (1 - delta) s / T would be far lower: the erratum matters for gamma != 1
    assert 0.2 * 50 / 1.2 < 0.6 * float(equilibrium_speed(50.0, p))
    # the README's example: T 1.2, s0 2, gamma 3, 20 m/s, demand 0.3 (headways within H)
    assert float(equilibrium_gap(20.0, p)) == pytest.approx(41.0, abs=0.1)
    assert float(equilibrium_gap(20.0, p, demand=0.3)) == pytest.approx(84.3, abs=0.1)
    q = p.replace(delta=0.2)
    assert float(equilibrium_gap(20.0, q)) == pytest.approx(26.0)  # CFR: s0 + vT
    assert float(equilibrium_gap(20.0, q, demand=0.3)) == pytest.approx(38.2, abs=0.1)
    # capacity (Eq. 16 corrected): BAR caps the flow at kappa / T (veh/s) for rho = 1/s
    rho = np.linspace(1e-4, 0.49, 20000)
    assert np.max(equilibrium_flow(rho, p)) == pytest.approx(kappa / 1.2, rel=1e-3)
    grid = fundamental_diagram_grid(p, deltas=np.array([0.0, 0.8]))
    assert grid["flow"].max(axis=1)[1] == pytest.approx(kappa / 1.2 * 3600, rel=2e-3)
    assert grid["flow_printed"].max(axis=1)[1] == pytest.approx(0.2 / 1.2 * 3600, rel=2e-3)


def test_phase_diagram_regime_boundaries_closed_form():
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=120 * KMH, T=1.2, delta=0.8, gamma=3.0)
    out = phase_diagram(p)
    v, s = np.meshgrid(out["speed"], out["gap"], indexing="ij")
    free = 1 - (v / p.v0) ** 4
    follow = 1 - ((p.s0 + v * p.T) / s) ** 2
    adapt = 1 - (v * p.T / s) ** p.gamma / (1 - p.delta)
    expect = np.argmin(np.stack([free, follow, adapt]), axis=0)
    assert np.array_equal(out["regime"], expect)
    low = phase_diagram(p.replace(delta=0.2))
    assert out["share"][BAR] > low["share"][BAR]
    assert out["share"].sum() == pytest.approx(1.0)


# -- stability ------------------------------------------------------------------------------------
def test_string_stability_bar_matches_corrected_eq39():
    rng = np.random.default_rng(1)
    for _ in range(50):
        p = DriverParams(a=rng.uniform(0.5, 4), b=rng.uniform(0.5, 4.5), s0=1.0, v0=40.0,
                         T=rng.uniform(0.5, 3), delta=rng.uniform(0.3, 0.9),
                         gamma=rng.uniform(0.5, 4))
        v = rng.uniform(5, 30)
        kappa = (1 - p.delta) ** (1 / p.gamma)
        if v * p.T / kappa <= p.s0 + v * p.T + 0.5:  # BAR must govern the equilibrium
            continue
        margin = float(string_stability_margin("idmts", v, p))
        criterion = p.a * p.gamma * p.T / (v * kappa) - 2
        assert np.sign(margin) == np.sign(criterion)


def test_string_stability_cfr_matches_eq38():
    # Eq. (38) (paper, dv sign aside): 1 + v/T sqrt(1/(ab)) - s/(a T^2) > 0 at s = s0 + vT
    rng = np.random.default_rng(2)
    for _ in range(100):
        p = DriverParams(a=rng.uniform(0.1, 4), b=1.5, s0=2.0, v0=1e6, T=rng.uniform(0.1, 4))
        v = rng.uniform(1, 30)
        s = p.s0 + v * p.T
        eq38 = 1 + v / p.T * math.sqrt(1 / (p.a * p.b)) - s / (p.a * p.T**2)
        assert np.sign(float(string_stability_margin("idm+", v, p))) == np.sign(eq38)



@nb.njit
def _pow_pos_py(x, y):
    return _pow_pos(x, y)


@nb.njit
def _pow_int_py(x, n):
    return _pow_int(x, n)


@settings(max_examples=500, deadline=None)
@given(x=st.floats(1e-12, 1e12), y=st.floats(0.05, 8.0))
def test_vectorisable_power_matches_libm(x, y):
    ref = x**y
    assume(1e-300 < ref < 1e300)
    assert _pow_pos_py(x, y) == pytest.approx(ref, rel=5e-14)
    n = float(max(1, min(15, round(y))))
    assert _pow_int_py(x, n) == pytest.approx(x**n, rel=1e-14)


@settings(max_examples=200, deadline=None)
@given(p=params_st, demand=st.floats(0.0, 1.0), cap=st.floats(0.5, 2.0), v=st.floats(2.0, 30.0))
def test_bar_string_stability_criterion_with_demand(p, demand, cap, v):
    from idmts_env.models import FOLLOWING_HEADWAY as H
    from idmts_env.models import equilibrium_regime

    assume(v < 0.9 * float(free_road_speed(p, demand, cap)))
    assume(int(equilibrium_regime(v, p, demand, cap)) == BAR)
    s_e = float(equilibrium_gap(v, p, demand, cap))
    t_w = p.T if H * v / s_e >= 1 else p.T + demand * H
    assume(abs(H * v / s_e - 1) > 1e-6)
    criterion = p.a * p.gamma * t_w / (v * cap * (1 - p.delta) ** (1 / p.gamma)) - 2
    assume(abs(criterion) > 1e-6)
    margin = float(string_stability_margin(v, p, demand, cap))
    assert np.sign(margin) == np.sign(criterion)
