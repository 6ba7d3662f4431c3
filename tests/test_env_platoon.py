"""idmts/platoon-v1: API conformity, determinism, agreement with the core ring simulator, the
phone-call adaptation of paper Fig. 1 against closed-form equilibria, robustness."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import idmts_env  # noqa: F401  (registers the ids)
from conftest import phone_call
from idmts_env.envs.platoon import OBS_NAMES, PlatoonEnv
from idmts_env.models import DriverParams, acceleration, adaptation_level, equilibrium_speed
from idmts_env.sim import simulate_ring


def _rollout(env: gym.Env, actions: np.ndarray, seed: int) -> tuple[np.ndarray, list[float]]:
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), rewards


def test_check_env_and_spaces():
    env = gym.make("idmts/platoon-v1", render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=1)
    assert obs.shape == (len(OBS_NAMES),) and obs.dtype == np.float32
    for key in ("mean_speed", "speed_std", "share_fdr", "share_cfr", "share_bar", "min_gap",
                "min_ttc", "collisions", "hard_braking"):
        assert key in info
    img = env.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3  # road, background, vehicles


def test_seeds_reproduce_and_differ():
    env = gym.make("idmts/platoon-v1", duration=20.0, warmup=10.0)
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (40, 1)).astype(np.float32)
    o1, r1 = _rollout(env, actions, seed=3)
    o2, r2 = _rollout(env, actions, seed=3)
    o3, _ = _rollout(env, actions, seed=4)
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2
    assert not np.array_equal(o1, o3)


def test_all_human_ring_matches_core_simulator():
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.0, delta=0.5, gamma=3.0)
    env = PlatoonEnv(n_vehicles=22, ring_length=230.0, controlled_vehicle=None, warmup=0.0,
                     action_repeat=1, duration=30.0, population=p, initial_jitter=1.0)
    env.reset(seed=7)
    x0, v0 = env.positions, env.speeds
    run = simulate_ring("idmts", p, 230.0, x0, v0, dt=0.1, n_steps=300)
    for _ in range(300):
        env.step(np.zeros(1, np.float32))
    np.testing.assert_allclose(env.positions, run.x[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(env.speeds, run.v[-1], rtol=0, atol=1e-9)
    # spread of speeds: the ring of these drivers is string-unstable, waves grow
    assert run.v[-1].std() > run.v[0].std()


def test_action_scaling_and_hard_braking():
    env = PlatoonEnv(warmup=0.0, action_repeat=1, initial_speed=5.0, max_accel=1.5,
                     max_decel=3.0, hard_braking=-2.5)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1.0], np.float32))
    assert info["ego_acc"] == pytest.approx(1.5)
    _, _, _, _, info = env.step(np.array([-0.5], np.float32))
    assert info["ego_acc"] == pytest.approx(-1.5)
    _, _, _, _, info = env.step(np.array([-1.0], np.float32))
    assert info["ego_acc"] == pytest.approx(-3.0)
    assert info["hard_braking"] >= 1
    # the ego's speed follows the ballistic update exactly: 5 + 0.1 (1.5 - 1.5 - 3.0)
    assert env.speeds[0] == pytest.approx(5.0 + 0.1 * (1.5 - 1.5 - 3.0))
    x = env.positions
    assert info["ego_gap"] == pytest.approx(x[-1] + 230.0 - 5.0 - x[0])  # leader one lap ahead


def test_safety_caps_the_command_by_the_driver_law():
    env = PlatoonEnv(warmup=20.0, action_repeat=1, max_accel=8.0, safety="human")
    env.reset(seed=1)
    p = env.params[0]
    for u in (1.0, -0.2, 1.0):
        gap, v = env.gaps[0], env.speeds[0]
        dv = v - env.speeds[-1]
        human = float(acceleration("idmts", gap, v, dv, p))
        _, _, _, _, info = env.step(np.array([u], np.float32))
        assert info["ego_acc"] == pytest.approx(min(u * (8.0 if u > 0 else 3.0), human))
    env.reset(seed=0)
    for _ in range(env.max_steps):  # full throttle never crashes under the cap
        _, _, term, trunc, info = env.step(np.array([1.0], np.float32))
        assert not term
    assert trunc and info["episode_collisions"] == 0 and info["min_gap"] > 1.0


def test_gipps_safety_cap_and_no_collision_at_full_throttle():
    env = PlatoonEnv(warmup=20.0, action_repeat=1, max_accel=8.0, safety="gipps")
    env.reset(seed=1)
    s0 = float(env.params.s0[0])
    for u in (1.0, 1.0, -1.0):
        gap, v, vl = env.gaps[0], env.speeds[0], env.speeds[-1]
        v_safe = -0.3 + np.sqrt(0.3**2 + vl**2 + 6.0 * (gap - s0))  # b = 3 m/s2, dt = 0.1 s
        _, _, _, _, info = env.step(np.array([u], np.float32))
        expect = min(u * (8.0 if u > 0 else 3.0), (v_safe - v) / 0.1)
        assert info["ego_acc"] == pytest.approx(expect)
    env.reset(seed=0)
    for _ in range(env.max_steps):
        _, _, term, trunc, info = env.step(np.array([1.0], np.float32))
        assert not term
    assert trunc and info["episode_collisions"] == 0


def _phone_call(delta: float) -> dict[str, float]:
    """A stable, homogeneous ring (10 drivers, 400 m, no jitter); everybody takes a phone call
    (additive demand 0.3) from t2 = 60 s to t4 = 160 s."""
    t2, t4 = 60.0, 160.0
    env = gym.make("idmts/platoon-v1", config={
        "n_vehicles": 10, "ring_length": 400.0, "controlled_vehicle": None, "warmup": 0.0,
        "duration": 300.0, "initial_jitter": 0.0,
        "population": {"delta": delta, "T": 1.2, "v0": 30.0, "gamma": 3.0},
        "distraction": phone_call(t2, t4, demand=0.3)})
    env.reset(seed=0)
    rec = {}
    while True:
        _, _, term, trunc, info = env.step(np.zeros(1, np.float32))
        t = info["t"]
        gap = float(env.unwrapped.gaps.mean())
        if abs(t - (t2 - 0.5)) < 1e-6:
            rec["v_before"], rec["h_before"] = info["mean_speed"], gap / info["ego_speed"]
        if abs(t - (t4 - 0.5)) < 1e-6:
            rec["v_call"], rec["h_call"] = info["mean_speed"], gap / info["ego_speed"]
            rec["bar_call"] = info["share_bar"]
        if term or trunc:
            rec["v_after"] = info["mean_speed"]
            break
    rec["gap"] = gap
    return rec


def test_phone_call_risk_averse_adapts_more_and_both_recover():
    averse, taker = _phone_call(0.8), _phone_call(0.2)
    gap = averse["gap"]
    for rec, delta in ((averse, 0.8), (taker, 0.2)):
        p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.2, delta=delta, gamma=3.0)
        # closed form of the BAR steady state: v T / s = (1 - delta)^(1/gamma) - demand
        kappa0 = (1 - delta) ** (1 / 3)
        v_eq0 = min(30.0, (gap - 2.0) / 1.2, kappa0 * gap / 1.2)
        v_eq1 = min(30.0, (gap - 2.0) / 1.2, (kappa0 - 0.3) * gap / 1.2)
        assert float(adaptation_level(p, 0.3)) == pytest.approx(kappa0 - 0.3)
        assert float(equilibrium_speed(gap, p, demand=0.3)) == pytest.approx(v_eq1)
        assert rec["v_before"] == pytest.approx(v_eq0, rel=1e-3)
        assert rec["v_call"] == pytest.approx(v_eq1, rel=2e-2)
        assert rec["bar_call"] == 1.0
        assert rec["v_after"] == pytest.approx(v_eq0, rel=2e-2)  # recovered after t4
    slow_averse = 1 - averse["v_call"] / averse["v_before"]
    slow_taker = 1 - taker["v_call"] / taker["v_before"]
    assert slow_taker > 0.2  # with additive demand the risk-taker adapts too ...
    assert slow_averse > slow_taker + 0.1  # ... but clearly less
    # on a ring the mean gap is fixed: the gap opens in time (time headway s / v)
    assert averse["h_call"] - averse["h_before"] > 2 * (taker["h_call"] - taker["h_before"])


def test_switch_mode_uses_distracted_parameters():
    slow = DriverParams(a=1.0, b=1.5, s0=2.0, v0=8.0, T=1.2, delta=0.5, gamma=3.0)
    env = PlatoonEnv(n_vehicles=10, ring_length=400.0, controlled_vehicle=None, warmup=0.0,
                     initial_jitter=0.0, duration=200.0,
                     distraction={"type": "fixed", "intervals": [[10.0, 60.0]], "mode": "switch",
                                  "distracted": slow})
    env.reset(seed=0)
    v = []
    for _ in range(400):
        _, _, _, _, info = env.step(np.zeros(1, np.float32))
        v.append(info["mean_speed"])
    v_free = float(equilibrium_speed(35.0, DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.0,
                                                        delta=0.5, gamma=3.0)))
    assert v[18] == pytest.approx(v_free, rel=1e-3)  # before the call: the default drivers
    assert v[118] == pytest.approx(8.0, abs=0.05)  # during: the distracted set's v0
    assert v[-1] == pytest.approx(v_free, rel=1e-2)  # after: back to normal


def test_collision_terminates_and_observations_stay_finite():
    env = PlatoonEnv(n_vehicles=22, ring_length=230.0, max_accel=8.0, warmup=0.0,
                     initial_speed=3.0, collision_penalty=10.0)
    env.reset(seed=0)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(np.array([1.0], np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        if term:
            break
    assert term and info["collisions"] >= 1 and r < -5
    env = PlatoonEnv(max_accel=8.0, warmup=0.0, initial_speed=3.0,
                     terminate_on_collision=False, duration=60.0)
    env.reset(seed=0)
    for _ in range(120):
        obs, r, term, trunc, info = env.step(np.array([1.0], np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert not term
    assert info["episode_collisions"] >= 1 and trunc


def test_collision_ends_the_episode_with_the_time_proportional_penalty():
    env = PlatoonEnv(max_accel=8.0, warmup=0.0, initial_speed=3.0, duration=300.0,
                     collision_penalty=7.0, collision_time_penalty=2.5)
    env.reset(seed=0)
    steps = 0
    while steps < 200:
        _, r, term, trunc, info = env.step(np.array([1.0], np.float32))
        steps += 1
        if term:
            break
        assert info["reward_terms"]["collision"] == 0.0
    assert term and not trunc and info["collisions"] >= 1
    remaining = 300.0 - steps * 0.5  # control time lost (s): 0.5 s per agent step
    assert remaining > 200.0  # full throttle crashes early
    terms = info["reward_terms"]
    assert terms["collision"] == pytest.approx(-(7.0 * info["collisions"] + 2.5 * remaining))
    assert r == pytest.approx(sum(terms.values()))
    assert r < -2.5 * remaining  # the crash costs more than all the time it saves


def test_reward_terms_closed_form_on_a_constructed_state():
    # homogeneous ring at its equilibrium, no jitter: after one integration step with the
    # ego commanding 0.6 m/s2 every quantity of the reward has a closed form
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.0, delta=0.5, gamma=3.0)
    cfg = dict(warmup=0.0, action_repeat=1, initial_jitter=0.0, min_time_headway=1.5,
               min_gap=2.0, max_accel=1.5, max_decel=3.0, speed_reward=1.3,
               speed_std_penalty=0.7, accel_penalty=0.2, jerk_penalty=0.3, headway_penalty=0.9,
               ttc_penalty=0.4, population=p)
    env = PlatoonEnv(**cfg)
    env.reset(seed=0)
    gap0 = 230.0 / 22 - 5.0
    v_e = float(equilibrium_speed(gap0, p, model="idmts"))
    np.testing.assert_allclose(env.speeds, v_e, rtol=0, atol=1e-12)
    obs, r, _, _, info = env.step(np.array([0.4], np.float32))
    a, dt = 0.6, 0.1
    v = v_e + a * dt
    gap = gap0 - 0.5 * a * dt * dt
    s_safe = 2.0 + 1.5 * v
    expect = {"speed": 1.3 * v_e / 10.0, "speed_std": 0.0, "accel": -0.2 * (a / 3.0) ** 2,
              "jerk": -0.3 * (a / 4.5) ** 2, "headway": -0.9 * (s_safe - gap) / s_safe,
              "ttc": 0.0,  # closing at 0.06 m/s: TTC ~ 90 s, far above 3 s
              "hard_braking": 0.0, "collision": 0.0}
    assert set(info["reward_terms"]) == set(expect)
    for key, val in expect.items():
        assert info["reward_terms"][key] == pytest.approx(val, abs=1e-7), key
    assert r == pytest.approx(sum(expect.values()), abs=1e-6)
    assert info["ego_gap"] == pytest.approx(gap, abs=1e-9)
    assert info["ego_ttc"] == pytest.approx(gap / (a * dt), rel=1e-6)
    names = list(OBS_NAMES)
    assert obs[names.index("headway_margin")] == pytest.approx((gap - s_safe) / gap0, rel=1e-5)
    assert obs[names.index("closing_rate")] == pytest.approx(a * dt / gap, rel=1e-5)
    # TTC, headway clipping, collision term: direct closed forms
    full = {**PlatoonEnv.default_config(), "ttc_threshold": 4.0, "collision_penalty": 10.0,
            "collision_time_penalty": 2.0}
    t = PlatoonEnv.reward_terms(full, 3.0, 1.0, gap=6.0, v=5.0, v_leader=3.0, ego_acc=-1.5,
                                last_acc=1.5, hard_braking=2, collisions=0, remaining_s=0.0)
    assert t["ttc"] == pytest.approx(-1.0 * (1 - 3.0 / 4.0))  # TTC 6 / 2 = 3 s
    assert t["headway"] == pytest.approx(-1.0 * (7.0 - 6.0) / 7.0)  # s_safe 2 + 5 x 1
    assert t["speed_std"] == pytest.approx(-0.1) and t["hard_braking"] == pytest.approx(-0.2)
    assert t["jerk"] == pytest.approx(-0.1 * (3.0 / 4.5) ** 2)
    t = PlatoonEnv.reward_terms(full, 3.0, 0.0, gap=-0.5, v=5.0, v_leader=3.0, ego_acc=0.0,
                                last_acc=0.0, hard_braking=0, collisions=1, remaining_s=100.0)
    assert t["ttc"] == -1.0 and t["headway"] == -1.0  # both saturate in contact
    assert t["collision"] == pytest.approx(-(10.0 + 2.0 * 100.0))


@pytest.mark.parametrize("params", [
    {"delta": 0.99, "gamma": 0.2, "T": 0.05},
    {"delta": 0.0, "gamma": 4.0, "T": 3.0, "a": 4.0, "b": 0.5, "s0": 0.0},
    {"capacity": 0.05, "v0": 0.5},
])
def test_extreme_valid_params_keep_observations_finite(params):
    env = PlatoonEnv(population=params, warmup=5.0, initial_speed=0.0, duration=20.0,
                     distraction=phone_call(0, 10, demand=5.0))
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(40):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        assert np.all(np.isfinite(env.speeds)) and np.all(env.speeds >= 0)
        if term or trunc:
            break


def test_population_name_and_driver_overrides():
    env = PlatoonEnv(population="ngsim_i80", driver_overrides={"delta": 0.8}, warmup=0.0)
    env.reset(seed=0)
    a1 = np.array(env.params.a)
    assert np.all(np.asarray(env.params.delta) == 0.8)
    assert np.unique(a1).size > 1  # heterogeneous drivers sampled
    env.reset(seed=0)
    np.testing.assert_array_equal(env.params.a, a1)


@pytest.mark.parametrize("config, key", [
    ({"n_vehicle": 22}, "n_vehicle"),
    ({"n_vehicles": 1}, "n_vehicles"),
    ({"ring_length": 50.0}, "ring_length"),
    ({"dt": 0.0}, "dt"),
    ({"controlled_vehicle": 22}, "controlled_vehicle"),
    ({"action_repeat": 0}, "action_repeat"),
    ({"initial_jitter": 5.0}, "initial_jitter"),
    ({"model": "gipps"}, "model"),
    ({"population": {"delta": 1.5}}, "delta"),
    ({"driver_overrides": {"DELTA": 0.5}}, "DELTA"),
    ({"distraction": {"type": "fixed", "when": 3}}, "when"),
    ({"jerk_penalty": float("nan")}, "jerk_penalty"),
    ({"safety": "idm"}, "safety"),
    ({"min_gap": 0.0}, "min_gap"),
    ({"min_time_headway": -1.0}, "min_time_headway"),
    ({"ttc_threshold": 0.0}, "ttc_threshold"),
    ({"collision_time_penalty": "large"}, "collision_time_penalty"),
    ({"headway_penalty": float("inf")}, "headway_penalty"),
])
def test_invalid_config_names_the_key(config, key):
    with pytest.raises(ValueError, match=key):
        gym.make("idmts/platoon-v1", config=config)


def test_all_human_baseline_ignores_actions():
    env = PlatoonEnv(controlled_vehicle=None, duration=10.0, warmup=5.0)
    o1, _ = _rollout(env, np.full((20, 1), 1.0, np.float32), seed=0)
    o2, _ = _rollout(env, np.full((20, 1), -1.0, np.float32), seed=0)
    np.testing.assert_array_equal(o1, o2)


def test_subproc_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("idmts_env:idmts/platoon-v1", n_envs=2, seed=0,
                        vec_env_cls=SubprocVecEnv, env_kwargs={"config": {"duration": 5.0}})
    try:
        obs = venv.reset()
        assert obs.shape == (2, len(OBS_NAMES))
        dones = []
        for _ in range(12):
            obs, rew, done, infos = venv.step(np.zeros((2, 1), np.float32))
            dones.append(done.copy())
        # 5 s of 0.5 s agent steps: truncated at step 10 and reset automatically
        assert np.array(dones)[:, 0].tolist() == [False] * 9 + [True, False, False]
        assert infos[0]["TimeLimit.truncated"] is False and np.all(np.isfinite(obs))
    finally:
        venv.close()
