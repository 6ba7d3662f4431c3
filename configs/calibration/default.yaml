# Defaults of `idmts calibrate` (flags override them). Paper setting: WOA, population 200,
# 100 iterations (Kashifi, IDMTS paper, §5.3); bounds of Table 2.
models: idm+,idmts
pop: 200
iters: 100
seed: 0
method: woa+polish        # woa | woa+polish | de | de+polish
polish_method: L-BFGS-B   # L-BFGS-B | Nelder-Mead
polish_maxfev: 600        # objective evaluations of the polish per pair
gamma: categorical        # categorical {1..gamma_max} (paper) | continuous [1, gamma_max]
gamma_max: 4.0
cal_fraction: 0.7         # first 70 % of each pair calibrates, last 30 % validates
chunk_size: 8             # pairs per chunk (written as soon as it is done)
workers: 1
filter: auto              # auto | paper | all
out: idmts-calibration
