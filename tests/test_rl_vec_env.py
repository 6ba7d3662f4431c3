"""Same-step autoreset of idmts/workload-v0's vector env and the SB3 adapter (rl.vec_env)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import idmts_env
from idmts_env.envs.ngsim_workload import NGSIMWorkloadEnv, NGSIMWorkloadVectorEnv
from idmts_env.envs.ngsim_workload import kernel as nw
from idmts_env.rl.recipes import Recipe
from idmts_env.rl.vec_env import SB3VecEnv, make_native_vec_env

CFG = {"duration": 2.0}  # 4 agent steps per episode


def _same_step(n: int) -> gym.vector.VectorEnv:
    idmts_env.register_envs()
    return gym.make_vec(nw.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode="same_step", config=CFG)


@pytest.mark.parametrize("n", [3, nw._BLOCK + 2])
def test_same_step_autoreset_equals_single_envs(n: int) -> None:
    venv = _same_step(n)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    singles = [gym.make(nw.ENV_ID, config=CFG).unwrapped for _ in range(n)]
    vobs, _ = venv.reset(seed=7)
    np.testing.assert_array_equal(vobs, np.stack([s.reset(seed=7 + i)[0]
                                                  for i, s in enumerate(singles)]))
    acts = np.random.default_rng(1).integers(0, 2, (13, n))
    ended = 0
    for t in range(13):
        vobs, vr, vterm, vtrunc, vinfo = venv.step(acts[t])
        for i, s in enumerate(singles):
            o, r, term, trunc, info = s.step(int(acts[t, i]))
            assert (r, term, trunc) == (vr[i], vterm[i], vtrunc[i])
            if term or trunc:
                ended += 1
                assert vinfo["_final_obs"][i]
                np.testing.assert_array_equal(vinfo["final_obs"][i], o)
                assert vinfo["final_info"]["episode_return"][i] == info["episode_return"]
                o, _ = s.reset()
            else:
                assert not vinfo.get("_final_obs", np.zeros(n, bool))[i]
            np.testing.assert_array_equal(vobs[i], o)
    assert ended >= 2 * n
    venv.close()


def test_bad_autoreset_mode_rejected() -> None:
    with pytest.raises(ValueError, match="autoreset_mode"):
        NGSIMWorkloadVectorEnv(2, CFG, autoreset_mode="disabled")
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3VecEnv(NGSIMWorkloadVectorEnv(2, CFG))


def test_sb3_adapter_hands_over_terminal_observations() -> None:
    n = 4
    vec = make_native_vec_env(nw.ENV_ID, n, seed=3, config=CFG)
    ref = [NGSIMWorkloadEnv(CFG) for _ in range(n)]
    obs = vec.reset()
    np.testing.assert_array_equal(obs, np.stack([e.reset(seed=3 + i)[0]
                                                 for i, e in enumerate(ref)]))
    returns = np.zeros(n)
    episodes = 0
    for _ in range(9):
        a = np.ones(n, np.int64)
        obs, rew, done, infos = vec.step(a)
        assert rew.dtype == np.float32 and done.dtype == bool and len(infos) == n
        for i, e in enumerate(ref):
            o, r, term, trunc, info = e.step(1)
            returns[i] += r
            assert done[i] == (term or trunc)
            if done[i]:
                episodes += 1
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
                # VecMonitor's episode return is the sum of the rewards (float32 steps)
                assert infos[i]["episode"]["r"] == pytest.approx(returns[i], abs=1e-4)
                assert infos[i]["episode_delivered"] == info["episode_delivered"]
                returns[i] = 0.0
                o, _ = e.reset()
            else:
                assert infos[i] == {}
            np.testing.assert_array_equal(obs[i], o)
    assert episodes >= n
    vec.close()


def test_native_recipe_trains_ppo_and_dqn(tmp_path) -> None:
    from idmts_env.rl.train import train

    for algo, extra in (("ppo", {"n_steps": 16, "batch_size": 32}),
                        ("dqn", {"learning_starts": 32, "buffer_size": 500})):
        recipe = Recipe.from_yaml(f"{algo}_workload").with_overrides(
            n_envs=4, total_timesteps=128, env_config=CFG, hyperparams=extra)
        assert recipe.vec_env == "native"
        res = train(recipe, tmp_path / algo, progress_bar=False, log=lambda _m: None)
        assert res.timesteps >= 128 and res.model_path.exists()


def test_native_needs_a_vector_entry_point() -> None:
    with pytest.raises(ValueError, match="no native vector environment"):
        make_native_vec_env("idmts/platoon-v1", 2)
