"""Evaluate trained agents and the environments' non-learning baselines on the same seeds.

Per episode: return, collisions, minimum time-to-collision (s), hard-braking events, mean speed
(m/s) and the share of time the IDMTS drivers spend in each regime (FDR/CFR/BAR), read from the
shared ``info`` keys of ``idmts_env.traffic.INFO_KEYS``; the numeric per-step keys of
``EXTRA_SUM_KEYS`` are summed and those of ``EXTRA_MEAN_KEYS`` averaged when an env
reports them.

Baselines come from the environment class's ``baselines()`` hook (name ->
``Baseline``). Each is built for the environment it is evaluated in (``EnvPolicy``), since
some read that environment's state (the foresight oracle of ``idmts/workload-v0``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from ..traffic import SHARE_KEYS, Policy, as_policy

EXTRA_SUM_KEYS: tuple[str, ...] = ("delivered", "expired")
"""Per-step counters summed over the episode when an env reports them."""

EXTRA_MEAN_KEYS: tuple[str, ...] = ("speed_std", "mean_task_saturation", "ego_gap")
"""Per-step values averaged over the episode when an env reports them."""


class EnvPolicy:
    """A policy built for the environment it runs in, from a ``Baseline`` factory.

    ``run_episode`` binds it to its environment before the episode, so a policy that reads
    the environment's state (the foresight oracle) reads the one it acts in.

    Parameters
    ----------
    factory : Callable
        Called with the unwrapped environment; returns a callable or an object with
        ``predict``.
    """

    def __init__(self, factory: Any) -> None:
        self.factory = factory

    def bind(self, env: gym.Env) -> Policy:
        """The policy for ``env`` (``obs -> action``)."""
        return as_policy(self.factory(env.unwrapped))

    def __call__(self, obs: Any) -> Any:
        raise TypeError("an EnvPolicy acts once bound to an environment: use bind(env) or "
                        "run_episode")


@dataclass
class EpisodeStats:
    """Statistics of one episode (see the module docstring).

    Parameters
    ----------
    ret : float
        Undiscounted return.
    length : int
        Agent steps.
    collisions : float
        Collisions (count).
    min_ttc : float
        Minimum time-to-collision (s).
    hard_braking : float
        Hard-braking events (count).
    mean_speed : float
        Mean of the per-step mean speeds (m/s).
    shares : tuple of float
        Mean regime shares FDR, CFR, BAR (dimensionless).
    extra : dict
        Totals of ``EXTRA_SUM_KEYS`` and means of ``EXTRA_MEAN_KEYS``.
    trace : list of dict
        Numeric ``info`` entries of every step, when recorded.
    """

    ret: float = 0.0
    length: int = 0
    collisions: float = 0.0
    min_ttc: float = math.inf
    hard_braking: float = 0.0
    mean_speed: float = math.nan
    shares: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    extra: dict[str, float] = field(default_factory=dict)
    trace: list[dict[str, float]] = field(default_factory=list)


def _num(x: Any) -> float | None:
    if isinstance(x, (bool, np.bool_, int, float, np.integer, np.floating)):
        return float(x)
    return None


def run_episode(env: gym.Env, policy: Policy, seed: int, record_trace: bool = False,
                frames: list[np.ndarray] | None = None, max_steps: int = 100_000
                ) -> EpisodeStats:
    """Roll out a policy for one episode.

    Parameters
    ----------
    env : gymnasium.Env
        The environment.
    policy : Callable
        ``obs -> action``.
    seed : int
        Seed of ``env.reset``.
    record_trace : bool
        Keep the numeric ``info`` entries of every step in ``EpisodeStats.trace``.
    frames : list or None
        Append ``env.render()`` of every step to it.
    max_steps : int
        Cap on the episode length (agent steps).

    Returns
    -------
    EpisodeStats
        The episode's statistics.
    """
    if isinstance(policy, EnvPolicy):
        policy = policy.bind(env)
    obs, info = env.reset(seed=seed)
    st = EpisodeStats()
    speeds: list[float] = []
    shares: list[tuple[float, ...]] = []
    sums = dict.fromkeys(EXTRA_SUM_KEYS + EXTRA_MEAN_KEYS, 0.0)
    seen: set[str] = set()
    if frames is not None:
        frames.append(env.render())
    for _ in range(max_steps):
        action = policy(obs)
        obs, reward, term, trunc, info = env.step(action)
        st.ret += float(reward)
        st.length += 1
        c = _num(info.get("collisions"))
        if c is not None:
            st.collisions += c
        ttc = _num(info.get("min_ttc"))
        if ttc is not None and ttc < st.min_ttc:
            st.min_ttc = ttc
        hb = _num(info.get("hard_braking"))
        if hb is not None:
            st.hard_braking += hb
        sp = _num(info.get("mean_speed"))
        if sp is not None:
            speeds.append(sp)
        if all(key in info for key in SHARE_KEYS):
            shares.append(tuple(float(info[key]) for key in SHARE_KEYS))
        for key in EXTRA_SUM_KEYS + EXTRA_MEAN_KEYS:
            val = _num(info.get(key))
            if val is not None:
                sums[key] += val
                seen.add(key)
        if record_trace:
            row = {"step": float(st.length), "reward": float(reward)}
            for key, val in info.items():
                v = _num(val)
                if v is not None:
                    row[key] = v
            st.trace.append(row)
        if frames is not None:
            frames.append(env.render())
        if term or trunc:
            break
    if speeds:
        st.mean_speed = float(np.mean(speeds))
    if shares:
        st.shares = tuple(float(x) for x in np.nanmean(np.array(shares), axis=0))
    st.extra = {k: sums[k] / (st.length if k in EXTRA_MEAN_KEYS else 1) for k in seen}
    return st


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
    def act(obs: Any) -> Any:
        return model.predict(obs, deterministic=deterministic)[0]
    return act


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
