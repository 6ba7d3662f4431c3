"""Baselines and the foresight oracle of ``idmts/workload-v0`` on its train and test splits.

Runs every policy of ``NGSIMWorkloadEnv.baselines()`` (never deliver, always deliver, the
task-saturation threshold, calm traffic and the foresight oracle) for ``--seeds`` episodes
(reset seeds 0 .. seeds - 1) on each split and prints a Markdown table: the mean episode
return with a 95 % t-interval over the seeds, and the mean tasks delivered, TET (vehicle-s)
and collisions per episode. No learned policy is part of it.
Run: ``python experiments/rl/workload_ngsim_baselines.py [--seeds 20] [--duration 60]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np

from idmts_env.envs.ngsim_workload import NGSIMWorkloadEnv
from idmts_env.episodes import run_episode
from idmts_env.stats import t_interval

COLUMNS = ("split", "policy", "return (95 % CI)", "delivered / ep", "TET / ep (s)",
           "collisions / ep")


def evaluate(split: str, seeds: int, duration: float) -> list[dict[str, float | str]]:
    """Episode figures of every baseline on one split.

    Parameters
    ----------
    split : {"train", "test"}
        Pairs of the split (by follower vehicle).
    seeds : int
        Episodes per policy (reset seeds 0 .. seeds - 1, the same for every policy).
    duration : float
        Episode length (s).

    Returns
    -------
    list of dict
        One row per policy: ``split``, ``policy``, ``ret``, ``ret_ci`` (half-width),
        ``delivered``, ``tet`` (s) and ``collisions`` (means per episode).
    """
    env = NGSIMWorkloadEnv({"split": split, "duration": duration})
    rows: list[dict[str, float | str]] = []
    for name, base in NGSIMWorkloadEnv.baselines().items():
        pol = base.factory(env)
        eps = [run_episode(env, pol, seed).info for seed in range(seeds)]
        mean, half = t_interval([e["episode_return"] for e in eps])
        rows.append({"split": split, "policy": name, "ret": mean, "ret_ci": half,
                     "delivered": float(np.mean([e["episode_delivered"] for e in eps])),
                     "tet": float(np.mean([e["episode_tet"] for e in eps])),
                     "collisions": float(np.mean([e["episode_collisions"] for e in eps]))})
    return rows


def table(rows: Sequence[dict[str, float | str]]) -> str:
    """The rows as a Markdown table (``COLUMNS``)."""
    out = "| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n"
    for r in rows:
        out += (f"| {r['split']} | {r['policy']} | {r['ret']:.2f} ± {r['ret_ci']:.2f} | "
                f"{r['delivered']:.1f} | {r['tet']:.2f} | {r['collisions']:.2f} |\n")
    return out


def main() -> None:
    """Print the table (and the wall time)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="episodes per policy and split")
    ap.add_argument("--duration", type=float, default=60.0, help="episode length (s)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = [r for split in ("train", "test") for r in evaluate(split, args.seeds,
                                                                args.duration)]
    print(table(rows), end="")
    print(f"\n{args.seeds} seeds per policy and split, {args.duration:g} s episodes, "
          f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
