"""The simulators against a plain-Python ballistic reference, batching and robustness."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import random_leader
from idmts_env.models import DriverParams, acceleration, equilibrium_gap
from idmts_env.sim import (
    ballistic,
    batch_gap_sse,
    follow_leader,
    simulate_platoon,
    simulate_ring,
    uniform_ring,
)

P = DriverParams(a=1.5, b=2.0, s0=2.0, v0=30.0, T=1.2, delta=0.6, gamma=2.5)


def _reference(model, p, t, lx, lv, ll, x0, v0, demand=0.0):
    """Independent loop: ballistic update with the exact stop, law from the NumPy API."""
    x, v = x0, v0
    xs, gaps = [], []
    for k in range(len(t)):
        gap = lx[k] - ll - x
        xs.append(x)
        gaps.append(gap)
        if k + 1 == len(t):
            break
        dt = t[k + 1] - t[k]
        acc = float(acceleration(model, gap, v, v - lv[k], p, demand))
        if v + acc * dt < 0:
            x, v = x - v * v / (2 * acc), 0.0
        else:
            x, v = x + v * dt + 0.5 * acc * dt * dt, v + acc * dt
    return np.array(xs), np.array(gaps)


def test_ballistic_exact_stop():
    assert ballistic(0.0, 1.0, -2.0, 1.0) == pytest.approx((0.25, 0.0))
    assert ballistic(0.0, 1.0, 0.5, 2.0) == pytest.approx((3.0, 2.0))


@pytest.mark.parametrize("model", ["idm", "idm+", "idmts"])
def test_follow_leader_matches_reference(model):
    t, lx, lv = random_leader()
    tr = follow_leader(model, P, t, lx, lv, 4.5, 0.0, 10.0)
    xs, gaps = _reference(model, P, t, lx, lv, 4.5, 0.0, 10.0)
    np.testing.assert_allclose(tr.x, xs, rtol=0, atol=1e-8)
    np.testing.assert_allclose(tr.gap, gaps, rtol=0, atol=1e-8)
    assert np.all(tr.v >= 0)
    assert tr.regime.shape == t.shape


def test_batch_over_params_and_unequal_trajectories():
    t, lx, lv = random_leader(400, seed=1)
    t2, lx2, lv2 = random_leader(250, seed=2)
    pk = P.replace(delta=np.array([0.1, 0.5, 0.85]), T=np.array([0.8, 1.2, 1.6]))
    # (K,) parameter sets on one leader: one row each
    tr = follow_leader("idmts", pk, t, lx, lv, 4.5, 0.0, 10.0)
    assert tr.gap.shape == (3, 400)
    for k in range(3):
        one = follow_leader("idmts", pk[k], t, lx, lv, 4.5, 0.0, 10.0)
        np.testing.assert_array_equal(tr.gap[k], one.gap)
    # (K, 1) x P padded leaders of unequal length
    LX = np.full((2, 400), np.nan)
    LV = np.zeros((2, 400))
    LX[0], LV[0] = lx, lv
    LX[1, :250], LV[1, :250] = lx2, lv2
    pk2 = pk.replace(delta=pk.delta[:, None], T=pk.T[:, None])
    trb = follow_leader("idmts", pk2, t, LX, LV, np.array([4.5, 3.0]), 0.0, 10.0)
    assert trb.gap.shape == (3, 2, 400)
    for k in range(3):
        short = follow_leader("idmts", pk[k], t2, lx2, lv2, 3.0, 0.0, 10.0)
        np.testing.assert_array_equal(trb.gap[k, 1, :250], short.gap)
        assert np.all(np.isnan(trb.gap[k, 1, 250:])) and np.all(trb.regime[k, 1, 250:] == -1)
        np.testing.assert_array_equal(trb.gap[k, 0], tr.gap[k])


def test_batch_gap_sse_equals_rmse_of_recorded_runs():
    t, lx, lv = random_leader(300, seed=3)
    obs = lx - 4.5 - (lx[0] - 4.5 - 25.0) - np.cumsum(np.r_[0, np.diff(lx)]) * 0.97
    rng = np.random.default_rng(0)
    K = 7
    pa = {k: rng.uniform(lo, hi, K) for k, (lo, hi) in
          {"a": (0.5, 4), "b": (0.5, 4.5), "s0": (1, 10), "v0": (10, 33), "T": (0.2, 3),
           "delta": (0, 0.9), "gamma": (1, 4)}.items()}
    x_obs = lx - 4.5 - obs
    start, stop = 60, 280
    sse, n, mg = batch_gap_sse("idmts", pa, t[None], lx[None], lv[None], [4.5], obs[None],
                               [x_obs[start]], [max(lv[start] * 0.9, 0.0)], start, stop)
    assert n[0] == stop - start
    for k in range(K):
        pk = DriverParams(**{f: pa[f][k] for f in pa})
        tr = follow_leader("idmts", pk, t[start:stop], lx[start:stop], lv[start:stop], 4.5,
                           x_obs[start], max(lv[start] * 0.9, 0.0))
        assert math.sqrt(sse[0, k] / n[0]) == pytest.approx(
            float(tr.rmse(obs[start:stop])), rel=1e-12)
        assert mg[0, k] == pytest.approx(np.min(tr.gap))


def test_batch_gap_sse_reads_1d_start_state_per_trajectory_even_when_p_equals_k():
    legs = [random_leader(200, seed=s) for s in (5, 6)]
    t = np.stack([g[0] for g in legs])
    lx = np.stack([g[1] for g in legs])
    lv = np.stack([g[2] for g in legs])
    obs = lx - 4.5 - np.array([[30.0], [12.0]])
    x0 = lx[:, 0] - 4.5 - np.array([30.0, 12.0])
    pa = {f: np.array([getattr(P, f)] * 2) for f in ("a", "b", "s0", "v0", "T", "delta",
                                                     "gamma")}
    sse, _, _ = batch_gap_sse("idmts", pa, t, lx, lv, [4.5, 4.5], obs, x0, [8.0, 8.0])
    for p in range(2):
        tr = follow_leader("idmts", P, t[p], lx[p], lv[p], 4.5, x0[p], 8.0)
        np.testing.assert_allclose(sse[p], np.sum((tr.gap - obs[p]) ** 2), rtol=1e-12)


def test_collision_is_reported_not_hidden():
    # IDM-type braking is unbounded, so only a cut-in at negative gap collides: a car appears
    # at k = 50 overlapping the follower (a teleporting leader, as a bad merge would give)
    t = np.arange(0, 10, 0.1)
    lv = np.zeros_like(t)
    lx = np.full_like(t, 1000.0)
    p = P.replace(b=0.5, a=0.5)
    free = follow_leader("idm+", p, t, lx, lv, 5.0, 0.0, 30.0)
    assert not free.collided and free.first_collision == -1
    lx[50:] = free.x[50] + 5.0 - 0.5
    tr = follow_leader("idm+", p, t, lx, lv, 5.0, 0.0, 30.0)
    assert tr.collided and tr.first_collision == 50
    assert np.all(np.isfinite(tr.x)) and np.all(np.isfinite(tr.acc)) and np.all(tr.v >= 0)
    assert tr.v[-1] == 0.0


@settings(max_examples=60, deadline=None)
@given(a=st.floats(0.01, 10), b=st.floats(0.01, 10), s0=st.floats(0, 20), v0=st.floats(0.1, 60),
       T=st.floats(0.01, 5), delta=st.floats(0, 0.999), gamma=st.floats(0.05, 8),
       cap=st.floats(0.05, 5), demand=st.floats(0, 5), seed=st.integers(0, 10),
       v_init=st.floats(0, 40), gap0=st.floats(-5, 200), model=st.sampled_from(["idm", "idm+",
                                                                                 "idmts"]))
def test_no_nan_or_inf_for_any_valid_parameters(a, b, s0, v0, T, delta, gamma, cap, demand,
                                                seed, v_init, gap0, model):
    p = DriverParams(a=a, b=b, s0=s0, v0=v0, T=T, delta=delta, gamma=gamma, capacity=cap)
    t, lx, lv = random_leader(200, seed=seed)
    tr = follow_leader(model, p, t, lx, lv, 4.5, lx[0] - 4.5 - gap0, v_init, demand=demand)
    for arr in (tr.x, tr.v, tr.gap, tr.acc):
        assert np.all(np.isfinite(arr))
    assert np.all(tr.v >= 0)


def test_ring_at_equilibrium_stays_there_and_matches_law():
    n, L = 10, 300.0
    p = P.replace(delta=0.3)
    x, _ = uniform_ring(n, L)
    gap = L / n - 5.0
    from idmts_env.models import equilibrium_speed

    ve = float(equilibrium_speed(gap, p))
    run = simulate_ring("idmts", p, L, x, ve, dt=0.1, n_steps=200)
    np.testing.assert_allclose(run.v[-1], ve, atol=1e-9)
    np.testing.assert_allclose(run.gap[0], gap, atol=1e-9)
    assert float(equilibrium_gap(ve, p)) == pytest.approx(gap)


def test_platoon_follower_equals_follow_leader():
    t, lx, lv = random_leader(300, seed=4)
    x0 = np.array([lx[0] - 4.5 - 20.0, lx[0] - 4.5 - 45.0])
    run = simulate_platoon("idmts", P, lx, lv, 4.5, x0, [10.0, 10.0], dt=0.1, length=5.0)
    tr = follow_leader("idmts", P, t, lx, lv, 4.5, x0[0], 10.0)
    np.testing.assert_allclose(run.x[:, 0], tr.x, atol=1e-9)
    # the second follows the first: same law with the first as leader
    tr2 = follow_leader("idmts", P, t, run.x[:, 0], run.v[:, 0], 5.0, x0[1], 10.0)
    np.testing.assert_allclose(run.x[:, 1], tr2.x, atol=1e-9)


def test_integer_gamma_kernel_path_equals_general_power():
    t, lx, lv = random_leader(300, seed=7)
    obs = lx - 4.5 - 20.0
    gam = np.array([1.0, 2.0, 3.0, 4.0])
    base = {f: np.full(4, getattr(P, f)) for f in ("a", "b", "s0", "v0", "T")}
    base["delta"] = np.full(4, 0.7)
    args = (t[None], lx[None], lv[None], [4.5], obs[None], [lx[0] - 24.5], [10.0])
    exact, _, _ = batch_gap_sse("idmts", dict(base, gamma=gam), *args)
    # a gamma off the integers by 1e-12 takes the general exp/log path
    general, _, _ = batch_gap_sse("idmts", dict(base, gamma=gam + 1e-12), *args)
    np.testing.assert_allclose(exact, general, rtol=1e-8)
    assert len(set(np.round(exact[0], 6))) == 4  # the four gammas do differ


def test_stale_numba_cache_is_dropped(tmp_path, monkeypatch):
    from idmts_env import _numba_cache

    (tmp_path / "models").mkdir()
    (tmp_path / "sim").mkdir()
    for rel in _numba_cache._SOURCES:
        (tmp_path / rel).write_text("x = 1\n")
    stale = tmp_path / "sim" / "__pycache__" / "follow._follow_kernel-1.py311.nbi"
    stale.parent.mkdir()
    stale.write_text("old")
    monkeypatch.setattr(_numba_cache, "_ROOT", tmp_path)
    monkeypatch.setattr(_numba_cache, "_STAMP", tmp_path / "__pycache__" / "stamp")
    _numba_cache.refresh()
    assert not stale.exists()
    stale.write_text("fresh")  # same sources: kept
    _numba_cache.refresh()
    assert stale.exists()
    (tmp_path / "models" / "laws.py").write_text("x = 2\n")  # the law changed: dropped
    _numba_cache.refresh()
    assert not stale.exists()
