#!/usr/bin/env bash
# Synthetic recovery behind the leaders of the first 30 paper_filter NGSIM I-80 pairs,
# 3 seeds each (90 true drivers per configuration), default calibration (pop 200 x 100,
# 8 islands, pattern polish) and default 90 % profile intervals (21 points).
# Writes experiments/calibration/recovery/<config>/ and the figures under figures/.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=experiments/calibration/recovery
common=(--data data/ngsim_i80_pairs.csv.gz --filter paper --limit 30 --seeds 0-2)
run() {  # name model sd r1 [process tau [more flags]]
  .venv/bin/idmts recovery "${common[@]}" --models "$2" --noise-sd "$3" --noise-r1 "$4" \
    --noise-process "${5:-ar1}" --noise-tau "${6:-1.5}" "${@:7}" --out "$out/$1"
  for f in "$out/$1"/recovery_*.png; do
    mv "$f" "experiments/calibration/figures/recovery_$1.png"
  done
}
run idmts_ar09 idmts 0.3 0.9        # the error model of the profile intervals' own test
run idmplus_ar09 idm+ 0.3 0.9       # baseline: IDM+, without delta and gamma
run idmts_white idmts 0.3 0.0       # upper bound: independent errors (n_eff = n)
run idmts_ar099 idmts 1.0 0.99      # close to the NGSIM residuals (RMSE ~1.3 m, r1 0.998)
run idmts_smooth idmts 1.0 0 smooth 1.5    # like real residuals: smooth, n_eff about 8
run idmplus_smooth idm+ 1.0 0 smooth 1.5
run idmts_smooth_boot idmts 1.0 0 smooth 1.5 --intervals bootstrap --bootstrap-replicates 40
run idmts_residuals idmts 0 0 residuals 1.5     # the real residuals of IDM+ on each leader's own pair
