name: ppo_platoon
algo: ppo
env: idmts/platoon-v1
env_config: {}              # the ring defaults: 22 IDMTS drivers on 230 m, vehicle 0 controlled,
                            # reward with headway/TTC terms (configs/envs/platoon.yaml)
n_envs: 4
vec_env: dummy              # the ring steps in ~50 us: DummyVecEnv beats SubprocVecEnv 2x (benchmarks/bench_ppo.py)
seed: 0
total_timesteps: 200000     # 4 envs x 600 agent steps per episode (300 s at 0.5 s)
policy: MlpPolicy
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 512              # per env: 2048 samples per update
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh}
eval: {freq: 20000, episodes: 3, deterministic: true}
checkpoint: {freq: 50000}
torch_threads: 1
