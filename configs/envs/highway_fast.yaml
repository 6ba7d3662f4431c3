# idmts/highway-fast-v0: highway-env's highway-v0 with IDMTS traffic, compiled: the agent drives the
# ego as in highway-v0. Written by `python -m idmts_env.envs.spec --write` from the env's spec:
# these are the defaults. Every key is optional; gym.make('idmts/highway-fast-v0', config=...)
# rejects unknown keys by name.
population: ngsim_i80     # the traffic's drivers: a population name (configs/populations), a path,
                          # or a mapping of that layout
driver_pool: 4096         # parameter sets drawn once from the population ...
driver_pool_seed: 0       # ... with this seed; each vehicle draws its driver from them
distraction: null         # the traffic's schedule (additive demand): null, or a make_schedule
                          # config of type fixed (e.g. {type: fixed, intervals: [[20, 60]], demand:
                          # 0.3}) or stochastic (e.g. {type: stochastic}); index i is the i-th
                          # traffic vehicle in spawn order
impairment: null          # how the schedule's task kinds impair perception
                          # (impairment_from_config): null off, "default" per task kind, or a
                          # mapping
hard_braking: -3.0        # m/s2; an applied acceleration below this is a hard-braking event
lanes_count: 3            # lanes (highway-v0: 4, as idmts/highway-v1)
vehicles_count: 20        # traffic vehicles (highway-v0: 50, as idmts/highway-v1)
vehicles_density: 1.0     # traffic density: spacing at spawn 1 / density times highway-env's
                          # default
ego_spacing: 2.0          # the ego's spawn spacing ratio
initial_lane_id: null     # the ego's lane at spawn (0 leftmost); null random
duration: 40.0            # s; episode length
simulation_frequency: 10  # Hz; simulation frames per s (highway-v0: 15, as idmts/highway-v1)
policy_frequency: 1       # Hz; agent steps per s (at most simulation_frequency)
collision_reward: -1.0    # reward weight of a collision
right_lane_reward: 0.1    # reward weight of the (target) lane index / (lanes - 1)
high_speed_reward: 0.4    # reward weight of the forward speed mapped from reward_speed_range to [0,
                          # 1]
lane_change_reward: 0.0   # kept for highway-v0 configs: as in highway-v0 it is not part of the
                          # reward
# reward_speed_range: m/s; forward speeds mapped to 0 and 1
reward_speed_range: [20.0, 30.0]
normalize_reward: true    # map the reward from [collision_reward, high_speed_reward +
                          # right_lane_reward] to [0, 1]
offroad_terminal: false   # terminate when the ego leaves the road
# observation: highway-env's observation config: type Kinematics with its keys (vehicles_count, features, features_range, absolute, order sorted, normalize, clip, see_behind), or TimeToCollision (horizon, s; with DiscreteMetaAction)
observation: {type: Kinematics}
# action: highway-env's action config: DiscreteMetaAction (longitudinal, lateral, target_speeds) or ContinuousAction (acceleration_range, steering_range, speed_range, longitudinal, lateral, clip)
action: {type: DiscreteMetaAction}
screen_width: 600         # px; rendered picture width
screen_height: 150        # px; rendered picture height
scaling: 5.5              # px/m; rendered pixels per metre
