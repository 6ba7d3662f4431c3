name: dqn_workload
algo: dqn
env: idmts/workload-v0
env_config: {split: train}
n_envs: 128
vec_env: native
seed: 0
total_timesteps: 1000000
policy: MlpPolicy
hyperparams:
  learning_rate: 5.0e-4
  buffer_size: 200000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.98
  train_freq: 1
  gradient_steps: 4
  target_update_interval: 5000
  exploration_fraction: 0.2
  exploration_final_eps: 0.02
  policy_kwargs: {net_arch: [64, 64]}
eval: {freq: 0, episodes: 0, deterministic: true}
checkpoint: {freq: 0}
torch_threads: 1
notes: >
  idmts/workload-v0 on its compiled vector env (128 copies): train_freq 1 counts vector steps,
  so 4 gradient steps of 256 samples per 128 env steps (8 samples replayed per env step).
