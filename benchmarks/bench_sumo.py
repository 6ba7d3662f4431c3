"""IDMTS-driven SUMO traffic vs SUMO's native IDM, per vehicle-step.

A 4-lane 5 km road fed at 4,000 veh/h (``idmts_env.sumo.straight_road``), 0.1 s steps, ballistic
update, libsumo. Native: the vehicle type is SUMO's ``carFollowModel="IDM"``, the loop calls
``simulationStep`` only. Driven: the type (SUMO's default model, which keeps only the speed-mode
checks and the lane changes) is driven by ``SumoSimulation`` as IDMTS with drivers from the
``ngsim_i80`` population (direct libsumo reads, one compiled law call, ``setSpeed``; no FCD),
and once more as IDM with the native run's parameters (the same traffic, so the difference is
the coupling alone). Each run warms up (the road fills), then times ``--measure`` simulated
seconds; prints microseconds per vehicle-step and the ratio to native.

    python benchmarks/bench_sumo.py [--warmup 250] [--measure 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from idmts_env.sumo import SumoSimulation, parse_control, straight_road, sumo_args  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_name  # noqa: E402

IDM_SAME = "car=idm:a=4.0,b=4.5,s0=2.0,v0=33.0,T=1.2"
"""SUMO's IDM of the native run (the type's accel, decel, minGap, maxSpeed, tau) as a control."""


def run(folder: Path, control: str | None, warmup: float, measure: float) -> tuple[float, int]:
    """Seconds and vehicle-steps of the measured window."""
    driven = control is not None
    sc = straight_road(folder, length=5000.0, lanes=4, flow=4000.0,
                       end=warmup + measure + 10.0, car_follow_model=None if driven else "IDM")
    controls = [parse_control(control)] if driven else None
    sim = SumoSimulation(sumo_args(sc.net, sc.routes), controls, seed=1)
    ts = sim.ts
    try:
        step = sim.step if driven else ts.simulationStep
        while ts.simulation.getTime() < warmup - 1e-9:
            step()
        n_steps = int(round(measure / sim.dt))
        veh_steps = 0
        t0 = time.perf_counter()
        for _ in range(n_steps):
            veh_steps += ts.vehicle.getIDCount()
            step()
        elapsed = time.perf_counter() - t0
    finally:
        sim.close()
    return elapsed, veh_steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warmup", type=float, default=250.0, help="simulated seconds (s)")
    ap.add_argument("--measure", type=float, default=100.0, help="simulated seconds (s)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    from importlib.metadata import version

    import libsumo

    print(f"machine: {cpu_name()}, python {platform.python_version()}, numpy {np.__version__}, "
          f"numba {numba.__version__}, libsumo {version('libsumo')} ({libsumo.getVersion()[1]})")
    print("4-lane 5 km road, 4,000 veh/h, step 0.1 s, ballistic; best of "
          f"{args.repeats}, {args.measure:g} s measured after {args.warmup:g} s warm-up")
    runs = {"SUMO native IDM": None, "IDMTS (ngsim_i80) driven": "car=idmts:ngsim_i80",
            "IDM (native's params) driven": IDM_SAME}
    per: dict[str, list[float]] = {k: [] for k in runs}
    count: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):  # interleaved: load changes hit every variant alike
            for k, (name, control) in enumerate(runs.items()):
                sec, vs = run(Path(tmp) / f"{k}_{r}", control, args.warmup, args.measure)
                per[name].append(sec / vs * 1e6)
                count[name] = vs / (args.measure / 0.1)
    best = {k: min(v) for k, v in per.items()}
    native = best["SUMO native IDM"]
    for name in runs:
        print(f"{name:>29}: {best[name]:6.2f} us per vehicle-step, {best[name] / native:.2f}x"
              f" ({count[name]:.0f} vehicles on the road)")


if __name__ == "__main__":
    main()
