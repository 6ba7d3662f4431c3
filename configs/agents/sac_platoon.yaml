name: sac_platoon
algo: sac
env: idmts/platoon-v1
env_config: {}              # ring defaults and reward of configs/envs/platoon.yaml
n_envs: 1
vec_env: dummy
seed: 0
total_timesteps: 50000
policy: MlpPolicy
hyperparams:
  learning_rate: 3.0e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [64, 64]}
eval: {freq: 10000, episodes: 3, deterministic: true}
checkpoint: {freq: 10000}   # the replay buffer is saved with each checkpoint
torch_threads: 1
