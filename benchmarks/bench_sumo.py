"""IDMTS-driven SUMO traffic vs SUMO's native IDM, per vehicle-step.

A 4-lane 5 km road fed at 4,000 veh/h (``idmts_env.sumo.straight_road``), 0.1 s steps, ballistic
update, libsumo. Native: the vehicle type is SUMO's ``carFollowModel="IDM"``, the loop calls
``simulationStep`` only. Driven: the type (SUMO's default model, which keeps only the speed-mode
checks and the lane changes) is driven by ``SumoSimulation`` as IDMTS with drivers from the
``ngsim_i80`` population (direct libsumo reads, one compiled call, ``setSpeed``; no FCD);
once more as IDM with the native run's parameters (the same traffic, so the difference is
the coupling alone); as IDMTS with those parameters (traffic about as dense as native); and as
IDMTS with stochastic phone and message tasks impairing the drivers
(``TASK_IMPAIRMENTS``: reaction delay, glances away). Each run warms up (the road fills), then
times ``--measure`` simulated seconds in CPU seconds of the process (libsumo runs inside it;
CPU time is far less sensitive than wall-clock time to other jobs on shared cores). Prints
microseconds per vehicle-step and the ratio to native, split into SUMO's own
``simulationStep`` and the coupling, and what the three libsumo calls per controlled vehicle
(``getSpeed``, ``getLeader``, ``setSpeed``) cost measured alone.

Then the command a user runs against the ``sumo`` binary on the same files (the road's type
being SUMO's default model, as a user's files would leave it): ``sumo -n ... -r ...`` and
``idmts sumo --net ... --routes ... --control ...`` (IDMTS with ``ngsim_i80`` drivers, IDM with
the native run's parameters) for ``--cli-end`` simulated seconds, in CPU seconds of the child
process, best of the repeats; ``idmts sumo`` ending after one step gives its start-up cost
(Python, the package, loading the scenario). With positions recorded: the binary writing its
own FCD (``--fcd-output``, SUMO's XML) and ``idmts sumo --fcd`` (the package's CSV with the
regimes, written from Python). Last, the floor of any coupling through libsumo on those
files, in this process: SUMO's own steps on the driven traffic (``sumo_seconds``) plus the
three calls per vehicle-step timed alone (its "vs binary" adds the start-up).
``--cli-only`` runs this part alone.

    python benchmarks/bench_sumo.py [--warmup 250] [--measure 100] [--repeats 3] [--cli-end 600]
        [--cli-only]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections import deque
from itertools import repeat
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from idmts_env.sumo import SumoSimulation, parse_control, straight_road, sumo_args  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_name  # noqa: E402

IDM_SAME = "car=idm:a=4.0,b=4.5,s0=2.0,v0=33.0,T=1.2"
"""SUMO's IDM of the native run (the type's accel, decel, minGap, maxSpeed, tau) as a control."""

IDMTS_SAME = "car=idmts:a=4.0,b=4.5,s0=2.0,v0=33.0,T=1.2"
"""IDMTS with the native run's IDM parameters (delta and gamma at their defaults): IDMTS
traffic about as dense as the native run's."""

DISTRACTION = {"type": "stochastic"}
"""Naturalistic phone and message tasks (``idmts_env.distraction.NATURALISTIC_TASKS``)."""


def _calls_alone(sim: SumoSimulation, reps: int = 20) -> float:
    """Microseconds per controlled vehicle of getSpeed + getLeader + setSpeed, called alone."""
    ids = list(sim.controlled)
    if not ids:
        return float("nan")
    raw = sim.ts._libsumo
    speeds = list(map(raw.vehicle_getSpeed, ids))
    best = float("inf")
    for _ in range(3):
        t0 = time.process_time()
        for _ in range(reps):
            deque(map(raw.vehicle_getSpeed, ids), maxlen=0)
            deque(map(raw.vehicle_getLeader, ids, repeat(sim.lookahead)), maxlen=0)
            deque(map(raw.vehicle_setSpeed, ids, speeds), maxlen=0)
        best = min(best, (time.process_time() - t0) / reps / len(ids) * 1e6)
    return best


def run(folder: Path, control: str | None, warmup: float, measure: float,
        impaired: bool = False) -> dict[str, float]:
    """CPU seconds, SUMO's own CPU seconds and vehicle-steps of the measured window."""
    driven = control is not None
    sc = straight_road(folder, length=5000.0, lanes=4, flow=4000.0,
                       end=warmup + measure + 10.0, car_follow_model=None if driven else "IDM")
    controls = [parse_control(control)] if driven else None
    extra = {"distraction": DISTRACTION, "impairment": "default"} if impaired else {}
    sim = SumoSimulation(sumo_args(sc.net, sc.routes), controls, seed=1, **extra)
    ts = sim.ts
    try:
        step = sim.step if driven else ts.simulationStep
        while ts.simulation.getTime() < warmup - 1e-9:
            step()
        n_steps = int(round(measure / sim.dt))
        veh_steps = 0
        sumo0 = sim.sumo_seconds
        t0 = time.process_time()
        for _ in range(n_steps):
            veh_steps += ts.vehicle.getIDCount()
            step()
        elapsed = time.process_time() - t0
        out = {"sec": elapsed, "sumo": sim.sumo_seconds - sumo0 if driven else elapsed,
               "veh_steps": veh_steps, "calls": _calls_alone(sim) if driven else float("nan"),
               "impaired_share": float(np.mean(sim.driver_state()["impaired"]))
               if impaired and len(sim.driver_state()["id"]) else 0.0}
    finally:
        sim.close()
    return out


def _child_cpu(cmd: list[str]) -> float:
    """CPU seconds (user + system) of one child process run to its end."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def floor_seconds(net: Path, routes: Path, control: str, end: float) -> float:
    """What no coupling through libsumo avoids on a run of ``idmts sumo``: SUMO's own steps on
    the driven traffic plus, per vehicle-step, the three calls the law needs (``getSpeed``,
    ``getLeader``, ``setSpeed``) timed alone, in CPU seconds of this process (the start-up
    not included)."""
    sim = SumoSimulation(sumo_args(net, routes, end=end), [parse_control(control)], seed=0)
    veh_steps = 0

    def count(s: SumoSimulation) -> None:
        nonlocal veh_steps
        veh_steps += s.ts.vehicle.getIDCount()

    try:
        sim.run(end, on_step=count)
        return sim.sumo_seconds + _calls_alone(sim) * 1e-6 * veh_steps
    finally:
        sim.close()


def cli_vs_binary(folder: Path, end: float, repeats: int) -> None:
    """Print the ``sumo`` binary against ``idmts sumo`` on the same files, and the floor of
    the coupling."""
    sc = straight_road(folder, length=5000.0, lanes=4, flow=4000.0, end=end + 10.0)
    binary = sumo_args(sc.net, sc.routes, end=end, extra=["--no-warnings"])
    idmts = [shutil.which("idmts") or "idmts", "sumo", "--net", str(sc.net), "--routes",
             str(sc.routes)]
    runs = {"sumo binary (the files' own model)": binary,
            "idmts sumo, IDMTS (ngsim_i80)": idmts + ["--end", f"{end:g}", "--control",
                                                      "car=idmts:ngsim_i80"],
            "idmts sumo, IDM (native's params)": idmts + ["--end", f"{end:g}", "--control",
                                                          IDM_SAME],
            "sumo binary, its own FCD": binary + ["--fcd-output", str(folder / "fcd.xml")],
            "idmts sumo, IDMTS, --fcd": idmts + ["--end", f"{end:g}", "--control",
                                                 "car=idmts:ngsim_i80", "--fcd",
                                                 str(folder / "fcd.csv")],
            "idmts sumo, start-up only (one step)": idmts + ["--end", "0.2", "--plain"]}
    best = {k: min(_child_cpu(cmd) for _ in range(repeats)) for k, cmd in runs.items()}
    ref = best["sumo binary (the files' own model)"]
    start = best["idmts sumo, start-up only (one step)"]
    print(f"\nthe command against the sumo binary, {end:g} s simulated, CPU seconds of the "
          f"child, best of {repeats}:")
    print(f"{'run':>38} | CPU s | vs binary | less start-up, vs binary")
    for name, sec in best.items():
        rest = "" if name.startswith(("idmts sumo, start-up", "sumo binary")) else \
            f"{(sec - start) / ref:.2f}x"
        print(f"{name:>38} | {sec:5.2f} | {sec / ref:8.2f}x | {rest}")
    print("the floor (SUMO's own steps on the driven traffic + the three calls per "
          "vehicle-step alone), in this process:")
    for name, control in (("IDMTS (ngsim_i80)", "car=idmts:ngsim_i80"),
                          ("IDM (native's params)", IDM_SAME)):
        sec = floor_seconds(sc.net, sc.routes, control, end)
        print(f"{'floor, ' + name:>38} | {sec:5.2f} | {(sec + start) / ref:8.2f}x | "
              f"{sec / ref:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warmup", type=float, default=250.0, help="simulated seconds (s)")
    ap.add_argument("--measure", type=float, default=100.0, help="simulated seconds (s)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cli-end", type=float, default=600.0,
                    help="simulated seconds of the command-line comparison (s)")
    ap.add_argument("--cli-only", action="store_true",
                    help="only the command against the sumo binary")
    args = ap.parse_args()
    from importlib.metadata import version

    import libsumo

    print(f"machine: {cpu_name()}, python {platform.python_version()}, numpy {np.__version__}, "
          f"numba {numba.__version__}, libsumo {version('libsumo')} ({libsumo.getVersion()[1]})")
    print("4-lane 5 km road, 4,000 veh/h, step 0.1 s, ballistic; best of "
          f"{args.repeats} interleaved, {args.measure:g} s measured after {args.warmup:g} s "
          "warm-up")
    if args.cli_only:
        with tempfile.TemporaryDirectory() as tmp:
            cli_vs_binary(Path(tmp), args.cli_end, args.repeats)
        return
    runs = {"SUMO native IDM": (None, False),
            "IDMTS (ngsim_i80) driven": ("car=idmts:ngsim_i80", False),
            "IDM (native's params) driven": (IDM_SAME, False),
            "IDMTS (native's params) driven": (IDMTS_SAME, False),
            "IDMTS impaired (tasks) driven": ("car=idmts:ngsim_i80", True)}
    per: dict[str, list[dict[str, float]]] = {k: [] for k in runs}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):  # interleaved: load changes hit every variant alike
            for k, (name, (control, imp)) in enumerate(runs.items()):
                per[name].append(run(Path(tmp) / f"{k}_{r}", control, args.warmup,
                                     args.measure, imp))
    best = {k: min(v, key=lambda o: o["sec"] / o["veh_steps"]) for k, v in per.items()}
    native = best["SUMO native IDM"]["sec"] / best["SUMO native IDM"]["veh_steps"] * 1e6
    print(f"{'run':>30} | us/veh-step | vs native | SUMO step us | coupling us | "
          "3 calls alone us | vehicles")
    for name, o in best.items():
        us = o["sec"] / o["veh_steps"] * 1e6
        sumo = o["sumo"] / o["veh_steps"] * 1e6
        n = o["veh_steps"] / (args.measure / 0.1)
        note = f" ({o['impaired_share']:.0%} impaired at the end)" if runs[name][1] else ""
        print(f"{name:>30} | {us:11.2f} | {us / native:8.2f}x | {sumo:12.2f} | "
              f"{us - sumo:11.2f} | {o['calls']:16.2f} | {n:8.0f}{note}")
    print("CPU time of the process. SUMO step: inside simulationStep (per vehicle on the road); "
          "coupling: the rest of SumoSimulation.step; 3 calls alone: getSpeed + getLeader + "
          "setSpeed per controlled vehicle, timed by themselves after the run")
    with tempfile.TemporaryDirectory() as tmp:
        cli_vs_binary(Path(tmp), args.cli_end, args.repeats)


if __name__ == "__main__":
    main()
