"""Throughput of the batched follower simulator on real NGSIM I-80 pairs.

200 parameter sets (drawn uniformly inside the paper's Table 2 bounds) x 100 leader-follower
pairs, the batch a Whale Optimization iteration evaluates during calibration, on one thread.
Prints follower-steps per second for each model and the kernels' two entry points
(`batch_gap_sse`, the calibration objective; `follow_leader`, full trajectories recorded).

    python benchmarks/bench_follow_leader.py [--data data/ngsim_i80_pairs.csv.gz]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from idmts_env.models import TABLE2_BOUNDS, DriverParams  # noqa: E402
from idmts_env.sim import batch_gap_sse, follow_leader  # noqa: E402

DEFAULT = Path(__file__).resolve().parents[1] / "data" / "ngsim_i80_pairs.csv.gz"


def padded(df: pd.DataFrame, n_pairs: int) -> dict[str, np.ndarray]:
    groups = [g for _, g in df.groupby("pair_id", sort=True)][:n_pairs]
    P, N = len(groups), max(len(g) for g in groups)
    out = {c: np.full((P, N), np.nan) for c in
           ("t", "leader_x", "leader_v", "follower_x", "follower_v", "spacing")}
    for i, g in enumerate(groups):
        for c in out:
            out[c][i, : len(g)] = g[c].to_numpy()
    out["leader_length"] = np.array([g["leader_length"].iloc[0] for g in groups])
    out["n"] = np.array([len(g) for g in groups])
    return out


def best_of(fn, repeats: int) -> float:
    fn()  # compile / warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT)
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--pop", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    if not args.data.exists():
        raise SystemExit(f"data file not found: {args.data}")
    d = padded(pd.read_csv(args.data), args.pairs)
    rng = np.random.default_rng(0)
    K = args.pop
    pa = {k: rng.uniform(lo, hi, K) for k, (lo, hi) in TABLE2_BOUNDS.items()}
    steps = int(d["n"].sum()) * K
    print(f"machine: {platform.machine()} {platform.processor() or ''}, cpus {os.cpu_count()}, "
          f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}"
          f", threads 1")
    print(f"batch: {K} parameter sets x {len(d['n'])} pairs, {int(d['n'].sum())} samples, "
          f"{steps / 1e6:.1f} M follower-steps per call")
    args_sse = (d["t"], d["leader_x"], d["leader_v"], d["leader_length"], d["spacing"],
                d["follower_x"][:, 0], d["follower_v"][:, 0], 0, d["n"])
    pa_int = dict(pa, gamma=rng.integers(1, 5, K).astype(float))  # categorical gamma {1..4}
    for label, model, p in (("idm", "idm", pa), ("idm+", "idm+", pa),
                            ("idmts", "idmts", pa), ("idmts, integer gamma", "idmts", pa_int)):
        sec = best_of(lambda m=model, q=p: batch_gap_sse(m, q, *args_sse), args.repeats)
        print(f"batch_gap_sse  {label:21s} {steps / sec / 1e6:7.1f} M follower-steps/s "
              f"({sec * 1e3:.0f} ms per population evaluation)")
    # full trajectories: a smaller batch (memory), same kernel with recording on
    P = min(20, len(d["n"]))
    pk = DriverParams(**{k: v[:50, None] for k, v in pa.items()})
    rec_steps = int(d["n"][:P].sum()) * 50
    sec = best_of(lambda: follow_leader("idmts", pk, d["t"][:P], d["leader_x"][:P],
                                        d["leader_v"][:P], d["leader_length"][:P],
                                        d["follower_x"][:P, 0], d["follower_v"][:P, 0],
                                        n_steps=d["n"][:P]), 2)
    print(f"follow_leader  {'idmts':21s} {rec_steps / sec / 1e6:7.1f} M follower-steps/s "
          f"(50 sets x {P} pairs, trajectories recorded)")


if __name__ == "__main__":
    main()
