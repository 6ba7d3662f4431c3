"""Intervals over training seeds: the statistics every RL experiment reports.

A learned policy's figure (return, collisions per episode, ...) is first averaged over the
evaluation episodes of one training seed; the seeds are then the independent replicates, and
the interval is Student's t over them (the seeds' spread is what a reader needs to judge a
difference between policies; Henderson et al. 2018, Agarwal et al. 2021).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats


def t_interval(x: Sequence[float], level: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of the two-sided Student-t interval of the mean.

    Parameters
    ----------
    x : sequence of float
        One value per replicate (training seed or episode); NaNs are dropped.
    level : float, default 0.95
        Coverage (dimensionless, in (0, 1)).

    Returns
    -------
    tuple of float
        Mean and half-width (units of ``x``); the half-width is nan for fewer than two
        values, both are nan for none.

    Raises
    ------
    ValueError
        If ``level`` is not in (0, 1).
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    a = np.asarray(x, float).ravel()
    a = a[~np.isnan(a)]
    if a.size == 0:
        return math.nan, math.nan
    if a.size < 2:
        return float(a.mean()), math.nan
    half = stats.t.ppf(0.5 + level / 2.0, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size)
    return float(a.mean()), float(half)


def format_interval(x: Sequence[float], digits: int = 2, level: float = 0.95) -> str:
    """``"mean ± half"`` of ``t_interval`` (``"mean"`` alone for one value).

    Parameters
    ----------
    x : sequence of float
        One value per replicate.
    digits : int, default 2
        Decimals.
    level : float, default 0.95
        Coverage.

    Returns
    -------
    str
        The formatted interval, ``"n/a"`` when ``x`` holds no number.
    """
    mean, half = t_interval(x, level)
    if math.isnan(mean):
        return "n/a"
    if math.isnan(half):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {half:.{digits}f}"


__all__ = ["format_interval", "t_interval"]
