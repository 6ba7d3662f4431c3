"""Per-step cost of IDMTSVehicle vs stock IDMVehicle traffic in highway-env's highway-v0.

Both traffic types run in the same env (same seed, same number of vehicles, same actions),
alternating runs to spread machine noise; the figure is the median per-step time. Also the
per-call cost of the compiled scalar law (dispatcher and cached entry point) against a pure
Python port of the same formula, and of each class's ``acceleration()``.

    .venv/bin/python benchmarks/bench_vehicles.py [--vehicles 20 50] [--steps 30] [--rounds 5]
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
import timeit
import warnings

import gymnasium as gym
import highway_env
import numba
import numpy as np

import idmts_env  # noqa: F401
from idmts_env.models import law

warnings.filterwarnings("ignore")

TYPES = {
    "IDMVehicle": "highway_env.vehicle.behavior.IDMVehicle",
    "IDMTSVehicle": "idmts_env.vehicles.IDMTSVehicle",
}


def per_step(vehicle_type: str, n: int, steps: int, seed: int) -> float:
    env = gym.make("highway-v0", config={"other_vehicles_type": vehicle_type,
                                         "vehicles_count": n})
    env.reset(seed=seed)
    t, done = 0.0, 0
    while done < steps:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(1)  # IDLE
        t += time.perf_counter() - t0
        done += 1
        if term or trunc:
            env.reset(seed=seed + done)
    env.close()
    return t / steps


def _py_law(model, s, v, dv, a, b, s0, v0, T, delta, gamma, demand, capacity):
    s = max(s, 1e-3)
    v = max(v, 0.0)
    r = v / v0
    r2 = r * r
    free = 1.0 - r2 * r2
    z = v * T + v * dv / (2.0 * math.sqrt(a * b))
    q = (s0 + max(z, 0.0)) / s
    follow = 1.0 - q * q
    reg = 1 if follow < free else 0
    best = min(free, follow)
    ts = max((v * T / s + demand) / capacity, 1e-300)
    adapt = 1.0 - math.exp(gamma * math.log(ts)) / (1.0 - delta)
    if adapt < best:
        reg, best = 2, adapt
    return a * best, reg


def call_costs() -> dict[str, float]:
    args = (2, 30.0, 20.0, 1.0, 1.0, 1.5, 2.0, 30.0, 1.2, 0.8, 3.0, 0.1, 1.0)
    law(*args)
    entry = next(iter(law.overloads.values())).entry_point
    n = 200_000
    out = {
        "law (numba dispatcher)": timeit.timeit(lambda: law(*args), number=n) / n,
        "law (cached entry point)": timeit.timeit(lambda: entry(*args), number=n) / n,
        "pure-Python port": timeit.timeit(lambda: _py_law(*args), number=n) / n,
    }
    env = gym.make("highway-v0", config={"vehicles_count": 10, "other_vehicles_type":
                                         TYPES["IDMTSVehicle"]})
    env.reset(seed=0)
    road = env.unwrapped.road
    from highway_env.vehicle.behavior import IDMVehicle
    ts_v = road.vehicles[3]
    idm_v = IDMVehicle.create_from(ts_v)
    front, _ = road.neighbour_vehicles(ts_v)
    m = 50_000
    out["IDMTSVehicle.acceleration()"] = timeit.timeit(
        lambda: ts_v.acceleration(ts_v, front), number=m) / m
    out["IDMVehicle.acceleration()"] = timeit.timeit(
        lambda: idm_v.acceleration(idm_v, front), number=m) / m
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vehicles", type=int, nargs="+", default=[20, 50])
    p.add_argument("--steps", type=int, default=20, help="policy steps per run (15 frames)")
    p.add_argument("--rounds", type=int, default=5, help="alternating runs per type")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    print(f"python {platform.python_version()} on {platform.machine()} "
          f"({platform.processor() or platform.platform()})")
    print(f"numpy {np.__version__}, numba {numba.__version__}, gymnasium {gym.__version__}, "
          f"highway-env {highway_env.__version__ if hasattr(highway_env, '__version__') else '?'}")
    print("\nper-call cost (us):")
    for k, v in call_costs().items():
        print(f"  {k:32s} {v * 1e6:7.3f}")
    print("\nhighway-v0 per policy step (15 simulation frames), median of alternating runs:")
    for n in args.vehicles:
        times = {k: [] for k in TYPES}
        per_step(TYPES["IDMTSVehicle"], n, 2, args.seed)  # warm-up (law compiled / cached)
        for r in range(args.rounds):
            order = list(TYPES) if r % 2 == 0 else list(TYPES)[::-1]
            for k in order:
                times[k].append(per_step(TYPES[k], n, args.steps, args.seed))
        med = {k: statistics.median(v) for k, v in times.items()}
        ratio = med["IDMTSVehicle"] / med["IDMVehicle"]
        print(f"  {n:3d} vehicles: IDMVehicle {med['IDMVehicle'] * 1e3:8.2f} ms/step, "
              f"IDMTSVehicle {med['IDMTSVehicle'] * 1e3:8.2f} ms/step, ratio {ratio:.3f} "
              f"(target <= 1.1)")


if __name__ == "__main__":
    main()
