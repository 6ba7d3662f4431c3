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
    "idmts/highway-v1": {"duration": 3, "vehicles_count": 6},
    "idmts/distraction-v1": {"duration": 3, "vehicles_count": 5, "task_rate": 0.5},
    "idmts/platoon-v1": {"duration": 5.0, "warmup": 5.0},
    "idmts/workload-v0": {},
    "idmts/workload-v1": {},
    "idmts/sumo-v2": {"duration": 5.0, "warmup": 2.0},
    "idmts/sumo-workload-v2": {"duration": 5.0, "warmup": 2.0, "task_rate": 0.5},
    "idmts/highway-fast-v0": {"duration": 3, "vehicles_count": 6},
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
    ("idmts/distraction-v1", "ego_driver"), ("idmts/platoon-v1", "driver_overrides"),
    ("idmts/workload-v0", "driver"), ("idmts/sumo-v2", "ego_driver"),
])
def test_driver_overrides_are_checked_alike(env_id, key):
    # one reader of DriverParams overrides: an unknown field and a non-number are named
    with pytest.raises(ValueError, match=rf"{key}.*unknown field\(s\) \['tau'\]"):
        make(env_id, **{key: {"tau": 1.0}})
    with pytest.raises(ValueError, match=rf"{key}.*'T'.*must be a number"):
        make(env_id, **{key: {"T": "slow"}})


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_the_spec_is_the_config(env_id):
    # the env's spec declares its id, and its defaults are what the env runs with
    env = make(env_id)
    cls = type(env.unwrapped)
    spec = cls.config_spec
    env.close()
    assert spec.env_id == env_id
    assert cls.default_config() == spec.defaults()
    assert {k.name for k in spec.keys} <= set(cls.default_config())


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_every_bounded_key_rejects_a_value_outside_its_range_by_name(env_id):
    # derived from the spec's declared ranges, not from the env's own messages: a value just
    # outside each bound, a wrong type for a bool, a value outside a choice
    spec = _cls(env_id).config_spec
    bad: list[tuple[str, object]] = []
    for k in spec.keys:
        if k.kind in ("float", "int"):
            step = 1 if k.kind == "int" else 1e-3
            if k.low is not None:
                bad.append((k.name, k.low if k.strict else k.low - step))
            if k.high is not None:
                bad.append((k.name, k.high + step))
            bad.append((k.name, "x"))
        elif k.kind == "bool":
            bad.append((k.name, "yes"))
        elif k.kind == "choice":
            bad.append((k.name, "no-such-choice"))
    assert bad
    for name, value in bad:
        with pytest.raises(ValueError, match=name):
            make(env_id, **{name: value})


def _cls(env_id: str) -> type:
    import importlib

    module, name = ENV_IDS[env_id].split(":")
    return getattr(importlib.import_module(module), name)


def test_docstrings_guides_and_defaults_files_are_written_from_the_specs():
    # the key list of every env's docstring, the key table of its guide page and its
    # configs/envs file equal what the spec gives (python -m idmts_env.envs.spec --write)
    from idmts_env.envs.spec import stale_texts
    from idmts_env.paths import repo_file

    assert stale_texts(repo_file("docs").parent) == []


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_the_defaults_file_reads_back_as_the_defaults(env_id):
    # YAML written from the spec loads back to the spec's defaults (and so does the file)
    import yaml

    from idmts_env.paths import repo_file

    spec = _cls(env_id).config_spec
    own = {k.name: k.default for k in spec.keys}
    assert yaml.safe_load(spec.yaml_text()) == own
    assert yaml.safe_load(repo_file(f"configs/envs/{spec.yaml_name}").read_text()) == own


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_the_docstring_follows_gymnasiums_sections(env_id):
    doc = _cls(env_id).__doc__
    heads = [line.strip()[3:] for line in doc.splitlines() if line.strip().startswith("## ")]
    want = ["Description", "Action Space", "Observation Space", "Rewards", "Starting State",
            "Episode End", "Arguments", "Version History"]
    assert [h for h in heads if h in want] == want
    assert ">>> env = gym.make(" in doc and env_id.split("/")[1] in doc


def test_an_old_version_points_to_the_new_one():
    # every earlier version of a registered id that is not registered itself (workload-v0 is
    # kept beside its v1) names the current one
    old = []
    for env_id in ENV_IDS:
        name, _, ver = env_id.rpartition("-v")
        old += [(f"{name}-v{k}", env_id) for k in range(int(ver))
                if f"{name}-v{k}" not in ENV_IDS]
    assert ("idmts/sumo-v1", "idmts/sumo-v2") in old
    for env_id, new in old:
        with pytest.raises(gym.error.DeprecatedEnv, match=new):
            gym.make(env_id)
