# idmts/platoon-v1: a Sugiyama-style ring road of IDMTS drivers; the agent drives vehicle 0
# (continuous acceleration). Written by `python -m idmts_env.envs.spec --write` from the env's spec:
# these are the defaults. Every key is optional; gym.make('idmts/platoon-v1', config=...) rejects
# unknown keys by name.
n_vehicles: 22                # vehicles on the ring
ring_length: 230.0            # m; ring circumference (Sugiyama et al. 2008)
vehicle_length: 5.0           # m; length of every vehicle
model: idmts                  # the drivers' law (model_id)
population: null              # null: every driver DEFAULT_DRIVER; a population name, path or
                              # mapping (sampled per episode); a DriverParams of one or n_vehicles
                              # drivers; or a mapping of DriverParams fields overriding
                              # DEFAULT_DRIVER
driver_overrides: null        # DriverParams fields set on every sampled driver, e.g. {delta: 0.8}
distraction: null             # a make_schedule config or DistractionSchedule (additive demand;
                              # switch/both modes swap in the distracted parameter set)
impairment: null              # how the schedule's tasks impair the drivers while they last
                              # (impairment_from_config; needs a distraction)
controlled_vehicle: 0         # index of the agent's vehicle; null: an all-human ring whose actions
                              # are ignored
dt: 0.1                       # s; integration step
action_repeat: 5              # integration steps per agent step
duration: 300.0               # s; control time per episode
warmup: 60.0                  # s; all-human driving after reset, in which waves form
initial_jitter: 1.0           # m; uniform noise on the start positions (below half the mean gap)
initial_speed: null           # m/s; start speed; null: each driver's equilibrium speed at the mean
                              # gap
max_accel: 1.5                # m/s2; acceleration of action +1
max_decel: 3.0                # m/s2; deceleration of action -1
hard_braking: -3.0            # m/s2; an applied acceleration below this is a hard-braking event
speed_scale: 10.0             # m/s; speed normalisation of observation and reward
speed_reward: 1.0             # reward weight of the mean speed (throughput)
speed_std_penalty: 1.0        # reward weight of the speed spread (wave size)
accel_penalty: 0.05           # reward weight of the squared ego acceleration
jerk_penalty: 0.1             # reward weight of the squared change of ego acceleration
headway_penalty: 1.0          # reward weight of a gap below min_gap + v min_time_headway
min_time_headway: 1.0         # s; time headway of the headway penalty
min_gap: 2.0                  # m; standstill gap of the headway penalty
ttc_penalty: 1.0              # reward weight of a TTC below ttc_threshold
ttc_threshold: 3.0            # s; TTC below which the TTC penalty applies
hard_braking_penalty: 0.1     # reward weight per hard-braking event
collision_penalty: 10.0       # reward weight per new collision
collision_time_penalty: 2.0   # 1/s; reward weight per s of control time a collision ends early
terminate_on_collision: true  # end the episode at a collision
safety: null                  # cap of the commanded acceleration: null none; "human" the vehicle's
                              # own driver law; "gipps" Gipps' (1981) safe speed with b = max_decel
screen_size: 400              # px; side of the rgb_array picture
