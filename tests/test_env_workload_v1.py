"""Tests of ``idmts/workload-v1``: common random numbers, one objective, one task at a time.

Each property is checked on v1 and, where v0 lacked it, shown to fail on v0, so that the
tests can tell the versions apart.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import idmts_env  # noqa: F401  (registers the ids)
from idmts_env.envs.ngsim_workload import HeuristicPolicy
from idmts_env.envs.ngsim_workload import kernel as nw

V0, V1 = "idmts/workload-v0", "idmts/workload-v1"


def _arrivals(env_id: str, policy: str, seed: int) -> tuple[list[int], dict[float, tuple]]:
    """Per-step arrival counts, and (kind, duration) of every arrival that entered the queue,
    by arrival time (s), under a policy "never", "always" or "ts" (deliver while TS <= 0.8)."""
    env = gym.make(env_id).unwrapped
    obs, _ = env.reset(seed=seed)
    counts, seen = [], {}
    done = False
    while not done:
        act = {"never": 0, "always": 1}.get(policy, int(obs[3] <= 0.8))
        obs, _, term, trunc, info = env.step(act)
        counts.append(info["arrived"])
        F, i = env.batch.F[0], env.batch.I[0]
        for p in range(i[nw.INP]):
            t = round(float(F[nw.OPT + p]), 1)
            seen[t] = (int(i[nw.IPK + p]), float(F[nw.OPD + p]))
        done = term or trunc
    env.close()
    return counts, seen


def _same_arrivals(env_id: str, seed: int) -> bool:
    runs = [_arrivals(env_id, pol, seed) for pol in ("never", "always", "ts")]
    counts = [c for c, _ in runs]
    n = min(len(c) for c in counts)  # an episode ends early only at a collision
    if any(c[:n] != counts[0][:n] for c in counts):
        return False
    for _, seen in runs[1:]:
        common = set(seen) & set(runs[0][1])
        if not common or any(seen[t] != runs[0][1][t] for t in common):
            return False
    return True


def test_every_policy_meets_the_same_arrivals_on_the_same_seed():
    # times (per step), kinds and durations of the arrivals do not depend on the policy
    assert all(_same_arrivals(V1, seed) for seed in range(4))
    # v0 drew noise and glances from the arrivals' stream: the policy moved the arrivals
    assert not all(_same_arrivals(V0, seed) for seed in range(4))


def _returns(env_id: str, last_s: float, seeds: range) -> np.ndarray:
    """Episode returns of "never deliver, but deliver whatever is queued in the last
    ``last_s`` seconds" (``last_s`` 0: never deliver)."""
    env = gym.make(env_id).unwrapped
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        ret, done = 0.0, False
        while not done:
            left = (env.batch.I[0, nw.IEND] - env.batch.I[0, nw.ISTEP]) * 0.5  # s
            _, r, term, trunc, _ = env.step(int(left <= last_s))
            ret += r
            done = term or trunc
        out.append(ret)
    env.close()
    return np.array(out)


def test_delivering_just_before_the_end_gains_nothing():
    # v0 paid a delivery at once and its costs later: the exploit gained about 2 per episode
    seeds = range(30)
    gain_v0 = _returns(V0, 2.0, seeds) - _returns(V0, 0.0, seeds)
    assert gain_v0.mean() > 1.0
    # v1 credits a delivery when its task ends: a task cut off by the horizon earns nothing
    gain_v1 = _returns(V1, 2.0, seeds) - _returns(V1, 0.0, seeds)
    assert gain_v1.mean() <= 0.02


def test_the_horizon_is_a_terminal_state():
    env = gym.make(V1, config={"duration": 3.0})
    env.reset(seed=0)
    flags = []
    done = False
    while not done:
        _, _, term, trunc, info = env.step(0)
        flags.append((term, trunc))
        done = term or trunc
    assert flags[-1] == (True, False) and all(f == (False, False) for f in flags[:-1])
    assert len(flags) == 6
    env.close()


@pytest.mark.parametrize("max_active, most", [(None, 1), (3, 3)])
def test_one_task_at_a_time_unless_configured(max_active, most):
    cfg = {"task_rate": 0.5} if max_active is None else {"task_rate": 0.5,
                                                         "max_active": max_active}
    env = gym.make(V1, config=cfg)
    seen = 0
    for seed in range(3):
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(1)
            seen = max(seen, info["active_tasks"])
            done = term or trunc
    assert seen == most
    env.close()


def test_the_manager_observes_the_kinds_mean_not_the_drawn_duration():
    env = gym.make(V1).unwrapped
    means = {k: t.mean_duration for k, t in enumerate(env.setup.tasks)}
    k_obs = nw.OBS_NAMES_V1.index("task_expected_left")
    checked = 0
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done and checked < 8:
            had = env.batch.I[0, nw.INA]
            obs, _, term, trunc, info = env.step(1)
            done = term or trunc
            if had == 0 and info["delivered"] == 1 and info["active_tasks"] == 1:
                kind = int(env.batch.I[0, nw.IAK])
                drawn = env.batch.F[0, nw.OAE] - env.batch.F[0, nw.OAS]
                want = max(means[kind] - 0.5, 0.0) / 60.0   # delivered 0.5 s ago
                assert obs[k_obs] == pytest.approx(want, abs=1e-6)
                assert abs(drawn - means[kind]) > 1e-3     # the draw is not what it sees
                checked += 1
    assert checked >= 4
    env.close()


def test_delivery_reward_is_paid_per_completed_task():
    env = gym.make(V1).unwrapped
    env.reset(seed=2)
    paid = completed = 0.0
    done = False
    while not done:
        _, _, term, trunc, info = env.step(1)
        paid += info["reward_terms"]["delivery"]
        completed += info["completed"]
        done = term or trunc
    w = env.config["delivery_reward"]
    assert completed == info["episode_completed"] > 0
    assert paid == pytest.approx(w * completed)
    assert info["episode_delivered"] >= completed
    env.close()


def test_train_and_test_draw_drivers_from_pools_of_their_own():
    train = gym.make(V1, config={"split": "train"}).unwrapped
    test = gym.make(V1, config={"split": "test"}).unwrapped
    assert not np.array_equal(train.setup.pool, test.setup.pool)
    v0 = [gym.make(V0, config={"split": s}).unwrapped for s in ("train", "test")]
    np.testing.assert_array_equal(v0[0].setup.pool, v0[1].setup.pool)


class _Script:
    """A generator double that replays one step's arrival (TaskQueue.arrive's three draws)."""

    def __init__(self, arrival: tuple[int, float] | None, arrived: bool) -> None:
        self.arrival, self.arrived = arrival, arrived

    def random(self) -> float:
        return 0.0 if self.arrived else 1.0

    def choice(self, n: int, p=None) -> int:
        return self.arrival[0]

    def lognormal(self, mu: float, sigma: float) -> float:
        return self.arrival[1]


@pytest.mark.parametrize("env_id", [V0, V1])
def test_the_compiled_queue_is_the_twin_of_task_queue(env_id):
    # the kernel's queue and idmts_env.distraction.TaskQueue, fed the same arrivals and
    # actions, deliver, expire, lose and finish the same tasks at every step
    from idmts_env.distraction import TaskQueue

    cfg = {"action_repeat": 1, "task_rate": 0.6, "max_pending": 2, "max_wait": 3.0,
           "duration": 30.0}
    if env_id == V1:
        cfg["max_active"] = nw.MAX_ACTIVE
    env = gym.make(env_id, config=cfg).unwrapped
    rng = np.random.default_rng(0)
    steps = 0
    for seed in range(3):
        env.reset(seed=seed)
        q = TaskQueue(env.setup.tasks, np.ones(len(env.setup.tasks)), cfg["max_pending"],
                      cfg["max_wait"])
        p_arrive = 1.0 - np.exp(-cfg["task_rate"] * nw.DT)
        done = False
        while not done:
            k = env.batch.I[0, nw.IK]
            t0, t1 = k * nw.DT, (k + 1) * nw.DT
            act = int(rng.random() < 0.4)
            _, _, term, trunc, info = env.step(act)
            done = term or trunc
            F, i = env.batch.F[0], env.batch.I[0]
            new = [(int(i[nw.IPK + p]), float(F[nw.OPD + p])) for p in range(i[nw.INP])
                   if abs(F[nw.OPT + p] - t1) < 1e-9]
            q.finish(t0)
            delivered = int(act == 1 and len(q.active) < nw.MAX_ACTIVE and q.deliver(t0))
            expired = q.expire(t1)
            arrived, lost = q.arrive(t1, p_arrive, _Script(new[0] if new else None,
                                                           info["arrived"] == 1))
            q.finish(t1)
            assert (delivered, expired + lost, arrived) == (
                info["delivered"], info["expired"], info["arrived"])
            assert (len(q.pending), len(q.active)) == (info["pending"], info["active_tasks"])
            assert q.demand() == pytest.approx(env.demand)
            steps += 1
    assert steps > 100
    env.close()


def test_the_compiled_combination_of_impairments_is_impairment_combine():
    # four task kinds with different delays, glances and noise; every set of them active at
    # once: the kernel's combination equals Impairment.combine over the kinds in tasks order
    import functools
    import itertools

    from idmts_env.impairment import impairment_from_config
    from idmts_env.stats import lognormal_params

    tasks = [{"name": n, "demand": d, "mean_duration": 5.0, "sd_duration": 1.0, "share": 0.25}
             for n, d in (("a", 0.1), ("b", 0.2), ("c", 0.3), ("d", 0.4))]
    imp = {"a": {"reaction_delay": 0.3},
           "b": {"reaction_delay": 0.1, "glances": {"off_mean": 0.9, "off_sd": 0.3,
                                                     "on_mean": 2.0, "on_sd": 0.5}},
           "c": {"reaction_delay": 0.2, "noise": {"gap_cv": 0.2, "rate_sd": 0.005,
                                                   "correlation_time": 30.0}},
           "d": {"reaction_delay": 0.0, "glances": "default",
                 "noise": {"gap_cv": 0.05, "rate_sd": 0.02, "correlation_time": 10.0}}}
    env = gym.make(V1, config={"tasks": tasks, "impairment": imp}).unwrapped
    TK, names = env.setup.tk, [t["name"] for t in tasks]
    imps = impairment_from_config(imp)
    checked = 0
    for r in range(1, 5):
        for kinds in itertools.permutations(range(4), r):
            want = functools.reduce(lambda x, y: x.combine(y),
                                    [imps.of(names[k]) for k in sorted(kinds)])
            dem, delay, gl, noisy, gcv, rsd, tau = nw.combined_impairment(
                np.array(kinds, np.int64), TK)
            assert dem == pytest.approx(sum(tasks[k]["demand"] for k in kinds))
            assert delay == pytest.approx(want.reaction_delay)
            assert (gl >= 0) == (want.glances is not None)
            if gl >= 0:
                g = want.glances
                assert (TK[gl, nw.TK_OFF_MU], TK[gl, nw.TK_OFF_SIG]) == pytest.approx(
                    lognormal_params(g.off_mean, g.off_sd))
                assert (TK[gl, nw.TK_ON_MU], TK[gl, nw.TK_ON_SIG]) == pytest.approx(
                    lognormal_params(g.on_mean, g.on_sd))
            assert noisy == (want.noise is not None)
            if noisy:
                assert (gcv, rsd, tau) == pytest.approx(
                    (want.noise.gap_cv, want.noise.rate_sd, want.noise.correlation_time))
            checked += 1
    assert checked == 64
    env.close()


def test_v1_splits_by_recording_time_with_no_vehicle_on_both_sides():
    # the test pairs are the last part of each recording period, and no leader or follower of
    # a test pair is seen in training (v0's split by follower let test leaders be train
    # followers)
    envs = {s: gym.make(V1, config={"split": s}).unwrapped for s in ("train", "test")}
    d = envs["train"].setup.data
    idx = {s: e.setup.split for s, e in envs.items()}
    assert len(idx["train"]) > 40 and len(idx["test"]) > 20
    veh = {s: set(d["leaders"][i]) | set(d["followers"][i]) for s, i in idx.items()}
    assert not veh["train"] & veh["test"]
    for per in np.unique(d["period"]):
        tr = d["start"][idx["train"]][d["period"][idx["train"]] == per]
        te = d["start"][idx["test"]][d["period"][idx["test"]] == per]
        assert len(te) and tr.max() < te.min()
    # v0's split by follower does put some test leaders among the train followers
    v0 = {s: gym.make(V0, config={"split": s}).unwrapped.setup.split for s in ("train", "test")}
    assert set(d["leaders"][v0["test"]]) & set(d["followers"][v0["train"]])


def test_an_episode_can_run_on_a_chosen_pair_from_its_record_start():
    env = gym.make(V1, config={"split": "test"}).unwrapped
    n = len(env.setup.split)
    for k in (0, n - 1):
        _, info = env.reset(seed=5, options={"pair": k})
        pid = int(env.setup.data["pair_id"][env.setup.split[k]])
        warm = env.batch.I[0, nw.ISTART] * nw.DT     # the warm-up is all that precedes it
        assert info["pair_id"] == pid and warm == pytest.approx(env.config["warmup"])
    for bad in (n, -1, "0", True):
        with pytest.raises(ValueError, match="pair"):
            env.reset(seed=0, options={"pair": bad})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"pairs": 0})
    env.close()


def _copy_batch(src, dst) -> None:
    for name in ("F", "I", "R", "H", "MEM", "PIN", "GLA", "XI", "obs", "stats", "terms", "rew"):
        np.copyto(getattr(dst, name), getattr(src, name))


def test_the_present_state_planner_uses_no_future_information():
    """Two envs in the same present state with other futures: another leader record ahead,
    other generator streams, other drawn durations of the queued and active tasks. The
    present-state planner acts the same in both; the clairvoyant rollout does not (which shows
    that the futures differ enough to matter)."""
    from idmts_env.envs.ngsim_workload.policies import ForesightOracle, PresentStatePlanner

    a = gym.make("idmts/workload-v1", config={"split": "test", "duration": 30.0}).unwrapped
    b = gym.make("idmts/workload-v1", config={"split": "test", "duration": 30.0}).unwrapped
    lx, lv, la, *rest = a.setup.tables
    lx2, lv2, la2 = lx.copy(), lv.copy(), la.copy()
    b.setup.tables = (lx2, lv2, la2, *rest)
    rng = np.random.default_rng(7)
    plan_a, plan_b = PresentStatePlanner(a, samples=2), PresentStatePlanner(b, samples=2)
    orc_a, orc_b = ForesightOracle(a), ForesightOracle(b)
    decided = oracle_differs = 0
    for seed in range(3):
        obs, _ = a.reset(seed=seed)
        b.reset(seed=seed)
        done = False
        while not done:
            i, f = a.batch.I[0], a.batch.F[0]
            if i[nw.INP]:
                _copy_batch(a.batch, b.batch)
                pair, r = i[nw.IPAIR], i[nw.ISTART] + i[nw.IK]
                dv = np.cumsum(rng.normal(0.0, 0.3, lv.shape[1] - r - 1))
                lv2[pair] = lv[pair]
                lv2[pair, r + 1:] = np.maximum(lv[pair, r + 1:] + dv, 0.0)
                lx2[pair] = lx[pair]
                lx2[pair, r + 1:] = lx[pair, r] + np.cumsum(lv2[pair, r + 1:]) * nw.DT
                la2[pair, r + 1:] = np.gradient(lv2[pair, r + 1:], nw.DT)
                fb, ib = b.batch.F[0], b.batch.I[0]
                b.batch.R[1:nw.STREAMS] = rng.integers(1, 2**63, nw.STREAMS - 1, dtype=np.uint64)
                fb[nw.OPD:nw.OPD + ib[nw.INP]] *= rng.uniform(0.3, 3.0, ib[nw.INP])
                fb[nw.OAE:nw.OAE + ib[nw.INA]] += rng.uniform(0.0, 20.0, ib[nw.INA])
                assert plan_a.action() == plan_b.action()
                decided += 1
                oracle_differs += orc_a.action() != orc_b.action()
            obs, _, term, trunc, _ = a.step(int(i[nw.INP] > 0 and f[nw.OV + 1] > 5.0))
            done = term or trunc
    assert decided >= 10 and oracle_differs >= 1


def test_the_two_step_clairvoyant_rollout_is_a_brute_force_over_two_decisions():
    """Depth 2 picks the first action of the best of: each first action, each second action,
    then each rule to the end; here enumerated with the env's own step on saved states, at
    the decisions where depth 1 and depth 2 disagree (seeds found to have some) and a few
    others."""
    from idmts_env.envs.ngsim_workload.policies import ForesightOracle

    env = gym.make("idmts/workload-v1", config={"split": "test"}).unwrapped
    scratch = gym.make("idmts/workload-v1", config={"split": "test"}).unwrapped
    scratch.reset(seed=0)
    rules = [HeuristicPolicy(p, env) for p in (nw.P_NEVER, nw.P_ALWAYS, nw.P_TS, nw.P_CALM)]
    one, two = ForesightOracle(env), ForesightOracle(env, depth=2)

    def branch(a1, a2, rule) -> float:
        _copy_batch(env.batch, scratch.batch)
        ret, act = 0.0, a1
        for k in range(10_000):
            obs, r, term, trunc, _ = scratch.step(act)
            ret += r
            if term or trunc:
                return ret
            act = a2 if k == 0 else int(rule.predict(obs)[0])
        raise AssertionError("the episode did not end")

    disagreed = ordinary = 0
    for seed in (4, 7):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            if env.batch.I[0, nw.INP]:
                a1, a2 = one.action(), two.action()
                if a1 != a2 or ordinary < 3:
                    best = {a: max(branch(a, b, rule) for b in (0, 1) for rule in rules)
                            for a in (0, 1)}
                    assert a2 == (1 if best[1] > best[0] else 0)
                    disagreed += a1 != a2
                    ordinary += a1 == a2
            obs, _, term, trunc, _ = env.step(int(rules[2].predict(obs)[0]))
            done = term or trunc
    assert disagreed >= 2 and ordinary >= 3


def test_the_extended_observation_adds_the_past_and_changes_nothing_else():
    """``observation: extended``: the first 16 components, the rewards and the dynamics are
    the default env's; the leader's speed k s ago is what the default observation showed
    k s earlier; follower 1's gap is the default's ``follower_gap``; the vector env agrees."""
    cfg = {"split": "test", "duration": 30.0, "task_rate": 0.2}
    base = gym.make("idmts/workload-v1", config=cfg).unwrapped
    ext = gym.make("idmts/workload-v1", config={**cfg, "observation": "extended"}).unwrapped
    names = ext.obs_names
    assert ext.observation_space.shape == (len(nw.OBS_NAMES_V1) + len(nw.OBS_EXTENDED),)
    per_s = round(1.0 / (ext.config["action_repeat"] * nw.DT))
    i_speed, i_fgap = nw.OBS_NAMES_V1.index("leader_speed"), nw.OBS_NAMES_V1.index("follower_gap")
    rng = np.random.default_rng(0)
    checked = 0
    for seed in range(3):
        ob, _ = base.reset(seed=seed)
        oe, _ = ext.reset(seed=seed)
        past = [ob]
        done = False
        while not done:
            assert np.array_equal(oe[:16], ob) and ext.observation_space.contains(oe)
            assert oe[names.index("follower_1_gap")] == ob[i_fgap]
            for k in range(1, nw.HISTORY_S + 1):
                if len(past) > k * per_s:
                    got = oe[names.index(f"leader_speed_{k}s_ago")]
                    assert got == pytest.approx(past[-1 - k * per_s][i_speed], abs=1e-6)
                    checked += 1
            a = int(rng.integers(0, 2))
            ob, rb, tb, _, _ = base.step(a)
            oe, re, te, _, _ = ext.step(a)
            assert rb == re and tb == te
            past.append(ob)
            done = tb
    assert checked > 50
    venv = gym.make_vec("idmts/workload-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        config={**cfg, "observation": "extended"})
    vo, _ = venv.reset(seed=5)
    so, _ = ext.reset(seed=5)
    assert vo.shape == (2, len(names)) and np.array_equal(vo[0], so)


def test_the_vector_env_rejects_fractional_actions_and_marks_same_step_resets():
    venv = gym.make_vec("idmts/workload-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        config={"duration": 2.0}, autoreset_mode="same_step")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="0 \\(hold\\) or 1"):
        venv.step(np.array([0.7, 0.0]))
    for _ in range(100):
        _, _, term, trunc, info = venv.step(np.zeros(2, np.int64))
        if (term | trunc).any():
            break
    done = term | trunc
    assert done.all() and np.array_equal(info["_reset"], done)
    assert np.array_equal(info["_final_obs"], done)
