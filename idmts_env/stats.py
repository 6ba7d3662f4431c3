"""Intervals the package reports: Student's t over independent replicates, a crossed design's
(training seeds x evaluation units), Wilson's for a proportion, order statistics for a median.

The RL experiments' convention: a learned policy's figure (return, collisions per episode,
...) is first averaged over the evaluation episodes of one training seed; the seeds are then
the independent replicates, and the interval is Student's t over them (the seeds' spread is
what a reader needs to judge a difference between policies; Henderson et al. 2018, Agarwal
et al. 2021).

``scipy.stats`` is imported inside the functions that use it: it takes about 0.4 s to import,
and the drivers' modules (``idmts_env.distraction``) import this one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def lognormal_params(mean: float, sd: float) -> tuple[float, float]:
    """(mu, sigma) of the lognormal distribution with the given mean and standard deviation.

    sigma^2 = ln(1 + (sd / mean)^2) and mu = ln(mean) - sigma^2 / 2, so that
    exp(mu + sigma^2 / 2) = mean and the variance is sd^2.

    Parameters
    ----------
    mean : float
        Mean (> 0, any unit).
    sd : float
        Standard deviation (>= 0, the unit of ``mean``).

    Returns
    -------
    tuple of float
        mu (log of the unit of ``mean``) and sigma (dimensionless).
    """
    s2 = math.log1p((sd / mean) ** 2)
    return math.log(mean) - s2 / 2.0, math.sqrt(s2)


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
    from scipy import stats

    half = stats.t.ppf(0.5 + level / 2.0, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size)
    return float(a.mean()), float(half)


def crossed_interval(y: ArrayLike, level: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of the interval of a crossed design's grand mean.

    ``y[s, p]`` is one training seed's figure on one evaluation unit (a test pair), every seed
    evaluated on the same units, so that both the seeds and the units are random draws and
    the mean varies with each: with seed, unit and residual variances sa2, sp2 and se2,
    Var(mean) = sa2 / S + sp2 / P + se2 / (S P). The two-way ANOVA mean squares have
    E[MS_seeds] = se2 + P sa2 and E[MS_units] = se2 + S sp2, so (MS_seeds + MS_units) / (S P)
    estimates Var(mean) + se2 / (S P): conservative by the residual term once more, never
    negative (the pigeonhole bootstrap's expectation, Owen 2007). The half-width is Student's
    t at the Satterthwaite degrees of freedom of that sum. With one seed it is
    ``t_interval`` over the units, with one unit ``t_interval`` over the seeds.

    Parameters
    ----------
    y : array_like, shape (seeds, units)
        The figure (any unit), no NaN.
    level : float, default 0.95
        Coverage (dimensionless, in (0, 1)).

    Returns
    -------
    tuple of float
        Mean and half-width (units of ``y``).

    Raises
    ------
    ValueError
        If ``y`` is not two-dimensional and non-empty, holds a NaN, or ``level`` is not in
        (0, 1).

    Examples
    --------
    >>> m, h = crossed_interval([[1.0, 2.0, 4.0], [2.0, 2.0, 5.0]])
    >>> round(m, 3), round(h, 2)
    (2.667, 3.56)
    """
    a = np.asarray(y, float)
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"y must be a non-empty (seeds, units) array, got shape {a.shape}")
    if np.isnan(a).any():
        raise ValueError("y holds a NaN")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    n_s, n_p = a.shape
    if n_s == 1 or n_p == 1:
        return t_interval(a.ravel(), level)
    mean = float(a.mean())
    ms_s = n_p * float(np.sum((a.mean(axis=1) - mean) ** 2)) / (n_s - 1)
    ms_p = n_s * float(np.sum((a.mean(axis=0) - mean) ** 2)) / (n_p - 1)
    total = ms_s + ms_p
    if total == 0.0:
        return mean, 0.0
    dof = total ** 2 / (ms_s ** 2 / (n_s - 1) + ms_p ** 2 / (n_p - 1))
    from scipy import stats

    half = stats.t.ppf(0.5 + level / 2.0, dof) * math.sqrt(total / (n_s * n_p))
    return mean, float(half)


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


def per_seed(episodes: Sequence[dict[str, float]], key: str, how: str = "mean") -> float:
    """One training seed's figure from its evaluation episodes.

    Parameters
    ----------
    episodes : sequence of dict
        Per-episode figures of one trained policy.
    key : str
        The figure.
    how : {"mean", "min", "count"}, default "mean"
        Mean or smallest value over the episodes (NaNs dropped), or the sum (a count of
        events).

    Returns
    -------
    float
        The seed's value (units of the figure).

    Raises
    ------
    ValueError
        For another ``how``.
    """
    x = np.array([e[key] for e in episodes], float)
    if how == "min":
        return float(np.nanmin(x))
    if how == "count":
        return float(x.sum())
    if how == "mean":
        return float(np.nanmean(x))
    raise ValueError(f"how must be 'mean', 'min' or 'count', got {how!r}")


def seed_cell(values: Sequence[float], how: str, digits: int, episodes: int) -> str:
    """A table cell over training seeds.

    Parameters
    ----------
    values : sequence of float
        One ``per_seed`` value per training seed.
    how : {"mean", "min", "count"}
        As in ``per_seed``: counts read ``"total/episodes (seeds: c0,c1,...)"``.
    digits : int
        Decimals.
    episodes : int
        Evaluation episodes per seed (for counts).

    Returns
    -------
    str
        ``"mean ± half"`` (``format_interval``), the plain value for one seed, or
        ``"lo to hi"`` where a value is infinite (a TTC that never became finite).
    """
    if how == "count":
        counts = [int(v) for v in values]
        total = f"{sum(counts)}/{episodes * len(counts)}"
        return total if len(counts) == 1 else f"{total} (seeds: {','.join(map(str, counts))})"
    if any(math.isinf(v) for v in values):
        return f"{min(values):.{digits}f} to {max(values):.{digits}f}"
    return format_interval(values, digits)


__all__ = ["crossed_interval", "format_interval", "lognormal_params", "median_interval",
           "per_seed", "seed_cell", "t_interval", "wilson_interval"]


def wilson_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    k : int
        Successes (dimensionless).
    n : int
        Trials (dimensionless).
    level : float
        Coverage of the interval (dimensionless, in (0, 1)).

    Returns
    -------
    tuple of float
        Lower and upper end in [0, 1]; (nan, nan) for n = 0.
    """
    if n <= 0:
        return math.nan, math.nan
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + level / 2))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def median_interval(x: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Median and its distribution-free interval from order statistics.

    Parameters
    ----------
    x : numpy.ndarray
        Values (NaN dropped).
    level : float
        Coverage of the interval (dimensionless).

    Returns
    -------
    tuple of float
        Median, lower and upper end: the order statistics x_(l) and x_(n+1-l) with l the
        largest rank such that P(Bin(n, 1/2) < l) <= (1 - level) / 2 (the whole range for
        small n).
    """
    a = np.sort(np.asarray(x, float)[~np.isnan(np.asarray(x, float))])
    n = len(a)
    if n == 0:
        return math.nan, math.nan, math.nan
    from scipy import stats

    lrank = int(stats.binom.ppf((1 - level) / 2, n, 0.5))    # P(B <= l - 1) <= alpha/2
    if lrank >= 1 and stats.binom.cdf(lrank - 1, n, 0.5) > (1 - level) / 2:
        lrank -= 1
    lrank = max(lrank, 1)
    return float(np.median(a)), float(a[lrank - 1]), float(a[n - lrank])
