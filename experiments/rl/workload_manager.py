"""Research question (b): does a learned workload manager deliver more secondary tasks to an
IDMTS driver than the task-saturation threshold baseline, at equal or lower risk?

Trains PPO and DQN (recipes configs/agents/ppo_distraction.yaml, dqn_distraction.yaml) on
idmts/distraction-v0, then runs them and the baselines (never deliver, always deliver, deliver
while TS <= 0.8) on the same evaluation seeds. Writes ``workload_manager.md``.
Run: ``python experiments/rl/workload_manager.py [--timesteps N] [--episodes K]``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import torch

from idmts_env.rl.evaluate import baselines, make_eval_env, model_policy, run_episode
from idmts_env.rl.recipes import Recipe, algo_class
from idmts_env.rl.train import train

HERE = Path(__file__).resolve().parent
ENV = "idmts/distraction-v0"
COLUMNS = ("policy", "delivered / ep", "expired / ep", "risky steps / ep", "hard brakes / ep",
           "collisions / ep", "min TTC (s)", "mean TS", "BAR %", "return")


def _header(cols: tuple[str, ...]) -> str:
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"


def _evaluate(policy, cfg: dict, episodes: int, seed: int, ttc_risk: float) -> dict[str, float]:
    env = make_eval_env(ENV, cfg)
    rows = []
    try:
        for k in range(episodes):
            st = run_episode(env, policy, seed + k, record_trace=True)
            risky = sum(1 for r in st.trace if r.get("min_ttc", math.inf) < ttc_risk)
            rows.append((st.ret, st.extra.get("delivered", 0.0), st.extra.get("expired", 0.0),
                         risky, st.hard_braking, st.collisions, st.min_ttc,
                         st.extra.get("mean_task_saturation", math.nan), st.shares[2]))
    finally:
        env.close()
    a = np.array(rows, float)
    return {"return": a[:, 0].mean(), "delivered": a[:, 1].mean(), "delivered_sd": a[:, 1].std(),
            "expired": a[:, 2].mean(), "risky": a[:, 3].mean(), "hb": a[:, 4].mean(),
            "coll": a[:, 5].mean(), "ttc": a[:, 6].min(), "ts": np.nanmean(a[:, 7]),
            "bar": np.nanmean(a[:, 8])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algos", default="ppo,dqn")
    ap.add_argument("--timesteps", type=int, default=20_000)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--vehicles", type=int, default=8, help="traffic vehicles (speed)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", default=str(HERE / "runs"))
    ap.add_argument("--out", default=str(HERE / "workload_manager.md"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = {"vehicles_count": args.vehicles}
    probe = make_eval_env(ENV, cfg)
    ttc_risk = float(probe.unwrapped.config["ttc_threshold"])
    probe.close()
    seeds = 20_000
    t0 = time.perf_counter()
    results: dict[str, dict[str, float]] = {}
    budgets = []
    for algo in args.algos.split(","):
        recipe = Recipe.from_yaml(f"{algo}_distraction").with_overrides(
            total_timesteps=args.timesteps, seed=args.seed, env_config=cfg,
            eval={"freq": 0, "episodes": 0})
        res = train(recipe, Path(args.runs) / f"{recipe.name}_{args.timesteps}",
                    progress_bar=False)
        budgets.append(f"{algo.upper()} {res.timesteps:,} steps ({res.seconds / 60:.1f} min)")
        model = algo_class(algo).load(res.model_path, device="cpu")
        results[f"{algo.upper()} (learned)"] = _evaluate(model_policy(model), cfg,
                                                         args.episodes, seeds, ttc_risk)
        print(algo, results[f"{algo.upper()} (learned)"])
    for name, (policy, over) in baselines(ENV, cfg).items():
        results[f"baseline: {name}"] = _evaluate(policy, {**cfg, **over}, args.episodes, seeds,
                                                 ttc_risk)
        print(name, results[f"baseline: {name}"])
    minutes = (time.perf_counter() - t0) / 60
    lines = [f"| {name} | {r['delivered']:.2f} ± {r['delivered_sd']:.2f} | {r['expired']:.2f} | "
             f"{r['risky']:.2f} | {r['hb']:.2f} | {r['coll']:.2f} | {r['ttc']:.2f} | "
             f"{r['ts']:.2f} | {100 * r['bar']:.1f} | {r['return']:.2f} |"
             for name, r in results.items()]
    text = f"""# Learned workload manager against the task-saturation threshold \
(idmts/distraction-v0)

Question: does a learned manager deliver more secondary tasks to an IDMTS driver than the
threshold baseline (deliver while task saturation TS <= 0.8), at equal or lower risk?

Set-up: `idmts/distraction-v0` defaults (3 lanes, 60 s episodes, agent step 1 s, tasks arrive
at 0.1/s: phone calls demand 0.3 and messages demand 0.5, additive demand) with
{args.vehicles} traffic vehicles (for speed). Budgets: {", ".join(budgets)}, training seed
{args.seed}; recipes `configs/agents/{{ppo,dqn}}_distraction.yaml`. Evaluation on
{args.episodes} episodes (seeds {seeds}..{seeds + args.episodes - 1}, the same for every
policy, deterministic actions). Total wall time {minutes:.1f} min on 2 CPU cores.
Script: `experiments/rl/workload_manager.py`.

Columns: tasks delivered per episode (mean ± sd); tasks expired (not delivered within 30 s or
queue full); risky steps = agent steps whose minimum TTC was below {ttc_risk:g} s; hard brakes
= ego frames below -3 m/s2; collisions per episode; minimum TTC over all episodes (s); mean
task saturation of the driver; BAR = share of time the driver spends in behaviour adaptation.

""" + _header(COLUMNS) + "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
