"""Posterior-sampling benchmark: the draws of every parameter of the committed NGSIM calibration
(115 paper_filter pairs, IDM+ and IDMTS) with the default sampler settings, in chunks on worker
processes as ``idmts calibrate --uncertainty mcmc --workers 2`` computes them. Prints the wall
time with the library versions, the share of pairs and parameters that reach the targets of
``idmts_env.calibration.uncertainty.posterior`` (R-hat across the two ensembles <= 1.01, ESS
>= 400 and a chain of at least 50 autocorrelation times), and the median 90 % credible-interval
width; asserts nothing.

    .venv/bin/python benchmarks/bench_posterior.py [--workers 2] [--limit N] [--seeds 0,1]
        [--compare 8]

``--compare K`` also times the first K pairs of IDMTS sampled one pair per sampler (one
compiled call per half-step and pair) against the same K pairs in one sampler (one call per
half-step for all of them), side by side: both give identical draws (each pair has its own
random stream), so the ratio is the cost of evaluating pairs separately.

The calibrated parameters are read from ``experiments/calibration/ngsim_i80/params.csv`` (not
written); the calibration itself is timed by ``bench_calibration.py``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from machine import cpu_name  # noqa: E402 - benchmarks/machine.py

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "ngsim_i80_pairs.csv.gz"
PARAMS = ROOT / "experiments" / "calibration" / "ngsim_i80" / "params.csv"


def versions() -> str:
    """Python, library versions and the CPU."""
    import emcee
    import numba
    import scipy

    return (f"python {platform.python_version()}, numpy {np.__version__}, numba "
            f"{numba.__version__}, scipy {scipy.__version__}, emcee {emcee.__version__}, "
            f"pandas {pd.__version__}; {cpu_name()}, {os.cpu_count()} cores")


def _chunk(batch, X, model, sdict):
    from idmts_env.calibration.settings import CalibrationSettings
    from idmts_env.calibration.uncertainty.posterior import sample_posterior

    post = sample_posterior(batch, model, X, CalibrationSettings(**sdict))
    ci = post.credible_intervals(0.9)
    return post.diagnostics, ci, post.n_eff


def _rows(params: pd.DataFrame, batch, model: str) -> np.ndarray:
    from idmts_env.calibration.pipeline import params_matrix

    rows = params[params.model == model].set_index("pair_id").loc[batch.keys()].reset_index()
    return params_matrix(rows, model)


def _shares(diag: pd.DataFrame) -> pd.DataFrame:
    from idmts_env.calibration.uncertainty.posterior import ESS_MIN, LENGTH_OVER_TAU_MIN, RHAT_MAX

    d = diag.assign(defined=diag.rhat.notna() & diag.ess.notna(),
                    rhat_ok=diag.rhat <= RHAT_MAX, ess_ok=diag.ess >= ESS_MIN,
                    long_ok=diag.length_over_tau >= LENGTH_OVER_TAU_MIN)
    d["both"] = d.rhat_ok & d.ess_ok & d.long_ok
    g = d.groupby(["model", "param"], sort=False)
    return pd.DataFrame({"pairs": g.size(), "constant": g.defined.apply(lambda x: (~x).sum()),
                         "rhat_ok_%": 100 * g.rhat_ok.sum() / g.defined.sum(),
                         "ess_ok_%": 100 * g.ess_ok.sum() / g.defined.sum(),
                         "long_ok_%": 100 * g.long_ok.sum() / g.defined.sum(),
                         "all_%": 100 * g.both.sum() / g.defined.sum(),
                         "rhat_median": g.rhat.median(), "rhat_max": g.rhat.max(),
                         "ess_median": g.ess.median(), "ess_min": g.ess.min(),
                         "acceptance": g.acceptance.median()})


def main() -> None:
    """Run the benchmark and print its figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=8)
    ap.add_argument("--limit", type=int, default=None, help="first N pairs only")
    ap.add_argument("--seeds", default="0", help="comma-separated sampler seeds")
    ap.add_argument("--compare", type=int, default=0,
                    help="also time K IDMTS pairs one sampler per pair against one sampler")
    args = ap.parse_args()

    from idmts_env.calibration.data import load_pairs
    from idmts_env.calibration.pipeline import bounds_for, model_fields
    from idmts_env.calibration.settings import CalibrationSettings
    from idmts_env.calibration.uncertainty.posterior import (
        ESS_MIN,
        LENGTH_OVER_TAU_MIN,
        RHAT_MAX,
        sample_posterior,
    )

    batch = load_pairs(DATA, paper_filter=True)
    if args.limit:
        batch = batch.subset(slice(0, args.limit))
    params = pd.read_csv(PARAMS)
    seeds = [int(x) for x in args.seeds.split(",")]
    base = CalibrationSettings(uncertainty="mcmc")
    print(f"# bench_posterior: {versions()}")
    print(f"{len(batch)} pairs x 2 models (IDM+, IDMTS), {base.mcmc_walkers} walkers x "
          f"{base.mcmc_steps} steps (burn-in {base.mcmc_burn}), {args.workers} worker "
          f"processes, chunks of {args.chunk_size} pairs, seeds {seeds}")
    # compile outside the timing (the command's workers pay this once each, too)
    small = CalibrationSettings(**{**base.to_dict(), "mcmc_steps": 4, "mcmc_burn": 1,
                                   "mcmc_thin": 1})
    sample_posterior(batch.subset([0]), "idmts", _rows(params, batch.subset([0]), "idmts"),
                     small)
    results = []
    for seed in seeds:
        s = CalibrationSettings(**{**base.to_dict(), "seed": seed})
        tasks = []
        for m in ("idmts", "idm+"):
            X = _rows(params, batch, m)
            for k in range(0, len(batch), args.chunk_size):
                idx = np.arange(k, min(k + args.chunk_size, len(batch)))
                tasks.append((batch.subset(idx), X[idx], m))
        t0 = time.perf_counter()
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            out = list(ex.map(_chunk, *zip(*tasks, strict=True), [s.to_dict()] * len(tasks)))
        wall = time.perf_counter() - t0
        diag = pd.concat([o[0] for o in out], ignore_index=True)
        ci = pd.concat([o[1] for o in out], ignore_index=True)
        n_eff = np.concatenate([o[2] for o in out])
        d = diag[diag.rhat.notna() & diag.ess.notna()]
        ok = (d.rhat <= RHAT_MAX) & (d.ess >= ESS_MIN) & (d.length_over_tau
                                                           >= LENGTH_OVER_TAU_MIN)
        pair_ok = d.assign(ok=ok).groupby(["model", "pair_id"]).ok.all()
        results.append((seed, wall, ok.mean(), pair_ok.mean()))
        print(f"\n## seed {seed}: {wall:.1f} s wall; R-hat <= {RHAT_MAX:g}, ESS >= "
              f"{ESS_MIN:g} and chain >= {LENGTH_OVER_TAU_MIN:g} tau on "
              f"{100 * ok.mean():.1f} % of {len(d)} pair-parameters "
              f"({len(diag) - len(d)} constant), all parameters of a pair on "
              f"{100 * pair_ok.mean():.1f} % of {len(pair_ok)} pair-models; median n_eff "
              f"{np.median(n_eff):.2f}")
        print(_shares(diag).round(3).to_string())
        w = []
        for (m, f), g in ci.groupby(["model", "param"], sort=False):
            bd = bounds_for(m, s.gamma_max)[model_fields(m).index(f)]
            w.append((m, f, 100 * float(((g.hi - g.lo) / (bd[1] - bd[0])).median())))
        print("median 90 % credible width / bounds (%): "
              + ", ".join(f"{m} {f} {v:.0f}" for m, f, v in w))
    if len(results) > 1:
        sh = np.array([r[2] for r in results])
        print(f"\nshare of pair-parameters converged over {len(sh)} seeds: mean "
              f"{100 * sh.mean():.1f} %, min {100 * sh.min():.1f} %, max {100 * sh.max():.1f} %")
    if args.compare:
        k = min(args.compare, len(batch))
        sub = batch.subset(slice(0, k))
        X = _rows(params, sub, "idmts")
        t0 = time.perf_counter()
        together = sample_posterior(sub, "idmts", X, base)
        t_all = time.perf_counter() - t0
        t0 = time.perf_counter()
        alone = [sample_posterior(sub.subset([i]), "idmts", X[[i]], base) for i in range(k)]
        t_one = time.perf_counter() - t0
        same = all(np.array_equal(together.draws[i], a.draws[0]) for i, a in enumerate(alone))
        print(f"\n{k} IDMTS pairs in one process: one sampler for all pairs {t_all:.1f} s, one "
              f"sampler per pair {t_one:.1f} s (ratio {t_one / t_all:.2f}); identical draws: "
              f"{same}")


if __name__ == "__main__":
    main()
