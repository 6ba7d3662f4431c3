"""idmts/sumo-v2: API conformity, determinism per seed, the IDMTS ego against follow_leader,
the action's kinematics in closed form, collisions, backends and bad configs."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

libsumo = pytest.importorskip("libsumo")
pytest.importorskip("sumo")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import idmts_env  # noqa: E402, F401  (registers the ids)
from idmts_env.envs.sumo_env import (  # noqa: E402
    EGO,
    OBS_NAMES,
    STEP_KEYS,
    SumoEnv,
    SumoWorkloadEnv,
)
from idmts_env.sim import follow_leader  # noqa: E402
from idmts_env.traffic import INFO_KEYS  # noqa: E402


def _rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), rewards


def test_check_env_spaces_and_info():
    env = gym.make("idmts/sumo-v2", duration=5.0, warmup=2.0)
    check_env(env.unwrapped)
    obs, info = env.reset(seed=1)
    assert obs.shape == (len(OBS_NAMES),) and obs.dtype == np.float32
    assert set(INFO_KEYS) | set(STEP_KEYS) <= set(info)
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= 10.0)
    assert math.isclose(r, sum(info["reward_terms"].values()), rel_tol=0, abs_tol=1e-12)
    assert info["vehicles"] == 22 and info["t"] == pytest.approx(2.5)
    env.close()
    assert not libsumo.isLoaded()


def test_seeds_reproduce_and_differ():
    env = SumoEnv(duration=6.0, warmup=4.0)
    actions = np.random.default_rng(5).uniform(-1, 1, (12, 1)).astype(np.float32)
    o1, r1 = _rollout(env, actions, seed=3)
    o2, r2 = _rollout(env, actions, seed=3)
    o3, _ = _rollout(env, actions, seed=4)
    env.close()
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2 and len(o1) == 13
    assert not np.array_equal(o1, o3)


def test_idmts_ego_equals_follow_leader():
    """The ego driven by its own IDMTS driver (the baseline) on the ring, from rest, is
    follow_leader of the same driver behind the recorded leader, to rounding."""
    env = SumoEnv(scenario="ring", warmup=0.0, duration=20.0, action_repeat=1,
                  ego_control="idmts")
    env.reset(seed=3)
    veh = env.ts.vehicle
    lead = veh.getLeader(EGO, 250.0)[0]
    rows = []

    def record():
        gap = veh.getLeader(EGO, 250.0)[1] + veh.getMinGap(EGO)
        rows.append((env.sim.time, veh.getDistance(lead), veh.getSpeed(lead),
                     veh.getDistance(EGO), veh.getSpeed(EGO), gap))

    record()
    done = False
    while not done:
        _, _, term, trunc, info = env.step(np.array([1.0], np.float32))  # ignored
        assert not info["crashed"]
        record()
        done = term or trunc
    p = env.ego_params
    env.close()
    a = np.array(rows)
    assert len(a) == 201 and a[0, 2] < 0.5  # started from (nearly) rest
    lx = a[:, 1] - a[0, 1] + a[0, 3] + a[0, 5] + 5.0  # leader front on the ego's odometer
    np.testing.assert_allclose(lx - 5.0 - a[:, 3], a[:, 5], atol=1e-9)
    tr = follow_leader("idmts", p, a[:, 0], lx, a[:, 2], 5.0, a[0, 3], a[0, 4])
    assert np.abs(tr.x - a[:, 3]).max() < 1e-9
    assert np.abs(tr.v - a[:, 4]).max() < 1e-9
    assert np.any(tr.regime == 2)  # behaviour adaptation acted


def test_action_kinematics_and_observation():
    """On the road, full braking then full throttle for one agent step each (0.5 s) changes
    the ego's speed by -max_decel * 0.5 and +max_accel * 0.5 and moves it v T + a T^2 / 2."""
    env = SumoEnv(scenario="road", warmup=15.0, duration=10.0)
    obs, info = env.reset(seed=2)
    veh = env.ts.vehicle
    for u, acc in ((-1.0, -3.0), (1.0, 1.5)):
        v0, x0 = veh.getSpeed(EGO), veh.getDistance(EGO)
        obs, r, term, trunc, info = env.step(np.array([u], np.float32))
        assert not (term or trunc)
        assert veh.getSpeed(EGO) == pytest.approx(v0 + acc * 0.5, abs=1e-9)
        assert veh.getDistance(EGO) - x0 == pytest.approx(v0 * 0.5 + acc * 0.125, abs=1e-9)
        assert info["ego_acc"] == pytest.approx(acc, abs=1e-9)
    lid, dist = veh.getLeader(EGO, 250.0)
    gap = dist + veh.getMinGap(EGO)
    v, vl = veh.getSpeed(EGO), veh.getSpeed(lid)
    assert obs[0] == pytest.approx(v / 30.0, rel=1e-6)
    assert obs[1] == pytest.approx(min(gap / 100.0, 2.0), rel=1e-6)
    assert obs[2] == pytest.approx((v - vl) / 10.0, abs=1e-6)
    assert obs[3] == pytest.approx(vl / 30.0, rel=1e-6)
    assert obs[6] == pytest.approx(1.0, rel=1e-6)  # last acceleration / max_accel
    assert obs[9] == pytest.approx(1.0 - 2 / 20)
    # the headway term in closed form (s_safe = 2 m + v * 1 s)
    short = min(max((2.0 + v - gap) / (2.0 + v), 0.0), 1.0)
    assert info["reward_terms"]["headway"] == pytest.approx(-short, abs=1e-12)
    env.close()


def test_collision_terminates_and_idmts_ego_does_not_collide():
    """Holding 29 m/s behind slower traffic on the road ends in a collision; the ego's own
    IDMTS driver, same seed, does not collide."""
    out = {}
    for name, control in (("hold", "agent"), ("idmts", "idmts")):
        env = SumoEnv(scenario="road", warmup=20.0, duration=15.0, ego_control=control)
        env.reset(seed=0)
        total, n, term, trunc = 0.0, 0, False, False
        while not (term or trunc):
            _, r, term, trunc, info = env.step(np.zeros(1, np.float32))
            total += r
            n += 1
        out[name] = (term, info, total, n)
        env.close()
    term, info, total, n = out["hold"]
    assert term and info["crashed"] and info["collisions"] == 1
    assert info["ego_gap"] <= 0.0 and info["min_ttc"] == 0.0
    remaining = (30 - n) * 0.5
    assert info["reward_terms"]["collision"] == pytest.approx(-(10.0 + 2.0 * remaining))
    term, info, total, n = out["idmts"]
    assert not term and info["episode_collisions"] == 0 and n == 30


def test_two_envs_share_a_process_a_third_is_refused():
    """libsumo for the first, TraCI for the second (same trajectory), a clear error for a
    third; close() frees the simulation and the written scenario."""
    pytest.importorskip("traci")
    a, b, c = (SumoEnv(duration=3.0, warmup=2.0) for _ in range(3))
    try:
        oa, _ = a.reset(seed=7)
        ob, _ = b.reset(seed=7)
        assert a.sim.ts.__name__ == "libsumo" and b.sim.ts.__name__ == "traci"
        with pytest.raises(RuntimeError, match="subprocesses"):
            c.reset(seed=7)
        np.testing.assert_array_equal(oa, ob)
        for _ in range(3):
            act = np.array([0.3], np.float32)
            np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    finally:
        folder = Path(a.net).parent
        for env in (a, b, c):
            env.close()
    assert not libsumo.isLoaded() and not folder.exists()


def test_traffic_distraction_reaches_the_drivers():
    env = SumoEnv(distraction={"type": "fixed", "intervals": [[0.0, 100.0]], "demand": 0.4},
                  warmup=1.0, duration=2.0)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    st = env.sim.driver_state()
    env.close()
    assert len(st["id"]) == 21 and EGO not in st["id"]  # the 21 IDMTS drivers, not the ego
    np.testing.assert_array_equal(st["demand"], 0.4)


def test_baselines_hook():
    base = SumoEnv.baselines()
    assert set(base) == {"idmts ego", "hold speed"}
    assert base["idmts ego"].overrides == {"ego_control": "idmts"}
    env = SumoEnv()
    assert np.all(base["hold speed"].factory(env)(None) == 0.0)
    env.close()


@pytest.mark.parametrize("cfg, word", [
    ({"no_such_key": 1}, "no_such_key"),
    ({"scenario": "loop"}, "scenario"),
    ({"step_length": -0.1}, "step_length"),
    ({"action_repeat": 0}, "action_repeat"),
    ({"ego_control": "human"}, "ego_control"),
    ({"backend": "gui"}, "backend"),
    ({"model": "krauss"}, "model"),
    ({"population": "no_such_population"}, "population"),
    ({"ego_driver": {"a": 1.0, "q": 2.0}}, "'q'"),
    ({"ego_driver": {"a": -1.0}}, "ego_driver"),
    ({"distraction": {"type": "switch"}}, "unknown schedule"),
    ({"distraction": {"type": "fixed", "mode": "switch", "intervals": [[0, 10]],
                      "distracted": "simulator_distracted_idmts"}}, "additive"),
    ({"terminate_on_collision": "yes"}, "terminate_on_collision"),
])
def test_bad_config_names_the_key(cfg, word):
    with pytest.raises(ValueError, match=word):
        SumoEnv(config=cfg)


# -- idmts/sumo-workload-v2 ---------------------------------------------------------------------
def test_workload_check_env_and_task_accounting():
    from idmts_env.envs.sumo_env import WORKLOAD_KEYS, WORKLOAD_OBS_NAMES

    env = gym.make("idmts/sumo-workload-v2", duration=5.0, warmup=2.0, task_rate=0.5)
    check_env(env.unwrapped)
    for action in (0, 1):
        obs, info = env.reset(seed=4)
        assert obs.shape == (len(WORKLOAD_OBS_NAMES),) and set(WORKLOAD_KEYS) <= set(info)
        assert info["pending"] == 0 and info["episode_arrived"] == 0
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(action)
            done = term or trunc
            # every task that arrived is delivered, expired (or lost) or still waiting
            assert info["episode_arrived"] == (info["episode_delivered"]
                                               + info["episode_expired"] + info["pending"])
            assert math.isclose(r, sum(info["reward_terms"].values()), abs_tol=1e-12)
        assert info["episode_arrived"] > 0
        assert (info["episode_delivered"] == 0) == (action == 0)
    with pytest.raises(ValueError, match="0 \\(hold\\) or 1"):
        env.step(2)
    env.close()


def test_workload_arrivals_are_poisson():
    """1 task/s for 30 s, one draw per 0.1 s step with p = 1 - exp(-0.1): 5 seeds give
    5 * 300 p = 1427 arrivals in expectation (binomial sd 36)."""
    env = SumoWorkloadEnv(duration=30.0, warmup=0.0, task_rate=1.0, max_pending=16)
    total = 0
    for seed in range(5):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(1)
            done = term or trunc
        total += info["episode_arrived"]
    env.close()
    p = 1.0 - math.exp(-0.1)
    mean, sd = 5 * 300 * p, math.sqrt(5 * 300 * p * (1 - p))
    assert abs(total - mean) < 4 * sd, (total, mean)


def test_workload_demand_reaches_the_ego_law():
    """Tasks of demand 0.4 that outlast the episode, each delivered as it arrives: the ego is
    follow_leader with demand 0.4 x (tasks delivered so far) behind its recorded leader."""
    tasks = [{"name": "long", "demand": 0.4, "mean_duration": 1e4, "sd_duration": 1e-3}]
    env = SumoWorkloadEnv(warmup=2.0, duration=15.0, action_repeat=1, tasks=tasks,
                          task_rate=0.3, max_pending=8)
    env.reset(seed=5)
    veh = env.ts.vehicle
    lead = veh.getLeader(EGO, 250.0)[0]
    rows, delivered = [], []

    def record():
        gap = veh.getLeader(EGO, 250.0)[1] + veh.getMinGap(EGO)
        rows.append((env.sim.time, veh.getDistance(lead), veh.getSpeed(lead),
                     veh.getDistance(EGO), veh.getSpeed(EGO), gap))

    record()
    done = False
    while not done:
        _, _, term, trunc, info = env.step(1)
        delivered.append(info["delivered"])
        record()
        done = term or trunc
    p = env.ego_params
    env.close()
    a = np.array(rows)
    assert 2 <= sum(delivered) and info["demand"] == pytest.approx(0.4 * sum(delivered))
    demand = np.append(0.4 * np.cumsum(delivered), 0.0)  # demand of step k -> k + 1
    lx = a[:, 1] - a[0, 1] + a[0, 3] + a[0, 5] + 5.0
    tr = follow_leader("idmts", p, a[:, 0], lx, a[:, 2], 5.0, a[0, 3], a[0, 4],
                       demand=demand)
    assert np.abs(tr.x - a[:, 3]).max() < 1e-9 and np.abs(tr.v - a[:, 4]).max() < 1e-9
    plain = follow_leader("idmts", p, a[:, 0], lx, a[:, 2], 5.0, a[0, 3], a[0, 4])
    assert np.abs(plain.x - a[:, 3]).max() > 1e-3  # the demand changed the driving


def test_workload_baselines_and_keys():
    from idmts_env.envs.sumo_env import WORKLOAD_OBS_NAMES
    from idmts_env.traffic import SaturationGate

    assert set(SumoWorkloadEnv.baselines()) == {"never deliver", "always deliver",
                                                "saturation threshold"}
    obs = np.zeros(len(WORKLOAD_OBS_NAMES), np.float32)
    ts, queue = OBS_NAMES.index("task_saturation"), WORKLOAD_OBS_NAMES.index("queue_fill")
    assert WORKLOAD_OBS_NAMES.index("task_saturation") == ts
    gate = SaturationGate(0.8, ts, queue)
    obs[ts], obs[queue] = 0.5, 1 / 3
    assert gate(obs) == 1
    obs[ts] = 0.9
    assert gate(obs) == 0
    obs[ts], obs[queue] = 0.5, 0.0
    assert gate(obs) == 0
    for cfg, word in (({"max_accel": 1.0}, "max_accel"), ({"tasks": [{"demand": 0.3}]},
                                                          "mean_duration"),
                      ({"max_pending": 0}, "max_pending"), ({"max_wait": 0}, "max_wait")):
        with pytest.raises(ValueError, match=word):
            SumoWorkloadEnv(config=cfg)


def test_the_ego_drivers_v0_is_capped_by_the_lane_speed_limit():
    # the ego's own IDMTS driver wishes 60 m/s; on a free road at the lane's allowed speed
    # its law asks for no more acceleration (the cap holds v0 at the limit)
    env = SumoEnv(duration=5.0, warmup=2.0,
                  ego_driver={"a": 1.5, "b": 2.0, "s0": 2.0, "v0": 60.0, "T": 1.2})
    try:
        env.reset(seed=0)
        allowed = env.ts.vehicle.getAllowedSpeed(EGO)
        assert allowed < 60.0
        at_limit, _ = env._ego_law(1e9, allowed, allowed)
        below, _ = env._ego_law(1e9, 0.5 * allowed, 0.5 * allowed)
        assert at_limit == pytest.approx(0.0, abs=1e-9) and below > 0.5
    finally:
        env.close()


def test_ego_driver_overrides_fields_of_the_ego_draw_as_in_the_other_envs():
    # one meaning of ego_driver everywhere: fields set on the ego's draw from population
    plain, fixed = SumoEnv(duration=1.0, warmup=2.0), SumoEnv(duration=1.0, warmup=2.0,
                                                              ego_driver={"delta": 0.8})
    try:
        plain.reset(seed=3)
        fixed.reset(seed=3)
        a, b = plain.ego_params.to_dict(), fixed.ego_params.to_dict()
        assert b["delta"] == 0.8 and a["delta"] != 0.8
        assert {k: v for k, v in a.items() if k != "delta"} == \
            {k: v for k, v in b.items() if k != "delta"}
    finally:
        plain.close()
        fixed.close()
