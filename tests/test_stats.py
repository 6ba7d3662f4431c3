"""Intervals of idmts_env.stats: Student-t over seeds, Wilson, median order statistics."""

import math

import numpy as np
import pytest

from idmts_env.stats import format_interval, t_interval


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
