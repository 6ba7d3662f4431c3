"""Posterior sampling (``idmts calibrate --uncertainty mcmc``): diagnostics, sampler, coverage,
files and the command line.

Diagnostics are checked against arviz (an independent implementation of Vehtari et al. 2021)
and against the closed-form effective sample size of AR(1) chains; the sampler against
Gaussian targets with known moments; the posterior on synthetic pairs of an IDMTS driver with
known parameters behind stop-and-go leaders, the observed gap the simulated one plus AR(1)
noise (lag-1 correlation PHI, standard deviation SD): the 90 % credible intervals must hold
the truth at about the nominal rate, which the same sampler with the AR(1) structure ignored
(n_eff = n) does not reach.
"""

import shutil

import numpy as np
import pandas as pd
import pytest

from conftest import oscillating_leader
from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.pipeline import bounds_for, calibrate, params_matrix, split_index
from idmts_env.calibration.settings import CalibrationSettings
from idmts_env.calibration.uncertainty.posterior import (
    DIAGNOSTIC_COLUMNS,
    Posterior,
    bulk_ess,
    chain_ess,
    check_mcmc_settings,
    combine,
    load_posterior,
    population_posterior,
    rank_rhat,
    run_ensemble,
    sample_posterior,
    save_posterior,
)
from idmts_env.cli import main
from idmts_env.models import BAR, DriverParams
from idmts_env.population import DriverPopulation
from idmts_env.sim import follow_leader

PHI, SD = 0.9, 0.3
TRUTH = DriverParams(a=1.5, b=2.0, s0=2.0, v0=30.0, T=1.0, delta=0.6, gamma=2.0)
FIT = CalibrationSettings(pop=100, iters=40, islands=4, polish_maxfev=600, polish_starts=8,
                          polish_finish=1000)
MCMC = CalibrationSettings(**{**FIT.to_dict(), "mcmc_walkers": 24, "mcmc_steps": 2000,
                              "mcmc_burn": 500, "mcmc_thin": 10})


def ar1_chains(rng, M, N, rho):
    """M stationary AR(1) chains of unit variance."""
    e = rng.standard_normal((M, N))
    x = np.empty((M, N))
    x[:, 0] = e[:, 0]
    for k in range(1, N):
        x[:, k] = rho * x[:, k - 1] + np.sqrt(1 - rho**2) * e[:, k]
    return x


# -- diagnostics ------------------------------------------------------------------------------


@pytest.mark.parametrize("rho, shift", [(0.0, 0.0), (0.6, 0.0), (0.95, 0.0), (0.3, 0.8),
                                        (0.9, 0.3)])
def test_rhat_and_ess_agree_with_arviz(rho, shift):
    az = pytest.importorskip("arviz")
    x = ar1_chains(np.random.default_rng(int(rho * 100)), 6, 801, rho)
    x[0] += shift                              # one chain elsewhere: R-hat above 1
    assert np.isclose(rank_rhat(x), float(az.rhat(x, method="rank")), rtol=1e-10)
    assert np.isclose(bulk_ess(x), float(az.ess(x, method="bulk")), rtol=1e-10)
    xr = np.rint(x).clip(-1, 1)                # heavy ties, as a categorical gamma has
    assert np.isclose(rank_rhat(xr), float(az.rhat(xr, method="rank")), rtol=1e-10)
    assert np.isclose(bulk_ess(xr), float(az.ess(xr, method="bulk")), rtol=1e-10)


def test_ess_of_ar1_chains_is_the_closed_form():
    # ESS of a stationary AR(1) chain: M N (1 - rho) / (1 + rho)
    for rho in (0.0, 0.5, 0.9):
        x = ar1_chains(np.random.default_rng(1), 8, 4000, rho)
        want = 8 * 4000 * (1 - rho) / (1 + rho)
        assert abs(chain_ess(x) / want - 1) < 0.15, (rho, chain_ess(x), want)
        assert abs(bulk_ess(x) / want - 1) < 0.15
        assert rank_rhat(x) < 1.01
    # chains stuck in different places: R-hat far above 1, few effective draws
    x = ar1_chains(np.random.default_rng(2), 4, 1000, 0.5) + np.array([0, 0, 0, 4.0])[:, None]
    assert rank_rhat(x) > 1.5 and bulk_ess(x) < 100
    assert np.isnan(rank_rhat(np.ones((4, 100)))) and np.isnan(bulk_ess(np.ones((4, 100))))


# -- the sampler ------------------------------------------------------------------------------


def test_sampler_recovers_gaussian_moments_per_group():
    # three independent groups, correlated Gaussians with different means and scales: the
    # draws must have each group's moments (the move never mixes walkers of two groups)
    G, W, d = 3, 16, 4
    rng = np.random.default_rng(0)
    mean = rng.uniform(-5, 5, (G, d))
    L = [np.tril(rng.normal(size=(d, d))) + np.eye(d) * (g + 1) for g in range(G)]
    cov = np.stack([l_ @ l_.T for l_ in L])
    prec = np.linalg.inv(cov)
    calls = []

    def log_post(U):
        calls.append(len(U))
        x = U.reshape(G, -1, d) - mean[:, None]
        return -0.5 * np.einsum("gkd,gde,gke->gk", x, prec, x).reshape(-1)

    start = mean[:, None] + 0.1 * rng.standard_normal((G, W, d))
    rngs = [np.random.default_rng(s) for s in range(G)]
    chain, lp, acc = run_ensemble(log_post, start, 6000, rngs)
    assert chain.shape == (6000, G, W, d) and acc.shape == (6000, G, W)
    assert set(calls[1:]) == {G * W // 2}          # every half-step: one call, all groups
    post = chain[1000:]
    for g in range(G):
        x = post[:, g].reshape(-1, d)
        ess = min(bulk_ess(post[:, g, :, j].T) for j in range(d))
        assert ess > 400
        se = np.sqrt(np.diag(cov[g]) / ess)
        assert np.all(np.abs(x.mean(0) - mean[g]) < 4.5 * se), (x.mean(0), mean[g])
        assert np.allclose(np.cov(x.T), cov[g], rtol=0.2, atol=0.1 * np.diag(cov[g]).max())
    assert 0.15 < acc[1000:].mean() < 0.6


# -- synthetic pairs --------------------------------------------------------------------------


def ar1(rng, n, phi=PHI, sd=SD):
    """Stationary AR(1) noise (m)."""
    u = rng.standard_normal(n) * sd * np.sqrt(1 - phi**2)
    e = np.empty(n)
    e[0] = rng.standard_normal() * sd
    for k in range(1, n):
        e[k] = phi * e[k - 1] + u[k]
    return e


def synthetic(seeds, ids=None, noise_seed=7):
    """Pairs of the TRUTH driver behind oscillating leaders, gap with AR(1) noise."""
    rows = []
    rng = np.random.default_rng(noise_seed)
    for i, s in enumerate(seeds):
        t, lx, lv = oscillating_leader(s)
        tr = follow_leader("idmts", TRUTH, t, lx, lv, 4.5, lx[0] - 4.5 - 12.0, lv[0])
        assert not tr.collided and np.mean(tr.regime == BAR) > 0.2
        gap = tr.gap + ar1(rng, len(t))
        rows.append(pd.DataFrame(dict(pair_id=i if ids is None else ids[i], t=t, leader_x=lx,
                                      leader_v=lv, leader_length=4.5, follower_x=tr.x,
                                      follower_v=tr.v, spacing=np.maximum(gap, 0.01))))
    return load_pairs(frame=pd.concat(rows))


@pytest.fixture(scope="module")
def fitted():
    """Four synthetic pairs, calibrated, and their posteriors with the AR(1) likelihood and
    with the correlation ignored (n_eff = n)."""
    batch = synthetic(range(11, 15))
    df, _ = calibrate(batch, "idmts", FIT)
    X = params_matrix(df, "idmts")
    post = sample_posterior(batch, "idmts", X, MCMC)
    naive = sample_posterior(batch, "idmts", X, MCMC,
                             n_eff=split_index(batch.n, MCMC.cal_fraction))
    return batch, X, post, naive


def coverage(post):
    ci = post.credible_intervals(0.9)
    truth = np.array([float(getattr(TRUTH, f)) for f in ci.param])
    return ((ci.lo - 1e-9 <= truth) & (truth <= ci.hi + 1e-9)).to_numpy(), ci


def test_credible_intervals_cover_the_truth(fitted):
    _, _, post, naive = fitted
    inside, ci = coverage(post)
    assert len(ci) == 4 * 7
    assert inside.mean() >= 0.75, ci.assign(inside=inside)         # nominal 90 %
    # the intervals are informative: T, s0 and delta much narrower than their bounds
    w = ci.assign(width=ci.hi - ci.lo).groupby("param").width.median()
    assert w["T"] < 0.3 * 3.0 and w["s0"] < 0.3 * 9.0 and w["delta"] < 0.5 * 0.9
    # ignoring the AR(1) structure (n_eff = n, about 19 x too many independent errors) gives
    # intervals about sqrt(19) times narrower that miss the truth far more often
    inside_naive, _ = coverage(naive)
    assert inside_naive.mean() < inside.mean() - 0.2, (inside.mean(), inside_naive.mean())
    print(f"coverage of 90 % intervals: {inside.mean():.2f}, with n_eff = n: "
          f"{inside_naive.mean():.2f}")


def test_diagnostics_are_sane(fitted):
    batch, _, post, _ = fitted
    d = post.diagnostics
    assert list(d.columns) == list(DIAGNOSTIC_COLUMNS)
    assert len(d) == 4 * 7 and d.pair_id.tolist() == list(np.repeat(batch.keys(), 7))
    # defined where the draws vary (a gamma that never leaves its category has none); these
    # informative posteriors mix slowly (b, s0, T and delta on a curved ridge), so R-hat is
    # above 1 here, but bounded
    const = np.ptp(post.draws, axis=1).reshape(-1) == 0
    assert np.array_equal(d.rhat.isna().to_numpy(), const) and (~const[d.param != "gamma"]).all()
    ok = d[~const]
    assert ok.rhat.between(0.99, 1.5).all() and ok.ess.between(30, 2 * 24 * 1500).all()
    assert d.acceptance.between(0.05, 0.6).all()
    # the stored draws: thinned, within the bounds, gamma on its categories
    assert post.draws.shape == (4, 2 * 24 * (2000 - 500) // 10, 7)   # two ensembles
    assert post.walkers == 2 * 24
    assert set(np.unique(post.draws[..., 6])) <= {1.0, 2.0, 3.0, 4.0}
    assert (post.draws[..., 5] >= 0).all() and (post.draws[..., 5] <= 0.9).all()
    # the residual autocorrelation behind n_eff is the noise's
    assert np.all((post.r1 > 0.8) & (post.r1 < 0.97))
    n = split_index(batch.n, MCMC.cal_fraction)
    ratio = post.n_eff / (n * (1 - post.r1) / (1 + post.r1))   # AR(1): tau = (1 + r1)/(1 - r1)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio


def test_draws_do_not_depend_on_the_chunk(fitted):
    batch, X, _, _ = fitted
    s = CalibrationSettings(**{**MCMC.to_dict(), "mcmc_steps": 60, "mcmc_burn": 10,
                               "mcmc_thin": 1})
    both = sample_posterior(batch.subset([0, 2]), "idmts", X[[0, 2]], s)
    alone = sample_posterior(batch.subset([2]), "idmts", X[[2]], s)
    assert np.array_equal(both.draws[1], alone.draws[0])
    assert np.array_equal(both.log_post[1], alone.log_post[0])
    # 50 steps from a tight start are far from converged, and the diagnostics say so: both
    # ensembles sit in the same start ball (R-hat alone can miss that), but the chains are
    # far shorter than 50 autocorrelation times
    d = both.diagnostics
    c = d[d.param != "gamma"]
    assert ((c.rhat > 1.01) | (c.length_over_tau < 50)).all(), d


def test_ensemble_diagnostics_against_known_chains():
    """Two ensembles of 16 independent AR(1) walkers (phi 0.9, tau 19): ESS = 2 S W / 19
    within 15 %, R-hat near 1; shifting one ensemble by half an sd puts R-hat above 1.01."""
    from idmts_env.calibration.uncertainty.posterior import ensemble_diagnostics

    rng = np.random.default_rng(8)
    S, W, phi = 4000, 16, 0.9
    x = np.zeros((S, 1, 2 * W, 1))
    u = rng.standard_normal(x.shape) * np.sqrt(1 - phi**2)
    x[0] = rng.standard_normal((1, 2 * W, 1))
    for k in range(1, S):
        x[k] = phi * x[k - 1] + u[k]
    rhat, ess = ensemble_diagnostics(x, W)
    assert ess[0, 0] == pytest.approx(2 * S * W / ((1 + phi) / (1 - phi)), rel=0.15)
    assert rhat[0, 0] < 1.01
    shifted = x.copy()
    shifted[:, :, W:] += 0.5
    assert ensemble_diagnostics(shifted, W)[0][0, 0] > 1.01
    const, _ = ensemble_diagnostics(np.ones((10, 1, 4, 1)), 2)
    assert np.isnan(const[0, 0])
    stuck = x.copy()
    stuck[:, :, W:] = 0.3                  # the second ensemble never moved
    r_stuck, e_stuck = ensemble_diagnostics(stuck, W)
    assert e_stuck[0, 0] == pytest.approx(ess[0, 0] / 2, rel=0.2) and r_stuck[0, 0] > 1.01


# -- files ------------------------------------------------------------------------------------


def _post(ids):
    rng = np.random.default_rng(0)
    P = len(ids)
    bd = bounds_for("idm+")
    return Posterior(model="idm+", params=("a", "b", "s0", "v0", "T"), pair_id=list(ids),
                     draws=rng.uniform(bd[:, 0], bd[:, 1], (P, 40, 5)),
                     log_post=rng.normal(size=(P, 40)),
                     walkers=10, n_eff=np.ones(P), r1=np.full(P, 0.99),
                     acceptance=np.full(P, 0.2), rhat=np.full((P, 5), 1.01),
                     ess=np.full((P, 5), 300.0))


@pytest.mark.parametrize("ids", [["jiang_101", "jiang_7"], [3, 12]])
def test_npz_round_trip_keeps_pair_ids(tmp_path, ids):
    post = _post(ids)
    f = save_posterior(tmp_path / "posterior_idm+.npz", post)
    back = load_posterior(f)
    assert back.pair_id == ids and all(type(p) is type(q) for p, q in zip(back.pair_id, ids,
                                                                          strict=True))
    assert np.array_equal(back.draws, post.draws) and back.params == post.params
    assert np.array_equal(back.log_post, post.log_post) and back.walkers == 10
    pd.testing.assert_frame_equal(back.diagnostics, post.diagnostics)
    # combined chunks in a given order; a missing pair is named
    both = combine([_post(ids[1:]), _post(ids[:1])], ids)
    assert both.pair_id == ids and np.array_equal(both.draws[1], _post(ids[1:]).draws[0])
    with pytest.raises(ValueError, match="no posterior draws"):
        combine([_post(ids[:1])], ids)


class Unconvertible:
    """Fails when written (as a full disk or a kill would, part-way through)."""

    def __array__(self, *args, **kwargs):
        raise RuntimeError("no array")


def test_bad_files_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        load_posterior(tmp_path / "nope.npz")
    bad = tmp_path / "bad.npz"
    bad.write_text("not an archive")
    with pytest.raises(ValueError, match="bad.npz"):
        load_posterior(bad)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="missing"):
        load_posterior(other)
    # an interrupted write leaves the previous file
    good = save_posterior(tmp_path / "p.npz", _post([1]))
    before = good.read_bytes()
    broken = _post([1])
    broken.draws = Unconvertible()
    with pytest.raises(RuntimeError, match="no array"):
        save_posterior(good, broken)
    assert good.read_bytes() == before and not list(tmp_path.glob(".p.npz*"))


def test_population_from_draws(tmp_path):
    post = _post(["x", "y", "z"])
    pop = population_posterior(post, "p", "test", draws_per_pair=7, seed=1,
                               categorical_gamma=False)
    assert len(pop["samples"]) == 21 and pop["model"] == "idm+"
    assert "3 calibrated drivers, 7 posterior draws each" in pop["notes"]
    # every sample is one of its pair's draws, each pair contributes the same number
    flat = {tuple(np.round(r, 12)) for r in post.draws.reshape(-1, 5)}
    assert all(tuple(np.round([s[f] for f in post.params], 12)) in flat for s in pop["samples"])
    loaded = DriverPopulation.from_dict(pop)
    x = loaded.sample(50, np.random.default_rng(0))
    a = post.draws[..., 0]
    assert np.all(np.isin(x.a, a))


def test_bad_settings_are_rejected():
    base = CalibrationSettings().to_dict()
    with pytest.raises(ValueError, match="at least twice the parameters \\(14"):
        check_mcmc_settings(CalibrationSettings(**{**base, "mcmc_walkers": 12}), ["idmts"])
    check_mcmc_settings(CalibrationSettings(**{**base, "mcmc_walkers": 12}), ["idm+"])
    with pytest.raises(ValueError, match="even"):
        check_mcmc_settings(CalibrationSettings(**{**base, "mcmc_walkers": 25}), ["idmts"])
    with pytest.raises(ValueError, match="must exceed --mcmc-burn"):
        check_mcmc_settings(CalibrationSettings(**{**base, "mcmc_steps": 1000}), ["idm+"])
    with pytest.raises(ValueError, match="--mcmc-thin"):
        check_mcmc_settings(CalibrationSettings(**{**base, "mcmc_thin": 0}), ["idm+"])


# -- the command line -------------------------------------------------------------------------


TINY = ["--pop", "8", "--iters", "2", "--polish-starts", "2", "--polish-maxfev", "40",
        "--polish-kicks", "0", "--polish-finish", "0", "--uncertainty", "mcmc",
        "--mcmc-walkers", "14", "--mcmc-steps", "80", "--mcmc-burn", "20", "--mcmc-thin", "5",
        "--no-progress", "--workers", "0", "--chunk-size", "1"]
NAMES = ["jiang_101", "jiang_7"]


@pytest.fixture(scope="module")
def named_csv(tmp_path_factory):
    batch = synthetic((31, 32), ids=NAMES)
    rows = []
    for i, name in enumerate(NAMES):
        k = int(batch.n[i])
        rows.append(pd.DataFrame(dict(
            pair_id=name, t=batch.t[i, :k], leader_x=batch.leader_x[i, :k],
            leader_v=batch.leader_v[i, :k], leader_length=batch.leader_length[i],
            follower_x=batch.follower_x[i, :k], follower_v=batch.follower_v[i, :k],
            spacing=batch.gap[i, :k])))
    path = tmp_path_factory.mktemp("named") / "named.csv"
    pd.concat(rows).to_csv(path, index=False)
    return path


def test_command_writes_posterior_files_and_resumes(tmp_path, named_csv):
    a = tmp_path / "a"
    assert main(["calibrate", "--data", str(named_csv), *TINY, "--out", str(a),
                 "--population-from", "posterior"]) == 0
    diag = pd.read_csv(a / "mcmc_diagnostics.csv", dtype={"pair_id": str})
    assert list(diag.columns) == list(DIAGNOSTIC_COLUMNS)
    assert len(diag) == 2 * 5 + 2 * 7 and set(diag.pair_id) == set(NAMES)
    for m, dim in (("idm+", 5), ("idmts", 7)):
        post = load_posterior(a / f"posterior_{m}.npz")
        assert post.pair_id == NAMES and post.draws.shape == (2, 2 * 14 * 60 // 5, dim)
        pop = DriverPopulation.from_yaml(a / f"population_{m}.yaml")
        assert pop.model == m
    text = (a / "population_idmts.yaml").read_text()
    assert "posterior draws each" in text and "jiang_101" in text
    assert "## Posterior sampling (MCMC)" in (a / "summary.md").read_text()
    # resume: drop one finished chunk, continue: the same draws and diagnostics
    b = tmp_path / "b"
    shutil.copytree(a, b)
    for f in (b / "chunks").glob("*idmts-jiang_7-1.*"):
        f.unlink()
    for f in ("params.csv", "mcmc_diagnostics.csv", "posterior_idmts.npz"):
        (b / f).unlink()
    assert main(["calibrate", "--data", str(named_csv), *TINY, "--out", str(b), "--resume",
                 "--population-from", "posterior"]) == 0
    for f in ("params.csv", "mcmc_diagnostics.csv", "population_idmts.yaml"):
        assert (a / f).read_text() == (b / f).read_text(), f
    pa, pb = load_posterior(a / "posterior_idmts.npz"), load_posterior(b / "posterior_idmts.npz")
    assert np.array_equal(pa.draws, pb.draws)


def test_command_rejects_bad_mcmc_flags(tmp_path, named_csv, capsys):
    out = tmp_path / "x"
    args = ["calibrate", "--data", str(named_csv), *TINY, "--out", str(out)]
    assert main([*args, "--mcmc-walkers", "10"]) == 2
    assert "--mcmc-walkers 10" in capsys.readouterr().err
    assert main([*args, "--mcmc-steps", "20"]) == 2
    assert "--mcmc-steps 20 must exceed --mcmc-burn 20" in capsys.readouterr().err
    assert main([*args[:-2], "--uncertainty", "none", "--out", str(out),
                 "--population-from", "posterior"]) == 2
    assert "--population-from posterior needs --uncertainty mcmc" in capsys.readouterr().err
    assert not out.exists()                      # nothing written before the check
