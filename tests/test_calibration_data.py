"""Loading leader-follower pairs: bundled sample, raw NGSIM extraction, bad input."""

import gzip
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import write_ngsim_raw
from idmts_env.calibration.data import (
    FT,
    SAMPLE_PATH,
    DataError,
    extract_ngsim_pairs,
    load_any,
    load_pairs,
)

NGSIM_PAIRS = Path(__file__).parents[1] / "data" / "ngsim_i80_pairs.csv.gz"


def _pair_frame(n=50, pid=0, dt=0.1, gap0=10.0):
    t = np.arange(n) * dt
    lv = 10.0 + np.sin(t)
    lx = 100.0 + np.concatenate([[0], np.cumsum(0.5 * (lv[1:] + lv[:-1]) * dt)])
    fx = lx - 4.5 - gap0
    return pd.DataFrame({"pair_id": pid, "t": t, "leader_x": lx, "leader_v": lv,
                         "leader_length": 4.5, "follower_x": fx, "follower_v": lv})


def _write(tmp_path, df, name="pairs.csv"):
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def test_bundled_sample_is_small_and_consistent():
    assert SAMPLE_PATH.exists() and SAMPLE_PATH.stat().st_size < 2_000_000
    b = load_pairs()
    assert len(b) == 24 and b.t.shape[0] == 24
    assert np.all(b.duration >= 60.0)
    # observed gap = leader rear - follower front (the file's spacing column, rounded to 1 mm)
    P = np.arange(len(b))
    for p in P:
        k = b.n[p]
        gap = b.leader_x[p, :k] - b.follower_x[p, :k] - b.leader_length[p]
        assert np.allclose(gap, b.gap[p, :k], atol=3e-3)
        assert np.all(np.isnan(b.t[p, k:]))
    assert np.allclose(np.diff(b.t[0, : b.n[0]]), 0.1)
    # follower ids are unique per period (split by driver is possible)
    assert len(set(b.driver_keys())) == len(b)


def test_real_file_paper_filter_selects_115_pairs():
    b = load_pairs(NGSIM_PAIRS, paper_filter=True)
    assert len(b) == 115
    assert load_pairs(NGSIM_PAIRS, limit=3).pair_id.tolist() == [0, 1, 2]


def test_gap_from_positions_without_spacing_and_gzip(tmp_path):
    df = pd.concat([_pair_frame(pid=3, gap0=12.0), _pair_frame(pid=5, n=40, gap0=8.0)])
    p = tmp_path / "pairs.csv.gz"
    with gzip.open(p, "wt") as fh:
        df.to_csv(fh, index=False)
    b = load_pairs(p)
    assert b.pair_id.tolist() == [3, 5] and b.n.tolist() == [50, 40]
    assert np.allclose(b.gap[0, :50], 12.0) and np.allclose(b.gap[1, :40], 8.0)
    assert b.select([5]).n.tolist() == [40]


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.drop(columns=["leader_v"]), r"missing column\(s\) \['leader_v'\]"),
    (lambda d: d.assign(follower_v=d.follower_v.where(d.index != 7)), r"'follower_v'.*line 9"),
    (lambda d: d.assign(t=np.where(d.index == 10, d.t.iloc[9], d.t)), r"not increasing at line 12"),
    (lambda d: d.assign(t=np.where(d.index >= 20, d.t + 0.05, d.t)),
     r"irregular sampling at line 22"),
    (lambda d: d.assign(follower_x=np.where(d.index == 30, d.leader_x, d.follower_x)),
     r"pair 0: gap -4.500 m at line 32 is negative"),
    (lambda d: d.assign(follower_x=np.where(d.index == 4, d.follower_x - 900, d.follower_x)),
     r"line 6 is absurd"),
    (lambda d: d.assign(leader_v=np.where(d.index == 3, -1.0, d.leader_v)), r"negative.*line 5"),
    (lambda d: d.assign(pair_id=d.pair_id.where(d.index != 5)), r"'pair_id'.*line 7"),
    (lambda d: d.assign(pair_id=np.where(d.index == 5, 0.5, d.pair_id)), r"pair_id.*line 7"),
])
def test_bad_input_names_file_column_and_line(tmp_path, mutate, match):
    p = _write(tmp_path, mutate(_pair_frame()))
    with pytest.raises(DataError, match=match) as exc:
        load_pairs(p)
    assert str(p) in str(exc.value)


def test_unreadable_and_missing_files(tmp_path):
    with pytest.raises(DataError, match="no such file"):
        load_pairs(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv.gz"
    bad.write_bytes(b"not gzip at all")
    with pytest.raises(DataError, match="bad.csv.gz"):
        load_pairs(bad)
    with pytest.raises(DataError, match="paper_filter"):
        load_pairs(_write(tmp_path, _pair_frame()), paper_filter=True)


def test_feet_warning_with_evidence(tmp_path):
    d = _pair_frame()
    for c in ("leader_x", "follower_x", "leader_v", "follower_v", "leader_length"):
        d[c] = d[c] / FT
    with pytest.warns(UserWarning, match=r"look like feet.*leader_length 14\.8"):
        load_pairs(_write(tmp_path, d))


@pytest.mark.parametrize("header", [True, False])
def test_ngsim_raw_extraction_filters(tmp_path, header):
    p = write_ngsim_raw(tmp_path, header)
    pairs = extract_ngsim_pairs(p)
    # only 1 -> 2 survives: 3 is a truck, 4 follows for 30 s only, 2's lane change ends the pair
    assert pairs.pair_id.nunique() == 1
    assert pairs.leader_id.iloc[0] == 1 and pairs.follower_id.iloc[0] == 2
    assert len(pairs) == 700 and pairs.t.iloc[-1] == pytest.approx(69.9)
    assert np.allclose(pairs.spacing, (60.0 - 15.0) * FT)
    assert np.allclose(pairs.leader_v, 30.0 * FT)
    assert len(extract_ngsim_pairs(p, cars_only=False).groupby("pair_id")) == 2
    assert len(extract_ngsim_pairs(p, min_duration=20).groupby("pair_id")) == 2
    # initial speed difference of vehicle 2: 20 ft/s = 6.1 m/s
    assert extract_ngsim_pairs(p, min_initial_dv=5.0).pair_id.nunique() == 1
    assert extract_ngsim_pairs(p, min_initial_dv=7.0).empty
    b = load_any(p)
    assert len(b) == 1 and b.n[0] == 700


def test_ngsim_raw_missing_column(tmp_path):
    p = tmp_path / "raw.csv"
    pd.DataFrame({"Vehicle_ID": [1], "Frame_ID": [1], "Local_Y": [0.0]}).to_csv(p, index=False)
    with pytest.raises(DataError, match=r"missing NGSIM column\(s\).*v_Vel"):
        extract_ngsim_pairs(p)


def test_named_pair_ids_are_kept_as_given(tmp_path):
    d = _pair_frame()
    p = _write(tmp_path, d.assign(pair_id="jiang_101"))
    b = load_pairs(p)
    assert b.pair_id.tolist() == ["jiang_101"] and b.text_ids and b.keys() == ["jiang_101"]
    assert b.select(["jiang_101"]).n.tolist() == b.n.tolist()
    assert load_pairs(p, pairs=["jiang_101"]).pair_id.tolist() == ["jiang_101"]
    with pytest.raises(DataError, match="jiang_7"):
        b.select(["jiang_7"])
