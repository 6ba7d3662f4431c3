"""Distraction schedules: fixed intervals, naturalistic episodes, agent control, configs."""

import math

import numpy as np
import pytest

from idmts_env.distraction import (
    NATURALISTIC_TASKS,
    AgentControlled,
    FixedIntervals,
    NoDistraction,
    StochasticEpisodes,
    Task,
    make_schedule,
)


def test_none():
    s = make_schedule(None)
    s.reset(4, np.random.default_rng(0))
    assert isinstance(s, NoDistraction)
    assert np.all(s.demand(10.0) == 0) and not s.active(10.0).any()


def test_fixed_phone_call_t2_t4():
    s = FixedIntervals([(2.0, 4.0)], demand=0.3)
    s.reset(3, np.random.default_rng(0))
    assert np.all(s.demand(1.99) == 0)
    assert np.allclose(s.demand(2.0), 0.3) and np.allclose(s.demand(3.9), 0.3)
    assert np.all(s.demand(4.0) == 0)
    assert s.active(3.0).all() and not s.active(5.0).any()


def test_overlapping_intervals_add():
    s = FixedIntervals([(0, 10), (5, 15)], demand=0.2)
    s.reset(1, np.random.default_rng(0))
    assert np.allclose(s.demand(7.0), 0.4)


def test_driver_selection():
    s = FixedIntervals([(0, 1)], drivers=[1, 3])
    s.reset(5, np.random.default_rng(0))
    assert s.active(0.5).tolist() == [False, True, False, True, False]
    s = FixedIntervals([(0, 1)], drivers=0.4)
    s.reset(10, np.random.default_rng(0))
    assert s.active(0.5).sum() == 4


def test_lognormal_fit_matches_mean_and_sd():
    t = Task("phone", 0.329, 1.47, 92.7, 176.3)
    mu, sigma = t.lognormal
    assert math.isclose(math.exp(mu + sigma**2 / 2), 92.7, rel_tol=1e-12)
    sd = math.sqrt((math.exp(sigma**2) - 1) * math.exp(2 * mu + sigma**2))
    assert math.isclose(sd, 176.3, rel_tol=1e-12)


def test_stochastic_long_run_exposure_and_durations():
    """Over a long horizon: the share of drivers ever on a task is its exposure; exposed
    drivers start ``rate`` episodes per hour and spend mean_duration on each (renewal-reward
    theorem), so their time share is rate * mean_duration / 3600."""
    s = StochasticEpisodes(tasks=[Task("dial", 0.357, 40.0, 12.9, None, 0.5),
                                  Task("audio", 0.6, 90.0, 5.5, 3.0, 0.2)])
    n, horizon = 300, 4000.0
    s.reset(n, np.random.default_rng(0))
    for j, task in enumerate(s.tasks):
        on, durs, starts, exposed = 0.0, [], 0, 0
        for i in range(n):
            eps = s.episodes(i, j, horizon)
            exposed += bool(eps)
            on += sum(min(b, horizon) - a for a, b in eps)
            durs += [b - a for a, b in eps[1:]]
            starts += len(eps)
        assert abs(exposed / n - task.exposure) < 0.07, task.name
        share = on / (exposed * horizon)
        assert abs(share - task.rate * task.mean_duration / 3600) < 0.03, task.name
        assert abs(starts / exposed / (horizon / 3600) / task.rate - 1) < 0.1, task.name
        assert abs(np.mean(durs) / task.mean_duration - 1) < 0.1, task.name
    # demand adds up over tasks
    t = 123.4
    d = s.demand(t)
    for i in range(n):
        exp = sum(task.demand for j, task in enumerate(s.tasks)
                  if any(a <= t < b for a, b in s.episodes(i, j, t + 1)))
        assert math.isclose(d[i], exp)


def test_stochastic_active_tasks_in_any_query_order_are_the_episodes():
    # forward steps, jumps back and draws ahead: who is on which task at t is whether t lies
    # in one of the (start, end) episodes the schedule reports
    s = make_schedule({"type": "stochastic"})
    n = 40
    s.reset(n, np.random.default_rng(5))
    rng = np.random.default_rng(6)
    times = list(np.arange(0.0, 200.0, 0.1)) + list(rng.uniform(0.0, 400.0, 60))
    for k, t in enumerate(times):
        if k % 97 == 0:
            s.episodes(int(rng.integers(n)), 0, 500.0)       # draws ahead of t
        got = s.active_tasks(t)
        for i in range(0, n, 7):
            for j in range(len(s.tasks)):
                want = any(a <= t < b for a, b in s.episodes(i, j, t + 1e-9))
                assert got[i, j] == want, (t, i, j)


def test_stochastic_deterministic_for_seed_and_query_pattern_independent():
    a = make_schedule({"type": "stochastic"})
    b = make_schedule({"type": "stochastic"})
    a.reset(5, np.random.default_rng(3))
    b.reset(5, np.random.default_rng(3))
    da = [a.demand(t) for t in np.arange(0, 300, 0.1)]
    db = [b.demand(t) for t in np.arange(0, 300, 7.0)]  # coarser queries, same episodes
    assert np.allclose(da[::70], db)
    assert len(NATURALISTIC_TASKS) == 4


def test_agent_controlled():
    s = AgentControlled()
    s.reset(3, np.random.default_rng(0))
    s.set(1, 0.4)
    assert s.demand(0).tolist() == [0.0, 0.4, 0.0]
    with pytest.raises(ValueError):
        s.set(1, -1.0)


def test_switch_mode_has_no_additive_demand():
    s = make_schedule({"type": "fixed", "intervals": [[0, 5]], "mode": "switch",
                       "distracted": "simulator_distracted_idmts"})
    s.reset(2, np.random.default_rng(0))
    assert np.all(s.demand(1.0) == 0) and s.active(1.0).all()
    assert np.allclose(s.task_demand(1.0), 0.3)


@pytest.mark.parametrize("cfg,word", [
    ({"type": "phone"}, "type"),
    ({"type": "fixed", "when": 1}, "when"),
    ({"type": "fixed", "intervals": [[5, 2]]}, "intervals"),
    ({"type": "fixed", "demand": -1}, "demand"),
    ({"type": "fixed", "mode": "switch"}, "distracted"),
    ({"type": "fixed", "mode": "blend"}, "mode"),
    ({"type": "stochastic", "tasks": [{"name": "x", "exposure": 1.5, "rate": 2,
                                                "mean_duration": 2}]},
     "exposure"),
    ({"type": "fixed", "drivers": "some"}, "drivers"),
])
def test_bad_configs_name_the_key(cfg, word):
    with pytest.raises(ValueError, match=word):
        make_schedule(cfg)


def test_task_queue_rules():
    from idmts_env.distraction import DEFAULT_TASKS, TaskQueue, parse_tasks

    tasks, shares = parse_tasks(DEFAULT_TASKS)
    q = TaskQueue(tasks, shares, max_pending=2, max_wait=10.0)
    rng = np.random.default_rng(0)
    assert q.arrive(0.0, 0.0, rng) == (0, 0)               # rate 0 draws nothing
    assert q.arrive(0.0, 1.0, rng) == (1, 0) and q.arrive(1.0, 1.0, rng) == (1, 0)
    assert q.arrive(2.0, 1.0, rng) == (1, 1)               # full: the arrival is lost
    first = q.pending[0]
    assert q.features(4.0)[:3] == [1.0, tasks[first[1]].demand, 0.4]
    assert q.deliver(5.0) and q.active == [(5.0 + first[2], first[1])]
    assert q.demand() == tasks[first[1]].demand
    assert q.demand(5.0 + first[2]) == 0.0                  # ended exactly then
    assert q.expire(10.999) == 0 and q.expire(11.0) == 1    # waited max_wait
    assert not q.deliver(12.0)
    q.finish(5.0 + first[2])
    assert q.active == [] and q.features(20.0) == [0.0, 0.0, 0.0, 0.0]
    # arrivals are Bernoulli(p) per step; kinds follow the shares; durations lognormal with
    # the kinds' mean
    q = TaskQueue(tasks, shares, max_pending=10**6, max_wait=1e9)
    hits = sum(q.arrive(float(k), 0.3, rng)[0] for k in range(20_000))
    assert hits == pytest.approx(6000, abs=4 * (20_000 * 0.21) ** 0.5)
    kinds = np.array([k for _, k, _ in q.pending])
    assert np.mean(kinds == 0) == pytest.approx(shares[0], abs=0.02)
    dur = np.array([d for _, k, d in q.pending if k == 1])
    assert dur.mean() == pytest.approx(tasks[1].mean_duration, rel=0.05)
