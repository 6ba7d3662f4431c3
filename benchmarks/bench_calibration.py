"""Calibration benchmark: paper-scale wall time, against a conventional implementation, and
optimiser quality. Prints its figures; asserts nothing about time.

    .venv/bin/python benchmarks/bench_calibration.py [--quick] [--skip scale,mealpy,quality]

1. Paper scale: all paper_filter pairs of data/ngsim_i80_pairs.csv.gz (115), IDM+ and
   IDMTS, population 200 x 100 iterations, ``idmts calibrate --workers 2``.
2. Side by side on 3 pairs: the same calibration written the usual way (mealpy's OriginalWOA,
   one objective call per whale, the follower simulated by a scalar Python time loop) against
   ours (lockstep batched WOA + polish on the compiled kernel). The mealpy run with the scalar
   objective is timed on a reduced budget and extrapolated per evaluation to the full budget
   (the loop over Python lists of floats, and the same loop reading the numpy arrays);
   its RMSE at the full budget comes from the same mealpy run with the compiled objective
   (identical numbers, the objective only computes faster).
3. Optimiser quality on 20 pairs and both models: each method's RMSE against the best found by
   differential evolution with 10x the budget, three seeds, polished (and by every method).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")   # before numpy: the polish calls BLAS on tiny arrays

import numpy as np  # noqa: E402
from machine import cpu_name  # noqa: E402 - benchmarks/machine.py

ROOT = Path(__file__).resolve().parents[1]
FULL_DATA = ROOT / "data" / "ngsim_i80_pairs.csv.gz"


def versions() -> str:
    import numba
    import pandas
    import scipy

    out = [f"python {platform.python_version()}", f"numpy {np.__version__}",
           f"numba {numba.__version__}", f"scipy {scipy.__version__}",
           f"pandas {pandas.__version__}"]
    try:
        import mealpy
        out.append(f"mealpy {mealpy.__version__}")
    except ImportError:
        pass
    cpu = cpu_name()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (", ".join(out) + f"\nmachine: {cpu}, {os.cpu_count()} cores, {platform.system()}; "
            f"load average at start {load:.2f}")


# ------------------------------------------------------------------------------ 1. paper scale
def paper_scale(workers: int) -> None:
    from idmts_env.cli import main

    print("\n## 1. Paper scale: 115 paper_filter pairs, IDM+ and IDMTS, pop 200 x 100 "
          f"iterations, --workers {workers}")
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        rc = main(["calibrate", "--data", str(FULL_DATA), "--filter", "paper", "--workers",
                   str(workers), "--out", out, "--no-progress"])
        wall = time.perf_counter() - t0
        import pandas as pd
        params = pd.read_csv(Path(out) / "params.csv")
    n_steps = 0.0
    from idmts_env.calibration.data import load_pairs
    from idmts_env.calibration.pipeline import split_index
    b = load_pairs(FULL_DATA, paper_filter=True)
    n_steps = float(split_index(b.n).sum()) * 200 * 100 * 2
    print(f"exit status {rc}; wall time {wall:.1f} s for {len(params)} pair-models "
          f"(target <= 120 s, aim 30 s); WOA alone: {n_steps:.2e} follower-steps "
          f"= {n_steps / wall / 1e6:.0f} M steps/s overall")
    for m in ("idm+", "idmts"):
        r = params[params.model == m]
        print(f"  {m}: RMSE cal {r.rmse_cal.mean():.3f} m, val {r.rmse_val.mean():.3f} m; "
              f"{r.n_evals.mean():.0f} evaluations per pair (WOA 20000 + polish)")


# --------------------------------------------------------------- 2. the conventional way (mealpy)
def _scalar_rmse(model: str, x: np.ndarray, t, lx, lv, L, obs, x0, v0) -> float:
    """Gap RMSE of one parameter set, follower simulated by a plain Python loop (IDM+ /
    IDMTS of the paper, ballistic steps, the same conventions as the package)."""
    a, b, s0, vd, T = (float(v) for v in x[:5])
    delta, gamma = (float(x[5]), float(round(x[6]))) if model == "idmts" else (0.0, 1.0)
    xf, vf = x0, v0
    sse = 0.0
    n = len(t)
    for k in range(n):
        s = lx[k] - L - xf
        e = s - obs[k]
        sse += e * e
        if k + 1 == n:
            break
        ss = max(s, 1e-3)
        v = max(vf, 0.0)
        dv = v - lv[k]
        star = s0 + max(0.0, v * T + v * dv / (2.0 * math.sqrt(a * b)))
        acc = min(1.0 - (v / vd) ** 4, 1.0 - (star / ss) ** 2)
        if model == "idmts":
            ts = max(v * T / ss, 1e-300)
            acc = min(acc, 1.0 - ts ** gamma / (1.0 - delta))
        acc *= a
        dt = t[k + 1] - t[k]
        vn = vf + acc * dt
        if vn < 0.0:
            xf += vf * vf / (2.0 * max(-acc, 1e-12))
            vf = 0.0
        else:
            xf += vf * dt + 0.5 * acc * dt * dt
            vf = vn
    return math.sqrt(sse / n)


def _mealpy_per_eval(b, kcal, model, bd, obj, quick, plain_arrays, WOA, FloatVar,
                     IntegerVar) -> tuple[float, int, float]:
    """Seconds per evaluation of mealpy's OriginalWOA with the scalar objective (reduced
    budget), evaluations timed, and the largest |scalar - kernel| RMSE difference."""
    pop_r, ep_r = (10, 3) if quick else (20, 5)
    n_eval = 0
    t_scalar = 0.0
    check = 0.0
    for p in range(len(b)):
        k = int(kcal[p])
        args = (b.t[p, :k].tolist(), b.leader_x[p, :k].tolist(), b.leader_v[p, :k].tolist(),
                float(b.leader_length[p]), b.gap[p, :k].tolist(), float(b.follower_x[p, 0]),
                float(b.follower_v[p, 0]))
        if plain_arrays:    # the loop reads the numpy arrays directly (no .tolist())
            args = (b.t[p, :k], b.leader_x[p, :k], b.leader_v[p, :k],
                    float(b.leader_length[p]), b.gap[p, :k], float(b.follower_x[p, 0]),
                    float(b.follower_v[p, 0]))
        count = [0]

        def f_scalar(x, args=args, count=count, model=model):
            count[0] += 1
            return _scalar_rmse(model, np.asarray(x), *args)

        prob = _problem(f_scalar, bd, model, FloatVar, IntegerVar)
        t0 = time.perf_counter()
        g = WOA.OriginalWOA(epoch=ep_r, pop_size=pop_r).solve(prob, seed=p)
        t_scalar += time.perf_counter() - t0
        n_eval += count[0]
        # the scalar loop and the compiled kernel agree on the same parameters
        xg = np.asarray(g.solution, float)
        if model == "idmts":
            xg[6] = round(xg[6])
        check = max(check, abs(f_scalar(xg) - float(obj(xg[None, None, :], index=[p])[0, 0])))
    return t_scalar / n_eval, n_eval, check


def mealpy_comparison(quick: bool) -> None:
    from mealpy import WOA, FloatVar, IntegerVar

    from idmts_env.calibration.data import load_pairs
    from idmts_env.calibration.pipeline import (
        CalibrationSettings,
        GapObjective,
        bounds_for,
        calibrate,
        split_index,
    )

    b = load_pairs(FULL_DATA, paper_filter=True)
    b = b.subset([0, 1, 2])
    kcal = split_index(b.n)
    print("\n## 2. Side by side on 3 pairs (pop 200 x 100 iterations per pair and model)")
    for model in ("idm+", "idmts"):
        bd = bounds_for(model)
        dim = len(bd)
        obj = GapObjective(model, b, 0, kcal)
        # (a) our implementation (compiled and warm: best of 3 runs, same numbers each time)
        calibrate(b, model, CalibrationSettings(pop=16, iters=2))
        t_ours, t_plain = np.inf, np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            ours, _ = calibrate(b, model, CalibrationSettings())
            t_ours = min(t_ours, time.perf_counter() - t0)
            t0 = time.perf_counter()
            ours_plain, _ = calibrate(b, model, CalibrationSettings(method="woa", islands=1))
            t_plain = min(t_plain, time.perf_counter() - t0)
        per_eval, n_eval, check = _mealpy_per_eval(b, kcal, model, bd, obj, quick, False, WOA,
                                                   FloatVar, IntegerVar)
        per_eval_np, _, _ = _mealpy_per_eval(b, kcal, model, bd, obj, quick, True, WOA,
                                             FloatVar, IntegerVar)
        full = 200 * 100 * len(b)
        t_mealpy_full = per_eval * full
        t_np_full = per_eval_np * full
        n_ours = int(ours.n_evals.sum())
        # (c) mealpy at the full budget with the compiled objective, for its RMSE
        rm = []
        for p in range(len(b)):
            def f_fast(x, p=p, obj=obj):
                return float(obj(np.asarray(x, float)[None, None, :], index=[p])[0, 0])

            prob = _problem(f_fast, bd, model, FloatVar, IntegerVar)
            g = WOA.OriginalWOA(epoch=100, pop_size=200).solve(prob, seed=p)
            rm.append(float(g.target.fitness))
        rm = np.array(rm)
        print(f"{model}: mealpy OriginalWOA + scalar Python loop over lists of floats: "
              f"{per_eval * 1e3:.3f} ms per evaluation (timed on {n_eval} evaluations), "
              f"extrapolated {t_mealpy_full:.1f} s for {full} evaluations (200 x 100 per pair); "
              f"the same loop reading the numpy arrays: {per_eval_np * 1e3:.3f} ms, "
              f"{t_np_full:.1f} s")
        print(f"   ours, default woa+polish: {t_ours:.3f} s for {n_ours} evaluations "
              f"({t_ours / n_ours * 1e6:.1f} us each) -> {t_mealpy_full / t_ours:.0f}x faster "
              f"(lists) / {t_np_full / t_ours:.0f}x (arrays); ours, plain WOA: {t_plain:.3f} s "
              f"for {full} evaluations ({t_plain / full * 1e6:.1f} us each) -> "
              f"{t_mealpy_full / t_plain:.0f}x / {t_np_full / t_plain:.0f}x")
        print(f"   RMSE per pair (m): mealpy {np.round(rm, 3).tolist()}, ours "
              f"{np.round(ours.rmse_cal.to_numpy(), 3).tolist()}, our plain WOA "
              f"{np.round(ours_plain.rmse_cal.to_numpy(), 3).tolist()}; "
              f"scalar loop vs kernel max |diff| {check:.1e} m; dim {dim}")


def _problem(f, bd, model, FloatVar, IntegerVar):
    if model == "idmts":
        bounds = [FloatVar(lb=bd[:6, 0].tolist(), ub=bd[:6, 1].tolist()),
                  IntegerVar(lb=[int(bd[6, 0])], ub=[int(bd[6, 1])])]
    else:
        bounds = FloatVar(lb=bd[:, 0].tolist(), ub=bd[:, 1].tolist())
    return {"obj_func": f, "bounds": bounds, "minmax": "min", "log_to": None}


# ----------------------------------------------------------------------- 3. optimiser quality
def _job(args):
    from idmts_env.calibration.data import load_pairs
    from idmts_env.calibration.pipeline import CalibrationSettings, calibrate

    path, ids, model, kw = args
    b = load_pairs(path, pairs=ids)
    t0 = time.perf_counter()
    df, _ = calibrate(b, model, CalibrationSettings(**kw))
    return (model, kw, df.rmse_cal.to_numpy(), time.perf_counter() - t0,
            float(df.n_evals.mean()))


def quality(quick: bool, workers: int) -> None:
    from idmts_env.calibration.data import load_pairs

    n_pairs = 6 if quick else 20
    ref_iters = 300 if quick else 1000
    seeds = (1, 2) if quick else (1, 2, 3)
    path = FULL_DATA
    ids = load_pairs(path, paper_filter=True).pair_id[:n_pairs].tolist()
    methods = {"woa (paper, plain)": dict(method="woa", islands=1),
               "woa+polish (default)": dict(),
               "woa+polish (default, seed 1)": dict(seed=1),
               "woa+polish (default, seed 2)": dict(seed=2),
               "woa+L-BFGS-B (old default)": dict(polish_method="L-BFGS-B", polish_maxfev=300),
               "de+polish (same budget)": dict(method="de+polish")}
    print(f"\n## 3. Optimiser quality: {n_pairs} pairs, reference = best of DE+polish with "
          f"{ref_iters // 100}x the budget ({len(seeds)} seeds) and of every method")
    jobs = [(path, ids, m, kw) for m in ("idmts", "idm+") for kw in methods.values()]
    # the reference's polish is scipy's L-BFGS-B (independent of the method under test)
    jobs += [(path, ids, m, dict(method="de+polish", iters=ref_iters, seed=s,
                                 polish_method="L-BFGS-B", polish_maxfev=600))
             for m in ("idmts", "idm+") for s in seeds]
    with ProcessPoolExecutor(max_workers=workers) as ex:
        results = list(ex.map(_job, jobs))
    for model in ("idm+", "idmts"):
        res = [r for r in results if r[0] == model]
        ref = np.min(np.array([r[2] for r in res]), axis=0)
        for name, kw in methods.items():
            r = next(x for x in res if x[1] == kw)
            ratio = r[2] / ref
            print(f"{model} {name:28s}: within 2 % of reference on {(ratio <= 1.02).sum():2d}/"
                  f"{n_pairs}; mean RMSE {r[2].mean():.4f} m (reference {ref.mean():.4f}); "
                  f"worst ratio {ratio.max():.3f}; {r[4]:.0f} evaluations per pair; "
                  f"{r[3]:.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller budgets (smoke run)")
    ap.add_argument("--skip", default="", help="comma list of scale, mealpy, quality")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    skip = set(a.skip.split(","))
    print("# bench_calibration\n" + versions())
    if "scale" not in skip:
        paper_scale(a.workers)
    if "mealpy" not in skip:
        mealpy_comparison(a.quick)
    if "quality" not in skip:
        quality(a.quick, a.workers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
