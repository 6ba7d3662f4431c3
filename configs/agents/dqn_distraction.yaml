name: dqn_distraction
algo: dqn
env: idmts/distraction-v1
env_config: {}
n_envs: 1
vec_env: dummy
seed: 0
total_timesteps: 30000
policy: MlpPolicy
hyperparams:
  learning_rate: 5.0e-4
  buffer_size: 30000
  learning_starts: 500
  batch_size: 64
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.5
  exploration_final_eps: 0.02
  policy_kwargs: {net_arch: [128, 128]}
eval: {freq: 5000, episodes: 3, deterministic: true}
checkpoint: {freq: 10000}
torch_threads: 1
