# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: mean/std are the location/scale of the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: simulator_normal_idmplus
model: idm+
source: "Kashifi, IDMTS paper, Table 3 (driving simulator, normal driving), IDM+ columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {v0: [32.45, 120.0]}
parameters:
  a: {dist: truncnorm, mean: 3.45, std: 0.9, min: 0.88, max: 4.0}
  b: {dist: truncnorm, mean: 3.67, std: 1.25, min: 0.85, max: 4.5}
  s0: {dist: truncnorm, mean: 6.94, std: 3.3, min: 1.0, max: 10.0}
  v0: {dist: truncnorm, mean: 79.49, std: 30.37, min: 32.45, max: 108.0}
  T: {dist: truncnorm, mean: 1.29, std: 0.8, min: 0.2, max: 3.0}
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
