# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: mean/std are the location/scale of the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: simulator_distracted_idmplus
model: idm+
source: "Kashifi, IDMTS paper, Table 4 (driving simulator, distracted driving: phone conversation), IDM+ columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {v0: [27.37, 120.0]}
parameters:
  a: {dist: truncnorm, mean: 3.01, std: 1.12, min: 0.73, max: 4.0}
  b: {dist: truncnorm, mean: 3.24, std: 1.44, min: 0.5, max: 4.5}
  s0: {dist: truncnorm, mean: 5.97, std: 3.2, min: 1.0, max: 10.0}
  v0: {dist: truncnorm, mean: 78.74, std: 30.44, min: 27.37, max: 108.0}
  T: {dist: truncnorm, mean: 1.68, std: 0.93, min: 0.2, max: 3.0}
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
