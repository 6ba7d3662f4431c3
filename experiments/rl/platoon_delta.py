"""Research question (a): does a PPO controller in a ring of 22 IDMTS drivers damp stop-and-go
waves better than the all-human ring, and how does that depend on the drivers' risk
sensitivity delta?

For each delta, PPO (recipe configs/agents/ppo_platoon.yaml) is trained on idmts/platoon-v0
with every driver's delta set to that value, then the trained controller and the all-human
ring are run on the same evaluation seeds. Writes ``platoon_delta.md`` (and the runs under
``--runs``). Run: ``python experiments/rl/platoon_delta.py [--timesteps N] [--episodes K]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import stable_baselines3 as sb3
import torch

from idmts_env.rl.evaluate import evaluate, model_policy
from idmts_env.rl.recipes import Recipe
from idmts_env.rl.train import train

HERE = Path(__file__).resolve().parent
COLUMNS = ("delta", "policy", "mean speed", "speed std", "speed std, full episodes",
           "ego gap (m)", "hard brakes / ep", "min TTC (s)", "collisions / ep", "BAR %", "return")


def _header(cols: tuple[str, ...]) -> str:
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"


def _row(stats: list, full_length: int) -> dict[str, float]:
    arr = lambda f: np.array([f(s) for s in stats], float)  # noqa: E731
    full = [s for s in stats if s.length == full_length]
    return {
        "n_full": len(full),
        "std_full": np.mean([s.extra["speed_std"] for s in full]) if full else np.nan,
        "gap": arr(lambda s: s.extra["ego_gap"]).mean(),
        "return": arr(lambda s: s.ret).mean(),
        "speed": arr(lambda s: s.mean_speed).mean(),
        "std": arr(lambda s: s.extra["speed_std"]).mean(),
        "std_sd": arr(lambda s: s.extra["speed_std"]).std(),
        "hb": arr(lambda s: s.hard_braking).mean(),
        "ttc": arr(lambda s: s.min_ttc).min(),
        "coll": arr(lambda s: s.collisions).mean(),
        "bar": np.nanmean(arr(lambda s: s.shares[2])),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--deltas", default="0.2,0.5,0.8")
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--safety", default="none,human,gipps",
                    help="controller variants: none (raw command), human (capped by the law), "
                         "gipps (capped by the Gipps safe speed)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", default=str(HERE / "runs"))
    ap.add_argument("--out", default=str(HERE / "platoon_delta.md"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    base = Recipe.from_yaml("ppo_platoon")
    lines = []
    t_all = time.perf_counter()
    seeds = 10_000
    full_length = 600  # 300 s at 0.5 s per agent step
    for delta in (float(d) for d in args.deltas.split(",")):
        cfg = {"driver_overrides": {"delta": delta}}
        human = _row(evaluate(lambda o: np.zeros(1, np.float32), base.env,
                              {**cfg, "controlled_vehicle": None}, args.episodes, seeds),
                     full_length)
        rows = [("all-human ring", human)]
        for safety in args.safety.split(","):
            env_cfg = {**cfg, "safety": None if safety == "none" else safety}
            recipe = base.with_overrides(name=f"ppo_platoon_delta{delta}_{safety}",
                                         total_timesteps=args.timesteps, seed=args.seed,
                                         env_config=env_cfg)
            res = train(recipe, Path(args.runs) / recipe.name, progress_bar=False)
            model = sb3.PPO.load(res.model_path, device="cpu")
            agent = _row(evaluate(model_policy(model), recipe.env, env_cfg, args.episodes,
                                  seeds), full_length)
            label = "PPO" if safety == "none" else f"PPO, safety={safety}"
            rows.append((label, agent))
            print(f"delta {delta} {label}: trained {res.timesteps} steps in {res.seconds:.0f} s;"
                  f" speed std agent {agent['std']:.2f} vs human {human['std']:.2f} m/s")
        for name, r in rows:
            lines.append(f"| {delta:.1f} | {name} | {r['speed']:.2f} | {r['std']:.2f} ± "
                         f"{r['std_sd']:.2f} | {r['std_full']:.2f} ({r['n_full']}/"
                         f"{args.episodes}) | {r['gap']:.2f} | {r['hb']:.1f} | {r['ttc']:.2f} | "
                         f"{r['coll']:.2f} | {100 * r['bar']:.1f} | {r['return']:.1f} |")
    minutes = (time.perf_counter() - t_all) / 60
    text = f"""# PPO wave damping on the IDMTS ring (idmts/platoon-v0), by risk sensitivity delta

Question: does one PPO-driven vehicle in a ring of 22 IDMTS drivers (230 m, Sugiyama set-up)
damp stop-and-go waves better than the all-human ring, and how does that change with delta?

Set-up: default ring of `configs/envs/platoon.yaml` (drivers a 1.0, b 1.5, s0 2 m, v0 30 m/s,
T 1.0 s, gamma 3; every driver's delta set as in the table), 60 s all-human warm-up, then
300 s with vehicle 0 under control (agent step 0.5 s, integration step 0.1 s). "PPO": the
commanded acceleration is applied as is; "PPO, safety=human": it is capped by the controlled
vehicle's own IDMTS law (env option `safety: human`), so the controller can only be more
cautious than its driver; "PPO, safety=gipps": capped by Gipps' safe speed for braking at
3 m/s2 (`safety: gipps`), which binds only when a collision could follow. PPO recipe
`configs/agents/ppo_platoon.yaml` (4 envs, MLP 64x64), budget **{args.timesteps:,} env steps
per delta**, training seed {args.seed}; evaluation on {args.episodes} episodes (seeds
{seeds}..{seeds + args.episodes - 1}, the same for every policy, deterministic actions).
Total wall time {minutes:.1f} min on 2 CPU cores. Script: `experiments/rl/platoon_delta.py`.

Columns: mean speed over vehicles and time (m/s); speed std = spread of speeds across the
22 vehicles, averaged over the episode (m/s; mean ± sd over episodes), the size of the
waves; the same over the episodes that ran the full 300 s without a collision (how many in
brackets: an episode that ends in a crash early never sees the waves grow); ego gap = mean
gap of vehicle 0 to its leader (m; the mean gap of the ring is 5.45 m); hard-braking events
(deceleration beyond 3 m/s2) per episode, all vehicles; minimum time-to-collision over all
episodes (s); collisions per episode; BAR = share of human-driver time in the
behaviour-adaptation regime (%); return = episode reward.

""" + _header(COLUMNS) + "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
