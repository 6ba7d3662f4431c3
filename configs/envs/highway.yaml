# idmts/highway-v1: highway-env's highway with IDMTS traffic; the agent drives the ego as in
# highway-v0. Written by `python -m idmts_env.envs.spec --write` from the env's spec: these are the
# defaults. Every key is optional; gym.make('idmts/highway-v1', config=...) rejects unknown keys by
# name. Every other key of highway-env's highway-v0 keeps highway-env's default.
population: ngsim_i80      # the traffic's drivers: a population name (configs/populations), a path,
                           # or a mapping of that layout
other_vehicles_type: null  # null: the IDMTS (or IDM+) class bound to population; else any dotted
                           # vehicle class path
distraction: null          # the traffic's schedule: a make_schedule config (e.g. {type: fixed,
                           # intervals: [[20, 60]], demand: 0.3}, {type: stochastic}) or a
                           # DistractionSchedule; index i is the i-th traffic vehicle in spawn order
impairment: null           # how the schedule's task kinds impair perception
                           # (impairment_from_config): null off, "default" per task kind, or a
                           # mapping
hard_braking: -3.0         # m/s2; an applied acceleration below this is a hard-braking event
lanes_count: 3             # lanes (highway-v0: 4)
vehicles_count: 20         # traffic vehicles (highway-v0: 50)
simulation_frequency: 10   # Hz; simulation frames per s (highway-v0: 15)
policy_frequency: 1        # Hz; agent steps per s
duration: 40               # s; episode length (highway-v0: 40)
