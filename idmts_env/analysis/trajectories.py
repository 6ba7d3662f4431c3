"""Data of the paper's Figs. 9-10: observed and simulated followers behind observed leaders.

The observed follower next to IDM+ and IDMTS simulated behind the observed leader with calibrated
parameters (one row per pair and model of ``params.csv``).

As in calibration, the first 70 % of a pair (calibration part) is simulated from the observed
state at its first sample and the rest (validation part) from the observed state at the
split (step 0.1 s, ``idmts_env.sim.follow_leader``); the RMSE of the simulated gap (Eq. 43)
over each part is recomputed and compared with ``params.csv``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..calibration.data import PairBatch
from ..calibration.pipeline import split_index
from ..models import IDM_FIELDS, IDMTS, DriverParams, model_id
from ..sim import follow_leader
from .tables import COMPARED


def params_of(row: pd.Series) -> DriverParams:
    """Driver parameters of one ``params.csv`` row.

    Parameters
    ----------
    row : pandas.Series
        A row with the model and its parameters (SI units).

    Returns
    -------
    DriverParams
        IDM and IDM+ rows get delta 0 and gamma 1.
    """
    d = {k: float(row[k]) for k in IDM_FIELDS}
    if model_id(str(row["model"])) == IDMTS:
        d.update(delta=float(row["delta"]), gamma=float(row["gamma"]))
    return DriverParams(**d)


def simulate_pair(batch: PairBatch, i: int, model: str, params: DriverParams
                  ) -> dict[str, Any]:
    """Simulate one pair as calibration scores it.

    The calibration part is simulated from the observed state at the first sample, the
    validation part again from the observed state at its first sample
    (``idmts_env.calibration.pipeline.split_index``).

    Parameters
    ----------
    batch : PairBatch
        The pairs.
    i : int
        Position of the pair in ``batch``.
    model : str
        Model name.
    params : DriverParams
        The driver (SI units).

    Returns
    -------
    dict of str to Any
        ``x`` (m), ``v`` (m/s), ``gap`` (m), ``regime`` over the whole pair, ``rmse_cal`` and
        ``rmse_val`` (m) and ``collided``.
    """
    n = int(batch.n[i])
    k = int(split_index(n))
    parts = []
    for lo, hi in ((0, k), (k, n)):
        parts.append(follow_leader(
            model, params, batch.t[i, lo:hi], batch.leader_x[i, lo:hi], batch.leader_v[i, lo:hi],
            float(batch.leader_length[i]), float(batch.follower_x[i, lo]),
            float(batch.follower_v[i, lo])))
    out = {f: np.concatenate([getattr(p, f) for p in parts])
           for f in ("x", "v", "gap", "regime")}
    err = out["gap"] - batch.gap[i, :n]
    out.update(rmse_cal=float(np.sqrt(np.mean(err[:k] ** 2))),
               rmse_val=float(np.sqrt(np.mean(err[k:] ** 2))),
               collided=bool(any(np.any(p.collided) for p in parts)))
    return out


def rmse_by_pair(df: pd.DataFrame) -> pd.DataFrame:
    """Calibration and validation RMSE of IDM+ and IDMTS side by side.

    Parameters
    ----------
    df : pandas.DataFrame
        ``params.csv`` rows.

    Returns
    -------
    pandas.DataFrame
        One row per pair calibrated with both models: ``rmse_cal_idm+``, ``rmse_cal_idmts``,
        ``rmse_val_idm+``, ``rmse_val_idmts`` (m).
    """
    w = df.pivot_table(index="pair_id", columns="model", values=["rmse_cal", "rmse_val"],
                       aggfunc="first")
    w.columns = [f"{a}_{b}" for a, b in w.columns]
    need = ["rmse_cal_idm+", "rmse_cal_idmts"]
    if any(c not in w.columns for c in need):
        return pd.DataFrame(columns=need)
    return w.dropna(subset=need)


def representative_pairs(df: pd.DataFrame, n: int = 2) -> list[tuple[int, str]]:
    """Pairs to plot, chosen by rule, with the reason.

    The pair where IDMTS improves most on IDM+ (calibration RMSE), then the pair whose IDMTS
    RMSE is the median, then the next largest improvements.

    Parameters
    ----------
    df : pandas.DataFrame
        ``params.csv`` rows.
    n : int
        Pairs to choose.

    Returns
    -------
    list of (int, str)
        Pair id and reason.
    """
    w = rmse_by_pair(df)
    if not len(w):
        return []
    gain = (w["rmse_cal_idm+"] - w["rmse_cal_idmts"]).sort_values(ascending=False)
    chosen = [(int(gain.index[0]), "largest IDMTS improvement")]
    med = w["rmse_cal_idmts"].sort_values()
    pm = int(med.index[len(med) // 2])
    if pm != chosen[0][0]:
        chosen.append((pm, "median IDMTS calibration RMSE"))
    for p in gain.index[1:]:
        if len(chosen) >= n:
            break
        if int(p) not in [c[0] for c in chosen]:
            chosen.append((int(p), "next largest improvement"))
    return chosen[:n]


def fig9_data(df: pd.DataFrame, batch: PairBatch, pairs: list[tuple[int, str]] | None = None,
              n: int = 2) -> dict[str, Any]:
    """Observed vs simulated position, gap and speed for representative pairs (Figs. 9-10).

    Parameters
    ----------
    df : pandas.DataFrame
        ``params.csv`` rows.
    batch : PairBatch
        The pairs' trajectories.
    pairs : list of (int, str) or None
        Pair ids and reasons to show; None: ``representative_pairs``.
    n : int
        Pairs to choose when ``pairs`` is None.

    Returns
    -------
    dict of str to Any
        ``pairs``: a list of dicts with ``pair_id``, ``reason``, ``t`` (s), ``leader_x``,
        ``follower_x``, ``gap`` (m), ``follower_v``, ``leader_v`` (m/s, observed), ``k_cal``
        (first validation sample) and per model the simulation of ``simulate_pair`` with
        its ``params`` and the RMSEs of params.csv; ``rmse``: ``rmse_by_pair``.
    """
    available = set(int(p) for p in batch.pair_id)
    sub = df[df["pair_id"].astype(int).isin(available)]
    pairs = representative_pairs(sub, n) if pairs is None else pairs
    pos = {int(p): i for i, p in enumerate(batch.pair_id)}
    out = []
    for pid, why in pairs:
        i = pos[pid]
        m = int(batch.n[i])
        entry: dict[str, Any] = {
            "pair_id": pid, "reason": why, "t": batch.t[i, :m], "leader_x": batch.leader_x[i, :m],
            "follower_x": batch.follower_x[i, :m], "gap": batch.gap[i, :m],
            "follower_v": batch.follower_v[i, :m], "leader_v": batch.leader_v[i, :m],
            "k_cal": int(split_index(m)), "models": {}}
        for model in COMPARED:
            rows = sub[(sub["pair_id"].astype(int) == pid) & (sub["model"] == model)]
            if not len(rows):
                continue
            row = rows.iloc[0]
            p = params_of(row)
            sim = simulate_pair(batch, i, model, p)
            sim.update(params=p, rmse_cal_file=float(row["rmse_cal"]),
                       rmse_val_file=float(row["rmse_val"]))
            entry["models"][model] = sim
        out.append(entry)
    return {"pairs": out, "rmse": rmse_by_pair(sub)}
