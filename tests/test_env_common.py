"""What the three environments share: the info schema and the baselines hook."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import idmts_env  # noqa: F401  (registers the ids)
from idmts_env.envs import INFO_KEYS, SHARE_KEYS, Baseline
from idmts_env.rl.evaluate import baselines, make_eval_env, run_episode

SMALL = {
    "idmts/platoon-v0": {"duration": 5.0, "warmup": 5.0},
    "idmts/highway-v0": {"duration": 3, "vehicles_count": 6},
    "idmts/distraction-v0": {"duration": 3, "vehicles_count": 5, "task_rate": 0.5},
}


def _check_info(info: dict) -> None:
    missing = sorted(set(INFO_KEYS) - set(info))
    assert not missing, f"info lacks {missing}"
    for key in INFO_KEYS:
        val = float(info[key])
        if key == "min_ttc":  # inf when nobody closes in, never NaN or negative
            assert val >= 0.0 and not math.isnan(val)
        else:
            assert math.isfinite(val), (key, info[key])
    assert isinstance(info["crashed"], (bool, np.bool_))
    shares = [info[k] for k in SHARE_KEYS]
    assert all(0.0 <= s <= 1.0 for s in shares) and sum(shares) <= 1.0 + 1e-9


@pytest.mark.parametrize("env_id", list(SMALL))
def test_every_env_reports_the_shared_info_keys(env_id):
    env = gym.make(env_id, config=SMALL[env_id])
    try:
        _obs, info = env.reset(seed=0)
        _check_info(info)
        for _ in range(3):
            _obs, _r, term, trunc, info = env.step(env.action_space.sample())
            _check_info(info)
            assert info["mean_speed"] >= 0.0
            if term or trunc:
                break
    finally:
        env.close()


@pytest.mark.parametrize("env_id, names", [
    ("idmts/platoon-v0", ["all-human ring"]),
    ("idmts/highway-v0", ["keep lane (IDLE)"]),
    ("idmts/distraction-v0", ["never deliver", "always deliver", "TS threshold 0.8"]),
])
def test_baselines_hook_drives_evaluate(env_id, names):
    env = make_eval_env(env_id, SMALL[env_id])
    try:
        hook = type(env.unwrapped).baselines()
    finally:
        env.close()
    assert list(hook) == names and all(isinstance(b, Baseline) for b in hook.values())
    found = baselines(env_id, SMALL[env_id])
    assert list(found) == names
    for name, (policy, overrides) in found.items():
        assert overrides == dict(hook[name].overrides)
        env = make_eval_env(env_id, {**SMALL[env_id], **overrides})
        try:
            st = run_episode(env, policy, seed=1, max_steps=3)
        finally:
            env.close()
        assert st.length >= 1 and math.isfinite(st.mean_speed)


def test_env_without_hook_has_no_baselines():
    assert baselines("CartPole-v1") == {}
