name: dqn_highway_fast
algo: dqn
env: idmts/highway-fast-v0
env_config: {}
n_envs: 1
vec_env: native
seed: 0
total_timesteps: 200000
policy: MlpPolicy
hyperparams:                # dqn_highway's: the usual highway-env DQN settings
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
eval: {freq: 20000, episodes: 5, deterministic: true}
checkpoint: {freq: 50000}
torch_threads: 1
notes: >
  dqn_highway's hyperparameters (highway-env's DQN example: gamma 0.8, [256, 256], one
  gradient step per env step) on idmts/highway-fast-v0's compiled env. Ten times
  dqn_highway's budget; the gradient steps take most of the time.
