"""Intervals of idmts_env.stats: Student-t over seeds, a crossed design, Wilson, median order
statistics."""

import math

import numpy as np
import pytest

from idmts_env.stats import crossed_interval, format_interval, t_interval


def test_t_interval_matches_the_printed_t_quantile():
    # x = 1, 2, 3: mean 2, sd 1; t_{0.975, 2} = 4.302653 (statistical tables)
    mean, half = t_interval([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert half == pytest.approx(4.302653 / math.sqrt(3.0), rel=1e-6)


def test_t_interval_covers_the_mean_at_its_level():
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(2000):
        m, h = t_interval(rng.normal(1.0, 2.0, 5), 0.9)
        hits += abs(m - 1.0) <= h
    assert 0.88 <= hits / 2000 <= 0.92


def test_degenerate_inputs_and_format():
    assert math.isnan(t_interval([4.0])[1])
    assert all(math.isnan(v) for v in t_interval([]))
    assert t_interval([1.0, math.nan, 3.0])[0] == 2.0
    assert format_interval([1.0, 2.0, 3.0]) == "2.00 ± 2.48"
    assert format_interval([5.0], digits=1) == "5.0"
    assert format_interval([]) == "n/a"
    with pytest.raises(ValueError, match="level"):
        t_interval([1.0, 2.0], level=1.5)


def test_per_seed_and_seed_cell():
    from idmts_env.stats import per_seed, seed_cell

    eps = [{"x": 1.0, "c": 1}, {"x": 3.0, "c": 0}, {"x": math.nan, "c": 2}]
    assert per_seed(eps, "x") == 2.0
    assert per_seed(eps, "x", "min") == 1.0
    assert per_seed(eps, "c", "count") == 3.0
    with pytest.raises(ValueError, match="how"):
        per_seed(eps, "x", "max")
    assert seed_cell([3.0, 0.0, 1.0], "count", 0, 10) == "4/30 (seeds: 3,0,1)"
    assert seed_cell([2.0], "count", 0, 10) == "2/10"
    assert seed_cell([1.0, 2.0, 3.0], "mean", 2, 10) == "2.00 ± 2.48"
    assert seed_cell([1.0, math.inf], "min", 1, 10) == "1.0 to inf"


def test_crossed_interval_variance_and_coverage_by_simulation():
    # y[s, p] = a_s + b_p + e_sp with known variances: the mean's variance is
    # sa2 / S + sp2 / P + se2 / (S P); the estimate's square half-width / t^2 averages that plus
    # se2 / (S P), and the interval covers the true mean (0) at least at its level
    from scipy import stats

    rng = np.random.default_rng(3)
    n_s, n_p, sa, sp, se = 4, 30, 0.5, 1.0, 0.7
    var_est, hits, reps = [], 0, 3000
    for _ in range(reps):
        y = (rng.normal(0, sa, (n_s, 1)) + rng.normal(0, sp, (1, n_p))
             + rng.normal(0, se, (n_s, n_p)))
        m, h = crossed_interval(y)
        assert m == pytest.approx(y.mean())
        hits += abs(m) <= h
        ms_s = n_p * np.var(y.mean(axis=1), ddof=1)
        ms_p = n_s * np.var(y.mean(axis=0), ddof=1)
        dof = (ms_s + ms_p) ** 2 / (ms_s ** 2 / (n_s - 1) + ms_p ** 2 / (n_p - 1))
        var_est.append((h / stats.t.ppf(0.975, dof)) ** 2)
    expected = sa ** 2 / n_s + sp ** 2 / n_p + 2 * se ** 2 / (n_s * n_p)
    assert np.mean(var_est) == pytest.approx(expected, rel=0.05)
    assert hits / reps >= 0.93
    # where the units vary more than the seeds, an interval over the seeds alone (of their
    # means over the same units) misses the units' share of the variance
    seed_only = [t_interval(rng.normal(0, 3.0, n_p).mean() + rng.normal(0, sa, n_s))
                 for _ in range(500)]
    assert np.mean([abs(m) <= h for m, h in seed_only]) < 0.9


def test_crossed_interval_reduces_to_t_and_rejects_bad_input():
    y = np.array([[1.0, 3.0, 2.0, 7.0]])
    assert crossed_interval(y) == pytest.approx(t_interval(y.ravel()))
    assert crossed_interval(y.T) == pytest.approx(t_interval(y.ravel()))
    assert crossed_interval(np.ones((3, 4))) == (1.0, 0.0)
    for bad in (np.ones(3), np.zeros((0, 2)), np.array([[1.0, np.nan], [2.0, 3.0]])):
        with pytest.raises(ValueError, match="y "):
            crossed_interval(bad)
    with pytest.raises(ValueError, match="level"):
        crossed_interval(np.ones((2, 2)), level=1.5)
