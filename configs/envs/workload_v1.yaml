# idmts/workload-v1: deliver (1) or hold (0) the oldest pending secondary task of an IDMTS driver
# behind a recorded NGSIM I-80 leader, with IDMTS followers behind it. Fixed arrivals per seed, a
# delivery credited when its task ends, one task at a time. Written by `python -m
# idmts_env.envs.spec --write` from the env's spec: these are the defaults. Every key is optional;
# gym.make('idmts/workload-v1', config=...) rejects unknown keys by name.
data: null                    # pairs CSV; null: data/ngsim_i80_pairs.csv.gz (else the bundled
                              # sample)
paper_filter: true            # keep the pairs of the paper's filter (passenger-car leader, >= 60 s)
split: train                  # pairs split by follower vehicle
split_seed: 0                 # seed of the split
test_fraction: 0.3            # share of the follower vehicles in the test set
duration: 60.0                # s; episode length (less where the pair's record is shorter)
action_repeat: 5              # integration steps of 0.1 s per agent step
n_followers: 3                # IDMTS drivers behind the managed driver
vehicle_length: 5.0           # m; length of the simulated vehicles (the leader's is recorded)
population: ngsim_i80         # the drivers (managed and followers)
driver: null                  # DriverParams fields set on every driver, e.g. {delta: 0.8}
driver_pool: 4096             # parameter sets drawn once from the population ...
driver_pool_seed: 0           # ... with this seed; each episode draws its drivers from them
# tasks: task kinds (name, demand in units of task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals); default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
tasks: [{name: phone_call, demand: 0.3, mean_duration: 20.0, sd_duration: 10.0, share: 0.5}, {name: message, demand: 0.5, mean_duration: 5.0, sd_duration: 2.0, share: 0.5}]
task_rate: 0.2                # 1/s; Poisson arrival rate of tasks
max_pending: 3                # tasks waiting at most (an arrival at a full queue expires)
max_wait: 30.0                # s; waiting time after which a pending task expires
impairment: default           # how each task kind impairs perception (impairment_from_config):
                              # "default" the per-kind defaults, null none
delivery_reward: 1.0          # reward per delivered task
ttc_threshold: 4.0            # s; TTC* of TET and TIT
tet_penalty: 1.0              # reward weight of the time exposed to TTC <= TTC* (vehicle-s)
tit_penalty: 1.0              # reward weight of the time-integrated TTC deficit (s2)
drac_threshold: 3.35          # m/s2; DRAC above which braking counts as a conflict
drac_penalty: 1.0             # reward weight of the DRAC conflict time (vehicle-s)
hard_braking: -3.0            # m/s2; an applied acceleration below this is a hard-braking event
hard_braking_penalty: 1.0     # reward weight per hard-braking event
collision_penalty: 50.0       # reward weight per collision
expiry_penalty: 0.0           # reward weight per expired task
terminate_on_collision: true  # end the episode at a collision
ts_threshold: 0.8             # task saturation of the threshold rules
calm_decel: 0.5               # m/s2; deceleration of the leader below which traffic counts as calm
                              # (calm-traffic rule)
calm_ttc: 8.0                 # s; TTC above which traffic counts as calm (calm-traffic rule)
oracle_horizon: 0             # look-ahead of the clairvoyant oracle in agent steps (0: to the end
                              # of the longest task)
warmup: 5.0                   # s; driving before the agent acts, without tasks
max_active: 1                 # tasks active at once (a delivery beyond is a no-op; concurrent
                              # tasks' impairments combine as Impairment.combine)
split_by: time                # time: the test set is the last test_fraction of each recording
                              # period and no vehicle (leader or follower) is on both sides;
                              # follower: v0's split by follower vehicle
observation: default          # default: the 16 components of OBS_NAMES_V1; extended: also the
                              # leader's last 5 s, every follower's gap and speed and the time into
                              # the glance under way (OBS_EXTENDED, 43 in all)
