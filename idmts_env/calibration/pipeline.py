"""Per-pair calibration of IDM / IDM+ / IDMTS on the gap RMSE (paper §5.2, Eq. 43).

For every leader-follower pair and model the follower is simulated behind the observed leader
from the observed initial state (:func:`idmts_env.sim.batch_gap_sse`, ballistic steps of the
data's 0.1 s) and the parameters minimise the RMSE of the simulated against the observed
bumper-to-bumper gap, within the bounds of the paper's Table 2 (spacing as measure of
performance and RMSE as goodness of fit, as recommended by Punzo et al. 2021).

Calibration and validation in time: ``rmse_cal`` is the RMSE on the first 70 % of each pair's
samples, where the parameters are fitted; ``rmse_val`` re-starts the simulation from the
*observed* follower state at the first sample of the last 30 % and reports the RMSE there with
the calibrated parameters (a fresh start rather than continuing the calibration run, so that
the validation error measures the fitted behaviour and not an error carried over from the
calibration segment). The split by follower vehicle (population generalisation) is in
:mod:`idmts_env.calibration.report`.

Many pairs are calibrated at once: one optimiser per pair, all advanced in lockstep, so that
each iteration is a single ``batch_gap_sse`` call with parameters of shape (P, K). Each pair's
random stream is derived from ``(seed, pair_id, model)``, so results do not depend on how pairs
are grouped into chunks or spread over processes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from ..models import IDM_FIELDS, IDMTS_FIELDS, TABLE2_BOUNDS, model_id
from ..sim import batch_gap_sse
from .data import PairBatch
from .woa import OptimizeResult, minimize

MODEL_NAMES = ("idm", "idm+", "idmts")
PARAM_COLUMNS = ("a", "b", "s0", "v0", "T", "delta", "gamma")
RESULT_COLUMNS = ("pair_id", "model") + PARAM_COLUMNS + ("rmse_cal", "rmse_val", "n_evals")
"""Columns of ``params.csv`` (DESIGN.md §4); v0 in m/s, delta/gamma empty for IDM and IDM+."""


def model_fields(model: str) -> tuple[str, ...]:
    """The calibrated parameters of ``model`` (IDMTS adds delta and gamma)."""
    return IDMTS_FIELDS if model_id(model) == 2 else IDM_FIELDS


@dataclass(frozen=True)
class CalibrationSettings:
    """What a calibration run does; stored with the results so ``--resume`` can check it.

    ``method``: "woa" | "woa+polish" | "de" | "de+polish"; ``gamma``: "categorical" (gamma in
    {1, ..., gamma_max}, as the paper) or "continuous" ([1, gamma_max]); ``cal_fraction``: the
    share of each pair's samples used for calibration (rest: validation); ``greedy``: the
    per-whale elitist WOA variant (:func:`idmts_env.calibration.woa.woa`); ``polish_*`` and
    ``kick_size``: the local search after WOA (:func:`idmts_env.calibration.woa.polish`;
    "pattern" is the lockstep pattern search with ``polish_kicks`` restart rounds)."""

    pop: int = 200
    iters: int = 100
    seed: int = 0
    method: str = "woa+polish"
    gamma: str = "categorical"
    gamma_max: float = 4.0
    cal_fraction: float = 0.7
    polish_method: str = "pattern"
    polish_maxfev: int = 800
    greedy: bool = False
    islands: int = 8
    polish_starts: int = 8
    polish_kicks: int = 2
    kick_size: float = 0.3
    polish_finish: int = 300

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def bounds_for(model: str, gamma_max: float = 4.0) -> np.ndarray:
    """Table 2 bounds (SI) of ``model``'s calibrated parameters, shape (dim, 2); the upper
    bound of gamma may be raised with ``gamma_max``."""
    b = dict(TABLE2_BOUNDS)
    b["gamma"] = (b["gamma"][0], float(gamma_max))
    return np.array([b[f] for f in model_fields(model)], dtype=float)


def split_index(n: np.ndarray, cal_fraction: float = 0.7) -> np.ndarray:
    """First sample of the validation part of each pair: round(cal_fraction * n)."""
    k = np.rint(np.asarray(n) * cal_fraction).astype(np.int64)
    return np.clip(k, 2, np.asarray(n) - 2)


def pair_seeds(seed: int, pair_ids: Any, model: str) -> list[np.random.SeedSequence]:
    """One independent seed per pair, derived from (seed, pair_id, model) only."""
    return [np.random.SeedSequence(entropy=int(seed), spawn_key=(int(p), model_id(model)))
            for p in pair_ids]


class GapObjective:
    """RMSE (m) of the simulated gap of ``model`` on each pair of ``batch`` between samples
    ``start`` and ``stop`` (per pair), the follower starting from its observed state at
    ``start``. Called with ``X`` (B, K, dim) -> (B, K); ``index`` selects pairs."""

    def __init__(self, model: str, batch: PairBatch, start: Any = 0, stop: Any = None):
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
        return {f: np.ascontiguousarray(X[..., i]) for i, f in enumerate(self.fields)}

    def sse(self, X: np.ndarray, index: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        b = self.batch
        ix = slice(None) if index is None else np.asarray(index)
        s0 = self.start[ix]
        sl = slice(None, int(self.stop[ix].max()))
        return batch_gap_sse(self.model, self.params(X), b.t[ix, sl], b.leader_x[ix, sl],
                             b.leader_v[ix, sl], b.leader_length[ix], b.gap[ix, sl],
                             self.x0[ix][:, None], self.v0[ix][:, None], start=s0,
                             stop=self.stop[ix])

    def __call__(self, X: np.ndarray, index: Any = None) -> np.ndarray:
        sse, n, _ = self.sse(X, index)
        return np.sqrt(sse / n[:, None])


def calibrate(batch: PairBatch, model: str, settings: CalibrationSettings | None = None,
              ) -> tuple[pd.DataFrame, OptimizeResult]:
    """Calibrate ``model`` on every pair of ``batch`` (lockstep); one row per pair with the
    columns of :data:`RESULT_COLUMNS`, and the optimiser's batched result."""
    s = settings or CalibrationSettings()
    if s.gamma not in ("categorical", "continuous"):
        raise ValueError(f"gamma must be 'categorical' or 'continuous', got {s.gamma!r}")
    fields = model_fields(model)
    P = len(batch)
    kcal = split_index(batch.n, s.cal_fraction)
    obj = GapObjective(model, batch, 0, kcal)
    integer = np.array([f == "gamma" and s.gamma == "categorical" for f in fields])
    seeds = pair_seeds(s.seed, batch.pair_id, model)
    pattern = s.polish_method == "pattern"     # kicks and the finish belong to it
    res = minimize(obj, bounds_for(model, s.gamma_max), method=s.method, n_pop=s.pop,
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
    """Worker entry point (local processes and Dask): calibrate one chunk of pairs."""
    return calibrate(batch, model, CalibrationSettings(**settings))[0]


def params_matrix(rows: pd.DataFrame, model: str) -> np.ndarray:
    """The calibrated parameters of ``rows`` as an array (n, dim) in ``model``'s field order."""
    return rows[list(model_fields(model))].to_numpy(float)


def simulate_rmse(model: str, batch: PairBatch, X: np.ndarray, start: Any = 0,
                  stop: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """RMSE (P, K) and smallest simulated gap (P, K) of K parameter sets ``X`` (K, dim) or
    per pair (P, K, dim), every pair simulated from its observed state at ``start``."""
    obj = GapObjective(model, batch, start, stop)
    X = np.asarray(X, float)
    if X.ndim == 2:
        X = np.broadcast_to(X, (len(batch),) + X.shape)
    sse, n, mg = obj.sse(X)
    return np.sqrt(sse / n[:, None]), mg
