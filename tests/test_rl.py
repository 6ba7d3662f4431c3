"""Stable-Baselines3 layer: every recipe trains briefly, saves, loads and evaluates; resume
continues the timestep count and the replay buffer; the commands print their table and reject
bad configs by name."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import idmts_env  # noqa: F401
from idmts_env.cli import main
from idmts_env.rl.callbacks import latest_checkpoint
from idmts_env.rl.evaluate import baselines, evaluate, make_eval_env, run_episode, summarise
from idmts_env.rl.recipes import Recipe, algo_class
from idmts_env.rl.train import train

AGENTS = Path(__file__).resolve().parents[1] / "configs" / "agents"
RECIPES = sorted(p.stem for p in AGENTS.glob("*.yaml"))

TINY_ENV = {
    "idmts/platoon-v1": {"duration": 20.0, "warmup": 5.0},
    "idmts/highway-v1": {"vehicles_count": 4, "duration": 8, "lanes_count": 2},
    "idmts/distraction-v1": {"vehicles_count": 4, "duration": 10, "lanes_count": 2},
}


def _tiny(recipe: Recipe, steps: int = 128) -> Recipe:
    hp: dict = {"policy_kwargs": {"net_arch": [16, 16]}}
    if recipe.algo in ("ppo", "recurrentppo"):
        hp.update(n_steps=64 // min(recipe.n_envs, 2), batch_size=32, n_epochs=1)
        if recipe.algo == "recurrentppo":
            hp["policy_kwargs"]["lstm_hidden_size"] = 8
    else:
        hp.update(learning_starts=32, batch_size=16)
        if recipe.algo == "dqn":
            hp.update(buffer_size=1000, target_update_interval=20)
        else:
            hp.update(buffer_size=1000)
    return recipe.with_overrides(total_timesteps=steps, n_envs=min(recipe.n_envs, 2),
                                 vec_env="dummy", env_config=TINY_ENV.get(recipe.env, {}),
                                 hyperparams=hp, eval={"freq": 64, "episodes": 1},
                                 checkpoint={"freq": 64})


def _env_available(env_id: str) -> bool:
    module = {"idmts/highway-v1": "idmts_env.envs.highway",
              "idmts/distraction-v1": "idmts_env.envs.workload"}.get(env_id)
    return module is None or importlib.util.find_spec(module) is not None


@pytest.mark.parametrize("name", RECIPES)
def test_recipe_trains_saves_loads_and_evaluates(name, tmp_path):
    recipe = Recipe.from_yaml(name)
    if not _env_available(recipe.env):
        pytest.skip(f"{recipe.env} is not part of this build")
    recipe = _tiny(recipe)
    res = train(recipe, tmp_path, progress_bar=False, log=lambda s: None)
    assert res.timesteps >= 128 and res.model_path.exists()
    assert (tmp_path / "best" / "best_model.zip").exists()  # EvalCallback kept a best model
    assert (tmp_path / "eval" / "evaluations.npz").exists()
    assert latest_checkpoint(tmp_path)[2] == res.timesteps
    assert any((tmp_path / "tb").rglob("events.out.tfevents.*"))
    model = algo_class(recipe.algo).load(res.model_path, device="cpu")
    assert model.num_timesteps == res.timesteps
    stats = evaluate(lambda obs: model.predict(obs, deterministic=True)[0], recipe.env,
                     recipe.env_config, episodes=1, seed=5)
    assert len(stats) == 1 and stats[0].length > 0 and np.isfinite(stats[0].ret)


def _small_sac(tmp_path: Path, steps: int) -> Recipe:
    return Recipe.from_dict({
        "algo": "sac", "env": "idmts/platoon-v1", "total_timesteps": steps,
        "env_config": {"duration": 10.0, "warmup": 0.0},
        "hyperparams": {"learning_starts": 20, "batch_size": 16, "buffer_size": 1000,
                        "policy_kwargs": {"net_arch": [16, 16]}},
        "eval": {"freq": 0, "episodes": 0}, "checkpoint": {"freq": 0}})


def test_resume_continues_counter_and_replay_buffer(tmp_path):
    first = train(_small_sac(tmp_path, 100), tmp_path, progress_bar=False, log=lambda s: None)
    assert first.timesteps == 100
    ckpt, buf, steps = latest_checkpoint(tmp_path)
    assert steps == 100 and buf is not None
    # resume through the command line with a larger budget
    rc = main(["train", "--resume", str(tmp_path), "--timesteps", "180", "--no-progress"])
    assert rc == 0
    model = algo_class("sac").load(tmp_path / "model.zip", device="cpu")
    assert model.num_timesteps == 180
    assert latest_checkpoint(tmp_path)[2] == 180
    model.load_replay_buffer(latest_checkpoint(tmp_path)[1])
    # 100 transitions from the first run + 80 new ones: the buffer was carried over
    assert model.replay_buffer.size() == 180
    assert yaml.safe_load((tmp_path / "recipe.yaml").read_text())["total_timesteps"] == 180


def test_cli_train_and_evaluate_print_table(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["train", "--env", "platoon", "--algo", "ppo", "--timesteps", "128", "--out",
               str(out), "--n-envs", "1", "--no-progress", "--hyperparams",
               '{"n_steps": 64, "batch_size": 32, "n_epochs": 1}', "--env-config",
               '{"duration": 15, "warmup": 5}'])
    assert rc == 0 and (out / "model.zip").exists()
    capsys.readouterr()
    plot = tmp_path / "ep.png"
    video = tmp_path / "ep.gif"
    rc = main(["evaluate", "--model", str(out / "model.zip"), "--episodes", "2",
               "--plot", str(plot), "--video", str(video)])
    text = capsys.readouterr().out
    assert rc == 0
    for col in ("return", "collisions / ep", "min TTC (s)", "hard brakes / ep",
                "mean speed (m/s)", "FDR %", "CFR %", "BAR %"):
        assert col in text
    assert "| ppo (model.zip) |" in text and "| baseline: all-human ring |" in text
    assert plot.stat().st_size > 1000 and video.exists()


def test_evaluation_numbers_match_a_manual_rollout():
    cfg = {"duration": 15.0, "warmup": 5.0, "controlled_vehicle": None}
    stats = evaluate(lambda obs: np.zeros(1, np.float32), "idmts/platoon-v1", cfg, 2, seed=3)
    env = make_eval_env("idmts/platoon-v1", cfg)
    for k, st in enumerate(stats):
        env.reset(seed=3 + k)
        ret, speeds, hb, ttc = 0.0, [], 0, np.inf
        while True:
            _, r, term, trunc, info = env.step(np.zeros(1, np.float32))
            ret += r
            speeds.append(info["mean_speed"])
            hb += info["hard_braking"]
            ttc = min(ttc, info["min_ttc"])
            if term or trunc:
                break
        assert st.ret == pytest.approx(ret) and st.length == 30
        assert st.mean_speed == pytest.approx(np.mean(speeds)) and st.hard_braking == hb
        assert st.min_ttc == ttc
    s = summarise(stats)
    assert s["return"] == pytest.approx(np.mean([x.ret for x in stats]))
    assert s["fdr"] + s["cfr"] + s["bar"] == pytest.approx(1.0)
    # the same run through run_episode directly
    assert run_episode(env, lambda o: np.zeros(1, np.float32), 3).ret == pytest.approx(
        stats[0].ret)


def test_platoon_baseline_is_the_all_human_ring():
    base = baselines("idmts/platoon-v1", {})
    assert list(base) == ["all-human ring"]
    policy, overrides = base["all-human ring"]
    assert overrides == {"controlled_vehicle": None}


def test_bad_config_keys_are_named(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("algo: ppo\nenv: idmts/platoon-v1\ntotal_timestep: 10\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "total_timestep" in capsys.readouterr().err
    bad.write_text("algo: ppo\nenv: idmts/platoon-v1\nhyperparams: {n_step: 64}\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "n_step" in capsys.readouterr().err
    assert main(["train", "--env", "platoon", "--algo", "ppo", "--env-config",
                 '{"ring_lenght": 300}', "--out", str(tmp_path / "o")]) == 2
    assert "ring_lenght" in capsys.readouterr().err
    bad.write_text("algo: ppo\nenv: idmts/platoon-v1\neval: {every: 5}\n")
    with pytest.raises(ValueError, match="every"):
        Recipe.from_yaml(bad)
    with pytest.raises(ValueError, match="algo"):
        Recipe.from_dict({"algo": "a2c", "env": "platoon"})
    assert main(["train", "--resume", str(tmp_path / "nothing")]) == 2
    assert "recipe.yaml" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_state_reading_baselines_act_in_the_evaluated_env():
    # the foresight oracle reads its environment's state: built for another instance it
    # would see no pending task and always hold
    from idmts_env.rl.evaluate import EnvPolicy, evaluate

    cfg = {"duration": 10.0, "split": "test"}
    found = baselines("idmts/workload-v0", cfg)
    oracle, _ = found["oracle"]
    never, _ = found["never deliver"]
    assert isinstance(oracle, EnvPolicy)
    with pytest.raises(TypeError, match="bound"):
        oracle(np.zeros(16, np.float32))
    got = evaluate(oracle, "idmts/workload-v0", cfg, 3, seed=5)
    held = evaluate(never, "idmts/workload-v0", cfg, 3, seed=5)
    assert sum(s.extra["delivered"] for s in got) > 0
    assert sum(s.extra["delivered"] for s in held) == 0
    # and it is the env's own oracle: the same episodes as the oracle run directly
    from idmts_env.envs.ngsim_workload import ForesightOracle, NGSIMWorkloadEnv

    env = NGSIMWorkloadEnv(cfg)
    ref = [run_episode(env, ForesightOracle(env), 5 + k).info["episode_delivered"]
           for k in range(3)]
    assert [s.extra["delivered"] for s in got] == ref


def test_a_recurrent_policy_keeps_its_state_through_an_episode_and_starts_afresh():
    """``Predictor`` passes back the state ``predict`` returned and ``episode_start`` True only
    at an episode's first call; ``run_episode`` starts every episode afresh."""
    from idmts_env.episodes import run_episode

    class Counting:                       # its state: steps since the episode started
        def __init__(self):
            self.calls = []

        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            self.calls.append((state, bool(episode_start[0]), deterministic))
            return 0, (0 if episode_start[0] else state + 1)

    pol = Counting()
    env = gym.make("idmts/workload-v1", config={"duration": 5.0})
    lengths = [run_episode(env, pol, seed).length for seed in (0, 1)]
    want = [(None, True, True)]
    want += [(j - 1, False, True) for j in range(1, lengths[0])]
    want += [(None, True, True)] + [(j - 1, False, True) for j in range(1, lengths[1])]
    assert pol.calls == want


def test_recurrent_ppo_evaluates_deterministically_with_its_state(tmp_path):
    """A tiny RecurrentPPO (sb3-contrib) on workload-v1's extended observation: the same
    seed gives the same episode, and ``idmts evaluate`` tells its algorithm from the zip."""
    from idmts_env.commands.rl import detect_algo
    from idmts_env.episodes import run_episode

    recipe = Recipe.from_dict({
        "algo": "recurrentppo", "env": "idmts/workload-v1", "total_timesteps": 64,
        "env_config": {"duration": 10.0, "observation": "extended"},
        "hyperparams": {"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                        "policy_kwargs": {"net_arch": [8], "lstm_hidden_size": 8}},
        "eval": {"freq": 0, "episodes": 0}, "checkpoint": {"freq": 0}})
    assert recipe.policy == "MlpLstmPolicy"
    res = train(recipe, tmp_path, progress_bar=False, log=lambda s: None)
    assert detect_algo(res.model_path) == "recurrentppo"
    model = algo_class("recurrentppo").load(res.model_path, device="cpu")
    env = gym.make("idmts/workload-v1", config=recipe.env_config)
    a, b = (run_episode(env, model, 3) for _ in range(2))
    assert a.ret == b.ret and a.length == b.length > 0
