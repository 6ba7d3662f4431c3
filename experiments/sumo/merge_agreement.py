"""The package's IDM against SUMO's own IDM at an on-ramp (``merge_road``), with and without
the lane-change model's requests to let a merging vehicle in, and with a blocked merging
vehicle's requests to itself.

The user-style ``carFollowModel="IDM"`` type of ``grid_agreement.py`` (a 2.6, b 4.5, s0 2.5,
T 1.0, v0 33, sigma 0) is driven by SUMO itself and by the package's IDM under the defaults
(speed mode 24, lane ends and speed limits in the law), once with the requests honoured
(``lane_change_requests=True``, the default), once without, and once with the blocked
merging vehicle also held to SUMO's speed (``own_lane_change_requests=True``), on the same
files: a 2-lane motorway with an on-ramp, inflows until 300 s, run to 600 s. Prints, per
demand, arrivals, mean speed (m/s) and mean travel time (s), and for the package's runs the
vehicle-steps that let a neighbour in, those held to SUMO's speed, the steps halted by the
end of the acceleration lane, hard-braking events, collisions, teleports and emergency stops.
Run:
``python experiments/sumo/merge_agreement.py``.
"""

from __future__ import annotations

import tempfile

from idmts_env.provenance import machine_line
from idmts_env.sumo import SumoSimulation, merge_road, parse_control, sumo_args

A, B, S0, V0, T = 2.6, 4.5, 2.5, 33.0, 1.0
VTYPE = (f'<vType id="car" carFollowModel="IDM" length="5" minGap="{S0}" accel="{A}" '
         f'decel="{B}" emergencyDecel="9" tau="{T}" sigma="0" speedFactor="1" speedDev="0" '
         f'maxSpeed="{V0}"/>')
CONTROL = f"car=idm:a={A},b={B},s0={S0},v0={V0},T={T}"
DEMANDS = ((1600.0, 400.0), (2400.0, 600.0), (2800.0, 700.0), (3000.0, 800.0),
           (3200.0, 700.0), (3200.0, 800.0), (3400.0, 900.0), (3600.0, 800.0))
"""(main-road inflow, ramp inflow) in veh/h."""
END = 600.0
VARIANTS = {"honoured": {}, "ignored": {"lane_change_requests": False},
            "honoured + own": {"own_lane_change_requests": True}}
"""The package's runs: the requests to let a merging vehicle in honoured (the default),
ignored, and honoured with the merging vehicle's own requests too."""


def _run(sc, controls, **kw) -> dict:
    with SumoSimulation(sumo_args(sc.net, sc.routes, end=END, extra=["--no-warnings"]),
                        controls, **kw) as sim:
        return sim.run(END)


def _pct(a: float, b: float) -> str:
    return f"{100 * (a / b - 1):+.1f} %"


def main() -> None:
    print(machine_line(("eclipse-sumo", "libsumo", "numpy")))
    print("| main / ramp veh/h | requests | arrived (SUMO / law) | mean speed m/s (SUMO / law) "
          "| travel time s (SUMO / law) | let-in steps | own-request steps | lane-end steps "
          "| hard braking (SUMO / law) | collisions | teleports | emergency stops |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    err: dict[str, list[float]] = {name: [] for name in VARIANTS}
    shorter = 0
    for main_flow, ramp_flow in DEMANDS:
        tt = {}
        with tempfile.TemporaryDirectory() as d:
            sc = merge_road(d, main_flow=main_flow, ramp_flow=ramp_flow, end=300.0,
                            vtype_xml=VTYPE)
            ref = _run(sc, [])
            for name, kw in VARIANTS.items():
                got = _run(sc, [parse_control(CONTROL)], **kw)
                tt[name] = got["mean_travel_time"]
                err[name].append(abs(got["mean_travel_time"] - ref["mean_travel_time"]))
                print(f"| {main_flow:g} / {ramp_flow:g} | {name} | "
                      f"{ref['arrived']} / {got['arrived']} | {ref['mean_speed']:.2f} / "
                      f"{got['mean_speed']:.2f} ({_pct(got['mean_speed'], ref['mean_speed'])})"
                      f" | {ref['mean_travel_time']:.1f} / {got['mean_travel_time']:.1f} "
                      f"({_pct(got['mean_travel_time'], ref['mean_travel_time'])}) | "
                      f"{got['lane_change_yields']} | {got['own_request_steps']} | "
                      f"{got['lane_end_stops']} | "
                      f"{ref['hard_braking']} / {got['hard_braking']} | {got['collisions']} | "
                      f"{got['teleports']} | {got['emergency_stops']} |")
        shorter += tt["honoured"] < tt["ignored"]
    print(f"\nmean |travel time - SUMO's| over the {len(DEMANDS)} demands: "
          + ", ".join(f"{name} {sum(e) / len(DEMANDS):.1f} s" for name, e in err.items())
          + f"; honouring shortens the mean travel time at {shorter} of {len(DEMANDS)} demands")


if __name__ == "__main__":
    main()
