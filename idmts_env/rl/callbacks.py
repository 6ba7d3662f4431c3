"""Callbacks of the training recipes.

Periodic checkpoints, evaluation keeping the best model, and TensorBoard logging of the traffic
statistics the environments report in ``info``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CallbackList,
    CheckpointCallback,
    EvalCallback,
)

TRAFFIC_KEYS: tuple[str, ...] = ("mean_speed", "speed_std", "share_fdr", "share_cfr",
                                 "share_bar", "min_ttc", "hard_braking", "collisions")
"""``info`` keys averaged over each rollout and logged under ``traffic/``."""

CHECKPOINT_PREFIX = "rl_model"


class TrafficStatsCallback(BaseCallback):
    """Log the mean of the ``info`` entries of ``TRAFFIC_KEYS`` as ``traffic/<key>``.

    The numeric entries are averaged over the steps since the last log (finite values only).
    """

    def __init__(self, keys: tuple[str, ...] = TRAFFIC_KEYS, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.keys = keys
        self._sums: dict[str, float] = {}
        self._counts: dict[str, int] = {}

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            for key in self.keys:
                val = info.get(key)
                if isinstance(val, (int, float, np.floating, np.integer)) and np.isfinite(val):
                    self._sums[key] = self._sums.get(key, 0.0) + float(val)
                    self._counts[key] = self._counts.get(key, 0) + 1
        return True

    def _on_rollout_end(self) -> None:
        for key, total in self._sums.items():
            self.logger.record(f"traffic/{key}", total / max(self._counts[key], 1))
        self._sums.clear()
        self._counts.clear()


def make_callbacks(out: Path, n_envs: int, checkpoint_freq: int, eval_env: Any | None,
                   eval_freq: int, eval_episodes: int, deterministic: bool,
                   off_policy: bool) -> CallbackList:
    """The callbacks of a training run.

    Parameters
    ----------
    out : Path
        Output directory.
    n_envs : int
        Parallel environments (frequencies are divided by it).
    checkpoint_freq : int
        Env steps over all envs between checkpoints in ``out/checkpoints`` (0: none).
    eval_env : VecEnv or None
        Evaluation environment.
    eval_freq : int
        Env steps between evaluations keeping ``out/best/best_model.zip`` and
        ``out/eval/evaluations.npz`` (0: none).
    eval_episodes : int
        Episodes per evaluation.
    deterministic : bool
        Deterministic actions during evaluation.
    off_policy : bool
        Save the replay buffer with checkpoints.

    Returns
    -------
    CallbackList
        Traffic statistics for TensorBoard, checkpoints and evaluation.
    """
    callbacks: list[BaseCallback] = [TrafficStatsCallback()]
    if checkpoint_freq > 0:
        callbacks.append(CheckpointCallback(
            save_freq=max(checkpoint_freq // n_envs, 1), save_path=str(out / "checkpoints"),
            name_prefix=CHECKPOINT_PREFIX, save_replay_buffer=off_policy,
            save_vecnormalize=False))
    if eval_env is not None and eval_freq > 0 and eval_episodes > 0:
        callbacks.append(EvalCallback(
            eval_env, n_eval_episodes=eval_episodes, eval_freq=max(eval_freq // n_envs, 1),
            log_path=str(out / "eval"), best_model_save_path=str(out / "best"),
            deterministic=deterministic, verbose=0, warn=False))
    return CallbackList(callbacks)


def latest_checkpoint(out: Path) -> tuple[Path, Path | None, int] | None:
    """The newest checkpoint of a run.

    Parameters
    ----------
    out : Path
        Output directory (checkpoints in ``out/checkpoints``).

    Returns
    -------
    tuple or None
        (model zip, replay buffer or None, timesteps); None when there is none.
    """
    ckpt = Path(out) / "checkpoints"
    best: tuple[int, Path] | None = None
    for p in ckpt.glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"):
        try:
            steps = int(p.stem.split("_")[-2])
        except ValueError:
            continue
        if best is None or steps > best[0]:
            best = (steps, p)
    if best is None:
        return None
    steps, path = best
    buf = ckpt / f"{CHECKPOINT_PREFIX}_replay_buffer_{steps}_steps.pkl"
    return path, (buf if buf.exists() else None), steps


__all__ = ["CHECKPOINT_PREFIX", "TRAFFIC_KEYS", "TrafficStatsCallback", "latest_checkpoint",
           "make_callbacks"]
