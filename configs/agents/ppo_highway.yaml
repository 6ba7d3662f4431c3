name: ppo_highway
algo: ppo
env: idmts/highway-v1
env_config: {}
n_envs: 2
vec_env: subproc            # slow env steps: two processes on two cores pay off
seed: 0
total_timesteps: 20000
policy: MlpPolicy
hyperparams:
  learning_rate: 5.0e-4
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  gamma: 0.8
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [256, 256]}
eval: {freq: 5000, episodes: 3, deterministic: true}
checkpoint: {freq: 5000}
torch_threads: 1
