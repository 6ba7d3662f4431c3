name: recurrentppo_workload
algo: recurrentppo
env: idmts/workload-v1
env_config: {split: train}
n_envs: 128
vec_env: native
seed: 0
total_timesteps: 1000000
policy: MlpLstmPolicy
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  ent_coef: 0.01
  policy_kwargs: {net_arch: [64, 64], lstm_hidden_size: 64}
eval: {freq: 0, episodes: 0, deterministic: true}
checkpoint: {freq: 0}
torch_threads: 1
notes: >
  sb3-contrib's RecurrentPPO on idmts/workload-v1's compiled vector env (128 copies, one
  process), with ppo_workload's hyperparameters and a 64-unit LSTM before the heads: the
  recurrent baseline beside PPO and DQN. Its hidden state is carried through an episode at
  evaluation (idmts_env.traffic.Predictor). Add env_config observation: extended for the
  leader's past, the followers and the glance phase.
