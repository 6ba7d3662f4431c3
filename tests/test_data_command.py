"""`idmts data info` and `idmts data extract`, checked against figures computed here."""

import json

import numpy as np
import pandas as pd
import pytest

from conftest import FULL_DATA
from idmts_env import cli
from idmts_env.calibration.data import FT, load_pairs


def _info(capsys, *args):
    assert cli.main(["data", "info", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_info_of_the_full_file_matches_its_rows(capsys):
    d = _info(capsys, str(FULL_DATA))
    df = pd.read_csv(FULL_DATA)
    per_pair = df.groupby("pair_id")
    dur = per_pair["t"].max() - per_pair["t"].min()
    assert d["pairs"] == df.pair_id.nunique() == 228
    assert d["samples"] == len(df)
    assert d["hours"] == pytest.approx(dur.sum() / 3600)
    assert d["duration_s"]["median"] == pytest.approx(dur.median())
    assert d["follower_speed_ms"]["max"] == pytest.approx(per_pair["follower_v"].mean().max())
    assert d["gap_m"]["min"] == pytest.approx(df.spacing.min())
    assert d["periods"] == {k: int(v) for k, v in per_pair["period"].first().value_counts()
                            .items()}
    assert sum(d["lanes"].values()) == 228
    assert d["paper_filter"] == per_pair["paper_filter"].first().sum() == 115
    assert d["dt"] == pytest.approx(0.1)
    assert _info(capsys, str(FULL_DATA), "--filter", "paper")["pairs"] == 115


def test_extract_then_info_then_calibrate_input(tmp_path, ngsim_raw, capsys):
    out = tmp_path / "pairs.csv.gz"
    assert cli.main(["data", "extract", "--raw", str(ngsim_raw), "--out", str(out)]) == 0
    assert "pairs             1 " in capsys.readouterr().out
    b = load_pairs(out, paper_filter=True)
    # only vehicle 1 -> 2 survives: 70 s in one lane behind one car, 45 ft apart bumper to bumper
    assert len(b) == 1 and b.n[0] == 700
    assert np.allclose(b.gap[0], 45.0 * FT)
    d = _info(capsys, str(out))
    assert d["duration_s"]["max"] == pytest.approx(69.9)
    assert d["follower_speed_ms"]["mean"] == pytest.approx((30.0 * 699 + 50.0) / 700 * FT)
    # with trucks and short pairs: 3 behind 1 (truck) and 4 behind 2 (30 s) join
    out2 = tmp_path / "all.csv"
    assert cli.main(["data", "extract", "--raw", str(ngsim_raw), "--out", str(out2),
                     "--all-classes", "--min-duration", "20"]) == 0
    capsys.readouterr()
    assert _info(capsys, str(out2))["pairs"] == 3


def test_extract_never_overwrites_without_force(tmp_path, ngsim_raw, capsys):
    out = tmp_path / "pairs.csv"
    out.write_text("precious\n")
    assert cli.main(["data", "extract", "--raw", str(ngsim_raw), "--out", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert out.read_text() == "precious\n"
    assert cli.main(["data", "extract", "--raw", str(ngsim_raw), "--out", str(out),
                     "--force"]) == 0
    assert len(load_pairs(out)) == 1


@pytest.mark.parametrize("args,match", [
    (["info", "missing.csv"], "missing.csv: no such file"),
    (["extract", "--raw", "missing.csv", "--out", "x.csv"], "missing.csv: no such file"),
    (["extract", "--raw", "RAW", "--out", "pairs.parquet"], "must end in .csv"),
    (["extract", "--raw", "RAW", "--out", "x.csv", "--min-duration", "500"],
     "no leader-follower pair passes"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, ngsim_raw, capsys, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    args = [str(ngsim_raw) if a == "RAW" else a for a in args]
    assert cli.main(["data", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1
