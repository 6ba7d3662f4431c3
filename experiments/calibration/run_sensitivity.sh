#!/usr/bin/env bash
# Sobol indices of the calibration objective on the first 30 paper_filter NGSIM I-80 pairs:
# IDM+ and IDMTS, N = 2048, the gap RMSE and its logarithm, two sample seeds.
# Writes experiments/calibration/sensitivity/<run>/ and the figures under figures/.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=experiments/calibration/sensitivity
for transform in none log; do
  for seed in 0 1; do
    run="$out/${transform}_seed${seed}"
    .venv/bin/idmts sensitivity --data data/ngsim_i80_pairs.csv.gz --filter paper --limit 30 \
      --models idm+,idmts --n 2048 --transform "$transform" --seed "$seed" --out "$run"
    mv "$run/sobol.png" "experiments/calibration/figures/sobol_${transform}_seed${seed}.png"
  done
done
