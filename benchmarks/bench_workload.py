"""Throughput of ``idmts/workload-v1`` and ``-v0``: single envs and native vector envs, side by
side.

Run ``python benchmarks/bench_workload.py`` (``--steps``, ``--num-envs``, ``--vector-steps``);
the first run compiles the kernels (cached afterwards). Actions are random (0/1); episodes
reset as they end (``reset()`` for the single env, next-step autoreset in the vector env).
One core: numba kernels run single-threaded. Each figure is the median of ``--repeat`` timed
runs (the vector env's after 200 untimed steps, so that episodes are spread over their length
as in training).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import gymnasium as gym
import numba
import numpy as np
from machine import cpu_name  # noqa: E402 - benchmarks/machine.py

import idmts_env  # noqa: F401 - registers the ids

IDS = ("idmts/workload-v1", "idmts/workload-v0")
"""The ids measured, in the order printed."""


def bench_single(steps: int, env_id: str = IDS[0]) -> float:
    """Env steps per second of one ``NGSIMWorkloadEnv`` driven from Python.

    Parameters
    ----------
    steps : int
        Timed steps (random actions; ``reset()`` as episodes end).
    env_id : str
        The id.

    Returns
    -------
    float
        Env steps per second.
    """
    env = gym.make(env_id).unwrapped
    acts = np.random.default_rng(0).integers(0, 2, steps)
    env.reset(seed=0)
    for a in acts[:200]:  # warm-up (compilation, caches)
        if any(env.step(int(a))[2:4]):
            env.reset()
    env.reset(seed=0)
    t = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def bench_vector(num_envs: int, steps: int, repeat: int = 1, env_id: str = IDS[0]) -> float:
    """Env steps per second of the vector env (``num_envs`` envs, one compiled call a step).

    Parameters
    ----------
    num_envs : int
        Environments.
    steps : int
        Vector steps per timed run.
    repeat : int, default 1
        Timed runs; the median is returned.
    env_id : str
        The id.

    Returns
    -------
    float
        Env steps per second (``num_envs`` per vector step).
    """
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    acts = np.random.default_rng(0).integers(0, 2, (steps, num_envs))
    venv.reset(seed=0)
    for a in acts[:200]:
        venv.step(a)
    rates = []
    for _ in range(repeat):
        t = time.perf_counter()
        for a in acts:
            venv.step(a)
        rates.append(steps * num_envs / (time.perf_counter() - t))
    venv.close()
    return statistics.median(rates)


def main() -> None:
    """Print the figures with the library versions."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=20000, help="single-env steps")
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--vector-steps", type=int, default=500, help="vector steps per run")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs (median reported)")
    args = ap.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, numba "
          f"{numba.__version__}, gymnasium {gym.__version__}, {platform.machine()}, "
          f"{cpu_name()}")
    for env_id in IDS:
        single = statistics.median(bench_single(args.steps, env_id) for _ in range(args.repeat))
        vector = bench_vector(args.num_envs, args.vector_steps, args.repeat, env_id)
        print(f"{env_id + ' single env':<40s} {single:>14,.0f} env steps/s  "
              "(target >= 20,000)")
        print(f"{f'{env_id} vector env x {args.num_envs}':<40s} {vector:>14,.0f} env steps/s  "
              f"(target >= 1,000,000)")


if __name__ == "__main__":
    main()
