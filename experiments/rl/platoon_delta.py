"""Research question (a): does a PPO controller in a ring of 22 IDMTS drivers damp stop-and-go
waves better than the all-human ring, safely, and how does that depend on the drivers' risk
sensitivity delta?

For each delta, PPO (recipe configs/agents/ppo_platoon.yaml) is trained on idmts/platoon-v1
with every driver's delta set to that value, with three controller variants: the default
reward of the env (throughput, wave size, smoothness, headway and TTC penalties, a crash ends
the episode with a penalty proportional to the control time left), the same with Gipps' safe
speed cap (``safety: gipps``), and the earlier reward without the headway, TTC, acceleration
and time-proportional crash terms. Each controller is trained with ``--seeds`` training seeds
(0, 1, ...); every trained model and the all-human ring are run on the same evaluation
episodes. A learned row reports, per column, the mean over seeds of the per-seed episode
average with its 95 % Student-t interval over the seeds (``idmts_env.stats``); collisions
are counted over all seeds' episodes, with the per-seed counts.

Resumable: a seed whose run folder already holds ``model.zip`` is not trained again, and one
that also holds ``eval.json`` for the same evaluation episodes is not evaluated again.
Trainings run in ``--jobs`` worker processes. Writes the table into ``platoon_delta.md``
between its ``<!-- table -->`` markers, keeping the discussion around it. Run:
``python experiments/rl/platoon_delta.py [--timesteps N] [--episodes K] [--seeds S] [--jobs J]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from idmts_env.provenance import machine_line
from idmts_env.stats import per_seed, seed_cell

HERE = Path(__file__).resolve().parent
FULL_LENGTH = 600  # agent steps of a full episode: 300 s at 0.5 s
SEEDS = 10_000  # first evaluation episode seed
OLD_REWARD = {"headway_penalty": 0.0, "ttc_penalty": 0.0, "accel_penalty": 0.0,
              "collision_time_penalty": 0.0}
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "safe": ("PPO, safe reward", {}),
    "safe_gipps": ("PPO, safe reward + Gipps cap", {"safety": "gipps"}),
    "old": ("PPO, old reward (no headway/TTC terms)", OLD_REWARD),
}
COLUMNS = ("delta", "policy", "mean speed", "speed std", "ego gap (m)", "ego min gap (m)",
           "ego time headway (s)", "ego min TTC (s)", "ring min TTC (s)", "collisions",
           "hard brakes / ep", "BAR %", "return")
# per-seed statistic of each column: (episode key, how episodes are reduced, scale, digits)
STATS: tuple[tuple[str, str, float, int], ...] = (
    ("speed", "mean", 1.0, 2), ("std", "mean", 1.0, 2), ("gap", "mean", 1.0, 2),
    ("min_gap", "min", 1.0, 2), ("headway", "mean", 1.0, 2), ("ego_ttc", "min", 1.0, 2),
    ("ttc", "min", 1.0, 2), ("coll", "count", 1.0, 0), ("hb", "mean", 1.0, 1),
    ("bar", "mean", 100.0, 1), ("ret", "mean", 1.0, 1))


LIBS = ("torch", "stable-baselines3", "gymnasium", "highway-env")
"""Libraries whose versions the table header records."""


def _header(cols: tuple[str, ...]) -> str:
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"


def _write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temporary file, then rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def _evaluate(policy: Any, env_cfg: dict[str, Any], episodes: int) -> list[dict[str, float]]:
    """Per-episode statistics of traced roll-outs on evaluation seeds SEEDS, SEEDS + 1, ..."""
    from idmts_env.rl.evaluate import make_eval_env, run_episode

    env = make_eval_env("idmts/platoon-v1", env_cfg)
    eps = []
    try:
        for k in range(episodes):
            st = run_episode(env, policy, SEEDS + k, record_trace=True)
            tr = st.trace
            gap = np.array([r["ego_gap"] for r in tr])
            speed = np.array([r["ego_speed"] for r in tr])
            ttc = np.array([r["ego_ttc"] for r in tr])
            eps.append({
                "speed": st.mean_speed, "std": st.extra["speed_std"], "gap": float(gap.mean()),
                "min_gap": float(gap.min()),
                "headway": float(np.median(gap / np.maximum(speed, 0.1))),
                "ego_ttc": float(ttc.min()), "ttc": st.min_ttc,
                "coll": float(st.collisions > 0), "full": float(st.length == FULL_LENGTH),
                "hb": st.hard_braking, "bar": st.shares[2], "ret": st.ret,
            })
    finally:
        env.close()
    return eps


def _job(delta: float, variant: str, timesteps: int, seed: int, runs: str, episodes: int
         ) -> tuple[float, str, int, list[dict[str, float]], float, bool]:
    """Train one controller (unless its run folder has ``model.zip``) and evaluate it.

    For ``variant == "human"`` nothing is trained: the all-human ring is evaluated.
    Returns delta, variant, seed, the per-episode statistics, the training wall time (s) and
    whether the model was trained by this call.
    """
    import stable_baselines3 as sb3
    import torch

    from idmts_env.rl.evaluate import model_policy
    from idmts_env.rl.recipes import Recipe
    from idmts_env.rl.train import train

    torch.set_num_threads(1)
    cfg: dict[str, Any] = {"driver_overrides": {"delta": delta}}
    if variant == "human":
        cfg["controlled_vehicle"] = None
        eps = _evaluate(lambda o: np.zeros(1, np.float32), cfg, episodes)
        return delta, variant, seed, eps, 0.0, False
    cfg.update(VARIANTS[variant][1])
    base = Recipe.from_yaml("ppo_platoon")
    recipe = base.with_overrides(name=f"ppo_platoon_delta{delta}_{variant}",
                                 total_timesteps=timesteps, seed=seed, env_config=cfg)
    out = Path(runs) / f"{recipe.name}_{timesteps}_seed{seed}"
    done = out / "eval.json"
    if done.exists():
        saved = json.loads(done.read_text())
        if saved.get("episodes") == episodes and saved.get("first_seed") == SEEDS:
            return delta, variant, seed, saved["results"], float(saved["train_seconds"]), False
    model_path = out / "model.zip"
    fresh = not model_path.exists()
    if fresh:
        res = train(recipe, out, progress_bar=False, log=lambda m: None)
        model_path, secs = res.model_path, res.seconds
    else:  # trained by an earlier, interrupted invocation: wall time unknown
        secs = math.nan
    model = sb3.PPO.load(model_path, device="cpu")
    eps = _evaluate(model_policy(model), cfg, episodes)
    _write_json(done, {"episodes": episodes, "first_seed": SEEDS, "train_seconds": secs,
                       "results": eps})
    return delta, variant, seed, eps, secs, fresh




def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--deltas", default="0.2,0.5,0.8")
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=5, help="training seeds 0..S-1")
    ap.add_argument("--variants", default="safe,safe_gipps,old",
                    help=f"controller variants, some of {list(VARIANTS)}")
    ap.add_argument("--jobs", type=int, default=1, help="parallel worker processes")
    ap.add_argument("--runs", default=str(HERE / "runs"))
    ap.add_argument("--out", default=str(HERE / "platoon_delta.md"))
    args = ap.parse_args()
    deltas = [float(d) for d in args.deltas.split(",")]
    variants = args.variants.split(",")
    bad = sorted(set(variants) - set(VARIANTS))
    if bad:
        raise SystemExit(f"--variants: unknown {bad}; expected some of {list(VARIANTS)}")
    if args.seeds < 1 or args.episodes < 1 or args.jobs < 1:
        raise SystemExit("--seeds, --episodes and --jobs must be at least 1")
    seeds = list(range(args.seeds))
    t_all = time.perf_counter()
    jobs = [(d, "human", 0) for d in deltas] + [(d, v, s) for s in seeds for d in deltas
                                                for v in variants]
    results: dict[tuple[float, str], dict[int, list[dict[str, float]]]] = {}
    train_secs: list[float] = []
    trained_now = 0
    with ProcessPoolExecutor(args.jobs) as pool:
        futs = [pool.submit(_job, d, v, args.timesteps, s, args.runs, args.episodes)
                for d, v, s in jobs]
        for f in futs:
            d, v, s, eps, secs, fresh = f.result()
            trained_now += fresh
            results.setdefault((d, v), {})[s] = eps
            if v != "human":
                train_secs.append(secs)
            print(f"delta {d} {v} seed {s}: speed std "
                  f"{np.mean([e['std'] for e in eps]):.2f} m/s, collisions "
                  f"{int(sum(e['coll'] for e in eps))}/{len(eps)}"
                  + (f", trained in {secs:.0f} s" if secs else "")
                  + f" [{(time.perf_counter() - t_all) / 60:.1f} min]", flush=True)
    minutes = (time.perf_counter() - t_all) / 60
    lines = []
    for d in deltas:
        for v in ["human", *variants]:
            by_seed = results[d, v]
            name = "all-human ring" if v == "human" else VARIANTS[v][0]
            cells = [seed_cell([per_seed(by_seed[s], key, how) * scale for s in sorted(by_seed)],
                           how, nd, args.episodes) for key, how, scale, nd in STATS]
            lines.append(f"| {d:.1f} | {name} | " + " | ".join(cells) + " |")
    table = _header(COLUMNS) + "\n".join(lines) + "\n"
    text = Path(args.out).read_text() if Path(args.out).exists() else ""
    summed = sum(x for x in train_secs if not math.isnan(x)) / 60
    head = (f"Budget {args.timesteps:,} env steps per controller, training seeds "
            f"0..{args.seeds - 1}, {args.episodes} evaluation episodes (seeds {SEEDS}.."
            f"{SEEDS + args.episodes - 1}); learned rows: mean ± 95 % t-interval over the "
            f"{args.seeds} seeds of the per-seed value, collisions over all seeds' episodes "
            f"(per-seed counts in brackets); all-human rows: one deterministic policy, plain "
            f"values. Training wall time summed over the {len(train_secs)} models "
            f"{summed:.1f} min ({args.jobs} parallel job(s)); the last invocation took "
            f"{minutes:.1f} min and trained {trained_now} of them (the others were read from "
            f"`runs/`). "
            f"{machine_line(LIBS)}.")
    head = textwrap.fill(head, 95, break_on_hyphens=False) + "\n\n"
    start, end = "<!-- table -->\n", "<!-- /table -->\n"
    if start in text and end in text:  # replace the generated table, keep the discussion
        text = text[:text.index(start) + len(start)] + head + table + text[text.index(end):]
    else:
        text = text + start + head + table + end
    tmp = Path(args.out).with_suffix(".md.tmp")
    tmp.write_text(text)
    os.replace(tmp, args.out)
    print(table)
    print(f"total wall time {minutes:.1f} min")


if __name__ == "__main__":
    main()
