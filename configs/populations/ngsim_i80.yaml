# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: loc/scale are the table's mean/std taken as the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: ngsim_i80
model: idmts
source: "Kashifi, IDMTS paper, Table 5 (NGSIM I-80, 396 leader-follower pairs), IDMTS columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {s0: [0.5, 10.0]}
parameters:
  a: {dist: truncnorm, loc: 2.31, scale: 1.15, min: 0.72, max: 4.0}  # draws: mean 2.33, std 0.824
  b: {dist: truncnorm, loc: 2.52, scale: 1.24, min: 0.5, max: 4.5}  # draws: mean 2.51, std 0.967
  s0: {dist: truncnorm, loc: 2.26, scale: 1.28, min: 0.5, max: 5.23}  # draws: mean 2.44, std 1.05
  v0: {dist: truncnorm, loc: 99.46, scale: 23.39, min: 54.87, max: 115.54}  # draws: mean 91.4, std 15
  T: {dist: truncnorm, loc: 1.65, scale: 0.58, min: 0.51, max: 2.5}  # draws: mean 1.6, std 0.466
  delta: {dist: truncnorm, loc: 0.6, scale: 0.29, min: 0.0, max: 0.9}  # draws: mean 0.535, std 0.213
  # The paper reports gamma's mode (3) and std (1.06) only; these probabilities
  # have mode 3 and std 1.052 (mean 2.82); they are a choice, not data.
  gamma: {dist: categorical, values: [1, 2, 3, 4], probs: [0.18, 0.12, 0.4, 0.3]}
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
