"""Learned workload managers on ``idmts/workload-v0`` against the rules and the foresight oracle.

Question: behind real NGSIM I-80 leaders, does a manager trained with PPO or DQN time the
secondary tasks of an IDMTS driver better than the simple rules, and how much of the gap to
the foresight oracle (the bound on what timing can be worth) does it close? With the task
impairment (glances away, reaction delay) on and, as a control, off.

Protocol. For each impairment setting and algorithm, ``--seeds`` training seeds (0 ..
seeds - 1), each trained for ``--timesteps`` env steps on the *train* pairs with the recipe
``configs/agents/<algo>_workload.yaml`` (the env's compiled vector env). Every trained policy
(deterministic actions), the four rules and the oracle run the same ``--episodes`` episodes on
the *test* pairs (reset seeds EVAL_SEED ..), drivers never seen in training. A learned row is
the mean over its seeds of the per-seed episode means, with a 95 % Student-t interval over the
seeds; a rule's or the oracle's row (deterministic given the episodes) carries the 95 %
interval over the episodes. "Gap closed" is (return - best rule) / (oracle - best rule) on the
same episodes, per seed, with its interval over seeds.

Trainings and evaluations are cached under ``--runs`` (a seed whose model.zip exists is not
trained again; evaluations are kept as JSON), so an interrupted run resumes. Writes the tables
between the ``<!-- table -->`` markers of ``workload_ngsim.md`` (the discussion around them is
kept) and the figure ``figures/workload_ngsim_episode.png``.
Run: ``python experiments/rl/workload_ngsim.py [--seeds 5] [--timesteps 1000000]
[--episodes 100]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from idmts_env.envs.ngsim_workload import NGSIMWorkloadEnv
from idmts_env.episodes import run_episode
from idmts_env.provenance import machine_line
from idmts_env.rl.recipes import Recipe
from idmts_env.stats import format_interval

HERE = Path(__file__).resolve().parent
EVAL_SEED = 500_000
SETTINGS: dict[str, Any] = {"on": "default", "off": None}
"""Impairment settings: the env's default task impairments, or none (compensation only)."""
METRICS = ("episode_return", "episode_delivered", "episode_expired", "episode_tet",
           "episode_tit", "episode_hard_braking", "episode_drac_exposure",
           "episode_collisions", "episode_min_ttc")
COLUMNS = ("policy", "return", "gap closed", "delivered / ep", "expired / ep", "TET (veh-s)",
           "TIT (veh-s2)", "hard brakes / ep", "DRAC exp. (s)", "collisions / ep",
           "min TTC (s)")
LIBS = ("numpy", "numba", "torch", "stable-baselines3", "gymnasium")


def _write(path: Path, text: str) -> None:
    """Write a file atomically (temporary file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _episodes(policy: Any, cfg: dict[str, Any], episodes: int) -> dict[str, list[float]]:
    """Per-episode ``METRICS`` of a policy on the test pairs (reset seeds EVAL_SEED ..)."""
    env = NGSIMWorkloadEnv({**cfg, "split": "test"})
    pol = policy(env) if callable(policy) and not hasattr(policy, "predict") else policy
    out: dict[str, list[float]] = {m: [] for m in METRICS}
    for k in range(episodes):
        info = run_episode(env, pol, EVAL_SEED + k).info
        for m in METRICS:
            x = float(info[m])
            out[m].append(x if math.isfinite(x) else 60.0)  # no closing-in: TTC beyond 60 s
    return out


def _cached(path: Path, make: Any) -> dict[str, list[float]]:
    if path.exists():
        return json.loads(path.read_text())
    res = make()
    _write(path, json.dumps(res))
    return res


def train_and_evaluate(algo: str, setting: str, seed: int, timesteps: int, episodes: int,
                       runs: Path) -> dict[str, list[float]]:
    """Train one seed (unless its model exists) and evaluate it on the test pairs."""
    from idmts_env.rl.recipes import algo_class
    from idmts_env.rl.train import train

    run = runs / setting / f"{algo}_s{seed}_{timesteps}"
    cfg = {"split": "train", "impairment": SETTINGS[setting]}
    if not (run / "model.zip").exists():
        recipe = Recipe.from_yaml(f"{algo}_workload").with_overrides(
            seed=seed, total_timesteps=timesteps, env_config=cfg)
        res = train(recipe, run, progress_bar=False, log=lambda _m: None)
        print(f"  trained {algo} {setting} seed {seed}: {res.timesteps:,} steps in "
              f"{res.seconds:.0f} s", flush=True)
    model = None

    def evaluate() -> dict[str, list[float]]:
        nonlocal model
        model = algo_class(algo).load(run / "model.zip", device="cpu")
        return _episodes(model, cfg, episodes)

    return _cached(run / f"eval_{episodes}.json", evaluate)


def _row(name: str, per_seed: list[dict[str, list[float]]] | None,
         episodes: dict[str, list[float]] | None, gap: list[float] | None) -> str:
    """One table row: over seeds (learned) or over episodes (rules, oracle)."""
    cells = [name]
    for m in METRICS:
        if per_seed is not None:
            vals = [float(np.mean(s[m])) for s in per_seed]
        else:
            vals = episodes[m]
        digits = 3 if m == "episode_collisions" else 2
        cells.append(format_interval(vals, digits))
        if m == "episode_return":
            cells.append(format_interval(gap, 2) if gap else "")
    return "| " + " | ".join(cells) + " |"


def _figure(setting: str, model_path: Path, algo: str, path: Path, seed: int) -> None:
    """One test episode (reset seed ``seed``): leader speed and the platoon's gaps, deliveries
    marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from idmts_env.rl.recipes import algo_class

    cfg = {"split": "test", "impairment": SETTINGS[setting]}
    policies = {f"{algo.upper()} (seed 0)": algo_class(algo).load(model_path, device="cpu")}
    env0 = NGSIMWorkloadEnv(cfg)
    for name, base in NGSIMWorkloadEnv.baselines().items():
        if name in ("always deliver", "oracle"):
            policies[name] = base.factory(env0)
    fig, axes = plt.subplots(len(policies) + 1, 1, figsize=(9, 2.4 * (len(policies) + 1)),
                             sharex=True)
    for i, (name, pol) in enumerate(policies.items()):
        env = env0 if name in ("always deliver", "oracle") else NGSIMWorkloadEnv(cfg)
        obs, info = env.reset(seed=seed)
        t, gaps, vlead, deliv = [], [], [], []
        while True:
            act = int(np.asarray(pol.predict(obs, deterministic=True)[0]).reshape(-1)[0]) \
                if hasattr(pol, "predict") else int(pol(obs))
            obs, _, term, trunc, info = env.step(act)
            x, v, L = env.positions, env.speeds, env.config["vehicle_length"]
            t.append(info["time"])
            gaps.append(x[:-1] - x[1:] - L)
            vlead.append(v[0])
            if info["delivered"]:
                deliv.append(info["time"])
            if term or trunc:
                break
        gaps = np.array(gaps)
        ax = axes[i + 1]
        for j in range(gaps.shape[1]):
            ax.plot(t, gaps[:, j], lw=1.2 if j == 0 else 0.8,
                    label="managed driver" if j == 0 else f"follower {j}")
        for d in deliv:
            ax.axvline(d, color="k", lw=0.6, ls=":")
        ax.set_ylabel("gap (m)")
        ax.set_title(f"{name}: {len(deliv)} tasks delivered (dotted), return "
                     f"{info['episode_return']:.1f}", fontsize=9)
        if i == 0:
            axes[0].plot(t, vlead, color="0.3")
            axes[0].set_ylabel("leader speed (m/s)")
            axes[0].set_title(f"NGSIM leader of pair {info['pair_id']} (test split, reset "
                              f"seed {seed}), impairment {setting}", fontsize=9)
            ax.legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("time in episode (s)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Train, evaluate and write the tables (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algos", default="ppo,dqn")
    ap.add_argument("--settings", default="on,off", help="impairment settings (on, off)")
    ap.add_argument("--seeds", type=int, default=5, help="training seeds per algorithm")
    ap.add_argument("--timesteps", type=int, default=1_000_000)
    ap.add_argument("--episodes", type=int, default=100, help="test episodes per policy")
    ap.add_argument("--runs", default=str(HERE / "runs" / "workload_ngsim"))
    ap.add_argument("--out", default=str(HERE / "workload_ngsim.md"))
    ap.add_argument("--figure", action=argparse.BooleanOptionalAction, default=True,
                    help="draw figures/workload_ngsim_episode_<setting>.png")
    args = ap.parse_args()
    t0 = time.perf_counter()
    runs = Path(args.runs)
    algos = [a for a in args.algos.split(",") if a]
    settings = [s for s in args.settings.split(",") if s]
    unknown = [s for s in settings if s not in SETTINGS]
    if unknown:
        raise SystemExit(f"--settings: unknown {unknown}; choose from {list(SETTINGS)}")
    # every training first, seed-major, so that an interrupted run has whole seeds of every
    # algorithm and setting (rerun with --seeds k to tabulate the first k)
    for seed in range(args.seeds):
        for setting in settings:
            for algo in algos:
                train_and_evaluate(algo, setting, seed, args.timesteps, args.episodes, runs)
    blocks = []
    for setting in settings:
        cfg = {"impairment": SETTINGS[setting]}
        rules = {}
        for name, base in NGSIMWorkloadEnv.baselines().items():
            key = name.replace(" ", "_")
            rules[name] = _cached(runs / setting / f"baseline_{key}_{args.episodes}.json",
                                  lambda b=base, c=cfg: _episodes(b.factory, c, args.episodes))
            print(f"{setting}: {name} evaluated", flush=True)
        oracle = np.array(rules["oracle"]["episode_return"])
        best_name = max((n for n in rules if n != "oracle"),
                        key=lambda n: float(np.mean(rules[n]["episode_return"])))
        best = np.array(rules[best_name]["episode_return"])
        span = float(np.mean(oracle) - np.mean(best))
        lines = [f"### Impairment {setting}", "",
                 f"Best rule: {best_name}; oracle - best rule = {span:.2f} return per episode "
                 f"(95 % CI over episodes of the paired difference: "
                 f"{format_interval(oracle - best, 2)}).", "",
                 "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        for algo in algos:
            per_seed = [train_and_evaluate(algo, setting, s, args.timesteps, args.episodes,
                                           runs) for s in range(args.seeds)]
            gap = [(float(np.mean(s["episode_return"])) - float(np.mean(best))) / span
                   for s in per_seed] if span > 0 else None
            lines.append(_row(f"{algo.upper()} ({args.seeds} seeds)", per_seed, None, gap))
        for name, eps in rules.items():
            g = [(float(np.mean(eps["episode_return"])) - float(np.mean(best))) / span] \
                if span > 0 else None
            lines.append(_row(name, None, eps, g))
        blocks.append("\n".join(lines))
        if algos and args.figure:
            # the test episode where timing matters most: the oracle's largest lead over
            # "always deliver"
            lead = oracle - np.array(rules["always deliver"]["episode_return"])
            k = int(np.argmax(lead))
            _figure(setting, runs / setting / f"{algos[0]}_s0_{args.timesteps}" / "model.zip",
                    algos[0], HERE / "figures" / f"workload_ngsim_episode_{setting}.png",
                    EVAL_SEED + k)
    wall = (time.perf_counter() - t0) / 60.0
    head = (f"{args.seeds} training seeds x {args.timesteps:,} env steps per algorithm and "
            f"setting; {args.episodes} test episodes (reset seeds {EVAL_SEED}.."
            f"{EVAL_SEED + args.episodes - 1}, the same for every policy). Learned rows: mean "
            f"± 95 % t-interval over training seeds; rules and oracle: over episodes. "
            f"Wall time of this run {wall:.1f} min (cached parts not recomputed). "
            f"{machine_line(LIBS)}.")
    table = head + "\n\n" + "\n\n".join(blocks) + "\n"
    out = Path(args.out)
    text = out.read_text() if out.exists() else "<!-- table -->\n<!-- /table -->\n"
    a, b = text.index("<!-- table -->"), text.index("<!-- /table -->")
    _write(out, text[:a] + "<!-- table -->\n" + table + text[b:])
    print(table)


if __name__ == "__main__":
    main()
