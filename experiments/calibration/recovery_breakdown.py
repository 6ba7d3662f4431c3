"""Breakdowns of the recovery runs in experiments/calibration/recovery/ (run_recovery.sh).

Prints, per configuration: the residual autocorrelation and effective sample size estimated
at the calibrated optimum against the noise's; delta's identification, coverage and error
split by whether the true trajectory switches between CFR and BAR; the recovery error of the
BAR time gap T_B = T (1 - delta)^(-1/gamma) against that of T; and how often the calibrated
estimate lies outside its own interval (the profile found a better fit than the calibration).

    .venv/bin/python experiments/calibration/recovery_breakdown.py
"""

from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent / "recovery"


def time_gap_bar(w: pd.DataFrame, kind: str) -> pd.Series:
    """T_B = T (1 - delta)^(-1/gamma) (s) of the truths or the estimates."""
    return w[kind, "T"] * (1 - w[kind, "delta"]) ** (-1 / w[kind, "gamma"])


def main() -> None:
    for d in sorted(p for p in HERE.iterdir() if (p / "recovery.csv").exists()):
        r = pd.read_csv(d / "recovery.csv", keep_default_na=False, na_values=[""])
        pairs = r.drop_duplicates(["seed", "pair_id"])
        print(f"## {d.name}: {len(pairs)} synthetic pairs")
        print(f"residual r1 at the optimum: median {pairs.r1.median():.3f} "
              f"(IQR {pairs.r1.quantile(0.25):.3f}-{pairs.r1.quantile(0.75):.3f}); "
              f"n_eff median {pairs.n_eff.median():.1f}; calibration RMSE median "
              f"{pairs.rmse_cal.median():.3f} m")
        out = (r.estimate < r.lo - 1e-9) | (r.estimate > r.hi + 1e-9)
        print(f"estimate outside its own interval: {int(out.sum())} of {len(r)} rows, "
              f"{r[out].drop_duplicates(['seed', 'pair_id']).shape[0]} pairs")
        if "delta" not in set(r.param):
            print()
            continue
        print(f"trajectories switching CFR <-> BAR: {100 * pairs.switches.mean():.0f} %; "
              f"never in BAR: {100 * (pairs.bar_share == 0).mean():.0f} %")
        dl = r[r.param == "delta"]
        for sw, g in dl.groupby("switches"):
            ident = g[g.identified]
            cov = ident.covered.mean() if len(ident) else np.nan
            print(f"delta, switches={sw}: {len(g)} pairs, identified "
                  f"{100 * g.identified.mean():.0f} %, coverage of identified {100 * cov:.0f} % "
                  f"of {len(ident)}, median |error|/width {100 * g.rel_error.median():.0f} %")
        w = r.pivot_table(index=["seed", "pair_id"], columns="param",
                          values=["truth", "estimate"])

        rel_tb = (time_gap_bar(w, "estimate") / time_gap_bar(w, "truth") - 1).abs()
        rel_t = (w["estimate", "T"] / w["truth", "T"] - 1).abs()
        sw = pairs.set_index(["seed", "pair_id"]).switches.reindex(rel_tb.index)
        print(f"median |relative error| of T: {100 * rel_t.median():.1f} %, of T_B: "
              f"{100 * rel_tb.median():.1f} % (switching {100 * rel_tb[sw].median():.1f} %, "
              f"not switching {100 * rel_tb[~sw].median():.1f} %)")
        print()


if __name__ == "__main__":
    main()
