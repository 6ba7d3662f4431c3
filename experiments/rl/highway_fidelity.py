"""Does the compiled ``idmts/highway-fast-v0`` produce the traffic of ``idmts/highway-v1``?

Both envs run the same scene (population ``ngsim_i80``, 3 lanes, 20 traffic vehicles, density
1, 10 Hz, 40 s), without distraction and with the naturalistic stochastic schedule
(``{type: stochastic, demand_scale: 3}``: the package's naturalistic tasks at three times their
demand, so that the tasks show), and with that schedule impairing the drivers
(``impairment: default``: each task kind's delay and glances), with the ego on the keep-lane
baseline (IDLE every step), over
``--episodes`` seeds each (0, 1, ...; the two envs draw their scenes from generators of their
own, so seed i is not the same scene in both: the comparison is between distributions). After
every agent step (1 s) the traffic is sampled with one function for both envs (``sample``):
speeds, lanes (a lane change is a lane index that differs from the previous sample), and each
traffic vehicle's time headway to the leader in its lane (bumper gap / speed, for a leader within
200 m and a speed above 1 m/s). Per episode: mean traffic speed, lane changes per vehicle and
minute, the median time headway, the BAR share (``info["share_bar"]``), the vehicles that
collided (``info["episode_collisions"]``), whether the ego crashed, and the length (s). The
table gives the mean over episodes with its 95 % Student-t interval (``idmts_env.stats``),
the ego's crash share with its Wilson interval, and the pooled 10/50/90 % quantiles of the
headways; the wall time of each env's episodes is printed too.

Writes the table into ``highway_fidelity.md`` between its ``<!-- table -->`` markers. Run:
``python experiments/rl/highway_fidelity.py [--episodes N]``.
"""

from __future__ import annotations

import argparse
import re
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import idmts_env  # noqa: F401 - registers the ids
from idmts_env.envs import highway_fast_kernel as k
from idmts_env.provenance import machine_line
from idmts_env.stats import format_interval, wilson_interval

HERE = Path(__file__).resolve().parent
SCENE: dict[str, Any] = {"population": "ngsim_i80", "lanes_count": 3, "vehicles_count": 20,
                         "vehicles_density": 1.0, "simulation_frequency": 10,
                         "policy_frequency": 1, "duration": 40}
"""The scene of both envs (idmts/highway-v1's defaults, spelled out)."""
IDS = ("idmts/highway-v1", "idmts/highway-fast-v0")
_X3 = {"type": "stochastic", "demand_scale": 3.0}
DISTRACTIONS: dict[str, dict[str, Any]] = {
    "none": {"distraction": None},
    "stochastic x3": {"distraction": _X3},
    "stochastic x3, impaired": {"distraction": _X3, "impairment": "default"}}
"""The schedules compared (``distraction`` and ``impairment`` of both envs)."""
IDLE = 1


def sample(x: np.ndarray, y: np.ndarray, v: np.ndarray, lane: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Time headways (s) and lanes of the traffic (vehicles 1..): the leader is the nearest
    vehicle ahead within 3 m of the lane's centre (``Road.neighbour_vehicles``' margin).

    Parameters
    ----------
    x, y, v : numpy.ndarray
        Positions (m) and speeds (m/s) of every vehicle, the ego first.
    lane : numpy.ndarray
        Lane index of every vehicle.

    Returns
    -------
    headways : numpy.ndarray
        One per traffic vehicle with a leader within 200 m and a speed above 1 m/s.
    lanes : numpy.ndarray
        The traffic's lanes.
    """
    out = []
    for j in range(1, len(x)):
        on = (np.abs(y - 4.0 * lane[j]) <= 3.0) & (x >= x[j])
        on[j] = False
        if not on.any():
            continue
        gap = np.min(x[on]) - x[j] - k.LENGTH
        if gap < 200.0 and v[j] > 1.0:
            out.append(max(gap, 0.0) / v[j])
    return np.array(out), lane[1:].copy()


def _state_v1(env: Any) -> tuple[np.ndarray, ...]:
    vs = env.unwrapped.road.vehicles
    return (np.array([u.position[0] for u in vs]), np.array([u.position[1] for u in vs]),
            np.array([u.speed for u in vs]), np.array([u.lane_index[2] for u in vs]))


def _state_fast(env: Any) -> tuple[np.ndarray, ...]:
    b = env.unwrapped.batch
    return (b.VF[0, k.X].copy(), b.VF[0, k.Y].copy(), b.VF[0, k.SP].copy(),
            b.VI[0, k.LANE].copy())


def episode(env: Any, seed: int, state: Any) -> tuple[dict[str, float], np.ndarray]:
    """One keep-lane episode: its figures and its headway samples."""
    env.reset(seed=seed)
    x, y, v, lane = state(env)
    _, lanes = sample(x, y, v, lane)
    speeds, heads, bar = [], [], []
    changes = 0
    steps = 0
    term = trunc = False
    info: dict[str, Any] = {}
    while not (term or trunc):
        _, _, term, trunc, info = env.step(IDLE)
        steps += 1
        x, y, v, lane = state(env)
        h, now = sample(x, y, v, lane)
        changes += int(np.sum(now != lanes))
        lanes = now
        speeds.append(float(np.mean(v[1:])))
        heads.append(h)
        bar.append(float(info["share_bar"]))
    hw = np.concatenate(heads) if heads else np.zeros(0)
    n = len(lanes)
    return {"speed": float(np.mean(speeds)),
            "lc": changes / max(n, 1) / (steps / 60.0),
            "headway": float(np.median(hw)) if hw.size else float("nan"),
            "bar": 100.0 * float(np.mean(bar)),
            "coll": float(info["episode_collisions"]),
            "ego_crash": float(term),
            "length": float(steps)}, hw


def run(env_id: str, episodes: int, tasks: dict[str, Any] | None = None
        ) -> tuple[list[dict[str, float]], np.ndarray, float]:
    """``episodes`` keep-lane episodes of ``env_id`` on seeds 0, 1, ...; ``tasks``: the
    ``distraction`` and ``impairment`` keys."""
    env = gym.make(env_id, config={**SCENE, **(tasks or {})})
    state = _state_fast if env_id.endswith("fast-v0") else _state_v1
    episode(env, 0, state)  # warm-up (compilation)
    t = time.perf_counter()
    rows, hws = [], []
    for s in range(episodes):
        r, hw = episode(env, s, state)
        rows.append(r)
        hws.append(hw)
    env.close()
    return rows, np.concatenate(hws), time.perf_counter() - t


COLUMNS = ("env", "distraction", "traffic speed (m/s)", "lane changes / veh / min",
           "median headway (s)", "headway q10 / q50 / q90 (s)", "BAR %",
           "collided vehicles / ep", "ego crashed", "length (s)")


def table(results: dict[tuple[str, str], tuple[list[dict[str, float]], np.ndarray, float]],
          episodes: int) -> str:
    """The Markdown table of both envs."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for (env_id, dist), (rows, hw, _) in results.items():
        col = {key: [r[key] for r in rows] for key in rows[0]}
        crashes = int(sum(col["ego_crash"]))
        lo, hi = wilson_interval(crashes, len(rows))
        q = np.quantile(hw, [0.1, 0.5, 0.9]) if hw.size else [float("nan")] * 3
        lines.append(
            f"| `{env_id}` | {dist} | {format_interval(col['speed'])} | "
            f"{format_interval(col['lc'])} | "
            f"{format_interval(col['headway'])} | {q[0]:.2f} / {q[1]:.2f} / {q[2]:.2f} | "
            f"{format_interval(col['bar'], 1)} | {format_interval(col['coll'])} | "
            f"{crashes}/{len(rows)} ({100 * lo:.0f}-{100 * hi:.0f} %) | "
            f"{format_interval(col['length'], 1)} |")
    walls = ", ".join(f"`{env_id}` ({dist}) {wall:.1f} s"
                      for (env_id, dist), (_, _, wall) in results.items())
    return "\n".join(lines) + f"\n\n{episodes} episodes per env (seeds 0-{episodes - 1}); " \
        f"wall time of the episodes: {walls}. " \
        f"{machine_line(('numpy', 'numba', 'gymnasium', 'highway-env'))}.\n"


def main() -> None:
    """Run both envs and write the table."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=int, default=100)
    args = ap.parse_args()
    warnings.filterwarnings("ignore")
    results = {}
    for dist, schedule in DISTRACTIONS.items():
        for env_id in IDS:
            results[env_id, dist] = run(env_id, args.episodes, schedule)
            print(f"{env_id} ({dist}): {args.episodes} episodes in "
                  f"{results[env_id, dist][2]:.1f} s")
    text = table(results, args.episodes)
    print(text)
    md = HERE / "highway_fidelity.md"
    old = md.read_text()
    new = re.sub(r"<!-- table -->.*?<!-- /table -->", lambda m: f"<!-- table -->\n{text}"
                 "<!-- /table -->", old, flags=re.S)
    md.write_text(new)


if __name__ == "__main__":
    main()
