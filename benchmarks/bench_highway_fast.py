"""Throughput of the highway scenes side by side: highway-env's ``highway-v0`` and
``highway-fast-v0``, ``idmts/highway-v1`` and the compiled ``idmts/highway-fast-v0`` (single env
and native vector env).

Run ``python benchmarks/bench_highway_fast.py`` (``--steps``, ``--python-steps``,
``--num-envs``, ``--vector-steps``, ``--repeat``); the first run compiles the kernel (cached
afterwards). Every scene has 50 traffic vehicles; the other keys are given per row (``SCENES``):
highway-v0's own defaults (4 lanes, 15 Hz) for ``highway-v0``, ``idmts/highway-v1`` and
``idmts/highway-fast-v0``, and highway-env's ``highway-fast-v0`` defaults (3 lanes, 5 Hz,
collisions checked for the ego only) for it and for a second ``idmts/highway-fast-v0`` row;
two more ``idmts/highway-fast-v0`` rows in highway-v0's scene have the naturalistic stochastic
tasks impairing the traffic (``TASKS``) and highway-env's TimeToCollision observation
(``TTC``).
Actions are random meta-actions; episodes reset as they end (``reset()`` in the single envs,
next-step autoreset in the vector env), so resets are part of the figures. One core: the
kernel runs single-threaded. Each figure is the median of ``--repeat`` timed runs.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import gymnasium as gym
import numpy as np
from machine import machine_line  # noqa: E402 - benchmarks/machine.py

import idmts_env  # noqa: F401 - registers the ids

V0 = {"vehicles_count": 50, "lanes_count": 4, "simulation_frequency": 15, "duration": 40}
"""highway-v0's defaults, spelled out for the ids whose defaults differ."""
FAST = {"vehicles_count": 50, "lanes_count": 3, "simulation_frequency": 5, "duration": 30,
        "ego_spacing": 1.5}
"""highway-env's highway-fast-v0 defaults with 50 vehicles."""

TASKS = {**V0, "distraction": {"type": "stochastic"}, "impairment": "default"}
"""highway-v0's scene with the naturalistic tasks impairing the traffic's drivers."""
TTC = {**V0, "observation": {"type": "TimeToCollision"}}
"""highway-v0's scene with highway-env's TimeToCollision observation."""

SCENES: tuple[tuple[str, dict, bool], ...] = (
    ("highway-v0", V0, False),
    ("idmts/highway-v1", V0, False),
    ("idmts/highway-fast-v0", V0, True),
    ("idmts/highway-fast-v0", TASKS, True),
    ("idmts/highway-fast-v0", TTC, True),
    ("highway-fast-v0", FAST, False),
    ("idmts/highway-fast-v0", FAST, True),
)
"""(id, config, compiled) of each row, in the order printed."""


def bench_single(env_id: str, config: dict, steps: int) -> float:
    """Env steps per second of one environment driven from Python.

    Parameters
    ----------
    env_id : str
        The id.
    config : dict
        Its config.
    steps : int
        Timed steps (random actions; ``reset()`` as episodes end).

    Returns
    -------
    float
        Env steps per second.
    """
    env = gym.make(env_id, config=config).unwrapped
    acts = np.random.default_rng(0).integers(0, 5, steps)
    env.reset(seed=0)
    for a in acts[:min(20, steps)]:  # warm-up (compilation, caches)
        if any(env.step(int(a))[2:4]):
            env.reset()
    env.reset(seed=0)
    t = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    rate = steps / (time.perf_counter() - t)
    env.close()
    return rate


def bench_vector(config: dict, num_envs: int, steps: int, repeat: int) -> float:
    """Env steps per second of ``idmts/highway-fast-v0``'s vector env.

    Parameters
    ----------
    config : dict
        The config.
    num_envs : int
        Environments (one compiled call a step).
    steps : int
        Vector steps per timed run.
    repeat : int
        Timed runs; the median is returned.

    Returns
    -------
    float
        Env steps per second (``num_envs`` per vector step).
    """
    venv = gym.make_vec("idmts/highway-fast-v0", num_envs=num_envs,
                        vectorization_mode="vector_entry_point", config=config)
    acts = np.random.default_rng(0).integers(0, 5, (steps, num_envs))
    venv.reset(seed=0)
    for a in acts[:50]:  # spread the episodes over their length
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
    """Print the figures with the library versions and the ratios to highway-env."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=2000, help="compiled single-env steps")
    ap.add_argument("--python-steps", type=int, default=60,
                    help="steps of the highway-env based envs")
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--vector-steps", type=int, default=200, help="vector steps per run")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs (median reported)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore")
    print(machine_line(("numpy", "numba", "gymnasium", "highway-env", "idmts-env")))
    base: dict[str, float] = {}
    for env_id, cfg, compiled in SCENES:
        steps = args.steps if compiled else args.python_steps
        rate = statistics.median(bench_single(env_id, cfg, steps) for _ in range(args.repeat))
        scene = "fast" if cfg is FAST else "v0"
        base.setdefault(scene, rate)
        what = f"{scene} scene" + (", impaired tasks" if cfg is TASKS else
                                   ", TimeToCollision" if cfg is TTC else "")
        label = f"{env_id} single ({what})"
        print(f"{label:<62s} {rate:>12,.0f} env steps/s  x{rate / base[scene]:>9,.1f}"
              + ("  (target >= 5,000)" if compiled else ""))
        if compiled:
            vec = bench_vector(cfg, args.num_envs, args.vector_steps, args.repeat)
            label = f"{env_id} vector x {args.num_envs} ({what})"
            print(f"{label:<62s} {vec:>12,.0f} env steps/s  x{vec / base[scene]:>9,.1f}"
                  "  (target >= 200,000)")
    print("x: ratio to highway-env's own env of the same scene (highway-v0, highway-fast-v0)")


if __name__ == "__main__":
    main()
