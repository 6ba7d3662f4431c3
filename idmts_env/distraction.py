"""Distraction schedules: the secondary-task demand of each driver over time.

A schedule covers ``n_drivers`` drivers (indices 0..n-1; the user of the schedule maps indices
to vehicles). After ``DistractionSchedule.reset``, ``demand``
gives the demand at time ``t`` (s) to add to each driver's task demand (units of nominal task
capacity, Table 1 / Eq. 1 of the paper: the total demand is the sum over tasks) and
``active`` says who is engaged in a secondary task.

Two ways a distraction acts (``mode``):

- ``"additive"`` (default): the demand enters task saturation TS = (v T / s + demand) / capacity.
- ``"switch"``: no extra demand; while a driver is distracted, the driver uses a *distracted*
  parameter set (``distracted``: a population name/path/mapping such as
  ``simulator_distracted_idmts`` (the paper's Table 4), or per-driver DriverParams), mirroring
  the paper's separately calibrated normal and distracted drivers. ``demand`` then
  returns zeros and ``active`` drives the switch.
- ``"both"``: the two together.

``make_schedule({"type": "fixed", "intervals": [[20, 60]], "demand": 0.3})`` builds one from a
config mapping; the types are ``none``, ``fixed``, ``stochastic`` and ``agent``.

With additive demand the BAR steady state is v T / s = capacity (1 - delta)^(1/gamma) - demand
(``idmts_env.models.adaptation_level``): every driver adapts once TS crosses that level, the
risk-averse (high delta) earlier and more. With T 1.2 s, s0 2 m, gamma 3 at 20 m/s and demand
0.3, delta 0.8 goes from a 41 m to an 84 m gap and delta 0.2 from 26 m (CFR) to 38 m; the
paper's reading of its Fig. 1b ("the risk-taker does not adapt") holds for small demand only.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .stats import lognormal_params

MODES = ("additive", "switch", "both")
"""How a distraction acts: extra task demand, a switch to a distracted parameter set, or both."""


@dataclass(frozen=True)
class Task:
    """A naturalistic secondary task.

    Parameters
    ----------
    name : str
        Label.
    exposure : float
        Fraction of drivers who engage in the task at all (dimensionless), 0 < exposure <= 1.
    rate : float
        Episodes per hour of driving of an exposed driver (1/h), > 0.
    mean_duration : float
        Mean episode duration (s).
    sd_duration : float, optional
        Standard deviation of the episode duration (s); default equal to the mean.
    demand : float, default 0.3
        Task demand while engaged (units of nominal task capacity).
    """

    name: str
    exposure: float
    rate: float
    mean_duration: float
    sd_duration: float | None = None
    demand: float = 0.3

    def __post_init__(self) -> None:
        if not 0.0 < self.exposure <= 1.0:
            raise ValueError(f"task {self.name!r}: exposure must lie in (0, 1], got "
                             f"{self.exposure!r}")
        if not (self.rate > 0 and math.isfinite(self.rate)):
            raise ValueError(f"task {self.name!r}: rate must be finite and > 0 (episodes/h)")
        if not self.mean_duration > 0:
            raise ValueError(f"task {self.name!r}: mean_duration must be > 0")
        if self.sd_duration is not None and not self.sd_duration > 0:
            raise ValueError(f"task {self.name!r}: sd_duration must be > 0")
        if not (self.demand >= 0 and math.isfinite(self.demand)):
            raise ValueError(f"task {self.name!r}: demand must be finite and >= 0")

    @property
    def lognormal(self) -> tuple[float, float]:
        """(mu, sigma) of the lognormal duration whose mean and sd match the task's."""
        sd = self.mean_duration if self.sd_duration is None else self.sd_duration
        return lognormal_params(self.mean_duration, sd)

    @property
    def mean_off(self) -> float:
        """Mean time between episodes of an exposed driver (s).

        One cycle (on + off) lasts 3600 / rate on average, so mean_off = 3600 / rate -
        mean_duration (at least 10 % of a cycle, should a task's statistics leave no room).
        """
        cycle = 3600.0 / self.rate
        return max(cycle - self.mean_duration, 0.1 * cycle)

    @property
    def time_share(self) -> float:
        """Long-run fraction of driving time an exposed driver spends on the task."""
        return self.mean_duration / (self.mean_duration + self.mean_off)


_BASELINE_HOURS = 207.14
"""Hours of naturalistic driving behind the statistics of ``NATURALISTIC_TASKS``."""


def _rate(occurrences: int, exposure: float) -> float:
    return occurrences / (_BASELINE_HOURS * exposure)


NATURALISTIC_TASKS: tuple[Task, ...] = (
    Task("talking_on_phone", 0.329, _rate(100, 0.329), 92.65, 176.29, demand=0.3),
    Task("dialling", 0.357, _rate(122, 0.357), 12.85, 13.41, demand=0.5),
    Task("manipulating_audio", 0.943, _rate(1539, 0.943), 5.46, 8.63, demand=0.3),
    Task("conversing", 0.8, _rate(1558, 0.8), 74.04, 234.5, demand=0.3),
)
"""Naturalistic task statistics of Lindorfer's study as OpenTrafficSim's stochastic distraction
model uses them (``DefaultDistraction``): exposure is the share of drivers exposed to the task;
the episode rate per exposed driver is occurrences / (207.14 h x exposure); mean and sd of the
duration in s. Demand levels follow OpenTrafficSim's SDM demonstration settings (phone call
0.3 after its initial peak, conversing 0.3, audio 0.3); dialling 0.5 is this package's
assumption (visual-manual task)."""


def _select(drivers: Any, n: int, rng: np.random.Generator, where: str) -> np.ndarray:
    """Boolean mask of the drivers a schedule applies to: "all", a list of indices, or a
    fraction in [0, 1] (that share of drivers, picked at random)."""
    mask = np.zeros(n, dtype=bool)
    if isinstance(drivers, str):
        if drivers != "all":
            raise ValueError(f"{where}: drivers must be 'all', a list of indices or a fraction, "
                             f"got {drivers!r}")
        mask[:] = True
        return mask
    if isinstance(drivers, (float, np.floating)):
        frac = float(drivers)
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"{where}: drivers fraction must lie in [0, 1], got {drivers!r}")
        k = int(round(frac * n))
        if k:
            mask[rng.choice(n, size=k, replace=False)] = True
        return mask
    if isinstance(drivers, Sequence) or isinstance(drivers, np.ndarray):
        for i in drivers:
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
                raise ValueError(f"{where}: driver index {i!r} is not an integer")
            if not 0 <= int(i) < n:
                # indices beyond the current number of drivers are ignored (fewer vehicles)
                continue
            mask[int(i)] = True
        return mask
    raise ValueError(f"{where}: drivers must be 'all', a list of indices or a fraction, got "
                     f"{drivers!r}")


class DistractionSchedule:
    """Base class of the schedules; subclasses implement ``_task_demand(t)``.

    Parameters
    ----------
    drivers : "all", sequence of int or float, default "all"
        Who the schedule applies to: everybody, these driver indices, or this fraction of
        drivers (dimensionless, picked at random on reset).
    mode : {"additive", "switch", "both"}, default "additive"
        How a distraction acts (see the module docstring).
    distracted : optional
        The distracted parameter set of "switch" and "both" modes: a population name, path or
        mapping, a DriverPopulation, or a batch DriverParams (one per driver).
    """

    kind = "base"

    def __init__(self, drivers: str | ArrayLike = "all", mode: str = "additive",
                 distracted: Any = None) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}, got {mode!r}")
        if mode != "additive" and distracted is None:
            raise ValueError(f"mode {mode!r} needs a distracted parameter set ('distracted')")
        self.drivers = drivers
        self.mode = mode
        self.distracted = distracted
        self.n_drivers = 0
        self.mask = np.zeros(0, dtype=bool)
        _select(drivers, 1, np.random.default_rng(0), "drivers")  # validate early

    @property
    def additive(self) -> bool:
        """Whether the demand enters task saturation."""
        return self.mode in ("additive", "both")

    @property
    def switches(self) -> bool:
        """Whether distracted drivers switch to the distracted parameter set."""
        return self.mode in ("switch", "both")

    def reset(self, n_drivers: int, rng: np.random.Generator) -> None:
        """Start a new episode.

        Parameters
        ----------
        n_drivers : int
            Number of drivers covered (indices 0..n-1).
        rng : numpy.random.Generator
            Source of every random draw of the episode.
        """
        if int(n_drivers) != n_drivers or n_drivers < 0:
            raise ValueError(f"n_drivers must be a non-negative integer, got {n_drivers!r}")
        self.n_drivers = int(n_drivers)
        self.mask = _select(self.drivers, self.n_drivers, rng, "drivers")
        self._reset(rng)

    def _reset(self, rng: np.random.Generator) -> None:
        pass

    def _task_demand(self, t: float) -> np.ndarray:
        raise NotImplementedError

    def task_demand(self, t: float) -> np.ndarray:
        """Secondary-task demand of each driver at time ``t``, whatever the mode.

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        numpy.ndarray
            Demand (units of nominal task capacity), shape (n_drivers,), >= 0.
        """
        return np.where(self.mask, self._task_demand(float(t)), 0.0)

    def demand(self, t: float) -> np.ndarray:
        """Demand to add in task saturation at time ``t``; zeros in "switch" mode.

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        numpy.ndarray
            Demand (units of nominal task capacity), shape (n_drivers,), >= 0.
        """
        if not self.additive:
            return np.zeros(self.n_drivers)
        return self.task_demand(t)

    task_names: tuple[str, ...] = ("task",)
    """Kinds of the schedule's tasks, one per column of ``active_tasks``."""

    def active_tasks(self, t: float) -> np.ndarray:
        """Who does which task at time ``t`` (the impairments depend on the task kind).

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        numpy.ndarray of bool
            Shape (n_drivers, len(task_names)).
        """
        return self.active(t)[:, None]

    def active(self, t: float) -> np.ndarray:
        """Who is engaged in a secondary task at time ``t``.

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        numpy.ndarray of bool
            Shape (n_drivers,).
        """
        return self.task_demand(t) > 0.0

    def __repr__(self) -> str:
        return f"{type(self).__name__}(drivers={self.drivers!r}, mode={self.mode!r})"


class NoDistraction(DistractionSchedule):
    """Nobody is ever distracted."""

    kind = "none"

    def __init__(self) -> None:
        super().__init__(drivers="all")

    def _task_demand(self, t: float) -> np.ndarray:
        return np.zeros(self.n_drivers)


class FixedIntervals(DistractionSchedule):
    """A task of constant demand during fixed time intervals.

    For example a phone call from t2 to t4 as in the paper's Fig. 1:
    ``FixedIntervals([(20.0, 60.0)], demand=0.3)``.

    Parameters
    ----------
    intervals : sequence of (float, float), default ((20, 60),)
        (t_start, t_end) pairs (s), t_start < t_end; the task is on for t_start <= t < t_end.
        Overlapping intervals add their demand.
    demand : float, default 0.3
        Demand of the task (units of nominal task capacity), >= 0.
    drivers, mode, distracted
        As in ``DistractionSchedule``.
    task : str, default "phone_call"
        Kind of the task (what impairs the driver; see ``idmts_env.impairment``).
    """

    kind = "fixed"

    def __init__(self, intervals: Sequence[Sequence[float]] = ((20.0, 60.0),),
                 demand: float = 0.3, drivers: str | ArrayLike = "all", mode: str = "additive",
                 distracted: Any = None, task: str = "phone_call") -> None:
        super().__init__(drivers, mode, distracted)
        self.task_names = (str(task),)
        ivs = []
        for k, iv in enumerate(intervals):
            try:
                t0, t1 = (float(x) for x in iv)
            except (TypeError, ValueError):
                raise ValueError(f"intervals[{k}] must be a pair (t_start, t_end), got "
                                 f"{iv!r}") from None
            if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
                raise ValueError(f"intervals[{k}] must satisfy t_start < t_end, got {iv!r}")
            ivs.append((t0, t1))
        demand = float(demand)
        if not (demand >= 0 and math.isfinite(demand)):
            raise ValueError(f"demand must be finite and >= 0, got {demand!r}")
        self.intervals = ivs
        self.level = demand

    def _task_demand(self, t: float) -> np.ndarray:
        d = sum(self.level for t0, t1 in self.intervals if t0 <= t < t1)
        return np.full(self.n_drivers, float(d))


class StochasticEpisodes(DistractionSchedule):
    """Naturalistic distraction: per driver and task an alternating on/off renewal process.

    Each driver is exposed to each task with probability ``exposure`` (drawn at reset); an
    exposed driver alternates episodes (lognormal durations with the task's mean and sd) and
    exponential gaps (mean ``Task.mean_off``), so that episodes start ``rate`` times per
    hour; at t = 0 the process is stationary (on with probability ``time_share``). Tasks are
    independent and their demands add (Eq. 1).

    Parameters
    ----------
    tasks : sequence of Task or mapping, optional
        Tasks, or mappings of ``Task`` fields; default ``NATURALISTIC_TASKS``.
    drivers, mode, distracted
        As in ``DistractionSchedule``.
    demand_scale : float, default 1
        Factor on every task's demand (dimensionless).
    """

    kind = "stochastic"

    def __init__(self, tasks: Sequence[Task | Mapping[str, Any]] | None = None,
                 drivers: str | ArrayLike = "all", mode: str = "additive", distracted: Any = None,
                 demand_scale: float = 1.0) -> None:
        super().__init__(drivers, mode, distracted)
        out = []
        for k, tk in enumerate(NATURALISTIC_TASKS if tasks is None else tasks):
            if isinstance(tk, Task):
                out.append(tk)
                continue
            if not isinstance(tk, Mapping):
                raise ValueError(f"tasks[{k}] must be a mapping of Task fields")
            bad = sorted(set(tk) - {"name", "exposure", "rate", "mean_duration", "sd_duration",
                                    "demand"})
            if bad:
                raise ValueError(f"tasks[{k}]: unknown key(s) {bad}")
            try:
                out.append(Task(**{"name": f"task{k}", **tk}))
            except TypeError as exc:
                raise ValueError(f"tasks[{k}]: {exc}") from None
        if not out:
            raise ValueError("tasks must not be empty")
        scale = float(demand_scale)
        if not (scale >= 0 and math.isfinite(scale)):
            raise ValueError(f"demand_scale must be finite and >= 0, got {demand_scale!r}")
        self.tasks = tuple(out)
        self.task_names = tuple(task.name for task in self.tasks)
        self.demand_scale = scale
        self._streams: list[list[np.random.Generator]] = []
        self._starts: list[list[list[float]]] = []
        self._ends: list[list[list[float]]] = []
        self._horizon: list[list[float]] = []
        # the latest episode of each (driver, task) and the next start, as arrays: a step
        # touches in Python only the pairs whose next episode has begun
        self._cur_start = self._cur_end = self._next = np.zeros((0, 0))

    def _reset(self, rng: np.random.Generator) -> None:
        n, k = self.n_drivers, len(self.tasks)
        seeds = rng.integers(0, 2**63 - 1, size=(n, k))
        self._streams = [[np.random.default_rng(int(seeds[i, j])) for j in range(k)]
                         for i in range(n)]
        self._starts = [[[] for _ in range(k)] for _ in range(n)]
        self._ends = [[[] for _ in range(k)] for _ in range(n)]
        self._horizon = [[0.0] * k for _ in range(n)]
        self._cur_start = np.full((n, k), -math.inf)   # no episode yet
        self._cur_end = np.full((n, k), -math.inf)
        self._next = np.full((n, k), math.inf)
        self._last_t, self._last_on = math.nan, np.zeros((n, k), dtype=bool)
        self.exposed = np.zeros((n, k), dtype=bool)
        for i in range(n):
            for j, task in enumerate(self.tasks):
                g = self._streams[i][j]
                self.exposed[i, j] = g.random() < task.exposure
                if not self.exposed[i, j]:
                    self._horizon[i][j] = math.inf
                elif g.random() < task.time_share:
                    self._push(i, j, 0.0)
                else:
                    self._horizon[i][j] = self._next[i, j] = float(g.exponential(task.mean_off))

    def _push(self, i: int, j: int, start: float) -> None:
        g = self._streams[i][j]
        mu, sigma = self.tasks[j].lognormal
        end = start + float(g.lognormal(mu, sigma))
        self._starts[i][j].append(start)
        self._ends[i][j].append(end)
        self._horizon[i][j] = end + float(g.exponential(self.tasks[j].mean_off))
        self._cur_start[i, j], self._cur_end[i, j] = start, end
        self._next[i, j] = self._horizon[i][j]

    def episodes(self, i: int, j: int, until: float) -> list[tuple[float, float]]:
        """Episodes of driver ``i`` on task ``j`` that start before ``until``.

        Parameters
        ----------
        i : int
            Driver index.
        j : int
            Task index in ``tasks``.
        until : float
            Time (s).

        Returns
        -------
        list of (float, float)
            (start, end) of each episode (s).
        """
        while self._horizon[i][j] <= until:
            self._push(i, j, self._horizon[i][j])
        pairs = zip(self._starts[i][j], self._ends[i][j], strict=True)
        return [(a, b) for a, b in pairs if a < until]

    def _engaged(self, t: float) -> np.ndarray:
        """(n_drivers, n_tasks) bool: who is in an episode of which task at ``t`` (s).

        Episodes follow one another (each ends before the next starts), so once every
        episode starting by ``t`` is drawn, the latest one is the only one that can hold
        ``t``: the pairs whose next episode has begun are advanced in Python, the rest is
        array arithmetic, and only a time before a pair's latest episode (asked after
        ``episodes`` drew ahead) searches its history. The answer for the latest ``t`` is
        kept: demand and active tasks at one time (as a simulation step asks for both) cost
        one pass. Read-only."""
        if t == self._last_t:
            return self._last_on
        live = self.mask[:, None] & self.exposed
        for i, j in zip(*np.nonzero(live & (self._next <= t)), strict=True):
            while self._horizon[i][j] <= t:
                self._push(i, j, self._horizon[i][j])
        on = live & (self._cur_start <= t) & (t < self._cur_end)
        for i, j in zip(*np.nonzero(live & (self._cur_start > t)), strict=True):
            k = bisect.bisect_right(self._starts[i][j], t) - 1
            on[i, j] = k >= 0 and t < self._ends[i][j][k]
        self._last_t, self._last_on = t, on
        return on

    def _task_demand(self, t: float) -> np.ndarray:
        levels = np.array([task.demand for task in self.tasks])
        return (self._engaged(t) @ levels) * self.demand_scale

    def active_tasks(self, t: float) -> np.ndarray:
        """Who does which task at ``t``; columns follow ``task_names`` (see the base class).

        Parameters
        ----------
        t : float
            Time (s).

        Returns
        -------
        numpy.ndarray of bool
            Shape (n_drivers, n_tasks).
        """
        return self._engaged(float(t)) & self.mask[:, None]


class AgentControlled(DistractionSchedule):
    """Demand set from outside, e.g. by an RL agent.

    ``set`` changes a driver's demand, which stays until set again.

    Parameters
    ----------
    drivers, mode, distracted
        As in ``DistractionSchedule``.
    """

    kind = "agent"

    def __init__(self, drivers: str | ArrayLike = "all", mode: str = "additive",
                 distracted: Any = None) -> None:
        super().__init__(drivers, mode, distracted)
        self._level = np.zeros(0)

    def _reset(self, rng: np.random.Generator) -> None:
        self._level = np.zeros(self.n_drivers)

    def set(self, i: int, demand: float) -> None:
        """Set one driver's demand.

        Parameters
        ----------
        i : int
            Driver index.
        demand : float
            Demand (units of nominal task capacity), >= 0.
        """
        demand = float(demand)
        if not (demand >= 0 and math.isfinite(demand)):
            raise ValueError(f"demand must be finite and >= 0, got {demand!r}")
        if not 0 <= int(i) < self.n_drivers:
            raise ValueError(f"driver index {i} out of range [0, {self.n_drivers})")
        self._level[int(i)] = demand

    def set_all(self, demand: ArrayLike) -> None:
        """Set every driver's demand at once.

        Parameters
        ----------
        demand : array_like
            Demand (units of nominal task capacity), scalar or shape (n_drivers,), >= 0.
        """
        d = np.broadcast_to(np.asarray(demand, dtype=float), (self.n_drivers,))
        if np.any(~np.isfinite(d)) or np.any(d < 0):
            raise ValueError("demand must be finite and >= 0")
        self._level = d.copy()

    def _task_demand(self, t: float) -> np.ndarray:
        return self._level.copy()


SCHEDULES: dict[str, type[DistractionSchedule]] = {
    "none": NoDistraction,
    "fixed": FixedIntervals,
    "stochastic": StochasticEpisodes,
    "agent": AgentControlled,
}
"""Schedule classes by config ``type``."""
_KEYS: dict[str, tuple[str, ...]] = {
    "none": (),
    "fixed": ("intervals", "demand", "drivers", "mode", "distracted", "task"),
    "stochastic": ("tasks", "drivers", "mode", "distracted", "demand_scale"),
    "agent": ("drivers", "mode", "distracted"),
}


def make_schedule(config: Mapping[str, Any] | DistractionSchedule | str | None
                  ) -> DistractionSchedule:
    """Build a schedule from a config.

    Parameters
    ----------
    config : mapping, DistractionSchedule, str or None
        ``{"type": ..., **kwargs}`` with a type of ``SCHEDULES`` and that class's keyword
        arguments; a type name alone uses its defaults; ``None`` or ``"none"`` means no
        distraction; a schedule is returned as is.

    Returns
    -------
    DistractionSchedule

    Raises
    ------
    ValueError
        Naming an unknown type or key, or a bad value.
    """
    if config is None:
        return NoDistraction()
    if isinstance(config, DistractionSchedule):
        return config
    if isinstance(config, str):
        config = {"type": config}
    if not isinstance(config, Mapping):
        raise ValueError(f"distraction config must be a mapping, got {type(config).__name__}")
    cfg = dict(config)
    kind = cfg.pop("type", "none")
    if kind not in SCHEDULES:
        raise ValueError(f"distraction.type: unknown schedule {kind!r}; expected one of "
                         f"{list(SCHEDULES)}")
    bad = sorted(set(cfg) - set(_KEYS[kind]))
    if bad:
        raise ValueError(f"distraction: unknown key(s) {bad} for type {kind!r}; allowed "
                         f"{list(_KEYS[kind])}")
    try:
        return SCHEDULES[kind](**cfg)
    except ValueError as exc:
        raise ValueError(f"distraction: {exc}") from None


# -- workload task kinds ------------------------------------------------------------------
DEFAULT_TASKS: tuple[dict[str, Any], ...] = (
    {"name": "phone_call", "demand": 0.3, "mean_duration": 20.0, "sd_duration": 10.0,
     "share": 0.5},
    {"name": "message", "demand": 0.5, "mean_duration": 5.0, "sd_duration": 2.0, "share": 0.5},
)
"""Workload task kinds of the workload-manager environments and ``WorkloadControl`` (demand in
units of nominal task capacity, durations in s, share of arrivals; the name selects the
kind's impairment). Durations are shortened from naturalistic phone calls (mean 92.7 s) to
fit 60 s episodes."""

TASK_KEYS: tuple[str, ...] = ("name", "demand", "mean_duration", "sd_duration", "share")
"""Keys of a workload task mapping."""


def parse_tasks(tasks: Sequence[Mapping[str, Any]], where: str = "tasks"
                ) -> tuple[list[Task], np.ndarray]:
    """Read workload task kinds (like ``DEFAULT_TASKS``).

    Parameters
    ----------
    tasks : sequence of Mapping
        Each with ``demand`` (units of nominal task capacity) and ``mean_duration`` (s), and
        optionally ``name``, ``sd_duration`` (s) and ``share`` (relative share of arrivals).
    where : str
        Prefix of error messages.

    Returns
    -------
    tasks : list of Task
        The task kinds.
    shares : numpy.ndarray
        Their shares of the arrivals, summing to 1.

    Raises
    ------
    ValueError
        Naming the bad entry or key.
    """
    if isinstance(tasks, Mapping) or not isinstance(tasks, (list, tuple)) or not tasks:
        raise ValueError(f"{where} must be a non-empty list of task mappings")
    out: list[Task] = []
    shares = []
    for k, t in enumerate(tasks):
        if not isinstance(t, Mapping):
            raise ValueError(f"{where}[{k}] must be a mapping")
        bad = sorted(set(t) - set(TASK_KEYS))
        if bad:
            raise ValueError(f"{where}[{k}]: unknown key(s) {bad}; allowed {list(TASK_KEYS)}")
        missing = [key for key in ("demand", "mean_duration") if key not in t]
        if missing:
            raise ValueError(f"{where}[{k}]: missing {missing}")
        share = t.get("share", 1.0)
        if isinstance(share, bool) or not isinstance(share, (int, float, np.number)) or \
                not (math.isfinite(share) and share >= 0):
            raise ValueError(f"{where}[{k}]['share'] must be a finite number >= 0, got "
                             f"{share!r}")
        try:
            out.append(Task(name=str(t.get("name", f"task{k}")), exposure=1.0, rate=1.0,
                            mean_duration=float(t["mean_duration"]),
                            sd_duration=t.get("sd_duration"), demand=float(t["demand"])))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}[{k}]: {exc}") from None
        shares.append(share)
    total = sum(shares)
    if not total > 0:
        raise ValueError(f"{where}: shares must not all be zero")
    return out, np.array(shares) / total


class TaskQueue:
    """One driver's secondary tasks: pending ones waiting for delivery, active ones under way.

    Tasks arrive as a Bernoulli draw per step (probability ``1 - exp(-rate dt)``), of a kind
    drawn by ``shares`` with a lognormal duration (``Task.lognormal``); at most ``max_pending``
    wait (an arrival at a full queue is lost), a task waiting ``max_wait`` expires, and
    ``deliver`` starts the oldest. The workload managers of highway-env (``WorkloadControl``)
    and SUMO (``idmts/sumo-workload-v2``) share it; ``idmts/workload-v0`` compiles the same
    rules.

    Parameters
    ----------
    tasks : sequence of Task
        The task kinds (``parse_tasks``).
    shares : numpy.ndarray
        Their shares of the arrivals, summing to 1.
    max_pending : int
        Tasks that can wait at once (>= 1).
    max_wait : float
        Time after which a waiting task expires (s, > 0).
    """

    def __init__(self, tasks: Sequence[Task], shares: ArrayLike, max_pending: int,
                 max_wait: float) -> None:
        self.tasks = list(tasks)
        self.shares = np.asarray(shares, float)
        self.max_pending = int(max_pending)
        self.max_wait = float(max_wait)
        self.pending: list[tuple[float, int, float]] = []   # (arrival s, kind, duration s)
        self.active: list[tuple[float, int]] = []           # (end s, kind)

    def clear(self) -> None:
        """Drop every pending and active task."""
        self.pending = []
        self.active = []

    def deliver(self, t: float) -> bool:
        """Start the oldest pending task at time ``t`` (s); False when none waits."""
        if not self.pending:
            return False
        _, kind, duration = self.pending.pop(0)
        self.active.append((t + duration, kind))
        return True

    def finish(self, t: float) -> None:
        """Drop the active tasks that have ended by ``t`` (s)."""
        self.active = [(end, k) for end, k in self.active if end > t]

    def expire(self, t: float) -> int:
        """Drop the tasks that have waited ``max_wait`` by ``t`` (s); returns how many."""
        n = len(self.pending)
        self.pending = [p for p in self.pending if t - p[0] < self.max_wait]
        return n - len(self.pending)

    def arrive(self, t: float, p_arrive: float, rng: np.random.Generator) -> tuple[int, int]:
        """One step's arrival: with probability ``p_arrive`` a task arrives at ``t`` (s).

        Draws nothing when ``p_arrive`` is 0; otherwise one uniform, then, when the queue has
        room, the kind and the duration.

        Returns
        -------
        tuple of int
            (arrived, lost): 1 or 0 each; an arrival at a full queue is lost.
        """
        if not p_arrive > 0 or not rng.random() < p_arrive:
            return 0, 0
        if len(self.pending) >= self.max_pending:
            return 1, 1
        k = int(rng.choice(len(self.tasks), p=self.shares))
        mu, sigma = self.tasks[k].lognormal
        self.pending.append((t, k, float(rng.lognormal(mu, sigma))))
        return 1, 0

    def demand(self, t: float | None = None) -> float:
        """Demand of the active tasks (units of nominal task capacity), of those still under
        way at ``t`` (s) when given."""
        return float(sum(self.tasks[k].demand for end, k in self.active
                         if t is None or end > t))

    def features(self, t: float) -> list[float]:
        """The queue's observation entries at ``t`` (s): queue fill (pending / max_pending),
        the oldest pending task's demand and its waiting time / ``max_wait``, and the active
        tasks' longest remaining time / 60 s (at most 2)."""
        remaining = max((end - t for end, _ in self.active), default=0.0)
        if self.pending:
            arrival, kind, _ = self.pending[0]
            pdem, pwait = self.tasks[kind].demand, (t - arrival) / self.max_wait
        else:
            pdem = pwait = 0.0
        return [len(self.pending) / self.max_pending, pdem, pwait, min(remaining / 60.0, 2.0)]


__all__ = ["DEFAULT_TASKS", "MODES", "NATURALISTIC_TASKS", "SCHEDULES", "TASK_KEYS",
           "AgentControlled", "DistractionSchedule", "FixedIntervals", "NoDistraction",
           "StochasticEpisodes", "Task", "TaskQueue", "make_schedule", "parse_tasks"]
