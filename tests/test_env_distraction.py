"""idmts/distraction-v1: checker, task queue mechanics, reward terms, baselines, seeds."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import idmts_env  # noqa: F401
from idmts_env.envs.workload import (
    OBS_NAMES,
    TS_INDEX,
    AlwaysDeliver,
    SaturationThreshold,
)

warnings.filterwarnings("ignore", category=DeprecationWarning)

FAST = {"vehicles_count": 6, "simulation_frequency": 5, "duration": 15, "task_rate": 0.5}


def _episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        action, _ = policy.predict(obs)
        obs, r, term, trunc, info = env.step(action)
        assert np.isfinite(obs).all() and obs.shape == (len(OBS_NAMES),)
        assert env.observation_space.contains(obs)
        total += r
        steps += 1
        if term or trunc:
            return total, info, steps


def test_check_env():
    env = gym.make("idmts/distraction-v1", config=FAST)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space == gym.spaces.Discrete(2)


def test_reward_is_deliveries_minus_risk_terms():
    env = gym.make("idmts/distraction-v1", config={**FAST, "delivery_reward": 2.0,
                                                   "ttc_penalty": 0.5})
    obs, _ = env.reset(seed=1)
    for _ in range(15):
        obs, r, term, trunc, info = env.step(1)
        t = info["reward_terms"]
        assert math.isclose(r, sum(t.values()))
        assert math.isclose(t["delivery"], 2.0 * info["delivered"])
        assert t["ttc"] == (-0.5 if info["min_ttc"] < 2.0 else 0.0)
        if term or trunc:
            break


def test_holding_never_delivers_and_tasks_expire():
    env = gym.make("idmts/distraction-v1", config={**FAST, "max_wait": 3.0, "task_rate": 1.0})
    env.reset(seed=0)
    for _ in range(15):
        obs, r, term, trunc, info = env.step(0)
        assert info["demand"] == 0.0 and info["delivered"] == 0
        assert info["pending"] <= 3
    assert info["episode_delivered"] == 0 and info["episode_expired"] > 0
    # arrivals are Poisson(rate): about rate * duration of them (loose 5-sigma bound)
    assert abs(info["episode_arrived"] - 15) < 5 * math.sqrt(15)


def test_delivered_task_adds_demand_to_driver():
    env = gym.make("idmts/distraction-v1", config={
        **FAST, "tasks": [{"name": "call", "demand": 0.4, "mean_duration": 100.0,
                           "sd_duration": 1.0}], "task_rate": 5.0})
    env.reset(seed=0)
    env.step(0)  # let a task arrive
    obs, r, term, trunc, info = env.step(1)
    ego = env.unwrapped.vehicle
    assert info["delivered"] == 1 and math.isclose(ego.demand, 0.4)
    assert math.isclose(obs[OBS_NAMES.index("demand")], 0.4, rel_tol=1e-6)
    # TS in the observation is (v T / s + demand) / capacity of the ego driver
    assert ego.task_saturation >= 0.4 / ego.driver.capacity - 1e-9


def test_switch_mode_changes_parameters_not_demand():
    env = gym.make("idmts/distraction-v1", config={
        **FAST, "mode": "switch", "task_rate": 5.0,
        "tasks": [{"demand": 0.4, "mean_duration": 100.0, "sd_duration": 1.0}]})
    env.reset(seed=0)
    ego = env.unwrapped.vehicle
    normal = ego.driver
    env.step(0)
    env.step(1)
    assert ego.demand == 0.0 and ego.distracted and ego.driver is not normal
    assert ego.driver == ego.distracted_driver


def test_baselines_and_seeds():
    env = gym.make("idmts/distraction-v1", config=FAST)
    r1, info1, _ = _episode(env, AlwaysDeliver(), seed=3)
    r2, info2, _ = _episode(env, AlwaysDeliver(), seed=3)
    assert r1 == r2 and info1["episode_delivered"] == info2["episode_delivered"]
    thr = SaturationThreshold(threshold=1e-6)  # TS is always above: never delivers
    r3, info3, _ = _episode(env, thr, seed=3)
    assert info3["episode_delivered"] == 0
    assert info1["episode_delivered"] > 0
    # batched predict (SB3 style)
    obs = np.zeros((4, len(OBS_NAMES)), dtype=np.float32)
    obs[:, TS_INDEX] = [0.2, 0.9, 0.5, 2.0]
    obs[:, OBS_NAMES.index("queue_fill")] = 1.0
    act, _ = SaturationThreshold(0.8).predict(obs)
    assert act.tolist() == [1, 0, 1, 0]
    assert AlwaysDeliver().predict(obs)[0].tolist() == [1, 1, 1, 1]


def test_extreme_driver_stays_finite():
    env = gym.make("idmts/distraction-v1", config={
        **FAST, "ego_driver": {"a": 4.0, "b": 0.5, "T": 0.2, "delta": 0.9, "gamma": 1.0},
        "tasks": [{"demand": 5.0, "mean_duration": 50.0}], "vehicles_density": 3})
    _episode(env, AlwaysDeliver(), seed=0)


@pytest.mark.parametrize("cfg,word", [
    ({"task_rat": 1}, "task_rat"),
    ({"mode": "mix"}, "mode"),
    ({"tasks": [{"demand": 0.3}]}, "mean_duration"),
    ({"tasks": [{"demand": 0.3, "mean_duration": 4, "color": 1}]}, "color"),
    ({"ego_driver": {"tau": 1}}, "ego_driver"),
    ({"ego_population": "ngsim_i80_idmplus"}, "ego_population"),
    ({"max_pending": 0}, "max_pending"),
    ({"ttc_threshold": -1}, "ttc_threshold"),
])
def test_bad_config_names_key(cfg, word):
    with pytest.raises(ValueError, match=word):
        gym.make("idmts/distraction-v1", config=cfg)


def test_subproc_vec_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv
    venv = make_vec_env("idmts_env:idmts/distraction-v1", n_envs=2, seed=0,
                        vec_env_cls=SubprocVecEnv, env_kwargs={"config": FAST})
    try:
        venv.reset()
        obs, r, done, info = venv.step(np.array([1, 0]))
        assert obs.shape == (2, len(OBS_NAMES)) and np.isfinite(obs).all()
    finally:
        venv.close()


def test_is_workload_control_and_impairment_by_task_kind():
    from idmts_env.wrappers import IDMTSTraffic, WorkloadControl
    env = gym.make("idmts/distraction-v1", config={
        **FAST, "task_rate": 5.0, "impairment": "default",
        "tasks": [{"name": "message", "demand": 0.5, "mean_duration": 100.0,
                   "sd_duration": 1.0}]})
    wrapped = env.unwrapped.wrapped
    assert isinstance(wrapped, WorkloadControl) and isinstance(wrapped.env, IDMTSTraffic)
    env.reset(seed=0)
    ego = env.unwrapped.vehicle
    env.step(0)
    assert ego.impairment is None
    env.step(1)
    assert ego.impairment is not None
