"""Driver populations: YAML layout, truncation, distributions, validation."""

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from idmts_env.models import KMH, TABLE2_BOUNDS
from idmts_env.population import DriverPopulation

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "populations"
SHIPPED = sorted(p.stem for p in CONFIGS.glob("*.yaml"))

BASE = {
    "name": "t", "model": "idmts", "source": "test",
    "parameters": {"a": 1.0, "b": 1.5, "s0": 2.0, "v0": 30.0, "T": 1.2, "delta": 0.5,
                   "gamma": 3},
}


def _with(**params):
    d = {**BASE, "parameters": {**BASE["parameters"], **params}}
    return DriverPopulation.from_dict(d)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_populations_sample_within_bounds(name):
    pop = DriverPopulation.from_yaml(name)
    assert pop.source and pop.model in ("idm+", "idmts")
    p = pop.sample(2000, np.random.default_rng(0))
    assert p.shape == (2000,)
    for f, (lo, hi) in pop.bounds.items():
        x = np.asarray(getattr(p, f))
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12), f


def test_shipped_names_cover_paper_tables():
    for name in ("simulator_normal_idmts", "simulator_normal_idmplus",
                 "simulator_distracted_idmts", "simulator_distracted_idmplus", "ngsim_i80",
                 "ngsim_i80_idmplus"):
        assert name in SHIPPED


@pytest.mark.parametrize("name,std", [("simulator_normal_idmts", 0.92),
                                      ("simulator_distracted_idmts", 0.98),
                                      ("ngsim_i80", 1.06)])
def test_gamma_mode_three_and_std_close_to_paper(name, std):
    p = DriverPopulation.from_yaml(name).sample(20000, np.random.default_rng(1))
    g = np.asarray(p.gamma)
    counts = np.bincount(g.astype(int), minlength=5)[1:]
    assert np.argmax(counts) + 1 == 3
    assert abs(g.std() - std) < 0.06


def test_kmh_conversion_and_table2_truncation():
    pop = DriverPopulation.from_yaml("simulator_normal_idmts")
    p = pop.sample(5000, np.random.default_rng(2))
    v0 = np.asarray(p.v0)
    # Table 3: v0 in [33.93, 108] km/h
    assert v0.min() >= 33.93 * KMH - 1e-9 and v0.max() <= 108.0 * KMH + 1e-9
    assert np.asarray(p.a).max() <= TABLE2_BOUNDS["a"][1]


def test_truncnorm_matches_scipy():
    """loc/scale: the sampler's truncated normal equals scipy's truncnorm (independent)."""
    pop = _with(a={"dist": "truncnorm", "loc": 2.0, "scale": 1.0, "min": 1.0, "max": 3.5})
    x = np.asarray(pop.sample(20000, np.random.default_rng(3)).a)
    ref = stats.truncnorm((1.0 - 2.0) / 1.0, (3.5 - 2.0) / 1.0, loc=2.0, scale=1.0)
    assert stats.kstest(x, ref.cdf).pvalue > 1e-3
    assert abs(x.mean() - ref.mean()) < 0.02


@pytest.mark.parametrize("mean,std", [(2.0, 0.6), (3.5, 0.35), (1.0, 0.4)])
def test_truncnorm_mean_and_std_are_the_moments_of_the_draws(mean, std):
    """mean/std state the truncated distribution's moments: the draws have them (within 4
    standard errors), also where the mass piles up at a bound."""
    pop = _with(a={"dist": "truncnorm", "mean": mean, "std": std, "min": 0.5, "max": 4.0})
    n = 200_000
    x = np.asarray(pop.sample(n, np.random.default_rng(4)).a)
    assert x.min() >= 0.5 and x.max() <= 4.0
    assert abs(x.mean() - mean) < 4 * std / np.sqrt(n)
    assert abs(x.std() - std) < 4 * std / np.sqrt(2 * n)
    # and scipy agrees with the solved location and scale
    spec = pop.to_dict()["parameters"]["a"]
    ref = stats.truncnorm((0.5 - spec["loc"]) / spec["scale"], (4.0 - spec["loc"]) /
                          spec["scale"], loc=spec["loc"], scale=spec["scale"])
    assert ref.mean() == pytest.approx(mean, abs=1e-6) and ref.std() == pytest.approx(std,
                                                                                      abs=1e-6)


def test_unreachable_truncnorm_moments_name_the_field_and_the_limit():
    # the paper's Table 5 a: std 1.15 on [0.72, 4.0] exceeds the uniform's 0.947
    with pytest.raises(ValueError, match=r"parameters\.a.*at most 0\.94"):
        _with(a={"dist": "truncnorm", "mean": 2.31, "std": 1.15, "min": 0.72, "max": 4.0})
    with pytest.raises(ValueError, match="either mean and std"):
        _with(a={"dist": "truncnorm", "mean": 2.0, "scale": 1.0})


def test_empirical_jitter_stays_in_bounds_and_keeps_categories():
    rows = [{"a": 1.0, "b": 1.5, "s0": 2.0, "v0": 30.0, "T": 1.2, "delta": 0.89, "gamma": 3},
            {"a": 3.9, "b": 2.5, "s0": 1.1, "v0": 25.0, "T": 0.3, "delta": 0.0, "gamma": 1}]
    pop = DriverPopulation.from_dict({"name": "j", "model": "idmts", "source": "t",
                                      "dist": "empirical", "samples": rows, "jitter": 0.05})
    p = pop.sample(5000, np.random.default_rng(0))
    for f, (lo, hi) in TABLE2_BOUNDS.items():
        x = np.asarray(getattr(p, f))
        assert np.all((x >= lo) & (x <= hi)), f
    assert set(np.unique(p.gamma)) == {1.0, 3.0}
    assert 0.0 < np.std(np.asarray(p.a)[np.asarray(p.gamma) == 3]) < 0.3
    with pytest.raises(ValueError, match="jitter"):
        DriverPopulation.from_dict({**BASE, "jitter": 0.1})


def test_truncation_to_table2_bounds_even_if_spec_is_wider():
    pop = _with(a={"dist": "uniform", "min": 0.0, "max": 10.0})
    x = np.asarray(pop.sample(1000, np.random.default_rng(0)).a)
    assert x.min() >= 0.5 and x.max() <= 4.0


def test_lognormal_moments():
    pop = _with(T={"dist": "lognormal", "mean": 1.2, "std": 0.3})
    x = np.asarray(pop.sample(40000, np.random.default_rng(4)).T)
    assert abs(x.mean() - 1.2) < 0.01 and abs(x.std() - 0.3) < 0.01


def test_reproducible_for_a_seed():
    pop = DriverPopulation.from_yaml("ngsim_i80")
    a = pop.sample(10, np.random.default_rng(7))
    b = pop.sample(10, np.random.default_rng(7))
    assert np.array_equal(a.v0, b.v0) and np.array_equal(a.gamma, b.gamma)


def test_empirical_bootstrap_and_yaml_roundtrip(tmp_path):
    rows = [{"a": 1.0 + i * 0.1, "b": 2.0, "s0": 2.0, "v0": 25.0, "T": 1.0 + 0.05 * i,
             "delta": 0.1 * i, "gamma": 3.0} for i in range(5)]
    pop = DriverPopulation.from_dict({"name": "cal", "model": "idmts", "source": "fit",
                                      "dist": "empirical", "samples": rows})
    p = pop.sample(500, np.random.default_rng(0))
    a, T = np.asarray(p.a), np.asarray(p.T)
    # the bootstrap keeps rows together: T is a function of a
    assert np.allclose(T, 1.0 + 0.5 * (a - 1.0))
    assert set(np.round(a, 6)) <= {round(1.0 + i * 0.1, 6) for i in range(5)}
    path = pop.to_yaml(tmp_path / "population_idmts.yaml")
    again = DriverPopulation.from_yaml(path)
    q = again.sample(500, np.random.default_rng(0))
    assert np.array_equal(q.a, p.a)


def test_parametric_yaml_roundtrip(tmp_path):
    pop = DriverPopulation.from_yaml("ngsim_i80")
    again = DriverPopulation.from_yaml(pop.to_yaml(tmp_path / "x.yaml"))
    a = pop.sample(50, np.random.default_rng(5))
    b = again.sample(50, np.random.default_rng(5))
    for f in ("a", "b", "s0", "v0", "T", "delta", "gamma"):
        assert np.allclose(getattr(a, f), getattr(b, f)), f


def test_correlation_copula():
    d = {**BASE, "parameters": {**BASE["parameters"],
                                "a": {"dist": "uniform", "min": 0.5, "max": 4.0},
                                "b": {"dist": "uniform", "min": 0.5, "max": 4.5}},
         "correlation": {"fields": ["a", "b"], "matrix": [[1.0, 0.8], [0.8, 1.0]]}}
    p = DriverPopulation.from_dict(d).sample(5000, np.random.default_rng(0))
    rho = stats.spearmanr(p.a, p.b).statistic
    # Spearman rho of a Gaussian copula: 6/pi asin(r/2)
    assert abs(rho - 6 / np.pi * np.arcsin(0.4)) < 0.03


@pytest.mark.parametrize("bad,word", [
    ({"paramters": {}}, "paramters"),
    ({"parameters": {**BASE["parameters"], "tau": 1.0}}, "tau"),
    ({"parameters": {**BASE["parameters"], "a": {"dist": "beta", "x": 1}}}, "parameters.a"),
    ({"parameters": {**BASE["parameters"], "a": {"dist": "truncnorm", "mean": 1}}}, "std"),
    ({"parameters": {**BASE["parameters"], "a": {"dist": "uniform", "min": 1, "max": 2,
                                                   "mode": 1}}}, "mode"),
    ({"parameters": {**BASE["parameters"], "gamma": {"dist": "categorical", "values": [1, 2],
                                                       "probs": [0.5, 0.6]}}}, "gamma"),
    ({"parameters": {k: v for k, v in BASE["parameters"].items() if k != "delta"}}, "delta"),
    ({"model": "idm"}, "model"),
    ({"units": {"v0": "mph"}}, "units.v0"),
    ({"dist": "empirical"}, "samples"),
])
def test_bad_populations_name_the_key(bad, word):
    with pytest.raises(ValueError, match=word.replace(".", r"\.")):
        DriverPopulation.from_dict({**BASE, **bad})


def test_unknown_name_lists_known():
    with pytest.raises(FileNotFoundError, match="ngsim_i80"):
        DriverPopulation.from_yaml("no_such_population")
