"""Throughput of idmts/platoon-v1 and of the ring integrator behind it (printed, not a test).

Targets: >= 10,000 env steps/s with 22 vehicles on one core; >= 10 million vehicle-steps/s
with 2,000 vehicles on a long ring.  Run: ``python benchmarks/bench_platoon.py``.
"""

from __future__ import annotations

import os
import platform
import time

import gymnasium as gym
import numba
import numpy as np

import idmts_env
from idmts_env.envs.platoon import PlatoonEnv
from idmts_env.models import DriverParams
from idmts_env.sim import Chain, uniform_ring


def _env_rate(env: gym.Env, n_steps: int) -> float:
    env.reset(seed=0)
    action = np.zeros(1, np.float32)
    env.step(action)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()
    return n_steps / (time.perf_counter() - t0)


def main() -> None:
    print(f"idmts-env {idmts_env.__version__}, numpy {np.__version__}, numba {numba.__version__},"
          f" gymnasium {gym.__version__}, python {platform.python_version()}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
          "(single-threaded run)")
    long = {"duration": 1e6, "warmup": 0.0}
    for repeat in (1, 5):
        env = gym.make("idmts/platoon-v1", config={**long, "action_repeat": repeat})
        rate = _env_rate(env, 20000)
        print(f"platoon-v0 via gym.make, 22 vehicles, action_repeat {repeat}: "
              f"{rate:,.0f} env steps/s = {rate * 22 * repeat:,.0f} vehicle-steps/s")
    env = PlatoonEnv(**long, action_repeat=1)
    rate = _env_rate(env, 20000)
    print(f"PlatoonEnv unwrapped, 22 vehicles, action_repeat 1: {rate:,.0f} env steps/s")

    n, length = 2000, 2000 * 10.45
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.0, delta=0.5, gamma=3.0)
    x, v = uniform_ring(n, length, 3.45, jitter=1.0)
    chain = Chain("idmts", p, x, v, 5.0, length)
    dem = np.zeros(n)
    chain.step(0.1, dem)
    k = 2000
    t0 = time.perf_counter()
    for _ in range(k):
        chain.step(0.1, dem)
    rate = n * k / (time.perf_counter() - t0)
    print(f"Chain.step, {n} vehicles on {length / 1000:.1f} km: {rate / 1e6:.1f} M vehicle-steps/s")
    for repeat in (1, 5):
        env = PlatoonEnv(n_vehicles=n, ring_length=length, action_repeat=repeat, **long)
        rate = _env_rate(env, 2000)
        print(f"PlatoonEnv, {n} vehicles, action_repeat {repeat}: {rate:,.0f} env steps/s = "
              f"{rate * n * repeat / 1e6:.1f} M vehicle-steps/s")


if __name__ == "__main__":
    main()
