"""Sobol indices of the calibration objective near each pair's calibrated parameters.

The global indices (run_sensitivity.sh) vary every parameter over the whole Table 2 bounds;
here each continuous parameter varies within +-10 % of its bound's width around the pair's
calibrated value (clipped to the bounds), gamma held at its calibrated category, on the same
30 NGSIM pairs, with the committed calibration (experiments/calibration/ngsim_i80/params.csv).
A parameter with a small local total index barely changes the fit near the optimum, which is
where the calibration has to tell values apart.

    .venv/bin/python experiments/calibration/local_sobol.py

Writes experiments/calibration/sensitivity/local/ and figures/sobol_local.png.
"""

import json
import time
from pathlib import Path

import pandas as pd

from idmts_env.calibration.data import load_pairs
from idmts_env.calibration.pipeline import bounds_for, model_fields
from idmts_env.calibration.report import write_atomic
from idmts_env.calibration.uncertainty.sensitivity import (
    aggregate,
    aggregate_markdown,
    objective_sobol,
    plot_indices,
)

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "experiments" / "calibration" / "sensitivity" / "local"
SHARE, N, SEED = 0.10, 1024, 0


def main() -> None:
    pairs = load_pairs(ROOT / "data" / "ngsim_i80_pairs.csv.gz", paper_filter=True, limit=30)
    params = pd.read_csv(ROOT / "experiments" / "calibration" / "ngsim_i80" / "params.csv")
    t0 = time.perf_counter()
    frames = []
    for model in ("idm+", "idmts"):
        bd = bounds_for(model)
        rows = params[params.model == model].set_index("pair_id")
        for p, key in enumerate(pairs.keys()):
            est = rows.loc[key]
            fixed, bounds = {}, {}
            for j, f in enumerate(model_fields(model)):
                if f == "gamma":
                    fixed[f] = float(est[f])
                    continue
                w = SHARE * (bd[j, 1] - bd[j, 0])
                bounds[f] = (max(bd[j, 0], est[f] - w), min(bd[j, 1], est[f] + w))
            frames.append(objective_sobol(pairs.subset([p]), model, N, fixed=fixed,
                                          bounds=bounds, seed=SEED, num_resamples=500))
    wall = time.perf_counter() - t0
    ind = pd.concat(frames, ignore_index=True)
    agg = aggregate(ind)
    write_atomic(OUT / "indices.csv", ind.to_csv(index=False))
    write_atomic(OUT / "aggregate.csv", agg.to_csv(index=False))
    write_atomic(OUT / "summary.md",
                 f"# Local Sobol indices: +-{100 * SHARE:.0f} % of each bound's width around the "
                 f"calibrated values, gamma fixed\n\n{len(pairs)} pairs, N = {N}, seed {SEED}; "
                 f"wall time {wall:.1f} s.\n\n" + aggregate_markdown(agg) + "\n")
    write_atomic(OUT / "run.json", json.dumps({"share": SHARE, "n": N, "seed": SEED,
                                               "pairs": len(pairs), "wall_s": round(wall, 1)},
                                              indent=1) + "\n")
    plot_indices(ind, ROOT / "experiments" / "calibration" / "figures" / "sobol_local.png",
                 title=f"30 pairs, +-{100 * SHARE:.0f} % of the bounds around the calibrated "
                       f"values, gamma fixed, N={N}")
    print(aggregate_markdown(agg))
    print(f"{wall:.1f} s")


if __name__ == "__main__":
    main()
