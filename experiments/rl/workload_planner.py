"""The references of ``idmts/workload-v1``: the present-state planner by samples, and the
clairvoyant rollout with one more decision of lookahead.

On the same episodes of each split (reset seeds 0 .. seeds - 1, the same arrivals under
common random numbers) runs the task-saturation threshold, the present-state planner
(``idmts_env.envs.ngsim_workload.PresentStatePlanner``) with each number of sampled futures
per branch (``--samples``), and the clairvoyant rollout (``ForesightOracle``) at depth 1 (the
baseline) and 2 (both actions tried at the next decision too). Prints a Markdown table: each
policy's mean return, its paired difference from its reference (the threshold rule; depth 2:
depth 1) with a 95 % t-interval over the episodes, and the wall time per episode. Run:
``python experiments/rl/workload_planner.py [--seeds 100] [--samples 1,4,8,16,32]``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import idmts_env  # noqa: F401 - registers the ids
from idmts_env.envs.ngsim_workload import ForesightOracle, HeuristicPolicy, PresentStatePlanner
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
    print("| split | policy | return | difference (95 % CI) | from | s / episode |")
    print("|---|---|---|---|---|---|")

    def row(split: str, name: str, policy, ref: np.ndarray | None, ref_name: str
            ) -> np.ndarray:
        t0 = time.perf_counter()
        r = returns(env, policy, args.seeds)
        diff = "" if ref is None else "{:+.2f} ± {:.2f}".format(*t_interval(r - ref))
        print(f"| {split} | {name} | {r.mean():.2f} | {diff} | {ref_name} | "
              f"{(time.perf_counter() - t0) / args.seeds:.2f} |", flush=True)
        return r

    for split in args.splits.split(","):
        env = gym.make("idmts/workload-v1", config={"split": split}).unwrapped
        ts = row(split, "TS threshold", HeuristicPolicy(P_TS, env), None, "")
        for k in (int(x) for x in args.samples.split(",")):
            row(split, f"present-state planner, {k} samples",
                PresentStatePlanner(env, samples=k), ts, "TS threshold")
        one = row(split, "clairvoyant rollout", ForesightOracle(env), ts, "TS threshold")
        row(split, "clairvoyant rollout, depth 2", ForesightOracle(env, depth=2), one,
            "clairvoyant rollout")
    print(f"\n{args.seeds} episodes per split; {machine_line()}")


if __name__ == "__main__":
    main()
