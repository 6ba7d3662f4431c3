"""`idmts calibrate`: outputs, resume, serial / process / Dask equality, bad input."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.pipeline import RESULT_COLUMNS, CalibrationSettings, calibrate
from idmts_env.calibration.settings import RUN_DEFAULTS
from idmts_env.cli import main
from idmts_env.commands.calibrate import DEFAULTS
from idmts_env.paths import config_path

TINY = ["--pairs", "0,36,60,64,66", "--pop", "8", "--iters", "3", "--islands", "2",
        "--polish-starts", "2", "--polish-maxfev", "60", "--no-progress",
        "--models", "idm+,idmts"]


def run(tmp_path, name, *extra):
    out = tmp_path / name
    rc = main(["calibrate", *TINY, "--out", str(out), *extra])
    return rc, out


def test_outputs_layout_and_content(tmp_path, capsys):
    rc, out = run(tmp_path, "a", "--chunk-size", "2")
    assert rc == 0
    text = capsys.readouterr().out
    assert "RMSE calibration (m)" in text and "paper mean" in text
    params = pd.read_csv(out / "params.csv")
    assert list(params.columns) == list(RESULT_COLUMNS)
    assert len(params) == 10 and set(params.model) == {"idm+", "idmts"}
    plus = params[params.model == "idm+"]
    assert plus.delta.isna().all() and plus.gamma.isna().all()
    ts = params[params.model == "idmts"]
    assert ts.gamma.isin([1, 2, 3, 4]).all() and ts.delta.between(0, 0.9).all()
    assert params.v0.between(10.0 - 1e-9, 120 / 3.6 + 1e-9).all()       # m/s
    assert (params.n_evals >= 8 * 3).all()
    # the reported RMSEs are reproduced by the library on the same pairs and settings
    b = load_pairs(pairs=[0, 36, 60, 64, 66])
    s = CalibrationSettings(pop=8, iters=3, islands=2, polish_starts=2, polish_maxfev=60)
    df, _ = calibrate(b, "idm+", s)
    assert np.allclose(df.rmse_cal, plus.rmse_cal, rtol=1e-5)
    summary = (out / "summary.md").read_text()
    assert "v0 (km/h)" in summary and "m/s in params.csv" in summary
    for m in ("idm+", "idmts"):
        pop = yaml.safe_load((out / f"population_{m}.yaml").read_text())
        assert pop["model"] == m and pop["dist"] == "empirical" and len(pop["samples"]) == 5


def test_population_loads_into_driver_population(tmp_path):
    population = pytest.importorskip(
        "idmts_env.population", reason="idmts_env.population is not available yet")
    rc, out = run(tmp_path, "p")
    assert rc == 0
    params = pd.read_csv(out / "params.csv")
    for m in ("idm+", "idmts"):
        pop = population.DriverPopulation.from_yaml(out / f"population_{m}.yaml")
        assert pop.model == m
        d = pop.sample(200, np.random.default_rng(0))
        rows = params[params.model == m]
        # a bootstrap of the calibrated drivers: every draw is one of them, all fields jointly
        drawn = np.stack([d.a, d.b, d.s0, d.v0, d.T], axis=1)
        fitted = rows[["a", "b", "s0", "v0", "T"]].to_numpy()
        dist = np.abs(drawn[:, None, :] - fitted[None]).max(axis=2).min(axis=1)
        assert np.all(dist < 1e-4)
        if m == "idmts":
            assert set(np.unique(d.gamma)) <= {1.0, 2.0, 3.0, 4.0}


def test_resume_continues_and_equals_uninterrupted(tmp_path):
    rc, full = run(tmp_path, "full", "--chunk-size", "1")
    assert rc == 0
    rc, part = run(tmp_path, "part", "--chunk-size", "1")
    chunks = sorted((part / "chunks").glob("chunk-*.csv"))
    assert len(chunks) == 10
    # simulate an interruption: some chunks never written, no final files
    for f in chunks[::2]:
        f.unlink()
    (part / "params.csv").unlink()
    before = {f.name: f.stat().st_mtime_ns for f in (part / "chunks").glob("*.csv")}
    rc = main(["calibrate", *TINY, "--out", str(part), "--chunk-size", "3", "--resume"])
    assert rc == 0
    after = {f.name: f.stat().st_mtime_ns for f in (part / "chunks").glob("*.csv")}
    assert all(after[k] == v for k, v in before.items())      # finished chunks not redone
    a = pd.read_csv(full / "params.csv")
    b = pd.read_csv(part / "params.csv")
    pd.testing.assert_frame_equal(a, b)
    # resuming with other settings is refused
    rc = main(["calibrate", *TINY, "--out", str(part), "--seed", "5", "--resume"])
    assert rc == 2


def test_serial_workers_and_dask_identical(tmp_path):
    rc, serial = run(tmp_path, "serial", "--chunk-size", "5")
    assert rc == 0
    rc, procs = run(tmp_path, "procs", "--chunk-size", "2", "--workers", "2")
    assert rc == 0
    a = pd.read_csv(serial / "params.csv")
    pd.testing.assert_frame_equal(a, pd.read_csv(procs / "params.csv"))
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        rc, dk = run(tmp_path, "dask", "--chunk-size", "1", "--backend", "dask",
                     "--scheduler", cluster.scheduler_address)
    assert rc == 0
    pd.testing.assert_frame_equal(a, pd.read_csv(dk / "params.csv"))


@pytest.mark.parametrize("args, match", [
    (["--data", "{tmp}/missing.csv"], "missing.csv: no such file"),
    (["--data", "{tmp}/bad.csv"], "missing column"),
    (["--data", "{tmp}/nan.csv"], "line 4"),
    (["--pairs", "0,999999"], "999999"),
    (["--pairs", "zero"], "--pairs"),
    (["--models", "gipps"], "gipps"),
    (["--pop", "1"], "--pop"),
])
def test_bad_input_exit_2_one_line(tmp_path, capsys, args, match):
    pd.DataFrame({"pair_id": [0], "t": [0.0]}).to_csv(tmp_path / "bad.csv", index=False)
    d = pd.read_csv(Path(load_pairs().source)).head(50)
    d.loc[2, "leader_x"] = np.nan
    d.to_csv(tmp_path / "nan.csv", index=False)
    args = [a.format(tmp=tmp_path) for a in args]
    rc = main(["calibrate", "--no-progress", "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and match in err and "Traceback" not in err


def test_run_manifest_records_settings(tmp_path):
    rc, out = run(tmp_path, "m", "--method", "woa", "--gamma", "continuous",
                  "--gamma-max", "6")
    assert rc == 0
    man = json.loads((out / "run.json").read_text())
    assert man["settings"]["method"] == "woa" and man["settings"]["gamma_max"] == 6
    params = pd.read_csv(out / "params.csv")
    g = params[params.model == "idmts"].gamma
    assert g.between(1, 6).all() and not np.allclose(g, np.rint(g))


def test_default_config_lists_the_settings_defaults():
    cfg = yaml.safe_load(config_path("calibration", "default").read_text())
    cfg = {k.replace("-", "_"): v for k, v in cfg.items()}
    assert cfg == DEFAULTS
    assert DEFAULTS == {**RUN_DEFAULTS, **CalibrationSettings().to_dict()}
