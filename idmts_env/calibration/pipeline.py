"""Per-pair calibration of IDM / IDM+ / IDMTS on the gap RMSE (paper §5.2, Eq. 43).

For every leader-follower pair and model the follower is simulated behind the observed leader
from the observed initial state (``idmts_env.sim.batch_gap_sse``, ballistic steps of the
data's 0.1 s) and the parameters minimise the RMSE of the simulated against the observed
bumper-to-bumper gap, within the bounds of the paper's Table 2 (spacing as measure of
performance and RMSE as goodness of fit, as recommended by Punzo et al. 2021).

Calibration and validation in time: ``rmse_cal`` is the RMSE on the first ``cal_fraction``
(70 %) of each pair's samples, where the parameters are fitted; ``rmse_val`` re-starts the
simulation from the *observed* follower state at the first sample of the rest and reports the
RMSE there with the calibrated parameters (a fresh start rather than continuing the
calibration run, so that the validation error measures the fitted behaviour and not an error
carried over from the calibration segment). The split by follower vehicle (population
generalisation) is in ``idmts_env.calibration.report``.

Many pairs are calibrated at once: one optimiser per pair, all advanced in lockstep, so that
each iteration is a single ``batch_gap_sse`` call with parameters of shape (P, K). Each pair's
random stream is derived from ``(seed, pair_id, model)``, so results do not depend on how pairs
are grouped into chunks or spread over processes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..models import IDM_FIELDS, IDMTS, IDMTS_FIELDS, TABLE2_BOUNDS, model_id
from ..sim import batch_gap_sse
from .data import PairBatch
from .optimise.problem import OptimizeResult
from .optimise.woa import minimize
from .settings import GAMMA_MODES, CalibrationSettings

PARAM_COLUMNS: tuple[str, ...] = IDMTS_FIELDS
"""Parameter columns of ``params.csv``: every model's parameters (IDMTS has them all)."""

RESULT_COLUMNS: tuple[str, ...] = ("pair_id", "model") + PARAM_COLUMNS + (
    "rmse_cal", "rmse_val", "n_evals")
"""Columns of ``params.csv``; v0 in m/s, delta and gamma empty for IDM and IDM+, RMSEs in m
(the layout is described in the data README, ``data/README.md``)."""

def model_fields(model: str | int) -> tuple[str, ...]:
    """The calibrated parameters of a model.

    Parameters
    ----------
    model : str or int
        Model name or id (see ``idmts_env.models.model_id``).

    Returns
    -------
    tuple of str
        a, b, s0, v0, T; IDMTS adds delta and gamma.
    """
    return IDMTS_FIELDS if model_id(model) == IDMTS else IDM_FIELDS


def bounds_for(model: str | int, gamma_max: float = CalibrationSettings.gamma_max
               ) -> np.ndarray:
    """Bounds of a model's calibrated parameters (paper Table 2, SI units).

    Parameters
    ----------
    model : str or int
        Model name or id.
    gamma_max : float
        Upper bound of gamma (dimensionless).

    Returns
    -------
    numpy.ndarray
        (dim, 2) lower and upper bounds in the order of ``model_fields``.
    """
    b = dict(TABLE2_BOUNDS)
    b["gamma"] = (b["gamma"][0], float(gamma_max))
    return np.array([b[f] for f in model_fields(model)], dtype=float)


def split_index(n: ArrayLike, cal_fraction: float = CalibrationSettings.cal_fraction
                ) -> np.ndarray:
    """First sample of the validation part of each pair.

    Parameters
    ----------
    n : array_like of int
        Samples per pair (dimensionless).
    cal_fraction : float
        Share of the samples used for calibration (dimensionless).

    Returns
    -------
    numpy.ndarray
        round(cal_fraction * n), kept within [2, n - 2]; the shape of ``n``.
    """
    k = np.rint(np.asarray(n) * cal_fraction).astype(np.int64)
    return np.clip(k, 2, np.asarray(n) - 2)


def pair_seeds(seed: int, pair_ids: ArrayLike, model: str | int
               ) -> list[np.random.SeedSequence]:
    """One independent seed per pair, derived from (seed, pair_id, model) only.

    Parameters
    ----------
    seed : int
        Base seed of the run.
    pair_ids : array_like of int or str
        Pair ids; a named pair (str) enters through ``pair_number``.
    model : str or int
        Model name or id.

    Returns
    -------
    list of numpy.random.SeedSequence
        One per pair, independent of how pairs are grouped into chunks.
    """
    return [np.random.SeedSequence(entropy=int(seed), spawn_key=(pair_number(p), model_id(model)))
            for p in pair_ids]


def pair_number(p: object) -> int:
    """A non-negative integer standing for a pair id in its random stream.

    Parameters
    ----------
    p : int or str
        Pair id.

    Returns
    -------
    int
        ``int(p)`` for a numeric id (streams of numbered pairs are unchanged); for a named
        pair the first 8 bytes of the SHA-256 of its name plus 2**63, which no
        numeric id below 2**63 can take.
    """
    if isinstance(p, str):
        import hashlib

        return int.from_bytes(hashlib.sha256(p.encode()).digest()[:8], "big") + 2**63
    return int(p)


class GapObjective:
    """RMSE (m) of the simulated gap of a model on each pair of a batch.

    The follower starts from its observed state at ``start``; the RMSE is taken over the
    samples ``start`` to ``stop`` of each pair. Called with ``X`` (B, K, dim), it returns
    (B, K); ``index`` selects pairs.

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        The pairs.
    start : array_like of int
        First sample per pair (or one for all).
    stop : array_like of int or None
        End sample (exclusive) per pair; None: each pair's length.
    """

    def __init__(self, model: str, batch: PairBatch, start: ArrayLike = 0,
                 stop: ArrayLike | None = None):
        self.model = model
        self.fields = model_fields(model)
        self.batch = batch
        P = len(batch)
        self.start = np.broadcast_to(np.asarray(start, np.int64), (P,)).copy()
        self.stop = batch.n.copy() if stop is None else np.broadcast_to(
            np.asarray(stop, np.int64), (P,)).copy()
        rows = np.arange(P)
        self.x0 = batch.follower_x[rows, self.start]
        self.v0 = batch.follower_v[rows, self.start]

    def params(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """The parameter arrays of optimiser positions, by field name.

        Parameters
        ----------
        X : numpy.ndarray
            (..., dim) positions, one column per entry of ``fields`` (SI).

        Returns
        -------
        dict of str to numpy.ndarray
            Field name -> contiguous (...) array.
        """
        return {f: np.ascontiguousarray(X[..., i]) for i, f in enumerate(self.fields)}

    def sse(self, X: np.ndarray, index: ArrayLike | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sum of squared gap errors (m2), samples counted and smallest simulated gap (m).

        Parameters
        ----------
        X : numpy.ndarray
            (B, K, dim) parameter sets per pair.
        index : array_like of int or None
            The pairs the rows of ``X`` belong to (None: all).

        Returns
        -------
        sse, n, min_gap : numpy.ndarray
            (B, K), (B,) and (B, K).
        """
        b = self.batch
        ix = slice(None) if index is None else np.asarray(index)
        s0 = self.start[ix]
        sl = slice(None, int(self.stop[ix].max()))
        return batch_gap_sse(self.model, self.params(X), b.t[ix, sl], b.leader_x[ix, sl],
                             b.leader_v[ix, sl], b.leader_length[ix], b.gap[ix, sl],
                             self.x0[ix][:, None], self.v0[ix][:, None], start=s0,
                             stop=self.stop[ix])

    def __call__(self, X: np.ndarray, index: ArrayLike | None = None) -> np.ndarray:
        """Gap RMSE of parameter sets per pair.

        Parameters
        ----------
        X : numpy.ndarray
            (B, K, dim) parameter sets per pair.
        index : array_like of int or None
            The pairs the rows of ``X`` belong to (None: all).

        Returns
        -------
        numpy.ndarray
            (B, K) root-mean-square gap errors (m).
        """
        sse, n, _ = self.sse(X, index)
        return np.sqrt(sse / n[:, None])


def calibrate(batch: PairBatch, model: str, settings: CalibrationSettings | None = None,
              ) -> tuple[pd.DataFrame, OptimizeResult]:
    """Calibrate a model on every pair of a batch, all pairs in lockstep.

    Parameters
    ----------
    batch : PairBatch
        The pairs.
    model : str
        Model name.
    settings : CalibrationSettings or None
        What to run (None: the defaults).

    Returns
    -------
    rows : pandas.DataFrame
        One row per pair with the columns of ``RESULT_COLUMNS``.
    result : OptimizeResult
        The optimiser's batched result.

    Raises
    ------
    ValueError
        For a gamma mode not in ``GAMMA_MODES``. With ``gamma="fixed"`` IDMTS's gamma is held
        at ``gamma_max``.
    """
    s = settings or CalibrationSettings()
    if s.gamma not in GAMMA_MODES:
        raise ValueError(f"gamma must be one of {', '.join(GAMMA_MODES)}, got {s.gamma!r}")
    fields = model_fields(model)
    P = len(batch)
    kcal = split_index(batch.n, s.cal_fraction)
    obj = GapObjective(model, batch, 0, kcal)
    integer = np.array([f == "gamma" and s.gamma != "continuous" for f in fields])
    bounds = bounds_for(model, s.gamma_max)
    if s.gamma == "fixed" and "gamma" in fields:      # the nested variant: gamma not searched
        bounds[fields.index("gamma")] = s.gamma_max
    seeds = pair_seeds(s.seed, batch.pair_id, model)
    pattern = s.polish_method == "pattern"     # kicks and the finish belong to it
    res = minimize(obj, bounds, method=s.method, n_pop=s.pop,
                   n_iter=s.iters, seed=seeds,
                   integer=integer, batch=P, polish_method=s.polish_method,
                   polish_maxfev=s.polish_maxfev, polish_starts=s.polish_starts,
                   polish_kicks=s.polish_kicks if pattern else 0, kick_size=s.kick_size,
                   polish_finish=s.polish_finish if pattern else 0,
                   greedy=s.greedy, islands=s.islands)
    X = np.asarray(res.x)
    rmse_cal = obj(X[:, None, :])[:, 0]
    val = GapObjective(model, batch, kcal, batch.n)
    rmse_val = val(X[:, None, :])[:, 0]
    out = pd.DataFrame({"pair_id": batch.pair_id, "model": model})
    for c in PARAM_COLUMNS:
        out[c] = X[:, fields.index(c)] if c in fields else np.nan
    out["rmse_cal"] = rmse_cal
    out["rmse_val"] = rmse_val
    out["n_evals"] = np.broadcast_to(res.n_evals, (P,)).astype(np.int64)
    return out[list(RESULT_COLUMNS)], res


def calibrate_chunk(batch: PairBatch, model: str, settings: dict[str, Any]) -> pd.DataFrame:
    """Calibrate one chunk of pairs (the workers' entry point,
    ``idmts_env.calibration.uncertainty.posterior.calibrate_chunk_uncertainty``, starts here).

    Parameters
    ----------
    batch : PairBatch
        The chunk's pairs.
    model : str
        Model name.
    settings : dict of str to Any
        ``CalibrationSettings.to_dict`` of the run.

    Returns
    -------
    pandas.DataFrame
        One row per pair (``RESULT_COLUMNS``).
    """
    return calibrate(batch, model, CalibrationSettings(**settings))[0]


def params_matrix(rows: pd.DataFrame, model: str) -> np.ndarray:
    """The calibrated parameters of ``params.csv`` rows as an array.

    Parameters
    ----------
    rows : pandas.DataFrame
        Rows of one model.
    model : str
        Model name.

    Returns
    -------
    numpy.ndarray
        (n, dim) in the order of ``model_fields`` (SI units).
    """
    return rows[list(model_fields(model))].to_numpy(float)


def simulate_rmse(model: str, batch: PairBatch, X: ArrayLike, start: ArrayLike = 0,
                  stop: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Gap RMSE of parameter sets on every pair, simulated from the observed state at ``start``.

    Parameters
    ----------
    model : str
        Model name.
    batch : PairBatch
        P pairs.
    X : array_like
        K parameter sets, (K, dim) for all pairs or (P, K, dim) per pair (SI units).
    start : array_like of int
        First sample per pair (or one for all).
    stop : array_like of int or None
        End sample (exclusive) per pair; None: each pair's length.

    Returns
    -------
    rmse : numpy.ndarray
        (P, K) gap RMSE (m).
    min_gap : numpy.ndarray
        (P, K) smallest simulated gap (m).
    """
    obj = GapObjective(model, batch, start, stop)
    X = np.asarray(X, float)
    if X.ndim == 2:
        X = np.broadcast_to(X, (len(batch),) + X.shape)
    sse, n, mg = obj.sse(X)
    return np.sqrt(sse / n[:, None]), mg
