# idmts/platoon-v0: Sugiyama-style ring road of IDMTS drivers, the agent drives vehicle 0.
# Every key is optional (these are the defaults); gym.make("idmts/platoon-v0", config=...)
# rejects unknown keys by name. SI units.
n_vehicles: 22
ring_length: 230.0          # m (Sugiyama et al. 2008)
vehicle_length: 5.0         # m
model: idmts                # idmts | idm+ | idm
population: null            # null = default driver (a 1.0, b 1.5, s0 2, v0 30, T 1.0, delta 0.5, gamma 3);
                            # or a population name (configs/populations), or a dict of DriverParams fields
driver_overrides: null      # e.g. {delta: 0.8}: set on every sampled driver
distraction: null           # make_schedule config, e.g. {type: fixed, intervals: [[60, 120]], demand: 0.3}
impairment: null            # how the schedule's tasks impair the drivers (idmts_env.impairment; needs a distraction)
controlled_vehicle: 0       # null = all-human ring (actions ignored)
dt: 0.1                     # s, integration step
action_repeat: 5            # integration steps per agent step (agent acts every 0.5 s)
duration: 300.0             # s under control per episode
warmup: 60.0                # s of all-human driving after reset
initial_jitter: 1.0         # m, uniform noise on the start positions
initial_speed: null         # m/s; null = each driver's equilibrium speed at the mean gap
max_accel: 1.5              # m/s2, action +1
max_decel: 3.0              # m/s2, action -1
hard_braking: -3.0          # m/s2, applied acceleration below this counts as a hard-braking event
speed_scale: 10.0           # m/s, observation and reward normalisation
# reward per agent step (PlatoonEnv.reward_terms in idmts_env/envs/platoon.py); any finite weights:
speed_reward: 1.0           # + w * mean speed of all vehicles / speed_scale (throughput)
speed_std_penalty: 1.0      # - w * speed spread across vehicles / speed_scale (wave size)
accel_penalty: 0.05         # - w * (ego acceleration / max_decel)^2 (smoothness)
jerk_penalty: 0.1           # - w * (change of ego acceleration / (max_accel + max_decel))^2
headway_penalty: 1.0        # - w * clip((s_safe - gap) / s_safe, 0, 1), s_safe = min_gap + v * min_time_headway
min_time_headway: 1.0       # s (the drivers' T)
min_gap: 2.0                # m (the drivers' s0)
ttc_penalty: 1.0            # - w * clip(1 - TTC / ttc_threshold, 0, 1) of the controlled vehicle
ttc_threshold: 3.0          # s
hard_braking_penalty: 0.1   # - w * hard-braking events (all vehicles)
collision_penalty: 10.0     # - w * new collisions
collision_time_penalty: 2.0 # - w * control time left (s) when a collision ends the episode (1 per agent step)
terminate_on_collision: true
# the reward before the headway/TTC terms: headway_penalty 0, ttc_penalty 0, accel_penalty 0,
# collision_time_penalty 0 (PPO then damps waves by tailgating and crashes)
safety: null                # "human": cap the command by the driver's own law; "gipps": by Gipps' safe speed
screen_size: 400            # pixels, render_mode="rgb_array"
