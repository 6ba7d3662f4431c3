#!/usr/bin/env bash
# Train every recipe of configs/agents with a budget of ${BUDGET:-5000} env steps into
# ${OUT:-runs/agents}, then evaluate each on ${EPISODES:-3} episodes against the baselines.
set -euo pipefail
cd "$(dirname "$0")/.."
BUDGET=${BUDGET:-5000}
OUT=${OUT:-runs/agents}
EPISODES=${EPISODES:-3}
for cfg in configs/agents/*.yaml; do
    name=$(basename "$cfg" .yaml)
    idmts train --config "$cfg" --timesteps "$BUDGET" --out "$OUT/$name" --no-progress
    idmts evaluate --model "$OUT/$name" --episodes "$EPISODES" --markdown "$OUT/$name/eval.md"
done
