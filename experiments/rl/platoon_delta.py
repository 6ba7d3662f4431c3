"""Research question (a): does a PPO controller in a ring of 22 IDMTS drivers damp stop-and-go
waves better than the all-human ring, safely, and how does that depend on the drivers' risk
sensitivity delta?

For each delta, PPO (recipe configs/agents/ppo_platoon.yaml) is trained on idmts/platoon-v0
with every driver's delta set to that value, with three controller variants: the default
reward of the env (throughput, wave size, smoothness, headway and TTC penalties, a crash ends
the episode with a penalty proportional to the control time left), the same with Gipps' safe
speed cap (``safety: gipps``), and the earlier reward without the headway, TTC, acceleration
and time-proportional crash terms. Every trained controller and the all-human ring are run on
the same evaluation seeds. Trainings run in parallel worker processes (``--jobs``). Writes
the table into ``platoon_delta.md`` between its ``<!-- table -->`` markers, keeping the
discussion around it (and the runs under ``--runs``). Run:
``python experiments/rl/platoon_delta.py [--timesteps N] [--episodes K] [--jobs J]``.
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
FULL_LENGTH = 600  # agent steps of a full episode: 300 s at 0.5 s
SEEDS = 10_000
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


def _header(cols: tuple[str, ...]) -> str:
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"


def _evaluate(policy: Any, env_cfg: dict[str, Any], episodes: int) -> dict[str, float]:
    """Per-episode statistics from traced roll-outs, aggregated over ``episodes`` seeds."""
    from idmts_env.rl.evaluate import make_eval_env, run_episode

    env = make_eval_env("idmts/platoon-v0", env_cfg)
    eps = []
    try:
        for k in range(episodes):
            st = run_episode(env, policy, SEEDS + k, record_trace=True)
            tr = st.trace
            gap = np.array([r["ego_gap"] for r in tr])
            speed = np.array([r["ego_speed"] for r in tr])
            ttc = np.array([r["ego_ttc"] for r in tr])
            eps.append({
                "speed": st.mean_speed, "std": st.extra["speed_std"], "gap": gap.mean(),
                "min_gap": gap.min(),
                "headway": float(np.median(gap / np.maximum(speed, 0.1))),
                "ego_ttc": ttc.min(), "ttc": st.min_ttc, "coll": st.collisions,
                "full": st.length == FULL_LENGTH, "hb": st.hard_braking, "bar": st.shares[2],
                "ret": st.ret,
            })
    finally:
        env.close()
    col = lambda k: np.array([e[k] for e in eps], float)  # noqa: E731
    return {
        "speed": col("speed").mean(), "std": col("std").mean(), "std_sd": col("std").std(),
        "gap": col("gap").mean(), "min_gap": col("min_gap").min(),
        "headway": col("headway").mean(), "ego_ttc": col("ego_ttc").min(),
        "ttc": col("ttc").min(), "coll": int((col("coll") > 0).sum()), "n": len(eps),
        "hb": col("hb").mean(), "bar": float(np.nanmean(col("bar"))), "ret": col("ret").mean(),
    }


def _job(delta: float, variant: str, timesteps: int, seed: int, runs: str, episodes: int
         ) -> tuple[float, str, dict[str, float], float]:
    """Train one controller (or, for ``variant == "human"``, none) and evaluate it."""
    import stable_baselines3 as sb3
    import torch

    from idmts_env.rl.evaluate import model_policy
    from idmts_env.rl.recipes import Recipe
    from idmts_env.rl.train import train

    torch.set_num_threads(1)
    cfg: dict[str, Any] = {"driver_overrides": {"delta": delta}}
    if variant == "human":
        cfg["controlled_vehicle"] = None
        return delta, variant, _evaluate(lambda o: np.zeros(1, np.float32), cfg, episodes), 0.0
    cfg.update(VARIANTS[variant][1])
    base = Recipe.from_yaml("ppo_platoon")
    recipe = base.with_overrides(name=f"ppo_platoon_delta{delta}_{variant}",
                                 total_timesteps=timesteps, seed=seed, env_config=cfg)
    res = train(recipe, Path(runs) / recipe.name, progress_bar=False, log=lambda m: None)
    model = sb3.PPO.load(res.model_path, device="cpu")
    return delta, variant, _evaluate(model_policy(model), cfg, episodes), res.seconds


def _fmt(x: float, nd: int = 2) -> str:
    return "inf" if math.isinf(x) else f"{x:.{nd}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--deltas", default="0.2,0.5,0.8")
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--variants", default="safe,safe_gipps,old",
                    help=f"controller variants, some of {list(VARIANTS)}")
    ap.add_argument("--jobs", type=int, default=2, help="parallel worker processes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", default=str(HERE / "runs"))
    ap.add_argument("--out", default=str(HERE / "platoon_delta.md"))
    args = ap.parse_args()
    deltas = [float(d) for d in args.deltas.split(",")]
    variants = args.variants.split(",")
    bad = sorted(set(variants) - set(VARIANTS))
    if bad:
        raise SystemExit(f"--variants: unknown {bad}; expected some of {list(VARIANTS)}")
    t_all = time.perf_counter()
    jobs = [(d, v) for d in deltas for v in variants] + [(d, "human") for d in deltas]
    results: dict[tuple[float, str], dict[str, float]] = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        futs = [pool.submit(_job, d, v, args.timesteps, args.seed, args.runs, args.episodes)
                for d, v in jobs]
        for f in futs:
            d, v, r, secs = f.result()
            results[d, v] = r
            print(f"delta {d} {v}: speed std {r['std']:.2f} m/s, ego gap {r['gap']:.2f} m, "
                  f"collisions {r['coll']}/{r['n']}" + (f", trained in {secs:.0f} s" if secs
                                                         else ""), flush=True)
    minutes = (time.perf_counter() - t_all) / 60
    lines = []
    for d in deltas:
        for v in ["human", *variants]:
            r = results[d, v]
            name = "all-human ring" if v == "human" else VARIANTS[v][0]
            lines.append(
                f"| {d:.1f} | {name} | {r['speed']:.2f} | {r['std']:.2f} ± {r['std_sd']:.2f} | "
                f"{r['gap']:.2f} | {r['min_gap']:.2f} | {r['headway']:.2f} | "
                f"{_fmt(r['ego_ttc'])} | {_fmt(r['ttc'])} | {r['coll']}/{r['n']} | "
                f"{r['hb']:.1f} | {100 * r['bar']:.1f} | {r['ret']:.1f} |")
    table = _header(COLUMNS) + "\n".join(lines) + "\n"
    text = Path(args.out).read_text() if Path(args.out).exists() else ""
    head = (f"Budget {args.timesteps:,} env steps per controller, training seed {args.seed}, "
            f"{args.episodes} evaluation episodes (seeds {SEEDS}..{SEEDS + args.episodes - 1}), "
            f"{minutes:.1f} min wall with {args.jobs} jobs.\n\n")
    start, end = "<!-- table -->\n", "<!-- /table -->\n"
    if start in text and end in text:  # replace the generated table, keep the discussion
        text = text[:text.index(start) + len(start)] + head + table + text[text.index(end):]
    else:
        text = text + start + head + table + end
    Path(args.out).write_text(text)
    print(table)
    print(f"total wall time {minutes:.1f} min")


if __name__ == "__main__":
    main()
