"""The data behind the reproduced figures, checked against closed forms and simulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from idmts_env.analysis import (
    PAPER_TABLES,
    adaptation_table,
    bar_criterion,
    capacity_closed_form,
    comparison_table,
    fig1_data,
    fig2_data,
    fig3_data,
    fig4_data,
    fig5_data,
    fig9_data,
    phase_boundaries,
    platoon_growth,
    printed_eq39,
    read_params,
    representative_pairs,
    simulate_pair,
    summarize,
)
from idmts_env.models import BAR, KMH, DriverParams, equilibrium_regime, string_stability_margin

NGSIM_PAIRS = Path(__file__).parents[1] / "data" / "ngsim_i80_pairs.csv.gz"
BASE = DriverParams(a=1.0, b=1.5, s0=2.0, v0=120 * KMH, T=1.2, delta=0.8, gamma=3.0)


# -- Fig. 3 -------------------------------------------------------------------------------------
def _closed_form_regimes(p: DriverParams, v: np.ndarray, s: np.ndarray) -> np.ndarray:
    free = (v / p.v0) ** 4                  # 1 - free term
    cf = ((p.s0 + v * p.T) / s) ** 2        # 1 - car-following term at dv = 0
    ba = (v * p.T / s) ** p.gamma / (1 - p.delta)
    return np.argmax(np.stack([free, cf, ba]), axis=0)  # the smallest term wins


def test_phase_diagram_shares_match_closed_form_and_bar_grows_with_delta() -> None:
    d = fig3_data(deltas=(0.8, 0.2), gammas=(3.0, 1.0))
    shares = {}
    for ph in d["panels"]:
        p = ph["params"]
        V, S = np.meshgrid(ph["speed"], ph["gap"], indexing="ij")
        ref = _closed_form_regimes(p, V, S)
        assert np.mean(ref == ph["regime"]) > 0.998  # ties on boundaries only
        np.testing.assert_allclose(ph["share"], [np.mean(ref == r) for r in range(3)], atol=2e-3)
        assert ph["regime"].shape == (50, 50)
        shares[(ph["delta"], ph["gamma"])] = ph["share"]
    for g in (3.0, 1.0):
        assert shares[(0.8, g)][BAR] > shares[(0.2, g)][BAR]
    assert shares[(0.8, 3.0)][BAR] > 0.3 and shares[(0.2, 3.0)][BAR] < 0.2


def test_phase_boundaries_equalise_the_terms() -> None:
    p = BASE.replace(delta=0.2)
    v = np.linspace(2.0, 25.0, 12)
    b = phase_boundaries(p, v)
    np.testing.assert_allclose(((p.s0 + v * p.T) / b["fdr_cfr"]) ** 2, (v / p.v0) ** 4)
    np.testing.assert_allclose((v * p.T / b["fdr_bar"]) ** 3 / 0.8, (v / p.v0) ** 4)
    ok = np.isfinite(b["cfr_bar"])
    assert ok.all()
    np.testing.assert_allclose((v * p.T / b["cfr_bar"]) ** 3 / 0.8,
                               ((p.s0 + v * p.T) / b["cfr_bar"]) ** 2, rtol=1e-8)


# -- Fig. 2 -------------------------------------------------------------------------------------
def test_capacity_is_the_closed_form_minimum_over_regimes() -> None:
    d = fig2_data(gamma=3.0, deltas=np.array([0.0, 0.3, 0.6, 0.9]),
                  rho=np.linspace(1.0, 500.0, 20000))
    p = BASE
    idm = p.v0 / (p.v0 * p.T + p.s0) * 3600
    for k, dl in enumerate(d["delta"]):
        kappa = (1 - dl) ** (1 / 3)
        expect = min(idm, kappa / p.T * 3600)
        assert d["q_max"][k] == pytest.approx(expect, rel=2e-3)
        assert d["q_max_cf"][k] == pytest.approx(expect, rel=1e-12)
        assert d["q_max_printed"][k] == pytest.approx(min(idm, (1 - dl) / p.T * 3600))
    # BAR caps the flow for delta 0.6 and 0.9 (kappa / T below IDM+'s capacity)
    assert d["q_max"][3] < d["q_max"][2] < idm - 1
    # flow at a density on the BAR plateau is kappa / T; the printed surface is lower there
    j = int(np.argmin(np.abs(d["rho"] - 100.0)))
    assert d["flow"][3, j] == pytest.approx(0.1 ** (1 / 3) / p.T * 3600, rel=1e-9)
    assert d["flow_printed"][3, j] == pytest.approx(0.1 / p.T * 3600, rel=1e-9)
    # the corrected speed on that plateau: v = kappa s / T with s = 1/rho
    assert d["speed"][3, j] * KMH == pytest.approx(0.1 ** (1 / 3) * (1000 / d["rho"][j]) / p.T)


def test_capacity_closed_form_with_gamma_one_equals_printed() -> None:
    p = BASE.replace(gamma=1.0, delta=np.array([0.1, 0.5, 0.9]))
    d = fig2_data(gamma=1.0, deltas=p.delta)
    np.testing.assert_allclose(d["flow"], d["flow_printed"], rtol=1e-12)
    np.testing.assert_allclose(capacity_closed_form(p), d["q_max_printed"])


# -- Figs. 4-5 ----------------------------------------------------------------------------------
def test_bar_criterion_matches_eq37_with_bar_derivatives() -> None:
    gam = np.linspace(0.3, 4.0, 15)[None, :]
    dl = np.linspace(0.3, 0.9, 13)[:, None]
    for v_kmh in (50.0, 120.0):
        v = v_kmh * KMH
        p = DriverParams(a=2.31, b=2.52, s0=2.26, v0=v / 0.8, T=1.65, delta=dl, gamma=gam)
        bar = equilibrium_regime("idmts", v, p) == BAR
        m = string_stability_margin("idmts", v, p)
        c = bar_criterion(p, v)
        assert bar.sum() > 100
        assert np.all((m[bar] > 0) == (c[bar] > 0))
        # margin = (f_v^2 / 2) (aγT/(vκ) - 2) / (aγT/(vκ)) with f_v = -aγ/v: exact identity
        fv2 = (p.a * gam / v) ** 2
        x = c + 2
        np.testing.assert_allclose(m[bar], np.broadcast_to(0.5 * fv2 * (x - 2) / x, m.shape)[bar],
                                   rtol=1e-9)


def test_printed_eq39_is_wrong_where_simulation_says_unstable() -> None:
    # gamma 3, delta 0.5 at 50 km/h: the printed Eq. (39) says stable, the corrected says not
    v = 50 * KMH
    p = DriverParams(a=2.31, b=2.52, s0=2.26, v0=v / 0.8, T=1.65, delta=0.5, gamma=3.0)
    assert equilibrium_regime("idmts", v, p) == BAR
    assert printed_eq39(p, v) > 0 > bar_criterion(p, v)
    assert platoon_growth("idmts", p, v) > 1.0
    # stability falls with speed (corrected); the printed form calls both speeds stable
    q = p.replace(delta=0.9, gamma=1.5, v0=200 * KMH)
    assert bar_criterion(q, 30 * KMH) > 0 > bar_criterion(q, 120 * KMH)
    assert printed_eq39(q, 30 * KMH) > 0 and printed_eq39(q, 120 * KMH) > 0
    assert platoon_growth("idmts", q, 30 * KMH) < 1.0 < platoon_growth("idmts", q, 120 * KMH)


def test_fig4_fig5_simulation_dots_agree_away_from_boundary() -> None:
    d4 = fig4_data(n=20, n_sim=5)
    d5 = fig5_data(n=20, n_sim=5, a=2.31, b=2.52, s0=2.26, T=1.65)
    for d in (d4, d5):
        for pn in d["panels"]:
            ag = pn["agreement"]
            assert ag["n"] >= 20
            assert ag["agree_far"] == ag["n_far"] and ag["n_far"] >= ag["n"] - 3
            g = pn["grid"]
            assert g["margin"].shape == (20, 20)
    # Fig. 4: raising a never destabilises (columns of the stable mask are monotone in a)
    for pn in d4["panels"]:
        st = pn["grid"]["stable"].astype(int)
        assert np.all(np.diff(st, axis=0) >= 0)
        # printed Eq. (38) has the sign of Eq. (37) everywhere (it is right)
        assert np.all((pn["grid"]["eq38"] > 0) == pn["grid"]["stable"])


# -- Fig. 1 -------------------------------------------------------------------------------------
def test_fig1_equilibria_match_worked_example_and_simulation() -> None:
    times = {"t1": 10.0, "t2": 50.0, "t4": 350.0, "end": 360.0}
    d = fig1_data(times=times)
    e8, e2 = d["runs"][0.8]["equilibrium"], d["runs"][0.2]["equilibrium"]
    # the README's Conventions section: T 1.2 s, s0 2 m, gamma 3, 20 m/s, demand 0.3
    assert e8["gap_no_demand"] == pytest.approx(41, abs=0.5)
    assert e8["gap_demand"] == pytest.approx(84, abs=0.5)
    assert e2["gap_no_demand"] == pytest.approx(26, abs=0.5)
    assert e2["gap_demand"] == pytest.approx(38, abs=0.5)
    t = d["t"]
    k = int(np.argmax(t >= 349.0))
    for delta, e in ((0.8, e8), (0.2, e2)):
        add = d["runs"][delta]["additive"]
        assert np.all(add["regime"][t < 10.0] == 0)            # free driving before the merge
        assert np.allclose(add["v"][t < 10.0], d["driver"].v0)
        assert add["gap"][k] == pytest.approx(e["gap_demand"], rel=0.02)  # settled in the call
        assert add["regime"][k] == BAR
        assert not add["collided"]
    grow8 = e8["gap_demand"] - e8["gap_no_demand"]
    grow2 = e2["gap_demand"] - e2["gap_no_demand"]
    assert grow8 > 2 * grow2 > 0


def test_adaptation_table_onset_of_bar_for_the_risk_taker() -> None:
    tab = adaptation_table(deltas=(0.2,), demands=(0.0, 0.004, 0.006))
    onset = tab["bar_onset_demand"][0]
    assert 0.004 < onset < 0.006
    # below the onset demand the gap is CFR's s0 + vT, above it longer
    assert tab["gap"][0, 1] == pytest.approx(tab["cfr_gap"])
    assert tab["gap"][0, 2] > tab["cfr_gap"] + 1e-3


# -- Tables and Figs. 9-10 ----------------------------------------------------------------------
def _synthetic_params(pair_ids: list[int]) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for pid in pair_ids:
        base = {"pair_id": pid, "a": rng.uniform(0.8, 3), "b": rng.uniform(0.8, 3),
                "s0": rng.uniform(1, 4), "v0": rng.uniform(12, 30), "T": rng.uniform(0.6, 2),
                "n_evals": 10}
        rows.append(dict(base, model="idm+", delta=np.nan, gamma=np.nan,
                         rmse_cal=rng.uniform(1, 3), rmse_val=rng.uniform(1, 4)))
        rows.append(dict(base, model="idmts", delta=rng.uniform(0, 0.9),
                         gamma=float(rng.integers(1, 5)), rmse_cal=rng.uniform(1, 3),
                         rmse_val=rng.uniform(1, 4)))
    return pd.DataFrame(rows)


def test_summarize_and_table_layout() -> None:
    df = _synthetic_params(list(range(7)))
    s = summarize(df)
    a = df[df.model == "idmts"]["a"].to_numpy()
    assert s["idmts"]["a"] == pytest.approx((a.mean(), a.std(ddof=1), a.min(), a.max()))
    v0 = df[df.model == "idm+"]["v0"].to_numpy() * 3.6
    assert s["idm+"]["v0"][0] == pytest.approx(v0.mean())
    g = df[df.model == "idmts"]["gamma"].to_numpy()
    vals, counts = np.unique(g, return_counts=True)
    assert s["idmts"]["gamma"][0] == vals[np.argmax(counts)]
    assert "delta" not in s["idm+"]
    md = comparison_table(s, "5")
    assert "| a (m/s²) |" in md and "2.31" in md and "4.72" in md
    assert md.count("\n") == 11


def test_read_params_errors_name_file_column_and_line(tmp_path: Path) -> None:
    df = _synthetic_params([1, 2])
    df.drop(columns="T").to_csv(tmp_path / "params.csv", index=False)
    with pytest.raises(ValueError, match=r"params.csv.*missing column.*'T'"):
        read_params(tmp_path)
    bad = df.copy()
    bad["a"] = bad["a"].astype(object)
    bad.loc[2, "a"] = "fast"
    bad.to_csv(tmp_path / "params.csv", index=False)
    with pytest.raises(ValueError, match=r"column 'a'.*'fast' at line 4"):
        read_params(tmp_path)
    with pytest.raises(ValueError, match="no calibration result"):
        read_params(tmp_path / "nowhere")


def test_representative_pairs_rule() -> None:
    df = _synthetic_params([3, 5, 8, 9])
    df.loc[(df.pair_id == 8) & (df.model == "idmts"), "rmse_cal"] = 0.01
    chosen = representative_pairs(df, 2)
    assert chosen[0][0] == 8 and len(chosen) == 2


def test_fig9_simulation_scores_like_calibration() -> None:
    cal = pytest.importorskip("idmts_env.calibration.pipeline")
    from idmts_env.calibration.data import load_pairs

    batch = load_pairs(limit=3)
    df = _synthetic_params([int(p) for p in batch.pair_id])
    d = fig9_data(df, batch)
    assert len(d["pairs"]) == 2 and len(d["rmse"]) == 3
    k = cal.split_index(batch.n)
    for model in ("idm+", "idmts"):
        rows = df[df.model == model].set_index("pair_id").loc[batch.pair_id]
        X = cal.params_matrix(rows.reset_index(), model)[:, None, :]
        r_cal, _ = cal.simulate_rmse(model, batch, X, 0, k)
        r_val, _ = cal.simulate_rmse(model, batch, X, k, batch.n)
        for i in range(len(batch)):
            from idmts_env.analysis.trajectories import params_of

            sim = simulate_pair(batch, i, model, params_of(rows.reset_index().iloc[i]))
            assert sim["rmse_cal"] == pytest.approx(float(r_cal[i, 0]), rel=1e-9)
            assert sim["rmse_val"] == pytest.approx(float(r_val[i, 0]), rel=1e-9)
            assert sim["gap"].shape == (int(batch.n[i]),)


def test_paper_tables_are_complete() -> None:
    for t in ("3", "4", "5"):
        assert set(PAPER_TABLES[t]["idmts"]) == {"a", "b", "s0", "v0", "T", "delta", "gamma",
                                                 "rmse_cal", "rmse_val"}
        assert "delta" not in PAPER_TABLES[t]["idm+"]


# -- the command --------------------------------------------------------------------------------
def test_idmts_figures_quick_writes_every_figure(tmp_path: Path) -> None:
    pytest.importorskip("idmts_env.calibration.data")
    from idmts_env.calibration.data import load_pairs
    from idmts_env.cli import main

    batch = load_pairs(limit=4)
    cal = tmp_path / "cal"
    cal.mkdir()
    _synthetic_params([int(p) for p in batch.pair_id]).to_csv(cal / "params.csv", index=False)
    out = tmp_path / "figs"
    assert main(["figures", "--out", str(out), "--calibration", str(cal), "--quick",
                 "--table", f"normal={cal}"]) == 0
    text = (out / "report.md").read_text()
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["fig1_distraction.png", "fig2_equilibrium.png", "fig3_phase.png",
                    "fig4_stability_cfr.png", "fig5_stability_bar.png", "fig9_10_pairs.png",
                    "fig9_10_rmse.png"]
    for name in pngs:
        assert f"]({name})" in text
    assert "Table 5" in text and "Table 3 layout" in text
    assert main(["figures", "--out", str(out), "--calibration", str(tmp_path / "x")]) == 2


def test_full_ngsim_pairs_load_for_figures() -> None:
    from idmts_env.calibration.data import load_pairs

    batch = load_pairs(NGSIM_PAIRS, limit=2)
    df = _synthetic_params([int(p) for p in batch.pair_id])
    d = fig9_data(df, batch)
    assert all(np.isfinite(pr["models"]["idmts"]["rmse_cal"]) for pr in d["pairs"])
