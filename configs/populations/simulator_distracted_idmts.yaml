# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: loc/scale are the table's mean/std taken as the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: simulator_distracted_idmts
model: idmts
source: "Kashifi, IDMTS paper, Table 4 (driving simulator, distracted driving: phone conversation), IDMTS columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {v0: [27.55, 120.0]}
parameters:
  a: {dist: truncnorm, loc: 3.09, scale: 1.05, min: 0.69, max: 4.0}  # draws: mean 2.77, std 0.759
  b: {dist: truncnorm, loc: 3.73, scale: 1.08, min: 0.9, max: 4.5}  # draws: mean 3.31, std 0.772
  s0: {dist: truncnorm, loc: 6.13, scale: 2.77, min: 1.0, max: 10.0}  # draws: mean 5.88, std 2.16
  v0: {dist: truncnorm, loc: 77.81, scale: 26.04, min: 27.55, max: 108.0}  # draws: mean 73.5, std 19.4
  T: {dist: truncnorm, loc: 1.55, scale: 0.85, min: 0.2, max: 3.0}  # draws: mean 1.57, std 0.671
  delta: {dist: truncnorm, loc: 0.6, scale: 0.26, min: 0.05, max: 0.9}  # draws: mean 0.551, std 0.199
  # The paper reports gamma's mode (3) and std (0.98) only; these probabilities
  # have mode 3 and std 0.980 (mean 2.80); they are a choice, not data.
  gamma: {dist: categorical, values: [1, 2, 3, 4], probs: [0.15, 0.15, 0.45, 0.25]}
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
