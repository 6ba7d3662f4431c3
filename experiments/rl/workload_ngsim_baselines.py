"""Baselines and the clairvoyant rollout of ``idmts/workload-v1`` (or ``-v0``) on its splits.

Runs every policy of the env class's ``baselines()`` (never deliver, always deliver, the
task-saturation threshold, calm traffic and the clairvoyant rollout "oracle") for ``--seeds``
episodes (reset seeds 0 .. seeds - 1, the same for every policy) on each split and prints a
Markdown table: the mean episode return with a 95 % t-interval over the seeds; tasks delivered
and completed, TET (vehicle-s) and collisions per episode; and the exposure attributable to
the tasks, TET less that of never delivering on the same seed (paired; on v1 the same
episode, arrivals included, under common random numbers), with its 95 % t-interval. A
negative attributable exposure means the tasks made the drivers more careful than no task
(compensation). No learned policy is part of it. Run:
``python experiments/rl/workload_ngsim_baselines.py [--env idmts/workload-v1] [--seeds 20]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

import idmts_env  # noqa: F401 - registers the ids
from idmts_env.episodes import run_episode
from idmts_env.stats import t_interval

COLUMNS = ("split", "policy", "return (95 % CI)", "delivered / ep", "completed / ep",
           "TET / ep (s)", "TET less never (s, 95 % CI)", "collisions / ep")


def evaluate(env_id: str, split: str, seeds: int, duration: float
             ) -> list[dict[str, float | str]]:
    """Episode figures of every baseline on one split.

    Parameters
    ----------
    env_id : str
        ``idmts/workload-v1`` or ``idmts/workload-v0``.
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
        ``delivered``, ``completed``, ``tet`` (s), ``extra_tet`` and ``extra_tet_ci`` (s) and
        ``collisions`` (means per episode).
    """
    env = gym.make(env_id, config={"split": split, "duration": duration}).unwrapped
    runs = {name: [run_episode(env, base.factory(env), seed).info for seed in range(seeds)]
            for name, base in type(env).baselines().items()}
    never = np.array([e["episode_tet"] for e in runs["never deliver"]])
    rows: list[dict[str, float | str]] = []
    for name, eps in runs.items():
        mean, half = t_interval([e["episode_return"] for e in eps])
        tet = np.array([e["episode_tet"] for e in eps])
        extra, extra_half = t_interval(tet - never) if name != "never deliver" else (0.0, 0.0)
        rows.append({"split": split, "policy": name, "ret": mean, "ret_ci": half,
                     "delivered": float(np.mean([e["episode_delivered"] for e in eps])),
                     "completed": float(np.mean([e["episode_completed"] for e in eps])),
                     "tet": float(tet.mean()), "extra_tet": extra, "extra_tet_ci": extra_half,
                     "collisions": float(np.mean([e["episode_collisions"] for e in eps]))})
    env.close()
    return rows


def table(rows: Sequence[dict[str, float | str]]) -> str:
    """The rows as a Markdown table (``COLUMNS``)."""
    out = "| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n"
    for r in rows:
        out += (f"| {r['split']} | {r['policy']} | {r['ret']:.2f} ± {r['ret_ci']:.2f} | "
                f"{r['delivered']:.1f} | {r['completed']:.1f} | {r['tet']:.2f} | "
                f"{r['extra_tet']:+.2f} ± {r['extra_tet_ci']:.2f} | "
                f"{r['collisions']:.2f} |\n")
    return out


def main() -> None:
    """Print the table (and the wall time)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="idmts/workload-v1",
                    choices=("idmts/workload-v1", "idmts/workload-v0"))
    ap.add_argument("--seeds", type=int, default=20, help="episodes per policy and split")
    ap.add_argument("--duration", type=float, default=60.0, help="episode length (s)")
    ap.add_argument("--splits", default="train,test")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = [r for split in args.splits.split(",")
            for r in evaluate(args.env, split, args.seeds, args.duration)]
    print(table(rows), end="")
    print(f"\n{args.env}, {args.seeds} seeds per policy and split, {args.duration:g} s "
          f"episodes, {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
