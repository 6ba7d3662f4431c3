"""Driver parameters of IDM, IDM+ and IDMTS, in SI units, validated on construction."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

KMH = 1.0 / 3.6
"""One km/h in m/s."""

FIELDS: tuple[str, ...] = ("a", "b", "s0", "v0", "T", "delta", "gamma", "capacity")
"""Parameter names in their canonical order."""

IDM_FIELDS: tuple[str, ...] = ("a", "b", "s0", "v0", "T")
"""The parameters IDM and IDM+ use."""

IDMTS_FIELDS: tuple[str, ...] = IDM_FIELDS + ("delta", "gamma")
"""The parameters IDMTS adds to IDM+ (capacity is a driver property, not calibrated)."""

UNITS: dict[str, str] = {
    "a": "m/s2", "b": "m/s2", "s0": "m", "v0": "m/s", "T": "s",
    "delta": "-", "gamma": "-", "capacity": "TC",
}
"""Unit of each field ("-": dimensionless; "TC": units of nominal task capacity)."""

TABLE2_BOUNDS: dict[str, tuple[float, float]] = {
    "a": (0.5, 4.0),
    "b": (0.5, 4.5),
    "s0": (1.0, 10.0),
    "v0": (36.0 * KMH, 120.0 * KMH),
    "T": (0.2, 3.0),
    "delta": (0.0, 0.9),
    "gamma": (1.0, 4.0),
}
"""Calibration bounds of the paper's Table 2, SI (v0 converted from km/h)."""

# (lower, upper, lower inclusive, upper inclusive) of the admissible domain of each field.
_DOMAIN: dict[str, tuple[float, float, bool, bool]] = {
    "a": (0.0, np.inf, False, False),
    "b": (0.0, np.inf, False, False),
    "s0": (0.0, np.inf, True, False),
    "v0": (0.0, np.inf, False, False),
    "T": (0.0, np.inf, False, False),
    "delta": (0.0, 1.0, True, False),
    "gamma": (0.0, np.inf, False, False),
    "capacity": (0.0, np.inf, False, False),
}


def _describe(name: str) -> str:
    lo, hi, lo_in, hi_in = _DOMAIN[name]
    left = "[" if lo_in else "("
    right = "]" if hi_in else ")"
    return f"{left}{lo:g}, {hi:g}{right}"


@dataclass(frozen=True)
class DriverParams:
    """Parameters of one driver, or of a batch of drivers when fields are arrays.

    Fields broadcast against each other: ``DriverParams(a=np.ones(5), ...)`` describes five
    drivers. A value outside its domain raises ``ValueError`` naming the field and the range.

    Parameters
    ----------
    a : array_like
        Maximum acceleration (m/s2), > 0.
    b : array_like
        Comfortable deceleration (m/s2), > 0.
    s0 : array_like
        Minimum (standstill) gap (m), >= 0.
    v0 : array_like
        Desired speed (m/s), > 0; ``from_kmh`` takes km/h.
    T : array_like
        Desired time headway (s), > 0.
    delta : array_like, default 0
        Risk sensitivity of IDMTS (dimensionless), 0 <= delta < 1; higher is more risk-averse.
    gamma : array_like, default 1
        Smoothness exponent of the IDMTS adaptation term (dimensionless), > 0.
    capacity : array_like, default 1
        Task capacity (units of nominal task capacity), > 0.
    """

    a: ArrayLike
    b: ArrayLike
    s0: ArrayLike
    v0: ArrayLike
    T: ArrayLike
    delta: ArrayLike = 0.0
    gamma: ArrayLike = 1.0
    capacity: ArrayLike = 1.0

    def __post_init__(self) -> None:
        for name in FIELDS:
            raw = getattr(self, name)
            try:
                arr = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"DriverParams.{name} must be a number, got {raw!r}") from None
            lo, hi, lo_in, hi_in = _DOMAIN[name]
            bad = ~np.isfinite(arr) | (arr < lo if lo_in else arr <= lo)
            bad |= arr > hi if hi_in else arr >= hi
            if np.any(bad):
                value = arr[bad].flat[0] if arr.ndim else float(arr)
                raise ValueError(
                    f"DriverParams.{name}={value!r} ({UNITS[name]}) is outside the allowed "
                    f"range {_describe(name)}"
                )
            object.__setattr__(self, name, float(arr) if arr.ndim == 0 else arr)
        try:
            np.broadcast_shapes(*(np.shape(getattr(self, n)) for n in FIELDS))
        except ValueError:
            shapes = {n: np.shape(getattr(self, n)) for n in FIELDS}
            raise ValueError(f"DriverParams fields do not broadcast: {shapes}") from None

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_kmh(cls, *, v0_kmh: ArrayLike, **kwargs: Any) -> DriverParams:
        """Build from a desired speed in km/h, as the paper's tables give it.

        Parameters
        ----------
        v0_kmh : array_like
            Desired speed (km/h).
        **kwargs
            The other fields (SI).

        Returns
        -------
        DriverParams
        """
        return cls(v0=np.asarray(v0_kmh, dtype=float) * KMH, **kwargs)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> DriverParams:
        """Build from a mapping of field names to values (SI); ``None`` values take defaults.

        Parameters
        ----------
        values : mapping
            Field -> value.

        Returns
        -------
        DriverParams

        Raises
        ------
        ValueError
            Naming unknown or missing fields.
        """
        unknown = sorted(set(values) - set(FIELDS))
        if unknown:
            raise ValueError(f"unknown DriverParams field(s) {unknown}; expected {list(FIELDS)}")
        missing = [n for n in IDM_FIELDS if n not in values]
        if missing:
            raise ValueError(f"DriverParams is missing field(s) {missing}")
        return cls(**{k: values[k] for k in values if values[k] is not None})

    @classmethod
    def stack(cls, drivers: list[DriverParams]) -> DriverParams:
        """Stack scalar drivers into a batch of shape (len(drivers),).

        Parameters
        ----------
        drivers : list of DriverParams
            Scalar drivers.

        Returns
        -------
        DriverParams
        """
        if not drivers:
            raise ValueError("DriverParams.stack needs at least one driver")
        return cls(**{n: np.array([float(getattr(d, n)) for d in drivers]) for n in FIELDS})

    # -- batch helpers ------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of the fields (``()`` for one driver)."""
        return np.broadcast_shapes(*(np.shape(getattr(self, n)) for n in FIELDS))

    @property
    def size(self) -> int:
        """Number of drivers described."""
        return int(np.prod(self.shape, dtype=int))

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("a single DriverParams has no len()")
        return self.shape[0]

    def broadcast_to(self, shape: tuple[int, ...]) -> DriverParams:
        """All fields as float arrays of ``shape`` (read-only views).

        Parameters
        ----------
        shape : tuple of int
            Target shape, broadcast-compatible with ``shape``.

        Returns
        -------
        DriverParams
        """
        return DriverParams(
            **{n: np.broadcast_to(np.asarray(getattr(self, n), float), shape) for n in FIELDS}
        )

    def arrays(self, shape: tuple[int, ...] | None = None) -> dict[str, np.ndarray]:
        """Contiguous float64 copies of the fields broadcast to ``shape``.

        Parameters
        ----------
        shape : tuple of int, optional
            Target shape; default ``shape``.

        Returns
        -------
        dict of numpy.ndarray
            Field -> array (SI).
        """
        shape = self.shape if shape is None else shape
        return {
            n: np.ascontiguousarray(np.broadcast_to(np.asarray(getattr(self, n), float), shape))
            for n in FIELDS
        }

    def __getitem__(self, index: Any) -> DriverParams:
        b = self.broadcast_to(self.shape)
        return DriverParams(**{n: np.asarray(getattr(b, n))[index] for n in FIELDS})

    def replace(self, **changes: Any) -> DriverParams:
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            Field -> new value (SI).

        Returns
        -------
        DriverParams

        Raises
        ------
        ValueError
            Naming unknown fields or values out of range.
        """
        unknown = sorted(set(changes) - set(FIELDS))
        if unknown:
            raise ValueError(f"unknown DriverParams field(s) {unknown}")
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return DriverParams(**values)

    def to_dict(self) -> dict[str, Any]:
        """Fields as plain floats (scalar drivers) or lists (batches)."""
        return {
            n: (float(v) if np.ndim(v) == 0 else np.asarray(v).tolist())
            for n in FIELDS
            for v in [getattr(self, n)]
        }


PAPER_EXAMPLE = DriverParams(a=1.0, b=1.5, s0=2.0, v0=120.0 * KMH, T=1.2, delta=0.8, gamma=3.0)
"""The parameters of the paper's phase diagrams (Fig. 3, risk-averse driver)."""
