"""Sobol indices of the calibration objective (``idmts_env.calibration.uncertainty.sensitivity``)
and the ``idmts sensitivity`` command.

The estimator is checked on functions with closed-form indices: the Ishigami function
(Ishigami & Homma 1990; a = 7, b = 0.1, inputs uniform on [-pi, pi]) and a sum of a uniform
integer and a uniform real input. On a synthetic pair the objective must have no total index
for delta where BAR never acts (checked by simulating the sampled drivers), and the objective
itself must equal an independent re-simulation.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest

from conftest import oscillating_leader
from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.pipeline import split_index
from idmts_env.calibration.uncertainty.sensitivity import (
    AGGREGATE_COLUMNS,
    SOBOL_COLUMNS,
    aggregate,
    objective_function,
    objective_sobol,
    parameter_space,
    sobol_indices,
)
from idmts_env.cli import main
from idmts_env.models import BAR, DriverParams
from idmts_env.sim import follow_leader


def ishigami_indices(a=7.0, b=0.1):
    """Closed-form first-order and total indices of the Ishigami function."""
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_ishigami_matches_closed_form():
    def f(X, a=7.0, b=0.1):
        return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])

    s1, st = ishigami_indices()
    assert np.allclose(s1, [0.3139, 0.4424, 0.0], atol=1e-4)       # published values
    assert np.allclose(st, [0.5576, 0.4424, 0.2437], atol=1e-4)
    r = sobol_indices(f, np.array([[-np.pi, np.pi]] * 3), ("x1", "x2", "x3"), 4096, seed=3,
                      num_resamples=200, block=5000)        # blocks split the sample
    assert r.n_evals == 4096 * 5
    assert np.allclose(r.S1[0], s1, atol=0.04) and np.allclose(r.ST[0], st, atol=0.04)
    # the bootstrap half-widths are of the size of the error: the truth within 2 of them
    assert np.all(np.abs(r.S1[0] - s1) < 2 * r.S1_conf[0] + 0.01)
    assert np.all(np.abs(r.ST[0] - st) < 2 * r.ST_conf[0] + 0.01)
    assert np.all((r.S1_conf[0] > 0.003) & (r.S1_conf[0] < 0.08))


def test_several_outputs_and_integer_inputs():
    # y1 = k + u, k uniform on {1, 2, 3, 4} (variance 15/12), u uniform on [0, 3] (9/12):
    # S1 = ST = (15/24, 9/24); y2 = u alone: (0, 1). With rounding of [1, 4] (the end
    # categories at half weight) k's share would be 0.55 instead of 0.625.
    def f(X):
        return np.stack([X[:, 0] + X[:, 1], X[:, 1]])

    r = sobol_indices(f, np.array([[1.0, 4.0], [0.0, 3.0]]), ("k", "u"), 4096,
                      integer=np.array([True, False]), num_resamples=100)
    assert r.S1.shape == (2, 2)
    assert np.allclose(r.S1[0], [15 / 24, 9 / 24], atol=0.03)
    assert np.allclose(r.ST[0], [15 / 24, 9 / 24], atol=0.03)
    assert np.allclose(r.ST[1], [0.0, 1.0], atol=0.02)
    assert np.allclose(r.y_mean, [2.5 + 1.5, 1.5], atol=0.02)


def test_bad_input_is_named():
    def f(X):
        return X[:, 0]

    bd = np.array([[0.0, 1.0]])
    with pytest.raises(ValueError, match="power of 2.*1000"):
        sobol_indices(f, bd, ("x",), 1000)
    with pytest.raises(ValueError, match="lower < upper.*'x'"):
        sobol_indices(f, np.array([[1.0, 1.0]]), ("x",), 64)
    with pytest.raises(ValueError, match="shape"):
        sobol_indices(f, bd, ("x", "y"), 64)
    with pytest.raises(ValueError, match="non-finite"):
        sobol_indices(lambda X: np.full(len(X), np.nan), bd, ("x",), 64)
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['tau'\].*IDM\+"):
        parameter_space("idm+", fixed={"tau": 1.0})
    with pytest.raises(ValueError, match="unknown parameter.*'delta'"):
        parameter_space("idm+", bounds={"delta": (0.0, 0.5)})
    with pytest.raises(ValueError, match="both fixed and given bounds"):
        parameter_space("idmts", fixed={"T": 1.0}, bounds={"T": (0.5, 1.0)})
    with pytest.raises(ValueError, match="bounds of T"):
        parameter_space("idmts", bounds={"T": (2.0, 1.0)})


def synthetic_pair(p, seed=3):
    t, lx, lv = oscillating_leader(seed)
    tr = follow_leader("idmts", p, t, lx, lv, 4.5, lx[0] - 4.5 - 12.0, lv[0])
    df = pd.DataFrame(dict(pair_id=0, t=t, leader_x=lx, leader_v=lv, leader_length=4.5,
                           follower_x=tr.x, follower_v=tr.v, spacing=tr.gap + 0.2))
    return load_pairs(frame=df), (t, lx, lv)


# a space where BAR never acts: long standstill gaps and short time gaps, gamma 4
FIXED = {"v0": 30.0, "gamma": 4.0}
BOUNDS = {"a": (1.0, 3.0), "b": (1.0, 3.0), "s0": (6.0, 10.0), "T": (0.2, 0.6),
          "delta": (0.0, 0.5)}


def test_objective_equals_an_independent_simulation():
    p = DriverParams(a=1.5, b=2.0, s0=8.0, v0=30.0, T=0.4, delta=0.2, gamma=4.0)
    batch, (t, lx, lv) = synthetic_pair(p)
    space = parameter_space("idmts", FIXED, BOUNDS)
    assert space.names == ("a", "b", "s0", "T", "delta")
    f = objective_function(batch, space)
    Z = np.array([[1.5, 2.0, 8.0, 0.4, 0.2], [2.5, 1.2, 6.5, 0.55, 0.4]])
    got = f(Z)
    assert got.shape == (1, 2)
    k = split_index(batch.n)[0]
    for i, z in enumerate(Z):
        q = DriverParams(**dict(zip(space.names, z, strict=True)), **FIXED)
        tr = follow_leader("idmts", q, t[:k], lx[:k], lv[:k], 4.5, lx[0] - 4.5 - 12.0, lv[0])
        want = np.sqrt(np.mean((tr.gap - batch.gap[0, :k]) ** 2))
        assert got[0, i] == pytest.approx(want, rel=1e-9)
    assert got[0, 0] == pytest.approx(0.2, rel=1e-9)        # the truth: the offset only
    assert np.log(got) == pytest.approx(objective_function(batch, space, transform="log")(Z))


def test_delta_has_no_influence_where_bar_never_acts():
    p = DriverParams(a=1.5, b=2.0, s0=8.0, v0=30.0, T=0.4, delta=0.2, gamma=4.0)
    batch, (t, lx, lv) = synthetic_pair(p)
    # independently: no sampled driver of this space ever brakes in BAR behind this leader
    rng = np.random.default_rng(0)
    K = 500
    draw = {k: rng.uniform(lo, hi, K) for k, (lo, hi) in BOUNDS.items()}
    tr = follow_leader("idmts", DriverParams(**draw, **{k: np.full(K, v)
                                                        for k, v in FIXED.items()}),
                       t, lx, lv, 4.5, lx[0] - 4.5 - 12.0, lv[0])
    assert not np.any(tr.regime == BAR)
    df = objective_sobol(batch, "idmts", 512, fixed=FIXED, bounds=BOUNDS, num_resamples=100)
    assert list(df.columns) == list(SOBOL_COLUMNS) and len(df) == 5
    st = df.set_index("param")["ST"]
    assert abs(st["delta"]) < 1e-9 and abs(df.set_index("param")["S1"]["delta"]) < 1e-9
    assert st["a"] > 0.5 and st["s0"] > 0.05 and st["T"] > 0.01     # the others matter
    # over the full Table 2 bounds BAR acts for most drivers, and delta matters
    full = objective_sobol(batch, "idmts", 256, num_resamples=100).set_index("param")
    assert full.loc["delta", "ST"] > 0.05
    agg = aggregate(pd.concat([df.assign(pair_id=0), df.assign(pair_id=1)]))
    assert list(agg.columns) == list(AGGREGATE_COLUMNS)
    assert agg.set_index("param").loc["a", "ST_mean"] == pytest.approx(st["a"])
    assert agg.set_index("param").loc["a", "ST_half"] == pytest.approx(0.0, abs=1e-12)


def test_command_writes_results_and_names_bad_input(tmp_path, capsys):
    out = tmp_path / "sens"
    rc = main(["sensitivity", "--limit", "2", "--models", "idm+", "--n", "64", "--resamples",
               "50", "--out", str(out)])
    assert rc == 0
    ind = pd.read_csv(out / "indices.csv")
    assert len(ind) == 2 * 5 and set(ind.param) == {"a", "b", "s0", "v0", "T"}
    assert (out / "sobol.png").stat().st_size > 1000
    run = json.loads((out / "run.json").read_text())
    assert run["n"] == 64 and run["pairs"] == 2
    assert "ST mean" in (out / "summary.md").read_text()
    before = (out / "indices.csv").read_text()
    capsys.readouterr()
    for argv, msg in ((["--n", "100"], "power of 2"), (["--fix", "tau=1"], "'tau'"),
                      (["--fix", "T"], "NAME=VALUE"), (["--bound", "T=1"], "LO:HI"),
                      (["--data", str(tmp_path / "none.csv")], "none.csv: no such file"),
                      (["--models", "gipps"], "gipps")):
        assert main(["sensitivity", "--limit", "2", "--out", str(out)] + argv) == 2
        assert msg in capsys.readouterr().err
    assert (out / "indices.csv").read_text() == before          # nothing written is lost
