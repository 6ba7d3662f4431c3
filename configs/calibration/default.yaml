# Defaults of `idmts calibrate` (flags override them). Paper setting: WOA, population 200,
# 100 iterations (Kashifi, IDMTS paper, §5.3); bounds of Table 2. The defaults are defined in
# idmts_env/calibration/settings.py (CalibrationSettings, RUN_DEFAULTS); a test checks that
# this file lists the same values.
models: idm+,idmts
pop: 200
iters: 100
seed: 0
method: woa+polish        # woa | woa+polish | de | de+polish
islands: 8                # WOA pods of pop/islands whales, each with its own best (1 = original)
greedy: false             # per-whale elitist WOA variant
polish_method: pattern    # pattern (all pairs in lockstep) | L-BFGS-B | Nelder-Mead (scipy, per pair)
polish_starts: 8          # distinct points polished per pair (pod bests, gamma-level bests)
polish_maxfev: 800        # objective evaluations per polish start
polish_kicks: 2           # pattern: restart rounds around each pair's best (8 starts each)
kick_size: 0.3            # pattern: restart draws, share of each bound's width
polish_finish: 300        # pattern: final L-BFGS-B evaluations on each pair's best point
uncertainty: none         # none | profile (90 % profile intervals, intervals.csv) | bootstrap | mcmc
profile_points: 21        # profile grid points per continuous parameter across its bounds
profile_maxfev: 150       # pattern-search evaluations per profile point's re-optimisation
profile_finish: 300       # then lockstep BFGS evaluations per profile point
mcmc_walkers: 24          # mcmc: ensemble walkers per pair (even, >= 2 x parameters)
mcmc_steps: 5000          # mcmc: steps per walker, burn-in included
mcmc_burn: 1000           # mcmc: first steps discarded
mcmc_thin: 20             # mcmc: every 20th step after burn-in stored in posterior_<model>.npz
bootstrap_replicates: 100 # bootstrap: re-calibrated moving-block replicates per pair
gamma: categorical        # categorical {1..gamma_max} (paper) | continuous [1, gamma_max]
gamma_max: 4.0
cal_fraction: 0.7         # first 70 % of each pair calibrates, last 30 % validates
chunk_size: 8             # pairs per chunk (written as soon as it is done)
workers: 1
filter: auto              # auto | paper | all
out: idmts-calibration
population_from: point    # population_<model>.yaml from point (calibrated sets) | posterior (mcmc draws)
