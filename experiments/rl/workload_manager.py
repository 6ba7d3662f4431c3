"""Research question (b): does a learned workload manager deliver more secondary tasks to an
IDMTS driver than the task-saturation threshold baseline, at equal or lower risk?

Trains PPO and DQN (recipes configs/agents/ppo_distraction.yaml, dqn_distraction.yaml) on
idmts/distraction-v1 with ``--seeds`` training seeds (0, 1, ...), then runs every trained model
and the baselines (never deliver, always deliver, deliver while TS <= 0.8) on the same
evaluation episodes. A learned row reports, per column, the mean over seeds of the per-seed
episode average with its 95 % Student-t interval over the seeds (``idmts_env.stats``);
episodes with a collision are counted over all seeds' episodes, with the per-seed counts.

Every training runs in one process (``--vec-env dummy``, the default, also for PPO's two
envs). Resumable: a seed whose run folder already holds ``model.zip`` is not trained again,
and one that also holds ``eval.json`` for the same evaluation episodes is not evaluated
again. Writes ``workload_manager.md``, keeping the discussion below its ``<!-- /table -->``
marker. Run:
``python experiments/rl/workload_manager.py [--timesteps N] [--episodes K] [--seeds S]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from idmts_env.provenance import machine_line
from idmts_env.rl.evaluate import baselines, make_eval_env, model_policy, run_episode
from idmts_env.rl.recipes import Recipe, algo_class
from idmts_env.rl.train import train
from idmts_env.stats import per_seed, seed_cell

HERE = Path(__file__).resolve().parent
ENV = "idmts/distraction-v1"
FIRST_SEED = 20_000  # first evaluation episode seed
LIBS = ("torch", "stable-baselines3", "gymnasium", "highway-env")  # versions in the header
COLUMNS = ("policy", "delivered / ep", "expired / ep", "risky steps / ep", "hard-brake events / ep",
           "episodes with collision", "min TTC (s)", "mean TS", "BAR %", "return")
# per-seed statistic of each column: (episode key, how episodes are reduced, scale, digits)
STATS: tuple[tuple[str, str, float, int], ...] = (
    ("delivered", "mean", 1.0, 2), ("expired", "mean", 1.0, 2), ("risky", "mean", 1.0, 2),
    ("hb", "mean", 1.0, 2), ("coll", "count", 1.0, 0), ("ttc", "min", 1.0, 2),
    ("ts", "mean", 1.0, 2), ("bar", "mean", 100.0, 1), ("return", "mean", 1.0, 2))


def _header(cols: tuple[str, ...]) -> str:
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"


def _write(path: Path, text: str) -> None:
    """Write a file atomically (temporary file, then rename)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _evaluate(policy: Any, cfg: dict, episodes: int, ttc_risk: float) -> list[dict[str, float]]:
    """Per-episode statistics on evaluation seeds FIRST_SEED, FIRST_SEED + 1, ..."""
    env = make_eval_env(ENV, cfg)
    rows = []
    try:
        for k in range(episodes):
            st = run_episode(env, policy, FIRST_SEED + k, record_trace=True)
            risky = sum(1 for r in st.trace if r.get("min_ttc", math.inf) < ttc_risk)
            rows.append({"return": st.ret, "delivered": st.extra.get("delivered", 0.0),
                         "expired": st.extra.get("expired", 0.0), "risky": float(risky),
                         "hb": st.hard_braking, "coll": float(st.collisions > 0),
                         "ttc": st.min_ttc,
                         "ts": st.extra.get("mean_task_saturation", math.nan),
                         "bar": st.shares[2]})
    finally:
        env.close()
    return rows




def _minutes(secs: list[float]) -> str:
    """Mean of the known wall times, in minutes."""
    known = [s for s in secs if not math.isnan(s)]
    return f"{np.mean(known) / 60:.1f} min" if known else "unknown"


def _learned(algo: str, seed: int, args: argparse.Namespace, cfg: dict, ttc_risk: float
             ) -> tuple[list[dict[str, float]], int, float, bool]:
    """Train (unless ``model.zip`` exists) and evaluate one algorithm at one training seed.

    Returns the per-episode statistics, the timesteps trained, the training wall time (s,
    nan when the model was found trained) and whether this call trained it.
    """
    recipe = Recipe.from_yaml(f"{algo}_distraction").with_overrides(
        total_timesteps=args.timesteps, seed=seed, env_config=cfg, vec_env=args.vec_env,
        eval={"freq": 0, "episodes": 0})
    out = Path(args.runs) / f"{recipe.name}_{args.timesteps}_seed{seed}"
    done = out / "eval.json"
    saved = json.loads(done.read_text()) if done.exists() else {}
    if saved.get("episodes") == args.episodes and saved.get("first_seed") == FIRST_SEED:
        return (saved["results"], int(saved["timesteps"]), float(saved["train_seconds"]),
                False)
    model_path = out / "model.zip"
    secs = math.nan  # not known for a model trained by an earlier, interrupted invocation
    fresh = not model_path.exists()
    if fresh:
        res = train(recipe, out, progress_bar=False)
        model_path, secs = res.model_path, res.seconds
    model = algo_class(algo).load(model_path, device="cpu")
    steps = int(model.num_timesteps)
    eps = _evaluate(model_policy(model), cfg, args.episodes, ttc_risk)
    _write(done, json.dumps({"episodes": args.episodes, "first_seed": FIRST_SEED,
                             "timesteps": steps, "train_seconds": secs, "results": eps},
                            indent=1))
    return eps, steps, secs, fresh


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algos", default="ppo,dqn")
    ap.add_argument("--timesteps", type=int, default=20_000)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seeds", type=int, default=5, help="training seeds 0..S-1")
    ap.add_argument("--vehicles", type=int, default=8, help="traffic vehicles (speed)")
    ap.add_argument("--vec-env", default="dummy", choices=("dummy", "subproc", "auto"),
                    help="vectorised env of the trainings (dummy: one process)")
    ap.add_argument("--runs", default=str(HERE / "runs"))
    ap.add_argument("--out", default=str(HERE / "workload_manager.md"))
    args = ap.parse_args()
    if args.seeds < 1 or args.episodes < 1:
        raise SystemExit("--seeds and --episodes must be at least 1")
    algos = args.algos.split(",")
    torch.set_num_threads(1)
    cfg = {"vehicles_count": args.vehicles}
    probe = make_eval_env(ENV, cfg)
    env_cfg = dict(probe.unwrapped.config)
    probe.close()
    ttc_risk = float(env_cfg["ttc_threshold"])
    t0 = time.perf_counter()
    results: dict[str, dict[int, list[dict[str, float]]]] = {}
    budgets: dict[str, list[tuple[int, float]]] = {}
    trained_now = 0
    for seed in range(args.seeds):  # seeds outermost: a partial run covers every algorithm
        for algo in algos:
            eps, steps, secs, fresh = _learned(algo, seed, args, cfg, ttc_risk)
            trained_now += fresh
            results.setdefault(f"{algo.upper()} (learned)", {})[seed] = eps
            budgets.setdefault(algo, []).append((steps, secs))
            print(f"{algo} seed {seed}: delivered {np.mean([e['delivered'] for e in eps]):.2f}"
                  f"/ep, hard brakes {np.mean([e['hb'] for e in eps]):.2f}/ep, trained in "
                  f"{secs / 60:.1f} min [{(time.perf_counter() - t0) / 60:.1f} min]",
                  flush=True)
        if seed == 0:  # the baselines once, on the same episodes
            for name, (policy, over) in baselines(ENV, cfg).items():
                results[f"baseline: {name}"] = {0: _evaluate(policy, {**cfg, **over},
                                                             args.episodes, ttc_risk)}
                print(name, "done", flush=True)
        # the report after every completed seed: an interrupted run leaves a valid table
        _report(args, results, budgets, seed + 1, env_cfg, (time.perf_counter() - t0) / 60,
                trained_now)


def _report(args: argparse.Namespace, results: dict[str, dict[int, list[dict[str, float]]]],
            budgets: dict[str, list[tuple[int, float]]], done: int, env_cfg: dict,
            minutes: float, trained_now: int) -> None:
    """Write the report for the first ``done`` training seeds, keeping the discussion."""
    ttc_risk = float(env_cfg["ttc_threshold"])
    lines = []
    for name, by_seed in results.items():
        cells = [seed_cell([per_seed(by_seed[s], key, how) * scale for s in sorted(by_seed)],
                       how, nd, args.episodes) for key, how, scale, nd in STATS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    budget_txt = ", ".join(
        f"{a.upper()} {b[0][0]:,} steps per seed "
        f"({_minutes([s for _, s in b])} mean training wall time)"
        for a, b in budgets.items())
    imp = env_cfg.get("impairment")
    imp_txt = ("off (`impairment: null`, the env's default: the IDMTS ego driver compensates "
               "for task demand but its perception is not impaired)" if imp is None
               else f"`impairment: {imp!r}`")
    tasks = "; ".join(f"{t['name']} demand {t['demand']}, {t['mean_duration']:g} s mean"
                      for t in env_cfg["tasks"])
    seeds_txt = (f"training seeds 0..{done - 1}" + ("" if done == args.seeds else
                                                    f" ({done} of the {args.seeds} asked for)"))
    paragraphs = [
        "Question: does a learned manager deliver more secondary tasks to an IDMTS driver than "
        "the threshold baseline (deliver while task saturation TS <= 0.8), at equal or lower "
        "risk?",
        f"Set-up: `idmts/distraction-v1` defaults (`configs/envs/distraction.yaml`: "
        f"{env_cfg['lanes_count']} lanes, {env_cfg['duration']} s episodes, agent step "
        f"{1 / env_cfg['policy_frequency']:g} s, tasks arrive at {env_cfg['task_rate']}/s: "
        f"{tasks}; {env_cfg['mode']} demand; ego and traffic drivers from "
        f"`{env_cfg['ego_population']}`) with {args.vehicles} traffic vehicles (for speed). "
        f"Task impairment: {imp_txt}. Budgets: {budget_txt}; {seeds_txt}; recipes "
        f"`configs/agents/{{ppo,dqn}}_distraction.yaml` with every training in one process "
        f"(`vec_env: {args.vec_env}`). Evaluation on {args.episodes} episodes (seeds "
        f"{FIRST_SEED}..{FIRST_SEED + args.episodes - 1}, the same for every policy and seed, "
        f"deterministic actions). Last invocation {minutes:.1f} min wall, training "
        f"{trained_now} of the models (the others were read from `runs/`); {machine_line(LIBS)}. "
        f"Script: `python experiments/rl/workload_manager.py --seeds {args.seeds} --episodes "
        f"{args.episodes} --timesteps {args.timesteps}` (it skips the trainings and "
        f"evaluations already in `experiments/rl/runs/`).",
        f"Learned rows: mean ± 95 % t-interval over the {done} training seeds of each seed's "
        f"average over the evaluation episodes (min TTC: each seed's minimum); episodes with "
        f"a collision are counted over all seeds' episodes, per-seed counts in brackets. "
        f"Baseline rows: one deterministic rule on the same episodes, plain values. Columns: "
        f"tasks delivered per episode; tasks expired (not delivered within "
        f"{env_cfg['max_wait']:g} s or queue full); risky steps = agent steps whose minimum "
        f"TTC was below {ttc_risk:g} s; hard-brake events = times the ego's acceleration "
        f"fell below {env_cfg['hard_braking']:g} m/s2 (the env's `hard_braking` count, onsets, "
        f"not frames); episodes with a collision; minimum TTC (s); mean "
        f"task saturation of the driver; BAR = share of time the driver spends in behaviour "
        f"adaptation; return = episode reward.",
    ]
    head = ("# Learned workload manager against the task-saturation threshold "
            "(idmts/distraction-v1)\n\n"
            + "\n\n".join(textwrap.fill(p, 95, break_on_hyphens=False) for p in paragraphs)
            + "\n\n<!-- table -->\n")
    table = _header(COLUMNS) + "\n".join(lines) + "\n"
    out = Path(args.out)
    old = out.read_text() if out.exists() else ""
    end = "<!-- /table -->\n"
    tail = old[old.index(end):] if end in old else end
    _write(out, head + table + tail)
    print(table, flush=True)


if __name__ == "__main__":
    main()
