"""Whale Optimization, differential evolution and the polish on functions with known optima."""

import numpy as np
import pytest

from idmts_env.calibration.optimise.baselines import differential_evolution
from idmts_env.calibration.optimise.polish import pattern_polish, polish
from idmts_env.calibration.optimise.problem import OptimizeResult
from idmts_env.calibration.optimise.woa import minimize, woa


def sphere(X):
    return (X**2).sum(-1)


def shifted_sphere(X):
    return ((X - 1.7) ** 2).sum(-1)


def rosenbrock(X):
    return (100.0 * (X[..., 1:] - X[..., :-1] ** 2) ** 2 + (1.0 - X[..., :-1]) ** 2).sum(-1)


def rastrigin(X):
    return 10.0 * X.shape[-1] + (X**2 - 10.0 * np.cos(2.0 * np.pi * X)).sum(-1)


def test_sphere_optimum_at_origin_and_elsewhere():
    r = woa(sphere, [(-5, 5)] * 5, n_pop=30, n_iter=100, seed=0)
    assert r.fun < 1e-10 and np.abs(r.x).max() < 1e-4
    # WOA leans towards the origin; a shifted optimum is harder for it (random search with the
    # same 9000 evaluations gets f ~ 1)
    r = woa(shifted_sphere, [(-5, 5)] * 5, n_pop=30, n_iter=300, seed=0)
    assert r.fun < 1e-2 and np.abs(r.x - 1.7).max() < 0.1
    assert r.n_evals == 30 * 300 and r.history.shape == (300,)
    assert np.all(np.diff(r.history) <= 0)          # elitist: best so far never worsens
    assert r.history[-1] == r.fun == pytest.approx(float(shifted_sphere(r.x)))


def test_rosenbrock_valley_with_polish():
    r = minimize(rosenbrock, [(-2, 2)] * 4, method="woa", n_pop=50, n_iter=200, seed=1)
    assert r.fun < 0.5                               # WOA alone reaches the valley
    rp = minimize(rosenbrock, [(-2, 2)] * 4, method="woa+polish", n_pop=50, n_iter=200, seed=1,
                  polish_method="Nelder-Mead", polish_maxfev=3000)
    assert rp.fun < 1e-6 and np.allclose(rp.x, 1.0, atol=1e-2)   # optimum (1, 1, 1, 1)
    assert rp.fun <= r.fun and rp.n_evals > r.n_evals


def test_rastrigin_multimodal():
    r = woa(rastrigin, [(-5.12, 5.12)] * 5, n_pop=60, n_iter=200, seed=3)
    assert r.fun < 1e-6 and np.abs(r.x).max() < 1e-3


def test_bounds_respected_and_optimum_on_bound():
    # minimum of sum(x) over [1, 3]^3 is at the lower corner
    seen = []

    def f(X):
        seen.append(X.copy())
        return X.sum(-1)

    r = woa(f, [(1, 3)] * 3, n_pop=20, n_iter=40, seed=0)
    allx = np.concatenate(seen)
    assert allx.min() >= 1.0 and allx.max() <= 3.0
    assert np.allclose(r.x, 1.0)


def test_seeded_reproducible_and_seed_matters():
    a = woa(rastrigin, [(-5, 5)] * 3, n_pop=10, n_iter=10, seed=42)
    b = woa(rastrigin, [(-5, 5)] * 3, n_pop=10, n_iter=10, seed=42)
    c = woa(rastrigin, [(-5, 5)] * 3, n_pop=10, n_iter=10, seed=43)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun
    assert not np.array_equal(a.x, c.x)


def test_batch_lockstep_equals_independent_runs():
    centres = np.array([[0.5, -1.0], [2.0, 2.0], [-3.0, 1.0]])
    calls = []

    def fb(X, index=None):
        calls.append(X.shape)
        c = centres if index is None else centres[index]
        return ((X - c[:, None, :]) ** 2).sum(-1)

    seeds = [np.random.SeedSequence(7, spawn_key=(i,)) for i in range(3)]
    rb = woa(fb, [(-5, 5)] * 2, n_pop=15, n_iter=60, seed=seeds, batch=3, greedy=True)
    assert all(s[:2] == (3, 15) for s in calls)      # one call per iteration for all problems
    assert len(calls) == 60
    for i in range(3):
        ri = woa(lambda X, i=i: ((X - centres[i]) ** 2).sum(-1), [(-5, 5)] * 2, n_pop=15,
                 n_iter=60, seed=np.random.SeedSequence(7, spawn_key=(i,)), greedy=True)
        assert np.array_equal(rb.x[i], ri.x) and rb.fun[i] == ri.fun
        assert np.allclose(rb.x[i], centres[i], atol=2e-2)


def test_integer_dimension_categorical():
    # optimum of (g - 2.6)^2 + (x - 0.3)^2 with g integer in {1..4} is g = 3
    def f(X):
        assert np.all(X[..., 0] == np.rint(X[..., 0]))
        assert X[..., 0].min() >= 1 and X[..., 0].max() <= 4
        return (X[..., 0] - 2.6) ** 2 + (X[..., 1] - 0.3) ** 2

    r = woa(f, [(1, 4), (-1, 1)], integer=[True, False], n_pop=20, n_iter=60, seed=0)
    assert r.x[0] == 3 and abs(r.x[1] - 0.3) < 1e-3
    assert r.starts_fun.shape == (1, 1 + 4)          # the island best, then one per level
    assert r.starts_fun[0, 1 + 2] == pytest.approx(r.fun)   # level 3 holds the best
    assert r.starts_fun[0, 1 + 1] == pytest.approx(0.36, abs=1e-4)  # best at g = 2: 0.6^2


def test_polish_multistart_over_levels_finds_other_category():
    # a deceptive objective: category 1 is easy to find, category 4 is better but narrow
    def f(X):
        g, x = X[..., 0], X[..., 1]
        return np.where(g == 4, 0.5 + 50 * (x - 0.77) ** 2, 1.0 + (x + 0.2) ** 2)

    r = woa(f, [(1, 4), (-1, 1)], integer=[True, False], n_pop=8, n_iter=3, seed=5)
    rp = polish(f, r, [(1, 4), (-1, 1)], integer=[True, False])
    assert rp.x[0] == 4 and rp.fun == pytest.approx(0.5, abs=1e-6)
    assert abs(rp.x[1] - 0.77) < 1e-3


def test_differential_evolution_baseline_same_interface():
    r = differential_evolution(shifted_sphere, [(-5, 5)] * 3, n_pop=30, n_iter=100, seed=0)
    assert r.fun < 1e-6 and r.x.shape == (3,) and r.history.shape == (100,)
    assert r.method == "de" and 0 < r.n_evals <= 30 * 100 + 60
    r = differential_evolution(lambda X: (X[..., 0] - 2.6) ** 2 + X[..., 1] ** 2,
                               [(1, 4), (-1, 1)], integer=[True, False], n_pop=20, n_iter=50,
                               seed=0)
    assert r.x[0] == 3 and abs(r.x[1]) < 1e-3


def test_nonfinite_objective_values_are_worst():
    def f(X):
        out = (X**2).sum(-1)
        return np.where(X[..., 0] < 0, np.nan, out)

    r = woa(f, [(-1, 1)] * 2, n_pop=20, n_iter=30, seed=0)
    assert np.isfinite(r.fun) and r.x[0] >= 0


def test_bad_bounds_and_method():
    with pytest.raises(ValueError, match="bounds"):
        woa(sphere, [(1, 0)], n_pop=5, n_iter=2)
    with pytest.raises(ValueError, match="method"):
        minimize(sphere, [(0, 1)], method="pso")


def test_greedy_and_islands_variants():
    # per-whale elitism converges much further on an off-origin optimum (same budget)
    plain = [woa(lambda X: ((X - 2.0) ** 2).sum(-1), [(-5, 5)] * 2, n_pop=15, n_iter=60,
                 seed=s).fun for s in range(5)]
    greedy = [woa(lambda X: ((X - 2.0) ** 2).sum(-1), [(-5, 5)] * 2, n_pop=15, n_iter=60,
                  seed=s, greedy=True).fun for s in range(5)]
    assert np.median(greedy) < 1e-5 and np.median(greedy) < np.median(plain)
    # islands: four pods, each with its own best, on a function with two basins
    r = woa(rastrigin, [(-5.12, 5.12)] * 2, n_pop=40, n_iter=60, seed=0, islands=4)
    assert r.starts_x.shape == (1, 4, 2) and r.n_evals == 40 * 60
    assert r.fun == pytest.approx(r.starts_fun.min())
    with pytest.raises(ValueError, match="islands"):
        woa(sphere, [(0, 1)], n_pop=10, n_iter=2, islands=3)


def _rotated_quadratics():
    # three problems: ill-conditioned (1:100) rotated quadratics with known optima, one
    # optimum on the bound x0 = 1 (the unconstrained one lies outside the box)
    rng = np.random.default_rng(0)
    Q = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    A = Q @ np.diag([1.0, 10.0, 100.0]) @ Q.T
    centres = np.array([[0.3, -0.4, 0.2], [-0.7, 0.5, 0.1], [1.3, 0.0, 0.0]])

    def fb(X, index=None):
        c = centres if index is None else centres[index]
        Z = X - c[:, None, :]
        return np.einsum("bki,ij,bkj->bk", Z, A, Z)

    return fb, centres, A


def test_pattern_polish_lockstep_equals_per_problem_and_reaches_optimum():

    fb, centres, A = _rotated_quadratics()
    bounds = [(-1.0, 1.0)] * 3
    x0 = np.array([[0.9, 0.9, -0.9], [0.0, -0.8, 0.8], [-0.5, 0.5, 0.5]])
    start = OptimizeResult(x=x0, fun=fb(x0[:, None, :])[:, 0], history=np.zeros((3, 1)),
                           n_evals=np.zeros(3, int), method="start")
    calls = []

    def counted(X, index=None):
        calls.append(X.shape[0])
        return fb(X, index)

    rb = pattern_polish(counted, start, bounds, batch=3, maxfev=3000, min_step=1e-7,
                        finish_maxfev=600, kicks=1, seed=[1, 2, 3])
    assert max(calls) == 3                       # all problems in one call per iteration
    # the optimum of problem 2 on the box: minimise over x0 = 1 (a 2-D quadratic, closed form)
    c = centres[2]
    y = c[1:] - np.linalg.solve(A[1:, 1:], A[1:, 0] * (1.0 - c[0]))
    want = np.array([centres[0], centres[1], np.r_[1.0, y]])
    assert np.allclose(rb.x, want, atol=1e-4)
    for i in range(3):
        single = OptimizeResult(x=x0[i], fun=float(start.fun[i]), history=np.zeros(1),
                                n_evals=0, method="start")
        ri = pattern_polish(lambda X, i=i: fb(X[None], index=[i])[0], single, bounds,
                            maxfev=3000, min_step=1e-7, finish_maxfev=600, kicks=1,
                            seed=[1, 2, 3][i])
        assert np.array_equal(ri.x, rb.x[i]) and ri.fun == rb.fun[i]
        assert ri.n_evals == rb.n_evals[i]       # padding in the batch is not counted


def test_bfgs_finish_beats_compass_alone_in_a_narrow_valley():

    fb, centres, _ = _rotated_quadratics()
    x0 = np.zeros((3, 3))
    start = OptimizeResult(x=x0, fun=fb(x0[:, None, :])[:, 0], history=np.zeros((3, 1)),
                           n_evals=np.zeros(3, int), method="start")
    compass = pattern_polish(fb, start, [(-1.0, 1.0)] * 3, batch=3, maxfev=300)
    both = pattern_polish(fb, start, [(-1.0, 1.0)] * 3, batch=3, maxfev=150,
                          finish_maxfev=150)
    assert np.all(both.fun[:2] < 1e-8) and np.all(compass.fun[:2] > 1e-3)
    assert both.fun[2] == pytest.approx(compass.fun[2], rel=1e-6)   # on the bound: both reach it
    assert np.all(both.n_evals <= 300 + 2)
