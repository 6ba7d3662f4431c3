# idmts/distraction-v0: deliver (1) or hold (0) the oldest pending secondary task of an IDMTS
# ego driver in highway traffic. These are the defaults; unknown keys are rejected by name. SI.
population: ngsim_i80                 # traffic drivers
other_vehicles_type: null             # null = IDMTS class bound to "population"
ego_population: ngsim_i80             # the ego driver is drawn from it ...
ego_driver: null                      # ... then e.g. {delta: 0.8} overrides fields
tasks:                                # demand in units of nominal task capacity; durations s
  - {name: phone_call, demand: 0.3, mean_duration: 20.0, sd_duration: 10.0, share: 0.5}
  - {name: message, demand: 0.5, mean_duration: 5.0, sd_duration: 2.0, share: 0.5}
task_rate: 0.1                        # arrivals per s (Poisson)
max_pending: 3
max_wait: 30.0                        # s before a pending task expires
mode: additive                        # additive | switch | both
distracted_population: simulator_distracted_idmts   # used by switch / both
impairment: null                      # null = off; "default" = per task kind (phone_call, message)
delivery_reward: 1.0
ttc_threshold: 2.0                    # s
ttc_penalty: 1.0
hard_braking: -3.0                    # m/s2
hard_braking_penalty: 1.0
collision_penalty: 10.0
expiry_penalty: 0.0
terminate_on_collision: true
lanes_count: 3
vehicles_count: 15
simulation_frequency: 10
policy_frequency: 1
duration: 60
