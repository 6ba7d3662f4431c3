"""Single-lane chains of N vehicles: a ring road (Sugiyama-style) or an open platoon behind a
prescribed head vehicle; per-vehicle parameters, task demand and optional acceleration override.

Vehicles are ordered front to back: vehicle i follows vehicle i-1. On a ring of length L,
vehicle 0 follows vehicle N-1 one lap ahead (positions are kept unwrapped). In a platoon,
vehicle 0 follows the head trajectory. Same law and integrator as everywhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from ..models.laws import law, model_id
from ..models.params import FIELDS, DriverParams
from .follow import FASTMATH
from .integrator import ballistic


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def chain_step(model, x, v, length, ring_length, head_rear, head_v, dem, override, dt,
               A, B, S0, V0, TT, DL, GM, CAP, acc_out, reg_out, gap_out):  # pragma: no cover
    """Advance every vehicle of the chain by ``dt`` in place (x, v updated).

    ``ring_length > 0``: ring road; else the chain is a platoon whose vehicle 0 follows a head
    with rear position ``head_rear`` and speed ``head_v``. ``override[i]`` (m/s2), when not NaN,
    replaces vehicle i's acceleration (an automated or agent-driven vehicle). The gaps and
    accelerations at the start of the step are written to ``gap_out`` and ``acc_out``."""
    n = x.shape[0]
    for i in range(n):
        if i == 0:
            if ring_length > 0.0:
                rear = x[n - 1] + ring_length - length[n - 1]
                vl = v[n - 1]
            else:
                rear = head_rear
                vl = head_v
        else:
            rear = x[i - 1] - length[i - 1]
            vl = v[i - 1]
        gap = rear - x[i]
        acc, reg = law(model, gap, v[i], v[i] - vl, A[i], B[i], S0[i], V0[i], TT[i], DL[i],
                       GM[i], dem[i], CAP[i])
        if not np.isnan(override[i]):
            acc = override[i]
        acc_out[i] = acc
        reg_out[i] = reg
        gap_out[i] = gap
    for i in range(n):
        x[i], v[i] = ballistic(x[i], v[i], acc_out[i], dt)


@dataclass
class ChainState:
    """Mutable state of a chain: front positions ``x`` (m, unwrapped), speeds ``v`` (m/s),
    vehicle ``length`` (m), and the ``gap`` (m), ``acc`` (m/s2) and ``regime`` of the last step."""

    x: np.ndarray
    v: np.ndarray
    length: np.ndarray
    gap: np.ndarray
    acc: np.ndarray
    regime: np.ndarray


class Chain:
    """N vehicles of one model on a ring road (``ring_length`` m) or behind a head vehicle.

    ``params`` fields broadcast to (N,). Use :meth:`step` for interactive use (environments)
    and :func:`simulate_ring` / :func:`simulate_platoon` for whole runs."""

    def __init__(self, model: str, params: DriverParams, x: Any, v: Any,
                 length: Any = 5.0, ring_length: float = 0.0) -> None:
        x = np.array(x, dtype=float)
        n = x.shape[0]
        self.model = model_id(model)
        self.n = n
        self.ring_length = float(ring_length)
        self.set_params(params)
        vv = np.array(np.broadcast_to(np.asarray(v, float), (n,)))
        if np.any(~np.isfinite(x)) or np.any(~np.isfinite(vv)) or np.any(vv < 0):
            raise ValueError("positions must be finite and speeds finite and >= 0")
        if n > 1 and np.any(np.diff(x) >= 0):
            raise ValueError("vehicles must be ordered front to back (x strictly decreasing)")
        self.state = ChainState(x=x, v=vv, length=np.array(np.broadcast_to(length, (n,)), float),
                                gap=np.zeros(n), acc=np.zeros(n), regime=np.zeros(n, np.int64))
        self._nan = np.full(n, np.nan)

    def set_params(self, params: DriverParams) -> None:
        """Replace the drivers' parameters (fields broadcast to (N,))."""
        self.params = params
        self._cols = params.arrays((self.n,))

    def step(self, dt: float, demand: Any = 0.0, override: Any = None,
             head_rear: float = np.inf, head_v: float = 0.0) -> ChainState:
        """Advance by ``dt`` (s); ``demand`` per vehicle, ``override`` accelerations (NaN: none)."""
        c = self._cols
        s = self.state
        dem = np.ascontiguousarray(np.broadcast_to(np.asarray(demand, float), (self.n,)))
        ov = self._nan if override is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(override, float), (self.n,)))
        chain_step(self.model, s.x, s.v, s.length, self.ring_length, float(head_rear),
                   float(head_v), dem, ov, float(dt), c["a"], c["b"], c["s0"], c["v0"], c["T"],
                   c["delta"], c["gamma"], c["capacity"], s.acc, s.regime, s.gap)
        return s


@dataclass(frozen=True)
class ChainRun:
    """Recorded chain run: arrays of shape (n_steps + 1, N) (``gap``, ``acc``, ``regime`` of the
    last row are those at the final state)."""

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    gap: np.ndarray
    acc: np.ndarray
    regime: np.ndarray

    @property
    def collided(self) -> bool:
        """Whether any gap reached zero."""
        return bool(np.any(self.gap <= 0.0))


def _run(chain: Chain, dt: float, n_steps: int, demand, head) -> ChainRun:
    n = chain.n
    X = np.empty((n_steps + 1, n))
    V = np.empty_like(X)
    G = np.empty_like(X)
    A = np.empty_like(X)
    R = np.empty((n_steps + 1, n), np.int64)
    dem = np.broadcast_to(np.asarray(demand, float), (n_steps + 1, n))
    for k in range(n_steps + 1):
        X[k] = chain.state.x
        V[k] = chain.state.v
        hr, hv = head(k)
        st = chain.step(dt if k < n_steps else 0.0, dem[k], head_rear=hr, head_v=hv)
        G[k], A[k], R[k] = st.gap, st.acc, st.regime
    return ChainRun(t=np.arange(n_steps + 1) * dt, x=X, v=V, gap=G, acc=A, regime=R)


def simulate_ring(model: str, params: DriverParams, ring_length: float, x0: Any, v0: Any,
                  dt: float = 0.1, n_steps: int = 1000, length: Any = 5.0,
                  demand: Any = 0.0) -> ChainRun:
    """Simulate N vehicles on a ring road of ``ring_length`` (m) for ``n_steps`` of ``dt`` (s).

    ``x0`` front positions, strictly decreasing within one lap; ``demand`` of shape (N,) or
    (n_steps + 1, N)."""
    chain = Chain(model, params, x0, v0, length, ring_length)
    return _run(chain, dt, n_steps, demand, lambda k: (np.inf, 0.0))


def simulate_platoon(model: str, params: DriverParams, head_x: Any, head_v: Any,
                     head_length: float, x0: Any, v0: Any, dt: float = 0.1,
                     length: Any = 5.0, demand: Any = 0.0) -> ChainRun:
    """Simulate N followers behind a head vehicle whose front position ``head_x`` and speed
    ``head_v`` are given at every step (shape (n_steps + 1,))."""
    hx = np.asarray(head_x, float)
    hv = np.asarray(head_v, float)
    chain = Chain(model, params, x0, v0, length, 0.0)
    return _run(chain, dt, hx.shape[0] - 1, demand,
                lambda k: (hx[k] - head_length, hv[k]))


def uniform_ring(n: int, ring_length: float, speed: float = 0.0, length: float = 5.0,
                 jitter: float = 0.0, rng: np.random.Generator | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Evenly spaced start positions (front to back) and speeds on a ring; optional position
    ``jitter`` (m, uniform) as the small perturbation of ring experiments."""
    x = ring_length - ring_length * np.arange(n) / n
    if jitter:
        rng = rng or np.random.default_rng(0)
        x = x + rng.uniform(-jitter, jitter, n)
    if np.any(np.diff(x) >= 0):
        raise ValueError("jitter too large for the spacing")
    return x, np.full(n, float(speed))


__all__ = ["FIELDS", "Chain", "ChainRun", "ChainState", "chain_step", "simulate_platoon",
           "simulate_ring", "uniform_ring"]
