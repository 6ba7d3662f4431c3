"""Does IDMTS describe NGSIM I-80 car following better than IDM+? Model comparison of the
committed paper-scale calibration (115 ``paper_filter`` pairs).

Three models: IDM+ (5 parameters), IDMTS (7: gamma categorical in {1, ..., 4}, Table 2) from
``ngsim_i80/params.csv``, and IDMTS with gamma fixed at 3 as the paper suggests
(6) from ``ngsim_i80/gamma3/params.csv``
(``idmts calibrate ... --models idmts --gamma fixed --gamma-max 3``). Everything is computed
by ``idmts_env.calibration.comparison``: by-driver 5-fold cross-validation of the calibrated
populations (the median set and three more population rules of the training drivers on each
held-out driver's whole pair, fold assignment repeated over 5 seeds), the per-pair time split
(``rmse_val``) and the calibration error, each with driver-bootstrap 95 % intervals of the
paired difference against IDM+; AIC/AICc/BIC with the effective sample size n / tau_int;
normalised gap RMSE, Theil's U and speed RMSE, and whether the ranking survives each. Beside
them, as a baseline that uses no NGSIM data, the paper's Table 5 mean parameters on every
pair, and as an upper bound each pair's own calibrated set over its whole pair.

Writes ``model_comparison.csv`` and the generated part of ``model_comparison.md`` between its
``<!-- table -->`` markers, keeping the discussion around it. Run from the repository root:
``python experiments/calibration/model_comparison.py [--boot N] [--folds K] [--seeds S]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pandas as pd

from idmts_env.calibration.comparison import (
    compare,
    comparison_markdown,
    cv_by_driver,
    goodness_of_fit,
    paired_bootstrap,
    per_pair_measures,
    runs_from_params,
)
from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.paper import paper_mean_params
from idmts_env.calibration.pipeline import model_fields
from idmts_env.calibration.report import write_atomic
from idmts_env.calibration.settings import CalibrationSettings

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def _settings(run: Path) -> CalibrationSettings:
    """The settings a run was made with (``run.json``; keys this version lacks are left out)."""
    s = json.loads((run / "run.json").read_text())["settings"]
    known = set(CalibrationSettings.__dataclass_fields__)
    return CalibrationSettings(**{k: v for k, v in s.items() if k in known})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(ROOT / "data" / "ngsim_i80_pairs.csv.gz"))
    ap.add_argument("--run", default=str(HERE / "ngsim_i80"))
    ap.add_argument("--fixed", default=str(HERE / "ngsim_i80" / "gamma3"),
                    help="run of IDMTS with --gamma fixed")
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--seeds", type=int, default=5, help="fold-assignment seeds 0..S-1")
    ap.add_argument("--boot", type=int, default=10000, help="bootstrap resamples")
    ap.add_argument("--out", default=str(HERE / "model_comparison.md"))
    args = ap.parse_args()
    t0 = time.perf_counter()

    run, fixed = Path(args.run), Path(args.fixed)
    s_run, s_fix = _settings(run), _settings(fixed)
    if s_fix.gamma != "fixed":
        raise SystemExit(f"{fixed}: run.json says gamma {s_fix.gamma!r}, expected 'fixed'")
    same = {k: (getattr(s_run, k), getattr(s_fix, k)) for k in ("pop", "iters", "seed",
                                                                "method", "cal_fraction")}
    if any(a != b for a, b in same.values()):
        raise SystemExit(f"the two runs differ in {same}")
    params = pd.read_csv(run / "params.csv")
    pfix = pd.read_csv(fixed / "params.csv")
    batch = load_pairs(args.data, paper_filter=True)
    runs = runs_from_params(params, ["idm+", "idmts"], s_run) + runs_from_params(
        pfix, ["idmts"], s_fix)
    seeds = tuple(range(args.seeds))
    per_pair = per_pair_measures(batch, runs, s_run, args.folds, seeds)
    table = compare(per_pair, runs, args.boot)
    write_atomic(Path(args.out).with_suffix(".csv"),
                 table.to_csv(index=False, float_format="%.6g"))

    # baseline (no NGSIM data: the paper's Table 5 means) and upper bound (own set, whole pair)
    drivers = batch.driver_keys()
    ref = {}
    lines = ["| gap RMSE over the whole pair (m) | model | mean | median | difference to "
             "IDM+, mean [95 %] |", "|---|---|---|---|---|"]
    for label, src in (("baseline: paper Table 5 means (no fit)", "paper"),
                       ("held-out drivers: CV median set", "cv"),
                       ("upper bound: own calibrated set", "own")):
        for r in runs:
            if src == "paper":
                if "gamma 3" in r.label:
                    continue
                X = np.array([paper_mean_params("5", r.model)[f] for f in model_fields(r.model)])
                x = goodness_of_fit(r.model, batch, X)["rmse_gap"]
            elif src == "cv":
                x = per_pair[(per_pair.evaluation == "cv_driver") & (per_pair.model == r.label)
                             & (per_pair.measure == "rmse_gap")]["value"].to_numpy()
            else:
                rows = r.params.set_index("pair_id").loc[batch.keys()].reset_index()
                x = goodness_of_fit(r.model, batch, rows[list(model_fields(r.model))]
                                    .to_numpy(float))["rmse_gap"]
            diff = ""
            if r.label == "IDM+":
                ref[src] = x
            else:
                b = paired_bootstrap(x - ref[src], drivers, args.boot)
                diff = f"{b['mean']:+.3f} [{b['mean_lo']:+.3f}, {b['mean_hi']:+.3f}]"
            lines.append(f"| {label} | {r.label} | {np.mean(x):.3f} | {np.median(x):.3f} | "
                         f"{diff} |")
    # spread of the CV result over the fold assignments
    cv_seed = {r.label: cv_by_driver(batch, r, args.folds, seeds)["by_seed"] for r in runs}
    spread = []
    for r in runs[1:]:
        d = (cv_seed[r.label] - cv_seed["IDM+"]).mean(axis=1)
        spread.append(f"{r.label} - IDM+ from {d.min():+.3f} to {d.max():+.3f} m")
    # relative calibration gain per pair (its median is the 'median relative gain')
    cal = per_pair[(per_pair.evaluation == "calibration") & (per_pair.measure == "rmse_gap")]
    wide = cal.pivot_table(index="pair_id", columns="model", values="value")
    rel = (wide["IDM+"] - wide["IDMTS"]) / wide["IDM+"]
    rb = paired_bootstrap(rel.to_numpy(), wide.index.astype(str).to_numpy(), args.boot)

    vers = ", ".join(f"{p} {version(p)}" for p in ("numpy", "numba", "scipy", "pandas"))
    head = (f"Generated by `python experiments/calibration/model_comparison.py` "
            f"({args.folds} folds, {len(seeds)} fold seeds, {args.boot} bootstrap resamples; "
            f"{len(batch)} pairs, {len(set(drivers))} drivers; Python "
            f"{platform.python_version()}, {vers}; {time.perf_counter() - t0:.0f} s).\n\n")
    body = ("### Baseline, held-out drivers and upper bound\n\n" + "\n".join(lines) + "\n\n"
            f"Mean held-out difference over the {len(seeds)} fold assignments: "
            + "; ".join(spread) + ".\n\n"
            f"Relative calibration gain of IDMTS, (IDM+ - IDMTS) / IDM+ per pair: mean "
            f"{rb['mean']:.2%} [{rb['mean_lo']:.2%}, {rb['mean_hi']:.2%}], median "
            f"{rb['median']:.2%} [{rb['median_lo']:.2%}, {rb['median_hi']:.2%}].\n\n"
            + comparison_markdown(table, per_pair) + "\n")
    out = Path(args.out)
    text = out.read_text() if out.exists() else "# Model comparison\n\n"
    start, end = "<!-- table -->\n", "<!-- /table -->\n"
    if start in text and end in text:
        text = text[:text.index(start) + len(start)] + head + body + text[text.index(end):]
    else:
        text = text + start + head + body + end
    write_atomic(out, text)
    print(head + body)


if __name__ == "__main__":
    main()
