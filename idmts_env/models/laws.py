"""Acceleration laws of IDM, IDM+ and IDMTS: one scalar implementation, compiled once.

Every caller (the NumPy API below, the batch simulators in ``idmts_env.sim``, the highway-env
vehicles) evaluates the same compiled function ``law``, so the law exists exactly once.

Conventions (SI): ``s`` bumper-to-bumper gap to the leader (m), ``v`` own speed (m/s), ``dv`` =
v - v_leader, the approach rate (m/s, > 0 when closing in). ``demand`` is the secondary-task
demand and ``capacity`` the driver's task capacity, both in units of nominal task capacity.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, TypeVar

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

from .params import DriverParams

IDM = 0
"""Kernel id of IDM (Treiber et al. 2000)."""
IDM_PLUS = 1
"""Kernel id of IDM+ (Schakel et al. 2010)."""
IDMTS = 2
"""Kernel id of IDMTS (the paper's Eq. 10, extended with secondary-task demand)."""

MODEL_NAMES: tuple[str, ...] = ("idm", "idm+", "idmts")
"""Canonical model names, indexed by model id."""

MODELS: dict[str, int] = {name: i for i, name in enumerate(MODEL_NAMES)}
"""Model names and the integer ids the compiled kernels use."""

_ALIASES: dict[str, str] = {"idmplus": "idm+", "idm_plus": "idm+", "idm-plus": "idm+"}

FDR = 0
"""Regime id of free driving (the term 1 - (v/v0)^4 is the smallest)."""
CFR = 1
"""Regime id of car following (the term 1 - (s*/s)^2 is the smallest)."""
BAR = 2
"""Regime id of behaviour adaptation (the term 1 - TS^gamma / (1 - delta) is the smallest)."""

REGIME_NAMES: tuple[str, ...] = ("FDR", "CFR", "BAR")
"""Short regime names, indexed by regime id."""

S_MIN = 1e-3
"""Smallest gap (m) the laws evaluate: a gap at or below contact is read as 1 mm, so that a
collision brakes as hard as possible instead of producing inf or NaN."""

_TS_MIN = 1e-300


def model_id(model: str | int) -> int:
    """Integer id of a model.

    Parameters
    ----------
    model : str or int
        ``"idm"``, ``"idm+"`` or ``"idmts"`` (case-insensitive; ``"IDMplus"`` and
        ``"idm_plus"`` are read as ``"idm+"``), or an id 0, 1, 2.

    Returns
    -------
    int
        0 IDM, 1 IDM+, 2 IDMTS.

    Raises
    ------
    ValueError
        For any other name or id, naming the accepted ones.
    """
    if isinstance(model, (int, np.integer)) and not isinstance(model, bool):
        if int(model) in MODELS.values():
            return int(model)
        raise ValueError(f"unknown model id {model!r}; expected one of {sorted(MODELS.values())}")
    key = str(model).strip().lower()
    key = _ALIASES.get(key, key)
    if key not in MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {list(MODELS)}")
    return MODELS[key]


def model_name(model: str | int) -> str:
    """Canonical name (``"idm"``, ``"idm+"`` or ``"idmts"``) of a model name or id.

    Parameters
    ----------
    model : str or int
        Any form ``model_id`` accepts.

    Returns
    -------
    str
        The canonical, lower-case name.
    """
    return MODEL_NAMES[model_id(model)]

_F = TypeVar("_F", bound=Callable[..., Any])


def accepts_model_first(func: _F) -> _F:
    """Let ``func(model, *args)`` mean ``func(*args, model=model)``.

    Every function of ``idmts_env.models`` that depends on the model takes its name first,
    as ``acceleration`` does: ``regime("idm+", s, v, dv, params)``,
    ``equilibrium_speed("idm+", s, params)``. Where the name is left out the model is IDMTS;
    ``model=`` as a keyword works everywhere too. A state argument is never a string, so the
    forms cannot be confused.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if args and isinstance(args[0], str):
            if "model" in kwargs:
                raise TypeError(f"{func.__name__}() got the model twice: {args[0]!r} and "
                                f"model={kwargs['model']!r}")
            return func(*args[1:], model=args[0], **kwargs)
        return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


_LN2 = 0.6931471805599453
_SQRT2 = 1.4142135623730951


@nb.njit(cache=True, inline="always", error_model="numpy")
def _pow_pos(x, y):  # pragma: no cover - compiled
    """x**y for x > 0 from arithmetic and bit operations only (relative error ~1e-14).

    numba without Intel SVML calls scalar libm exp and log, which keeps loops over drivers
    from vectorising (half the speed of this form on the batch kernels). log: x = m 2^e with
    m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh((m-1)/(m+1)) by its series; exp: 2^n e^r with a
    degree-13 Taylor polynomial, r in [-ln2/2, ln2/2]."""
    bits = np.float64(x).view(np.int64)
    e = (bits >> 52) - 1023
    m = np.int64((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000).view(np.float64)
    big = m > _SQRT2
    m = m * 0.5 if big else m
    e = e + 1 if big else e
    u = (m - 1.0) / (m + 1.0)
    u2 = u * u
    s = 1.0 / 21.0
    for c in (19.0, 17.0, 15.0, 13.0, 11.0, 9.0, 7.0, 5.0, 3.0, 1.0):
        s = s * u2 + 1.0 / c
    z = y * (2.0 * u * s + e * _LN2)
    z = min(max(z, -708.0), 709.0)
    n = math.floor(z / _LN2 + 0.5)
    r = z - n * _LN2
    q = 1.0 / 6227020800.0
    for c in (479001600.0, 39916800.0, 3628800.0, 362880.0, 40320.0, 5040.0, 720.0, 120.0,
              24.0, 6.0, 2.0, 1.0, 1.0):
        q = q * r + 1.0 / c
    return q * np.int64((np.int64(n) + 1023) << 52).view(np.float64)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _pow_int(x, n):  # pragma: no cover - compiled
    """x**n for an integer 1 <= n <= 15 by selects on n's bits (vectorises, exact products)."""
    k = np.int64(n)
    x2 = x * x
    x4 = x2 * x2
    r = x if k & 1 else 1.0
    r = r * x2 if k & 2 else r
    r = r * x4 if k & 4 else r
    return r * (x4 * x4) if k & 8 else r


INTEGER_GAMMA_MAX = 15
"""Largest integer gamma served by the exact integer-power path of the kernels."""

IDMTS_INTEGER_GAMMA = 3
"""Kernel id of IDMTS evaluated with an exact integer power of TS (see ``kernel_model_id``)."""


def kernel_model_id(model: str | int, gamma: ArrayLike) -> int:
    """Id the compiled kernels use for ``model`` with these gamma values.

    IDMTS whose gamma values are all integers in [1, ``INTEGER_GAMMA_MAX``] (categorical
    gamma) runs the same law with an exact integer power, ``IDMTS_INTEGER_GAMMA``, about twice
    as fast; every other case is ``model_id``.
    """
    mid = model_id(model)
    if mid == IDMTS:
        g = np.asarray(gamma, dtype=float)
        if g.size and np.all(g == np.round(g)) and np.all((g >= 1) & (g <= INTEGER_GAMMA_MAX)):
            return IDMTS_INTEGER_GAMMA
    return mid


@nb.njit(cache=True, inline="always", error_model="numpy")
def desired_gap_scalar(v, dv, a, b, s0, T):  # pragma: no cover - compiled
    """s* = s0 + max(0, v T + v dv / (2 sqrt(a b))) (m) of one driver, compiled; see
    ``desired_gap``. ``v`` >= 0 (m/s), ``dv = v - v_leader`` (m/s), SI parameters."""
    return s0 + max(v * T + v * dv / (2.0 * math.sqrt(a * b)), 0.0)


FOLLOWING_HEADWAY = 5.0
"""H (s): time headway s / v within which a secondary task competes fully with car following.

Beyond it the task's demand enters task saturation with the weight H v / s, so that it fades
as the leader gets far and vanishes on an empty road (see ``task_saturation_scalar``). A
modelling choice of this package: the paper defines TS for car following only, and no study
measures the headway at which a secondary task stops competing with it."""

FREE_ROAD_EXPONENT = 4
"""The exponent of the free-road term 1 - (v/v0)^4 of every law here (IDM, IDM+, IDMTS), as
Treiber et al. (2000) set it; written out as (r^2)^2 in ``law``."""

FREE_ROAD_SLOWDOWN = 0.1
"""Fraction (dimensionless) by which a driver whose secondary-task demand reaches their task
capacity lowers the free-road speed; proportionally less for less demand, no more for more,
and never by a deceleration above b. A modelling choice of this package, not a measured
constant: Choudhary & Velaga (2017) report mean speed reductions of 2.62 m/s (phone
conversation) and 5.29 m/s (texting), 10-35 % at 15-25 m/s, while the meta-analysis of Caird
et al. (2008) finds little speed compensation. 10 % sits at the low end of the former."""

_FREE_ROAD_TERM = 1.0 - (1.0 - FREE_ROAD_SLOWDOWN) ** FREE_ROAD_EXPONENT
"""psi_1, the free-term reduction at demand = capacity: (1 - psi_1)^(1/4) = 1 -
``FREE_ROAD_SLOWDOWN``; psi = min(b / a, psi_1 min(1, demand / capacity)) < 1."""


@nb.njit(cache=True, inline="always", error_model="numpy")
def task_saturation_scalar(s, v, T, demand, capacity):  # pragma: no cover - compiled
    """TS = (v T / s + demand min(1, H v / s)) / capacity of one driver, compiled.

    ``s`` > 0 (m), ``v`` >= 0 (m/s), ``T`` (s), ``demand`` and ``capacity`` in units of nominal
    task capacity; H is ``FOLLOWING_HEADWAY``. With demand 0 this is the paper's Eq. (3)."""
    ts = v * T / s
    if demand > 0.0:  # a branch the kernels unswitch: no extra division without a task
        ts += demand * min(1.0, FOLLOWING_HEADWAY * v / s)
    return ts / capacity


@nb.njit(cache=True, inline="always", error_model="numpy")
def law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # pragma: no cover
    """Acceleration (m/s2) and regime id of one driver; the single implementation of the laws.

    ``model`` is a kernel id: 0 IDM, 1 IDM+, 2 IDMTS, 3 IDMTS with an integer gamma (see
    ``kernel_model_id``). Arguments are scalars in SI units, named as in
    ``DriverParams``; ``s`` (m), ``v`` (m/s), ``dv = v - v_leader`` (m/s), ``demand`` and
    ``capacity`` in units of nominal task capacity. Returns ``(acceleration (m/s2), regime)``.

    IDM (Treiber et al. 2000): a [1 - (v/v0)^4 - (s*/s)^2]; IDM+ (Schakel et al. 2010, Eq. 4):
    a min[1 - (v/v0)^4, 1 - (s*/s)^2]; IDMTS (Eq. 10 at demand 0) adds the behaviour-adaptation term
    1 - TS^gamma / (1 - delta) with TS from ``task_saturation_scalar``. s* = s0 + max(0,
    v T + v dv / (2 sqrt(a b))) (Eq. 8 with the max; see ``desired_gap``).

    A secondary task (demand > 0) acts on an IDMTS driver in three ways, none of which exists
    at demand 0, where the law is Eq. (10) exactly: its demand enters TS weighted by
    min(1, H v / s); the braking the task adds to the BAR term is floored at b (the paper's
    Eq. 12 concern, here for every delta), adapt = max(adapt_D, min(adapt_0, -b / a)) with
    adapt_D and adapt_0 the term with and without the demand; and the driver lowers the
    free-road speed, a term max(1 - (v/v0)^4 - psi, min(1 - (v/v0)^4, -b / a)) with
    psi = min(b / a, psi_1 min(1, demand / capacity)), psi_1 from ``FREE_ROAD_SLOWDOWN``.
    The law is therefore continuous in demand, never increases with it, and with demand never
    falls below min(-b, its value at demand 0).
    """
    s = max(s, S_MIN)
    v = max(v, 0.0)
    r = v / v0
    r2 = r * r
    free = 1.0 - r2 * r2
    q = desired_gap_scalar(v, dv, a, b, s0, T) / s
    follow = 1.0 - q * q
    if model == IDM:
        return a * (free + follow - 1.0), (CFR if q * q > r2 * r2 else FDR)
    # branch-free selects below, so that compiled loops over drivers vectorise
    reg = CFR if follow < free else FDR
    best = min(free, follow)
    if model >= IDMTS:
        ts = max(task_saturation_scalar(s, v, T, demand, capacity), _TS_MIN)
        power = _pow_int(ts, gamma) if model == IDMTS_INTEGER_GAMMA else _pow_pos(ts, gamma)
        adapt = 1.0 - power / (1.0 - delta)
        if demand > 0.0:  # loop-invariant in the kernels' candidate loops: unswitched there
            ba = b / a
            ts0 = max(v * T / s / capacity, _TS_MIN)  # as task_saturation_scalar rounds it
            p0 = _pow_int(ts0, gamma) if model == IDMTS_INTEGER_GAMMA else _pow_pos(ts0, gamma)
            adapt = max(adapt, min(1.0 - p0 / (1.0 - delta), -ba))
            psi = min(ba, _FREE_ROAD_TERM * min(demand / capacity, 1.0))
            adapt = min(adapt, max(free - psi, min(free, -ba)))
        reg = BAR if adapt < best else reg
        best = min(best, adapt)
    return a * best, reg


@nb.vectorize(
    ["float64(int64, float64, float64, float64, float64, float64, float64, float64, float64,"
     " float64, float64, float64, float64)"],
    cache=True,
)
def law_acceleration(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # noqa: E501
    """``law``'s acceleration (m/s2) element by element (a NumPy ufunc): kernel model ids and
    each driver's parameters as arrays, arguments as in ``law``."""
    return law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity)[0]


@nb.vectorize(
    ["int64(int64, float64, float64, float64, float64, float64, float64, float64, float64,"
     " float64, float64, float64, float64)"],
    cache=True,
)
def _reg_ufunc(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):  # noqa: E501
    return law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity)[1]


@nb.vectorize(["float64(float64, float64, float64, float64, float64, float64)"], cache=True)
def _gap_ufunc(v, dv, a, b, s0, T):  # pragma: no cover - compiled
    return desired_gap_scalar(v, dv, a, b, s0, T)


@nb.vectorize(["float64(float64, float64, float64, float64, float64)"], cache=True)
def _ts_ufunc(s, v, T, demand, capacity):  # pragma: no cover - compiled
    return task_saturation_scalar(s, v, T, demand, capacity)


def _capacity(params: DriverParams, capacity: ArrayLike | None) -> Any:
    if capacity is None:
        return params.capacity
    cap = np.asarray(capacity, dtype=float)
    if np.any(~(cap > 0)) or np.any(~np.isfinite(cap)):
        raise ValueError(f"capacity must be finite and > 0, got {capacity!r}")
    return capacity


def _demand(demand: ArrayLike) -> Any:
    if isinstance(demand, str):
        raise TypeError(f"demand must be a number, got {demand!r}; pass a model name first or "
                        "as model=...")
    d = np.asarray(demand, dtype=float)
    if np.any(~(d >= 0)) or np.any(~np.isfinite(d)):
        raise ValueError(f"demand must be finite and >= 0, got {demand!r}")
    return demand


def _args(model, s, v, dv, p: DriverParams, demand, capacity):
    return (model_id(model), s, v, dv, p.a, p.b, p.s0, p.v0, p.T, p.delta, p.gamma,
            _demand(demand), _capacity(p, capacity))


def acceleration(
    model: str,
    s: ArrayLike,
    v: ArrayLike,
    dv: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
) -> np.ndarray:
    """Acceleration of a driver (Eqs. 4, 6 and 10).

    All inputs and the parameter fields broadcast (NumPy rules).

    Parameters
    ----------
    model : {"idm", "idm+", "idmts"}
        The law.
    s : array_like
        Bumper-to-bumper gap to the leader (m); ``np.inf`` for no leader.
    v : array_like
        Own speed (m/s).
    dv : array_like
        Approach rate ``v - v_leader`` (m/s), > 0 when closing in; 0 for no leader.
    params : DriverParams
        Driver parameters (SI).
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity, >= 0).
    capacity : array_like, optional
        Task capacity (units of nominal task capacity, > 0); ``None`` takes
        ``params.capacity`` (1 by default). Demand 0 with capacity 1 is the paper's Eq. (3).

    Returns
    -------
    numpy.ndarray
        Acceleration (m/s2).
    """
    return law_acceleration(*_args(model, s, v, dv, params, demand, capacity))


@accepts_model_first
def regime(
    s: ArrayLike,
    v: ArrayLike,
    dv: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
    *,
    model: str = "idmts",
) -> np.ndarray:
    """Active regime: the argmin of the terms of Eq. (10).

    Parameters are those of ``acceleration``.

    Returns
    -------
    numpy.ndarray of int
        0 free driving (FDR), 1 car following (CFR), 2 behaviour adaptation (BAR). IDM+ gives
        only 0 and 1; IDM gives 1 where the interaction term outweighs the free-road term.
    """
    return _reg_ufunc(*_args(model, s, v, dv, params, demand, capacity))


def task_saturation(
    s: ArrayLike,
    v: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
) -> np.ndarray:
    """Task saturation TS = (v T / s + demand min(1, H v / s)) / capacity (Eqs. 1-3).

    H is ``FOLLOWING_HEADWAY``: a secondary task's demand counts fully while the time headway
    s / v is at most H and fades as H v / s beyond, so that it vanishes on an empty road. With
    demand 0 (or a headway within H) this is the paper's additive TS (Table 1, Eq. 1).

    Parameters
    ----------
    s : array_like
        Bumper-to-bumper gap (m); gaps below ``S_MIN`` are read as ``S_MIN``.
    v : array_like
        Own speed (m/s).
    params : DriverParams
        Driver parameters; ``T`` (s) and ``capacity`` are used.
    demand : array_like, default 0
        Secondary-task demand (units of nominal task capacity).
    capacity : array_like, optional
        Task capacity; ``None`` takes ``params.capacity``.

    Returns
    -------
    numpy.ndarray
        TS (dimensionless).
    """
    s = np.maximum(np.asarray(s, dtype=float), S_MIN)
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    return _ts_ufunc(s, v, params.T, _demand(demand), _capacity(params, capacity))


def desired_gap(v: ArrayLike, dv: ArrayLike, params: DriverParams) -> np.ndarray:
    """Desired gap s* = s0 + max(0, v T + v dv / (2 sqrt(a b))): Eq. (8) with the max.

    The max keeps a leader that pulls away fast from making s* negative (a spurious hard
    brake); see the model page of the documentation.

    Parameters
    ----------
    v : array_like
        Own speed (m/s).
    dv : array_like
        Approach rate ``v - v_leader`` (m/s).
    params : DriverParams
        Driver parameters; ``a``, ``b`` (m/s2), ``s0`` (m), ``T`` (s) are used.

    Returns
    -------
    numpy.ndarray
        s* (m).
    """
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    return _gap_ufunc(v, dv, params.a, params.b, params.s0, params.T)


def max_admissible_delta(
    s: ArrayLike,
    v: ArrayLike,
    params: DriverParams,
    demand: ArrayLike = 0.0,
    capacity: ArrayLike | None = None,
) -> np.ndarray:
    """Largest delta for which the BAR term stays above -b: corrected Eq. (12).

    delta < 1 - a TS^gamma / (a + b); the paper prints a (1 - TS^gamma) / (a + b).

    Parameters
    ----------
    s, v, params, demand, capacity
        As in ``task_saturation``.

    Returns
    -------
    numpy.ndarray
        The bound (dimensionless); negative where no delta in [0, 1) keeps the term above -b.
    """
    ts = task_saturation(s, v, params, demand, capacity)
    return 1.0 - params.a * ts**params.gamma / (params.a + params.b)
