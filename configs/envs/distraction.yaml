# idmts/distraction-v1: deliver (1) or hold (0) the oldest pending secondary task of an IDMTS ego
# driver in highway traffic. Written by `python -m idmts_env.envs.spec --write` from the env's spec:
# these are the defaults. Every key is optional; gym.make('idmts/distraction-v1', config=...)
# rejects unknown keys by name. Every other key of highway-env's highway-v0 keeps highway-env's
# default.
population: ngsim_i80         # the traffic's drivers: a population name (configs/populations), a
                              # path, or a mapping of that layout
other_vehicles_type: null     # null: the IDMTS (or IDM+) class bound to population; else any dotted
                              # vehicle class path
ego_population: ngsim_i80     # the ego driver is drawn from this population ...
ego_driver: null              # ... then these DriverParams fields override the draw, e.g. {delta:
                              # 0.8}
# tasks: task kinds (name, demand in units of task capacity, mean_duration and sd_duration in s of a lognormal, share of the arrivals); default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), half each
tasks: [{name: phone_call, demand: 0.3, mean_duration: 20.0, sd_duration: 10.0, share: 0.5}, {name: message, demand: 0.5, mean_duration: 5.0, sd_duration: 2.0, share: 0.5}]
task_rate: 0.1                # 1/s; Poisson arrival rate of tasks
max_pending: 3                # tasks waiting at most (an arrival at a full queue expires)
max_wait: 30.0                # s; waiting time after which a pending task expires
mode: additive                # how a task acts: its demand adds to the driver's (additive), the
                              # driver takes a distracted parameter set (switch), or both
# distracted_population: the distracted parameter sets of switch and both (quantile-coupled to the ego's draw)
distracted_population: simulator_distracted_idmts
impairment: null              # how a delivered task's kind impairs the driver's perception
                              # (impairment_from_config): null off, "default" per task kind, or a
                              # mapping
delivery_reward: 1.0          # reward per delivered task
ttc_threshold: 2.0            # s; TTC below which the TTC penalty applies
ttc_penalty: 1.0              # reward weight of a step with a TTC below ttc_threshold
hard_braking: -3.0            # m/s2; an applied acceleration below this is a hard-braking event
hard_braking_penalty: 1.0     # reward weight of a step with hard braking
collision_penalty: 10.0       # reward weight of the ego's crash
expiry_penalty: 0.0           # reward weight per expired task
terminate_on_collision: true  # end the episode when the ego crashes
lanes_count: 3                # lanes (highway-v0: 4)
vehicles_count: 15            # traffic vehicles (highway-v0: 50)
simulation_frequency: 10      # Hz; simulation frames per s (highway-v0: 15)
policy_frequency: 1           # Hz; agent steps per s
duration: 60                  # s; episode length (highway-v0: 40)
