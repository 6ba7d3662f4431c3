"""idmts/highway-v1: checker, configs, determinism, the paper's Fig. 1 phone-call scenario."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import idmts_env  # noqa: F401
from idmts_env.models import BAR
from idmts_env.vehicles import DriverVehicle

warnings.filterwarnings("ignore", category=DeprecationWarning)

FAST = {"vehicles_count": 6, "simulation_frequency": 5, "duration": 5}


def test_check_env_and_info():
    env = gym.make("idmts/highway-v1", config={**FAST, "distraction": {"type": "stochastic"}})
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(1)
    for key in ("share_fdr", "share_cfr", "share_bar", "min_ttc", "hard_braking", "collisions",
                "mean_task_saturation", "distracted"):
        assert key in info
    assert abs(info["share_fdr"] + info["share_cfr"] + info["share_bar"] - 1) < 1e-9
    assert info["distracted"] >= 0


def test_seeds_reproduce():
    def run(seed):
        env = gym.make("idmts/highway-v1", config={**FAST, "distraction": {"type": "stochastic"}})
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in [1, 3, 1, 0, 4]:
            obs, r, term, trunc, info = env.step(a)
            out.append(obs)
            if term or trunc:
                break
        return np.array(out)
    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_population_drives_traffic_and_idm_plus_population():
    env = gym.make("idmts/highway-v1", config={**FAST, "population": "simulator_normal_idmplus"})
    env.reset(seed=0)
    traffic = env.unwrapped.distraction.vehicles
    assert len(traffic) == 6 and all(v.MODEL == "idm+" for v in traffic)
    v0 = [v.driver.v0 for v in traffic]
    assert len(set(v0)) == 6


@pytest.mark.parametrize("env_id", ["idmts/highway-v1", "idmts/distraction-v1"])
def test_a_population_is_resolved_once_and_drives_every_vehicle(env_id, monkeypatch):
    """A population given as a mapping is built once; its one object is what the traffic's
    class and every spawned driver draw from (before, the env and the wrapper each built
    their own)."""
    import yaml

    from idmts_env.paths import config_path
    from idmts_env.population import DriverPopulation

    with open(config_path("populations", "ngsim_i80")) as fh:
        layout = yaml.safe_load(fh)
    built = []
    real = DriverPopulation.from_dict.__func__

    def counting(cls, d):
        if d is layout:        # not the YAML files of the env's other populations
            built.append(d)
        return real(cls, d)

    monkeypatch.setattr(DriverPopulation, "from_dict", classmethod(counting))
    env = gym.make(env_id, config={**FAST, "population": layout})
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert len(built) == 1
    pop = env.unwrapped._population
    classes = {type(v) for v in env.unwrapped.road.vehicles
               if isinstance(v, DriverVehicle) and v is not env.unwrapped.vehicle}
    assert classes and all(c.POPULATION is pop for c in classes)


def test_stock_traffic_type_still_allowed():
    env = gym.make("idmts/highway-v1", config={
        **FAST, "other_vehicles_type": "highway_env.vehicle.behavior.IDMVehicle"})
    env.reset(seed=0)
    obs, *_ = env.step(1)
    assert np.isfinite(obs).all()
    assert not any(isinstance(v, DriverVehicle) for v in env.unwrapped.road.vehicles[1:])


@pytest.mark.parametrize("cfg,word", [
    ({"populaton": "ngsim_i80"}, "populaton"),
    ({"population": "nope"}, "population"),
    ({"distraction": {"type": "fixed", "start": 3}}, "distraction"),
    ({"hard_braking": 2.0}, "hard_braking"),
    ({"vehicles_count": -1}, "vehicles_count"),
    ({"other_vehicles_type": "no.such.Class"}, "other_vehicles_type"),
])
def test_bad_config_names_key(cfg, word):
    with pytest.raises(ValueError, match=word):
        gym.make("idmts/highway-v1", config=cfg)


def test_finite_at_standstill_and_after_collisions():
    # extreme but valid drivers (max a, min b and T, delta 0.9) crowd one lane; the ego stops
    pop = {"name": "x", "model": "idmts", "parameters": {
        "a": 4.0, "b": 0.5, "s0": 1.0, "v0": 33.3, "T": 0.2, "delta": 0.9, "gamma": 1}}
    env = gym.make("idmts/highway-v1", config={
        "population": pop, "lanes_count": 1, "vehicles_count": 5, "simulation_frequency": 5,
        "duration": 20, "vehicles_density": 3, "distraction": {"type": "fixed",
                                                               "intervals": [[0, 20]],
                                                               "demand": 5.0},
        "action": {"type": "DiscreteMetaAction", "target_speeds": [0, 5, 10]}})
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, r, term, trunc, info = env.step(4)
        assert np.isfinite(obs).all() and np.isfinite(r)
        assert all(v.speed >= 0 for v in env.unwrapped.distraction.vehicles)
        if term or trunc:
            break
    assert env.unwrapped.vehicle.speed < 1.0


# --- the paper's Fig. 1: a phone call from t2 to t4 -------------------------------------------
T2, T4, END = 60, 110, 220


def _phone_call(delta, seed=0):
    """One-lane platoon of identical-but-for-v0 drivers; the ego stops behind it (target speed
    0), so the traffic ahead is undisturbed. Returns gap and speed per second, per vehicle."""
    pop = {"name": f"delta{delta}", "model": "idmts", "parameters": {
        "a": 1.0, "b": 1.5, "s0": 2.0, "v0": {"dist": "uniform", "min": 18.0, "max": 28.0},
        "T": 1.2, "delta": delta, "gamma": 3}}
    env = gym.make("idmts/highway-v1", config={
        "population": pop, "lanes_count": 1, "vehicles_count": 6, "duration": END,
        "simulation_frequency": 5,
        "distraction": {"type": "fixed", "intervals": [[T2, T4]], "demand": 0.3},
        "action": {"type": "DiscreteMetaAction", "target_speeds": [0, 5, 10]}})
    env.reset(seed=seed)
    traffic = env.unwrapped.distraction.vehicles
    gaps, speeds, bar = [], [], []
    for _ in range(END):
        env.step(4)
        gaps.append([v.gap for v in traffic])
        speeds.append([v.speed for v in traffic])
        bar.append([v.regime == BAR for v in traffic])
    return np.array(gaps), np.array(speeds), np.array(bar)


def _summary(delta):
    g, v, bar = _phone_call(delta)
    followers = np.all(g[T2 - 20:T2] < 150, axis=0)
    g, v = np.median(g[:, followers], axis=1), v[:, followers].mean(axis=1)
    return {
        "gap_before": g[T2 - 10:T2].mean(), "gap_call": g[T4 - 10:T4].mean(),
        "gap_after": g[END - 10:END].mean(),
        "v_before": v[T2 - 10:T2].mean(), "v_min_call": v[T2:T4].min(),
        "v_after": v[END - 10:END].mean(),
        "bar_share_call": bar[T2:T4][:, followers].mean(),
    }


def test_phone_call_risk_averse_adapts_more_and_both_recover():
    averse, taker = _summary(0.8), _summary(0.2)
    open_averse = averse["gap_call"] - averse["gap_before"]
    open_taker = taker["gap_call"] - taker["gap_before"]
    # both adapt under additive demand (see the README's distraction section), the
    # risk-averse clearly more
    assert open_taker > 0.2 * taker["gap_before"]
    assert open_averse > 2.0 * open_taker
    assert averse["v_before"] - averse["v_min_call"] > taker["v_before"] - taker["v_min_call"]
    assert averse["v_min_call"] < averse["v_before"] - 2.0
    assert averse["bar_share_call"] > 0.5
    # after the call (t4) both return to their pre-call gap and speed
    for s in (averse, taker):
        assert abs(s["gap_after"] - s["gap_before"]) < 0.1 * s["gap_before"]
        assert abs(s["v_after"] - s["v_before"]) < 0.5
    # independent check: before the call the risk-averse platoon sits at the BAR equilibrium
    # gap v T / (1 - delta)^(1/gamma) and the risk-taker at the IDM+ one s0 + v T
    assert abs(averse["gap_before"] - averse["v_before"] * 1.2 / 0.2 ** (1 / 3)) < 3.0
    assert abs(taker["gap_before"] - (2.0 + taker["v_before"] * 1.2)) < 3.0


def test_parameter_switching_during_call():
    dist_pop = {"name": "slow", "model": "idmts", "parameters": {
        "a": 1.0, "b": 1.5, "s0": 2.0, "v0": 20.0, "T": 2.5, "delta": 0.2, "gamma": 3}}
    env = gym.make("idmts/highway-v1", config={
        **FAST, "duration": 10,
        "distraction": {"type": "fixed", "intervals": [[2, 4]], "mode": "switch",
                        "distracted": dist_pop}})
    env.reset(seed=0)
    traffic = env.unwrapped.distraction.vehicles
    env.step(1)
    env.step(1)
    assert all(v.driver.T != 2.5 and v.demand == 0 for v in traffic)
    env.step(1)
    assert all(v.driver.T == 2.5 and v.distracted and v.demand == 0 for v in traffic)
    env.step(1)
    env.step(1)
    assert all(v.driver.T != 2.5 and not v.distracted for v in traffic)


def test_subproc_vec_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv
    venv = make_vec_env("idmts_env:idmts/highway-v1", n_envs=2, seed=0,
                        vec_env_cls=SubprocVecEnv, env_kwargs={"config": FAST})
    try:
        obs = venv.reset()
        obs, r, done, info = venv.step(np.array([1, 1]))
        assert obs.shape[0] == 2 and np.isfinite(obs).all()
    finally:
        venv.close()


def test_is_idmts_traffic_over_highway_v0_and_impairment_key():
    from highway_env.envs.highway_env import HighwayEnv

    from idmts_env.wrappers import IDMTSTraffic
    env = gym.make("idmts/highway-v1", config={
        **FAST, "distraction": {"type": "fixed", "intervals": [[1, 3]]}, "impairment": "default"})
    assert isinstance(env.unwrapped.wrapped, IDMTSTraffic)
    assert type(env.unwrapped.highway) is HighwayEnv
    _, info = env.reset(seed=0)
    impaired = [info["impaired"]] + [env.step(1)[4]["impaired"] for _ in range(4)]
    assert impaired == [0, 0, 6, 6, 0]
    with pytest.raises(ValueError, match="impairment"):
        gym.make("idmts/highway-v1", config={"impairment": {"delay": -1}})
