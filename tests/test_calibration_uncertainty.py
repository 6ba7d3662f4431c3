"""Profile-likelihood intervals (``idmts calibrate --uncertainty profile``), named pair ids and
the island count adapted to the population.

Synthetic pairs: an IDMTS driver with known parameters behind generated stop-and-go leaders
(``conftest.oscillating_leader``), the observed gap the simulated one plus AR(1) noise
(lag-1 correlation PHI, standard deviation SD), as a 10 Hz measurement error would be. Coverage
is checked loosely: over about 20 identified intervals the truth must lie inside at least 60 %
of them (nominal 90 %); a failing profile (AR(1) structure ignored, intervals several times
too narrow) gives far less.
"""

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from scipy.signal import lfilter

from conftest import oscillating_leader
from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.pipeline import (
    CalibrationSettings,
    GapObjective,
    calibrate,
    params_matrix,
    split_index,
)
from idmts_env.calibration.settings import auto_islands
from idmts_env.calibration.uncertainty import intervals as unc
from idmts_env.calibration.uncertainty.intervals import (
    INTERVAL_COLUMNS,
    THRESHOLD,
    ar_autocorrelation_time,
    ar_fit,
    deviance,
    effective_sample_size,
    integrated_autocorrelation_time,
    profile_intervals,
)
from idmts_env.cli import main
from idmts_env.models import BAR, DriverParams
from idmts_env.sim import follow_leader

PHI, SD = 0.9, 0.3
TRUTH = DriverParams(a=1.5, b=2.0, s0=2.0, v0=30.0, T=1.0, delta=0.6, gamma=2.0)
SETTINGS = CalibrationSettings(pop=100, iters=40, islands=4, polish_maxfev=600,
                               polish_starts=8, polish_finish=1000)


def ar1(rng, n, phi=PHI, sd=SD):
    """Stationary AR(1) noise (m)."""
    u = rng.standard_normal(n) * sd * np.sqrt(1 - phi**2)
    e = np.empty(n)
    e[0] = rng.standard_normal() * sd
    for k in range(1, n):
        e[k] = phi * e[k - 1] + u[k]
    return e


def synthetic(p, seeds, ids=None, gap0=12.0, noise_seed=7):
    """Pairs behind oscillating leaders; returns the batch and each pair's regimes."""
    rows, regimes = [], []
    rng = np.random.default_rng(noise_seed)
    for i, s in enumerate(seeds):
        t, lx, lv = oscillating_leader(s)
        tr = follow_leader("idmts", p, t, lx, lv, 4.5, lx[0] - 4.5 - gap0, lv[0])
        assert not tr.collided
        regimes.append(tr.regime)
        gap = tr.gap + ar1(rng, len(t))
        rows.append(pd.DataFrame(dict(pair_id=i if ids is None else ids[i], t=t, leader_x=lx,
                                      leader_v=lv, leader_length=4.5, follower_x=tr.x,
                                      follower_v=tr.v, spacing=np.maximum(gap, 0.01))))
    return load_pairs(frame=pd.concat(rows)), regimes


@pytest.fixture(scope="module")
def switching():
    """Six pairs of a switching driver (BAR acts), calibrated and profiled."""
    batch, regimes = synthetic(TRUTH, seeds=range(11, 17))
    assert all(np.mean(r == BAR) > 0.2 for r in regimes)
    df, res = calibrate(batch, "idmts", SETTINGS)
    return batch, profile_intervals(batch, "idmts", params_matrix(df, "idmts"), SETTINGS,
                                    modes=res.starts_x)


def test_layout_and_effective_sample_size(switching):
    _, iv = switching
    assert list(iv.columns) == list(INTERVAL_COLUMNS)
    assert len(iv) == 6 * 7 and set(iv.param) == {"a", "b", "s0", "v0", "T", "delta", "gamma"}
    assert np.isclose(THRESHOLD, 2.705543, atol=1e-6)
    # residual autocorrelation near the noise's; for AR(1) errors n / tau_int estimates
    # n (1 - r1) / (1 + r1) (Geyer's estimator on 630 samples: within a factor of 2)
    assert iv.r1.between(0.8, 0.97).all()
    n = np.rint(0.7 * 901)
    ratio = iv.n_eff / (n * (1 - iv.r1) / (1 + iv.r1))
    assert ratio.between(0.5, 2.0).all(), ratio
    assert (iv.low_n_eff == (iv.n_eff < 10)).all()
    c = iv[iv.param != "gamma"]
    assert ((c.lo <= c.estimate + 1e-9) & (c.estimate <= c.hi + 1e-9)).all()
    # white noise: r1 about 0, n_eff about n
    r1, ne = effective_sample_size(np.random.default_rng(0).standard_normal((1, 2000)), [2000])
    assert abs(r1[0]) < 0.06 and ne[0] > 1700


def test_coverage_of_identified_intervals(switching):
    _, iv = switching
    got = iv[iv.identified & (iv.param != "v0")]
    assert len(got) >= 18, got
    want = np.array([float(getattr(TRUTH, f)) for f in got.param])
    inside = (got.lo.to_numpy() - 1e-9 <= want) & (want <= got.hi.to_numpy() + 1e-9)
    assert inside.mean() >= 0.6, got.assign(truth=want, inside=inside)


def test_polish_reports_its_local_optima_and_intervals_span_the_accepted_ones(monkeypatch):
    # the optima the calibration's polish reached are real evaluations of the objective,
    # the best of them the result
    batch, _ = synthetic(TRUTH, seeds=range(11, 14))
    df, res = calibrate(batch, "idmts", SETTINGS)
    X = params_matrix(df, "idmts")
    kcal = split_index(batch.n, SETTINGS.cal_fraction)
    obj = GapObjective("idmts", batch, 0, kcal)
    M, Fm = np.asarray(res.starts_x), np.asarray(res.starts_fun)
    assert M.shape[:2] == Fm.shape and M.shape[1] >= SETTINGS.polish_starts
    ok = np.isfinite(Fm)
    np.testing.assert_allclose(obj(M)[ok], Fm[ok], rtol=1e-9)
    np.testing.assert_allclose(obj(X[:, None])[:, 0], np.where(ok, Fm, np.inf).min(axis=1),
                               rtol=1e-9)
    # every accepted fit bounds the profiles from above (their envelope): with a profile
    # search that fails everywhere (its values made 10x worse), the intervals still span
    # the estimate and every accepted local optimum of the calibration, in all coordinates
    real = unc._polish
    monkeypatch.setattr(unc, "_polish", lambda *a: (lambda X, F: (X, 10.0 * F))(*real(*a)))
    iv = profile_intervals(batch, "idmts", X, SETTINGS, modes=M)
    sse = obj.sse(M)[0]
    sse_min = np.minimum(obj.sse(X[:, None])[0][:, 0], sse.min(axis=1))
    n_eff = iv.groupby("pair_id", sort=False).n_eff.first().to_numpy()
    acc = deviance(sse, sse_min[:, None], n_eff[:, None], 7) <= THRESHOLD
    distinct = np.abs(M - X[:, None]).max(axis=2) > 1e-6
    assert (acc & distinct).sum() >= 3                       # the test sees some
    fields = list(iv.param[:7])
    for p, key in enumerate(iv.pair_id.unique()):
        g = iv[iv.pair_id == key].set_index("param")
        for m in np.flatnonzero(acc[p]):
            for j, f in enumerate(fields):
                if f == "gamma":
                    assert str(int(M[p, m, j])) in g.loc[f, "categories"].split(";")
                else:
                    assert g.loc[f, "lo"] - 1e-9 <= M[p, m, j] <= g.loc[f, "hi"] + 1e-9, f


def test_switching_driver_identifies_delta(switching):
    _, iv = switching
    d = iv[iv.param == "delta"]
    assert d.identified.mean() >= 0.5
    ok = d[d.identified]
    assert (ok.hi < 0.9).all() and (ok.lo > 0.0).all()         # both bounds excluded
    g = iv[iv.param == "gamma"]                   # the categories within the threshold
    assert all(c and set(c.split(";")) <= {"1", "2", "3", "4"} for c in g.categories)
    assert ((g.lo <= g.estimate) & (g.estimate <= g.hi)).all()


def test_delta_not_identified_where_bar_never_acts():
    # an IDM+-like driver keeping a large gap (s0 8 m, T 0.8 s): TS = vT/s stays low and,
    # with gamma 3 and delta small, BAR never acts
    p = DriverParams(a=1.2, b=2.0, s0=8.0, v0=30.0, T=0.8, delta=0.05, gamma=3.0)
    batch, regimes = synthetic(p, seeds=(21, 22), gap0=20.0, noise_seed=3)
    assert all(not np.any(r == BAR) for r in regimes)
    df, _ = calibrate(batch, "idmts", SETTINGS)
    iv = profile_intervals(batch, "idmts", params_matrix(df, "idmts"), SETTINGS)
    d = iv[iv.param == "delta"]
    assert not d.identified.any(), d
    assert (d.lo <= 0.05).all()          # the lower bound is not excluded


NAMES = ["jiang_101", "jiang_7"]


def _named_csv(tmp_path):
    batch, _ = synthetic(TRUTH, seeds=(31, 32), ids=NAMES)
    rows = []
    for i, name in enumerate(NAMES):
        k = int(batch.n[i])
        rows.append(pd.DataFrame(dict(
            pair_id=name, t=batch.t[i, :k], leader_x=batch.leader_x[i, :k],
            leader_v=batch.leader_v[i, :k], leader_length=batch.leader_length[i],
            follower_x=batch.follower_x[i, :k], follower_v=batch.follower_v[i, :k],
            spacing=batch.gap[i, :k])))
    path = tmp_path / "named.csv"
    pd.concat(rows).to_csv(path, index=False)
    return path


TINY = ["--pop", "8", "--iters", "2", "--polish-starts", "2", "--polish-maxfev", "40",
        "--polish-kicks", "0", "--polish-finish", "0", "--uncertainty", "profile",
        "--profile-points", "5", "--profile-maxfev", "30", "--no-progress", "--workers", "0",
        "--chunk-size", "1"]


def test_named_pairs_and_resume_equal_fresh(tmp_path):
    data = _named_csv(tmp_path)
    a = tmp_path / "a"
    assert main(["calibrate", "--data", str(data), *TINY, "--out", str(a)]) == 0
    params = pd.read_csv(a / "params.csv", dtype={"pair_id": str})
    iv = pd.read_csv(a / "intervals.csv", dtype={"pair_id": str})
    assert params.pair_id.tolist() == NAMES * 2
    assert list(iv.columns) == list(INTERVAL_COLUMNS)
    assert set(iv.pair_id) == set(NAMES) and len(iv) == 2 * 5 + 2 * 7
    assert "jiang_101" in (a / "population_idmts.yaml").read_text()
    # resume: drop one finished chunk (its params and intervals), continue, same outputs
    b = tmp_path / "b"
    shutil.copytree(a, b)
    for f in [*(b / "chunks").glob("*idmts-jiang_7-1.csv")]:
        f.unlink()
    (b / "params.csv").unlink()
    (b / "intervals.csv").unlink()
    assert main(["calibrate", "--data", str(data), *TINY, "--out", str(b), "--resume"]) == 0
    for name in ("params.csv", "intervals.csv"):
        assert (a / name).read_text() == (b / name).read_text(), name
    # a named pair selected by --pairs
    c = tmp_path / "c"
    assert main(["calibrate", "--data", str(data), *TINY, "--out", str(c),
                 "--pairs", "jiang_7", "--models", "idm+"]) == 0
    assert pd.read_csv(c / "params.csv").pair_id.tolist() == ["jiang_7"]


def test_islands_adapt_to_pop(tmp_path, capsys):
    assert [auto_islands(p) for p in (200, 60, 50, 7, 8)] == [8, 6, 5, 1, 4]
    out = tmp_path / "p60"
    rc = main(["calibrate", "--pop", "60", "--iters", "1", "--pairs", "0", "--models", "idm+",
               "--polish-maxfev", "20", "--polish-starts", "1", "--polish-kicks", "0",
               "--polish-finish", "0", "--no-progress", "--workers", "0", "--out", str(out)])
    assert rc == 0
    assert json.loads((out / "run.json").read_text())["settings"]["islands"] == 6
    capsys.readouterr()
    rc = main(["calibrate", "--pop", "60", "--islands", "7", "--pairs", "0", "--no-progress",
               "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert "--islands 7" in err and "--pop 60" in err


def test_integrated_autocorrelation_time_of_known_processes():
    """Geyer's estimator against closed forms: white noise tau 1; AR(1) (1 + phi) / (1 - phi);
    a Gaussian-smoothed white noise (kernel sd sigma samples, rho_k = exp(-k^2 / (4 sigma^2)))
    tau = 1 + 2 sum rho_k, about 2 sigma sqrt(pi)."""
    rng = np.random.default_rng(4)
    assert integrated_autocorrelation_time(rng.standard_normal(100_000)) == pytest.approx(
        1.0, abs=0.05)
    phi = 0.9
    e = np.zeros(200_000)
    u = rng.standard_normal(e.size)
    for k in range(1, e.size):
        e[k] = phi * e[k - 1] + u[k]
    assert integrated_autocorrelation_time(e) == pytest.approx((1 + phi) / (1 - phi), rel=0.1)
    sigma = 20.0
    lags = np.arange(1, 400)
    tau_true = 1 + 2 * np.sum(np.exp(-lags**2 / (4 * sigma**2)))
    kernel = np.exp(-0.5 * (np.arange(-100, 101) / sigma) ** 2)
    smooth = np.convolve(rng.standard_normal(1_000_200), kernel, mode="valid")
    assert integrated_autocorrelation_time(smooth) == pytest.approx(tau_true, rel=0.1)


def test_smooth_residuals_get_the_effective_sample_size_of_their_correlation_time():
    """Gap-like residuals (smooth: lag-1 correlation 0.9994) of 500 samples have about
    500 / tau = 7 independent errors. n (1 - r1) / (1 + r1) says under 1 (clipped at 1);
    the AR(p) tau_int recovers the order of magnitude (for this infinitely smooth process it
    overstates n_eff by about 1.5; Geyer's sum by 1.3)."""
    rng = np.random.default_rng(5)
    sigma, n = 20.0, 500
    tau_true = 1 + 2 * np.sum(np.exp(-np.arange(1, 400) ** 2 / (4 * sigma**2)))
    kernel = np.exp(-0.5 * (np.arange(-100, 101) / sigma) ** 2)
    res = np.stack([np.convolve(rng.standard_normal(n + 200), kernel, mode="valid")
                    for _ in range(200)])
    r1, ne = effective_sample_size(res, np.full(200, n))
    assert np.median(r1) > 0.99
    assert np.median(n * (1 - r1) / (1 + r1)) < 1.0          # what AR(1) would have said
    assert n / tau_true < np.median(ne) < 1.6 * n / tau_true
    assert np.all(ne >= 1.0) and np.all(ne <= n)


def test_ar_model_and_its_autocorrelation_time_match_closed_forms():
    """Yule-Walker recovers an AR(2) (x_t = 1.2 x_(t-1) - 0.5 x_(t-2) + w_t); its tau_int is
    S(0) / gamma_0 in closed form: gamma_0 = v (1 - phi2) / ((1 + phi2)
    ((1 - phi2)^2 - phi1^2)), S(0) = v / (1 - phi1 - phi2)^2."""
    p1, p2 = 1.2, -0.5
    x = lfilter([1.0], [1.0, -p1, -p2], np.random.default_rng(6).standard_normal(200_000))
    phi, v = ar_fit(x[1000:])
    np.testing.assert_allclose(phi[:2], [p1, p2], atol=0.01)   # AIC may add tiny terms
    assert np.all(np.abs(phi[2:]) < 0.02)
    assert v == pytest.approx(1.0, rel=0.02)
    g0 = (1 - p2) / ((1 + p2) * ((1 - p2) ** 2 - p1**2))
    assert ar_autocorrelation_time(np.array([p1, p2])) == pytest.approx(
        1 / (1 - p1 - p2) ** 2 / g0, rel=1e-12)
    assert ar_autocorrelation_time(np.array([0.9])) == pytest.approx(19.0, rel=1e-12)
    assert ar_autocorrelation_time(np.zeros(0)) == 1.0
    with pytest.raises(ValueError, match="not stationary"):
        ar_autocorrelation_time(np.array([1.5]))


def test_effective_sample_size_corrects_for_what_the_fit_absorbed():
    """Residuals of a linear fit to five smooth columns, errors AR(1) with phi 0.9 (true
    n_eff = n (1 - phi) / (1 + phi) = 26.3 in 500 samples): the fit removes the errors' slow
    components, so their own AR model overstates n_eff; with the columns as sensitivities
    the correction brings the median back within 10 %."""
    n, P = 500, 200
    t = np.arange(n) / n
    J = np.stack([np.ones(n), t, np.sin(2 * np.pi * t), np.cos(2 * np.pi * t), t**2], axis=1)
    Q, _ = np.linalg.qr(J)
    rng = np.random.default_rng(8)
    E = lfilter([1.0], [1.0, -0.9], rng.standard_normal((P, n + 2000)), axis=1)[:, 2000:]
    R = E - (E @ Q) @ Q.T
    true = n * 0.1 / 1.9
    _, raw = effective_sample_size(E, np.full(P, n))            # the errors themselves
    assert np.median(raw) == pytest.approx(true, rel=0.1)
    _, plain = effective_sample_size(R, np.full(P, n))
    assert np.median(plain) > 1.15 * true
    _, fixed = effective_sample_size(R, np.full(P, n), np.broadcast_to(J, (P, n, 5)))
    assert np.median(fixed) == pytest.approx(true, rel=0.1)
    # white errors: nothing to correct
    W = rng.standard_normal((50, n))
    _, w = effective_sample_size(W - (W @ Q) @ Q.T, np.full(50, n), np.broadcast_to(J, (50, n, 5)))
    assert np.median(w) == pytest.approx(n, rel=0.1)


def test_block_resample_keeps_blocks_of_consecutive_values():
    from idmts_env.calibration.uncertainty.intervals import block_resample

    e = np.arange(50.0)
    out = block_resample(e, 7, 30, np.random.default_rng(0))
    assert out.shape == (30, 50)
    steps = np.diff(out, axis=1)
    # inside a block each value is the next one (mod 50); a new block may start anywhere
    inside = np.ones_like(steps, bool)
    inside[:, 6::7] = False
    assert np.all((steps[inside] == 1) | (steps[inside] == -49))
    assert block_resample(e, 1000, 2, np.random.default_rng(1)).shape == (2, 50)


def test_bootstrap_intervals_cover_and_do_not_depend_on_the_chunk(switching):
    """Moving-block residual bootstrap on the switching driver's pairs: the layout of the
    profile intervals, intervals around the estimate, coverage of the identified ones at
    least 60 % (a loose bound of 90 %, as for the profiles), and a pair's intervals the same
    alone as in its batch (per-pair random streams)."""
    from idmts_env.calibration.uncertainty.intervals import bootstrap_intervals

    batch, _ = switching
    df, _ = calibrate(batch, "idmts", SETTINGS)
    X = params_matrix(df, "idmts")
    iv = bootstrap_intervals(batch, "idmts", X, SETTINGS, replicates=24)
    assert list(iv.columns) == list(INTERVAL_COLUMNS) and len(iv) == 6 * 7
    c = iv[iv.param != "gamma"]
    assert ((c.lo <= c.hi) & c.lo.notna()).all()
    got = iv[iv.identified & (iv.param != "v0")]
    assert len(got) >= 12
    want = np.array([float(getattr(TRUTH, f)) for f in got.param])
    inside = (got.lo.to_numpy() - 1e-9 <= want) & (want <= got.hi.to_numpy() + 1e-9)
    assert inside.mean() >= 0.6, got.assign(truth=want, inside=inside)
    alone = bootstrap_intervals(batch.subset([3]), "idmts", X[[3]], SETTINGS, replicates=24)
    pd.testing.assert_frame_equal(alone.reset_index(drop=True),
                                  iv[iv.pair_id == batch.keys()[3]].reset_index(drop=True))
