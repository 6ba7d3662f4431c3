"""Train a Stable-Baselines3 agent from a ``Recipe``.

Output directory layout::

    out/recipe.yaml              the recipe actually used (read again by --resume)
    out/model.zip                the final model
    out/checkpoints/             rl_model_<steps>_steps.zip (+ replay buffer for sac/dqn)
    out/best/best_model.zip      the best model found by periodic evaluation
    out/eval/evaluations.npz     evaluation returns over training
    out/tb/                      TensorBoard logs (``tensorboard --logdir out/tb``)
"""

from __future__ import annotations

import importlib.util
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .callbacks import CHECKPOINT_PREFIX, latest_checkpoint, make_callbacks
from .recipes import OFF_POLICY, Recipe, algo_class


@dataclass(frozen=True)
class TrainResult:
    """Where the model went, how many timesteps it has seen, and the wall time (s)."""

    model_path: Path
    timesteps: int
    seconds: float
    resumed_from: Path | None = None


def gym_id(env_id: str) -> str:
    """The env id with a module prefix for ``gym.make`` in fresh worker processes.

    Parameters
    ----------
    env_id : str
        An env id.

    Returns
    -------
    str
        ``idmts_env:<env_id>`` for the package's ids (so that workers register them first),
        else ``env_id``.
    """
    if ":" in env_id or not env_id.startswith("idmts/"):
        return env_id
    return f"idmts_env:{env_id}"


def make_env(recipe: Recipe, n_envs: int | None = None, seed: int | None = None,
             vec_env: str | None = None) -> Any:
    """The vectorised, Monitor-wrapped training environment of a recipe.

    Parameters
    ----------
    recipe : Recipe
        The recipe.
    n_envs : int or None
        Parallel environments (None: the recipe's).
    seed : int or None
        Seed (None: the recipe's).
    vec_env : str or None
        ``auto`` (SubprocVecEnv when more than one env runs), ``subproc``, ``dummy`` or
        ``native`` (the env's compiled vector env, ``idmts_env.rl.vec_env``; None: the
        recipe's).

    Returns
    -------
    stable_baselines3.common.vec_env.VecEnv
        The vectorised environment.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = recipe.n_envs if n_envs is None else n_envs
    kind = vec_env or recipe.vec_env
    seed = recipe.seed if seed is None else seed
    if kind == "native":
        from .vec_env import make_native_vec_env

        return make_native_vec_env(recipe.env, n, seed, dict(recipe.env_config or {}))
    if kind == "auto":
        kind = "subproc" if n > 1 else "dummy"
    cls = SubprocVecEnv if kind == "subproc" else DummyVecEnv
    kwargs: dict[str, Any] = {"config": dict(recipe.env_config)} if recipe.env_config else {}
    if "rgb_array" not in _render_modes(recipe.env):
        kwargs["render_mode"] = None  # SB3's make_vec_env asks for rgb_array otherwise
    return make_vec_env(gym_id(recipe.env), n_envs=n, seed=seed, vec_env_cls=cls,
                        env_kwargs=kwargs)


def _render_modes(env_id: str) -> list[str]:
    """The render modes the id's environment class declares (empty when unknown)."""
    import gymnasium as gym

    import idmts_env  # noqa: F401  (registers the ids)

    try:
        spec = gym.spec(env_id)
        entry = spec.entry_point
        cls = gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) else entry
    except Exception:  # an id gym.make resolves later (module prefix) or reports itself
        return ["rgb_array"]
    return list(getattr(cls, "metadata", {}).get("render_modes", []))


def progress_bar_available() -> bool:
    """Whether SB3's progress bar can be shown.

    Returns
    -------
    bool
        True when tqdm and rich are both installed (SB3's progress bar needs them).
    """
    return all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))


def train(recipe: Recipe, out: str | Path, resume: bool = False, progress_bar: bool = True,
          verbose: int = 0, log: Callable[[str], None] = print) -> TrainResult:
    """Train a recipe into an output directory (layout in the module docstring).

    Parameters
    ----------
    recipe : Recipe
        The recipe.
    out : str or Path
        Output directory.
    resume : bool
        Continue from the newest checkpoint in ``out`` (model and, for off-policy algorithms,
        replay buffer) up to ``recipe.total_timesteps`` without resetting the counter.
    progress_bar : bool
        Show SB3's progress bar when tqdm and rich are installed.
    verbose : int
        SB3 verbosity.
    log : Callable
        Receives progress messages.

    Returns
    -------
    TrainResult
        Where the model went, its timesteps and the wall time (s).

    Raises
    ------
    FileNotFoundError
        If ``resume`` finds no checkpoint.
    """
    import torch

    torch.set_num_threads(recipe.torch_threads)
    out = Path(out)
    cls = algo_class(recipe.algo)
    off_policy = recipe.algo in OFF_POLICY
    start = latest_checkpoint(out) if resume else None
    if resume and start is None:
        raise FileNotFoundError(f"--resume: no checkpoint {CHECKPOINT_PREFIX}_*_steps.zip in "
                                f"{out / 'checkpoints'}")
    out.mkdir(parents=True, exist_ok=True)
    recipe.to_yaml(out / "recipe.yaml")
    venv = make_env(recipe)
    eval_env = None
    if recipe.eval.get("freq", 0) > 0 and recipe.eval.get("episodes", 0) > 0:
        eval_env = make_env(recipe, n_envs=1, seed=recipe.seed + 10_000, vec_env="dummy")
    # the evaluation env is a DummyVecEnv even when training runs in subprocesses
    warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
    t0 = time.perf_counter()
    try:
        if start is not None:
            path, buffer, steps = start
            model = cls.load(path, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
            if off_policy and buffer is not None:
                model.load_replay_buffer(buffer)
            log(f"resuming {recipe.name} from {path} ({steps} timesteps"
                f"{', with replay buffer' if off_policy and buffer else ''})")
        else:
            model = cls(recipe.policy, venv, seed=recipe.seed, device="cpu", verbose=verbose,
                        tensorboard_log=str(out / "tb"), **recipe.algo_kwargs())
        remaining = recipe.total_timesteps - model.num_timesteps
        if remaining > 0:
            callbacks = make_callbacks(
                out, venv.num_envs, int(recipe.checkpoint.get("freq", 0)), eval_env,
                int(recipe.eval.get("freq", 0)), int(recipe.eval.get("episodes", 0)),
                bool(recipe.eval.get("deterministic", True)), off_policy)
            try:
                model.learn(remaining, callback=callbacks, reset_num_timesteps=start is None,
                            tb_log_name=recipe.name,
                            progress_bar=progress_bar and progress_bar_available())
            except KeyboardInterrupt:
                log("interrupted: saving a checkpoint")
            _save_checkpoint(model, out, off_policy)
        else:
            log(f"{recipe.name}: {model.num_timesteps} timesteps already reached "
                f"(budget {recipe.total_timesteps})")
        model_path = out / "model.zip"
        model.save(model_path)
    finally:
        venv.close()
        if eval_env is not None:
            eval_env.close()
    return TrainResult(model_path, int(model.num_timesteps), time.perf_counter() - t0,
                       start[0] if start else None)


def _save_checkpoint(model: Any, out: Path, off_policy: bool) -> None:
    ckpt = out / "checkpoints"
    ckpt.mkdir(parents=True, exist_ok=True)
    n = model.num_timesteps
    model.save(ckpt / f"{CHECKPOINT_PREFIX}_{n}_steps.zip")
    if off_policy:
        model.save_replay_buffer(ckpt / f"{CHECKPOINT_PREFIX}_replay_buffer_{n}_steps.pkl")


__all__ = ["TrainResult", "gym_id", "make_env", "progress_bar_available", "train"]
