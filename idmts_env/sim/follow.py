"""A follower simulated behind an observed leader, batched over parameter sets and trajectories.

The compiled kernel runs the time loop outside and the candidates inside: for each time step,
for each trajectory (leader), for each parameter set (contiguous). Calibration evaluates a whole
optimiser population over many leader-follower pairs in one call of ``batch_gap_sse``;
``follow_leader`` records full trajectories. Both use ``idmts_env.models.law`` and
``idmts_env.sim.integrator.ballistic``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from ..impairment import Impairment, make_impairment
from ..models.laws import kernel_model_id, law
from ..models.params import FIELDS, DriverParams
from .integrator import ballistic
from .perception import PerceptionPlan, new_state, perceive

FASTMATH = {"contract", "arcp", "nsz", "afn", "reassoc"}  # no nnan/ninf: inf gaps are legal

CANDIDATE_PAD = 32
"""``batch_gap_sse`` evaluates candidates in blocks of this many (padding with copies of the
last), a multiple of any vector width times unroll of the compiled candidate loop."""


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _follow_row(model, record, k, dt, rear, vl, d, o, x, v, A, B, S0, V0, TT, DL, GM, CAP,
                sse, min_gap, X, V, G, ACC, REG):  # pragma: no cover - compiled
    """One step of every candidate behind one leader (1-D contiguous rows: vectorises);
    with ``record`` (a constant at each call site) also the state at step ``k``."""
    for j in range(A.shape[0]):
        gap = rear - x[j]
        acc, reg = law(model, gap, v[j], v[j] - vl, A[j], B[j], S0[j], V0[j], TT[j], DL[j],
                       GM[j], d, CAP[j])
        e = gap - o
        sse[j] += e * e
        min_gap[j] = min(min_gap[j], gap)
        if record:
            X[k, j] = x[j]
            V[k, j] = v[j]
            G[k, j] = gap
            ACC[k, j] = acc
            REG[k, j] = reg
        x[j], v[j] = ballistic(x[j], v[j], acc, dt)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _follow_step(model, p, k, dt, rear, vl, d, o, x, v, A, B, S0, V0, TT, DL, GM, CAP,
                 record, X, V, G, ACC, REG, sse, min_gap):  # pragma: no cover - compiled
    if record:
        _follow_row(model, True, k, dt, rear, vl, d, o, x[p], v[p], A[p], B[p], S0[p], V0[p],
                    TT[p], DL[p], GM[p], CAP[p], sse[p], min_gap[p], X[p], V[p], G[p], ACC[p],
                    REG[p])
    else:
        _follow_row(model, False, k, dt, rear, vl, d, o, x[p], v[p], A[p], B[p], S0[p], V0[p],
                    TT[p], DL[p], GM[p], CAP[p], sse[p], min_gap[p], X[p], V[p], G[p], ACC[p],
                    REG[p])


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _follow_kernel(model, t, lx, lv, ll, dem, obs, k0, k1, x0, v0,
                   A, B, S0, V0, TT, DL, GM, CAP,
                   record, X, V, G, ACC, REG, sse, min_gap):  # pragma: no cover - compiled
    P = A.shape[0]
    x = x0.copy()
    v = v0.copy()
    for k in range(k0.min(), k1.max()):
        for p in range(P):
            if k < k0[p] or k >= k1[p]:
                continue
            dt = 0.0 if k + 1 >= k1[p] else t[p, k + 1] - t[p, k]
            rear = lx[p, k] - ll[p]
            # the model id is made a constant of each copy of the inner loop
            if model == 0:
                _follow_step(0, p, k, dt, rear, lv[p, k], dem[p, k], obs[p, k], x, v, A, B, S0,
                             V0, TT, DL, GM, CAP, record, X, V, G, ACC, REG, sse, min_gap)
            elif model == 1:
                _follow_step(1, p, k, dt, rear, lv[p, k], dem[p, k], obs[p, k], x, v, A, B, S0,
                             V0, TT, DL, GM, CAP, record, X, V, G, ACC, REG, sse, min_gap)
            elif model == 2:
                _follow_step(2, p, k, dt, rear, lv[p, k], dem[p, k], obs[p, k], x, v, A, B, S0,
                             V0, TT, DL, GM, CAP, record, X, V, G, ACC, REG, sse, min_gap)
            else:
                _follow_step(3, p, k, dt, rear, lv[p, k], dem[p, k], obs[p, k], x, v, A, B, S0,
                             V0, TT, DL, GM, CAP, record, X, V, G, ACC, REG, sse, min_gap)


@nb.njit(cache=True, error_model="numpy")
def _follow_impaired_kernel(model, t, lx, lv, ll, dem, n, x0, v0, A, B, S0, V0, TT, DL, GM, CAP,
                            pin, glance, xi, hist, mem,
                            X, V, G, ACC, REG):  # pragma: no cover - compiled
    """Followers acting on perceived stimuli (``perceive``); layout of ``_follow_kernel``
    with records (P, N, K); the perception inputs, (P, N, ...), are shared by a trajectory's
    parameter sets (driver i = p K + j has its own perception state)."""
    P, K = A.shape
    wpin = np.zeros((P * K, 4))
    wglance = np.zeros(P * K, np.bool_)
    wxi = np.zeros((P * K, 2))
    for p in range(P):
        for j in range(K):
            i = p * K + j
            x = x0[p, j]
            v = v0[p, j]
            for k in range(n[p]):
                gap = lx[p, k] - ll[p] - x
                for c in range(4):
                    wpin[i, c] = pin[p, k, c]
                wglance[i] = glance[p, k]
                wxi[i, 0] = xi[p, k, 0]
                wxi[i, 1] = xi[p, k, 1]
                ps, pv, pdv = perceive(i, k, gap, v, v - lv[p, k], wpin, wglance, wxi, hist, mem)
                acc, reg = law(model, ps, pv, pdv, A[p, j], B[p, j], S0[p, j], V0[p, j],
                               TT[p, j], DL[p, j], GM[p, j], dem[p, k], CAP[p, j])
                X[p, k, j] = x
                V[p, k, j] = v
                G[p, k, j] = gap
                ACC[p, k, j] = acc
                REG[p, k, j] = reg
                if k + 1 < n[p]:
                    x, v = ballistic(x, v, acc, t[p, k + 1] - t[p, k])


def _perception_inputs(impairment: Impairment, active: np.ndarray, t: np.ndarray, n: np.ndarray,
                       rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Per-step inputs of ``perceive`` for P trajectories: pin (P, N, 4), glance (P, N),
    xi (P, N, 2)."""

    P, N = active.shape
    plan = PerceptionPlan(P, rng)
    pin, glance, xi = np.zeros((P, N, 4)), np.zeros((P, N), bool), np.zeros((P, N, 2))
    # the history is spaced by the steps before each sample: backward differences
    dt = np.diff(t, axis=1, prepend=2 * t[:, :1] - t[:, 1:2]) if N > 1 else np.ones((P, 1))
    dt = np.where(np.isfinite(dt) & (dt > 0), dt, 1.0)
    for k in range(int(n.max())):
        pin[:, k], glance[:, k], xi[:, k] = plan.step(
            [impairment if active[p, k] else None for p in range(P)], dt[:, k])
    return pin, glance, xi


def _call_kernel(*args: Any) -> None:
    """Run the kernel with every array C-contiguous and writable, so that all callers share one
    compiled signature (numba types read-only views, e.g. from ``np.broadcast_to``, apart)."""
    _follow_kernel(*(np.require(a, requirements=("C", "W")) if isinstance(a, np.ndarray) else a
                     for a in args))


def _as_pk(values: Any, P: int, K: int, per_trajectory: bool = False) -> np.ndarray:
    """Broadcast to (P, K); a 1-D array is read per candidate (K,), or per trajectory (P,)
    when ``per_trajectory``."""
    arr = np.asarray(values, dtype=float)
    if per_trajectory and arr.ndim == 1:
        arr = arr[:, None]
    return np.ascontiguousarray(np.broadcast_to(arr, (P, K)), dtype=float)


def _time_arrays(t, leader_x, leader_v, demand, obs):
    lx = np.ascontiguousarray(np.atleast_2d(np.asarray(leader_x, float)))
    P, N = lx.shape
    lv = np.ascontiguousarray(np.broadcast_to(np.asarray(leader_v, float), (P, N)))
    tt = np.ascontiguousarray(np.broadcast_to(np.asarray(t, float), (P, N)))
    dem = np.ascontiguousarray(np.broadcast_to(np.asarray(demand, float), (P, N)))
    ob = np.zeros((P, N)) if obs is None else np.ascontiguousarray(
        np.broadcast_to(np.asarray(obs, float), (P, N)))
    return tt, lx, lv, dem, ob


def batch_gap_sse(
    model: str,
    params: dict[str, np.ndarray] | DriverParams,
    t: np.ndarray,
    leader_x: np.ndarray,
    leader_v: np.ndarray,
    leader_length: ArrayLike,
    obs_gap: np.ndarray,
    x0: ArrayLike,
    v0: ArrayLike,
    start: ArrayLike = 0,
    stop: ArrayLike | None = None,
    demand: ArrayLike = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sum of squared gap errors of K parameter sets on each of P trajectories (Eqs. 40-43).

    The calibration objective: all candidates and all trajectories in one compiled call.

    Parameters
    ----------
    model : {"idm", "idm+", "idmts"}
        The law.
    params : DriverParams or dict of numpy.ndarray
        Fields of shape (P, K), or (K,) for the same K candidates on every trajectory (SI).
    t : numpy.ndarray
        Times (s), shape (P, N), padded; only ``start <= k < stop`` is read.
    leader_x : numpy.ndarray
        Leader front position (m), shape (P, N).
    leader_v : numpy.ndarray
        Leader speed (m/s), shape (P, N).
    leader_length : array_like
        Leader length (m), shape (P,).
    obs_gap : numpy.ndarray
        Observed bumper-to-bumper gap (m), shape (P, N).
    x0, v0 : array_like
        Follower front position (m) and speed (m/s) at ``start``, shape (P,) or (P, K).
    start, stop : array_like, optional
        First and one-past-last sample of each trajectory's window, shape (P,); default the
        whole padded length.
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity), broadcast to (P, N).

    Returns
    -------
    sse : numpy.ndarray
        Sum of squared gap errors (m2), shape (P, K).
    n : numpy.ndarray
        Samples per trajectory, shape (P,): RMSE = sqrt(sse / n).
    min_gap : numpy.ndarray
        Smallest simulated gap (m), shape (P, K); <= 0 means a collision.

    Raises
    ------
    ValueError
        Unless 0 <= start < stop <= N for every trajectory.
    """
    tt, lx, lv, dem, ob = _time_arrays(t, leader_x, leader_v, demand, obs_gap)
    P, N = lx.shape
    pa = params.arrays() if isinstance(params, DriverParams) else params
    shape = np.broadcast_shapes(*(np.shape(pa[n]) for n in FIELDS if n in pa))
    K = shape[-1] if shape else 1
    cols = {n: _as_pk(pa.get(n, DriverParams.__dataclass_fields__[n].default), P, K)
            for n in FIELDS}
    k0 = np.ascontiguousarray(np.broadcast_to(np.asarray(start, np.int64), (P,)))
    k1 = np.ascontiguousarray(np.broadcast_to(
        np.asarray(N if stop is None else stop, np.int64), (P,)))
    if np.any(k1 <= k0) or np.any(k0 < 0) or np.any(k1 > N):
        raise ValueError("need 0 <= start < stop <= N for every trajectory")
    # every candidate goes through the vectorised body of the candidate loop, never its scalar
    # remainder (whose rounding may differ under fast-math): a candidate's SSE is then the
    # same whatever the batch it is evaluated in
    Kp = -(-K // CANDIDATE_PAD) * CANDIDATE_PAD

    def pad(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.pad(a, ((0, 0), (0, Kp - K)), mode="edge"))

    cols = {n: pad(c) for n, c in cols.items()}
    sse = np.zeros((P, Kp))
    mg = np.full((P, Kp), np.inf)
    empty = np.empty((P, 0, 0))
    _call_kernel(kernel_model_id(model, cols["gamma"]), tt, lx, lv,
                   np.ascontiguousarray(np.broadcast_to(np.asarray(leader_length, float), (P,))),
                   dem, ob, k0, k1, pad(_as_pk(x0, P, K, True)), pad(_as_pk(v0, P, K, True)),
                   cols["a"], cols["b"], cols["s0"], cols["v0"], cols["T"], cols["delta"],
                   cols["gamma"], cols["capacity"], False, empty, empty, empty, empty,
                   np.empty((P, 0, 0), np.int64), sse, mg)
    return sse[:, :K].copy(), (k1 - k0).astype(float), mg[:, :K].copy()


@dataclass(frozen=True)
class Trajectory:
    """Simulated followers; arrays have the batch shape followed by time (padding NaN, -1).

    Attributes
    ----------
    t : numpy.ndarray
        Time (s).
    x : numpy.ndarray
        Front position (m).
    v : numpy.ndarray
        Speed (m/s).
    gap : numpy.ndarray
        Bumper-to-bumper gap to the leader (m).
    acc : numpy.ndarray
        Acceleration applied over [t_k, t_k+1] (m/s2).
    regime : numpy.ndarray
        0 FDR, 1 CFR, 2 BAR (-1 in padding).
    collided : numpy.ndarray
        Batch shape: whether the gap reached 0 at some step.
    first_collision : numpy.ndarray
        Index of the first step with gap <= 0, -1 if none.
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    gap: np.ndarray
    acc: np.ndarray
    regime: np.ndarray
    collided: np.ndarray
    first_collision: np.ndarray

    def rmse(self, obs_gap: np.ndarray) -> np.ndarray:
        """RMSE of the simulated gap against ``obs_gap`` over the valid samples (Eq. 43).

        Parameters
        ----------
        obs_gap : numpy.ndarray
            Observed gap (m), broadcastable to ``gap``.

        Returns
        -------
        numpy.ndarray
            RMSE (m), batch shape.
        """
        err = self.gap - np.asarray(obs_gap, float)
        return np.sqrt(np.nanmean(err**2, axis=-1))


def follow_leader(
    model: str,
    params: DriverParams,
    t: ArrayLike,
    leader_x: ArrayLike,
    leader_v: ArrayLike,
    leader_length: ArrayLike,
    x0: ArrayLike,
    v0: ArrayLike,
    demand: ArrayLike = 0.0,
    n_steps: ArrayLike | None = None,
    impairment: Impairment | Mapping[str, Any] | str | None = None,
    impaired: ArrayLike | None = None,
    seed: int | np.random.Generator | None = 0,
) -> Trajectory:
    """Simulate followers behind observed leaders (the one ballistic scheme, v >= 0).

    The states at t_k drive the step to t_k+1; the step size is t[k+1] - t[k] (0.1 s for
    NGSIM). ``params`` fields broadcast with the trajectory batch shape T: fields of shape (K,)
    with one leader give one row per parameter set, fields of shape (K, 1) with P leaders give
    (K, P).

    Parameters
    ----------
    model : {"idm", "idm+", "idmts"}
        The law.
    params : DriverParams
        Driver parameters (SI).
    t : array_like
        Times (s), shape (*T, N); T is ``()`` for one leader.
    leader_x : array_like
        Leader front position (m), shape (*T, N); trailing NaN mark padding.
    leader_v : array_like
        Leader speed (m/s), shape (*T, N).
    leader_length : array_like
        Leader length (m), shape T.
    x0 : array_like
        Follower front position at t[0] (m), broadcast to the batch shape.
    v0 : array_like
        Follower speed at t[0] (m/s), >= 0, broadcast to the batch shape.
    demand : array_like, default 0
        Secondary-task demand over time (units of nominal task capacity), shape (*T, N).
    n_steps : array_like, optional
        Valid samples of each padded trajectory, shape T.
    impairment : Impairment, mapping or str, optional
        How the secondary task impairs the drivers while it lasts (``idmts_env.impairment``;
        a mapping or task kind as ``make_impairment`` reads it). None (default): the drivers
        perceive the true stimulus.
    impaired : array_like of bool, optional
        When the impairment acts, shape (*T, N); default wherever ``demand`` > 0.
    seed : int or numpy.random.Generator, optional
        Source of the glance durations and perception errors, drawn per trajectory and shared
        by its parameter sets (common random numbers).

    Returns
    -------
    Trajectory
        Arrays of the batch shape followed by N.

    Raises
    ------
    ValueError
        For a trajectory without a valid sample, or a non-finite or negative initial state.
    """
    lx = np.asarray(leader_x, float)
    tshape = lx.shape[:-1]
    N = lx.shape[-1]
    P = int(np.prod(tshape, dtype=int))
    lx2 = lx.reshape(P, N)
    if n_steps is None:
        valid = ~np.isnan(lx2)
        n = np.where(valid.all(axis=1), N, np.argmin(valid, axis=1))
    else:
        n = np.broadcast_to(np.asarray(n_steps, np.int64), tshape).reshape(P)
    if np.any(n < 1):
        raise ValueError("every trajectory needs at least one valid sample")
    batch = np.broadcast_shapes(params.shape, tshape)
    B = int(np.prod(batch, dtype=int))
    traj = np.broadcast_to(np.arange(P).reshape(tshape), batch).reshape(B)
    order = np.argsort(traj, kind="stable")
    K = B // P
    pa = params.arrays(batch)
    cols = {f: np.ascontiguousarray(pa[f].reshape(B)[order].reshape(P, K)) for f in FIELDS}
    x0b = np.broadcast_to(np.asarray(x0, float), batch).reshape(B)[order].reshape(P, K)
    v0b = np.broadcast_to(np.asarray(v0, float), batch).reshape(B)[order].reshape(P, K)
    tt, lxc, lvc, dem, ob = _time_arrays(
        np.broadcast_to(np.asarray(t, float), tshape + (N,)).reshape(P, N), lx2,
        np.broadcast_to(np.asarray(leader_v, float), tshape + (N,)).reshape(P, N),
        np.broadcast_to(np.asarray(demand, float), tshape + (N,)).reshape(P, N), None)
    if np.any(~np.isfinite(x0b)) or np.any(~np.isfinite(v0b)) or np.any(v0b < 0):
        raise ValueError("x0 must be finite and v0 finite and >= 0")
    # recorded as (P, N, K): contiguous stores in the candidate loop
    X, V, G, ACC = (np.full((P, N, K), np.nan) for _ in range(4))
    REG = np.full((P, N, K), -1, np.int64)
    sse = np.zeros((P, K))
    mg = np.full((P, K), np.inf)
    ll = np.ascontiguousarray(np.broadcast_to(np.asarray(leader_length, float), tshape).reshape(P))
    imp = make_impairment(impairment, "impairment")
    if imp is not None and imp.impairs:
        on = dem > 0 if impaired is None else np.broadcast_to(
            np.asarray(impaired, bool), tshape + (N,)).reshape(P, N)
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        steps = _perception_inputs(imp, on, tt, n, rng)
        state = new_state(P * K, float(np.nanmin(np.diff(tt, axis=1))) if N > 1 else 0.1)
        args = (kernel_model_id(model, cols["gamma"]), tt, lxc, np.nan_to_num(lvc), ll, dem,
                n.astype(np.int64), np.ascontiguousarray(x0b), np.ascontiguousarray(v0b),
                *(cols[f] for f in FIELDS), *steps, *state, X, V, G, ACC, REG)
        _follow_impaired_kernel(*(np.require(a, requirements=("C", "W"))
                                  if isinstance(a, np.ndarray) else a for a in args))
    else:
            _call_kernel(kernel_model_id(model, cols["gamma"]), tt, lxc, np.nan_to_num(lvc), ll,
                     dem, ob,
                     np.zeros(P, np.int64), n.astype(np.int64), np.ascontiguousarray(x0b),
                     np.ascontiguousarray(v0b), cols["a"], cols["b"], cols["s0"], cols["v0"],
                     cols["T"], cols["delta"], cols["gamma"], cols["capacity"],
                     True, X, V, G, ACC, REG, sse, mg)
    inv = np.empty_like(order)
    inv[order] = np.arange(B)

    def back(arr: np.ndarray) -> np.ndarray:
        return arr.transpose(0, 2, 1).reshape(B, N)[inv].reshape(batch + (N,))

    g = back(G)
    hit = np.nan_to_num(g, nan=1.0) <= 0.0
    collided = hit.any(axis=-1)
    first = np.where(collided, np.argmax(hit, axis=-1), -1)
    t_out = np.broadcast_to(np.asarray(t, float), tshape + (N,))
    return Trajectory(t=t_out, x=back(X), v=back(V), gap=g, acc=back(ACC), regime=back(REG),
                      collided=collided, first_collision=first)
