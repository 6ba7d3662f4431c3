"""The NGSIM I-80 pairs the workload env replays, and their train/test splits."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...paths import NGSIM_PAIRS
from .kernel import DT

DATA_PATH = NGSIM_PAIRS
"""The 228 NGSIM I-80 pairs of the project clone (``data: null`` uses them; v0 falls back to
the bundled 24-pair sample where they are absent, v1 requires them)."""


@functools.lru_cache(maxsize=4)
def _load_data(path: str, paper_filter: bool) -> dict[str, Any]:
    from ...calibration import load_pairs

    b = load_pairs(path, paper_filter=paper_filter)
    n = b.n.astype(np.int64)
    cols = max(int(n.max()), 2)

    def filled(a: np.ndarray) -> np.ndarray:
        out = np.array(a[:, :cols], dtype=float)
        for p in range(out.shape[0]):
            out[p, n[p]:] = out[p, n[p] - 1]
        return np.ascontiguousarray(out)

    lv = filled(b.leader_v)
    la = np.zeros_like(lv)
    la[:, 1:] = np.diff(lv, axis=1) / DT
    la[:, 0] = la[:, 1]
    for p in range(la.shape[0]):
        la[p, n[p]:] = 0.0
    out = {"LX": filled(b.leader_x), "LV": lv, "LA": la, "FX": filled(b.follower_x),
           "FV": filled(b.follower_v), "LLEN": np.asarray(b.leader_length, float),
           "NP": n, "keys": b.driver_keys(), "pair_id": np.asarray(b.pair_id, np.int64)}
    # what a split by recording time needs: each pair's period, vehicles and start time
    import pandas as pd

    head = pd.read_csv(path, nrows=0).columns
    if {"period", "leader_id", "follower_id", "t_src"} <= set(head) and len(b.meta):
        start = pd.read_csv(path, usecols=["pair_id", "t_src"]).groupby("pair_id")["t_src"].min()
        per = b.meta["period"].astype(str).to_numpy()
        out["start"] = start.reindex(b.pair_id).to_numpy(float)
        out["leaders"] = np.char.add(np.char.add(per, ":"),
                                     b.meta["leader_id"].astype(str).to_numpy())
        out["followers"] = np.char.add(np.char.add(per, ":"),
                                       b.meta["follower_id"].astype(str).to_numpy())
        out["period"] = per
    return out


def split_pairs(keys: Sequence[str], split: str, seed: int = 0,
                test_fraction: float = 0.3) -> np.ndarray:
    """Indices of the pairs of a split, the pairs split by follower vehicle.

    Parameters
    ----------
    keys : sequence of str
        One follower key per pair (``PairBatch.driver_keys``).
    split : {"train", "test", "all"}
        Which pairs.
    seed : int, default 0
        Seed of the shuffle of the distinct keys.
    test_fraction : float, default 0.3
        Share of the distinct follower vehicles in the test set (dimensionless).

    Returns
    -------
    numpy.ndarray
        Sorted pair indices (int64).
    """
    keys = np.asarray(keys).astype(str)
    idx = np.arange(len(keys), dtype=np.int64)
    if split == "all":
        return idx
    uniq = np.unique(keys)
    perm = np.random.default_rng(int(seed)).permutation(len(uniq))
    n_test = int(round(test_fraction * len(uniq)))
    n_test = min(max(n_test, 1), len(uniq) - 1) if len(uniq) > 1 else 0
    test_keys = set(uniq[perm[:n_test]].tolist())
    in_test = np.array([k in test_keys for k in keys], bool)
    return idx[in_test] if split == "test" else idx[~in_test]




def split_pairs_by_time(period: Sequence[str], leaders: Sequence[str],
                        followers: Sequence[str], start: ArrayLike, split: str,
                        test_fraction: float = 0.3) -> np.ndarray:
    """Indices of the pairs of a split by recording time: the test set is the last
    ``test_fraction`` of each period's time window, and no vehicle is on both sides.

    A pair is in the test set when its record starts in the last ``test_fraction`` of the
    span of its period's start times; a pair of the rest joins the train set only if neither
    its leader nor its follower appears in a test pair (as leader or follower), so that no
    recorded vehicle is seen in training and testing.

    Parameters
    ----------
    period : sequence of str
        Recording period of each pair.
    leaders, followers : sequence of str
        Vehicle keys of each pair's leader and follower (unique across periods).
    start : ArrayLike
        Start time of each pair's record within its period (s).
    split : {"train", "test", "all"}
        Which pairs.
    test_fraction : float, default 0.3
        Share of each period's time window in the test set (dimensionless).

    Returns
    -------
    numpy.ndarray
        Sorted pair indices (int64).
    """
    period = np.asarray(period).astype(str)
    start = np.asarray(start, float)
    idx = np.arange(len(period), dtype=np.int64)
    if split == "all":
        return idx
    test = np.zeros(len(period), bool)
    for per in np.unique(period):
        m = period == per
        lo, hi = np.nanmin(start[m]), np.nanmax(start[m])
        test |= m & (start >= lo + (1.0 - test_fraction) * (hi - lo))
    seen = set(np.asarray(leaders)[test].tolist()) | set(np.asarray(followers)[test].tolist())
    train = ~test & np.array([a not in seen and b not in seen
                              for a, b in zip(leaders, followers, strict=True)], bool)
    return idx[test] if split == "test" else idx[train]
