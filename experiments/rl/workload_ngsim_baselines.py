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
``python experiments/rl/workload_ngsim_baselines.py [--env idmts/workload-v1] [--seeds 20]
[--pairs]`` (``--pairs``: every pair of each split from the start of its record, ``--seeds``
driver draws each, intervals over the pairs).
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


def _episodes(env: gym.Env, policy, seeds: int, pairs: bool) -> list[dict[str, float]]:
    """The last infos of a policy's episodes: reset seeds 0 .. seeds - 1, or (``pairs``)
    every pair of the split from the start of its record, pair k with reset seeds
    k * seeds .. (k + 1) * seeds - 1 (its own driver draws: with the same seeds for every
    pair, draw j would put the same drivers behind every pair and the pairs would not be
    independent), with the pair's index kept for clustering."""
    if not pairs:
        return [run_episode(env, policy, seed).info for seed in range(seeds)]
    out = []
    for k in range(len(env.setup.split)):
        for seed in range(k * seeds, (k + 1) * seeds):   # each pair its own driver draws
            obs, _ = env.reset(seed=seed, options={"pair": k})
            done = False
            while not done:
                obs, _, term, trunc, info = env.step(policy(obs))
                done = term or trunc
            out.append({**info, "cluster": k})
    return out


def _interval(eps: list[dict[str, float]], values: np.ndarray) -> tuple[float, float]:
    """Mean and 95 % t half-width, over seeds or over the per-pair means (clustered)."""
    if "cluster" not in eps[0]:
        return t_interval(values)
    cl = np.array([e["cluster"] for e in eps])
    return t_interval([values[cl == c].mean() for c in np.unique(cl)])


def evaluate(env_id: str, split: str, seeds: int, duration: float, pairs: bool = False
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
    pairs : bool
        Every pair of the split from the start of its record, ``seeds`` driver draws each,
        intervals over the pairs (the independent unit) instead of over the seeds.

    Returns
    -------
    list of dict
        One row per policy: ``split``, ``policy``, ``ret``, ``ret_ci`` (half-width),
        ``delivered``, ``completed``, ``tet`` (s), ``extra_tet`` and ``extra_tet_ci`` (s) and
        ``collisions`` (means per episode).
    """
    env = gym.make(env_id, config={"split": split, "duration": duration}).unwrapped
    from idmts_env.traffic import as_policy

    runs = {name: _episodes(env, as_policy(base.factory(env)), seeds, pairs)
            for name, base in type(env).baselines().items()}
    never = np.array([e["episode_tet"] for e in runs["never deliver"]])
    rows: list[dict[str, float | str]] = []
    for name, eps in runs.items():
        mean, half = _interval(eps, np.array([e["episode_return"] for e in eps]))
        tet = np.array([e["episode_tet"] for e in eps])
        extra, extra_half = (_interval(eps, tet - never) if name != "never deliver"
                             else (0.0, 0.0))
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
    ap.add_argument("--pairs", action="store_true",
                    help="every pair of each split from its record's start, --seeds driver "
                         "draws each; intervals over the pairs")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = [r for split in args.splits.split(",")
            for r in evaluate(args.env, split, args.seeds, args.duration, args.pairs)]
    print(table(rows), end="")
    unit = "seeds per pair, every pair, intervals over pairs" if args.pairs else \
        "seeds per policy and split"
    print(f"\n{args.env}, {args.seeds} {unit}, {args.duration:g} s episodes, "
          f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
