# idmts/sumo-workload-v2: deliver (1) or hold (0) the oldest pending secondary task of the ego's
# IDMTS driver in a SUMO scenario. Written by `python -m idmts_env.envs.spec --write` from the env's
# spec: these are the defaults. Every key is optional; gym.make('idmts/sumo-workload-v2',
# config=...) rejects unknown keys by name.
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
ego_speed_mode: 0             # SUMO speed mode of the ego (0: no SUMO check)
traffic_speed_mode: null      # SUMO speed mode of the IDMTS drivers (null: LAW_SPEED_MODE 24, right
                              # of way and the red-light backstop only)
lookahead: 250.0              # m; leader and follower search distance
hard_braking: -3.0            # m/s2; an applied acceleration below this is a hard-braking event
ttc_penalty: 1.0              # reward weight of a TTC below ttc_threshold
ttc_threshold: 3.0            # s; TTC below which the TTC penalty applies
hard_braking_penalty: 0.1     # reward weight per hard-braking event
collision_penalty: 10.0       # reward weight per new collision
# tasks: task kinds (name, demand in units of task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals); default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
tasks: [{name: phone_call, demand: 0.3, mean_duration: 20.0, sd_duration: 10.0, share: 0.5}, {name: message, demand: 0.5, mean_duration: 5.0, sd_duration: 2.0, share: 0.5}]
task_rate: 0.1                # 1/s; Poisson arrival rate of tasks
max_pending: 3                # tasks waiting at most (an arrival at a full queue expires)
max_wait: 30.0                # s; waiting time after which a pending task expires
delivery_reward: 1.0          # reward per delivered task
expiry_penalty: 0.0           # reward weight per expired task
ts_threshold: 0.8             # task saturation of the SaturationGate baseline
terminate_on_collision: true  # end the episode at a collision of the ego
backend: auto                 # libsumo, TraCI, or auto (libsumo when installed and free)
