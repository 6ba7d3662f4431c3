# idmts/sumo-v2: one ego vehicle's acceleration inside a SUMO scenario amid IDMTS drivers. Written
# by `python -m idmts_env.envs.spec --write` from the env's spec: these are the defaults. Every key
# is optional; gym.make('idmts/sumo-v2', config=...) rejects unknown keys by name.
scenario: ring                # the SUMO scenario written for each env
step_length: 0.1              # s; SUMO's step
action_repeat: 5              # SUMO steps per agent step
warmup: 20.0                  # s; SUMO time before the agent acts (the ego follows its IDMTS
                              # driver)
duration: 60.0                # s; control time per episode
model: idmts                  # the traffic's law (model_name)
population: ngsim_i80         # the traffic's drivers and the ego's draw: a population name, path or
                              # mapping
distraction: null             # the traffic's schedule (a make_schedule config; additive only)
ego_driver: null              # DriverParams fields overriding the ego's draw from population, e.g.
                              # {delta: 0.8}
ego_control: agent            # who drives the ego: the agent's action or its own IDMTS driver
ego_speed_mode: 0             # SUMO speed mode of the ego (0: no SUMO check)
traffic_speed_mode: null      # SUMO speed mode of the IDMTS drivers (null: LAW_SPEED_MODE 24, right
                              # of way and the red-light backstop only)
lookahead: 250.0              # m; leader and follower search distance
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
terminate_on_collision: true  # end the episode at a collision of the ego
backend: auto                 # libsumo, TraCI, or auto (libsumo when installed and free)
