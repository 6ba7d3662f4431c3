name: calibrated_idmts
model: idmts
source: idmts calibrate on ngsim_i80_pairs.csv.gz (paper_filter pairs, 115 pairs), woa+polish pop 200
  x 100
notes: '115 calibrated drivers (one per pair); summary, SI units:

  a: mean 1.87, std 1.296, min 0.5, max 4; identified (90 % profile interval) on 3% of the pairs: not
  calibrated, drawn independently from the spread of the estimates (parameters:)

  b: mean 1.345, std 1.407, min 0.5, max 4.5; identified (90 % profile interval) on 0% of the pairs: not
  calibrated, drawn independently from the spread of the estimates (parameters:)

  s0: mean 3.685, std 2.15, min 1, max 10; identified (90 % profile interval) on 2% of the pairs: not
  calibrated, drawn independently from the spread of the estimates (parameters:)

  v0: mean 17.79, std 7.692, min 10, max 33.33; identified (90 % profile interval) on 0% of the pairs:
  not calibrated, drawn independently from the spread of the estimates (parameters:)

  T: mean 0.9457, std 0.5406, min 0.2, max 2.331; identified (90 % profile interval) on 10% of the pairs:
  not calibrated, drawn independently from the spread of the estimates (parameters:)

  delta: mean 0.3943, std 0.3453, min 0, max 0.9; identified (90 % profile interval) on 0% of the pairs:
  not calibrated, drawn independently from the spread of the estimates (parameters:)

  gamma: mean 2.504, std 1.231, min 1, max 4, counts 1: 35, 2: 24, 3: 19, 4: 37; identified (90 % profile
  interval) on 0% of the pairs: not calibrated, drawn independently from the spread of the estimates (parameters:)

  rule: a parameter identified on >= 50% of the pairs keeps its per-driver values (bootstrap rows); any
  other is drawn independently: truncated normal with the mean and std of the estimates within the bounds
  (gamma: its category frequencies). The spread of non-identified estimates mixes drivers'' differences
  and estimation error: an assumption, not a measurement

  pair ids: 0, 1, 2, 3, 4, 11, 15, 16, 18, 22, 23, 24, 35, 36, 38, 44, 45, 46, 47, 48, 50, 55, 59, 60,
  62, 64, 66, 67, 68, 69, 70, 71, 72, 73, 74, 77, 80, 81, 82, 83, 84, 85, 89, 91, 92, 94, 96, 99, 100,
  102, 103, 106, 108, 109, 110, 112, 122, 123, 126, 129, 130, 132, 134, 138, 141, 142, 145, 147, 148,
  150, 154, 155, 157, 159, 161, 164, 165, 167, 168, 170, 173, 175, 176, 177, 178, 180, 181, 183, 184,
  185, 188, 189, 190, 192, 195, 197, 198, 200, 203, 204, 205, 208, 209, 210, 212, 214, 215, 216, 219,
  221, 222, 224, 225, 226, 227'
parameters:
  a: {dist: truncnorm, mean: 1.870156547732854, std: 1.2961504858639046, min: 0.5, max: 4.0}
  b: {dist: truncnorm, mean: 1.3453274323902258, std: 1.4069163848040314, min: 0.5, max: 4.5}
  s0: {dist: truncnorm, mean: 3.6853104259436393, std: 2.1497658783758524, min: 1.0, max: 10.0}
  v0: {dist: truncnorm, mean: 17.790246236613108, std: 7.692164869653278, min: 10.0, max: 33.333333333333336}
  T: {dist: truncnorm, mean: 0.9456735740788134, std: 0.540626420855237, min: 0.2, max: 3.0}
  delta: {dist: truncnorm, mean: 0.3942544411600402, std: 0.345270607297748, min: 0.0, max: 0.9}
  gamma:
    dist: categorical
    values: [1, 2, 3, 4]
    probs: [0.30434782608695654, 0.20869565217391303, 0.16521739130434782, 0.3217391304347826]
