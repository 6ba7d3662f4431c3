# idmts/workload-v0: deliver (1) or hold (0) the oldest pending secondary task of an IDMTS
# driver behind a recorded NGSIM I-80 leader, with IDMTS followers behind it. These are the
# defaults (NGSIMWorkloadEnv.default_config(); a test keeps them equal); unknown keys are
# rejected by name. SI units.
data: null                  # pairs CSV; null = data/ngsim_i80_pairs.csv.gz (else the bundled sample)
paper_filter: true          # keep the pairs of the paper's filter (passenger-car leader, >= 60 s)
split: train                # train | test | all (pairs split by follower vehicle)
split_seed: 0
test_fraction: 0.3          # share of the follower vehicles in the test set
duration: 60.0              # s per episode (less where the pair's record is shorter)
action_repeat: 5            # integration steps of 0.1 s per agent step
n_followers: 3              # IDMTS drivers behind the managed driver (at most 8)
vehicle_length: 5.0         # m (the leader's length is recorded)
population: ngsim_i80       # drivers (managed and followers)
driver: null                # e.g. {delta: 0.8}: set on every driver
driver_pool: 4096           # parameter sets drawn once from the population ...
driver_pool_seed: 0         # ... with this seed; each episode draws its drivers from them
tasks:                      # demand in units of nominal task capacity; durations s
  - {name: phone_call, demand: 0.3, mean_duration: 20.0, sd_duration: 10.0, share: 0.5}
  - {name: message, demand: 0.5, mean_duration: 5.0, sd_duration: 2.0, share: 0.5}
task_rate: 0.2              # arrivals per s (Poisson)
max_pending: 3              # at most 16
max_wait: 30.0              # s before a pending task expires
impairment: default         # idmts_env.impairment.TASK_IMPAIRMENTS per task kind; null = none
# reward per agent step (module docstring of idmts_env/envs/ngsim_workload.py)
delivery_reward: 1.0        # + w * delivered
ttc_threshold: 4.0          # s, TTC* of TET and TIT
tet_penalty: 1.0            # - w * TET (vehicle-s with TTC <= TTC*)
tit_penalty: 1.0            # - w * TIT (s^2)
drac_threshold: 3.35        # m/s2
drac_penalty: 1.0           # - w * vehicle-s with DRAC above the threshold
hard_braking: -3.0          # m/s2
hard_braking_penalty: 1.0   # - w * hard-braking onsets
collision_penalty: 50.0     # - w * collisions
expiry_penalty: 0.0         # - w * expired tasks
terminate_on_collision: true
# baselines
ts_threshold: 0.8           # "TS threshold": deliver while TS <= this
calm_decel: 0.5             # m/s2, "calm traffic": hold while the leader decelerates harder ...
calm_ttc: 8.0               # s, ... or a TTC in the platoon is below this
oracle_horizon: 0           # agent steps per simulated branch; 0 = to the episode's end
warmup: 5.0                 # s the drivers follow the record undistracted and unmeasured before an episode starts
