"""Sim-to-sim transfer: a policy trained only in ``idmts/highway-fast-v0``, evaluated there and
in ``idmts/highway-v1`` (highway-env with IDMTS traffic).

Question: does a policy trained in the compiled highway keep its return and collision rate in
the highway-env composition it re-states? For ``--seeds`` training seeds (0 .. seeds - 1)
the recipe ``configs/agents/ppo_highway_fast.yaml`` (``--algo dqn``: ``dqn_highway_fast.yaml``)
trains for ``--timesteps`` env steps in the compiled env. Each trained policy (deterministic
actions) and the keep-lane baseline (IDLE) then run ``--episodes`` episodes in each env with
the same config (both envs' defaults: 3 lanes, 20 IDMTS vehicles of ``ngsim_i80``, 40 s, 10 Hz
simulation, 1 Hz agent; reset seeds EVAL_SEED ..). A learned row is the mean over its
training seeds of the per-seed episode means, with a 95 % t-interval over the seeds; the
baseline's interval is over episodes. The gap is (highway-v1 - fast) / fast per seed. Every
seed's evaluation in one env shares its episodes (one driver pool, one set of reset seeds),
so that interval leaves out how much the figures move with the episodes; ``--episode-sets K``
re-evaluates the trained seeds in the fast env over K episode sets (driver pool seed p and
reset seeds EVAL_SEED + 1000 p ..) to show it.

Trainings and evaluations are cached under ``--runs``; writes the table between the
``<!-- table ALGO TIMESTEPS -->`` markers of ``highway_transfer.md`` (one per budget). Run:
``python experiments/rl/highway_transfer.py [--seeds 3] [--timesteps 200000]
[--episodes 30] [--episode-sets 8]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import idmts_env  # noqa: F401 - registers the ids
from idmts_env.calibration.report import write_atomic, write_section
from idmts_env.episodes import run_episode
from idmts_env.provenance import machine_line
from idmts_env.rl.recipes import Recipe
from idmts_env.stats import t_interval

HERE = Path(__file__).resolve().parent
EVAL_SEED = 100_000
ENVS = ("idmts/highway-fast-v0", "idmts/highway-v1")
LIBS = ("numpy", "numba", "torch", "stable-baselines3", "gymnasium", "highway-env")
IDLE = 1
"""DiscreteMetaAction's IDLE: keep the lane and the speed."""


def _cached(path: Path, make: Any) -> Any:
    if path.exists():
        return json.loads(path.read_text())
    res = make()
    write_atomic(path, json.dumps(res))
    return res


def episodes(policy: Any, env_id: str, n: int, first: int = EVAL_SEED,
             config: dict[str, Any] | None = None) -> dict[str, list[float]]:
    """Return, crash and length of ``n`` episodes (reset seeds ``first`` ..)."""
    env = gym.make(env_id, config=config or {})
    out: dict[str, list[float]] = {"return": [], "crashed": [], "length": []}
    for k in range(n):
        st = run_episode(env, policy, first + k)
        out["return"].append(float(st.ret))
        out["crashed"].append(float(bool(st.info.get("crashed", False))))
        out["length"].append(float(st.length))
    env.close()
    return out


def train_and_evaluate(algo: str, seed: int, timesteps: int, n: int, runs: Path
                       ) -> dict[str, dict[str, list[float]]]:
    """Train one seed in the compiled env (unless its model exists); evaluate it in both."""
    from idmts_env.rl.recipes import algo_class
    from idmts_env.rl.train import train

    run = runs / f"{algo}_s{seed}_{timesteps}"
    if not (run / "model.zip").exists():
        recipe = Recipe.from_yaml(f"{algo}_highway_fast").with_overrides(
            seed=seed, total_timesteps=timesteps, eval={"freq": 0, "episodes": 0},
            checkpoint={"freq": 0})
        t0 = time.perf_counter()
        res = train(recipe, run, progress_bar=False, log=lambda _m: None)
        print(f"  trained {algo} seed {seed}: {res.timesteps:,} steps in "
              f"{time.perf_counter() - t0:.0f} s", flush=True)

    def evaluate() -> dict[str, dict[str, list[float]]]:
        model = algo_class(algo).load(run / "model.zip", device="cpu")
        return {env_id: episodes(model, env_id, n) for env_id in ENVS}

    return _cached(run / f"eval_{n}.json", evaluate)


def episode_sets(algo: str, seeds: int, timesteps: int, n: int, sets: int, runs: Path
                 ) -> list[dict[str, float]]:
    """The trained seeds' mean return and crashed share in the fast env over ``sets``
    episode sets: set p draws its driver pool with ``driver_pool_seed`` p and runs reset seeds
    EVAL_SEED + 1000 p .. (set 0 is the main table's)."""
    from idmts_env.rl.recipes import algo_class

    def evaluate(seed: int) -> list[dict[str, list[float]]]:
        model = algo_class(algo).load(runs / f"{algo}_s{seed}_{timesteps}" / "model.zip",
                                      device="cpu")
        return [episodes(model, ENVS[0], n, EVAL_SEED + 1000 * p, {"driver_pool_seed": p})
                for p in range(sets)]

    per_seed = [_cached(runs / f"{algo}_s{s}_{timesteps}" / f"sets_{sets}_{n}.json",
                        lambda s=s: evaluate(s)) for s in range(seeds)]
    return [{m: float(np.mean([np.mean(r[p][m]) for r in per_seed]))
             for m in ("return", "crashed")} for p in range(sets)]


def main() -> None:
    """Train, evaluate and write the table (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", default="ppo", choices=("ppo", "dqn"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--episodes", type=int, default=30, help="evaluation episodes per env")
    ap.add_argument("--runs", default=str(HERE / "runs" / "highway_transfer"))
    ap.add_argument("--out", default=str(HERE / "highway_transfer.md"))
    ap.add_argument("--episode-sets", type=int, default=0,
                    help="also evaluate the trained seeds in the fast env over this many "
                         "episode sets (driver pool and reset seeds varied together)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    runs = Path(args.runs)
    per_seed = [train_and_evaluate(args.algo, s, args.timesteps, args.episodes, runs)
                for s in range(args.seeds)]
    idle = _cached(runs / f"idle_{args.episodes}.json",
                   lambda: {env_id: episodes(lambda obs: IDLE, env_id, args.episodes)
                            for env_id in ENVS})

    def cell(values: list[float], digits: int = 2) -> str:
        m, h = t_interval(values)
        return f"{m:.{digits}f} ± {h:.{digits}f}"

    cols = ("policy", "env", "return / episode", "crashed episodes (share)",
            "episode length (s)")
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    name = f"{args.algo.upper()} ({args.seeds} seeds, {args.timesteps:,} steps in the fast env)"
    for env_id in ENVS:
        lines.append(f"| {name} | `{env_id}` | "
                     + " | ".join(cell([float(np.mean(r[env_id][m])) for r in per_seed])
                                  for m in ("return", "crashed", "length")) + " |")
    for env_id in ENVS:
        lines.append(f"| keep lane (IDLE) | `{env_id}` | "
                     + " | ".join(cell(idle[env_id][m]) for m in ("return", "crashed",
                                                                   "length")) + " |")
    fast, slow = ENVS

    def gap(metric: str) -> str:
        rel = [(float(np.mean(r[slow][metric])) - float(np.mean(r[fast][metric])))
               / float(np.mean(r[fast][metric])) for r in per_seed
               if float(np.mean(r[fast][metric])) != 0.0]
        return cell([100.0 * x for x in rel], 1) + " %" if rel else "n/a"

    head = (f"{args.episodes} evaluation episodes per env and policy (reset seeds "
            f"{EVAL_SEED}..{EVAL_SEED + args.episodes - 1}); learned rows: mean ± 95 % "
            f"t-interval over training seeds, IDLE: over episodes. Sim-to-sim gap of the learned "
            f"policy, (highway-v1 - fast) / fast per seed: return {gap('return')}, crashed "
            f"share {gap('crashed')}. Wall time {(time.perf_counter() - t0) / 60.0:.1f} min "
            f"(cached parts not recomputed). {machine_line(LIBS)}.")
    table = head + "\n\n" + "\n".join(lines) + "\n"
    if args.episode_sets > 1:
        sets = episode_sets(args.algo, args.seeds, args.timesteps, args.episodes,
                            args.episode_sets, runs)
        slow_means = {m: float(np.mean([np.mean(r[slow][m]) for r in per_seed]))
                      for m in ("return", "crashed")}
        table += (f"\nThe same {args.seeds} policies in the fast env over "
                  f"{args.episode_sets} episode sets (set p: driver pool seed p, reset seeds "
                  f"{EVAL_SEED} + 1000 p .., {args.episodes} episodes; set 0 is the table's), "
                  "mean over the seeds per set:\n\n| episode set | return / episode | "
                  "crashed episodes (share) |\n|---|---|---|\n"
                  + "".join(f"| {p} | {r['return']:.2f} | {r['crashed']:.3f} |\n"
                            for p, r in enumerate(sets))
                  + f"| range over the sets | {min(r['return'] for r in sets):.2f} - "
                  f"{max(r['return'] for r in sets):.2f} | "
                  f"{min(r['crashed'] for r in sets):.3f} - "
                  f"{max(r['crashed'] for r in sets):.3f} |\n"
                  f"| `idmts/highway-v1` (the table's episodes) | {slow_means['return']:.2f} "
                  f"| {slow_means['crashed']:.3f} |\n")
    write_section(args.out, f"table {args.algo} {args.timesteps}", table)  # one per budget
    print(table)


if __name__ == "__main__":
    main()
