name: ppo_highway_fast
algo: ppo
env: idmts/highway-fast-v0
env_config: {}
n_envs: 16
vec_env: native
seed: 0
total_timesteps: 200000
policy: MlpPolicy
hyperparams:
  learning_rate: 5.0e-4
  n_steps: 64
  batch_size: 256
  n_epochs: 10
  gamma: 0.8
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [256, 256]}
eval: {freq: 20000, episodes: 5, deterministic: true}
checkpoint: {freq: 50000}
torch_threads: 1
notes: >
  ppo_highway's hyperparameters (highway-env's PPO example: gamma 0.8, [256, 256]) on
  idmts/highway-fast-v0's compiled vector env (16 copies, one process; 1,024 env steps per
  rollout). Ten times ppo_highway's budget, in about the time the policy updates take.
