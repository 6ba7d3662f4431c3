name: dqn_highway
algo: dqn
env: idmts/highway-v1
env_config: {}              # 3 lanes, 20 IDMTS vehicles from ngsim_i80, 40 s episodes
n_envs: 1
vec_env: dummy
seed: 0
total_timesteps: 20000      # highway-env steps are slow (~25 agent steps/s with 20 vehicles)
policy: MlpPolicy
hyperparams:                # the usual highway-env DQN settings
  learning_rate: 5.0e-4
  buffer_size: 15000
  learning_starts: 200
  batch_size: 32
  gamma: 0.8
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 50
  exploration_fraction: 0.7
  policy_kwargs: {net_arch: [256, 256]}
eval: {freq: 5000, episodes: 3, deterministic: true}
checkpoint: {freq: 5000}
torch_threads: 1
