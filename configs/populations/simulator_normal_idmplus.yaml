# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: loc/scale are the table's mean/std taken as the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: simulator_normal_idmplus
model: idm+
source: "Kashifi, IDMTS paper, Table 3 (driving simulator, normal driving), IDM+ columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {v0: [32.45, 120.0]}
parameters:
  a: {dist: truncnorm, loc: 3.45, scale: 0.9, min: 0.88, max: 4.0}  # draws: mean 3.05, std 0.634
  b: {dist: truncnorm, loc: 3.67, scale: 1.25, min: 0.85, max: 4.5}  # draws: mean 3.18, std 0.848
  s0: {dist: truncnorm, loc: 6.94, scale: 3.3, min: 1.0, max: 10.0}  # draws: mean 6.18, std 2.24
  v0: {dist: truncnorm, loc: 79.49, scale: 30.37, min: 32.45, max: 108.0}  # draws: mean 74.1, std 19.4
  T: {dist: truncnorm, loc: 1.29, scale: 0.8, min: 0.2, max: 3.0}  # draws: mean 1.39, std 0.643
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
