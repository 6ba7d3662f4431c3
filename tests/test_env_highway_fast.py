"""idmts/highway-fast-v0 against its references: highway-env's own classes and the package's.

Each scene is built twice: in highway-env (a ``Road`` with ``idmts_env.vehicles.IDMTSVehicle``
traffic, highway-env's ``MDPVehicle`` ego, its ``KinematicObservation``, ``HighwayEnv``'s
reward) and in the compiled kernel, and the two are compared: the law against
``models.acceleration``, MOBIL decisions against ``IDMVehicle.mobil``, frame-by-frame
trajectories (lane changes, steering, kinematics, collisions) against ``road.act(); road.step``,
the observation and the reward against highway-env's. Budgets are seconds.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import idmts_env  # noqa: F401 - registers the ids
from idmts_env.envs import highway_fast_kernel as k
from idmts_env.envs.highway_fast import HighwayFastEnv, HighwayFastVectorEnv, _Batch, _Setup
from idmts_env.models import FIELDS, DriverParams, acceleration, model_id
from idmts_env.population import load_population

warnings.filterwarnings("ignore", category=DeprecationWarning)

POP = load_population("ngsim_i80")


# -- scenes in highway-env and in the kernel ----------------------------------------------------
def _road(lanes: int):
    from highway_env.road.road import Road, RoadNetwork

    return Road(network=RoadNetwork.straight_road_network(lanes, speed_limit=30),
                np_random=np.random.default_rng(0))


def _drivers(n: int, seed: int) -> list[DriverParams]:
    p = POP.sample(n, np.random.default_rng(seed))
    return [DriverParams(**{f: float(np.asarray(getattr(p, f)).reshape(-1)[i] if np.ndim(
        getattr(p, f)) else getattr(p, f)) for f in FIELDS}) for i in range(n)]


def _scene(lanes, ego, traffic, drivers, ego_target_speed=None):
    """highway-env road: ego = (x, lane, speed) as an MDPVehicle, traffic = [(x, lane, speed,
    timer)] as IDMTSVehicle with the given drivers."""
    from highway_env.vehicle.controller import MDPVehicle

    from idmts_env.vehicles import IDMTSVehicle

    road = _road(lanes)
    x, ln, v = ego
    e = MDPVehicle(road, [x, 4.0 * ln], 0.0, v, target_speed=ego_target_speed)
    road.vehicles.append(e)
    for (x, ln, v, timer), d in zip(traffic, drivers, strict=True):
        road.vehicles.append(IDMTSVehicle(road, [x, 4.0 * ln], 0.0, v, timer=timer, driver=d))
    return road


def _traffic(seed: int, m: int, spacing: tuple[float, float] = (12.0, 30.0)):
    """m traffic vehicles (x, lane, speed, timer 0.5) spaced as create_random, ahead of an ego
    at 0 on a 3-lane road."""
    rng = np.random.default_rng(seed)
    xs = 20.0 + np.cumsum(rng.uniform(*spacing, m))
    return [(float(x), int(rng.integers(3)), float(rng.uniform(18, 26)), 0.5) for x in xs]


def _kernel(road, config=None, mid=None):
    """A batch of one environment holding the highway-env road's state (frames of 0.1 s)."""
    n = len(road.vehicles) - 1
    lanes = len(road.network.graph["0"]["1"])
    cfg = {"vehicles_count": n, "lanes_count": lanes, "simulation_frequency": 10,
           "policy_frequency": 10, "duration": 1000.0, "driver_pool": 1, **(config or {})}
    setup = _Setup(cfg, {}, "test")
    b = _Batch(setup, 1)
    for j, v in enumerate(road.vehicles):
        b.VF[0, k.X, j], b.VF[0, k.Y, j] = v.position
        b.VF[0, k.HD, j], b.VF[0, k.SP, j] = v.heading, v.speed
        b.VF[0, k.TIMER, j] = getattr(v, "timer", 0.0)
        b.VF[0, k.STEER, j] = v.action["steering"]
        b.VF[0, k.ACC, j] = v.action["acceleration"]
        b.VI[0, k.LANE, j] = v.lane_index[2]
        b.VI[0, k.TLANE, j] = getattr(v, "target_lane_index", v.lane_index)[2]
        b.VI[0, k.CRASHED, j] = v.crashed
        b.VI[0, k.REG, j] = -1
        b.VF[0, k.TTC, j] = math.inf
        if j > 0:
            for f, name in enumerate(FIELDS):
                b.VF[0, k.PA + f, j] = float(getattr(v.driver, name))
            b.VI[0, k.MID, j] = model_id("idmts") if mid is None else mid
    ego = road.vehicles[0]
    if hasattr(ego, "target_speed"):
        b.EF[0, k.E_TSPD] = ego.target_speed
        b.EI[0, k.I_SPIDX] = getattr(ego, "speed_index", 0)
    b.EF[0, k.P_MTTC] = b.EF[0, k.S_MTTC] = math.inf
    return b


def _scratch(b):
    return b.scratch


def _frame(b, action=1):
    """One kernel step of one frame (policy_frequency = simulation_frequency)."""
    LL, LC, SEL = _scratch(b)
    cf, ci, tsp, ofeat, frlo, frhi, frhas, acodes = b.setup.tables
    act = np.zeros(2)
    act[:np.size(action)] = action
    return k.step_env(0, act, b.VF, b.VI, b.EF, b.EI, b.R, b.DS,
                      b.obs_flat, cf, ci, tsp, ofeat, frlo, frhi, frhas, acodes, LL, LC, SEL,
                      b.PP)


def _state(road):
    return (np.array([v.position for v in road.vehicles]),
            np.array([[v.heading, v.speed] for v in road.vehicles]),
            [v.lane_index[2] for v in road.vehicles],
            [getattr(v, "target_lane_index", v.lane_index)[2] for v in road.vehicles],
            [v.crashed for v in road.vehicles])


def _kstate(b):
    return (np.stack([b.VF[0, k.X], b.VF[0, k.Y]], axis=1),
            np.stack([b.VF[0, k.HD], b.VF[0, k.SP]], axis=1),
            list(b.VI[0, k.LANE]), list(b.VI[0, k.TLANE]), list(b.VI[0, k.CRASHED] != 0))


def _compare_frames(road, b, frames, atol=1e-6):
    """Advance both frame by frame; return the highway-env states (asserting equality)."""
    states = []
    for f in range(frames):
        road.act()
        road.step(0.1)
        _frame(b)
        ref, got = _state(road), _kstate(b)
        np.testing.assert_allclose(got[0], ref[0], rtol=0, atol=atol, err_msg=f"frame {f}")
        np.testing.assert_allclose(got[1], ref[1], rtol=0, atol=atol, err_msg=f"frame {f}")
        assert got[2:] == ref[2:], f"frame {f}: lanes, target lanes, crashes differ"
        states.append(ref)
    return states


# -- the law -------------------------------------------------------------------------------------
def test_the_kernels_law_is_models_acceleration_on_random_states():
    rng = np.random.default_rng(1)
    n = 400
    p = POP.sample(n, rng)
    gaps = rng.uniform(0.5, 120.0, n)
    v = rng.uniform(0.0, 35.0, n)
    vl = rng.uniform(0.0, 35.0, n)
    dh = rng.uniform(-0.2, 0.2, n)
    setup = _Setup({"vehicles_count": 2}, {}, "test")
    b = _Batch(setup, 1)
    got = np.empty(n)
    for i in range(n):
        b.VF[0, k.X, 1], b.VF[0, k.SP, 1], b.VF[0, k.HD, 1] = 100.0, v[i], 0.0
        b.VF[0, k.X, 2] = 100.0 + gaps[i] + k.LENGTH
        b.VF[0, k.SP, 2], b.VF[0, k.HD, 2] = vl[i], dh[i]
        for f, name in enumerate(FIELDS):
            b.VF[0, k.PA + f, 1] = np.asarray(getattr(p, name)).reshape(-1)[i] \
                if np.ndim(getattr(p, name)) else getattr(p, name)
        gamma = b.VF[0, k.PA + 6, 1]
        from idmts_env.models.laws import kernel_model_id

        b.VI[0, k.MID, 1] = kernel_model_id("idmts", [gamma])
        got[i] = k.law_of(0, 1, 1, 2, b.VF, b.VI, b.EF, True)[0]
    v0 = np.minimum(np.asarray(p.v0), k.SPEED_LIMIT)       # DriverVehicle: v0 <= speed limit
    params = DriverParams(**{f: np.asarray(getattr(p, f)) for f in FIELDS if f != "v0"}, v0=v0)
    want = acceleration("idmts", gaps, v, v - vl * np.cos(dh), params)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert np.ptp(want) > 3.0                                   # braking and accelerating states


def test_the_traffics_command_is_the_vehicle_classes_on_random_scenes():
    # DriverVehicle.act (law, target lane's leader, clipping to [-9, 6]) against the kernel
    for seed in range(6):
        rng = np.random.default_rng(seed)
        traffic = [(x, int(rng.integers(3)), float(rng.uniform(5, 30)), 0.1)
                   for x in np.sort(rng.uniform(50, 200, 8))]
        road = _scene(3, (0.0, 0, 25.0), traffic, _drivers(8, seed))
        b = _kernel(road)
        for v in road.vehicles[1:]:
            v.act()
        _frame(b)
        want = [v.action["acceleration"] for v in road.vehicles[1:]]
        got = b.VF[0, k.ACC, 1:]
        # the kernel's ACC is after Vehicle.step's clipping; the floor at -v/dt comes first
        floor = -np.maximum([t[2] for t in traffic], 0) / 0.1
        np.testing.assert_allclose(got, np.maximum(want, floor), rtol=1e-12, atol=1e-12)


# -- MOBIL ---------------------------------------------------------------------------------------
def test_mobil_decisions_are_highway_envs_idmvehicle_mobil():
    from highway_env.vehicle.behavior import IDMVehicle

    seen = set()
    for seed in range(150):
        rng = np.random.default_rng(100 + seed)
        m = 7
        traffic = [(float(x), int(rng.integers(3)), float(rng.uniform(10, 32)), 0.1)
                   for x in rng.uniform(30, 160, m)]
        road = _scene(3, (float(rng.uniform(0, 170)), int(rng.integers(3)),
                          float(rng.uniform(15, 30))), traffic, _drivers(m, seed),
                      ego_target_speed=float(rng.choice([20.0, 25.0, 30.0])))
        b = _kernel(road)
        LL, LC, _ = _scratch(b)
        k.build_lanes(0, b.VF, m + 1, 3, LL, LC)
        for j, v in enumerate(road.vehicles[1:], start=1):
            for lane in road.network.side_lanes(v.lane_index):
                want = IDMVehicle.mobil(v, lane)
                got = k.mobil(0, j, lane[2], b.VF, b.VI, b.EF, LL, LC, True)
                assert got == want, (seed, j, lane)
                seen.add(want)
    assert seen == {True, False}


def test_neighbours_are_road_neighbour_vehicles():
    for seed in range(20):
        rng = np.random.default_rng(seed)
        traffic = [(float(x), int(rng.integers(3)), 20.0, 0.1) for x in rng.uniform(0, 80, 9)]
        road = _scene(3, (40.0, 1, 25.0), traffic, _drivers(9, seed))
        for v in road.vehicles[1:4]:           # some vehicles between two lanes
            v.position[1] += float(rng.uniform(-2.5, 2.5))
        b = _kernel(road)
        LL, LC, _ = _scratch(b)
        k.build_lanes(0, b.VF, 10, 3, LL, LC)
        index = {id(v): i for i, v in enumerate(road.vehicles)}
        for j, v in enumerate(road.vehicles):
            for lane in range(3):
                f, r = road.neighbour_vehicles(v, ("0", "1", lane))
                want = (index[id(f)] if f else -1, index[id(r)] if r else -1)
                assert k.neighbours(0, j, lane, b.VF, LL, LC) == want


# -- trajectories, lane changes, collisions ------------------------------------------------------
def test_twenty_seconds_of_traffic_equal_highway_env_frame_by_frame():
    # law, MOBIL with its timers, the abort rule, steering and the bicycle, every frame
    changes = 0
    for seed in range(3):
        rng = np.random.default_rng(seed)
        m = 12
        xs = 20.0 + np.cumsum(rng.uniform(12.0, 30.0, m))    # spaced as create_random
        traffic = [(float(x), int(rng.integers(3)), float(rng.uniform(18, 26)),
                    float(rng.uniform(0, 1))) for x in xs]
        road = _scene(3, (0.0, 1, 25.0), traffic, _drivers(m, seed))
        b = _kernel(road)
        states = _compare_frames(road, b, 200)
        changes += sum(a != c for s in states for a, c in zip(s[2], s[3], strict=True))
    assert changes > 0                                  # lane changes happened and matched


def test_a_lane_change_lasts_and_moves_as_highway_envs_controlled_vehicle():
    # a lone driver told to change lane, and the ego's LANE_RIGHT, against highway-env
    from highway_env.envs.common.action import DiscreteMetaAction

    for speed in (12.0, 25.0):
        road = _scene(3, (0.0, 0, speed), [(300.0, 0, speed, 0.5)], _drivers(1, 3))
        road.vehicles[1].target_lane_index = ("0", "1", 1)
        b = _kernel(road)
        b.VI[0, k.TLANE, 1] = 1
        ys_ref, ys = [], []
        for f in range(80):
            if f == 0:
                road.vehicles[0].act(DiscreteMetaAction.ACTIONS_ALL[2])   # LANE_RIGHT
            road.act()
            road.step(0.1)
            _frame(b, action=2 if f == 0 else 1)
            ys_ref.append([v.position[1] for v in road.vehicles])
            ys.append(list(b.VF[0, k.Y]))
        ys_ref, ys = np.array(ys_ref), np.array(ys)
        np.testing.assert_allclose(ys, ys_ref, rtol=0, atol=1e-9)
        for j in (0, 1):
            done = np.flatnonzero(np.abs(ys_ref[:, j] - 4.0) < 0.1)
            assert len(done) and done[0] == np.flatnonzero(np.abs(ys[:, j] - 4.0) < 0.1)[0]
            assert 5 < done[0] < 70                     # it does take a few seconds


def test_collisions_and_impacts_are_highway_envs():
    # the ego at 30 m/s (IDLE keeps its speed) runs into a standing vehicle; a driver behind
    road = _scene(3, (0.0, 1, 30.0), [(40.0, 1, 0.0, 0.5), (-30.0, 1, 30.0, 0.5)],
                  _drivers(2, 4), ego_target_speed=30.0)
    road.vehicles[1].enable_lane_change = False
    b = _kernel(road)
    states = _compare_frames(road, b, 30)
    assert states[-1][4][0] and states[-1][4][1]        # the ego and the standing car crashed


def test_a_fixed_schedules_demand_acts_as_on_the_vehicle_classes():
    # drivers 0, 2 and 5 (traffic in spawn order) on a 0.4 task from 2 s to 6 s, frame by frame
    # against IDMTSVehicle with its demand set at each frame's start time (TrafficDistraction)
    sched = {"type": "fixed", "intervals": [[2.0, 6.0]], "demand": 0.4, "drivers": [0, 2, 5]}
    m = 8
    traffic = _traffic(7, m)
    road = _scene(3, (0.0, 1, 25.0), traffic, _drivers(m, 7))
    b = _kernel(road, config={"distraction": sched})
    b.VI[0, k.DSEL, [1, 3, 6]] = 1
    for f in range(100):
        t = f * 0.1
        for i, v in enumerate(road.vehicles[1:]):
            v.demand = 0.4 if i in (0, 2, 5) and 2.0 <= t < 6.0 else 0.0
        road.act()
        road.step(0.1)
        _frame(b)
        np.testing.assert_allclose(_kstate(b)[0], _state(road)[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(b.VF[0, k.TSAT, 1:],
                                   [v.task_saturation for v in road.vehicles[1:]],
                                   rtol=1e-9, atol=1e-12)
        assert b.EF[0, k.S_DIST] == (3 if 2.0 <= t < 6.0 else 0)
    calm = _scene(3, (0.0, 1, 25.0), traffic, _drivers(m, 7))
    for _ in range(100):
        calm.act()
        calm.step(0.1)
    moved = np.abs(_state(calm)[0][[1, 3, 6]] - _kstate(b)[0][[1, 3, 6]]).max()
    assert moved > 0.1                                  # the task changed the drivers' paths
    env = HighwayFastEnv({"vehicles_count": 20, "distraction": {**sched, "drivers": 0.25}})
    env.reset(seed=3)
    assert env.batch.VI[0, k.DSEL, 1:].sum() == 5      # round(0.25 x 20) drivers at random
    with pytest.raises(ValueError, match="switch"):
        HighwayFastEnv({"distraction": {**sched, "mode": "switch",
                                        "distracted": "simulator_distracted_idmts"}})


def test_a_stochastic_schedule_is_the_classes_renewal_process():
    # StochasticEpisodes' on/off process per driver and task, compiled: over 4,000 drivers the
    # mean demand over 20 min matches the Python class's (other draws), and at t = 0 both
    # start stationary: sum(exposure x time share x demand)
    from idmts_env.distraction import make_schedule

    n = 4000
    setup = _Setup({"vehicles_count": n, "distraction": {"type": "stochastic"}}, {}, "test")
    b = _Batch(setup, 1)
    b.R[0] = k.seed_state(0)
    b.VI[0, k.DSEL, 1:] = 1
    cf, ci = setup.cf, setup.ci
    k.start_episodes(0, n + 1, b.VI, b.R, b.DS, cf, ci)
    times = np.arange(0.0, 1200.0, 30.0)
    got = []
    for t in times:
        k.set_demand(0, t, n + 1, b.VF, b.VI, b.EF, b.R, b.DS, cf, ci)
        got.append(b.VF[0, k.DEM, 1:].copy())
    got = np.array(got)
    sched = make_schedule({"type": "stochastic"})
    ref = []
    for seed in range(2):
        sched.reset(n, np.random.default_rng(seed))
        ref.append(np.array([sched.demand(t) for t in times]))
    ref = np.concatenate(ref, axis=1)
    se = got.mean(axis=0).std() / math.sqrt(n)
    assert abs(got.mean() - ref.mean()) < 5 * se * math.sqrt(1.5)
    want = sum(t.exposure * t.time_share * t.demand for t in sched.tasks)
    assert abs(got[0].mean() - want) < 5 * got[0].std() / math.sqrt(n)
    assert abs(ref[:, :n][0].mean() - want) < 5 * ref[0].std() / math.sqrt(n)
    assert b.EF[0, k.S_DIST] == np.count_nonzero(got[-1])


def test_a_delayed_drivers_perception_acts_as_on_the_vehicle_classes():
    # drivers 0, 2 and 5 on a task that delays their stimulus by 0.6 s from 2 s to 8 s, frame
    # by frame against IDMTSVehicle with enable_impairment and its impairment set at each
    # frame's start (TrafficDistraction.apply): the kernel records and perceives as the class
    from idmts_env.impairment import Impairment

    sched = {"type": "fixed", "intervals": [[2.0, 8.0]], "demand": 0.3, "drivers": [0, 2, 5]}
    m = 8
    traffic = _traffic(11, m, (10.0, 25.0))
    road = _scene(3, (0.0, 1, 25.0), traffic, _drivers(m, 11))
    for v in road.vehicles[1:]:
        v.enable_impairment(np.random.default_rng(0))
    b = _kernel(road, config={"distraction": sched, "impairment": {"reaction_delay": 0.6}})
    b.VI[0, k.DSEL, [1, 3, 6]] = 1
    imp = Impairment(reaction_delay=0.6)
    for f in range(120):
        t = f * 0.1
        on = 2.0 <= t < 8.0
        for i, v in enumerate(road.vehicles[1:]):
            v.demand = 0.3 if i in (0, 2, 5) and on else 0.0
            v.impairment = imp if i in (0, 2, 5) and on else None
        road.act()
        road.step(0.1)
        _frame(b)
        np.testing.assert_allclose(_kstate(b)[0], _state(road)[0], rtol=0, atol=1e-6,
                                   err_msg=f"frame {f}")
        assert b.EF[0, k.S_IMP] == (3 if on else 0)
    plain = _scene(3, (0.0, 1, 25.0), traffic, _drivers(m, 11))
    for f in range(120):
        for i, v in enumerate(plain.vehicles[1:]):
            v.demand = 0.3 if i in (0, 2, 5) and 2.0 <= f * 0.1 < 8.0 else 0.0
        plain.act()
        plain.step(0.1)
    assert np.abs(_state(plain)[0][1:] - _kstate(b)[0][1:]).max() > 0.05   # the delay acted


def test_each_task_kinds_impairment_is_the_classes():
    # a visual-manual and a cognitive task (StochasticEpisodes), each with its impairment:
    # each driver's perception inputs at each frame are TaskImpairments.of_active's combined
    # impairment (the longer delay, the errors combined) as PerceptionPlan turns it into
    # inputs; glances only while dialling, about their long-run share of its time; the
    # schedule's draws are those without impairment
    from idmts_env.distraction import make_schedule
    from idmts_env.impairment import impairment_from_config

    tasks = [{"name": "talking_on_phone", "exposure": 1.0, "rate": 60.0, "mean_duration": 30.0},
             {"name": "dialling", "exposure": 1.0, "rate": 150.0, "mean_duration": 12.0,
              "demand": 0.5}]
    impairment = {"dialling": {"reaction_delay": 0.3, "glances": "default",
                               "noise": {"gap_cv": 0.05, "rate_sd": 0.02,
                                         "correlation_time": 10.0}},
                  "talking_on_phone": {"reaction_delay": 0.5, "noise": "default"}}
    cfg = {"vehicles_count": 30, "distraction": {"type": "stochastic", "tasks": tasks},
           "duration": 60}
    env = HighwayFastEnv({**cfg, "impairment": impairment})
    calm = HighwayFastEnv(cfg)
    names = make_schedule(cfg["distraction"]).task_names
    imps = impairment_from_config(impairment)
    both = 0
    env.reset(seed=5)
    calm.reset(seed=5)
    b = env.batch
    dt = 1.0 / env.setup.values["simulation_frequency"]
    glance_frames = glancing = impaired = 0
    for _ in range(60):
        env.step(1)
        calm.step(1)
        t = b.EI[0, k.I_STEPS] * dt - dt          # the step's last frame
        ds = b.DS[0]
        np.testing.assert_array_equal(ds, calm.batch.DS[0])     # the same tasks
        active = (b.VI[0, k.DSEL, 1:, None] != 0) & (ds[1:, :, k.DS_EXPOSED] != 0) & \
            (ds[1:, :, k.DS_START] <= t) & (t < ds[1:, :, k.DS_END])
        want = imps.of_active(names, active)
        _, mem, pin, gl, _, _ = b.PP
        for j, imp in enumerate(want, start=1):
            row = pin[j]
            if imp is None:
                assert tuple(row) == (0.0, 1.0, 0.0, 0.0) and gl[j] == 0.0
                continue
            impaired += 1
            both += imp.reaction_delay == 0.5 and imp.glances is not None
            assert row[0] == pytest.approx(imp.reaction_delay / dt)
            if imp.noise is not None:
                assert row[1] == pytest.approx(math.exp(-dt / imp.noise.correlation_time))
                assert (row[2], row[3]) == (imp.noise.gap_cv, imp.noise.rate_sd)
            if imp.glances is None:
                assert gl[j] == 0.0
            else:
                glance_frames += 1
                glancing += gl[j] != 0.0
        assert env.batch.info(0)["impaired"] == sum(imp is not None for imp in want)
    assert impaired > 100 and glance_frames > 100 and both > 10
    share = imps.of("dialling").glances.share_off_road
    assert abs(glancing / glance_frames - share) < 0.2


def test_a_continuous_ego_moves_as_highway_envs_vehicle_amid_the_traffic():
    # ContinuousAction: the ego is a plain Vehicle (no controller); the drivers predict it with
    # their own v0. Throttle and steering from highway-env's ContinuousAction mapping.
    from highway_env.envs.common.action import ContinuousAction
    from highway_env.vehicle.kinematics import Vehicle

    rng = np.random.default_rng(5)
    m = 8
    xs = 20.0 + np.cumsum(rng.uniform(12.0, 30.0, m))
    traffic = [(float(x), int(rng.integers(3)), float(rng.uniform(18, 26)), 0.9) for x in xs]
    road = _scene(3, (0.0, 1, 25.0), traffic, _drivers(m, 5))
    ego = Vehicle(road, [0.0, 4.0], 0.0, 25.0)
    road.vehicles[0] = ego
    b = _kernel(road, config={"action": {"type": "ContinuousAction"}})
    mapping = ContinuousAction.__new__(ContinuousAction)
    mapping.acceleration_range, mapping.steering_range = (-5.0, 5.0), (-np.pi / 4, np.pi / 4)
    mapping.speed_range, mapping.clip = None, True
    mapping.longitudinal = mapping.lateral = True
    for f in range(60):
        a = np.array([0.3, 0.02 if f < 10 else -0.02 if f < 20 else 0.0])
        ego.act(ContinuousAction.get_action(mapping, a))
        road.act()
        road.step(0.1)
        _frame(b, a)
        ref, got = _state(road), _kstate(b)
        np.testing.assert_allclose(got[0], ref[0], rtol=0, atol=1e-6, err_msg=f"frame {f}")
        np.testing.assert_allclose(got[1], ref[1], rtol=0, atol=1e-6, err_msg=f"frame {f}")
        assert got[2] == ref[2] and got[4] == ref[4]
    assert abs(ego.heading) > 1e-3 or abs(ego.position[1] - 4.0) > 0.05   # it did steer


# -- observation and reward ----------------------------------------------------------------------
@pytest.mark.parametrize("obs_cfg", [
    {"type": "Kinematics"},
    {"type": "Kinematics", "vehicles_count": 7, "see_behind": True, "absolute": True,
     "features": ["presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h", "cos_d",
                  "sin_d", "long_off", "lat_off", "ang_off"]},
    {"type": "Kinematics", "normalize": False, "vehicles_count": 15},
    {"type": "Kinematics", "features_range": {"x": [-100, 100], "vx": [-20, 20]},
     "clip": False},
])
def test_the_observation_and_reward_are_highway_envs(obs_cfg):
    cfg = {"vehicles_count": 12, "lanes_count": 3, "observation": obs_cfg, "duration": 30}
    ref = gym.make("highway-v0", config={**cfg, "other_vehicles_type":
                                         "idmts_env.vehicles.IDMTSVehicle"}).unwrapped
    for seed in range(3):
        ref.reset(seed=seed)
        for a in (1, 2, 3, 0)[:seed + 1]:
            ref.step(a)
        b = _kernel(ref.road, config={"observation": obs_cfg})
        _, _, SEL = _scratch(b)
        cf, ci, tsp, ofeat, frlo, frhi, frhas, _ = b.setup.tables
        k.observe(0, b.VF, b.VI, b.EI, b.obs_flat, cf, ci, tsp, ofeat, frlo, frhi, frhas, SEL)
        want = ref.observation_type.observe()
        np.testing.assert_allclose(b.obs[0], want, rtol=1e-6, atol=1e-6)
        r = k.reward_terms(0, b.VF, b.VI, b.EF, cf, ci)
        assert r == pytest.approx(ref._reward(1), abs=1e-12)
        terms = dict(zip(("collision_reward", "right_lane_reward", "high_speed_reward",
                          "on_road_reward"), b.EF[0, k.W_COLL:k.W_ONROAD + 1], strict=True))
        assert terms == pytest.approx(ref._rewards(1), abs=1e-12)
    ref.close()


@pytest.mark.parametrize("horizon, policy_frequency", [(10, 1), (3, 5)])
def test_the_time_to_collision_observation_is_highway_envs(horizon, policy_frequency):
    obs_cfg = {"type": "TimeToCollision", "horizon": horizon}
    cfg = {"vehicles_count": 15, "lanes_count": 3, "observation": obs_cfg,
           "policy_frequency": policy_frequency, "simulation_frequency": 15}
    ref = gym.make("highway-v0", config={**cfg, "other_vehicles_type":
                                         "idmts_env.vehicles.IDMTSVehicle"}).unwrapped
    cells = 0
    for seed in range(4):
        ref.reset(seed=seed)
        for a in (3, 1, 0, 4, 2)[:seed + 2]:      # FASTER first: other speed indices too
            ref.step(a)
        b = _kernel(ref.road, config={"observation": obs_cfg,
                                      "policy_frequency": policy_frequency})
        _, _, SEL = _scratch(b)
        cf, ci, tsp, ofeat, frlo, frhi, frhas, _ = b.setup.tables
        k.observe(0, b.VF, b.VI, b.EI, b.obs_flat, cf, ci, tsp, ofeat, frlo, frhi, frhas, SEL)
        want = ref.observation_type.observe()
        assert b.obs[0].shape == want.shape == (3, 3, horizon * policy_frequency)
        np.testing.assert_array_equal(b.obs[0], want)
        cells += int(np.count_nonzero((want > 0) & (want < 1)))
    assert cells > 0                    # some vehicle was in reach at a half cost
    ref.close()
    env = HighwayFastEnv(config={"observation": obs_cfg, "policy_frequency": policy_frequency})
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.observation_space.contains(env.step(1)[0])
    with pytest.raises(ValueError, match="DiscreteMetaAction"):
        HighwayFastEnv(config={"observation": obs_cfg, "action": {"type": "ContinuousAction"}})
    with pytest.raises(ValueError, match="horizon"):
        HighwayFastEnv(config={"observation": {"type": "TimeToCollision", "horizon": 0}})


def test_the_spawn_follows_highway_envs_create_random():
    # highway-v0's formula: offset = spacing (12 + speed) exp(-5 lanes / 40), ahead of the
    # foremost vehicle by offset x U(0.9, 1.1); traffic speeds U(21, 24), the ego 25 m/s
    env = HighwayFastEnv({"vehicles_count": 30, "lanes_count": 4, "vehicles_density": 1.5,
                          "ego_spacing": 2.0})
    for seed in range(5):
        env.reset(seed=seed)
        x, y, v = (env.batch.VF[0, r] for r in (k.X, k.Y, k.SP))
        shrink = math.exp(-5 / 40 * 4)
        ego_off = 2.0 * 37.0 * shrink
        assert v[0] == 25.0 and 3.9 * ego_off <= x[0] <= 4.1 * ego_off
        assert np.all((v[1:] >= 21.0) & (v[1:] <= 24.0))
        ratio = np.diff(x) / ((12.0 + v[1:]) * shrink / 1.5)
        assert np.all((ratio >= 0.9) & (ratio <= 1.1))
        assert set(np.unique(y)) <= {0.0, 4.0, 8.0, 12.0}
    env.reset(seed=0)
    assert len(np.unique(env.batch.VF[0, k.Y])) > 1


# -- determinism, vector env ---------------------------------------------------------------------
SMALL = {"vehicles_count": 8, "duration": 6}


def _run(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        if term or trunc:
            break
    return np.array(out)


def test_the_same_seed_gives_the_same_episode():
    acts = [1, 3, 0, 1, 4, 2]
    a = _run(gym.make("idmts/highway-fast-v0", config=SMALL), 3, acts)
    b = _run(gym.make("idmts/highway-fast-v0", config=SMALL), 3, acts)
    c = _run(gym.make("idmts/highway-fast-v0", config=SMALL), 4, acts)
    assert np.array_equal(a, b) and not np.array_equal(a[:1], c[:1])


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_the_vector_env_follows_the_single_envs(mode):
    # environment i of reset(seed=s) is the single env reset with s + i, episode after episode
    n, steps, seed = 3, 16, 11
    cfg = {"vehicles_count": 6, "duration": 4}
    venv = gym.make_vec("idmts/highway-fast-v0", num_envs=n,
                        vectorization_mode="vector_entry_point", config=cfg,
                        autoreset_mode=mode)
    assert isinstance(venv.unwrapped, HighwayFastVectorEnv)
    acts = np.random.default_rng(0).integers(0, 5, (steps, n))
    singles = [HighwayFastEnv(cfg) for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    for e, env in enumerate(singles):
        np.testing.assert_array_equal(vobs[e], env.reset(seed=seed + e)[0])
    ends = 0
    for t in range(steps):
        vobs, rew, term, trunc, info = venv.step(acts[t])
        for e, env in enumerate(singles):
            if mode == "next_step" and info["_reset"][e]:
                np.testing.assert_array_equal(vobs[e], env.reset()[0])
                assert rew[e] == 0.0 and not term[e] and not trunc[e]
                continue
            obs, r, te, tr, _ = env.step(int(acts[t, e]))
            assert (r, te, tr) == (rew[e], term[e], trunc[e])
            if mode == "same_step" and (te or tr):
                ends += 1
                np.testing.assert_array_equal(info["final_obs"][e], obs)
                obs = env.reset()[0]
            elif te or tr:
                ends += 1
            np.testing.assert_array_equal(vobs[e], obs)
    assert ends >= n                                    # every env went through an autoreset


def test_the_vector_env_trains_through_sb3s_adapter():
    from idmts_env.rl.vec_env import SB3VecEnv

    venv = SB3VecEnv(HighwayFastVectorEnv(4, {"vehicles_count": 5, "duration": 3},
                                          autoreset_mode="same_step"))
    obs = venv.reset()
    assert obs.shape == (4, 5, 5)
    for _ in range(4):
        obs, rew, done, infos = venv.step(np.ones(4, np.int64))
    assert np.all(np.isfinite(rew)) and len(infos) == 4


def test_continuous_actions_and_rendering():
    env = HighwayFastEnv({"vehicles_count": 5, "duration": 3,
                          "action": {"type": "ContinuousAction"}}, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (2,)
    obs, r, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
    assert info["speed"] == pytest.approx(25.0 + 5.0 * 1.0, abs=1e-9)   # 1 s at +5 m/s2
    img = env.render()
    assert img.shape == (150, 600, 3) and len(np.unique(img.reshape(-1, 3), axis=0)) >= 4
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))


def test_unsupported_highway_env_options_are_named():
    with pytest.raises(ValueError, match="shuffled"):
        HighwayFastEnv({"observation": {"type": "Kinematics", "order": "shuffled"}})
    with pytest.raises(ValueError, match="flatten"):
        HighwayFastEnv({"observation": {"type": "Kinematics", "flatten": True}})
    with pytest.raises(ValueError, match="OccupancyGrid"):
        HighwayFastEnv({"observation": {"type": "OccupancyGrid"}})
    with pytest.raises(ValueError, match="initial_lane_id"):
        HighwayFastEnv({"initial_lane_id": 3, "lanes_count": 3})
