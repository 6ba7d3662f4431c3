"""Braking beyond ``emergencyDecel`` after lane changes, with ``lane_change_safety`` on and off.

SUMO's lane-change model (LC2013) accepts a gap by the secure gap of the vehicle type's own
car-following model, which behind a faster leader is about nil, while the IDMTS law brakes at
a short time headway whatever the closing speed. For the ``ngsim_i80`` population driven as
IDMTS on the 4-lane 5 km road of ``benchmarks/bench_sumo.py`` (4,000 veh/h, 600 s) and on the
``road`` and ``merge`` examples (300 s, as ``idmts sumo --example``), this prints, with the
option on and off: the vehicle-steps
whose law asked for more than ``emergencyDecel`` (``decel_capped``), hard-braking events,
the smallest TTC, arrivals, mean travel time and the polls that held a vehicle in its lane.
With the option off it also says what preceded each capped vehicle's first capped step: its
own lane change within the second before, a new leader without one (a cut-in), or neither.

    python experiments/sumo/lane_change_braking.py [--seed 0]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from idmts_env.provenance import machine_line
from idmts_env.sumo import SumoSimulation, example, parse_control, straight_road, sumo_args

CONTROL = "car=idmts:ngsim_i80"
KEYS = ("decel_capped", "hard_braking", "min_ttc", "collisions", "teleports", "arrived",
        "mean_travel_time", "lane_change_holds")


def scenario(name: str, folder: Path) -> tuple[object, float]:
    """The scenario and its end time (s)."""
    if name == "4-lane road":
        return straight_road(folder, length=5000.0, lanes=4, flow=4000.0, end=610.0,
                             car_follow_model=None), 600.0
    return example(name, folder), 300.0   # ``idmts sumo --example``'s default end


def run(name: str, folder: Path, on: bool, seed: int) -> tuple[dict, dict[str, int]]:
    """The summary, and (option off) what preceded each capped vehicle's first capped step."""
    sc, end = scenario(name, folder)
    sim = SumoSimulation(sumo_args(sc.net, sc.routes, end=end, extra=["--no-warnings"]),
                         [parse_control(CONTROL)], seed=seed, lane_change_safety=on)
    causes = {"own lane change": 0, "new leader (cut-in)": 0, "neither": 0}
    veh = sim.ts.vehicle
    seen: dict[str, list[tuple[int, str]]] = {}   # vehicle -> (lane index, leader) per step
    first: set[str] = set()
    cap = sim._cap_deceleration

    def watch(ids, v, acc, v_new, v_prev):  # the capped vehicles of this step, before capping
        for i in np.flatnonzero(acc < -9.0).tolist() if not on else ():
            vid = ids[i]
            if vid in first:
                continue
            first.add(vid)
            h = seen.get(vid, [])[-10:]
            key = ("own lane change" if len({x[0] for x in h}) > 1 else
                   "new leader (cut-in)" if len({x[1] for x in h}) > 1 else "neither")
            causes[key] += 1
        cap(ids, v, acc, v_new, v_prev)

    sim._cap_deceleration = watch
    try:
        while sim.time < end - 1e-9 and sim.ts.simulation.getMinExpectedNumber() > 0:
            sim.step()
            if not on:
                for vid in veh.getIDList():
                    lead = veh.getLeader(vid, sim.lookahead)
                    h = seen.setdefault(vid, [])
                    h.append((veh.getLaneIndex(vid), lead[0] if lead else ""))
                    del h[:-11]
        return sim.summary(), causes
    finally:
        sim.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the driver draws")
    args = ap.parse_args()
    print(machine_line(("numpy", "libsumo")))
    print(f"`{CONTROL}`, seed {args.seed}, the package's defaults otherwise\n")
    print("| scenario | lane_change_safety | " + " | ".join(KEYS) + " |")
    print("|" + "---|" * (len(KEYS) + 2))
    notes = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, name in enumerate(("4-lane road", "road", "merge")):
            for on in (False, True):
                s, causes = run(name, Path(tmp) / f"{k}_{on}", on, args.seed)
                cells = [f"{s[x]:.2f}" if isinstance(s[x], float) else str(s[x]) for x in KEYS]
                print(f"| {name} | {'on' if on else 'off'} | " + " | ".join(cells) + " |")
                if not on:
                    notes.append(f"{name}, off: first capped step of {sum(causes.values())} "
                                 "vehicles after " + ", ".join(f"{c} {n}" for c, n in
                                                               causes.items()))
    print()
    for line in notes:
        print(f"- {line}")


if __name__ == "__main__":
    main()
