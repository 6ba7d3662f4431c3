"""From a config to the state arrays: the specs of v0 and v1, the setup (data, split, driver
pools, task tables) and the batch of per-environment states.

Drivers are drawn per episode from a pool of ``driver_pool`` parameter sets sampled once from
the population with ``driver_pool_seed`` (``population.sample(n, rng)``), which keeps resets
compiled; the pool is part of the environment's definition, like the pairs data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...config import (
    driver_overrides,
    resolve_population,
)
from ...distraction import Task, parse_tasks
from ...impairment import impairment_from_config
from ...models import FIELDS, DriverParams
from ...models.laws import kernel_model_id
from ...sim.perception import (
    MEM_WIDTH,
    history_length,
)
from ...stats import lognormal_params
from ..spec import HARD_BRAKING_KEY, EnvSpec, Key, task_keys
from .data import DATA_PATH, _load_data, split_pairs, split_pairs_by_time
from .kernel import (
    CF_DRAC,
    CF_DURATION,
    CF_HB,
    CF_LEN,
    CF_MAX_WAIT,
    CF_P_ARRIVE,
    CF_RATE,
    CF_TTC,
    CF_W_COLL,
    CF_W_DELIV,
    CF_W_DRAC,
    CF_W_EXP,
    CF_W_HB,
    CF_W_TET,
    CF_W_TIT,
    CI_MAXACT,
    CI_MAXSTEPS,
    CI_MODEL,
    CI_NPOOL,
    CI_OBS,
    CI_Q,
    CI_SUB,
    CI_TERM,
    CI_V,
    CI_VERSION,
    CI_WARMUP,
    DT,
    EPISODE_NAMES,
    ICR,
    IK,
    INA,
    INP,
    IPAIR,
    ISTART,
    MAX_ACTIVE,
    MAX_FOLLOWERS,
    MAX_PENDING,
    N_CF,
    N_CI,
    N_EP,
    N_STEP,
    N_TERMS,
    N_TK,
    NF,
    NI,
    OBS_EXTENDED,
    OBS_NAMES,
    OBS_NAMES_V1,
    OEP,
    OV,
    S_MIN_TTC,
    S_MIN_TTC_M,
    STEP_NAMES,
    STREAMS,
    TERM_NAMES,
    TK_CUM,
    TK_DELAY,
    TK_DEMAND,
    TK_GAPCV,
    TK_GLANCE,
    TK_MEAN,
    TK_MU,
    TK_NOISE,
    TK_OFF_MU,
    TK_OFF_SIG,
    TK_ON_MU,
    TK_ON_SIG,
    TK_RATESD,
    TK_SIG,
    TK_TAU,
    _reset_batch,
    _step_batch,
)

SPEC = EnvSpec("idmts/workload-v0", "deliver (1) or hold (0) the oldest pending secondary task "
               "of an IDMTS driver behind a recorded NGSIM I-80 leader, with IDMTS followers "
               "behind it.", (
    Key("data", None, "pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the bundled sample)",
        kind="any", values="null or path"),
    Key("paper_filter", True, "keep the pairs of the paper's filter (passenger-car leader, >= "
        "60 s)", kind="bool"),
    Key("split", "train", "pairs split by follower vehicle", kind="choice",
        choices=("train", "test", "all")),
    Key("split_seed", 0, "seed of the split", kind="int", low=0),
    Key("test_fraction", 0.3, "share of the follower vehicles in the test set", low=0.0,
        high=1.0, strict=True),
    Key("duration", 60.0, "episode length (less where the pair's record is shorter)", "s",
        low=0.0, strict=True),
    Key("action_repeat", 5, "integration steps of 0.1 s per agent step", kind="int", low=1),
    Key("n_followers", 3, "IDMTS drivers behind the managed driver", kind="int", low=0,
        high=MAX_FOLLOWERS),
    Key("vehicle_length", 5.0, "length of the simulated vehicles (the leader's is recorded)",
        "m", low=0.0, strict=True),
    Key("population", "ngsim_i80", "the drivers (managed and followers)", kind="any",
        values="name, path or mapping"),
    Key("driver", None, "DriverParams fields set on every driver, e.g. {delta: 0.8}",
        kind="any", values="null or mapping"),
    Key("driver_pool", 4096, "parameter sets drawn once from the population ...", kind="int",
        low=1),
    Key("driver_pool_seed", 0, "... with this seed; each episode draws its drivers from them",
        kind="int", low=0),
    *task_keys(0.2, MAX_PENDING),
    Key("impairment", "default", "how each task kind impairs perception "
        "(impairment_from_config): \"default\" the per-kind defaults, null none", kind="any",
        values="null, \"default\" or mapping"),
    Key("delivery_reward", 1.0, "reward per delivered task", low=0.0),
    Key("ttc_threshold", 4.0, "TTC* of TET and TIT", "s", low=0.0, strict=True),
    Key("tet_penalty", 1.0, "reward weight of the time exposed to TTC <= TTC* (vehicle-s)",
        low=0.0),
    Key("tit_penalty", 1.0, "reward weight of the time-integrated TTC deficit (s2)", low=0.0),
    Key("drac_threshold", 3.35, "DRAC above which braking counts as a conflict", "m/s2",
        low=0.0, strict=True),
    Key("drac_penalty", 1.0, "reward weight of the DRAC conflict time (vehicle-s)", low=0.0),
    HARD_BRAKING_KEY,
    Key("hard_braking_penalty", 1.0, "reward weight per hard-braking event", low=0.0),
    Key("collision_penalty", 50.0, "reward weight per collision", low=0.0),
    Key("expiry_penalty", 0.0, "reward weight per expired task", low=0.0),
    Key("terminate_on_collision", True, "end the episode at a collision", kind="bool"),
    Key("ts_threshold", 0.8, "task saturation of the threshold rules", low=0.0, strict=True),
    Key("calm_decel", 0.5, "deceleration of the leader below which traffic counts as calm "
        "(calm-traffic rule)", "m/s2", low=0.0),
    Key("calm_ttc", 8.0, "TTC above which traffic counts as calm (calm-traffic rule)", "s",
        low=0.0),
    Key("oracle_horizon", 0, "look-ahead of the clairvoyant oracle in agent steps (0: to the "
        "end of the longest task)", kind="int", low=0),
    Key("warmup", 5.0, "driving before the agent acts, without tasks", "s", low=0.0),
), yaml_name="workload_ngsim.yaml")
"""The config keys of ``idmts/workload-v0``."""

SPEC_V1 = EnvSpec("idmts/workload-v1", SPEC.summary + " Fixed arrivals per seed, a delivery "
                  "credited when its task ends, one task at a time.", (
    *SPEC.keys,
    Key("max_active", 1, "tasks active at once (a delivery beyond is a no-op; concurrent "
        "tasks' impairments combine as Impairment.combine)", kind="int", low=1,
        high=MAX_ACTIVE),
    Key("split_by", "time", "time: the test set is the last test_fraction of each recording "
        "period and no vehicle (leader or follower) is on both sides; follower: v0's split "
        "by follower vehicle", kind="choice", choices=("time", "follower")),
    Key("observation", "default", "default: the 16 components of OBS_NAMES_V1; extended: "
        "also the leader's last 5 s, every follower's gap and speed and the time into the "
        "glance under way (OBS_EXTENDED, 43 in all)", kind="choice",
        choices=("default", "extended")),
), yaml_name="workload_v1.yaml")
"""The config keys of ``idmts/workload-v1``."""



def default_config() -> dict[str, Any]:
    """The default configuration of ``idmts/workload-v0`` (``SPEC``).

    Returns
    -------
    dict
        A fresh dict of every key and its default.
    """
    return SPEC.defaults()


class _Setup:
    """The validated configuration, compiled-kernel tables and data of an environment."""

    def __init__(self, config: Mapping[str, Any] | None, kwargs: Mapping[str, Any],
                 owner: str, spec: EnvSpec = SPEC, version: int = 0) -> None:
        cfg = spec.merge(owner, config, kwargs)
        self.config = cfg
        self.version = version
        v = spec.check(cfg)
        path = cfg["data"]
        if path is None and version >= 1 and not DATA_PATH.exists():
            raise ValueError(f"{spec.env_id} needs the NGSIM I-80 pairs {str(DATA_PATH)!r} "
                             "(in a checkout of the repository), or config['data'] = a pairs "
                             "CSV written by `idmts data`; the bundled 24-pair sample is not "
                             "a benchmark")
        if path is None:
            from ...calibration.data import SAMPLE_PATH

            path = DATA_PATH if DATA_PATH.exists() else SAMPLE_PATH
        if not Path(path).exists():
            raise ValueError(f"config['data']: no such file {str(path)!r}")
        self.data = _load_data(str(path), cfg["paper_filter"])
        frac = v["test_fraction"]
        if frac >= 1.0:
            raise ValueError(f"config['test_fraction'] must be < 1, got {frac!r}")
        if cfg.get("split_by", "follower") == "time":
            d = self.data
            if "start" not in d:
                raise ValueError(f"config['split_by']='time' needs the columns period, "
                                 f"leader_id, follower_id and t_src in {str(path)!r}; use "
                                 "split_by 'follower'")
            self.split = split_pairs_by_time(d["period"], d["leaders"], d["followers"],
                                             d["start"], cfg["split"], frac)
        else:
            self.split = split_pairs(self.data["keys"], cfg["split"], cfg["split_seed"], frac)
        if not len(self.split):
            raise ValueError("the split has no pairs")
        duration, sub, nf = v["duration"], v["action_repeat"], v["n_followers"]
        length = v["vehicle_length"]
        pop = resolve_population(cfg["population"], "config['population']", model="idmts")
        npool = v["driver_pool"]
        # v1: the train and test splits draw their drivers from pools of their own
        pool_seed = (cfg["driver_pool_seed"] if version == 0 else
                     [cfg["driver_pool_seed"], ("train", "test", "all").index(cfg["split"])])
        params = pop.sample(npool, np.random.default_rng(pool_seed))
        drv = driver_overrides(cfg["driver"], "config['driver']")
        if drv:
            try:
                params = params.replace(**drv)
            except ValueError as exc:
                raise ValueError(f"config['driver']: {exc}") from None
        self.params: DriverParams = params
        self.pool = np.ascontiguousarray(
            np.stack([np.broadcast_to(np.asarray(getattr(params, f), float), (npool,))
                      for f in FIELDS]))
        model = kernel_model_id("idmts", self.pool[FIELDS.index("gamma")])
        self.tasks, self.tk = self._tasks(cfg)
        rate, mp, max_wait = v["task_rate"], v["max_pending"], v["max_wait"]
        ttc, drac, hb = v["ttc_threshold"], v["drac_threshold"], v["hard_braking"]
        self.pf = np.array([v["ts_threshold"], v["calm_decel"], v["calm_ttc"]])
        warmup = int(round(v["warmup"] / DT))
        self.max_steps = max(1, int(round(duration / (DT * sub))))
        self.cf = np.zeros(N_CF)
        self.cf[[CF_RATE, CF_MAX_WAIT, CF_TTC, CF_DRAC, CF_HB, CF_LEN, CF_DURATION,
                 CF_P_ARRIVE]] = (rate, max_wait, ttc, drac, hb, length, duration,
                                  -math.expm1(-rate * DT))
        self.cf[[CF_W_DELIV, CF_W_TET, CF_W_TIT, CF_W_DRAC, CF_W_HB, CF_W_COLL, CF_W_EXP]] = [
            float(cfg[k]) for k in ("delivery_reward", "tet_penalty", "tit_penalty",
                                    "drac_penalty", "hard_braking_penalty",
                                    "collision_penalty", "expiry_penalty")]
        self.ci = np.zeros(N_CI, np.int64)
        extended = cfg.get("observation", "default") == "extended"
        self.ci[[CI_V, CI_Q, CI_SUB, CI_MAXSTEPS, CI_MODEL, CI_TERM, CI_NPOOL, CI_WARMUP,
                 CI_VERSION, CI_MAXACT, CI_OBS]] = (
            nf + 2, mp, sub, self.max_steps, model, int(cfg["terminate_on_collision"]), npool,
            warmup, version, v.get("max_active", MAX_ACTIVE), int(extended))
        base = OBS_NAMES_V1 if version >= 1 else OBS_NAMES
        self.obs_names: tuple[str, ...] = (*base, *OBS_EXTENDED) if extended else base
        """The observation's components, in order."""
        d = self.data
        self.tables = (d["LX"], d["LV"], d["LA"], d["FX"], d["FV"], d["LLEN"], d["NP"],
                       self.split, self.pool, self.tk, self.cf, self.ci)

    @staticmethod
    def _tasks(cfg: Mapping[str, Any]) -> tuple[list[Task], np.ndarray]:
        out, shares = parse_tasks(cfg["tasks"], "config['tasks']")
        imps = impairment_from_config(cfg["impairment"], "config['impairment']")
        tk = np.zeros((len(out), N_TK))
        tk[:, TK_TAU] = math.inf
        cum = np.cumsum(shares)
        for k, task in enumerate(out):
            tk[k, TK_DEMAND] = task.demand
            tk[k, TK_MU], tk[k, TK_SIG] = task.lognormal
            tk[k, TK_MEAN] = task.mean_duration
            tk[k, TK_CUM] = cum[k]
            imp = imps.of(task.name) if imps is not None else None
            if imp is None:
                continue
            tk[k, TK_DELAY] = imp.reaction_delay
            if imp.glances is not None:
                g = imp.glances
                tk[k, TK_GLANCE] = 1.0
                for (mean, sd), cols in (((g.off_mean, g.off_sd), (TK_OFF_MU, TK_OFF_SIG)),
                                         ((g.on_mean, g.on_sd), (TK_ON_MU, TK_ON_SIG))):
                    tk[k, cols[0]], tk[k, cols[1]] = lognormal_params(mean, sd)
            if imp.noise is not None:
                tk[k, TK_NOISE] = 1.0
                tk[k, TK_GAPCV] = imp.noise.gap_cv
                tk[k, TK_RATESD] = imp.noise.rate_sd
                tk[k, TK_TAU] = imp.noise.correlation_time
        tk[-1, TK_CUM] = 1.0
        return out, tk


class _Batch:
    """State arrays of ``n`` environments and the compiled calls on them."""

    def __init__(self, setup: _Setup, n: int) -> None:
        self.setup = setup
        self.n = n
        self.F = np.zeros((n, NF))
        self.I = np.zeros((n, NI), np.int64)
        self.R = np.zeros(n * STREAMS, np.uint64)
        self.H = np.zeros((n, history_length(DT), 3))
        self.MEM = np.zeros((n, MEM_WIDTH))
        self.PIN = np.zeros((n, 4))
        self.GLA = np.zeros(n, np.bool_)
        self.XI = np.zeros((n, 2))
        self.obs = np.zeros((n, len(setup.obs_names)), np.float32)
        self.stats = np.zeros((n, N_STEP))
        self.terms = np.zeros((n, N_TERMS))
        self.rew = np.zeros(n)
        self.term = np.zeros(n, np.bool_)
        self.trunc = np.zeros(n, np.bool_)
        self.reset_mask = np.zeros(n, np.bool_)
        self.stats[:, S_MIN_TTC:S_MIN_TTC_M + 1] = math.inf

    def reset(self, mask: np.ndarray, at: np.ndarray | None = None) -> None:
        s = self.setup.tables
        if at is None:
            at = np.full(self.n, -1, np.int64)
        _reset_batch(mask, at, self.F, self.I, self.R, self.MEM, self.obs, *s)
        self.stats[mask] = 0.0
        self.stats[mask, S_MIN_TTC:S_MIN_TTC_M + 1] = math.inf
        self.terms[mask] = 0.0

    def step(self, actions: np.ndarray, autoreset: bool) -> None:
        (lx, lv, la, fx, fv, llen, npair, split, pool, tk, cf, ci) = self.setup.tables
        _step_batch(actions, autoreset, self.F, self.I, self.R, self.H,
                    self.MEM, self.PIN, self.GLA, self.XI, self.obs, self.stats, self.terms,
                    self.rew, self.term, self.trunc, self.reset_mask, lx, lv, la, fx, fv, llen,
                    npair, split, pool, tk, cf, ci)

    def info(self, e: int) -> dict[str, Any]:
        """The ``info`` dict of environment e (module docstring)."""
        st = self.stats[e]
        out: dict[str, Any] = {k: float(st[c]) for c, k in enumerate(STEP_NAMES)}
        for key in ("delivered", "expired", "arrived", "hard_braking", "collisions"):
            out[key] = int(out[key])
        ep = self.F[e, OEP:OEP + N_EP]
        out.update({k: float(ep[c]) for c, k in enumerate(EPISODE_NAMES)})
        for key in ("episode_delivered", "episode_expired", "episode_arrived",
                    "episode_hard_braking", "episode_collisions"):
            out[key] = int(out[key])
        out["reward_terms"] = {k: float(self.terms[e, c]) for c, k in enumerate(TERM_NAMES)}
        i = self.I[e]
        out.update({"crashed": bool(i[ICR + 1]), "pending": int(i[INP]),
                    "active_tasks": int(i[INA]), "speed": float(self.F[e, OV + 1]),
                    "pair_id": int(self.setup.data["pair_id"][i[IPAIR]]),
                    "start_time": float(i[ISTART] * DT), "time": float(i[IK] * DT)})
        return out


def _check_action(action: Any) -> int:
    a = np.asarray(action)
    if a.size != 1:
        raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
    val = a.reshape(-1)[0]
    if val not in (0, 1):
        raise ValueError(f"action must be 0 (hold) or 1 (deliver), got {action!r}")
    return int(val)
