"""SUMO coupling: the package's laws driving SUMO vehicles, checked against SUMO and the package."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

libsumo = pytest.importorskip("libsumo")
pytest.importorskip("sumo")

from idmts_env.cli import main  # noqa: E402
from idmts_env.impairment import impairment_from_config, make_impairment  # noqa: E402
from idmts_env.models import DriverParams  # noqa: E402
from idmts_env.sim import follow_leader  # noqa: E402
from idmts_env.sumo import (  # noqa: E402
    DRIVER_BLOCK,
    Control,
    SumoSimulation,
    parse_control,
    straight_road,
    sumo_args,
)
from idmts_env.sumo.scenarios import _netconvert, example, ring_road  # noqa: E402

IDM_P = DriverParams(a=1.5, b=2.0, s0=2.0, v0=30.0, T=1.2)
DT = 0.1


USER_IDM = ('<vType id="car" carFollowModel="IDM" length="5" minGap="2.5" accel="2.6" '
            'decel="4.5" emergencyDecel="9" tau="1.0" sigma="0" speedDev="0" maxSpeed="33"/>')
"""A user-style SUMO IDM type (SUMO's docs' attributes, deterministic)."""
USER_IDM_CONTROL = "car=idm:a=2.6,b=4.5,s0=2.5,v0=33,T=1.0"
"""The package's IDM with ``USER_IDM``'s parameters."""


@pytest.fixture(scope="module")
def line_net(tmp_path_factory):
    d = tmp_path_factory.mktemp("line")
    net = d / "line.net.xml"
    _netconvert(d, '<nodes><node id="A" x="0" y="0"/><node id="B" x="5000" y="0"/></nodes>',
                '<edges><edge id="E" from="A" to="B" numLanes="1" speed="40"/></edges>', net)
    return d, net


def _routes(d, p: DriverParams, follower_type: str):
    """A replayed leader "L" (no checks) 40 m ahead of a follower "F" of ``follower_type``:
    "sidm" is SUMO's IDM with ``p``; "car" a Krauss type with the same accel, minGap, maxSpeed."""
    path = d / f"r_{follower_type}.rou.xml"
    path.write_text(f"""<routes>
<vType id="lead" length="5" minGap="2" accel="9" decel="9" emergencyDecel="9" sigma="0"
       speedDev="0" maxSpeed="40"/>
<vType id="sidm" length="5" minGap="{p.s0}" accel="{p.a}" decel="{p.b}" emergencyDecel="9"
       sigma="0" speedDev="0" maxSpeed="{p.v0}" tau="{p.T}" carFollowModel="IDM" delta="4"
       stepping="{DT}"/>
<vType id="car" length="5" minGap="{p.s0}" accel="{p.a}" decel="9" emergencyDecel="9"
       sigma="0" speedDev="0" maxSpeed="{p.v0}"/>
<route id="r" edges="E"/>
<vehicle id="L" type="lead" route="r" depart="0" departPos="80" departSpeed="15"/>
<vehicle id="F" type="{follower_type}" route="r" depart="0" departPos="40" departSpeed="15"/>
</routes>""")
    return path


def _replay(sim: SumoSimulation, leader_v: np.ndarray, states: list | None = None) -> np.ndarray:
    """Step with the leader's speed set from ``leader_v``; rows t, leader x, v, follower x, v;
    ``states`` collects ``driver_state()`` after each step (the state at that row's t)."""
    while "L" not in sim.vehicle_type:
        sim.step()
    veh = sim.ts.vehicle
    veh.setSpeedMode("L", 0)
    out = []
    for k in range(len(leader_v)):
        out.append((sim.time, veh.getLanePosition("L"), veh.getSpeed("L"),
                    veh.getLanePosition("F"), veh.getSpeed("F")))
        veh.setSpeed("L", float(leader_v[min(k + 1, len(leader_v) - 1)]))
        sim.step()
        if states is not None:
            states.append({k: np.copy(v) for k, v in sim.driver_state().items()})
    return np.array(out)


def _profile(n: int, stop: bool = False) -> np.ndarray:
    t = np.arange(n) * DT
    v = 15 + 5 * np.sin(2 * np.pi * t / 40) - 6 * np.clip((t - 50) / 10, 0, 1) * np.clip(
        (90 - t) / 10, 0, 1)
    if stop:  # an emergency stop at 6 m/s2 from t = 30 s, 20 s standing, then off again
        v = np.where(t < 30, v, np.maximum(v[300] - 6.0 * (t - 30), 0.0))
        v = np.where(t < 55, v, np.minimum(1.0 * (t - 55), 15.0))
    return np.clip(v, 0.0, None)


def test_parse_control():
    c = parse_control("car=idm:a=1.5,b=2.0,s0=2.0,v0=30,T=1.2")
    assert c.vtype == "car" and c.model == "idm" and c.params.v0 == 30.0
    c = parse_control("truck=idmts:ngsim_i80")
    assert c.model == "idmts" and c.population is not None
    for bad, word in [("car", "VTYPE=MODEL:SOURCE"), ("car=foo:ngsim_i80", "unknown model"),
                      ("car=idm:a=1.5,b=2", "missing"), ("car=idm:a=x,b=2,s0=2,v0=3,T=1", "'x'"),
                      ("car=idm:a=-1,b=2,s0=2,v0=30,T=1", "DriverParams.a"),
                      ("car=idm:q=1", "bad parameter")]:
        with pytest.raises(ValueError, match=word):
            parse_control(bad)
    with pytest.raises(FileNotFoundError):
        parse_control("car=idmts:no_such_population")


def test_idm_reproduces_sumo_idm(line_net):
    """Package-driven IDM == SUMO's own IDM (carFollowModel="IDM", delta=4, stepping = step,
    ballistic) behind the same replayed leader; and == follow_leader."""
    d, net = line_net
    lv = _profile(1200)
    with SumoSimulation(sumo_args(net, _routes(d, IDM_P, "sidm"))) as sim:
        ref = _replay(sim, lv)
    with SumoSimulation(sumo_args(net, _routes(d, IDM_P, "car")),
                        {"car": Control("car", "idm", params=IDM_P)}, speed_mode=30) as sim:
        got = _replay(sim, lv)
    np.testing.assert_array_equal(ref[:, 1], got[:, 1])  # the same leader
    gap_ref = ref[:, 1] - 5.0 - ref[:, 3]
    gap = got[:, 1] - 5.0 - got[:, 3]
    rmse = float(np.sqrt(np.mean((gap - gap_ref) ** 2)))
    assert rmse < 1e-3, rmse
    assert np.abs(gap - gap_ref).max() < 1e-6
    tr = follow_leader("idm", IDM_P, got[:, 0], got[:, 1], got[:, 2], 5.0, got[0, 3], got[0, 4])
    assert np.abs(tr.x - got[:, 3]).max() < 1e-6
    assert np.abs(tr.v - got[:, 4]).max() < 1e-6


def test_idmts_equals_follow_leader(line_net):
    """IDMTS under SUMO behind a replayed leader that stops hard (exact stop) with a phone
    call (demand 0.4 during 10-40 s) == follow_leader with the same leader and demand."""
    d, net = line_net
    p = DriverParams(a=1.8, b=2.2, s0=2.0, v0=30.0, T=1.4, delta=0.6, gamma=2.5)
    lv = _profile(900, stop=True)
    sched = {"type": "fixed", "intervals": [[10.0, 40.0]], "demand": 0.4}
    with SumoSimulation(sumo_args(net, _routes(d, p, "car")),
                        {"car": Control("car", "idmts", params=p)}, distraction=sched,
                        speed_mode=30) as sim:
        got = _replay(sim, lv)
        state = sim.driver_state()
        assert list(state["id"]) == ["F"]
    t = got[:, 0]
    # the demand the driver saw at t_k (the schedule is read at each step's t_k)
    demand = np.where((t >= 10.0) & (t < 40.0), 0.4, 0.0)
    tr = follow_leader("idmts", p, t, got[:, 1], got[:, 2], 5.0, got[0, 3], got[0, 4],
                       demand=demand)
    assert np.any(got[:, 4] == 0.0)  # the follower stopped
    assert np.any(tr.regime == 2)  # behaviour adaptation acted
    assert np.abs(tr.x - got[:, 3]).max() < 1e-6
    assert np.abs(tr.v - got[:, 4]).max() < 1e-6


def test_impaired_idmts_equals_follow_leader(line_net):
    """An impaired IDMTS driver under SUMO (a message task during 10-40 s: 0.4 s reaction
    delay, glances away, perception errors) == follow_leader with the same impairment and
    draws; its impairment, glances, regime, task saturation and demand are readable per step."""
    d, net = line_net
    p = DriverParams(a=1.8, b=2.2, s0=2.0, v0=30.0, T=1.4, delta=0.6, gamma=2.5)
    lv = _profile(700)
    spec = {"reaction_delay": 0.4, "glances": "default", "noise": "default"}
    sched = {"type": "fixed", "intervals": [[10.0, 40.0]], "demand": 0.4, "task": "message"}
    runs = {}
    for imp in (spec, False):
        states: list = []
        with SumoSimulation(sumo_args(net, _routes(d, p, "car")),
                            {"car": Control("car", "idmts", params=p, impairment=imp)},
                            distraction=sched, speed_mode=30, seed=3) as sim:
            runs[bool(imp)] = (_replay(sim, lv, states), states)
    got, states = runs[True]
    t, n = got[:, 0], len(got)
    task = (t >= 10.0) & (t < 40.0)
    demand = np.where(task, 0.4, 0.0)
    # the SUMO coupling's draws: row 0 of block 0's plan, i.e. trajectory 0 of a follow_leader
    # batch of DRIVER_BLOCK trajectories in which only trajectory 0 is impaired
    batch = (DRIVER_BLOCK, n)
    impaired = np.zeros(batch, dtype=bool)
    impaired[0] = task
    tr = follow_leader("idmts", p, np.broadcast_to(t, batch), np.broadcast_to(got[:, 1], batch),
                       np.broadcast_to(got[:, 2], batch), 5.0, got[0, 3], got[0, 4],
                       demand=np.broadcast_to(demand, batch), impairment=make_impairment(spec),
                       impaired=impaired, seed=np.random.default_rng([3, 2, 0]))
    assert np.abs(tr.x[0] - got[:, 3]).max() < 1e-6
    assert np.abs(tr.v[0] - got[:, 4]).max() < 1e-6
    # the impairment changed the driving (the unimpaired run differs by decimetres)
    assert np.abs(runs[False][0][:, 3] - got[:, 3]).max() > 0.1
    imp = np.array([st["impaired"][0] for st in states])
    glancing = np.array([st["glancing"][0] for st in states])
    np.testing.assert_array_equal(imp, task)
    assert glancing[task].mean() > 0.2 and not glancing[~task].any()
    np.testing.assert_array_equal([st["demand"][0] for st in states], demand)
    np.testing.assert_array_equal([st["regime"][0] for st in states], tr.regime[0])
    # without a task the driver sees the true stimulus: TS = v T / s (Eq. 3, demand 0)
    ts = np.array([st["task_saturation"][0] for st in states])
    gap = got[:, 1] - 5.0 - got[:, 3]
    after = t >= 45.0
    np.testing.assert_allclose(ts[after], got[after, 4] * p.T / gap[after], rtol=1e-9)


def test_impairment_needs_a_schedule(line_net):
    d, net = line_net
    with pytest.raises(ValueError, match="distraction schedule"):
        SumoSimulation(sumo_args(net, _routes(d, IDM_P, "car")),
                       [Control("car", "idmts", params=IDM_P)], impairment="default")
    with pytest.raises(ValueError, match="unknown task kind 'txt'"):
        Control("car", "idmts", params=IDM_P, impairment="txt")


def test_entering_leaving_and_fcd(tmp_path):
    sc = straight_road(tmp_path / "road", length=300.0, lanes=2, flow=1800.0, end=40.0)
    with SumoSimulation(sumo_args(sc.net, sc.routes),
                        [parse_control("car=idmts:ngsim_i80")], record=True) as sim:
        frames = []
        summary = sim.run(60.0, fcd=frames.append)
        assert sim.n_drivers == summary["vehicles"] > 10
        assert summary["arrived"] > 0 and len(sim.driver) < sim.n_drivers
        st = sim.driver_state()
        assert set(st) >= {"id", "acc", "regime", "task_saturation", "demand"}
    assert abs(sum(summary[f"share_{r}"] for r in ("fdr", "cfr", "bar")) - 1.0) < 1e-9
    assert summary["flow"] > 0 and summary["mean_speed"] > 0
    assert all(np.all(f["regime"] >= 0) for f in frames if len(f["id"]))


def test_cli_example_and_errors(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sumo", "--example", "ring", "--end", "10", "--fcd", "fcd.csv",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "fcd.csv").open()))
    assert list(rows[0]) == ["t", "id", "x", "v", "gap", "lane", "regime", "task_saturation"]
    assert len({r["id"] for r in rows}) == 22 and {r["regime"] for r in rows} <= {
        "FDR", "CFR", "BAR"}
    s = json.loads((out / "summary.json").read_text())
    assert s["controlled"] == 22 and "min_ttc" in s
    assert (out / "sumo_warnings.log").exists() and s["sumo_warnings"] == 0
    assert (out / "time_space.png").stat().st_size > 1000
    assert main(["sumo", "--example", "ring", "--plain", "--end", "5"]) == 0
    sc = straight_road(tmp_path / "road", length=300.0, lanes=1, flow=900.0, end=20.0)
    bad_xml = tmp_path / "bad.rou.xml"
    bad_xml.write_text("<routes><vType id='car'</routes>")
    bad_cfg = tmp_path / "bad.sumocfg"
    bad_cfg.write_text(sc.sumocfg.read_text().replace("road.net.xml", "gone.net.xml"))
    cases = [
        (["--net", str(tmp_path / "nope.net.xml"), "--routes", str(sc.routes)], "nope.net.xml"),
        (["--sumocfg", str(bad_cfg)], "gone.net.xml"),
        (["--net", str(sc.net), "--routes", str(bad_xml)], "bad.rou.xml"),
        (["--net", str(sc.net), "--routes", str(sc.routes), "--control", "bus=idm:ngsim_i80"],
         "bus"),
        (["--net", str(sc.net), "--routes", str(sc.routes), "--control",
          "car=idm:a=1,b=2,s0=2,v0=-3,T=1"], "v0"),
    ]
    for argv, word in cases:
        capsys.readouterr()
        assert main(["sumo", *argv, "--end", "5"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and word in err, err


@pytest.mark.parametrize("impairment", [None, "default"])
def test_traci_backend_matches_libsumo(tmp_path, impairment):
    pytest.importorskip("traci")
    sc = straight_road(tmp_path / "road", length=300.0, lanes=2, flow=1800.0, end=20.0)
    extra = {} if impairment is None else {
        "distraction": {"type": "fixed", "intervals": [[5.0, 15.0]], "task": "message"},
        "impairment": impairment}
    out = []
    for backend in ("libsumo", "traci"):
        with SumoSimulation(sumo_args(sc.net, sc.routes), [parse_control("car=idmts:ngsim_i80")],
                            record=True, backend=backend, **extra) as sim:
            out.append(sim.run(30.0))
    assert out[0] == out[1] and out[0]["vehicles"] > 5
    assert (out[0]["share_glancing"] > 0) == (impairment is not None)


def test_impairment_resolution():
    """A control's own impairment, else the simulation's, else none; False switches it off."""
    sim_wide = impairment_from_config("default")
    own = Control("car", "idmts", params=IDM_P, impairment="message")
    assert own.task_impairments(sim_wide).of("phone_call").glances is not None
    plain = Control("car", "idmts", params=IDM_P)
    assert plain.task_impairments(sim_wide) is sim_wide and plain.task_impairments() is None
    off = Control("car", "idmts", params=IDM_P, impairment=False)
    assert off.task_impairments(sim_wide) is None


def test_merge_example_both_origins(tmp_path):
    """The generated merge corridor: the ramp feeds the acceleration lane, which ends; IDMTS
    drivers from the main road and from the ramp both enter, and ramp drivers merge."""
    import xml.etree.ElementTree as ET

    sc = example("merge", tmp_path / "merge")
    conns = {(c.get("from"), int(c.get("fromLane")), c.get("to"), int(c.get("toLane")))
             for c in ET.parse(sc.net).getroot().iter("connection")
             if not c.get("from").startswith(":")}
    assert ("ramp", 0, "merge", 0) in conns and ("main_in", 0, "merge", 1) in conns
    assert not any(f == "merge" and fl == 0 for f, fl, _, _ in conns)  # the lane ends
    seen: dict[str, set[str]] = {"main": set(), "ramp": set()}
    merged = set()
    with SumoSimulation(sumo_args(sc.net, sc.routes), [parse_control("car=idmts:ngsim_i80")],
                        seed=2) as sim:
        while sim.time < 45.0:
            sim.step()
            st = sim.driver_state()
            assert np.all((st["regime"] >= 0) & (st["regime"] <= 2))
            for vid in st["id"]:
                seen[vid.split(".")[0]].add(vid)
                if vid.startswith("ramp.") and sim.ts.vehicle.getRoadID(vid) == "main_out":
                    merged.add(vid)
        assert sim.n_drivers == len(seen["main"]) + len(seen["ramp"])
    # 45 s at 2,400 and 600 veh/h: about 30 and 7 vehicles
    assert len(seen["main"]) >= 15 and len(seen["ramp"]) >= 3
    assert merged


def test_cli_merge_with_impairment(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sumo", "--example", "merge", "--end", "20", "--distraction",
                 "{type: fixed, intervals: [[5, 15]], demand: 0.4, task: message}",
                 "--impairment", "default", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    # every controlled driver is impaired during 5-15 s of the 20 s: ~half its vehicle-steps
    assert 0.3 < s["share_impaired"] < 0.8 and 0 < s["share_glancing"] < s["share_impaired"]
    for argv, word in [(["--impairment", "default"], "--distraction"),
                       (["--distraction", "fixed", "--impairment", "txt"], "txt"),
                       (["--distraction", "{type: fixed", "--impairment", "default"],
                        "malformed")]:
        capsys.readouterr()
        assert main(["sumo", "--example", "merge", "--end", "2", *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and word in err, err


def test_safety_counts_and_teleporting_vehicles_in_the_summary(tmp_path):
    # SUMO's own collision, teleport and emergency-stop counts are reported (0 on the ring),
    # and a teleporting vehicle (SUMO reports about -1e9 m/s) leaves the mean speed alone
    from idmts_env.sumo.control import _Metrics
    from idmts_env.sumo.sweep import SUMMARY_COLUMNS

    sc = ring_road(tmp_path / "ring")
    with SumoSimulation(sumo_args(sc.net, sc.routes), [parse_control("car=idmts:ngsim_i80")],
                        record=True) as sim:
        s = sim.run(10.0)
    for key in ("collisions", "teleports", "emergency_stops", "teleporting_steps"):
        assert isinstance(s[key], int) and s[key] == 0, key
    assert {"collisions", "teleports", "emergency_stops"} <= set(SUMMARY_COLUMNS)
    m = _Metrics()
    v = np.array([10.0, -1.07e9, 14.0])
    m.step(0.0, np.full(3, -1), np.full(3, 18.0), np.full(3, 2.0), np.full(3, 12.0), v,
           np.array([0.0, -9.0, -4.0]), np.arange(3))
    assert m.summary()["mean_speed"] == pytest.approx(12.0)
    assert m.summary()["hard_braking"] == 1          # the teleporting vehicle's -9 not counted
    assert m.summary()["min_ttc"] == pytest.approx(10.0)   # 20 m closed at 2 m/s


def test_the_compiled_step_measures_equal_the_safety_definitions():
    # measure_step against idmts_env.safety's min_time_to_collision and HardBrakingEvents on
    # random frames: leaders among the vehicles, other leaders, none; teleporting vehicles
    from idmts_env.safety import HARD_BRAKING, HardBrakingEvents, min_time_to_collision
    from idmts_env.sumo.control import NO_LEADER, measure_step

    rng = np.random.default_rng(5)
    ev = HardBrakingEvents(HARD_BRAKING)
    below = np.zeros(40, dtype=bool)
    total = 0
    for _ in range(30):
        n = 25
        keys = rng.choice(40, n, replace=False)
        v = rng.uniform(0, 30, n)
        v[rng.random(n) < 0.1] = -1.07e9
        li = rng.integers(-2, n, n)
        li[(li >= 0) & (v[np.maximum(li, 0)] < 0)] = NO_LEADER
        dist = rng.uniform(-1, 60, n)
        mg = rng.uniform(0.5, 3, n)
        vx = rng.uniform(0, 30, n)
        acc = rng.uniform(-6, 2, n)
        ssum, count, ttc, events = measure_step(li, dist, mg, vx, v, acc, keys, below,
                                                HARD_BRAKING)
        on = v >= 0
        has = on & (li != NO_LEADER)
        vl = np.where(li >= 0, v[np.maximum(li, 0)], vx)
        assert count == on.sum() and ssum == pytest.approx(v[on].sum())
        assert ttc == min_time_to_collision((dist + mg)[has], (v - vl)[has])
        assert events == sum(ev.update(int(k), a) for k, a in zip(keys[on], acc[on], strict=True))
        total += events
    assert total > 0


def test_braking_is_held_within_the_types_emergency_decel(line_net):
    # a tailgater (T 0.5 s, s0 1 m) closes up behind the replayed leader, which then stops
    # dead from 15 m/s in one step: stopping within the gap needs about 15 m/s2, more than
    # the follower type's emergencyDecel (9 m/s2); the follower brakes at 9 m/s2 instead,
    # every such step counted, and nothing rewrites SUMO's previous speed beyond it
    d, net = line_net
    p = DriverParams(a=1.8, b=2.2, s0=1.0, v0=30.0, T=0.5, delta=0.0, gamma=2.0)
    lv = np.r_[np.full(300, 15.0), np.zeros(60)]
    args = sumo_args(net, _routes(d, p, "car"), extra=["--collision.action", "warn"])
    # driver_to_sumo off: with the driver's b as its decel, SUMO would (rightly) refuse to
    # insert the follower at 15 m/s 35 m behind the leader
    with SumoSimulation(args, {"car": Control("car", "idmts", params=p)}, speed_mode=0,
                        record=True, driver_to_sumo=False) as sim:
        got = _replay(sim, lv)
        s = sim.summary()
    assert s["collisions"] >= 1              # 9 m/s2 from 15 m/s needs 12.5 m: it hits
    v = got[:, 4]
    decel = -np.diff(v) / DT
    assert s["decel_capped"] >= 3
    assert decel.max() <= 9.0 + 1e-9 and decel.max() > 8.9       # braked at, not beyond
    # the positions imply no harder braking either: a step moves at least the distance of
    # braking at 9 m/s2 (its full length, or to the stop inside it)
    dx = np.diff(got[:, 3])
    least = np.where(v[:-1] > 9.0 * DT, v[:-1] * DT - 0.5 * 9.0 * DT**2, v[:-1] ** 2 / 18.0)
    assert np.all(dx >= least - 1e-6)


def test_the_lanes_speed_limit_caps_the_desired_speed(tmp_path):
    # a 15 m/s road, drivers wishing 30 m/s, SUMO's checks off (speed mode 0): the law's v0
    # is the speed the lane allows (limit x speedFactor 1), so they settle at 15 m/s; without
    # the cap they would pass it
    net = tmp_path / "slow.net.xml"
    _netconvert(tmp_path, '<nodes><node id="A" x="0" y="0"/><node id="B" x="5000" y="0"/>'
                '</nodes>', '<edges><edge id="E" from="A" to="B" numLanes="1" speed="15"/>'
                '</edges>', net)
    p = DriverParams(a=1.5, b=2.0, s0=2.0, v0=30.0, T=1.2, delta=0.5, gamma=2.0)
    routes = tmp_path / "r.rou.xml"
    routes.write_text("""<routes>
<vType id="car" length="5" minGap="2" accel="3" decel="9" emergencyDecel="9" sigma="0"
       speedDev="0" maxSpeed="40"/>
<route id="r" edges="E"/>
<vehicle id="F" type="car" route="r" depart="0" departPos="10" departSpeed="10"/>
</routes>""")
    top = {}
    for limits in (True, False):
        with SumoSimulation(sumo_args(net, routes), {"car": Control("car", "idmts", params=p)},
                            speed_mode=0, speed_limits=limits) as sim:
            speeds = []
            for _ in range(600):
                sim.step()
                speeds.append(sim.ts.vehicle.getSpeed("F"))
        top[limits] = max(speeds)
        assert speeds[-1] == pytest.approx(top[limits], abs=0.5)       # settled
    assert 14.9 < top[True] <= 15.0 + 1e-9
    assert top[False] > 20.0


def test_bad_cli_input_is_one_line_before_the_run(tmp_path, capsys):
    # each mistake a SUMO user can make on the command line exits 2 with one line naming it
    sc = straight_road(tmp_path / "road", length=300.0, lanes=1, flow=900.0, end=20.0)
    base = ["--net", str(sc.net), "--routes", str(sc.routes)]
    a_file = tmp_path / "taken"
    a_file.write_text("keep me")
    cases = [
        ([*base, "--end", "0"], "--end"),
        ([*base, "--speed-mode", "999"], "--speed-mode"),
        ([*base, "--control", "car=idm:a=1,b=2,s0=2,v0=30,T=1,T=5"], "'T' given twice"),
        ([*base, "--control", "car=idm:a=1,b=2,s0=2,v0=30,T=1,delta=0.5"], "'delta'"),
        ([*base, "--control", "car=idm:ngsim_i80", "--control", "car=idmts:ngsim_i80"],
         "controlled twice"),
        (["--example", "ring", "--net", str(sc.net)], "--example"),
        ([*base, "--plain", "--control", "car=idm:ngsim_i80"], "--plain"),
        ([*base, "--fcd", "/proc/nope/x.csv"], "--fcd"),
        ([*base, "--out", str(a_file)], "--out"),
        ([*base, "--end", "5", "--warmup", "5"], "--warmup"),
    ]
    for argv, word in cases:
        capsys.readouterr()
        code = main(["sumo", *argv] + ([] if "--end" in argv else ["--end", "5"]))
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and word in err, (argv, err)
    assert a_file.read_text() == "keep me"   # nothing already written is lost


def test_a_type_distribution_is_controlled_through_its_members(tmp_path):
    # <vTypeDistribution id="mix"> as SUMO's docs write it: --control mix=... drives every
    # member type (it used to control nothing)
    sc = straight_road(tmp_path / "road", length=300.0, lanes=1, flow=900.0, end=20.0)
    text = sc.routes.read_text()
    vtype = next(line for line in text.splitlines() if "<vType" in line).strip()
    second = vtype.replace('id="car"', 'id="van"').replace('length="5"', 'length="6"')
    text = text.replace(vtype, f'<vTypeDistribution id="mix">{vtype}{second}'
                               f'</vTypeDistribution>').replace('type="car"', 'type="mix"')
    routes = tmp_path / "mix.rou.xml"
    routes.write_text(text)
    out = tmp_path / "out"
    assert main(["sumo", "--net", str(sc.net), "--routes", str(routes), "--control",
                 "mix=idm:a=1.4,b=2,s0=2,v0=30,T=1.2", "--end", "20", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["controlled"] == s["vehicles"] > 0


def test_in_a_signalised_grid_the_package_idm_is_sumos_idm(tmp_path):
    # a 3 x 3 grid of traffic lights, a user-style IDM vType; with the defaults (speed mode 24,
    # lights in the law) the package's IDM has no collision, teleport, emergency stop or
    # overridden command, and SUMO's own IDM's arrivals, mean speed and travel time
    from idmts_env.sumo import city_grid

    sc = city_grid(tmp_path / "grid", size=3, flow=120.0, end=200.0, vtype_xml=USER_IDM)
    out = {}
    for name, controls in (("sumo", []), ("law", [parse_control(USER_IDM_CONTROL)])):
        with SumoSimulation(sumo_args(sc.net, sc.routes, end=500.0), controls,
                            record=True) as sim:
            out[name] = sim.run(500.0)
    ref, got = out["sumo"], out["law"]
    assert got["controlled"] == got["vehicles"] == ref["vehicles"] > 100
    assert got["arrived"] == ref["arrived"] == ref["vehicles"]
    for key in ("collisions", "teleports", "emergency_stops"):
        assert got[key] == 0, key
    assert got["clipped"] == 0.0 and got["red_light_stops"] > 0
    assert got["mean_speed"] == pytest.approx(ref["mean_speed"], rel=0.03)
    assert got["mean_travel_time"] == pytest.approx(ref["mean_travel_time"], rel=0.03)
    # without the lights in the law, SUMO's red-light backstop has to brake for it
    with SumoSimulation(sumo_args(sc.net, sc.routes, end=500.0),
                        [parse_control(USER_IDM_CONTROL)], record=True,
                        traffic_lights=False) as sim:
        blind = sim.run(500.0)
    assert blind["emergency_stops"] > 0 and blind["clipped"] > 0.0


def test_the_merge_example_is_safe_under_the_default_speed_mode(tmp_path):
    # ramp vehicles stop before the end of the acceleration lane by the law (lane ends are
    # standing leaders) instead of by SUMO's emergency stop
    from idmts_env.sumo import merge_road

    sc = merge_road(tmp_path / "merge", end=120.0)
    runs = {}
    for ends in (True, False):
        with SumoSimulation(sumo_args(sc.net, sc.routes, end=150.0),
                            [parse_control("car=idmts:ngsim_i80")], record=True,
                            lane_ends=ends) as sim:
            runs[ends] = sim.run(150.0)
    s = runs[True]
    assert s["collisions"] == s["teleports"] == s["emergency_stops"] == 0
    assert s["clipped"] == 0.0
    assert runs[False]["emergency_stops"] > 0


def test_sumo_judges_each_controlled_vehicle_by_its_driver(tmp_path):
    # SUMO's lane-change gap checks and spacing read accel, decel, tau and minGap: each
    # controlled vehicle gets its own driver's a, b, T and s0 (the type's stay the type's)
    sc = straight_road(tmp_path / "road", length=300.0, lanes=2, flow=1800.0, end=20.0)
    with SumoSimulation(sumo_args(sc.net, sc.routes),
                        [parse_control("car=idmts:ngsim_i80")]) as sim:
        for _ in range(100):
            sim.step()
        veh = sim.ts.vehicle
        ids = list(sim.driver)
        assert len(ids) > 3
        for vid in ids:
            p = sim.params_of(vid)
            got = (veh.getAccel(vid), veh.getDecel(vid), veh.getTau(vid), veh.getMinGap(vid))
            assert got == pytest.approx((p.a, p.b, p.T, p.s0))
        taus = {round(veh.getTau(v), 6) for v in ids}
        assert len(taus) > 1 and sim.ts.vehicletype.getTau("car") not in taus


def test_idmts_drivers_in_the_grid_example_stop_for_red_by_their_law(tmp_path):
    # the ngsim_i80 population includes drivers with a small b: on yellow such a driver
    # drives on only if it can also pass before the red, so SUMO's red-light backstop never
    # has to stop anyone (it did 1,584 times when every driver unable to stop at b drove on)
    from idmts_env.sumo import example

    sc = example("grid", tmp_path / "grid")
    with SumoSimulation(sumo_args(sc.net, sc.routes, end=300.0),
                        [parse_control("car=idmts:ngsim_i80")], record=True) as sim:
        s = sim.run(300.0)
    assert s["controlled"] > 100 and s["red_light_stops"] > 0
    assert s["collisions"] == s["teleports"] == s["emergency_stops"] == 0
    assert s["clipped"] == 0.0


def test_a_driver_is_not_made_to_brake_hard_by_where_sumo_inserts_it(tmp_path):
    # departSpeed="max" is judged by the type's own model; lowering the entry speed to what
    # each driver accepts (acceleration >= -b) cuts the hard braking right after entry
    from idmts_env.sumo import example

    sc = example("road", tmp_path / "road")
    out = {}
    for cap in (True, False):
        with SumoSimulation(sumo_args(sc.net, sc.routes, end=150.0),
                            [parse_control("car=idmts:ngsim_i80")], record=True,
                            entry_speed=cap) as sim:
            dep: dict = {}
            early: set = set()
            while sim.time < 150.0 - 1e-9:
                for vid in sim.ts.simulation.getDepartedIDList():
                    dep[vid] = sim.time
                sim.step()
                st = sim.driver_state()
                early |= {vid for vid, a in zip(st["id"], st["acc"], strict=True)
                          if a < -3.0 and sim.time - dep.get(vid, -1e9) <= 3.0}
            out[cap] = (len(early), sim.summary())
    assert out[True][1]["entry_capped"] > 0 and out[False][1]["entry_capped"] == 0
    assert out[True][0] < 0.6 * out[False][0]
    assert out[True][1]["collisions"] == out[True][1]["emergency_stops"] == 0


@pytest.mark.parametrize("control", ["car=idm:a=1.4,b=1.8,s0=2,v0=30,T=1.3",
                                     "car=idmts:ngsim_i80"])
def test_a_controlled_vehicle_makes_the_stops_of_its_route(line_net, control):
    """A <stop> written as in SUMO's docs: the law halts the front inside the stop's range,
    SUMO holds it there for the duration and it drives on, with no emergency stop; with the
    stops left out of the law it drives through the stop (the test can fail)."""
    d, net = line_net
    routes = d / "stops.rou.xml"
    routes.write_text("""<routes>
<vType id="car" accel="2.6" decel="4.5" sigma="0" length="5" minGap="2.5" maxSpeed="30"/>
<route id="r" edges="E"/>
<vehicle id="A" type="car" route="r" depart="0" departSpeed="10">
    <stop lane="E_0" endPos="600" duration="10"/>
</vehicle>
<vehicle id="B" type="car" route="r" depart="4" departSpeed="10"/>
</routes>""")
    for stops in (True, False):
        with SumoSimulation(sumo_args(net, routes), [parse_control(control)], record=True,
                            stops=stops) as sim:
            veh = sim.ts.vehicle
            halted, furthest = [], 0.0
            while sim.time < 90.0:
                sim.step()
                if "A" in veh.getIDList():
                    furthest = max(furthest, veh.getLanePosition("A"))
                    if veh.isStopped("A"):
                        halted.append((sim.time, veh.getLanePosition("A")))
            s = sim.summary()
        if stops:
            assert halted and all(599.8 - 1e-6 <= x <= 600.0 + 1e-6 for _, x in halted)
            assert halted[-1][0] - halted[0][0] == pytest.approx(10.0 - DT, abs=2 * DT)
            assert s["stop_leader_steps"] > 0
            assert s["emergency_stops"] == s["collisions"] == s["teleports"] == 0
        else:                  # through the stop without halting
            assert not halted and furthest > 1000.0


def test_the_summary_and_the_dynamics_do_not_depend_on_recording(tmp_path):
    # recording FCD subscribes every vehicle, and a subscription answers only from the step
    # after a vehicle entered; the law reads directly either way, so the accelerations are
    # identical, and the summary (from the law's inputs) equals one computed independently
    # from the FCD frames (SUMO's own speeds, gaps and accelerations)
    from idmts_env.safety import HardBrakingEvents, min_time_to_collision

    sc = example("road", tmp_path / "road")
    runs = {}
    for rec in (True, False):
        frames: list = []
        with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]),
                            [parse_control("car=idmts:ngsim_i80")], record=rec, seed=3) as sim:
            accs = []
            while sim.time < 80.0:
                sim.step()
                accs.append(dict(zip(sim.last["id"], sim.last["acc"].tolist(), strict=True)))
                if rec and sim.frame is not None:
                    frames.append(dict(sim.frame))
            runs[rec] = (accs, sim.summary(), frames)
    assert runs[True][0] == runs[False][0]
    s, frames = runs[True][1], runs[True][2]
    assert s == runs[False][1]
    speeds = np.concatenate([f["v"] for f in frames])
    assert s["mean_speed"] == pytest.approx(float(np.mean(speeds)), rel=1e-12)
    assert s["min_ttc"] == pytest.approx(min(min_time_to_collision(f["gap"], f["v"] - f["leader_v"])
                                             for f in frames), rel=1e-12)
    ev = HardBrakingEvents()
    for f in frames:
        for vid, a in zip(f["id"], f["acc"], strict=True):
            ev.update(vid, a)
    assert s["hard_braking"] > 0 and abs(s["hard_braking"] - ev.events) <= 2


def _on_off(sc, end: float, option: str, control: str = USER_IDM_CONTROL
            ) -> dict[bool, dict]:
    """Summaries of ``control`` on ``sc`` with ``option`` on and off."""
    out = {}
    for on in (True, False):
        with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]),
                            [parse_control(control)], **{option: on}) as sim:
            out[on] = sim.run(end)
    return out


def test_lane_changes_the_laws_reject_are_held_back(tmp_path):
    # SUMO's lane-change model accepts a gap by its own secure gap (about nil behind a faster
    # leader); IDMTS drivers of ngsim_i80 then brake out of it beyond emergencyDecel. Holding
    # back the changes that MOBIL's safety criterion with the laws rejects cuts those steps
    # by far, with the same trips and nothing unsafe
    sc = straight_road(tmp_path / "r", length=2000.0, lanes=3, flow=3000.0, end=150.0,
                       car_follow_model=None)
    out = _on_off(sc, 150.0, "lane_change_safety", "car=idmts:ngsim_i80")
    yes, no = out[True], out[False]
    assert no["lane_change_holds"] == 0 < yes["lane_change_holds"]
    assert no["decel_capped"] > 50
    assert yes["decel_capped"] < 0.3 * no["decel_capped"]
    assert yes["hard_braking"] < no["hard_braking"]
    assert abs(yes["arrived"] - no["arrived"]) <= 0.2 * no["arrived"]
    assert yes["collisions"] == yes["teleports"] == yes["emergency_stops"] == 0


def test_controlled_vehicles_let_merging_vehicles_in_when_sumo_asks(tmp_path):
    # at a busy on-ramp SUMO's lane-change model asks main-road vehicles to let ramp
    # vehicles in (LCA_AMBLOCKINGFOLLOWER); honoured, the ramp vehicles wait less at the end
    # of the acceleration lane and trips are shorter, with nothing unsafe
    from idmts_env.sumo import merge_road

    sc = merge_road(tmp_path / "m", main_flow=3200.0, ramp_flow=700.0, end=200.0,
                    vtype_xml=USER_IDM)
    out = _on_off(sc, 400.0, "lane_change_requests")
    yes, no = out[True], out[False]
    assert no["lane_change_yields"] == 0 < yes["lane_change_yields"]
    assert yes["lane_end_stops"] < no["lane_end_stops"]
    assert yes["mean_travel_time"] < no["mean_travel_time"]
    assert yes["collisions"] == yes["teleports"] == yes["emergency_stops"] == 0


def test_a_blocked_merging_vehicle_is_held_to_sumos_speed_on_request(tmp_path):
    # with own_lane_change_requests a ramp vehicle blocked in its needed change gets at most
    # the speed SUMO's own models would give it (read before the step, seen after it, for the
    # vehicles the step found blocked)
    from idmts_env.sumo import merge_road

    sc = merge_road(tmp_path / "m", main_flow=3200.0, ramp_flow=700.0, end=100.0,
                    vtype_xml=USER_IDM)
    ctl = [parse_control(USER_IDM_CONTROL)]
    held = 0
    with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]), ctl,
                        own_lane_change_requests=True) as sim:
        veh = sim.ts.vehicle
        while sim.time < 120.0:
            wanted = {vid: veh.getSpeedWithoutTraCI(vid) for vid in veh.getIDList()}
            sim.step()
            on = set(veh.getIDList())
            for vid in sim._blocked & on:
                assert veh.getSpeed(vid) <= wanted[vid] + 1e-6
                held += 1
        s = sim.summary()
    assert held > 0 and s["own_request_steps"] > 0
    assert s["collisions"] == s["teleports"] == s["emergency_stops"] == 0
    with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]), ctl) as sim:
        assert sim.run(120.0)["own_request_steps"] == 0


def test_drivers_are_drawn_when_sumo_loads_the_vehicle(line_net):
    # a vehicle of a route file is loaded before it departs: its driver's T, s0 and v0 are
    # SUMO's tau, minGap and maxSpeed by then, so SUMO inserts it at departSpeed="max" at the
    # driver's v0 (20 m/s), not at the type's maxSpeed (40, as fast as the lane allows)
    d, net = line_net
    path = d / "load.rou.xml"
    path.write_text("""<routes>
<vType id="car" length="5" minGap="2.5" accel="2" decel="4.5" sigma="0" speedDev="0"
       maxSpeed="40"/>
<route id="r" edges="E"/>
<vehicle id="F" type="car" route="r" depart="3" departSpeed="max"/>
</routes>""")
    p = DriverParams(a=1.5, b=2.0, s0=1.5, v0=20.0, T=1.4, delta=0.6, gamma=2.0)
    with SumoSimulation(sumo_args(net, path), [Control("car", "idmts", params=p)]) as sim:
        veh = sim.ts.vehicle
        sim.step()
        assert "F" not in sim.vehicle_type and "F" in sim.driver      # loaded, not departed
        assert (veh.getTau("F"), veh.getMinGap("F"), veh.getMaxSpeed("F")) == (1.4, 1.5, 20.0)
        while "F" not in sim.vehicle_type:
            sim.step()
        assert veh.getSpeed("F") == pytest.approx(20.0)
        assert sim.params_of("F") == p


def test_the_flow_leaves_the_warm_up_out(tmp_path):
    # flow = arrivals after the warm-up per hour after it, against SUMO's own arrival list
    sc = straight_road(tmp_path / "road", length=600.0, lanes=1, flow=1800.0, end=200.0)
    with SumoSimulation(sumo_args(sc.net, sc.routes), [parse_control("car=idmts:ngsim_i80")],
                        warmup=60.0) as sim:
        late = 0
        while sim.time < 150.0 - 1e-9:
            sim.step()
            late += len(sim.ts.simulation.getArrivedIDList()) * (sim.time > 60.0)
        s = sim.summary()
    assert late > 20 and s["warmup"] == 60.0
    assert s["flow"] == pytest.approx(late / (150.0 - 60.0) * 3600.0)
    assert s["arrived"] > late                       # arrivals before 60 s still counted
    with pytest.raises(ValueError, match="warmup"):
        SumoSimulation(sumo_args(sc.net, sc.routes), warmup=-1.0)


def test_drivers_slow_down_for_a_slower_turn_ahead(tmp_path):
    # a turn's internal lane is slower than the street (netgenerate: 6.5 and 8 against
    # 13.9 m/s); with slow_links the driver's v0 is capped so that its free-road term brakes
    # at b along the profile that reaches the turn's limit at the line, so it enters the
    # turn near that limit (SUMO's own drivers: at it) and needs no braking beyond b in it
    from idmts_env.sumo import city_grid

    sc = city_grid(tmp_path / "g", size=3, flow=120.0, end=100.0)
    excess, braking = {}, {}
    for on in (True, False):
        with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]),
                            [parse_control("car=idm:a=2.6,b=4.5,s0=2.5,v0=33,T=1.0")],
                            slow_links=on) as sim:
            veh, lane = sim.ts.vehicle, sim.ts.lane
            seen: dict = {}
            braking[on] = 0.0
            while sim.time < 100.0:
                turning = {vid for vid in sim.controlled if veh.getLaneID(vid).startswith(":")
                           and lane.getMaxSpeed(veh.getLaneID(vid)) < 13}
                sim.step()
                braking[on] = min([braking[on]] + [a for vid, a in zip(
                    sim.last["id"], sim.last["acc"], strict=True) if vid in turning])
                for vid in sim.controlled:
                    ln = veh.getLaneID(vid)
                    if ln.startswith(":") and (ln, vid) not in seen and lane.getMaxSpeed(ln) < 13:
                        seen[ln, vid] = veh.getSpeed(vid) - lane.getMaxSpeed(ln)
            s = sim.summary()
        excess[on] = np.array(list(seen.values()))
        assert s["collisions"] == s["teleports"] == s["emergency_stops"] == 0
        assert (s["slow_link_steps"] > 0) == on
    assert len(excess[True]) >= 10
    assert abs(excess[True].mean()) < 0.5 and excess[False].mean() > 2.0
    assert braking[True] >= -4.5 > braking[False]


def test_drivers_yield_at_minor_links_and_do_not_collide_in_junctions(tmp_path):
    # a dense signalised grid: turning drivers at a minor green ('g') wait at the stop line
    # for the oncoming stream SUMO reports; without it they entered in front of it and SUMO,
    # checking junctions, reported collisions inside them (its own drivers: none)
    from idmts_env.sumo import city_grid

    sc = city_grid(tmp_path / "g", size=3, flow=300.0, end=300.0, vtype_xml=USER_IDM)
    out = _on_off(sc, 400.0, "minor_links")
    assert out[True]["collisions"] == out[True]["teleports"] == 0
    assert out[True]["minor_link_stops"] > 0 and out[True]["emergency_stops"] == 0
    assert out[False]["collisions"] > 0 and out[False]["minor_link_stops"] == 0


def test_idmts_drivers_wait_at_a_turns_internal_stop(tmp_path):
    # the grid example's ngsim_i80 drivers, seed 1: left turners wait at the internal stop
    # inside the junction (lane.getLinks of the turn's first internal lane) while the
    # oncoming stream passes; without that rule they collided there (6 in this run)
    from idmts_env.sumo import example

    sc = example("grid", tmp_path / "grid")
    with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]),
                        [parse_control("car=idmts:ngsim_i80")], seed=1) as sim:
        veh = sim.ts.vehicle
        inside = 0
        while sim.time < 300.0:
            sim.step()
            inside += sum(1 for vid in sim.controlled if veh.getSpeed(vid) < 0.1
                          and veh.getLaneID(vid).startswith(":"))
        s = sim.summary()
    assert s["collisions"] == s["teleports"] == s["emergency_stops"] == 0
    assert s["minor_link_stops"] > 0 and inside > 0


def test_drivers_slow_down_for_a_slower_road_ahead_without_a_light(tmp_path):
    # a 30 m/s road becomes a 10 m/s one at a junction without a light: under slow_links the
    # driver reaches the slower road at about its limit, as SUMO's own IDM does, and brakes
    # no harder than b on the way; without it, it enters fast and brakes hard on the new road
    net = tmp_path / "slow.net.xml"
    _netconvert(tmp_path, '<nodes><node id="A" x="0" y="0"/><node id="B" x="800" y="0" '
                'type="priority"/><node id="C" x="1300" y="0"/></nodes>',
                '<edges><edge id="E1" from="A" to="B" numLanes="1" speed="30"/>'
                '<edge id="E2" from="B" to="C" numLanes="1" speed="10"/></edges>', net)
    routes = tmp_path / "slow.rou.xml"
    routes.write_text("""<routes>
<vType id="car" carFollowModel="IDM" length="5" minGap="2" accel="1.5" decel="2" emergencyDecel="9"
       tau="1.2" sigma="0" speedFactor="1" speedDev="0" maxSpeed="30"/>
<route id="r" edges="E1 E2"/>
<vehicle id="F" type="car" route="r" depart="0" departSpeed="25"/>
</routes>""")
    out = {}
    for name, controls, on in (("sumo", [], True), ("on", None, True), ("off", None, False)):
        ctl = [parse_control("car=idm:a=1.5,b=2,s0=2,v0=30,T=1.2")] if controls is None else []
        with SumoSimulation(sumo_args(net, routes), ctl, slow_links=on) as sim:
            veh = sim.ts.vehicle
            entry, low = None, 0.0
            while "F" not in veh.getIDList() or veh.getRoadID("F") != "E2" or entry is None:
                v_before = veh.getSpeed("F") if "F" in veh.getIDList() else None
                sim.step()
                if "F" in veh.getIDList() and v_before is not None:
                    low = min(low, (veh.getSpeed("F") - v_before) / sim.dt)
                    if veh.getRoadID("F") == "E2" and entry is None:
                        entry = veh.getSpeed("F")
            for _ in range(50):      # 5 s on the slower road
                v_before = veh.getSpeed("F")
                sim.step()
                low = min(low, (veh.getSpeed("F") - v_before) / sim.dt)
            out[name] = (entry, low, sim.summary()["slow_link_steps"])
    assert abs(out["sumo"][0] - 10.0) < 0.5
    assert abs(out["on"][0] - 10.0) < 0.8 and out["on"][1] >= -2.0 - 1e-6 and out["on"][2] > 0
    assert out["off"][0] > 12.0 and out["off"][1] < -2.5 and out["off"][2] == 0


def test_positions_equal_the_fcd_frames_and_feed_the_time_space_diagram(tmp_path):
    # without --fcd the time-space diagram is sampled by direct reads (positions()); they
    # equal the FCD frame of the same time (SUMO's odometer from the entry position)
    sc = example("road", tmp_path / "road")
    with SumoSimulation(sumo_args(sc.net, sc.routes), [parse_control("car=idmts:ngsim_i80")],
                        record=True) as sim:
        checked = 0
        while sim.time < 30.0:
            sim.step()
            ids, x, v = sim.positions()
            sim.step()                                   # its frame: the state at that time
            f = sim.frame
            pos = {vid: i for i, vid in enumerate(f["id"])}
            common = [i for i, vid in enumerate(ids) if vid in pos]
            k = [pos[ids[i]] for i in common]
            assert np.allclose(x[common], f["x"][k]) and np.allclose(v[common], f["v"][k])
            checked += len(common)
    assert checked > 100
    out = tmp_path / "out"
    assert main(["sumo", "--example", "ring", "--end", "10", "--out", str(out)]) == 0
    assert (out / "time_space.png").stat().st_size > 1000 and not (out / "fcd.csv").exists()
