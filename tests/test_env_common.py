"""The baselines hook of the environments (the shared info schema: test_env_contract)."""

from __future__ import annotations

import math

import pytest

import idmts_env  # noqa: F401  (registers the ids)
from idmts_env.envs import Baseline
from idmts_env.rl.evaluate import baselines, make_eval_env, run_episode

SMALL = {
    "idmts/platoon-v1": {"duration": 5.0, "warmup": 5.0},
    "idmts/highway-v1": {"duration": 3, "vehicles_count": 6},
    "idmts/distraction-v1": {"duration": 3, "vehicles_count": 5, "task_rate": 0.5},
}


@pytest.mark.parametrize("env_id, names", [
    ("idmts/platoon-v1", ["all-human ring"]),
    ("idmts/highway-v1", ["keep lane (IDLE)"]),
    ("idmts/distraction-v1", ["never deliver", "always deliver", "TS threshold 0.8"]),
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
