# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: mean/std are the location/scale of the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: ngsim_i80_idmplus
model: idm+
source: "Kashifi, IDMTS paper, Table 5 (NGSIM I-80, 396 leader-follower pairs), IDM+ columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {s0: [0.5, 10.0]}
parameters:
  a: {dist: truncnorm, mean: 2.16, std: 1.23, min: 0.73, max: 4.0}
  b: {dist: truncnorm, mean: 2.92, std: 1.39, min: 0.5, max: 4.5}
  s0: {dist: truncnorm, mean: 2.23, std: 1.57, min: 0.5, max: 4.3}
  v0: {dist: truncnorm, mean: 96.76, std: 25.17, min: 54.16, max: 113.99}
  T: {dist: truncnorm, mean: 2.06, std: 0.54, min: 0.5, max: 2.5}
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
