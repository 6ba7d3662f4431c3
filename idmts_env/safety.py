"""Surrogate safety measures defined once, for every simulator: hard braking, TTC, regimes.

The highway-env scenes (``idmts_env.traffic.SafetyMetrics``) and SUMO
(``idmts_env.sumo.control``) count hard-braking events, the minimum time-to-collision and the
regime shares with these definitions; the compiled envs (``idmts/platoon-v1``,
``idmts/workload-v1``) follow them in their kernels, checked by their tests.
"""

from __future__ import annotations

import math
from collections.abc import Hashable

import numpy as np
from numpy.typing import ArrayLike

from .models import REGIME_NAMES

HARD_BRAKING = -3.0
"""Default threshold of a hard-braking event (m/s2): an applied acceleration below it."""

SHARE_KEYS: tuple[str, ...] = tuple(f"share_{name.lower()}" for name in REGIME_NAMES)
"""Keys of the regime shares, in regime-id order (``share_fdr``, ``share_cfr``,
``share_bar``)."""


class HardBrakingEvents:
    """Counts hard-braking events: one per onset of a vehicle's acceleration below a threshold.

    A vehicle that keeps braking hard over several frames makes one event; it makes another
    after a frame at or above the threshold.

    Parameters
    ----------
    threshold : float
        Acceleration threshold (m/s2, <= 0).

    Examples
    --------
    >>> ev = HardBrakingEvents(-3.0)
    >>> [ev.update("a", acc) for acc in (-1.0, -4.0, -5.0, -2.0, -3.5)]
    [False, True, False, False, True]
    >>> ev.events
    2
    """

    def __init__(self, threshold: float = HARD_BRAKING) -> None:
        self.threshold = float(threshold)
        self.events = 0
        self._braking: set[Hashable] = set()

    def update(self, key: Hashable, acc: float, counts: bool = True) -> bool:
        """Account for one vehicle's applied acceleration in a frame.

        Parameters
        ----------
        key : hashable
            The vehicle.
        acc : float
            Its applied acceleration (m/s2).
        counts : bool
            False for a frame that cannot brake hard (a crashed vehicle): it ends an event.

        Returns
        -------
        bool
            Whether an event starts in this frame.
        """
        if counts and acc < self.threshold:
            if key in self._braking:
                return False
            self._braking.add(key)
            self.events += 1
            return True
        self._braking.discard(key)
        return False

    def forget(self, key: Hashable) -> None:
        """Drop a vehicle that left the simulation.

        Parameters
        ----------
        key : hashable
            The vehicle.
        """
        self._braking.discard(key)


def min_time_to_collision(gap: ArrayLike, closing_speed: ArrayLike) -> float:
    """The smallest time-to-collision of followers closing in on their leaders.

    Parameters
    ----------
    gap : array_like
        Bumper-to-bumper gaps (m).
    closing_speed : array_like
        Follower speed minus leader speed (m/s); pairs not closing in (<= 0) have none.

    Returns
    -------
    float
        min(gap / closing_speed) over the closing pairs (s), negative gaps counted as 0; inf
        when none closes in.

    Examples
    --------
    >>> min_time_to_collision([10.0, 4.0, 30.0], [2.0, -1.0, 10.0])
    3.0
    """
    s = np.asarray(gap, dtype=float)
    dv = np.asarray(closing_speed, dtype=float)
    closing = dv > 1e-9
    if not np.any(closing):
        return math.inf
    return float(np.min(np.maximum(s[closing], 0.0) / dv[closing]))


def regime_shares(counts: ArrayLike) -> dict[str, float]:
    """Shares of the regimes from their counts (all 0 without any count).

    Parameters
    ----------
    counts : array_like
        Vehicle-frames per regime, in regime-id order.

    Returns
    -------
    dict of str to float
        ``SHARE_KEYS`` -> share (dimensionless).

    Examples
    --------
    >>> regime_shares([3, 1, 0])
    {'share_fdr': 0.75, 'share_cfr': 0.25, 'share_bar': 0.0}
    """
    c = np.asarray(counts, dtype=float)
    tot = float(c.sum())
    return {key: float(c[r] / tot) if tot else 0.0 for r, key in enumerate(SHARE_KEYS)}


__all__ = ["HARD_BRAKING", "SHARE_KEYS", "HardBrakingEvents", "min_time_to_collision",
           "regime_shares"]
