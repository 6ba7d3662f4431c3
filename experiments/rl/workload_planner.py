"""The present-state planner of ``idmts/workload-v1`` against the TS threshold, by samples.

For each number of sampled futures per branch (``--samples``), runs the planner
(``idmts_env.envs.ngsim_workload.PresentStatePlanner``) and the task-saturation threshold on
the same episodes (reset seeds 0 .. seeds - 1, the same arrivals under common random
numbers) of each split, and prints a Markdown table: the planner's mean return, its paired
difference from the threshold rule with a 95 % t-interval over the episodes, and the wall time
per episode. Run: ``python experiments/rl/workload_planner.py [--seeds 100] [--samples
1,4,8,16,32]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import idmts_env  # noqa: F401 - registers the ids
from idmts_env.envs.ngsim_workload import HeuristicPolicy, PresentStatePlanner
from idmts_env.envs.ngsim_workload.kernel import P_TS
from idmts_env.episodes import run_episode
from idmts_env.provenance import machine_line
from idmts_env.stats import t_interval
from idmts_env.traffic import as_policy


def returns(env: gym.Env, policy, seeds: int) -> np.ndarray:
    """Episode returns of a policy on reset seeds 0 .. seeds - 1."""
    return np.array([run_episode(env, as_policy(policy), s).info["episode_return"]
                     for s in range(seeds)])


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100, help="episodes per split")
    ap.add_argument("--samples", default="1,4,8,16,32")
    ap.add_argument("--splits", default="train,test")
    args = ap.parse_args()
    print("| split | samples | planner return | planner - TS threshold (95 % CI) | s / episode |")
    print("|---|---|---|---|---|")
    for split in args.splits.split(","):
        env = gym.make("idmts/workload-v1", config={"split": split}).unwrapped
        ts = returns(env, HeuristicPolicy(P_TS, env), args.seeds)
        print(f"| {split} | TS threshold | {ts.mean():.2f} | | |")
        for k in (int(x) for x in args.samples.split(",")):
            t0 = time.perf_counter()
            r = returns(env, PresentStatePlanner(env, samples=k), args.seeds)
            mean, half = t_interval(r - ts)
            print(f"| {split} | {k} | {r.mean():.2f} | {mean:+.2f} ± {half:.2f} | "
                  f"{(time.perf_counter() - t0) / args.seeds:.2f} |", flush=True)
    print(f"\n{args.seeds} episodes per split; {machine_line()}")


if __name__ == "__main__":
    main()
