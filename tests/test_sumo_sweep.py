"""SUMO scenario sweeps: grid expansion, identical rows on every backend (a Dask LocalCluster
included), demand scaling, resumption and bad grids."""

from __future__ import annotations

import csv

import pytest

pytest.importorskip("libsumo")
pytest.importorskip("sumo")

from idmts_env.cli import main  # noqa: E402
from idmts_env.sumo import SumoSimulation, example, parse_control, sumo_args  # noqa: E402
from idmts_env.sumo.sweep import (  # noqa: E402
    COLUMNS,
    expand,
    run_sweep,
    seeded_args,
    sweep_spec,
)

RING = {"example": "ring", "end": 4.0, "seeds": [0, 1], "scales": [0.5, 1.0]}


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_grid_expansion_and_defaults():
    spec = sweep_spec({"example": "road", "seeds": "0-2,7", "scales": "0.5,1",
                       "controls": ["idm=car=idm:a=1.5,b=2,s0=2,v0=30,T=1.2", "plain="],
                       "distractions": "none,stochastic"})
    runs = expand(spec)
    assert spec.seeds == (0, 1, 2, 7)
    assert len(runs) == 4 * 2 * 2 * 2 == len({(r.seed, r.controls, r.scale, r.distraction)
                                              for r in runs})
    # grid order: seeds slowest, distractions fastest
    assert [(r.seed, r.controls, r.scale, r.distraction) for r in runs[:3]] == [
        (0, "idm", 0.5, None), (0, "idm", 0.5, "stochastic"), (0, "idm", 1.0, None)]
    assert runs[-1].seed == 7 and runs[-1].control_spec == () and runs[-1].index == 31
    d = sweep_spec({"example": "ring"})
    assert (d.seeds, d.scales, d.distractions, d.end) == ((0,), (1.0,), (None,), 60.0)
    assert d.controls == (("idmts", ("car=idmts:ngsim_i80",)),)
    assert seeded_args(["sumo", "--seed", "42", "--end", "5"], 9) == [
        "sumo", "--seed", "9", "--end", "5"]


def test_serial_processes_and_dask_give_identical_rows(tmp_path):
    """The same grid serially in this process, in 2 local processes and on a Dask
    LocalCluster of 2 worker processes: the same file, byte for byte, in grid order."""
    pytest.importorskip("distributed")
    paths = {b: tmp_path / f"{b}.csv" for b in ("serial", "processes", "dask")}
    run_sweep(RING, paths["serial"], workers=0)
    run_sweep(RING, paths["processes"], workers=2)
    run_sweep(RING, paths["dask"], backend="dask", workers=2)
    text = paths["serial"].read_text()
    assert paths["processes"].read_text() == text == paths["dask"].read_text()
    rows = _rows(paths["serial"])
    assert list(rows[0]) == list(COLUMNS)
    assert [(r["seed"], r["scale"]) for r in rows] == [("0", "0.5"), ("0", "1.0"),
                                                        ("1", "0.5"), ("1", "1.0")]
    # the row of (seed 1, scale 1) is the run made directly with SumoSimulation
    sc = example("ring", tmp_path / "ring")
    args = seeded_args(sumo_args(sc.net, sc.routes, end=4.0, extra=["--scale", "1.0"]), 1)
    with SumoSimulation(args, [parse_control("car=idmts:ngsim_i80")], seed=1,
                        record=True) as sim:
        s = sim.run(4.0)
    r = rows[3]
    assert float(r["mean_speed"]) == s["mean_speed"] and int(r["vehicles"]) == 22
    assert float(r["min_ttc"]) == s["min_ttc"] and float(r["share_cfr"]) == s["share_cfr"]
    # the seed reaches the draws: the two seeds' rows differ
    assert rows[1]["mean_speed"] != rows[3]["mean_speed"]
    # on the ring, scale 0.5 keeps half of the 22 cars
    assert int(rows[0]["vehicles"]) == int(rows[2]["vehicles"]) == 11


def test_scale_multiplies_the_inflow(tmp_path):
    """On the road example (2,000 veh/h) SUMO inserts about 2000 scale t / 3600 vehicles in
    t seconds (below the insertion capacity of the two lanes: at scale 2 it is reached)."""
    rows = run_sweep({"example": "road", "end": 36.0, "scales": [0.5, 1.0, 1.5]},
                     tmp_path / "road.csv", workers=0)
    for r in rows:
        expected = 2000.0 * float(r["scale"]) * 36.0 / 3600.0
        assert abs(int(r["vehicles"]) - expected) <= 1.0, (r["scale"], r["vehicles"])
        assert int(r["controlled"]) == int(r["vehicles"])
        shares = sum(float(r[k]) for k in ("share_fdr", "share_cfr", "share_bar"))
        assert abs(shares - 1.0) < 1e-12


def test_resume_skips_finished_runs_and_keeps_order(tmp_path):
    out = tmp_path / "s.csv"
    first = {**RING, "seeds": [1], "scales": [1.0]}
    run_sweep(first, out, workers=0)
    before = out.read_text()
    with pytest.raises(ValueError, match="--resume"):
        run_sweep(RING, out, workers=0)
    assert out.read_text() == before
    new = []
    run_sweep(RING, out, workers=0, resume=True, progress=new.append)
    assert [(r["seed"], r["scale"]) for r in new] == [("0", "0.5"), ("0", "1.0"), ("1", "0.5")]
    fresh = tmp_path / "fresh.csv"
    run_sweep(RING, fresh, workers=0)
    assert out.read_text() == fresh.read_text()
    done = []
    run_sweep(RING, out, workers=0, resume=True, progress=done.append)
    assert done == [] and out.read_text() == fresh.read_text()


def test_failed_run_keeps_written_rows(tmp_path):
    out = tmp_path / "s.csv"
    grid = {"example": "ring", "end": 2.0, "controls": ["ok=car=idm:a=1,b=2,s0=2,v0=30,T=1",
                                                          "bad=bus=idm:a=1,b=2,s0=2,v0=30,T=1"]}
    with pytest.raises(ValueError, match="bus"):
        run_sweep(grid, out, workers=0)
    rows = _rows(out)
    assert [r["controls"] for r in rows] == ["ok"] and int(rows[0]["controlled"]) == 22


@pytest.mark.parametrize("grid, word", [
    ({"example": "ring", "seed": [0]}, "seed"),
    ({"example": "ring", "seeds": ["x"]}, "'x'"),
    ({"example": "ring", "seeds": [0, 0]}, "twice"),
    ({"example": "ring", "seeds": "3-1"}, "3-1"),
    ({"example": "ring", "scales": [-1]}, "scales"),
    ({"example": "ring", "scales": []}, "scales"),
    ({"example": "ring", "controls": ["nolabel"]}, "LABEL"),
    ({"example": "ring", "controls": ["x=car=foo:ngsim_i80"]}, "foo"),
    ({"example": "ring", "distractions": ["nosuch"]}, "nosuch"),
    ({"example": "ring", "end": 0}, "end"),
    ({"example": "loop"}, "loop"),
    ({"example": "ring", "net": "x.net.xml"}, "not both"),
    ({"net": "missing.net.xml", "routes": "r.rou.xml", "controls": ["plain="]}, "missing"),
    ({}, "example"),
])
def test_bad_grid_names_the_problem(grid, word):
    with pytest.raises((ValueError, FileNotFoundError), match=word):
        sweep_spec(grid)


def test_cli(tmp_path, capsys):
    out = tmp_path / "cli.csv"
    grid = tmp_path / "grid.yaml"
    grid.write_text("example: ring\nend: 2\nseeds: [3]\ncontrols:\n  idm: "
                    "car=idm:a=1.5,b=2,s0=2,v0=30,T=1.2\n  plain: null\n")
    assert main(["sumo-sweep", "--grid", str(grid), "--scales", "1", "--out", str(out),
                 "--workers", "0", "--no-progress"]) == 0
    rows = _rows(out)
    assert [(r["seed"], r["controls"]) for r in rows] == [("3", "idm"), ("3", "plain")]
    assert rows[1]["controlled"] == "0" and rows[0]["controlled"] == "22"
    assert rows[1]["share_fdr"] == rows[1]["share_cfr"] == "0.0"  # plain SUMO: no regimes
    before = out.read_text()
    bad_csv = tmp_path / "other.csv"
    bad_csv.write_text("a,b\n1,2\n")
    cases = [
        (["--grid", str(grid), "--out", str(out)], "--resume"),
        (["--grid", str(grid), "--out", str(bad_csv), "--resume"], "not a sweep CSV"),
        (["--grid", str(tmp_path / "none.yaml"), "--out", str(out)], "none.yaml"),
        (["--example", "ring", "--seeds", "1,x", "--out", str(tmp_path / "n.csv")], "'x'"),
        (["--example", "ring", "--out", str(tmp_path / "n.csv"), "--scheduler", "tcp://x:1"],
         "--backend dask"),
    ]
    for argv, word in cases:
        capsys.readouterr()
        assert main(["sumo-sweep", *argv, "--no-progress"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and word in err, err
    assert out.read_text() == before and bad_csv.read_text() == "a,b\n1,2\n"
    assert main(["sumo-sweep", "--grid", str(grid), "--seeds", "3,4", "--out", str(out),
                 "--resume", "--dry-run"]) == 0
    assert "seed 4, controls idm" in capsys.readouterr().out and out.read_text() == before


def test_seeds_matter_only_where_something_is_drawn(tmp_path):
    """Fixed IDM parameters on the ring: every seed gives the same summary (SUMO's --scale
    and the example do not depend on it); drivers drawn from a population differ by seed."""
    rows = run_sweep({"example": "ring", "end": 3.0, "seeds": [0, 1], "scales": [0.5],
                      "controls": ["idm=car=idm:a=1.5,b=2,s0=2,v0=30,T=1.2",
                                   "idmts=car=idmts:ngsim_i80"]}, tmp_path / "s.csv", workers=0)
    by = {(r["seed"], r["controls"]): r for r in rows}
    summary = list(COLUMNS[COLUMNS.index("duration"):])
    assert [by["0", "idm"][k] for k in summary] == [by["1", "idm"][k] for k in summary]
    assert by["0", "idmts"]["mean_speed"] != by["1", "idmts"]["mean_speed"]


@pytest.mark.parametrize("listener", ["nothing", "other"])
def test_wrong_dask_scheduler_is_one_clear_error(listener):
    """A local port with nothing listening, or with a server that is not Dask's: a one-line
    ValueError naming the address after the timeout, not a traceback (loopback only)."""
    import socket
    import threading

    pytest.importorskip("distributed")
    from idmts_env.parallel import dask_client

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    port = srv.getsockname()[1]
    stop = threading.Event()
    if listener == "nothing":
        srv.close()
    else:
        srv.listen(4)
        srv.settimeout(0.2)

        def serve():
            while not stop.is_set():
                try:
                    conn, _ = srv.accept()
                except OSError:
                    continue
                conn.sendall(b"HTTP/1.1 200 OK\r\n\r\n" + b"\xff" * 64)
                conn.close()

        threading.Thread(target=serve, daemon=True).start()
    addr = f"tcp://127.0.0.1:{port}"
    try:
        with pytest.raises(ValueError, match=f"--scheduler {addr}: no Dask scheduler there"):
            with dask_client(addr, 1, timeout=3):
                pass
    finally:
        stop.set()
        srv.close()
