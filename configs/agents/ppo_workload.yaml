name: ppo_workload
algo: ppo
env: idmts/workload-v0
env_config: {split: train}
n_envs: 128
vec_env: native
seed: 0
total_timesteps: 1000000
policy: MlpPolicy
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  ent_coef: 0.01
  policy_kwargs: {net_arch: [64, 64]}
eval: {freq: 0, episodes: 0, deterministic: true}
checkpoint: {freq: 0}
torch_threads: 1
notes: >
  idmts/workload-v0 on its compiled vector env (128 copies, one process). 8,192 env steps per
  rollout; 120 agent steps (60 s) per episode, so gamma 0.98 (a horizon of ~25 s).
