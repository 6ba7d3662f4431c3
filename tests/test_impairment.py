"""Impairment (delayed stimuli, glances away, perception noise) against independent derivations."""

import math

import numpy as np
import pytest

from conftest import phone_call, random_leader, reference_law
from idmts_env.impairment import (
    TASK_IMPAIRMENTS,
    GlanceModel,
    Impairment,
    PerceptionNoise,
    impairment_from_config,
    make_impairment,
)
from idmts_env.models import DriverParams, acceleration
from idmts_env.sim import follow_leader
from idmts_env.sim.perception import PerceptionPlan, new_state, perceive_one

P = DriverParams(a=1.5, b=2.0, s0=2.0, v0=30.0, T=1.2, delta=0.6, gamma=2.5)
DT = 0.1


def _run(impairment=None, demand=0.3, n=500, leader_seed=0, **kw):
    t, lx, lv = random_leader(n=n, dt=DT, seed=leader_seed)
    tr = follow_leader("idmts", P, t, lx, lv, 5.0, lx[0] - 5.0 - 25.0, lv[0], demand=demand,
                       impairment=impairment, **kw)
    return t, lx, lv, tr


@pytest.mark.parametrize("steps", [1, 3, 7])
def test_delay_of_k_steps_is_the_law_fed_states_k_steps_earlier(steps):
    t, lx, lv, tr = _run(Impairment(reaction_delay=steps * DT))
    dv = tr.v - lv
    earlier = acceleration("idmts", tr.gap[:-steps], tr.v[:-steps], dv[:-steps], P, 0.3)
    np.testing.assert_allclose(tr.acc[steps:], earlier, rtol=0, atol=1e-12)
    # and the delay matters: the undelayed follower drives differently
    assert np.max(np.abs(_run()[3].gap - tr.gap)) > 0.05


def test_fractional_delay_interpolates_between_steps():
    t, lx, lv, tr = _run(Impairment(reaction_delay=2.5 * DT))
    dv = tr.v - lv
    mid = [0.5 * (z[1:-2] + z[:-3]) for z in (tr.gap, tr.v, dv)]  # stimuli 2.5 steps back
    expect = [reference_law("idmts", s, v, d, P, 0.3) for s, v, d in zip(*mid, strict=True)]
    np.testing.assert_allclose(tr.acc[3:], expect, rtol=1e-9, atol=1e-9)


def test_delayed_follower_matches_an_independent_simulation():
    # plain Python: HDM delayed stimuli (1.7 steps) with linear interpolation, ballistic update
    delay = 0.17
    t, lx, lv, tr = _run(Impairment(reaction_delay=delay), n=300)
    x, v = lx[0] - 5.0 - 25.0, lv[0]
    hist = []
    xs = []
    for k in range(len(t)):
        gap = lx[k] - 5.0 - x
        hist.append((gap, v, v - lv[k]))
        xs.append(x)
        lag = min(delay / DT, k)
        j, beta = int(math.floor(lag)), lag - math.floor(lag)
        stim = [(1 - beta) * a + (beta * b if beta > 0 else 0.0)
                for a, b in zip(hist[k - j], hist[max(k - j - 1, 0)], strict=True)]
        acc = reference_law("idmts", *stim, P, 0.3)
        if k + 1 < len(t):
            if v + acc * DT < 0:
                x, v = x - v * v / (2 * acc), 0.0
            else:
                x, v = x + v * DT + 0.5 * acc * DT * DT, v + acc * DT
    np.testing.assert_allclose(tr.x, xs, rtol=0, atol=1e-8)


def test_impairment_is_off_by_default_and_only_during_the_task():
    base = _run()[3]
    for off in (None, Impairment(), {"reaction_delay": 0.0}):
        assert np.array_equal(_run(off)[3].gap, base.gap)
    demand = np.where(np.arange(500) >= 200, 0.3, 0.0)
    calm = _run(demand=demand)[3]
    tr = _run(Impairment(reaction_delay=0.5, glances=GlanceModel()), demand=demand)[3]
    # the task starts at step 200 (the impaired kernel may round differently at 1e-15)
    np.testing.assert_allclose(tr.gap[:201], calm.gap[:201], rtol=0, atol=1e-9)
    assert not np.allclose(tr.gap[200:], calm.gap[200:])


def test_glances_hold_the_last_state_seen():
    glances = GlanceModel(off_mean=1.5, off_sd=0.5, on_mean=1.0, on_sd=0.5)
    t, lx, lv, tr = _run(Impairment(glances=glances), n=2000)
    # replay the glance schedule: the same draws as the simulation (seed 0, one trajectory)
    plan = PerceptionPlan(1, np.random.default_rng(0))
    looking_away = np.array([plan.step([Impairment(glances=glances)], DT)[1][0]
                             for _ in range(2000)])
    assert 0.4 < looking_away.mean() < 0.8  # long-run share off road: 1.5 / 2.5 = 0.6
    starts = np.flatnonzero(np.diff(looking_away.astype(int)) == 1) + 1
    assert len(starts) > 20
    for k0 in starts:
        k1 = k0
        while k1 < 1999 and looking_away[k1]:
            k1 += 1
        # during a glance the law acts on the stimulus seen just before: a constant command
        np.testing.assert_allclose(tr.acc[k0:k1], tr.acc[k0 - 1], rtol=0, atol=1e-12)
    durations = np.diff(np.flatnonzero(np.diff(np.r_[0, looking_away.astype(int), 0]) != 0))
    assert np.mean(durations[::2]) * DT == pytest.approx(1.5, rel=0.15)


def test_perception_noise_is_an_ornstein_uhlenbeck_error_of_the_hdm():
    noise = PerceptionNoise(gap_cv=0.1, rate_sd=0.01, correlation_time=2.0)
    imp = Impairment(noise=noise)
    n = 40000
    plan = PerceptionPlan(1, np.random.default_rng(3))
    hist, mem = new_state(1, DT)
    log_ratio, rate_err = np.empty(n), np.empty(n)
    for k in range(n):
        pin, glancing, xi = plan.step([imp], DT)
        s, _, dv = perceive_one(0, k, 50.0, 20.0, 1.0, pin, glancing, xi, hist, mem)
        log_ratio[k], rate_err[k] = math.log(s / 50.0), dv - 1.0
    w = log_ratio / 0.1
    assert np.std(w) == pytest.approx(1.0, abs=0.1)  # unit-variance process
    lag_k = int(round(0.5 / DT))
    corr = np.corrcoef(w[:-lag_k], w[lag_k:])[0, 1]
    assert corr == pytest.approx(math.exp(-0.5 / 2.0), abs=0.06)  # exp(-lag / tau)
    # the rate error is s sigma_r w_r, s the true gap (HDM), with its own, independent process
    assert np.std(rate_err / (50.0 * 0.01)) == pytest.approx(1.0, abs=0.1)
    assert abs(np.corrcoef(w, rate_err)[0, 1]) < 0.1


def _errors_of_many_drivers(n, schedule, tau=20.0, seed=5):
    """Gap errors w = ln(perceived / true gap) / V_s of n independent drivers, one per step of
    ``schedule`` (True: a noisy task is on); NaN where no task is on."""
    noise = Impairment(noise=PerceptionNoise(gap_cv=0.1, rate_sd=0.01, correlation_time=tau))
    plan = PerceptionPlan(n, np.random.default_rng(seed))
    hist, mem = new_state(n, DT)
    out = np.full((len(schedule), n), np.nan)
    for k, on in enumerate(schedule):
        pin, glancing, xi = plan.step([noise if on else None] * n, DT)
        for i in range(n):
            s, _, dv = perceive_one(i, k, 50.0, 20.0, 1.0, pin, glancing, xi, hist, mem)
            if on:
                out[k, i] = math.log(s / 50.0) / 0.1
                # the rate error is scaled by the true gap, not the perceived one
                assert dv - 1.0 == pytest.approx(50.0 * 0.01 * mem[i, 4], rel=1e-12)
    return out


def test_perception_errors_start_stationary_and_decorrelate_between_tasks():
    """OU errors with tau 20 s: at a first task they are N(0, 1) at once (not 0, growing as
    1 - exp(-2 t / tau)); after a 20 s pause they keep a correlation exp(-1) with the last
    reading, as a process that ran through the pause would."""
    n = 6000
    pause = int(round(20.0 / DT))
    schedule = [False] * 5 + [True] * 10 + [False] * (pause - 1) + [True] * 2
    w = _errors_of_many_drivers(n, schedule)
    first = w[5]
    after_1s = w[14]
    se_var = math.sqrt(2.0 / n)  # sampling sd of a unit variance
    assert np.var(first) == pytest.approx(1.0, abs=5 * se_var)
    assert np.var(after_1s) == pytest.approx(1.0, abs=5 * se_var)
    resumed = w[15 + pause - 1]
    corr = np.corrcoef(after_1s, resumed)[0, 1]
    assert corr == pytest.approx(math.exp(-(pause * DT) / 20.0), abs=5 / math.sqrt(n))
    assert np.var(resumed) == pytest.approx(1.0, abs=5 * se_var)
    # within a task, consecutive steps keep exp(-dt / tau)
    corr1 = np.corrcoef(w[-2], w[-1])[0, 1]
    assert corr1 == pytest.approx(math.exp(-DT / 20.0), abs=0.003)


def test_impaired_runs_are_deterministic_per_seed():
    imp = Impairment(reaction_delay=0.3, glances=GlanceModel(), noise=PerceptionNoise())
    a, b, c = (_run(imp, seed=s)[3] for s in (1, 1, 2))
    assert np.array_equal(a.gap, b.gap)
    assert not np.array_equal(a.gap, c.gap)


def test_glances_away_cost_safety_behind_a_braking_leader():
    # a leader at 20 m/s brakes at 4 m/s2 to a stop after 10 s; the follower looks away from
    # 9.5 s (off-road glances of about 2 s): it reacts late and must brake harder
    t = np.arange(0.0, 30.0, DT)
    lv = np.where(t < 10, 20.0, np.maximum(0.0, 20.0 - 4.0 * (t - 10)))
    lx = 35.0 + np.concatenate([[0.0], np.cumsum(0.5 * (lv[1:] + lv[:-1]) * DT)])
    kw = dict(demand=0.3, seed=5)
    calm = follow_leader("idmts", P, t, lx, lv, 5.0, 0.0, 20.0, **kw)
    away = follow_leader("idmts", P, t, lx, lv, 5.0, 0.0, 20.0, **kw,
                         impairment=Impairment(glances=GlanceModel(2.0, 0.5, 0.5, 0.2)),
                         impaired=(t >= 9.5) & (t < 14.0))
    assert away.acc.min() < calm.acc.min() - 0.5


def test_config_reading_names_what_is_wrong():
    assert make_impairment("message") == TASK_IMPAIRMENTS["message"]
    imp = make_impairment({"reaction_delay": 0.4, "glances": "default", "noise": {"gap_cv": 0.2}})
    assert imp.reaction_delay == 0.4 and imp.glances == GlanceModel()
    assert imp.noise == PerceptionNoise(gap_cv=0.2)
    per_task = impairment_from_config({"phone_call": {"reaction_delay": 0.3}, "other": None})
    assert per_task.of("phone_call").reaction_delay == 0.3 and per_task.of("radio") is None
    assert impairment_from_config("default").of("message").glances is not None
    for bad, match in [({"reaction": 0.3}, r"unknown key\(s\) \['reaction'\]"),
                       ({"reaction_delay": -1}, "reaction_delay must be finite and >= 0"),
                       ({"reaction_delay": 9.0}, "at most 5.0"),
                       ({"glances": {"off": 1}}, r"impairment.glances: unknown key"),
                       ({"noise": {"correlation_time": 0}}, "correlation_time must be"),
                       ("texting", "unknown task kind 'texting'")]:
        with pytest.raises(ValueError, match=match):
            make_impairment(bad)
    with pytest.raises(ValueError, match="mixes impairment keys"):
        impairment_from_config({"reaction_delay": 0.3, "phone_call": None})


def test_several_tasks_combine_per_driver():
    cfg = impairment_from_config("default")
    imps = cfg.of_active(("phone_call", "message"), np.array([[1, 0], [0, 1], [1, 1], [0, 0]]))
    assert imps[0].glances is None and imps[1].glances is not None
    assert imps[2].glances is not None and imps[2].reaction_delay == 0.25
    assert imps[3] is None


def test_an_impaired_vehicle_acts_on_the_stimulus_of_k_frames_ago():
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.kinematics import Vehicle

    from idmts_env.vehicles import IDMTSVehicle

    road = Road(network=RoadNetwork.straight_road_network(1, speed_limit=40),
                np_random=np.random.default_rng(0))
    lane = road.network.get_lane(("0", "1", 0))
    follower = IDMTSVehicle(road, lane.position(100.0, 0), 0.0, 18.0, driver=P,
                            enable_lane_change=False, demand=0.3)
    leader = Vehicle(road, lane.position(150.0, 0), 0.0, 20.0)
    road.vehicles += [follower, leader]
    follower.enable_impairment(np.random.default_rng(1))
    follower.impairment = Impairment(reaction_delay=4 * DT)
    stimulus, command = [], []
    for k in range(150):
        leader.action = {"steering": 0.0, "acceleration": -1.5 if 40 <= k < 70 else 0.0}
        road.act()
        leader.action = {"steering": 0.0, "acceleration": -1.5 if 40 <= k < 70 else 0.0}
        stimulus.append((follower.gap, follower.speed, follower.speed - leader.speed))
        command.append(follower.commanded_acceleration)
        road.step(DT)
    stim = np.array(stimulus)
    # the history starts at the first step (frame 1): from frame 5 on the delay is 4 frames
    earlier = [reference_law("idmts", *stim[k - 4], P, 0.3) for k in range(5, 150)]
    np.testing.assert_allclose(command[5:], np.clip(earlier, -9.0, 6.0), rtol=1e-9, atol=1e-9)
    assert follower.impairment is not None and not follower.glancing


def test_chain_and_follow_leader_share_one_impaired_driver():
    from idmts_env.sim import Chain

    imp = Impairment(reaction_delay=0.23, glances=GlanceModel(), noise=PerceptionNoise())
    t, lx, lv = random_leader(n=400, dt=DT, seed=4)
    x0 = lx[0] - 5.0 - 20.0
    tr = follow_leader("idmts", P, t, lx, lv, 5.0, x0, lv[0], demand=0.3, impairment=imp,
                       seed=9)
    chain = Chain("idmts", P, [x0], [lv[0]], 5.0, impairment=imp, seed=9)
    xs = []
    for k in range(len(t)):
        xs.append(chain.state.x[0])
        chain.step(DT if k + 1 < len(t) else 0.0, 0.3, head_rear=lx[k] - 5.0, head_v=lv[k])
    np.testing.assert_allclose(xs, tr.x, rtol=0, atol=1e-9)


def _ring(impairment, start=60.0, seed=0, steps=60):
    import gymnasium as gym

    import idmts_env  # noqa: F401 - registers the ids

    env = gym.make("idmts/platoon-v1", config={
        "n_vehicles": 12, "ring_length": 200.0, "warmup": 0.0, "duration": 60.0,
        "distraction": {"type": "fixed", "intervals": [[start, 1e9]], "demand": 0.3,
                        "task": "message"}, "impairment": impairment})
    obs, info = env.reset(seed=seed)
    out, impaired = [obs], []
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(np.zeros(1, np.float32))
        out.append(obs)
        impaired.append(info["impaired"])
    return np.array(out), np.array(impaired)


def test_ring_environment_with_impaired_drivers():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    calm, _ = _ring(None, start=20.0)
    # configured, but no task in the episode: the same ring, bit for bit
    assert np.array_equal(_ring(None, start=1e8)[0], _ring("default", start=1e8)[0])
    hit, impaired = _ring("default", start=20.0)
    assert impaired[:35].max() == 0 and impaired[45:].min() == 12  # every driver has the task
    assert not np.allclose(hit, calm)
    again, _ = _ring("default", start=20.0)
    assert np.array_equal(hit, again)
    env = gym.make("idmts/platoon-v1", config={
        "distraction": phone_call(1.0, 50.0),
        "impairment": {"reaction_delay": 0.3, "noise": "default"}})
    check_env(env.unwrapped, skip_render_check=True)
    with pytest.raises(ValueError, match="needs a config\\['distraction'\\]"):
        gym.make("idmts/platoon-v1", config={"impairment": "default"})
    with pytest.raises(ValueError, match=r"config\['impairment'\]: unknown key"):
        gym.make("idmts/platoon-v1", config={"distraction": "none",
                                             "impairment": {"delay": 0.3}})


def test_a_population_carries_its_own_impairment(tmp_path):
    import gymnasium as gym
    import yaml

    from idmts_env.population import DriverPopulation

    spec = {"name": "older", "model": "idmts", "parameters": {
        "a": 1.0, "b": 1.5, "s0": 2.0, "v0": 30.0, "T": 1.2, "delta": 0.5, "gamma": 2.0},
        "impairment": {"phone_call": {"reaction_delay": 0.6}}}
    path = tmp_path / "older.yaml"
    path.write_text(yaml.safe_dump(spec))
    pop = DriverPopulation.from_yaml(path)
    assert pop.impairment.of("phone_call").reaction_delay == 0.6
    assert DriverPopulation.from_dict(pop.to_dict()).impairment == pop.impairment
    bad = dict(spec, impairment={"phone_call": {"delay": 1}})
    with pytest.raises(ValueError, match=r"impairment.phone_call: unknown key\(s\) \['delay'\]"):
        DriverPopulation.from_dict(bad)

    def ring(population, impairment=None):
        env = gym.make("idmts/platoon-v1", config={
            "n_vehicles": 8, "ring_length": 160.0, "warmup": 0.0, "duration": 20.0,
            "population": population, "impairment": impairment,
            "distraction": phone_call(2.0, 1e9)})
        env.reset(seed=0)
        for _ in range(20):
            _, _, _, _, info = env.step(np.zeros(1, np.float32))
        return info["impaired"]

    assert ring(str(path)) == 8  # the population's impairment applies by default
    assert ring(str(path), {"reaction_delay": 0.0}) == 0  # the env's own overrides it
    assert ring(dict(spec, impairment=None)) == 0
