"""Learned workload managers on ``idmts/workload-v1`` against the rules and both references.

Question: behind real NGSIM I-80 leaders, do managers trained with PPO, DQN or RecurrentPPO
time the secondary tasks of an IDMTS driver better than the simple rules, and how much of the
gap to the realisable reference (the present-state planner) and to the clairvoyant rollout do
they close?

Protocol. For each algorithm, ``--seeds`` training seeds (0 .. seeds - 1; ``ppo=5,dqn=3``
gives each algorithm its own count), each trained for
``--timesteps`` env steps on the *train* pairs with the recipe
``configs/agents/<algo>_workload.yaml`` on ``idmts/workload-v1`` (the env's compiled vector
env), with checkpoints at a quarter, half and all of the budget (the learning curve). The
reference rule is the best rule on the *train* pairs, fixed before any test episode is run.
Every policy (learned ones with deterministic actions and, for RecurrentPPO, their state
carried through each episode) runs every *test* pair from the start of its record, once per
driver draw (pair k with reset seeds k * draws .., its own drivers), the same episodes for
every policy. A learned
row's return, and its return less the reference rule's on the same pairs, is the mean over
its training seeds and the test pairs with a 95 % interval of that crossed design
(``idmts_env.stats.crossed_interval``: the seeds and the pairs both random, so that the
interval answers for another training seed and other drivers alike); a rule's or
reference's row has a 95 % t-interval over the pairs' means (the pairs are the independent
unit of the test set), which is what the crossed interval is with one seed. "Gap closed" is
(return - reference rule) / (reference - reference rule) per training seed, with a
t-interval over the seeds, towards the planner and towards the clairvoyant rollout.

Trainings and evaluations are cached under ``--runs`` (a trained seed is not trained again),
so an interrupted run resumes. Writes the table between the ``<!-- table -->`` markers of
``workload_v1.md`` (``<!-- table extended -->`` with ``--observation extended``, the learners'
observation; ``<!-- table impairment off -->`` with ``--impairment off``). Run: ``python
experiments/rl/workload_v1.py [--algos ppo,dqn,recurrentppo] [--seeds 3] [--timesteps
2000000] [--draws 2] [--observation extended] [--impairment off]``.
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
from idmts_env.envs.ngsim_workload import WorkloadV1Env
from idmts_env.provenance import machine_line
from idmts_env.rl.recipes import Recipe
from idmts_env.stats import crossed_interval, t_interval
from idmts_env.traffic import as_policy

HERE = Path(__file__).resolve().parent
ENV_ID = "idmts/workload-v1"
LIBS = ("numpy", "numba", "torch", "stable-baselines3", "sb3-contrib", "gymnasium")
CURVE = (0.25, 0.5, 1.0)
"""Shares of the budget at which the learning curve is evaluated."""
RULES = ("never deliver", "always deliver", "TS threshold", "calm traffic")
PLANNER, CLAIRVOYANT = "present-state planner", "clairvoyant rollout"


_COMPUTED: list[str] = []
"""What this run computed (trainings and evaluations not read from the cache)."""


def _cached(path: Path, make: Any) -> Any:
    if path.exists():
        return json.loads(path.read_text())
    res = make()
    write_atomic(path, json.dumps(res))
    _COMPUTED.append(str(path))
    return res


def per_pair_returns(policy: Any, split: str, draws: int, observation: str = "default",
                     impairment: Any = "default") -> list[list[float]]:
    """Episode returns of a policy on every pair of a split from its record's start: one list
    of ``draws`` returns per pair, pair k with reset seeds k * draws .. (k + 1) * draws - 1
    (each pair its own driver draws, so that the pairs are independent)."""
    env = gym.make(ENV_ID, config={"split": split, "observation": observation,
                                   "impairment": impairment}).unwrapped
    pol = as_policy(policy(env) if callable(policy) and not hasattr(policy, "predict")
                    else policy)
    out = []
    for k in range(len(env.setup.split)):
        rets = []
        for seed in range(draws):
            obs, _ = env.reset(seed=k * draws + seed, options={"pair": k})
            if callable(getattr(pol, "reset", None)):
                pol.reset()
            done = False
            while not done:
                obs, _, term, trunc, info = env.step(pol(obs))
                done = term or trunc
            rets.append(float(info["episode_return"]))
        out.append(rets)
    env.close()
    return out


def train_and_evaluate(algo: str, seed: int, timesteps: int, draws: int, runs: Path,
                       observation: str = "default", impairment: Any = "default"
                       ) -> dict[str, list[list[float]]]:
    """Train one seed (unless its model exists) and evaluate its checkpoints on the test
    pairs; keys: the share of the budget."""
    from idmts_env.rl.recipes import algo_class
    from idmts_env.rl.train import train

    run = runs / (f"{algo}_s{seed}_{timesteps}" if observation == "default"
                  else f"{algo}_{observation}_s{seed}_{timesteps}")
    if not (run / "model.zip").exists():
        recipe = Recipe.from_yaml(f"{algo}_workload").with_overrides(
            env=ENV_ID, seed=seed, total_timesteps=timesteps,
            env_config={"split": "train", "observation": observation,
                        "impairment": impairment},
            checkpoint={"freq": timesteps // 4})
        t0 = time.perf_counter()
        res = train(recipe, run, progress_bar=False, log=lambda _m: None)
        print(f"  trained {algo} seed {seed}: {res.timesteps:,} steps in "
              f"{time.perf_counter() - t0:.0f} s", flush=True)

    def model_at(share: float) -> Path:
        """The final model, or the checkpoint nearest to the share of the budget (they fall
        on whole rollouts of the vector env)."""
        if share == 1.0:
            return run / "model.zip"
        found = {int(f.stem.split("_")[-2]): f for f in (run / "checkpoints").glob("*_steps.zip")}
        if not found:
            raise FileNotFoundError(f"{run}: no checkpoints")
        return found[min(found, key=lambda n: abs(n - share * timesteps))]

    def evaluate() -> dict[str, list[list[float]]]:
        cls = algo_class(algo)
        return {str(share): per_pair_returns(cls.load(model_at(share), device="cpu"), "test",
                                             draws, observation, impairment)
                for share in CURVE}

    return _cached(run / f"eval_test_{draws}.json", evaluate)


def _seed_counts(text: str, algos: list[str]) -> dict[str, int]:
    """``--seeds``: one count for every algorithm, or ``algo=count`` pairs naming each."""
    if "=" not in text:
        return dict.fromkeys(algos, int(text))
    pairs = dict(item.split("=") for item in text.split(","))
    missing = [a for a in algos if a not in pairs]
    if missing or set(pairs) - set(algos):
        raise SystemExit(f"--seeds {text}: give a count for each of --algos {','.join(algos)}")
    return {a: int(pairs[a]) for a in algos}


def _seed_text(seeds: dict[str, int]) -> str:
    counts = set(seeds.values())
    if len(counts) == 1:
        return f"{counts.pop()} training seeds"
    return "training seeds " + ", ".join(f"{a.upper()} {n}" for a, n in seeds.items())


def _wall_text(seconds: float) -> str:
    """The run's wall time, or that it was all read from the cache."""
    if not _COMPUTED:
        return "Every training and evaluation read from the cache of earlier runs."
    return f"Wall time of this run {seconds / 60.0:.1f} min (cached parts not recomputed)."


def _pair_interval(per_pair: list[list[float]]) -> tuple[float, float]:
    return t_interval([float(np.mean(p)) for p in per_pair])


def main() -> None:
    """Train, evaluate and write the table (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algos", default="ppo,dqn,recurrentppo")
    ap.add_argument("--seeds", default="3",
                    help="training seeds per algorithm: a count, or algo=count pairs "
                         "(ppo=5,dqn=3)")
    ap.add_argument("--timesteps", type=int, default=2_000_000)
    ap.add_argument("--draws", type=int, default=2, help="driver draws per test pair")
    ap.add_argument("--runs", default=str(HERE / "runs" / "workload_v1"))
    ap.add_argument("--observation", default="default", choices=("default", "extended"),
                    help="the learners' observation (the references read the state)")
    ap.add_argument("--impairment", default="on", choices=("on", "off"),
                    help="the task impairment (glances away, reaction delay, perception "
                         "errors) on, or off (demand only): the control")
    ap.add_argument("--out", default=str(HERE / "workload_v1.md"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    impairment = "default" if args.impairment == "on" else None
    runs = Path(args.runs) / ("" if args.impairment == "on" else "impairment_off")
    algos = [a for a in args.algos.split(",") if a]
    seeds = _seed_counts(args.seeds, algos)
    # the reference rule, chosen on the train pairs before any test episode
    base = WorkloadV1Env.baselines()
    train_rules = {name: _cached(runs / f"train_{name.replace(' ', '_')}_{args.draws}.json",
                                 lambda b=base[name]: per_pair_returns(
                                     b.factory, "train", args.draws, impairment=impairment))
                   for name in RULES}
    ref_rule = max(RULES, key=lambda n: float(np.mean(train_rules[n])))
    print(f"reference rule (best on train): {ref_rule}", flush=True)
    refs = {name: _cached(runs / f"test_{name.replace(' ', '_')}_{args.draws}.json",
                          lambda b=base[name]: per_pair_returns(b.factory, "test", args.draws,
                                                                impairment=impairment))
            for name in (*RULES, PLANNER, CLAIRVOYANT)}
    for seed in range(max(seeds.values())):  # seed-major: an interrupted run has whole seeds
        for algo in (a for a in algos if seed < seeds[a]):
            train_and_evaluate(algo, seed, args.timesteps, args.draws, runs, args.observation,
                               impairment)
    rule = float(np.mean(refs[ref_rule]))
    span = {r: float(np.mean(refs[r])) - rule for r in (PLANNER, CLAIRVOYANT)}
    cols = ("policy", "test return (95 % CI)", "minus the rule on the same pairs",
            "gap closed to the planner", "gap closed to the clairvoyant rollout")
    rule_pairs = np.array([float(np.mean(p)) for p in refs[ref_rule]])

    def crossed(pair_means: np.ndarray, sign: str = "") -> str:
        """Mean over the seeds (rows) and test pairs (columns), its crossed 95 % interval."""
        m, h = crossed_interval(np.atleast_2d(pair_means))
        return f"{m:{sign}.2f} ± {h:.2f}"

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]

    def fmt(values: list[float], digits: int = 2) -> str:
        m, h = t_interval(values)
        return f"{m:.{digits}f} ± {h:.{digits}f}"

    for algo in algos:
        per_seed = [train_and_evaluate(algo, s, args.timesteps, args.draws, runs,
                                       args.observation, impairment)
                    for s in range(seeds[algo])]
        for share in CURVE:
            means = [float(np.mean(r[str(share)])) for r in per_seed]
            gaps = [fmt([(m - rule) / span[r] for m in means]) if span[r] > 0 else ""
                    for r in (PLANNER, CLAIRVOYANT)]
            pairs = np.array([[float(np.mean(p)) for p in r[str(share)]] for r in per_seed])
            lines.append(f"| {algo.upper()}, {int(share * args.timesteps):,} steps "
                         f"({seeds[algo]} seeds) | {crossed(pairs)} | "
                         f"{crossed(pairs - rule_pairs, '+')} | {gaps[0]} | {gaps[1]} |")
    for name in (*RULES, PLANNER, CLAIRVOYANT):
        m, h = _pair_interval(refs[name])
        mark = " (reference rule)" if name == ref_rule else ""
        g = [f"{(float(np.mean(refs[name])) - rule) / span[r]:.2f}" if span[r] > 0 else ""
             for r in (PLANNER, CLAIRVOYANT)]
        own = "" if name == ref_rule else crossed(
            np.array([float(np.mean(p)) for p in refs[name]]) - rule_pairs, "+")
        lines.append(f"| {name}{mark} | {m:.2f} ± {h:.2f} | {own} | {g[0]} | {g[1]} |")
    npairs = len(refs[ref_rule])
    head = (f"Observation {args.observation}, impairment {args.impairment}. "
            f"{_seed_text(seeds)} x {args.timesteps:,} env steps per algorithm on the "
            f"train pairs; every one of the {npairs} test pairs from its record's start, "
            f"{args.draws} driver draws each (its own reset seeds), the same "
            f"episodes for every policy. Learned rows: mean over the training seeds and the "
            f"test pairs, 95 % interval of that crossed design (seeds and pairs both random; "
            f"gap closed: t-interval over the seeds); the others: t-interval over the pairs' "
            f"means. \"Minus the rule\": the policy's return on each test pair less the "
            f"reference rule's on it, with the same intervals. Reference rule, the best on the "
            f"train pairs: {ref_rule}. {_wall_text(time.perf_counter() - t0)} "
            f"{machine_line(LIBS)}.")
    table = head + "\n\n" + "\n".join(lines) + "\n"
    mark = " ".join(["table", *([args.observation] if args.observation != "default" else []),
                     *(["impairment off"] if args.impairment == "off" else [])])
    write_section(args.out, mark, table)
    print(table)


if __name__ == "__main__":
    main()
