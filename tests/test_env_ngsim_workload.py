"""Tests of ``idmts/workload-v0`` (idmts_env.envs.ngsim_workload)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import yaml
from gymnasium.utils.env_checker import check_env

import idmts_env
from idmts_env.envs.ngsim_workload import (
    OBS_NAMES,
    HeuristicPolicy,
    NGSIMWorkloadEnv,
    NGSIMWorkloadVectorEnv,
    default_config,
    split_pairs,
    surrogate_measures,
)
from idmts_env.envs.ngsim_workload import kernel as nw
from idmts_env.episodes import run_episode

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"duration": 10.0}


def _actions(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, n)


def test_check_env_and_yaml_defaults() -> None:
    env = NGSIMWorkloadEnv(SHORT)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (len(OBS_NAMES),)
    with open(ROOT / "configs" / "envs" / "workload_ngsim.yaml") as fh:
        assert yaml.safe_load(fh) == default_config()


def test_deterministic_per_seed() -> None:
    a, b = NGSIMWorkloadEnv(SHORT), NGSIMWorkloadEnv(SHORT)
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=7)
    np.testing.assert_array_equal(oa, ob)
    for act in _actions(40):
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        if ra[2] or ra[3]:
            oa, _ = a.reset()
            ob, _ = b.reset()
            np.testing.assert_array_equal(oa, ob)
    o1, _ = a.reset(seed=1)
    o2, _ = a.reset(seed=2)
    assert not np.array_equal(o1, o2)


def test_observations_finite_in_every_state() -> None:
    cfg = {**SHORT, "task_rate": 2.0, "impairment": {
        "reaction_delay": 1.0, "glances": {"off_mean": 3.0, "off_sd": 2.0},
        "noise": "default"}, "terminate_on_collision": False}
    env = NGSIMWorkloadEnv(cfg)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
            obs, r, term, trunc, info = env.step(1)
            assert np.isfinite(r)
            done = term or trunc
    # contact, standstill and a huge gap
    b = env.batch
    for gap in (-3.0, 0.0, 1e9):
        b.F[0, nw.OX + 1] = b.F[0, nw.OX] - b.F[0, nw.OL] - gap
        b.F[0, nw.OV + 1] = 0.0 if gap > 1 else 30.0
        nw._observe(0, b.F, b.I, b.obs, *env.setup.tables[1:3], env.setup.tables[6],
                    env.setup.tk, env.setup.cf, env.setup.ci)
        assert np.all(np.isfinite(b.obs[0])) and env.observation_space.contains(b.obs[0])


def test_unknown_keys_rejected_by_name() -> None:
    with pytest.raises(ValueError, match="bogus"):
        NGSIMWorkloadEnv({"bogus": 1})
    with pytest.raises(ValueError, match="colour"):
        NGSIMWorkloadEnv(tasks=[{"demand": 0.3, "mean_duration": 5.0, "colour": 1}])
    with pytest.raises(ValueError, match="typo"):
        NGSIMWorkloadEnv(impairment={"typo": 1.0})
    with pytest.raises(ValueError, match="split"):
        NGSIMWorkloadEnv(split="validation")
    with pytest.raises(ValueError, match="bogus"):
        NGSIMWorkloadVectorEnv(2, config={"bogus": 1})


def test_splits_disjoint_by_vehicle() -> None:
    env = NGSIMWorkloadEnv(SHORT)
    keys = env.setup.data["keys"]
    train = split_pairs(keys, "train", 0)
    test = split_pairs(keys, "test", 0)
    assert len(train) and len(test)
    assert not set(keys[train]) & set(keys[test])
    assert sorted(np.concatenate([train, test])) == list(range(len(keys)))
    np.testing.assert_array_equal(train, split_pairs(keys, "train", 0))
    assert not np.array_equal(test, split_pairs(keys, "test", 1))
    env_test = NGSIMWorkloadEnv({**SHORT, "split": "test"})
    seen = {env_test.reset(seed=s)[1]["pair_id"] for s in range(20)}
    test_ids = set(env.setup.data["pair_id"][test])
    assert seen <= test_ids


def _pending_pair(cfg: dict, seed: int = 3) -> tuple[NGSIMWorkloadEnv, NGSIMWorkloadEnv]:
    a, b = NGSIMWorkloadEnv(cfg), NGSIMWorkloadEnv(cfg)
    a.reset(seed=seed)
    b.reset(seed=seed)
    while a.batch.I[0, nw.INP] == 0:
        a.step(0)
        b.step(0)
    return a, b


def test_delivery_raises_demand_and_impairment_changes_trajectory() -> None:
    msg = [{"name": "message", "demand": 0.5, "mean_duration": 8.0, "sd_duration": 1.0}]
    base = {**SHORT, "tasks": msg, "task_rate": 5.0, "n_followers": 1}
    # demand alone (no impairment): delivering raises the demand, holding does not
    a, b = _pending_pair({**base, "impairment": None})
    _, _, _, _, ia = a.step(1)
    _, _, _, _, ib = b.step(0)
    assert ia["delivered"] == 1 and ib["delivered"] == 0
    assert ia["demand"] == pytest.approx(0.5) and ib["demand"] == 0.0
    assert a.demand == pytest.approx(0.5) and b.demand == 0.0
    assert ia["glancing"] == 0.0 and ia["impaired"] == 0.0
    # the same delivery with the message's glances away changes the trajectory
    c, _ = _pending_pair({**base, "impairment": "default"})
    _, _, _, _, ic = c.step(1)
    assert ic["glancing"] > 0 and ic["impaired"] == 1.0
    xa, xc = [], []
    for _ in range(8):
        a.step(0)
        c.step(0)
        xa.append(a.positions[1])
        xc.append(c.positions[1])
    assert not np.allclose(xa, xc, rtol=0, atol=1e-9)


@pytest.mark.parametrize("env_id", [nw.ENV_ID, "idmts/workload-v1"])
@pytest.mark.parametrize("n", [3, nw._BLOCK + 3])  # within one block, across two
def test_vector_env_autoreset_and_equals_single_envs(n: int, env_id: str) -> None:
    idmts_env.register_envs()
    idmts_env.register_envs()  # idempotent
    seed = 11
    cfg = {"duration": 2.0}   # 4 agent steps per episode
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                        config=cfg)
    assert isinstance(venv, gym.vector.VectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    singles = [gym.make(env_id, config=cfg).unwrapped for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    np.testing.assert_array_equal(vobs, np.stack(sobs))
    acts = _actions(14 * n, 5).reshape(14, n)
    pending_reset = np.zeros(n, bool)
    n_resets = 0
    for t in range(14):
        vobs, vr, vterm, vtrunc, vinfo = venv.step(acts[t])
        for i, s in enumerate(singles):
            if pending_reset[i]:
                o, _ = s.reset()
                assert vinfo["_reset"][i] and vr[i] == 0.0
                assert not vterm[i] and not vtrunc[i]
                n_resets += 1
            else:
                assert not vinfo["_reset"][i]
                o, r, term, trunc, info = s.step(int(acts[t, i]))
                assert (r, term, trunc) == (vr[i], vterm[i], vtrunc[i])
                assert info["tet"] == vinfo["tet"][i]
            np.testing.assert_array_equal(vobs[i], o)
        pending_reset = vterm | vtrunc
    assert n_resets >= n
    venv.close()


def _stopped_leader_csv(path: Path, gap: float, speed: float, seconds: float) -> None:
    t = np.round(np.arange(0.0, seconds + 1e-9, 0.1), 1)
    lx = 200.0
    pd.DataFrame({"pair_id": 0, "t": t, "leader_x": lx, "leader_v": 0.0,
                  "leader_length": 5.0, "follower_x": lx - 5.0 - gap + speed * 0.0 * t,
                  "follower_v": speed}).to_csv(path, index=False)


def test_surrogate_measures_closed_forms(tmp_path: Path) -> None:
    # unit: constant-speed approach to a stopped leader, sampled at dt
    v, s0, thr, dt = 10.0, 60.05, 4.05, 0.1
    k = np.arange(1, 62)
    s = s0 - v * dt * k
    dv = np.full_like(s, v)
    mn, tet, tit, dmax, dexp = surrogate_measures(s, dv, thr, 3.35, dt)
    ttc = np.maximum(s, 0.0) / v
    inside = ttc <= thr
    assert tet == pytest.approx(dt * inside.sum())
    assert tit == pytest.approx(dt * np.sum(thr - ttc[inside]))
    # before contact the sums are Riemann sums of the continuous TET = TTC*, TIT = TTC*^2 / 2
    _, tet_c, tit_c, _, _ = surrogate_measures(s[s > 0], dv[s > 0], thr, 3.35, dt)
    assert tet_c == pytest.approx(thr, abs=dt)
    assert tit_c == pytest.approx(thr**2 / 2, abs=thr * dt)
    assert mn == 0.0
    drac = v**2 / (2 * np.maximum(s, 1e-3))
    assert dmax == pytest.approx(drac.max())
    assert dexp == pytest.approx(dt * np.sum(drac > 3.35))
    assert surrogate_measures(np.array([5.0]), np.array([-1.0]), thr, 3.35, dt)[0] == np.inf
    # the env on a constructed pair: a driver who barely reacts (a tiny, b huge) keeps
    # its speed up to a stopped leader; the info's measures follow the closed forms
    csv = tmp_path / "stopped.csv"
    _stopped_leader_csv(csv, s0, v, 10.0)
    env = NGSIMWorkloadEnv(data=str(csv), paper_filter=False, split="all", duration=10.0,
                           action_repeat=1, n_followers=0, task_rate=0.0, ttc_threshold=thr,
                           warmup=0.0,
                           driver={"a": 1e-6, "b": 1e6, "s0": 0.5, "T": 0.01, "delta": 0.0,
                                   "gamma": 1.0})
    env.reset(seed=0)
    infos = []
    term = trunc = False
    while not (term or trunc):
        _, r, term, trunc, info = env.step(0)
        infos.append(info)
    assert term and infos[-1]["collisions"] == 1 and len(infos) == 61
    assert infos[-1]["episode_tet"] == pytest.approx(dt * inside.sum(), rel=1e-9)
    assert infos[-1]["episode_tit"] == pytest.approx(dt * np.sum(thr - ttc[inside]), abs=1e-2)
    # DRAC and TTC at step 10 (gap 50.05 m, dv 10 m/s)
    assert infos[9]["drac_max"] == pytest.approx(v**2 / (2 * (s0 - 10 * v * dt)), rel=1e-4)
    assert infos[9]["min_ttc"] == pytest.approx((s0 - 10 * v * dt) / v, rel=1e-4)
    assert infos[-1]["reward_terms"]["collision"] == -50.0
    assert r == pytest.approx(sum(infos[-1]["reward_terms"].values()))


def test_baselines_and_oracle() -> None:
    cfg = {"duration": 15.0, "split": "test"}
    env = NGSIMWorkloadEnv(cfg)
    names = NGSIMWorkloadEnv.baselines()
    assert set(names) == {"never deliver", "always deliver", "TS threshold", "calm traffic",
                          "oracle"}
    for seed in range(3):
        rets = {}
        for name, base in names.items():
            pol = base.factory(env)
            rets[name] = run_episode(env, pol, seed).info["episode_return"]
        assert rets["never deliver"] <= 0.0
        for ret in rets.values():
            assert rets["oracle"] >= ret - 1e-9, (seed, rets)
    pol = HeuristicPolicy(nw.P_CALM, env)
    obs = np.zeros((4, len(OBS_NAMES)), np.float32)
    obs[:, nw._O_QUEUE] = 1.0
    obs[1, nw._O_LACC] = -1.0  # leader braking at 3 m/s2
    obs[2, nw._O_INV_TTC] = 0.5  # TTC 2 s
    obs[3, nw._O_QUEUE] = 0.0
    np.testing.assert_array_equal(pol.predict(obs)[0], [1, 0, 0, 0])


def test_warmup_starts_from_the_platoons_own_state(tmp_path: Path) -> None:
    # a leader slowing from 12 to 6 m/s and back; the pair is exactly as long as each
    # episode plus its warm-up, so both envs start at the record's first sample
    t = np.round(np.arange(0.0, 30.0 + 1e-9, 0.1), 1)
    lv = 9.0 + 3.0 * np.cos(2 * np.pi * t / 20.0)
    lx = 300.0 + np.concatenate([[0.0], np.cumsum(0.5 * (lv[1:] + lv[:-1]) * 0.1)])
    csv = tmp_path / "wave.csv"
    pd.DataFrame({"pair_id": 0, "t": t, "leader_x": lx, "leader_v": lv, "leader_length": 5.0,
                  "follower_x": lx - 5.0 - 8.0, "follower_v": 11.0}).to_csv(csv, index=False)
    common = dict(data=str(csv), paper_filter=False, split="all", task_rate=0.0)
    warm = NGSIMWorkloadEnv(**common, duration=25.0, warmup=5.0)
    cold = NGSIMWorkloadEnv(**common, duration=30.0, warmup=0.0)
    warm.reset(seed=4)
    cold.reset(seed=4)
    for _ in range(10):  # 10 agent steps of 0.5 s = the 5 s warm-up
        cold.step(0)
    np.testing.assert_allclose(warm.positions, cold.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(warm.speeds, cold.speeds, rtol=0, atol=1e-9)
    # the placement transient (recorded gap 8 m at 11 m/s, followers at equilibrium) is
    # braked off during the warm-up, not inside the measured episode
    warm_hb = sum(warm.step(0)[4]["hard_braking"] for _ in range(5))
    assert warm_hb == 0
    cold2 = NGSIMWorkloadEnv(**common, duration=30.0, warmup=0.0)
    cold2.reset(seed=4)
    assert sum(cold2.step(0)[4]["hard_braking"] for _ in range(5)) >= 1


def test_learned_policies_are_evaluated_deterministically():
    # an untrained PPO samples from a wide action distribution; run_episode uses its mode, so
    # the same seed gives the same episode whatever torch's generator did in between
    import torch
    from stable_baselines3 import PPO

    env = gym.make(nw.ENV_ID).unwrapped
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    first = run_episode(env, model, seed=11)
    torch.manual_seed(123)
    second = run_episode(env, model, seed=11)
    assert first == second
    obs, _ = env.reset(seed=11)
    want = model.predict(obs, deterministic=True)[0]
    assert all(model.predict(obs, deterministic=True)[0] == want for _ in range(5))
