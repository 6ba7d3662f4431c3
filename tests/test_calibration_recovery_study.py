"""The synthetic recovery study (``idmts_env.calibration.uncertainty.recovery``) and
``idmts recovery``.

Checked against independent derivations: the AR(1) noise against its stated moments; the
synthetic gaps against a re-simulation of each true driver; the coverage, Wilson and median
interval routines against closed forms and a case with known coverage (90 % intervals of a
Gaussian mean); and, with tiny noise on real leaders, the identified IDM+ parameters against
the truth.
"""

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest

from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.pipeline import bounds_for, model_fields
from idmts_env.calibration.settings import CalibrationSettings
from idmts_env.calibration.uncertainty.recovery import (
    RECOVERY_COLUMNS,
    SUMMARY_COLUMNS,
    ar1_noise,
    covered,
    draw_parameters,
    recovery_study,
    summarize,
    summary_markdown,
    synthetic_pairs,
)
from idmts_env.cli import main
from idmts_env.models import DriverParams
from idmts_env.sim import follow_leader
from idmts_env.stats import median_interval, wilson_interval

FAST = CalibrationSettings(pop=60, iters=30, islands=4, polish_maxfev=400, polish_finish=600,
                           profile_points=9, profile_maxfev=100, profile_finish=200)


def test_ar1_noise_has_the_stated_moments():
    e = ar1_noise(np.random.default_rng(1), (400, 3000), 0.3, 0.9)
    assert e.std() == pytest.approx(0.3, rel=0.03)
    assert e[:, 0].std() == pytest.approx(0.3, rel=0.1)          # stationary from the start
    r1 = np.mean(e[:, 1:] * e[:, :-1]) / np.mean(e * e)
    assert r1 == pytest.approx(0.9, abs=0.01)
    r5 = np.mean(e[:, 5:] * e[:, :-5]) / np.mean(e * e)
    assert r5 == pytest.approx(0.9**5, abs=0.02)                 # AR(1): r_k = r1^k
    assert np.all(ar1_noise(np.random.default_rng(1), (2, 5), 0.0, 0.5) == 0)
    with pytest.raises(ValueError, match="r1.*\\[0, 1\\)"):
        ar1_noise(np.random.default_rng(1), (2, 5), 0.3, 1.0)
    with pytest.raises(ValueError, match="sd must be >= 0"):
        ar1_noise(np.random.default_rng(1), (2, 5), -0.1, 0.5)


def test_draws_cover_the_bounds_and_gamma_categories():
    X = draw_parameters("idmts", 4000, np.random.default_rng(2))
    bd = bounds_for("idmts")
    assert np.all((X >= bd[:, 0]) & (X <= bd[:, 1]))
    j = model_fields("idmts").index("gamma")
    levels, counts = np.unique(X[:, j], return_counts=True)
    assert list(levels) == [1.0, 2.0, 3.0, 4.0] and counts.min() > 900   # uniform categories
    a = X[:, model_fields("idmts").index("a")]
    assert a.mean() == pytest.approx(bd[0].mean(), abs=0.06)
    with pytest.raises(ValueError, match="gamma 'categorical' or 'continuous'"):
        draw_parameters("idmts", 3, np.random.default_rng(0), CalibrationSettings(gamma="fixed"))


def test_synthetic_gaps_are_the_true_drivers_behind_the_real_leaders():
    leaders = load_pairs(None, limit=3)
    batch, X, info = synthetic_pairs(leaders, "idmts", 0.0, 0.5, np.random.default_rng(4))
    assert list(info.columns) == ["pair_id", "bar_share", "switches", "draws"]
    assert np.array_equal(batch.leader_x, leaders.leader_x, equal_nan=True)
    for i in range(len(leaders)):
        n = leaders.n[i]
        p = DriverParams(**dict(zip(model_fields("idmts"), X[i], strict=True)))
        tr = follow_leader("idmts", p, leaders.t[i, :n], leaders.leader_x[i, :n],
                           leaders.leader_v[i, :n], leaders.leader_length[i],
                           leaders.follower_x[i, 0], leaders.follower_v[i, 0])
        assert np.allclose(batch.gap[i, :n], tr.gap, atol=1e-9)
        assert tr.gap.min() > 0 and np.all(np.isnan(batch.gap[i, n:]))
    noisy, X2, _ = synthetic_pairs(leaders, "idmts", 0.3, 0.9, np.random.default_rng(4))
    assert np.array_equal(X, X2)                     # the draws come before the noise
    e = (noisy.gap - batch.gap)[~np.isnan(batch.gap)]
    assert e.std() == pytest.approx(0.3, rel=0.35)


def test_a_follower_that_always_collides_is_named():
    leaders = load_pairs(None, limit=1)
    n = leaders.n[0]
    # a leader that reverses into the follower: every driver collides
    back = leaders.follower_x[0, 0] + 6.0 - 2.0 * np.arange(n)
    bad = dataclasses.replace(leaders, leader_x=back[None, :].copy())
    with pytest.raises(ValueError, match=r"collides for 3 parameter draws"):
        synthetic_pairs(bad, "idm+", 0.1, 0.5, np.random.default_rng(0), max_tries=3)


def test_coverage_routines_against_known_answers():
    # Wilson intervals: closed forms for 0/10 (upper end z^2 / (n + z^2)) and 5/10
    z2 = 1.959963984540054**2
    assert wilson_interval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)))
    assert wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    # median interval: for n = 10 the 95 % interval is (x_(2), x_(9)) (binomial tables)
    med, lo, hi = median_interval(np.arange(10.0) + 1)
    assert (med, lo, hi) == (5.5, 2.0, 9.0)
    # covered: ends inclusive, NaN never covers, categories decide for gamma
    assert list(covered(np.array([1.0, 2.0, 3.0, 2.0]), np.array([1.0, np.nan, 0.0, 1.0]),
                        np.array([2.0, 5.0, 2.9, 4.0]), np.array(["", "", "", "1;3"]))) \
        == [True, False, False, False]
    # known coverage: 90 % intervals of a Gaussian mean (known sd) cover 90 % of the time
    rng = np.random.default_rng(5)
    R, n, mu, sd = 4000, 20, 1.3, 2.0
    m = rng.normal(mu, sd, (R, n)).mean(axis=1)
    half = 1.6448536269514722 * sd / math.sqrt(n)
    rows = pd.DataFrame({"model": "idm+", "param": "a", "truth": mu, "estimate": m,
                         "lo": m - half, "hi": m + half, "categories": "",
                         "identified": np.arange(R) % 4 != 0,           # 3000 identified
                         "rel_error": np.abs(m - mu)})
    rows["covered"] = covered(rows.truth, rows.lo, rows.hi, rows.categories)
    rows.loc[~rows.identified, "covered"] = False        # unidentified ones do not count
    s = summarize(rows).iloc[0]
    assert list(summarize(rows).columns) == list(SUMMARY_COLUMNS)
    assert s.n_identified == 3000 and s.identified == pytest.approx(0.75)
    assert s.coverage == pytest.approx(0.90, abs=0.017)          # binomial sd 0.55 %
    assert s.cov_lo < 0.9 < s.cov_hi
    # |mean error| of a Gaussian: median 0.6745 sd / sqrt(n)
    assert s.err_median == pytest.approx(0.6745 * sd / math.sqrt(n), rel=0.05)
    assert s.err_lo < s.err_median < s.err_hi
    assert "3000" in summary_markdown(summarize(rows))


def test_tiny_noise_recovers_the_identified_parameters():
    leaders = load_pairs(None, limit=3)
    rows = recovery_study(leaders, "idm+", 0.01, 0.5, FAST, seed=1, points=9)
    assert list(rows.columns) == list(RECOVERY_COLUMNS) and len(rows) == 3 * 5
    for f in ("a", "s0", "T"):
        sub = rows[rows.param == f]
        assert sub.identified.all(), f
    # s0 and T to 0.5 % of their range; a high acceleration (two truths here near 3.8 m/s2)
    # barely acts in congested following, so a 1 cm noise moves its optimum by 2 % (the same
    # with twice the optimiser budget): a to 3 %
    for f, tol in (("s0", 0.005), ("T", 0.005), ("a", 0.03), ("b", 0.02)):
        err = rows[rows.param == f].rel_error
        assert (err < tol).all(), (f, err.to_numpy())
    # v0 is not checked: the congested followers never get near their desired speed
    # the intervals of s0 and T hold their estimates and pass within 0.1 % of the range of
    # the truths (a 90 % interval may miss a truth, but with 1 cm noise only by a hair)
    for f in ("s0", "T"):
        sub = rows[rows.param == f]
        width = bounds_for("idm+")[model_fields("idm+").index(f)]
        assert ((sub.lo <= sub.estimate) & (sub.estimate <= sub.hi)).all(), f
        miss = np.maximum(sub.lo - sub.truth, sub.truth - sub.hi).clip(lower=0.0)
        assert (miss < 0.001 * (width[1] - width[0])).all(), (f, miss.to_numpy())
    assert rows.r1.between(0.0, 1.0).all() and (rows.n_eff >= 1).all()


def test_command_writes_results_and_names_bad_input(tmp_path, capsys):
    out = tmp_path / "rec"
    rc = main(["recovery", "--limit", "2", "--models", "idm+", "--seeds", "0-1", "--pop", "30",
               "--iters", "10", "--profile-points", "5", "--profile-maxfev", "40",
               "--profile-finish", "40", "--noise-sd", "0.2", "--out", str(out)])
    assert rc == 0
    rec = pd.read_csv(out / "recovery.csv")
    assert len(rec) == 2 * 2 * 5 and set(rec.seed) == {0, 1}
    assert len(pd.read_csv(out / "summary.csv")) == 5
    assert (out / "recovery_idmplus.png").stat().st_size > 1000
    assert json.loads((out / "run.json").read_text())["noise_sd"] == 0.2
    before = (out / "recovery.csv").read_text()
    capsys.readouterr()
    for argv, msg in ((["--noise-r1", "1.0"], "r1"), (["--seeds", "x"], "--seeds"),
                      (["--gamma", "fixed"], "gamma"),
                      (["--data", str(tmp_path / "none.csv")], "none.csv: no such file"),
                      (["--pairs", "99999"], "99999")):
        assert main(["recovery", "--limit", "2", "--out", str(out)] + argv) == 2
        assert msg in capsys.readouterr().err
    assert (out / "recovery.csv").read_text() == before


def test_figure_accepts_an_estimate_outside_its_interval(tmp_path):
    # a re-centred profile's interval need not contain the calibrated estimate
    from idmts_env.calibration.uncertainty.recovery import plot_recovery

    rows = pd.DataFrame({"model": "idm+", "param": ["a", "T"], "truth": [1.0, 1.2],
                         "estimate": [1.5, 1.0], "lo": [1.0, 1.1], "hi": [1.4, 1.3],
                         "identified": [True, True]})
    plot_recovery(rows, tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 1000
