# Driver population transcribed from the paper's calibration table (per-trajectory
# statistics). truncnorm: loc/scale are the table's mean/std taken as the underlying normal,
# truncated to the table's [min, max] (intersected with the bounds below).
name: ngsim_i80_idmplus
model: idm+
source: "Kashifi, IDMTS paper, Table 5 (NGSIM I-80, 396 leader-follower pairs), IDM+ columns"
units: {v0: km/h}
# The table's minimum lies below the paper's Table 2 calibration bound, so the
# bound is widened to the reported range for that field (km/h for v0).
bounds: {s0: [0.5, 10.0]}
parameters:
  a: {dist: truncnorm, loc: 2.16, scale: 1.23, min: 0.73, max: 4.0}  # draws: mean 2.27, std 0.834
  b: {dist: truncnorm, loc: 2.92, scale: 1.39, min: 0.5, max: 4.5}  # draws: mean 2.72, std 0.992
  s0: {dist: truncnorm, loc: 2.23, scale: 1.57, min: 0.5, max: 4.3}  # draws: mean 2.33, std 0.992
  v0: {dist: truncnorm, loc: 96.76, scale: 25.17, min: 54.16, max: 113.99}  # draws: mean 88.9, std 15.3
  T: {dist: truncnorm, loc: 2.06, scale: 0.54, min: 0.5, max: 2.5}  # draws: mean 1.87, std 0.403
  capacity: {value: 1.0}   # nominal task capacity (not calibrated in the paper)
