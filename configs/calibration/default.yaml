# Defaults of `idmts calibrate` (flags override them). Paper setting: WOA, population 200,
# 100 iterations (Kashifi, IDMTS paper, §5.3); bounds of Table 2.
models: idm+,idmts
pop: 200
iters: 100
seed: 0
method: woa+polish        # woa | woa+polish | de | de+polish
islands: 8                # WOA pods of pop/islands whales, each with its own best (1 = original)
greedy: false             # per-whale elitist WOA variant
polish_method: L-BFGS-B   # L-BFGS-B | Nelder-Mead
polish_starts: 8          # distinct points polished per pair (pod bests, gamma-level bests)
polish_maxfev: 300        # objective evaluations per polish start
gamma: categorical        # categorical {1..gamma_max} (paper) | continuous [1, gamma_max]
gamma_max: 4.0
cal_fraction: 0.7         # first 70 % of each pair calibrates, last 30 % validates
chunk_size: 8             # pairs per chunk (written as soon as it is done)
workers: 1
filter: auto              # auto | paper | all
out: idmts-calibration
