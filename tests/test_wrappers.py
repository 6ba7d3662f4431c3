"""idmts_env.wrappers: IDMTS traffic in stock scenes, frame-exact distraction, impairment,
workload control alone and beside driving, seeds, SubprocVecEnv, bad keywords."""

import functools
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import idmts_env  # noqa: F401
from idmts_env.envs import INFO_KEYS
from idmts_env.vehicles import DriverVehicle
from idmts_env.wrappers import (
    TRAFFIC_INFO_EXTRAS,
    WORKLOAD_OBS_NAMES,
    IDMTSTraffic,
    WorkloadControl,
    make_wrapped,
)

warnings.filterwarnings("ignore")

SCENE = {
    "highway-v0": {"vehicles_count": 6, "simulation_frequency": 5, "duration": 5},
    "merge-v0": {"simulation_frequency": 5, "duration": 5},
    "roundabout-v0": {"simulation_frequency": 5, "duration": 5},
    "intersection-v0": {"simulation_frequency": 5, "duration": 5},
}
CALL = {"type": "fixed", "intervals": [[0.3, 2.0]], "demand": 0.3, "task": "phone_call"}


def _traffic_is_law_driven(env):
    base = env.unwrapped
    others = [v for v in base.road.vehicles if v not in base.controlled_vehicles]
    return bool(others) and all(isinstance(v, DriverVehicle) for v in others)


@pytest.mark.parametrize("env_id", list(SCENE))
def test_stock_scenes_pass_check_env_with_idmts_traffic(env_id):
    env = make_wrapped(env_id, SCENE[env_id], traffic={"distraction": CALL,
                                                        "impairment": "default"})
    inner = gym.make(env_id, config=SCENE[env_id])
    assert env.observation_space == inner.observation_space
    assert env.action_space == inner.action_space
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert _traffic_is_law_driven(env)
    for key in (*INFO_KEYS, *TRAFFIC_INFO_EXTRAS):
        assert key in info, key
    for _ in range(3):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert _traffic_is_law_driven(env)
        assert set(INFO_KEYS) <= set(info) and info["min_ttc"] >= 0
        if term or trunc:
            break


def test_hard_coded_traffic_is_reclassed():
    # racetrack-v0 spawns highway-env IDMVehicles whatever other_vehicles_type says
    env = make_wrapped("racetrack-v0", {"simulation_frequency": 5})
    env.reset(seed=0)
    assert _traffic_is_law_driven(env)
    env.step(env.action_space.sample())
    assert _traffic_is_law_driven(env)


def test_schedule_reaches_vehicles_every_frame():
    # 5 frames per step (0.2 s); a call from 1.4 s starts in frame 2 of the second step
    frames = []
    env = make_wrapped("highway-v0", SCENE["highway-v0"], traffic={
        "distraction": {"type": "fixed", "intervals": [[1.4, 10.0]], "demand": 0.3}})
    env.reset(seed=0)
    base = env.unwrapped
    traffic = env.get_wrapper_attr("distraction").vehicles

    def probe(t):
        frames.append((round(t, 6), traffic[0].demand))

    from idmts_env.wrappers import FrameHooks
    FrameHooks.of(base).add(5, before=probe)
    env.step(1)
    env.step(1)
    assert [d for _, d in frames[:7]] == [0.0] * 7
    assert frames[7] == (1.4, 0.3) and all(d == 0.3 for _, d in frames[7:])


def test_impairment_during_the_task_only():
    env = make_wrapped("highway-v0", {**SCENE["highway-v0"], "policy_frequency": 5},
                       traffic={"distraction": {"type": "fixed", "intervals": [[0.4, 0.8]]},
                                "impairment": "default"})
    _, info = env.reset(seed=0)
    seen = [info["impaired"]]
    for _ in range(6):
        _, _, _, _, info = env.step(1)
        seen.append(info["impaired"])
    # one frame per step; step j's frame starts at 0.2 (j - 1) s: steps 3 and 4 are in the task
    n = len(env.get_wrapper_attr("distraction").vehicles)
    assert seen == [0, 0, 0, n, n, 0, 0]
    env = make_wrapped("highway-v0", SCENE["highway-v0"], traffic={"distraction": CALL})
    env.reset(seed=0)
    assert env.step(1)[4]["impaired"] == 0


def _rollout(seed, env_id="merge-v0"):
    env = make_wrapped(env_id, SCENE[env_id], traffic={"distraction": {"type": "stochastic"},
                                                        "impairment": "default"})
    env.action_space.seed(0)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info["mean_speed"])]
    for a in [1, 3, 1, 0]:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info["mean_speed"], info["min_ttc"], info["share_cfr"]))
        if term or trunc:
            break
    return out


def _same(a, b):
    return len(a) == len(b) and all(
        all(np.array_equal(x, y) for x, y in zip(ra, rb, strict=True))
        for ra, rb in zip(a, b, strict=True))


def test_seeds_reproduce():
    a, b, c = _rollout(3), _rollout(3), _rollout(4)
    assert _same(a, b) and not _same(a, c)


def test_workload_alone_spaces_and_delivery():
    env = make_wrapped("highway-v0", SCENE["highway-v0"], workload={
        "tasks": [{"name": "phone_call", "demand": 0.4, "mean_duration": 100.0,
                   "sd_duration": 1.0}], "task_rate": 5.0, "observation": "replace",
        "impairment": "default"})
    assert env.action_space == spaces.Discrete(2)
    assert env.observation_space.shape == (len(WORKLOAD_OBS_NAMES),)
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    ego = env.unwrapped.vehicle
    assert isinstance(ego, DriverVehicle) and ego.MODEL == "idmts"
    env.step(0)
    assert ego.demand == 0.0 and ego.impairment is None
    obs, r, term, trunc, info = env.step(1)
    assert info["delivered"] == 1 and math.isclose(ego.demand, 0.4)
    assert ego.impairment is not None
    assert math.isclose(obs[WORKLOAD_OBS_NAMES.index("demand")], 0.4, rel_tol=1e-6)
    assert math.isclose(r, sum(info["reward_terms"].values()))


def test_workload_beside_driving_on_followers():
    cfg = SCENE["merge-v0"]
    env = make_wrapped("merge-v0", cfg, traffic={"distraction": CALL}, workload={
        "drivers": [0, 2], "drive": True, "task_rate": 20.0, "max_wait": 100.0,
        "tasks": [{"demand": 0.5, "mean_duration": 50.0}]})
    inner = gym.make("merge-v0", config=cfg)
    assert env.action_space == spaces.Dict({"drive": inner.action_space,
                                            "workload": spaces.MultiBinary(2)})
    n_inner = int(np.prod(inner.observation_space.shape))
    assert env.observation_space.shape == (n_inner + 2 * len(WORKLOAD_OBS_NAMES),)
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    ctl = env.get_wrapper_attr("drivers")
    env.step({"drive": 1, "workload": np.array([0, 0])})  # tasks arrive, schedule on (0.3 s)
    assert [v.demand for v in ctl] == [0.3, 0.3]
    _, _, _, _, info = env.step({"drive": 1, "workload": np.array([1, 0])})
    assert info["delivered"] == 1 and info["demand"] == [0.5, 0.0]
    # the schedule's 0.3 and the delivered 0.5 add up; the held driver keeps the schedule's
    assert math.isclose(ctl[0].demand, 0.8) and math.isclose(ctl[1].demand, 0.3)
    env.step({"drive": 1, "workload": np.array([0, 0])})
    env.step({"drive": 1, "workload": np.array([0, 0])})  # the call ended at 2 s
    assert math.isclose(ctl[0].demand, 0.5) and ctl[1].demand == 0.0
    # a Dict observation where asked
    env = make_wrapped("merge-v0", cfg, workload={"drivers": [0], "drive": True,
                                                  "observation": "dict"})
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"obs", "workload"} and obs["workload"].shape == (10,)


def test_subproc_vec_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([functools.partial(make_wrapped, "merge-v0", SCENE["merge-v0"],
                                            {"distraction": CALL}) for _ in range(2)])
    try:
        venv.seed(0)
        obs = venv.reset()
        for _ in range(2):
            obs, r, done, info = venv.step(np.array([1, 1]))
        assert obs.shape[0] == 2 and np.isfinite(obs).all()
        assert all("share_bar" in i and "distracted" in i for i in info)
    finally:
        venv.close()


@pytest.mark.parametrize("kwargs,word", [
    ({"traffic": {"populaton": "ngsim_i80"}}, "populaton"),
    ({"traffic": {"population": "nope"}}, "population"),
    ({"traffic": {"distraction": {"type": "fixed", "start": 3}}}, "distraction"),
    ({"traffic": {"impairment": {"delay": -1}}}, "impairment"),
    ({"traffic": {"hard_braking": 2.0}}, "hard_braking"),
    ({"workload": {"task_rat": 1}}, "task_rat"),
    ({"workload": {"drivers": "ego", "drive": True}}, "drive"),
    ({"workload": {"tasks": [{"demand": 0.3}]}}, "mean_duration"),
    ({"workload": {"mode": "mix"}}, "mode"),
    ({"workload": {"observation": "flat"}}, "observation"),
])
def test_bad_keywords_name_the_key(kwargs, word):
    with pytest.raises(ValueError, match=word):
        make_wrapped("highway-v0", SCENE["highway-v0"], **kwargs)


def test_direct_construction_rejects_unknown_keywords():
    base = gym.make("highway-v0", config=SCENE["highway-v0"])
    with pytest.raises(ValueError, match="colour"):
        IDMTSTraffic(base, colour=1)
    with pytest.raises(ValueError, match="colour"):
        WorkloadControl(base, colour=1)
