"""``idmts train`` and ``idmts evaluate``.

    idmts train --config configs/agents/ppo_platoon.yaml [--out DIR] [--timesteps N]
    idmts train --env idmts/platoon-v1 --algo ppo --timesteps 50000 --out runs/ppo
    idmts train --resume runs/ppo [--timesteps N]          # continue from the last checkpoint
    idmts evaluate --model runs/ppo/model.zip --episodes 5 [--env ID] [--video run.gif]
                   [--plot episode.png]

Configuration errors (unknown keys, bad values, missing files) print one line naming the
problem and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..rl.recipes import ALGOS

EXIT_CONFIG = 2
"""Exit status of configuration errors."""


def _json_mapping(text: str) -> dict[str, Any]:
    try:
        val = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"not valid JSON: {exc}") from None
    if not isinstance(val, dict):
        raise argparse.ArgumentTypeError("expected a JSON object")
    return val


# -- train ------------------------------------------------------------------------------------
def configure_train(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``idmts train``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("--config", help="recipe name (configs/agents/<name>.yaml) or YAML path")
    parser.add_argument("--env", help="env id (idmts/platoon-v1, idmts/highway-v1, idmts/"
                                      "distraction-v0) or platoon | highway | distraction")
    parser.add_argument("--algo", choices=ALGOS, help="algorithm")
    parser.add_argument("--timesteps", type=int, help="budget: total env steps (overrides the "
                                                      "recipe's total_timesteps)")
    parser.add_argument("--n-envs", type=int, help="parallel environments")
    parser.add_argument("--seed", type=int, help="random seed")
    parser.add_argument("--env-config", type=_json_mapping,
                        help="JSON object merged into the recipe's env_config")
    parser.add_argument("--hyperparams", type=_json_mapping,
                        help="JSON object merged into the recipe's hyperparams")
    parser.add_argument("--out", help="output directory (default runs/<recipe name>)")
    parser.add_argument("--resume", metavar="DIR",
                        help="continue the run in DIR from its newest checkpoint")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")


def _build_recipe(args: argparse.Namespace) -> tuple[Any, Path]:
    from ..rl.recipes import Recipe, default_recipe

    if args.resume:
        out = Path(args.resume)
        if not (out / "recipe.yaml").exists():
            raise FileNotFoundError(f"--resume: {out / 'recipe.yaml'} not found")
        recipe = Recipe.from_yaml(out / "recipe.yaml")
        if args.config or args.env or args.algo:
            raise ValueError("--resume takes the recipe from DIR/recipe.yaml; drop --config, "
                             "--env and --algo")
    elif args.config:
        recipe = Recipe.from_yaml(args.config)
        if args.env or args.algo:
            raise ValueError("--config already names the env and algo; drop --env/--algo")
        out = Path(args.out) if args.out else Path("runs") / recipe.name
    else:
        if not (args.env and args.algo):
            raise ValueError("give --config, or both --env and --algo (or --resume DIR)")
        recipe = default_recipe(args.env, args.algo)
        out = Path(args.out) if args.out else Path("runs") / recipe.name
    recipe = recipe.with_overrides(total_timesteps=args.timesteps, n_envs=args.n_envs,
                                   seed=args.seed, env_config=args.env_config,
                                   hyperparams=args.hyperparams)
    return recipe, out


def _rl_missing(command: str) -> bool:
    """Print a one-line hint and return True when Stable-Baselines3 is not installed."""
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None:
        print(f"idmts {command}: error: Stable-Baselines3 is not installed; "
              "pip install 'idmts-env[rl]'", file=sys.stderr)
        return True
    return False


def run_train(args: argparse.Namespace) -> int:
    """Run ``idmts train``: train from a recipe and print where the model went.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_train``.

    Returns
    -------
    int
        0, or ``EXIT_CONFIG`` after a configuration error (one line on stderr) or when
        Stable-Baselines3 is not installed.
    """
    if _rl_missing("train"):
        return EXIT_CONFIG
    try:
        recipe, out = _build_recipe(args)
        _check_env_config(recipe.env, recipe.env_config)
    except (ValueError, FileNotFoundError) as exc:
        print(f"idmts train: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    from ..rl.train import train

    try:
        res = train(recipe, out, resume=bool(args.resume), progress_bar=not args.no_progress,
                    verbose=args.verbose)
    except (ValueError, FileNotFoundError) as exc:
        print(f"idmts train: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    rate = res.timesteps / res.seconds if res.seconds > 0 else float("nan")
    print(f"{recipe.name}: {recipe.algo} on {recipe.env}, {res.timesteps} timesteps in "
          f"{res.seconds:.1f} s; model {res.model_path}"
          + (f" (resumed from {res.resumed_from})" if res.resumed_from else "")
          + (f"; {rate:,.0f} steps/s this run" if not args.resume else ""))
    return 0


def _check_env_config(env_id: str, env_config: dict[str, Any]) -> None:
    """Build the env once so that a bad env_config key fails before any worker starts."""
    from ..rl.evaluate import make_eval_env

    try:
        env = make_eval_env(env_id, env_config)
    except ValueError as exc:
        raise ValueError(f"env_config for {env_id}: {exc}") from None
    except Exception as exc:  # gymnasium raises its own errors for unknown ids
        if type(exc).__name__ in ("NameNotFound", "NamespaceNotFound", "VersionNotFound",
                                  "UnregisteredEnv", "Error"):
            raise ValueError(f"env: {exc}") from None
        raise
    env.close()


# -- evaluate ---------------------------------------------------------------------------------
def configure_evaluate(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``idmts evaluate``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("--model", required=True,
                        help="model .zip, or a training directory (uses its model.zip)")
    parser.add_argument("--env", help="env id (default: the one in the run's recipe.yaml)")
    parser.add_argument("--algo", choices=ALGOS,
                        help="algorithm (default: detected from the model file)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes per policy")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first episode")
    parser.add_argument("--env-config", type=_json_mapping,
                        help="JSON object merged into the env config of the run's recipe")
    parser.add_argument("--stochastic", action="store_true", help="sample actions")
    parser.add_argument("--no-baselines", action="store_true", help="agent only")
    parser.add_argument("--video", metavar="PATH",
                        help="save the agent's first episode (imageio formats if installed; "
                             "else .gif via Pillow, else a PNG contact sheet)")
    parser.add_argument("--plot", metavar="PATH", help="plot the agent's first episode")
    parser.add_argument("--markdown", metavar="PATH", help="also write the table to PATH")


def find_recipe(model_path: Path) -> Path | None:
    """The ``recipe.yaml`` of the run a model file belongs to.

    Parameters
    ----------
    model_path : pathlib.Path
        The model file.

    Returns
    -------
    pathlib.Path or None
        ``recipe.yaml`` in the model's folder or in one of the two folders above it (the first
        found); None if there is none.
    """
    for d in (model_path.parent, model_path.parent.parent, model_path.parent.parent.parent):
        if (d / "recipe.yaml").exists():
            return d / "recipe.yaml"
    return None


def detect_algo(model_path: Path) -> str:
    """The algorithm of a saved SB3 model, from the policy class recorded in the zip.

    Parameters
    ----------
    model_path : pathlib.Path
        The model ``.zip``.

    Returns
    -------
    str
        One of ``ALGOS``.

    Raises
    ------
    ValueError
        If the file is not a Stable-Baselines3 model or its algorithm cannot be told.
    """
    import zipfile

    try:
        with zipfile.ZipFile(model_path) as z:
            data = json.loads(z.read("data"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ValueError(f"--model {model_path}: not a Stable-Baselines3 model ({exc})") from None
    module = str(data.get("policy_class", {}).get("__module__", ""))
    if "sb3_contrib.common.recurrent" in module:
        return "recurrentppo"
    for algo in ALGOS:
        if f"stable_baselines3.{algo}." in module:
            return algo
    if "stable_baselines3.common.policies" in module:
        return "ppo"
    raise ValueError(f"--model {model_path}: cannot tell the algorithm from {module!r}; "
                     "pass --algo")


def run_evaluate(args: argparse.Namespace) -> int:
    """Run ``idmts evaluate``: evaluate a model and the env's baselines on the same seeds.

    Prints a table of the episode statistics; optionally writes it as Markdown and saves a
    video and a plot of the agent's first episode.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_evaluate``.

    Returns
    -------
    int
        0, or ``EXIT_CONFIG`` after a configuration error (one line on stderr) or when
        Stable-Baselines3 is not installed.
    """
    if _rl_missing("evaluate"):
        return EXIT_CONFIG
    from ..rl.recipes import Recipe, algo_class, resolve_env_id

    try:
        path = Path(args.model)
        if path.is_dir():
            path = path / "model.zip"
        if not path.exists():
            raise FileNotFoundError(f"--model: {path} not found")
        recipe_file = find_recipe(path)
        recipe = Recipe.from_yaml(recipe_file) if recipe_file else None
        if args.env:
            env_id = resolve_env_id(args.env)
        elif recipe is not None:
            env_id = recipe.env
        else:
            raise ValueError("--env is needed (no recipe.yaml next to the model)")
        env_config = dict(recipe.env_config) if recipe is not None and \
            recipe.env == env_id else {}
        env_config.update(args.env_config or {})
        _check_env_config(env_id, env_config)
        algo = args.algo or (recipe.algo if recipe is not None else detect_algo(path))
        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    except (ValueError, FileNotFoundError) as exc:
        print(f"idmts evaluate: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG

    import torch

    from ..rl.evaluate import (
        baselines,
        evaluate,
        format_table,
        model_policy,
        plot_trace,
        save_video,
        summarise,
    )

    torch.set_num_threads(1)
    model = algo_class(algo).load(path, device="cpu")
    frames: list | None = [] if args.video else None
    rows: dict[str, dict[str, float]] = {}
    agent = evaluate(model_policy(model, not args.stochastic), env_id, env_config,
                     args.episodes, args.seed, record_trace=bool(args.plot), frames=frames)
    rows[f"{algo} ({path.name})"] = summarise(agent)
    if not args.no_baselines:
        for name, (policy, overrides) in baselines(env_id, env_config).items():
            stats = evaluate(policy, env_id, {**env_config, **overrides}, args.episodes,
                             args.seed)
            rows[f"baseline: {name}"] = summarise(stats)
    table = format_table(rows)
    print(f"{env_id}, {args.episodes} episodes per policy, seeds {args.seed}.."
          f"{args.seed + args.episodes - 1}")
    print(table)
    if args.markdown:
        Path(args.markdown).parent.mkdir(parents=True, exist_ok=True)
        Path(args.markdown).write_text(table + "\n")
    if args.video:
        print(f"video: {save_video(frames, args.video)}")
    if args.plot:
        print(f"plot: {plot_trace(agent[0].trace, args.plot, f'{algo} on {env_id}')}")
    return 0


__all__ = ["configure_evaluate", "configure_train", "detect_algo", "find_recipe",
           "run_evaluate", "run_train"]
