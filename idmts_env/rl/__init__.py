"""Stable-Baselines3 layer: recipes, callbacks, evaluation and the ``train``/``evaluate`` commands.

Training recipes (YAML), callbacks, evaluation against the environments' baselines, and the
``idmts train`` / ``idmts evaluate`` commands.

The names below are imported from ``idmts_env.rl.recipes``, ``idmts_env.rl.train``,
``idmts_env.rl.evaluate`` and ``idmts_env.rl.callbacks`` on first use, so that importing the
package stays fast for the command line. The functions ``train`` and ``evaluate`` share their
submodules' names: import them from ``idmts_env.rl.train`` and ``idmts_env.rl.evaluate``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .callbacks import TRAFFIC_KEYS, TrafficStatsCallback, make_callbacks
    from .evaluate import (
        EpisodeStats,
        baselines,
        format_table,
        make_eval_env,
        model_policy,
        run_episode,
        summarise,
    )
    from .recipes import (
        ALGOS,
        ENV_ALIASES,
        OFF_POLICY,
        Recipe,
        algo_class,
        default_recipe,
        resolve_env_id,
    )
    from .train import TrainResult, make_env

_HOME: dict[str, str] = {
    "TRAFFIC_KEYS": "callbacks", "TrafficStatsCallback": "callbacks",
    "make_callbacks": "callbacks", "EpisodeStats": "evaluate", "baselines": "evaluate",
    "format_table": "evaluate", "make_eval_env": "evaluate",
    "model_policy": "evaluate", "run_episode": "evaluate", "summarise": "evaluate",
    "ALGOS": "recipes", "ENV_ALIASES": "recipes", "OFF_POLICY": "recipes", "Recipe": "recipes",
    "algo_class": "recipes", "default_recipe": "recipes", "resolve_env_id": "recipes",
    "TrainResult": "train", "make_env": "train",
}


def __getattr__(name: str) -> Any:
    """Import a public name from its submodule on first use."""
    if name in _HOME:
        return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ALGOS", "ENV_ALIASES", "OFF_POLICY", "TRAFFIC_KEYS", "EpisodeStats", "Recipe",
           "TrafficStatsCallback", "TrainResult", "algo_class", "baselines", "default_recipe",
           "format_table", "make_callbacks", "make_env", "make_eval_env", "model_policy",
           "resolve_env_id", "run_episode", "summarise"]
