"""What an impaired driver perceives: the one compiled implementation of the impairments.

``perceive`` records the true stimulus (gap, own speed, approach rate) of driver ``i`` at step
``k`` in a ring buffer and returns the perceived one: delayed by ``lag`` steps (linear
interpolation between steps, the Human Driver Model's delayed stimuli), with the HDM's
Ornstein-Uhlenbeck estimation errors, and frozen at the last stimulus seen while the driver
glances away. ``idmts_env.impairment`` documents the model and its defaults;
``PerceptionPlan`` draws the per-step inputs from them; ``follow_leader``, the chain and ring
kernels, SUMO's drivers and the highway-env vehicles all call this function.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba as nb
import numpy as np

from ..impairment import MAX_REACTION_DELAY, Impairment


def history_length(dt: float) -> int:
    """Ring-buffer length that holds ``MAX_REACTION_DELAY`` of stimuli at step ``dt``.

    Parameters
    ----------
    dt : float
        Simulation step (s).

    Returns
    -------
    int
        Number of stored steps.
    """
    return int(math.ceil(MAX_REACTION_DELAY / dt)) + 3


MEM_WIDTH = 6
"""Columns of a driver's perception memory (see ``new_state``); zeros are a fresh driver."""


def new_state(n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Empty perception state of ``n`` drivers.

    Parameters
    ----------
    n : int
        Number of drivers.
    dt : float
        Simulation step (s).

    Returns
    -------
    tuple of numpy.ndarray
        ``hist`` (n, M, 3): the stimulus history; ``mem`` (n, ``MEM_WIDTH``): the last
        perceived stimulus (columns 0-2), the two error processes (columns 3-4) and 1 + the
        step at which they were last read (column 5; 0: never).
    """
    return np.zeros((n, history_length(dt), 3)), np.zeros((n, MEM_WIDTH))


LAG, RHO, GAP_CV, RATE_SD = 0, 1, 2, 3
"""Columns of the per-step perception inputs ``pin`` (``PerceptionPlan.step``): delay in steps,
one-step autocorrelation of the errors, V_s (dimensionless) and sigma_r (1/s)."""


@nb.njit(cache=True, inline="always", error_model="numpy")
def perceive(i, k, s, v, dv, pin, glancing, xi, hist, mem):  # pragma: no cover - compiled
    """Perceived (gap, speed, approach rate) of driver ``i`` at step ``k``.

    Parameters
    ----------
    i, k : int
        Driver index and step number (k counts from 0 for every driver of the state).
    s, v, dv : float
        True gap (m), own speed (m/s) and approach rate v - v_leader (m/s) now.
    pin : numpy.ndarray
        This step's inputs of the drivers, shape (n, 4): reaction delay in steps (>= 0; at
        most the steps recorded so far are used), one-step autocorrelation exp(-dt / tau) of
        the errors (read only while an error scale is > 0; steps since the errors were last
        read decorrelate them by the same factor each), V_s (log-gap error scale,
        dimensionless; 0: none) and sigma_r (error scale of dv / s, 1/s; 0: none).
    glancing : numpy.ndarray of bool
        Whether each driver looks away now (the last perceived stimulus is kept), shape (n,).
    xi : numpy.ndarray
        Standard normal draws driving the gap and rate errors this step, shape (n, 2).
    hist, mem : numpy.ndarray
        Perception state (see ``new_state``), updated in place.

    Returns
    -------
    tuple of float
        Perceived gap (m), speed (m/s) and approach rate (m/s); the true ones when the delay
        is 0, the driver is not glancing and both error scales are 0.
    """
    m_len = hist.shape[1]
    slot = k % m_len
    hist[i, slot, 0] = s
    hist[i, slot, 1] = v
    hist[i, slot, 2] = dv
    lag = min(max(pin[i, LAG], 0.0), float(min(k, m_len - 2)))
    j = int(math.floor(lag))
    beta = lag - j
    a0 = (k - j) % m_len
    ps = hist[i, a0, 0]
    pv = hist[i, a0, 1]
    pdv = hist[i, a0, 2]
    if beta > 0.0:
        a1 = (k - j - 1) % m_len
        ps = (1.0 - beta) * ps + beta * hist[i, a1, 0]
        pv = (1.0 - beta) * pv + beta * hist[i, a1, 1]
        pdv = (1.0 - beta) * pdv + beta * hist[i, a1, 2]
    if pin[i, GAP_CV] > 0.0 or pin[i, RATE_SD] > 0.0:
        # the errors are OU processes that run all the time and are read while a task makes
        # them matter: over the steps since they were last read they decorrelate by rho per
        # step, and at a driver's first noisy step they are drawn from the stationary N(0, 1)
        gap = k + 1.0 - mem[i, 5]
        rho = pin[i, RHO] ** gap if mem[i, 5] > 0.0 and gap >= 1.0 else 0.0
        c = math.sqrt(max(1.0 - rho * rho, 0.0))
        mem[i, 3] = rho * mem[i, 3] + c * xi[i, 0]
        mem[i, 4] = rho * mem[i, 4] + c * xi[i, 1]
        mem[i, 5] = k + 1.0
        true_gap = ps
        if pin[i, GAP_CV] > 0.0:
            ps = ps * math.exp(pin[i, GAP_CV] * mem[i, 3])
        if pin[i, RATE_SD] > 0.0 and math.isfinite(true_gap):
            pdv = pdv + true_gap * pin[i, RATE_SD] * mem[i, 4]  # HDM: scaled by the true gap
    if glancing[i]:
        return mem[i, 0], mem[i, 1], mem[i, 2]
    mem[i, 0] = ps
    mem[i, 1] = pv
    mem[i, 2] = pdv
    return ps, pv, pdv


@nb.njit(cache=True)
def perceive_one(i, k, s, v, dv, pin, glancing, xi, hist, mem):  # pragma: no cover - compiled
    """``perceive`` callable from Python (one driver, one step); same arguments and result."""
    return perceive(i, k, s, v, dv, pin, glancing, xi, hist, mem)


class PerceptionPlan:
    """The per-step impairment inputs of n drivers: delay, glancing, noise draws.

    Keeps each driver's glance state and draws, step by step, what the compiled
    ``idmts_env.sim.perception.perceive`` needs. One instance serves a batch of drivers that
    advance together (a trajectory batch, a ring, one highway-env vehicle).

    Parameters
    ----------
    n : int
        Number of drivers.
    rng : numpy.random.Generator
        Source of the glance durations and noise draws.
    """

    def __init__(self, n: int, rng: np.random.Generator) -> None:
        self.n = int(n)
        self.rng = rng
        self.off_road = np.zeros(self.n, bool)
        self.left = np.zeros(self.n)

    def step(self, impairments: Sequence[Impairment | None], dt: float | np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inputs of one step of length ``dt``.

        Parameters
        ----------
        impairments : sequence of idmts_env.impairment.Impairment or None
            Each driver's impairment now (None: no task, or one that does not impair).
        dt : float or numpy.ndarray
            Step (s), > 0; one per driver or one for all.

        Returns
        -------
        pin : numpy.ndarray
            Shape (n, 4), columns ``LAG`` (delay in steps), ``RHO`` (one-step
            autocorrelation of the errors), ``GAP_CV`` (dimensionless) and ``RATE_SD`` (1/s)
            of ``idmts_env.sim.perception``.
        glancing : numpy.ndarray of bool
            Shape (n,): looking away now.
        xi : numpy.ndarray
            Standard normal draws of the two error processes, shape (n, 2).
        """
        n = self.n
        dts = np.broadcast_to(np.asarray(dt, float), (n,))
        pin = np.zeros((n, 4))
        pin[:, RHO] = 1.0
        xi = self.rng.standard_normal((n, 2))
        for i, imp in enumerate(impairments):
            if imp is None:
                self.off_road[i] = False
                self.left[i] = 0.0
                continue
            h = float(dts[i])
            pin[i, LAG] = imp.reaction_delay / h if h > 0 else 0.0
            if imp.noise is not None:
                pin[i, RHO] = math.exp(-h / imp.noise.correlation_time)
                pin[i, GAP_CV] = imp.noise.gap_cv
                pin[i, RATE_SD] = imp.noise.rate_sd
            if imp.glances is None:
                self.off_road[i] = False
                self.left[i] = 0.0
                continue
            if self.left[i] <= 0.0:  # a task starts with a glance away, then alternates
                self.off_road[i] = not self.off_road[i]
                self.left[i] += float(imp.glances.draw(bool(self.off_road[i]), self.rng))
            self.left[i] -= h
        return pin, self.off_road.copy(), xi
