"""Profile-likelihood benchmark: 90 % intervals of every parameter of the committed NGSIM
calibration (115 paper_filter pairs, IDM+ and IDMTS), in chunks on worker processes as
``idmts calibrate --uncertainty profile --workers 2`` computes them. Prints the wall time
with the library versions and the identifiability shares; asserts nothing about time.

    .venv/bin/python benchmarks/bench_uncertainty.py [--workers 2] [--limit N]

The calibrated parameters are read from ``experiments/calibration/ngsim_i80/params.csv``
(not written); the calibration itself is timed by ``bench_calibration.py``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")   # before numpy: the polish calls BLAS on tiny arrays

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from machine import cpu_name  # noqa: E402 - benchmarks/machine.py

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "ngsim_i80_pairs.csv.gz"
PARAMS = ROOT / "experiments" / "calibration" / "ngsim_i80" / "params.csv"


def versions() -> str:
    """Python, library versions and the CPU."""
    import numba
    import scipy

    cpu = cpu_name()
    return (f"python {platform.python_version()}, numpy {np.__version__}, numba "
            f"{numba.__version__}, scipy {scipy.__version__}, pandas {pd.__version__}; {cpu}, "
            f"{os.cpu_count()} cores")


def _chunk(batch, rows, model, sdict):
    from idmts_env.calibration.settings import CalibrationSettings
    from idmts_env.calibration.uncertainty.intervals import intervals_for_rows

    return intervals_for_rows(batch, rows, model, CalibrationSettings(**sdict))


def main() -> None:
    """Run the benchmark and print its figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=8)
    ap.add_argument("--limit", type=int, default=None, help="first N pairs only")
    args = ap.parse_args()

    from idmts_env.calibration.data import load_pairs
    from idmts_env.calibration.settings import CalibrationSettings
    from idmts_env.calibration.uncertainty.intervals import profile_intervals

    batch = load_pairs(DATA, paper_filter=True)
    if args.limit:
        batch = batch.subset(slice(0, args.limit))
    params = pd.read_csv(PARAMS)
    s = CalibrationSettings(uncertainty="profile")
    # compile outside the timing (the command's workers pay this once each, too)
    warm = params[params.model == "idmts"].head(1)
    profile_intervals(batch.subset([0]), "idmts",
                      warm[["a", "b", "s0", "v0", "T", "delta", "gamma"]].to_numpy(), s,
                      points=3, maxfev=20)
    tasks = []
    for m in ("idmts", "idm+"):
        rows = params[params.model == m].set_index("pair_id").loc[batch.keys()].reset_index()
        for k in range(0, len(batch), args.chunk_size):
            idx = np.arange(k, min(k + args.chunk_size, len(batch)))
            tasks.append((batch.subset(idx), rows.iloc[idx], m))
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as ex:
        out = list(ex.map(_chunk, *zip(*tasks, strict=True),
                          [s.to_dict()] * len(tasks)))
    wall = time.perf_counter() - t0
    iv = pd.concat(out, ignore_index=True)
    print(f"# bench_uncertainty: {versions()}")
    print(f"profile intervals, {len(batch)} pairs x 2 models (IDM+, IDMTS), "
          f"{s.profile_points} grid points, {s.profile_maxfev} pattern + {s.profile_finish} "
          "BFGS evaluations per point, "
          f"{args.workers} worker processes: {wall:.1f} s")
    share = iv.groupby(["model", "param"], sort=False).agg(
        identified=("identified", "mean"), at_bound=("at_bound", "mean"))
    print((100 * share).round(0).to_string())
    print(f"median n_eff {iv.n_eff.median():.1f}, median r1 {iv.r1.median():.4f}")


if __name__ == "__main__":
    main()
