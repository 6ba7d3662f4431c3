"""Helpers shared by the test modules: reference laws, leader trajectories, schedules, data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

REPO = Path(__file__).resolve().parents[1]
FULL_DATA = REPO / "data" / "ngsim_i80_pairs.csv.gz"
"""The full 228-pair NGSIM I-80 file kept in the repository."""


def reference_law(model, s, v, dv, p, demand=0.0, cap=1.0):
    """Plain-Python transcription of the laws: Eqs. (4), (6)-(10), s* with the max of 0, and
    for IDMTS with demand the README's free-road rule (demand weighted by min(1, H v / s),
    the braking it adds floored at b, the free-road term lowered by min(b/a, psi_1 min(1,
    demand/capacity)))."""
    from idmts_env.models import FOLLOWING_HEADWAY, FREE_ROAD_SLOWDOWN

    s_star = p.s0 + max(0.0, v * p.T + v * dv / (2 * math.sqrt(p.a * p.b)))
    free = 1 - (v / p.v0) ** 4
    follow = 1 - (s_star / s) ** 2
    if model == "idm":
        return p.a * (1 - (v / p.v0) ** 4 - (s_star / s) ** 2)
    if model == "idm+":
        return p.a * min(free, follow)
    weight = min(1.0, FOLLOWING_HEADWAY * v / s)
    adapt = 1 - ((v * p.T / s + demand * weight) / cap) ** p.gamma / (1 - p.delta)
    if demand > 0:
        adapt_0 = 1 - (v * p.T / s / cap) ** p.gamma / (1 - p.delta)
        psi_1 = 1 - (1 - FREE_ROAD_SLOWDOWN) ** 4
        slow = max(free - min(p.b / p.a, psi_1 * min(1.0, demand / cap)), min(free, -p.b / p.a))
        adapt = min(max(adapt, min(adapt_0, -p.b / p.a)), slow)
    return p.a * min(free, follow, adapt)


def phone_call(t2, t4, demand=0.3, drivers="all"):
    """Distraction config of the paper's Fig. 1: one phone call from t2 to t4 (s)."""
    return {"type": "fixed", "intervals": [[t2, t4]], "demand": demand, "drivers": drivers}


def random_leader(n=400, dt=0.1, seed=0, x0=40.0, v0=12.0):
    """A leader with piecewise-constant accelerations in [-2.5, 1.5] m/s2 held 4 s each,
    integrated exactly (trapezoidal positions, speed clipped at 0). Returns t, x, v."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    acc = np.repeat(rng.uniform(-2.5, 1.5, n // 40 + 1), 40)[:n]
    v = np.empty(n)
    x = np.empty(n)
    x[0], v[0] = x0, v0
    for k in range(n - 1):
        v[k + 1] = max(0.0, v[k] + acc[k] * dt)
        x[k + 1] = x[k] + 0.5 * (v[k] + v[k + 1]) * dt
    return t, x, v


def oscillating_leader(seed, duration=90.0, dt=0.1):
    """A congested-traffic leader: speed 11 m/s +- two sine waves (40 s and 13 s periods) with
    random phases, clipped at 0, positions by the trapezoidal rule. Returns t, x, v."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + 1e-9, dt)
    v = 11 + 7 * np.sin(2 * np.pi * t / 40 + rng.uniform(0, 6)) \
        + 2 * np.sin(2 * np.pi * t / 13 + rng.uniform(0, 6))
    v = np.clip(v, 0.0, None)
    x = 40.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    return t, x, v


def write_ngsim_raw(directory: Path, header: bool = True) -> Path:
    """A raw NGSIM trajectory file (feet, ft/s, 10 Hz) with known pairs.

    Vehicle 1 leads 2 for 70 s, then 2 changes lane; 3 (a truck) follows 1 from frame 101; 4
    follows 2 for 30 s only; 2 starts 20 ft/s faster than 1. Written as a CSV with a header, or
    in the header-less ``trajectories-*.txt`` layout.
    """
    rows = []
    frames = np.arange(1, 1001)

    def add(vid, fr, y, v, lane, prec, cls=2, length=15.0):
        for f, yy, vv, ln, pr in zip(fr, y, v, lane, prec, strict=True):
            rows.append(dict(Vehicle_ID=vid, Frame_ID=f, Local_Y=yy, v_Vel=vv, v_Length=length,
                             v_Class=cls, Lane_ID=ln, Preceding=pr))

    v1 = np.full(1000, 30.0)
    y1 = 200.0 + 3.0 * np.arange(1000)
    add(1, frames, y1, v1, [2] * 1000, [0] * 1000)
    lane2 = np.where(frames <= 700, 2, 3)
    add(2, frames, y1 - 60.0, np.full(1000, 30.0) + np.where(frames == 1, 20.0, 0.0), lane2,
        np.where(frames <= 700, 1, 0))
    add(3, frames[100:], y1[100:] - 200.0, v1[100:], [2] * 900, [1] * 900, cls=3, length=40.0)
    add(4, frames[:300], y1[:300] - 150.0, v1[:300], [2] * 300, [2] * 300)
    df = pd.DataFrame(rows)
    p = Path(directory) / ("raw.csv" if header else "raw.txt")
    if header:
        df.to_csv(p, index=False)
    else:
        full = pd.DataFrame({"Vehicle_ID": df.Vehicle_ID, "Frame_ID": df.Frame_ID,
                             "Total_Frames": 1000, "Global_Time": 0, "Local_X": 10.0,
                             "Local_Y": df.Local_Y, "Global_X": 0, "Global_Y": 0,
                             "v_Length": df.v_Length, "v_Width": 6.0, "v_Class": df.v_Class,
                             "v_Vel": df.v_Vel, "v_Acc": 0.0, "Lane_ID": df.Lane_ID,
                             "Preceding": df.Preceding, "Following": 0, "Space_Headway": 0,
                             "Time_Headway": 0})
        full.to_csv(p, sep=" ", header=False, index=False)
    return p


@pytest.fixture
def ngsim_raw(tmp_path):
    """Path of :func:`write_ngsim_raw`'s file (with a header) in a temporary directory."""
    return write_ngsim_raw(tmp_path)
