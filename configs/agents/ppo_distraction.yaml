name: ppo_distraction
algo: ppo
env: idmts/distraction-v1
env_config: {}
n_envs: 2
vec_env: subproc
seed: 0
total_timesteps: 30000
policy: MlpPolicy
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.95
  ent_coef: 0.01
  policy_kwargs: {net_arch: [128, 128]}
eval: {freq: 5000, episodes: 3, deterministic: true}
checkpoint: {freq: 10000}
torch_threads: 1
