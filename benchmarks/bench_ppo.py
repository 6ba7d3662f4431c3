"""PPO training throughput on idmts/platoon-v1 (22 vehicles, 4 envs), DummyVecEnv against
SubprocVecEnv (printed, not a test). Target: >= 1,000 env steps/s on this machine.

Run: ``python benchmarks/bench_ppo.py [timesteps]``. Uses the hyperparameters of
configs/agents/ppo_platoon.yaml (MLP 64x64, 512 steps per env per update, batch 256, 5 epochs),
one torch thread.
"""

from __future__ import annotations

import os
import platform
import sys
import time

import gymnasium as gym
import numpy as np
import stable_baselines3 as sb3
import torch

import idmts_env
from idmts_env.rl.recipes import Recipe
from idmts_env.rl.train import make_env


def main(timesteps: int = 40_960) -> None:
    torch.set_num_threads(1)
    print(f"idmts-env {idmts_env.__version__}, stable-baselines3 {sb3.__version__}, torch "
          f"{torch.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}, "
          f"python {platform.python_version()}")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch threads 1")
    recipe = Recipe.from_yaml("ppo_platoon")
    for kind in ("dummy", "subproc"):
        venv = make_env(recipe, n_envs=4, vec_env=kind)
        model = sb3.PPO("MlpPolicy", venv, seed=0, device="cpu", **recipe.algo_kwargs())
        model.learn(2048)  # warm up (numba/torch first calls)
        t0 = time.perf_counter()
        model.learn(timesteps, reset_num_timesteps=False)
        dt = time.perf_counter() - t0
        venv.close()
        print(f"PPO, platoon-v0 (22 vehicles), 4 envs, {kind:7s}: {timesteps} steps in "
              f"{dt:.1f} s = {timesteps / dt:,.0f} env steps/s (collection + updates)")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
