# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: loc/scale are the table's mean/std taken as the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: simulator_distracted_idmplus
model: idm+
source: "Kashifi, IDMTS paper, Table 4 (driving simulator, distracted driving: phone conversation), IDM+ columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {v0: [27.37, 120.0]}
parameters:
  a: {dist: truncnorm, loc: 3.01, scale: 1.12, min: 0.73, max: 4.0}  # draws: mean 2.7, std 0.785
  b: {dist: truncnorm, loc: 3.24, scale: 1.44, min: 0.5, max: 4.5}  # draws: mean 2.86, std 0.983
  s0: {dist: truncnorm, loc: 5.97, scale: 3.2, min: 1.0, max: 10.0}  # draws: mean 5.74, std 2.26
  v0: {dist: truncnorm, loc: 78.74, scale: 30.44, min: 27.37, max: 108.0}  # draws: mean 72.7, std 20.4
  T: {dist: truncnorm, loc: 1.68, scale: 0.93, min: 0.2, max: 3.0}  # draws: mean 1.64, std 0.692
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
