"""Evaluate trained agents and the environments' non-learning baselines on the same seeds.

Episodes run through the package's one runner, ``idmts_env.episodes.run_episode`` (learned
policies act deterministically); its ``EpisodeStats`` hold the return, collisions, minimum
time-to-collision, hard-braking events, mean speed and regime shares of each episode.

Baselines come from the environment class's ``baselines()`` hook (name ->
``Baseline``). Each is built for the environment it is evaluated in (``EnvPolicy``), since
some read that environment's state (the foresight oracle of ``idmts/workload-v0``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from ..episodes import EXTRA_MEAN_KEYS, EXTRA_SUM_KEYS, EnvPolicy, EpisodeStats, run_episode
from ..traffic import Policy, as_policy


def model_policy(model: Any, deterministic: bool = True) -> Policy:
    """A policy callable from an SB3 model.

    Parameters
    ----------
    model : stable_baselines3.common.base_class.BaseAlgorithm
        The trained model.
    deterministic : bool
        Take the mode of the action distribution.

    Returns
    -------
    Callable
        ``obs -> action``.
    """
    return as_policy(model, deterministic)


def baselines(env_id: str, env_config: Mapping[str, Any] | None = None
              ) -> dict[str, tuple[Policy, dict[str, Any]]]:
    """The non-learning baselines of an environment, from its class's ``baselines()`` hook.

    Parameters
    ----------
    env_id : str
        A registered env id.
    env_config : Mapping or None
        The evaluated configuration.

    Returns
    -------
    dict
        ``{name: (EnvPolicy, config overrides)}``; empty when the env has no hook. Evaluate
        each with its overrides merged over ``env_config`` (``run_episode`` binds it to the
        environment).
    """
    env = make_eval_env(env_id, env_config)
    try:
        hook = getattr(type(env.unwrapped), "baselines", None)
        if not callable(hook):
            return {}
        return {name: (EnvPolicy(base.factory), dict(base.overrides))
                for name, base in hook().items()}
    finally:
        env.close()


def make_eval_env(env_id: str, env_config: Mapping[str, Any] | None = None,
                  render_mode: str | None = None) -> gym.Env:
    """Build an environment for evaluation.

    Parameters
    ----------
    env_id : str
        A registered env id.
    env_config : Mapping or None
        Passed as ``config=`` (omitted when empty).
    render_mode : str or None
        Gymnasium render mode.

    Returns
    -------
    gymnasium.Env
        ``gym.make(env_id, config=env_config)``.
    """
    import idmts_env  # noqa: F401  (registers the ids)

    kwargs: dict[str, Any] = {}
    if env_config:
        kwargs["config"] = dict(env_config)
    if render_mode:
        kwargs["render_mode"] = render_mode
    return gym.make(env_id, **kwargs)


def evaluate(policy: Policy, env_id: str, env_config: Mapping[str, Any] | None, episodes: int,
             seed: int = 0, record_trace: bool = False,
             frames: list[np.ndarray] | None = None) -> list[EpisodeStats]:
    """Evaluate a policy over several seeded episodes.

    Parameters
    ----------
    policy : Callable
        ``obs -> action``.
    env_id : str
        A registered env id.
    env_config : Mapping or None
        The env config.
    episodes : int
        Number of episodes, with seeds ``seed, seed + 1, ...``.
    seed : int
        Seed of the first episode.
    record_trace : bool
        Record the first episode's ``info`` trace.
    frames : list or None
        Render the first episode into it.

    Returns
    -------
    list of EpisodeStats
        One entry per episode.
    """
    env = make_eval_env(env_id, env_config, "rgb_array" if frames is not None else None)
    try:
        return [run_episode(env, policy, seed + k, record_trace and k == 0,
                            frames if k == 0 else None) for k in range(episodes)]
    finally:
        env.close()


def summarise(stats: list[EpisodeStats]) -> dict[str, float]:
    """Summarise episodes.

    Parameters
    ----------
    stats : list of EpisodeStats
        The episodes.

    Returns
    -------
    dict
        Means over episodes (the minimum TTC (s) is the minimum over episodes).
    """
    arr = lambda f: np.array([f(s) for s in stats], float)  # noqa: E731
    shares = np.array([s.shares for s in stats], float)
    out = {
        "episodes": float(len(stats)),
        "return": float(arr(lambda s: s.ret).mean()),
        "return_std": float(arr(lambda s: s.ret).std()),
        "collisions": float(arr(lambda s: s.collisions).mean()),
        "min_ttc": float(arr(lambda s: s.min_ttc).min()),
        "hard_braking": float(arr(lambda s: s.hard_braking).mean()),
        "mean_speed": float(np.nanmean(arr(lambda s: s.mean_speed)))
        if np.any(np.isfinite(arr(lambda s: s.mean_speed))) else math.nan,
        "fdr": math.nan, "cfr": math.nan, "bar": math.nan,
    }
    if np.any(np.isfinite(shares)):
        out["fdr"], out["cfr"], out["bar"] = (float(x) for x in np.nanmean(shares, axis=0))
    keys = sorted({k for s in stats for k in s.extra})
    for k in keys:
        out[k] = float(np.mean([s.extra.get(k, 0.0) for s in stats]))
    return out


def format_table(rows: Mapping[str, Mapping[str, float]]) -> str:
    """A Markdown table of summaries.

    Parameters
    ----------
    rows : Mapping
        Policy name -> ``summarise`` output.

    Returns
    -------
    str
        The table, one row per policy.
    """
    extra = sorted({k for r in rows.values() for k in r} - set(_COLUMNS)
                   - {"episodes", "return_std"})
    cols = list(_COLUMNS) + extra
    head = ["policy"] + [_COLUMNS.get(c, _EXTRA_LABELS.get(c, c)) for c in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for name, r in rows.items():
        cells = [name]
        for c in cols:
            v = r.get(c, math.nan)
            if c == "return":
                cells.append(f"{v:.2f} ± {r.get('return_std', 0.0):.2f}")
            elif c in ("fdr", "cfr", "bar"):
                cells.append("-" if not math.isfinite(v) else f"{100 * v:.1f}")
            elif math.isinf(v):
                cells.append("inf")
            elif math.isnan(v):
                cells.append("-")
            else:
                cells.append(f"{v:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


_COLUMNS = {"return": "return", "collisions": "collisions / ep", "min_ttc": "min TTC (s)",
            "hard_braking": "hard brakes / ep", "mean_speed": "mean speed (m/s)",
            "fdr": "FDR %", "cfr": "CFR %", "bar": "BAR %"}
_EXTRA_LABELS = {"delivered": "tasks delivered / ep", "expired": "tasks expired / ep",
                 "mean_task_saturation": "mean TS", "speed_std": "speed std (m/s)",
                 "ego_gap": "ego gap (m)"}


def save_video(frames: list[np.ndarray], path: str | Path, fps: int = 10) -> Path:
    """Save rendered frames as a video, GIF or contact sheet.

    Uses imageio when installed (any format it knows); else an animated GIF through Pillow
    (``.gif``), else a PNG contact sheet of up to 16 frames via matplotlib.

    Parameters
    ----------
    frames : list of numpy.ndarray
        RGB frames (None entries are skipped).
    path : str or Path
        Output file.
    fps : int
        Frames per second.

    Returns
    -------
    Path
        The written file (a ``.png`` when the contact sheet replaces another format).

    Raises
    ------
    ValueError
        If there is no frame.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = [np.asarray(f) for f in frames if f is not None]
    if not frames:
        raise ValueError("no frames to save: the environment rendered nothing")
    try:
        import imageio.v2 as imageio

        imageio.mimsave(path, frames, fps=fps)
        return path
    except ImportError:
        pass
    if path.suffix.lower() == ".gif":
        from PIL import Image

        step = max(1, len(frames) // 300)
        imgs = [Image.fromarray(f) for f in frames[::step]]
        imgs[0].save(path, save_all=True, append_images=imgs[1:],
                     duration=int(1000 * step / fps), loop=0)
        return path
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pick = np.linspace(0, len(frames) - 1, min(16, len(frames))).astype(int)
    cols = 4
    rows = math.ceil(len(pick) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 3 * rows))
    for ax, k in zip(np.atleast_1d(axes).ravel(), list(pick) + [None] * (rows * cols),
                     strict=False):
        ax.axis("off")
        if k is not None:
            ax.imshow(frames[k])
            ax.set_title(f"step {k}", fontsize=8)
    fig.tight_layout()
    out = path if path.suffix.lower() in (".png", ".pdf", ".svg") else path.with_suffix(".png")
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def plot_trace(trace: list[dict[str, float]], path: str | Path, title: str = "") -> Path:
    """Plot one episode's time series (reward, speeds, regime shares, safety).

    Parameters
    ----------
    trace : list of dict
        ``EpisodeStats.trace``.
    path : str or Path
        Output image.
    title : str
        Figure title.

    Returns
    -------
    Path
        The written image.

    Raises
    ------
    ValueError
        If the trace is empty.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not trace:
        raise ValueError("empty episode trace")
    xkey = "t" if all("t" in r for r in trace) else "step"
    t = np.array([r[xkey] for r in trace])
    groups = [("reward", ("reward",)), ("speed (m/s)", ("mean_speed", "speed_std", "ego_speed",
                                                       "speed")),
              ("regime share", ("share_fdr", "share_cfr", "share_bar")),
              ("safety", ("min_gap", "min_ttc", "hard_braking", "collisions"))]
    groups = [(lab, [k for k in keys if any(k in r for r in trace)]) for lab, keys in groups]
    groups = [g for g in groups if g[1]]
    fig, axes = plt.subplots(len(groups), 1, figsize=(8, 2.2 * len(groups)), sharex=True)
    for ax, (label, keys) in zip(np.atleast_1d(axes), groups, strict=True):
        for k in keys:
            y = np.array([r.get(k, np.nan) for r in trace], float)
            y[~np.isfinite(y)] = np.nan
            ax.plot(t, y, label=k, lw=1)
        ax.set_ylabel(label)
        ax.legend(fontsize=7, loc="upper right")
    np.atleast_1d(axes)[-1].set_xlabel("t (s)" if xkey == "t" else "agent step")
    if title:
        np.atleast_1d(axes)[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


__all__ = ["EXTRA_MEAN_KEYS", "EXTRA_SUM_KEYS", "EnvPolicy", "EpisodeStats", "as_policy",
           "baselines", "evaluate",
           "format_table", "make_eval_env", "model_policy", "plot_trace", "run_episode",
           "save_video", "summarise"]
