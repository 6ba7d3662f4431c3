# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: loc/scale are the table's mean/std taken as the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: simulator_normal_idmts
model: idmts
source: "Kashifi, IDMTS paper, Table 3 (driving simulator, normal driving), IDMTS columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {v0: [33.93, 120.0]}
parameters:
  a: {dist: truncnorm, loc: 3.55, scale: 0.68, min: 1.06, max: 4.0}  # draws: mean 3.26, std 0.495
  b: {dist: truncnorm, loc: 3.72, scale: 1.15, min: 0.87, max: 4.5}  # draws: mean 3.26, std 0.804
  s0: {dist: truncnorm, loc: 6.2, scale: 3.1, min: 1.0, max: 10.0}  # draws: mean 5.87, std 2.24
  v0: {dist: truncnorm, loc: 79.06, scale: 27.2, min: 33.93, max: 108.0}  # draws: mean 74.8, std 18.7
  T: {dist: truncnorm, loc: 1.29, scale: 0.78, min: 0.2, max: 3.0}  # draws: mean 1.39, std 0.636
  delta: {dist: truncnorm, loc: 0.59, scale: 0.3, min: 0.04, max: 0.9}  # draws: mean 0.531, std 0.212
  # The paper reports gamma's mode (3) and std (0.92) only; these probabilities
  # have mode 3 and std 0.910 (mean 2.85); they are a choice, not data.
  gamma: {dist: categorical, values: [1, 2, 3, 4], probs: [0.1, 0.2, 0.45, 0.25]}
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
