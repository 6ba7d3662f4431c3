"""One contract for every registered id (``idmts_env.registration.ENV_IDS``).

Gymnasium's and Stable-Baselines3's ``check_env``; the same seed and actions give the same
episode; finite observations inside the observation space; an unknown config key is rejected
by name; the shared ``info`` schema (``idmts_env.traffic.INFO_KEYS``) after ``reset`` and
every ``step``; and the env runs in SB3's ``SubprocVecEnv`` workers. Each id runs with a
small config (seconds of simulated time).
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import idmts_env  # noqa: F401  (registers the ids)
from idmts_env.registration import ENV_IDS
from idmts_env.traffic import INFO_KEYS, SHARE_KEYS

SMALL: dict[str, dict] = {
    "idmts/highway-v0": {"duration": 3, "vehicles_count": 6},
    "idmts/distraction-v0": {"duration": 3, "vehicles_count": 5, "task_rate": 0.5},
    "idmts/platoon-v0": {"duration": 5.0, "warmup": 5.0},
    "idmts/workload-v0": {},
    "idmts/sumo-v0": {"duration": 5.0, "warmup": 2.0},
    "idmts/sumo-workload-v0": {"duration": 5.0, "warmup": 2.0, "task_rate": 0.5},
}


def make(env_id: str, **extra):
    return gym.make(env_id, config={**SMALL[env_id], **extra})


def test_every_registered_id_has_a_contract_config():
    assert set(SMALL) == set(ENV_IDS)
    assert all(i in gym.registry for i in ENV_IDS)


def _check_info(info: dict) -> None:
    missing = sorted(set(INFO_KEYS) - set(info))
    assert not missing, f"info lacks {missing}"
    for key in INFO_KEYS:
        val = float(info[key])
        if key == "min_ttc":
            assert val >= 0.0 and not math.isnan(val)
        else:
            assert math.isfinite(val), (key, info[key])
    shares = [info[k] for k in SHARE_KEYS]
    assert all(0.0 <= s <= 1.0 for s in shares) and sum(shares) <= 1.0 + 1e-9


def _rollout(env, seed: int, steps: int = 5):
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [(np.asarray(obs, float).copy(), 0.0)]
    _check_info(info)
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)), obs
        assert env.observation_space.contains(obs)
        _check_info(info)
        out.append((np.asarray(obs, float).copy(), float(r)))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_check_env_of_gymnasium_and_sb3(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check_env(env.unwrapped, skip_render_check=True)
            sb3_check_env(env.unwrapped, warn=False)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_same_seed_same_episode_and_the_info_schema(env_id):
    a, b = make(env_id), make(env_id)
    try:
        ra, rb = _rollout(a, 7), _rollout(b, 7)
        assert len(ra) == len(rb) >= 2
        for (oa, qa), (ob, qb) in zip(ra, rb, strict=True):
            np.testing.assert_array_equal(oa, ob)
            assert qa == qb
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_unknown_config_key_is_rejected_by_name(env_id):
    with pytest.raises((ValueError, KeyError), match="no_such_key"):
        make(env_id, no_such_key=1).reset(seed=0)


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_hard_braking_is_an_acceleration_below_zero_everywhere(env_id):
    # one sign for every env: a positive threshold (a deceleration magnitude) is refused
    with pytest.raises(ValueError, match=r"hard_braking.*acceleration \(m/s2, <= 0\), e.g. -2.5"):
        make(env_id, hard_braking=2.5).reset(seed=0)
    assert gym.spec(env_id) is not None
    env = make(env_id, hard_braking=-2.5)
    env.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_renders_an_rgb_array(env_id):
    env = gym.make(env_id, config=SMALL[env_id], render_mode="rgb_array")
    try:
        assert "rgb_array" in env.metadata["render_modes"]
        env.reset(seed=1)
        env.step(env.action_space.sample())
        img = env.render()
        assert isinstance(img, np.ndarray) and img.dtype == np.uint8
        assert img.ndim == 3 and img.shape[2] == 3 and min(img.shape[:2]) >= 100
        assert len(np.unique(img.reshape(-1, 3), axis=0)) >= 3      # a picture, not a blank
    finally:
        env.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_runs_in_subprocess_workers(env_id):
    from stable_baselines3.common.vec_env import SubprocVecEnv

    cfg, spec = SMALL[env_id], f"idmts_env:{env_id}"     # imports the package in the worker
    venv = SubprocVecEnv([lambda: gym.make(spec, config=cfg)] * 2, start_method="spawn")
    try:
        obs = venv.reset()
        assert obs.shape[0] == 2 and np.all(np.isfinite(obs))
        obs, rew, done, infos = venv.step(np.array([venv.action_space.sample()] * 2))
        assert np.all(np.isfinite(rew)) and len(infos) == 2
    finally:
        venv.close()


@pytest.mark.parametrize("env_id, key", [
    ("idmts/distraction-v0", "ego_driver"), ("idmts/platoon-v0", "driver_overrides"),
    ("idmts/workload-v0", "driver"), ("idmts/sumo-v0", "ego_driver"),
])
def test_driver_overrides_are_checked_alike(env_id, key):
    # one reader of DriverParams overrides: an unknown field and a non-number are named
    with pytest.raises(ValueError, match=rf"{key}.*unknown field\(s\) \['tau'\]"):
        make(env_id, **{key: {"tau": 1.0}})
    with pytest.raises(ValueError, match=rf"{key}.*'T'.*must be a number"):
        make(env_id, **{key: {"T": "slow"}})


YAML = {"idmts/highway-v0": "highway.yaml", "idmts/distraction-v0": "distraction.yaml",
        "idmts/platoon-v0": "platoon.yaml", "idmts/workload-v0": "workload_ngsim.yaml"}
"""The defaults file of each env that has one (configs/envs/)."""


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_defaults_yaml_and_docs_agree_with_the_code(env_id):
    # every key of the package's own (highway-env's keys are documented by highway-env):
    # the same default in configs/envs/*.yaml, and a row in the guides
    import yaml
    from highway_env.envs.highway_env import HighwayEnv

    from idmts_env.paths import repo_file

    env = make(env_id)
    defaults = type(env.unwrapped).default_config()
    env.close()
    own = set(defaults) - set(HighwayEnv.default_config())
    if env_id == "idmts/workload-v0":
        docs = repo_file("docs/guide/workload.md").read_text()
    else:                                  # the env's own section of the environments guide
        text = repo_file("docs/guide/environments.md").read_text()
        start = next(i for i, part in enumerate(text.split("\n## ")) if f"`{env_id}`" in
                     part.splitlines()[0])
        docs = text.split("\n## ")[start]
    missing = sorted(k for k in own if f"`{k}`" not in docs)
    assert not missing, f"keys missing from the {env_id} section of the guide: {missing}"
    if env_id in YAML:
        data = yaml.safe_load(repo_file(f"configs/envs/{YAML[env_id]}").read_text())
        assert sorted(own - set(data)) == [] and sorted(set(data) - set(defaults)) == []
        assert {k: v for k, v in data.items() if defaults[k] != v} == {}
