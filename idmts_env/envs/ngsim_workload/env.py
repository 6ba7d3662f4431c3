"""The single environments: ``NGSIMWorkloadEnv`` (``idmts/workload-v0``) and ``WorkloadV1Env``
(``idmts/workload-v1``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ...traffic import Baseline, ConstantPolicy
from ..spec import EnvSpec
from .kernel import (
    _O_TS,
    CI_Q,
    CI_V,
    IAK,
    INA,
    INP,
    IOFF,
    OL,
    OV,
    OX,
    P_CALM,
    P_TS,
    STREAMS,
    TK_DEMAND,
    seed_states,
)
from .policies import ForesightOracle, HeuristicPolicy, PresentStatePlanner
from .state import SPEC, SPEC_V1, _Batch, _check_action, _Setup, default_config


class NGSIMWorkloadEnv(gym.Env):
    """Deliver or hold secondary tasks of an IDMTS driver behind a real NGSIM I-80 leader.

    ## Description

    A single lane. Vehicle 0 is a recorded NGSIM I-80 leader, replayed from the pairs data
    (``data/ngsim_i80_pairs.csv.gz``, loaded by ``idmts_env.calibration.load_pairs``); vehicle 1
    is the *managed* IDMTS driver, starting where the recorded follower was; vehicles 2 ..
    ``n_followers + 1`` are IDMTS drivers behind it, starting at their equilibrium gaps at the
    managed driver's speed. Every driver's parameters come from ``population`` (NGSIM I-80, the
    paper's Table 5, by default). Each episode samples a pair of the ``split`` and a start time
    uniformly among those that leave ``warmup`` + ``duration`` seconds of record (shorter pairs
    give shorter episodes). During the ``warmup`` (5 s by default) the drivers follow the record
    undistracted, with no task arriving and nothing measured; the episode starts from the state
    they reach. Without it the placement (the managed driver at the recorded follower's gap and
    speed, with parameters of its own) is braked off in the episode's first two seconds: with
    never a task delivered it caused 0.6 hard-braking onsets per episode, 0.015 with the
    warm-up (200 train episodes). Pairs are split into train and test sets *by follower vehicle*
    (``PairBatch.driver_keys``): a shuffle by ``split_seed`` puts ``test_fraction`` of the
    vehicles in the test set, so no recorded driver's trajectories appear in both.

    Secondary tasks arrive, queue and expire as in ``idmts/distraction-v1``: arrivals are Poisson
    (``task_rate`` per s, one draw per 0.1 s integration step), a task kind is drawn by ``share``
    with a lognormal duration (``mean_duration``, ``sd_duration``), at most ``max_pending`` wait
    (an arrival at a full queue is lost and counted as expired) and a task not delivered within
    ``max_wait`` s expires. A delivered task is
    active for its duration: its demand adds to the managed driver's task demand (compensation,
    through ``idmts_env.models.laws.law``) and its kind's impairment (``impairment``, read by
    ``idmts_env.impairment.impairment_from_config``; ``"default"``:
    ``idmts_env.impairment.TASK_IMPAIRMENTS``) acts through
    ``idmts_env.sim.perception.perceive``: the reaction delay, glances away with lognormal
    durations (a task starts with a glance away; off- and on-road glances then alternate) and the
    HDM perception noise. Concurrent tasks combine as ``Impairment.combine``: the longest delay,
    the glances of the first kind (in ``tasks`` order) that has them, the larger noise. Up to
    ``MAX_ACTIVE`` tasks can be active at once (a delivery beyond that is a no-op). The followers
    are never distracted.

    ## Action Space

    Each agent step (``action_repeat`` = 5 integration steps = 0.5 s) the
    agent delivers the oldest pending task (1) or holds (0) (``Discrete(2)``).

    ## Observation Space

    ``Box(-10, 10, (16,), float32)`` (``OBS_NAMES``), finite in every state: own speed /
    30 m/s, gap / 100 m (at most 2), approach rate / 10 m/s, task saturation (at most 5), inverse
    TTC (1/s, at most 5, 0 when not closing in), the leader's recorded acceleration / 3 m/s2, the
    leader's speed / 30 m/s, current demand, queue fill, the oldest pending task's demand and
    waiting time / max_wait, the active tasks' remaining time / 60 s (at most 2), whether the
    driver glances away now, the largest inverse TTC among the followers, the first follower's
    gap / 100 m and the share of the episode left.

    ## Rewards

    Reward per agent step (surrogate safety measures over the managed driver and its followers,
    evaluated after every integration step of length dt = 0.1 s):

    ```text
        delivery_reward * delivered
      - tet_penalty * TET          sum over vehicles and steps of dt [0 <= TTC <= ttc_threshold] (s)
      - tit_penalty * TIT          sum of dt (ttc_threshold - TTC) over the same (s^2)
      - drac_penalty * DRAC_exp    sum of dt [DRAC > drac_threshold] (s)
      - hard_braking_penalty * hard-braking onsets (a driver's acceleration falls below
                                   hard_braking)
      - collision_penalty * collisions (vehicles whose gap reaches 0)
      - expiry_penalty * expired
    ```

    TTC = s / dv while closing in (dv = v - v_leader > 0; s the bumper-to-bumper gap, 0 at
    contact), TET and TIT as Minderhoud & Bovy (2001), DRAC = dv^2 / (2 s) (Almqvist et al.
    1991; the threshold 3.35 m/s2 of Archer 2005).

    ## Starting State

    A pair of the ``split`` and a start time drawn uniformly among those leaving ``warmup`` +
    ``duration`` s of record; drivers drawn from the pool; the state reached after the
    undistracted ``warmup``, with an empty task queue.

    ## Episode End

    Truncated after ``duration`` s (or at the end of a shorter record); terminated at a
    collision when ``terminate_on_collision``.

    ## Arguments

    ``gym.make("idmts/workload-v0", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/workload-v0 -->
    - `data` (null; null or path): pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the
      bundled sample)
    - `paper_filter` (true; true | false): keep the pairs of the paper's filter (passenger-car
      leader, >= 60 s)
    - `split` (train; train | test | all): pairs split by follower vehicle
    - `split_seed` (0; integer >= 0): seed of the split
    - `test_fraction` (0.3; (0, 1]): share of the follower vehicles in the test set
    - `duration` (60.0 s; > 0): episode length (less where the pair's record is shorter)
    - `action_repeat` (5; integer >= 1): integration steps of 0.1 s per agent step
    - `n_followers` (3; integer in [0, 8]): IDMTS drivers behind the managed driver
    - `vehicle_length` (5.0 m; > 0): length of the simulated vehicles (the leader's is recorded)
    - `population` (ngsim_i80; name, path or mapping): the drivers (managed and followers)
    - `driver` (null; null or mapping): DriverParams fields set on every driver, e.g. {delta:
      0.8}
    - `driver_pool` (4096; integer >= 1): parameter sets drawn once from the population ...
    - `driver_pool_seed` (0; integer >= 0): ... with this seed; each episode draws its drivers
      from them
    - `tasks` (see default_config(); list of mappings): task kinds (name, demand in units of
      task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals);
      default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
    - `task_rate` (0.2 1/s; >= 0): Poisson arrival rate of tasks
    - `max_pending` (3; integer in [1, 16]): tasks waiting at most (an arrival at a full queue
      expires)
    - `max_wait` (30.0 s; > 0): waiting time after which a pending task expires
    - `impairment` (default; null, "default" or mapping): how each task kind impairs perception
      (impairment_from_config): "default" the per-kind defaults, null none
    - `delivery_reward` (1.0; >= 0): reward per delivered task
    - `ttc_threshold` (4.0 s; > 0): TTC* of TET and TIT
    - `tet_penalty` (1.0; >= 0): reward weight of the time exposed to TTC <= TTC* (vehicle-s)
    - `tit_penalty` (1.0; >= 0): reward weight of the time-integrated TTC deficit (s2)
    - `drac_threshold` (3.35 m/s2; > 0): DRAC above which braking counts as a conflict
    - `drac_penalty` (1.0; >= 0): reward weight of the DRAC conflict time (vehicle-s)
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `hard_braking_penalty` (1.0; >= 0): reward weight per hard-braking event
    - `collision_penalty` (50.0; >= 0): reward weight per collision
    - `expiry_penalty` (0.0; >= 0): reward weight per expired task
    - `terminate_on_collision` (true; true | false): end the episode at a collision
    - `ts_threshold` (0.8; > 0): task saturation of the threshold rules
    - `calm_decel` (0.5 m/s2; >= 0): deceleration of the leader below which traffic counts as
      calm (calm-traffic rule)
    - `calm_ttc` (8.0 s; >= 0): TTC above which traffic counts as calm (calm-traffic rule)
    - `oracle_horizon` (0; integer >= 0): look-ahead of the clairvoyant oracle in agent steps
      (0: to the end of the longest task)
    - `warmup` (5.0 s; >= 0): driving before the agent acts, without tasks
    <!-- /keys -->

    ## Baselines

    Baselines (``NGSIMWorkloadEnv.baselines``): never deliver, always deliver, a task-saturation
    threshold (deliver while TS <= 0.8), a calm-traffic rule (hold while the leader decelerates
    harder than 0.5 m/s2 or any TTC in the platoon is below 8 s) and a foresight oracle
    (``ForesightOracle``). The oracle is a parallel rollout (Bertsekas' rollout algorithm with
    several base heuristics): at every decision with a task pending it copies the environment's
    full state (the recorded leader's future, the generator state and hence the future arrivals,
    durations and glances), simulates both actions followed by each of the four simple rules
    until the episode ends (or for ``horizon`` agent steps) with the compiled kernel, and takes
    the action of the best simulated return. The system is deterministic given the copied state,
    so with the full horizon its return is at least that of every one of the rules on every
    episode (the rollout's sequential-improvement property). It is a *clairvoyant* reference,
    neither realisable (it knows the future arrivals, durations and glances, which a manager
    cannot) nor optimal nor a bound: a rollout improves on its base rules, nothing more.

    ## Version History

    - v0: first version. Its committed results were computed with the IDMTS law before its
      demand floor was corrected and before perception errors started stationary; the
      benchmark is re-run with its next version.

    Parameters
    ----------
    config : Mapping or None
        Configuration keys overriding the defaults.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render`` returns a picture of the lane (``render``).
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Raises
    ------
    ValueError
        For an unknown key or an invalid value, naming it.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/workload-v0", config={})
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}
    config_spec: EnvSpec = SPEC
    version: int = 0
    """The env's version: the semantics of its kernel (``CI_VERSION``)."""
    obs_names: tuple[str, ...]
    """Components of the observation, in order (the setup's: ``OBS_NAMES``, ``OBS_NAMES_V1``,
    or with ``observation: extended`` also ``OBS_EXTENDED``)."""

    def __init__(self, config: Mapping[str, Any] | None = None, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.setup = _Setup(config, kwargs, type(self).__name__, self.config_spec, self.version)
        self.config = self.setup.config
        self.obs_names = self.setup.obs_names
        self.observation_space = spaces.Box(-10.0, 10.0, (len(self.obs_names),), np.float32)
        self.action_space = spaces.Discrete(2)
        self._b = _Batch(self.setup, 1)
        self._act = np.zeros(1, np.int64)
        self._seeded = False

    default_config = staticmethod(default_config)

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines and the foresight oracle.

        Returns
        -------
        dict
            Baseline name -> ``Baseline``: "never deliver", "always deliver", "TS threshold"
            (``ts_threshold``), "calm traffic" (``calm_decel``, ``calm_ttc``) and "oracle"
            (``ForesightOracle``; it reads the environment's state, not the observation).
        """
        return {"never deliver": Baseline(lambda env: ConstantPolicy(0)),
                "always deliver": Baseline(lambda env: ConstantPolicy(1)),
                "TS threshold": Baseline(lambda env: HeuristicPolicy(P_TS, env)),
                "calm traffic": Baseline(lambda env: HeuristicPolicy(P_CALM, env)),
                "oracle": Baseline(lambda env: ForesightOracle(env))}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: draw a pair of the split, a start time and the drivers.

        Parameters
        ----------
        seed : int or None
            Seed of the episode's generator; None continues the current stream (a fresh
            environment draws one from ``np_random``).
        options : dict or None
            ``{"pair": k}``: run on the split's k-th pair (``setup.split[k]``) from the start
            of its record, for an evaluation over every pair; else a random pair and start.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (16,), ``OBS_NAMES``.
        info : dict
            As after ``step`` (zero step counts).
        """
        super().reset(seed=seed)
        if seed is not None:
            self._b.R[:STREAMS] = seed_states(seed)
        elif not self._seeded:
            self._b.R[:STREAMS] = seed_states(int(self.np_random.integers(0, 2**63 - 1)))
        self._seeded = True
        at = -1
        if options and "pair" in options:
            n = len(self.setup.split)
            k = options["pair"]
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < n:
                raise ValueError(f"options['pair'] must be an index of the split's pairs in "
                                 f"[0, {n}), got {k!r}")
            at = int(k)
        unknown = sorted(set(options or {}) - {"pair"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; expected 'pair'")
        self._b.reset(np.ones(1, np.bool_), np.full(1, at, np.int64))
        return self._b.obs[0].copy(), self._b.info(0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Deliver the oldest pending task (1) or hold (0), then simulate one agent step.

        Parameters
        ----------
        action : int or numpy.ndarray
            0 or 1.

        Returns
        -------
        observation : numpy.ndarray
            Float32, shape (16,), ``OBS_NAMES``.
        reward : float
            The sum of ``info["reward_terms"]``.
        terminated : bool
            A collision in the platoon (with ``terminate_on_collision``).
        truncated : bool
            The episode's time (``duration``, or the pair's record) is over.
        info : dict
            ``STEP_KEYS``, ``EPISODE_NAMES``, ``reward_terms`` (``TERM_NAMES`` -> float),
            ``crashed`` (the managed driver collided), ``pending``, ``active_tasks`` (counts),
            ``speed`` (managed driver, m/s), ``pair_id``, ``start_time`` (s into the record)
            and ``time`` (s since reset).

        Raises
        ------
        RuntimeError
            Before ``reset``.
        ValueError
            For an action other than 0 or 1.
        """
        if not self._seeded:
            raise RuntimeError("call reset() before step()")
        self._act[0] = _check_action(action)
        b = self._b
        b.step(self._act, False)
        return (b.obs[0].copy(), float(b.rew[0]), bool(b.term[0]), bool(b.trunc[0]),
                b.info(0))

    def render(self) -> np.ndarray | None:
        """A picture of the lane now (600 x 150 pixels).

        The lane runs left to right over 120 m ending 15 m ahead of the leader: the leader
        (black), the managed driver (coloured from green, task saturation 0, to red, 1.5 or
        more; a yellow bar above it while it glances away) and its followers (grey). Under
        the lane: the managed driver's task saturation as a bar on a 0-1.5 scale (the tick
        marks 1), then one square per queue slot (``max_pending``: filled while a task waits)
        and one per active task (blue).

        Returns
        -------
        numpy.ndarray or None
            RGB, shape (150, 600, 3), uint8; None unless ``render_mode`` is ``"rgb_array"``.
        """
        if self.render_mode != "rgb_array":
            return None
        W, H, span = 600, 150, 120.0
        img = np.full((H, W, 3), 255, np.uint8)
        img[40:80] = (175, 175, 175)                                   # the lane
        img[59:61, ::20] = (255, 255, 255)
        F, i = self._b.F[0], self._b.I[0]
        nv = int(self.setup.ci[CI_V])
        x, length = F[OX:OX + nv], F[OL:OL + nv]
        right = x[0] + 15.0
        px = lambda m: int(round(W * (1.0 - (right - m) / span)))  # noqa: E731
        ts = float(self._b.obs[0, _O_TS])
        frac = min(max(ts / 1.5, 0.0), 1.0)
        colour = (int(255 * frac), int(200 * (1.0 - frac)), 0)
        for v in range(nv - 1, -1, -1):
            a, b = max(px(x[v] - length[v]), 0), min(px(x[v]), W)
            if b <= 0 or a >= W:
                continue
            img[47:73, a:b] = (20, 20, 20) if v == 0 else colour if v == 1 else (110, 110, 110)
            if v == 1 and i[IOFF]:
                img[30:36, a:b] = (240, 200, 0)
        img[95:105, 10:10 + int(round(frac * 400))] = colour          # task saturation
        img[92:108, 10 + int(round(400 / 1.5)) - 1:10 + int(round(400 / 1.5)) + 1] = (0, 0, 0)
        slots = int(self.setup.ci[CI_Q])
        for q in range(slots):
            a = 10 + 22 * q
            img[118:134, a:a + 16] = (200, 200, 200)
            if q < i[INP]:
                img[120:132, a + 2:a + 14] = (90, 90, 90)
        for q in range(min(int(i[INA]), 10)):
            a = 10 + 22 * (slots + 1 + q)
            img[118:134, a:a + 16] = (40, 90, 220)
        return img

    # -- state access (the oracle, tests) ------------------------------------------------------
    @property
    def batch(self) -> _Batch:
        """The state arrays of this environment (a batch of one)."""
        return self._b

    @property
    def positions(self) -> np.ndarray:
        """Front positions of the leader, the managed driver and the followers (m)."""
        return self._b.F[0, OX:OX + self.setup.ci[CI_V]].copy()

    @property
    def speeds(self) -> np.ndarray:
        """Speeds of the leader, the managed driver and the followers (m/s)."""
        return self._b.F[0, OV:OV + self.setup.ci[CI_V]].copy()

    @property
    def demand(self) -> float:
        """Demand of the managed driver's active tasks (units of nominal task capacity)."""
        i = self._b.I[0]
        return float(sum(self.setup.tk[i[IAK + a], TK_DEMAND] for a in range(i[INA])))

    @staticmethod
    def probe(config: Mapping[str, Any] | None = None, episodes: int = 20, seed: int = 0
              ) -> dict[str, dict[str, float]]:
        """Mean episode figures of the simple baselines (how the defaults were chosen).

        Parameters
        ----------
        config : Mapping or None
            Configuration.
        episodes : int, default 20
            Episodes per baseline (seeds ``seed`` .. ``seed + episodes - 1``).
        seed : int, default 0
            First seed.

        Returns
        -------
        dict
            Baseline name -> mean ``episode_return``, ``episode_tet``, ``episode_tit``,
            ``episode_min_ttc`` (median), ``episode_delivered``.
        """
        from ...episodes import run_episode

        out = {}
        env = NGSIMWorkloadEnv(config)
        for name, base in NGSIMWorkloadEnv.baselines().items():
            if name == "oracle":
                continue
            pol = base.factory(env)
            rows = [run_episode(env, pol, seed + k).info for k in range(episodes)]
            out[name] = {k: float(np.mean([r[k] for r in rows])) for k in (
                "episode_return", "episode_tet", "episode_tit", "episode_delivered")}
            out[name]["episode_min_ttc"] = float(np.median([r["episode_min_ttc"]
                                                            for r in rows]))
        return out



class WorkloadV1Env(NGSIMWorkloadEnv):
    """``idmts/workload-v1``: v0's scene with common random numbers, one objective, one task at
    a time.

    ## Description

    The scene, drivers, tasks and impairment of ``NGSIMWorkloadEnv`` (``idmts/workload-v0``),
    with three changes that make its numbers comparable across policies. Arrivals (times,
    kinds and durations), glances and perception noise come from separate generator streams
    per environment (``STREAMS``), and an arrival's kind and duration are drawn even when the
    queue is full: every policy meets the same arrivals on the same seed. At most
    ``max_active`` tasks are active (default 1). The train and test splits draw their
    drivers from pools of their own, and the full NGSIM pairs are required.

    ## Action Space

    ``Discrete(2)``: deliver the oldest pending task (1; a no-op while ``max_active`` tasks
    are active) or hold (0), every ``action_repeat`` integration steps of 0.1 s.

    ## Observation Space

    ``Box(-10, 10, (16,), float32)`` (``OBS_NAMES_V1``): v0's, with the active task's
    expected time left (its kind's mean duration less its elapsed time, / 60 s) in place of
    the drawn time left, which a manager cannot know. With ``observation: extended``,
    ``Box(-10, 10, (43,), float32)``: also the leader's speed and acceleration 1 to 5 s ago,
    every follower's gap and speed, and the time into the glance under way
    (``OBS_EXTENDED``); the rules read the first 16.

    ## Rewards

    v0's terms, with a delivery credited when its task ends (``delivery_reward`` per
    completed task): a task still running when the episode ends earns nothing, so delivering
    whatever is queued just before the end does not pay.

    ## Starting State

    As v0.

    ## Episode End

    The horizon (``duration`` s, or a shorter record) is observed (``time_left``) and ends
    the episode as a terminal state (``terminated``), so learners, rules and references
    optimise one finite-horizon objective; a collision terminates it too (with
    ``terminate_on_collision``). ``truncated`` is always False.

    ## Arguments

    ``gym.make("idmts/workload-v1", config={...})`` or keyword arguments, merged over
    ``default_config()``; unknown keys are rejected by name. Keys (default, unit; allowed):

    <!-- keys idmts/workload-v1 -->
    - `data` (null; null or path): pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the
      bundled sample)
    - `paper_filter` (true; true | false): keep the pairs of the paper's filter (passenger-car
      leader, >= 60 s)
    - `split` (train; train | test | all): pairs split by follower vehicle
    - `split_seed` (0; integer >= 0): seed of the split
    - `test_fraction` (0.3; (0, 1]): share of the follower vehicles in the test set
    - `duration` (60.0 s; > 0): episode length (less where the pair's record is shorter)
    - `action_repeat` (5; integer >= 1): integration steps of 0.1 s per agent step
    - `n_followers` (3; integer in [0, 8]): IDMTS drivers behind the managed driver
    - `vehicle_length` (5.0 m; > 0): length of the simulated vehicles (the leader's is recorded)
    - `population` (ngsim_i80; name, path or mapping): the drivers (managed and followers)
    - `driver` (null; null or mapping): DriverParams fields set on every driver, e.g. {delta:
      0.8}
    - `driver_pool` (4096; integer >= 1): parameter sets drawn once from the population ...
    - `driver_pool_seed` (0; integer >= 0): ... with this seed; each episode draws its drivers
      from them
    - `tasks` (see default_config(); list of mappings): task kinds (name, demand in units of
      task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals);
      default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
    - `task_rate` (0.2 1/s; >= 0): Poisson arrival rate of tasks
    - `max_pending` (3; integer in [1, 16]): tasks waiting at most (an arrival at a full queue
      expires)
    - `max_wait` (30.0 s; > 0): waiting time after which a pending task expires
    - `impairment` (default; null, "default" or mapping): how each task kind impairs perception
      (impairment_from_config): "default" the per-kind defaults, null none
    - `delivery_reward` (1.0; >= 0): reward per delivered task
    - `ttc_threshold` (4.0 s; > 0): TTC* of TET and TIT
    - `tet_penalty` (1.0; >= 0): reward weight of the time exposed to TTC <= TTC* (vehicle-s)
    - `tit_penalty` (1.0; >= 0): reward weight of the time-integrated TTC deficit (s2)
    - `drac_threshold` (3.35 m/s2; > 0): DRAC above which braking counts as a conflict
    - `drac_penalty` (1.0; >= 0): reward weight of the DRAC conflict time (vehicle-s)
    - `hard_braking` (-3.0 m/s2; <= 0): an applied acceleration below this is a hard-braking
      event
    - `hard_braking_penalty` (1.0; >= 0): reward weight per hard-braking event
    - `collision_penalty` (50.0; >= 0): reward weight per collision
    - `expiry_penalty` (0.0; >= 0): reward weight per expired task
    - `terminate_on_collision` (true; true | false): end the episode at a collision
    - `ts_threshold` (0.8; > 0): task saturation of the threshold rules
    - `calm_decel` (0.5 m/s2; >= 0): deceleration of the leader below which traffic counts as
      calm (calm-traffic rule)
    - `calm_ttc` (8.0 s; >= 0): TTC above which traffic counts as calm (calm-traffic rule)
    - `oracle_horizon` (0; integer >= 0): look-ahead of the clairvoyant oracle in agent steps
      (0: to the end of the longest task)
    - `warmup` (5.0 s; >= 0): driving before the agent acts, without tasks
    - `max_active` (1; integer in [1, 8]): tasks active at once (a delivery beyond is a no-op;
      concurrent tasks' impairments combine as Impairment.combine)
    - `split_by` (time; time | follower): time: the test set is the last test_fraction of each
      recording period and no vehicle (leader or follower) is on both sides; follower: v0's
      split by follower vehicle
    - `observation` (default; default | extended): default: the 16 components of OBS_NAMES_V1;
      extended: also the leader's last 5 s, every follower's gap and speed and the time into the
      glance under way (OBS_EXTENDED, 43 in all)
    <!-- /keys -->

    ## Version History

    - v1: common random numbers, delivery credited at completion, a terminal horizon, one
      active task by default, the expected time left observed, pools per split, the full data
      required.
    - v0: ``NGSIMWorkloadEnv``.

    Parameters
    ----------
    config : Mapping or None
        Configuration keys overriding the defaults.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render`` returns a picture of the lane.
    **kwargs : Any
        More configuration keys, applied after ``config``.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import idmts_env
    >>> env = gym.make("idmts/workload-v1")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape == env.observation_space.shape and env.action_space == gym.spaces.Discrete(2)
    True
    >>> env.close()
    """

    config_spec = SPEC_V1
    version = 1

    @classmethod
    def baselines(cls) -> dict[str, Baseline]:
        """The non-learning baselines and the clairvoyant rollout reference.

        Returns
        -------
        dict
            Baseline name -> ``Baseline``: v0's rules; "present-state planner"
            (``PresentStatePlanner``: the same rollout on a constant-speed leader forecast
            and sampled task futures, a realisable reference); and "clairvoyant rollout"
            (``ForesightOracle``: it knows the future arrivals, durations and glances, so it
            is a reference no manager can realise, not a bound).
        """
        out = dict(super().baselines())
        oracle = out.pop("oracle")
        out["present-state planner"] = Baseline(lambda env: PresentStatePlanner(env))
        out["clairvoyant rollout"] = oracle
        return out

    @staticmethod
    def default_config() -> dict[str, Any]:
        """The default configuration of ``idmts/workload-v1`` (``SPEC_V1``).

        Returns
        -------
        dict
            A fresh dict of every key and its default.
        """
        return SPEC_V1.defaults()
