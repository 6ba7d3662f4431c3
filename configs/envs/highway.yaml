# idmts/highway-v0: highway-env's highway with IDMTS traffic. Keys below are this package's
# additions and changed defaults; every other highway-v0 key (observation, action, rewards,
# ego_spacing, ...) keeps highway-env's default. gym.make("idmts/highway-v0", config=...)
# rejects unknown keys by name. SI units.
population: ngsim_i80        # configs/populations name, a path, or a mapping of that layout
other_vehicles_type: null    # null = IDMTS (or IDM+) class bound to "population"
distraction: null            # make_schedule config, e.g. {type: fixed, intervals: [[20, 60]], demand: 0.3}
                             # or {type: stochastic} (naturalistic tasks), {type: fixed, ..., mode: switch,
                             # distracted: simulator_distracted_idmts} (parameter switching)
impairment: null             # null = off; "default" = per task kind (idmts_env.impairment), or a mapping
hard_braking: -3.0           # m/s2, applied acceleration below this counts as a hard-braking event
lanes_count: 3
vehicles_count: 20
simulation_frequency: 10     # Hz
policy_frequency: 1          # Hz
duration: 40                 # s
