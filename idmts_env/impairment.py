"""Impairment by a secondary task: delayed reactions, glances away from the road, noisy perception.

Distraction in IDMTS compensates (task demand makes drivers keep longer gaps); real
distraction also impairs. While a task lasts, an :class:`Impairment` changes what the driver
*perceives*, the stimulus (gap s, own speed v, approach rate dv) that the law then acts on:

- **Reaction delay** ``reaction_delay`` (s): the stimulus is the one of ``reaction_delay``
  seconds ago, linearly interpolated between simulation steps, as in the Human Driver Model's
  delayed stimuli (Treiber, Kesting & Helbing 2006). Phone tasks add about 0.25 s to reaction
  times on average (meta-analysis of Caird et al. 2008), the default of every task here.
- **Glances away** (``glances``, visual-manual tasks such as reading or typing a message):
  while the task lasts the driver alternates off-road glances and on-road glances with
  lognormal durations (Horrey & Wickens 2007 describe in-vehicle glance durations as
  right-skewed with a heavy tail); during an off-road glance the driver keeps acting on the
  last stimulus seen. The default off-road glance, mean 1.2 s and sd 0.6 s, puts 9 % of the
  glances above 2 s: within the 15 % that the visual-manual guidelines of NHTSA (2013) allow,
  and past the 1.7-2 s at which Liang, Lee & Horrey (2014) found glances to precede crashes.
  On-road glances between them last 1.5 s on average (sd 1.0 s; an assumption).
- **Perception noise** (``noise``): the perceived gap is s exp(V_s w_s) and the perceived
  approach rate dv + s sigma_r w_r, with w_s, w_r independent Ornstein-Uhlenbeck processes of
  unit variance and correlation time tau (the HDM's estimation errors; its defaults V_s = 0.1,
  sigma_r = 0.01 1/s, tau = 20 s). SUMO's driver-state device uses errors of the same kind.

A delay of exactly k steps is the undelayed law fed the stimulus of k steps earlier. With no
task (or ``Impairment()``) the driver perceives the true stimulus, bit for bit: impairment is
off by default everywhere (calibration, the paper's figures) and opt-in in ``follow_leader``,
the chain and ring simulators, the vehicle classes and the environments.

:data:`TASK_IMPAIRMENTS` holds the defaults per task kind; ``impairment_from_config`` reads
the ``impairment`` entry of configs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .stats import lognormal_params

MAX_REACTION_DELAY = 5.0
"""Largest reaction delay accepted (s); bounds the stimulus history a driver keeps
(``idmts_env.sim.perception.history_length``)."""

DEFAULT_REACTION_DELAY = 0.25
"""Added reaction time while a phone task lasts (s): Caird et al. (2008), all phone tasks."""



def _positive(owner: str, name: str, value: float, zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x < 0 or (x == 0 and not zero):
        rng = ">= 0" if zero else "> 0"
        raise ValueError(f"{owner}.{name} must be finite and {rng}, got {value!r}")
    return x


@dataclass(frozen=True)
class GlanceModel:
    """Off-road and on-road glances while a visual-manual task lasts (lognormal durations).

    Parameters
    ----------
    off_mean, off_sd : float
        Mean and standard deviation of an off-road glance (s).
    on_mean, on_sd : float
        Mean and standard deviation of the on-road glance between two off-road ones (s).
    """

    off_mean: float = 1.2
    off_sd: float = 0.6
    on_mean: float = 1.5
    on_sd: float = 1.0

    def __post_init__(self) -> None:
        for name in ("off_mean", "off_sd", "on_mean", "on_sd"):
            object.__setattr__(self, name, _positive("glances", name, getattr(self, name)))

    @property
    def share_off_road(self) -> float:
        """Long-run share of the task's time spent looking away (dimensionless)."""
        return self.off_mean / (self.off_mean + self.on_mean)

    def draw(self, off: bool, rng: np.random.Generator, size: int | None = None) -> Any:
        """Draw glance durations.

        Parameters
        ----------
        off : bool
            Off-road (True) or on-road (False) glances.
        rng : numpy.random.Generator
            Source of the draws.
        size : int, optional
            Number of draws; default one float.

        Returns
        -------
        float or numpy.ndarray
            Durations (s).
        """
        mu, sigma = lognormal_params(*((self.off_mean, self.off_sd) if off else
                                 (self.on_mean, self.on_sd)))
        return rng.lognormal(mu, sigma, size)


@dataclass(frozen=True)
class PerceptionNoise:
    """Estimation errors of the Human Driver Model (Treiber, Kesting & Helbing 2006).

    Parameters
    ----------
    gap_cv : float, default 0.1
        V_s: standard deviation of the log of the perceived over the true gap (dimensionless).
    rate_sd : float, default 0.01
        sigma_r: standard deviation of the error on the inverse time-to-collision dv / s
        (1/s).
    correlation_time : float, default 20
        tau: correlation time of the errors (s). The errors are stationary Ornstein-Uhlenbeck
        processes: a driver's first task finds them at a draw of their stationary law, and
        between tasks they decorrelate as exp(-gap / tau), as if they had run all along. The
        rate error is scaled by the true gap, as in the HDM.
    """

    gap_cv: float = 0.1
    rate_sd: float = 0.01
    correlation_time: float = 20.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "gap_cv", _positive("noise", "gap_cv", self.gap_cv, True))
        object.__setattr__(self, "rate_sd", _positive("noise", "rate_sd", self.rate_sd, True))
        object.__setattr__(self, "correlation_time",
                           _positive("noise", "correlation_time", self.correlation_time))


@dataclass(frozen=True)
class Impairment:
    """How a secondary task impairs a driver while it lasts.

    Parameters
    ----------
    reaction_delay : float, default 0
        Delay of the stimulus (s), at most ``MAX_REACTION_DELAY``.
    glances : GlanceModel, optional
        Glances away from the road (visual-manual tasks); none by default.
    noise : PerceptionNoise, optional
        Perception errors; none by default.
    """

    reaction_delay: float = 0.0
    glances: GlanceModel | None = None
    noise: PerceptionNoise | None = None

    def __post_init__(self) -> None:
        d = _positive("impairment", "reaction_delay", self.reaction_delay, zero=True)
        if d > MAX_REACTION_DELAY:
            raise ValueError(f"impairment.reaction_delay must be at most {MAX_REACTION_DELAY} s,"
                             f" got {d!r}")
        object.__setattr__(self, "reaction_delay", d)

    @property
    def impairs(self) -> bool:
        """Whether the driver perceives anything but the true stimulus."""
        return self.reaction_delay > 0 or self.glances is not None or self.noise is not None

    def combine(self, other: Impairment | None) -> Impairment:
        """Impairment of two tasks at once: the longer delay, either's glances and noise.

        Parameters
        ----------
        other : Impairment or None
            The other task's impairment.

        Returns
        -------
        Impairment
        """
        if other is None:
            return self
        noise = self.noise or other.noise
        if self.noise is not None and other.noise is not None:
            noise = PerceptionNoise(max(self.noise.gap_cv, other.noise.gap_cv),
                                    max(self.noise.rate_sd, other.noise.rate_sd),
                                    min(self.noise.correlation_time,
                                        other.noise.correlation_time))
        return Impairment(max(self.reaction_delay, other.reaction_delay),
                          self.glances or other.glances, noise)


COGNITIVE = Impairment(reaction_delay=DEFAULT_REACTION_DELAY)
"""A cognitive task (a phone conversation): slower reactions."""

VISUAL_MANUAL = Impairment(reaction_delay=DEFAULT_REACTION_DELAY, glances=GlanceModel())
"""A visual-manual task (a message, dialling, the radio): slower reactions and glances away."""

TASK_IMPAIRMENTS: dict[str, Impairment] = {
    "phone_call": COGNITIVE,
    "message": VISUAL_MANUAL,
    "talking_on_phone": COGNITIVE,
    "conversing": COGNITIVE,
    "dialling": VISUAL_MANUAL,
    "manipulating_audio": VISUAL_MANUAL,
}
"""Default impairment of each task kind the package's schedules and environments name
(``idmts_env.distraction.NATURALISTIC_TASKS``, the workload manager's calls and messages)."""

_KEYS = ("reaction_delay", "glances", "noise")


def _part(value: Any, cls: type, where: str) -> Any:
    if value is None or value is False:
        return None
    if value is True or value == "default":
        return cls()
    if isinstance(value, cls):
        return value
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a mapping, 'default' or null, got {value!r}")
    allowed = [f.name for f in cls.__dataclass_fields__.values()]
    bad = sorted(set(value) - set(allowed))
    if bad:
        raise ValueError(f"{where}: unknown key(s) {bad}; allowed {allowed}")
    try:
        return cls(**value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def make_impairment(value: Impairment | Mapping[str, Any] | str | None,
                    where: str = "impairment") -> Impairment | None:
    """One task's impairment from a config value.

    Parameters
    ----------
    value : Impairment, mapping, str or None
        An Impairment; a mapping with keys ``reaction_delay`` (s), ``glances`` and ``noise``
        (each a mapping of :class:`GlanceModel` / :class:`PerceptionNoise` fields,
        ``"default"`` or null); a task kind of :data:`TASK_IMPAIRMENTS`; or None (no
        impairment).
    where : str, default "impairment"
        Config path used in error messages.

    Returns
    -------
    Impairment or None

    Raises
    ------
    ValueError
        Naming the unknown key, task kind or bad value.
    """
    if value is None or value is False:
        return None
    if isinstance(value, Impairment):
        return value
    if isinstance(value, str):
        if value not in TASK_IMPAIRMENTS:
            raise ValueError(f"{where}: unknown task kind {value!r}; known "
                             f"{sorted(TASK_IMPAIRMENTS)}")
        return TASK_IMPAIRMENTS[value]
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a mapping, a task kind or null, got {value!r}")
    bad = sorted(set(value) - set(_KEYS))
    if bad:
        raise ValueError(f"{where}: unknown key(s) {bad}; allowed {list(_KEYS)}")
    try:
        return Impairment(reaction_delay=value.get("reaction_delay", 0.0),
                          glances=_part(value.get("glances"), GlanceModel, f"{where}.glances"),
                          noise=_part(value.get("noise"), PerceptionNoise, f"{where}.noise"))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None


@dataclass(frozen=True)
class TaskImpairments:
    """The impairment of each task kind, and of a driver doing several tasks at once.

    Parameters
    ----------
    by_task : mapping of str to Impairment
        Impairment per task kind; kinds not listed impair with ``other``.
    other : Impairment, optional
        Impairment of any other task; none by default.
    """

    by_task: Mapping[str, Impairment] = field(default_factory=dict)
    other: Impairment | None = None

    def of(self, task: str) -> Impairment | None:
        """Impairment of one task kind (None: it does not impair).

        Parameters
        ----------
        task : str
            Task kind.

        Returns
        -------
        Impairment or None
        """
        return self.by_task.get(task, self.other)

    def of_active(self, tasks: Sequence[str], active: np.ndarray) -> list[Impairment | None]:
        """Impairment of each driver from the tasks it is doing now.

        Parameters
        ----------
        tasks : sequence of str
            Task kinds, one per column of ``active``.
        active : numpy.ndarray of bool
            Shape (n_drivers, n_tasks): who does which task now.

        Returns
        -------
        list of Impairment or None
            One per driver.
        """
        per_task = [self.of(t) for t in tasks]
        out: list[Impairment | None] = []
        for row in np.asarray(active, bool).reshape(len(active), len(tasks)):
            imp = None
            for on, ti in zip(row, per_task, strict=True):
                if on and ti is not None:
                    imp = ti if imp is None else imp.combine(ti)
            out.append(imp if imp is not None and imp.impairs else None)
        return out


def impairment_from_config(value: Any, where: str = "impairment") -> TaskImpairments | None:
    """Read the ``impairment`` entry of a config.

    Parameters
    ----------
    value : None, str, mapping or TaskImpairments
        ``None``/``False``: no impairment (the default everywhere). ``"default"``/``True``:
        :data:`TASK_IMPAIRMENTS`, with :data:`COGNITIVE` for any other task. A mapping with
        the keys of :func:`make_impairment`: that impairment for every task. A mapping of task
        kinds to impairments (each as :func:`make_impairment` reads it; the key ``"other"``
        for the remaining kinds): per task kind.
    where : str, default "impairment"
        Config path used in error messages.

    Returns
    -------
    TaskImpairments or None

    Raises
    ------
    ValueError
        Naming the unknown key or bad value.
    """
    if value is None or value is False:
        return None
    if isinstance(value, TaskImpairments):
        return value
    if value is True or value == "default":
        return TaskImpairments(dict(TASK_IMPAIRMENTS), COGNITIVE)
    if isinstance(value, (str, Impairment)):
        return TaskImpairments({}, make_impairment(value, where))
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be null, 'default', a mapping of impairment keys or a "
                         f"mapping of task kinds, got {value!r}")
    if set(value) <= set(_KEYS):
        return TaskImpairments({}, make_impairment(value, where))
    scalars = sorted(k for k, v in value.items() if k not in _KEYS and not (
        v is None or isinstance(v, (Mapping, str, bool, Impairment))))
    if scalars:
        raise ValueError(f"{where}: unknown key(s) {scalars}; impairment keys are {list(_KEYS)},"
                         " or map task kinds to impairments")
    by_task = {}
    other = None
    for task, spec in value.items():
        if task in _KEYS:
            raise ValueError(f"{where}: mixes impairment keys ({task!r}) with task kinds "
                             f"{sorted(set(value) - set(_KEYS))}")
        imp = make_impairment(spec, f"{where}.{task}")
        if task == "other":
            other = imp
        elif imp is not None:
            by_task[str(task)] = imp
    return TaskImpairments(by_task, other)


__all__ = ["COGNITIVE", "DEFAULT_REACTION_DELAY", "MAX_REACTION_DELAY", "TASK_IMPAIRMENTS",
           "VISUAL_MANUAL", "GlanceModel", "Impairment", "PerceptionNoise",
           "TaskImpairments", "impairment_from_config", "make_impairment"]
