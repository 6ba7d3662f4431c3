"""The package's IDM against SUMO's own IDM in signalised city grids (``city_grid``).

A user-style ``carFollowModel="IDM"`` type (a 2.6, b 4.5, s0 2.5, T 1.0, v0 33) is driven by
SUMO itself and by the package's IDM under the defaults (speed mode 24, lights, lane ends and
speed limits in the law) on the same files: inflows until 300 s, run to 900 s. Prints, per
grid, arrivals, mean speed (m/s) and mean travel time (s) of both, and the package's
collisions, teleports, emergency stops and overridden commands (``clipped``); then each grid
with the slower turns ahead left out of the law, and the 3 x 3 grid with the lights left out.
Run: ``python experiments/sumo/grid_agreement.py``.
"""

from __future__ import annotations

import tempfile

from idmts_env.provenance import machine_line
from idmts_env.sumo import SumoSimulation, city_grid, parse_control, sumo_args

A, B, S0, V0, T = 2.6, 4.5, 2.5, 33.0, 1.0
VTYPE = (f'<vType id="car" carFollowModel="IDM" length="5" minGap="{S0}" accel="{A}" '
         f'decel="{B}" emergencyDecel="9" tau="{T}" sigma="0" speedFactor="1" speedDev="0" '
         f'maxSpeed="{V0}"/>')
CONTROL = f"car=idm:a={A},b={B},s0={S0},v0={V0},T={T}"
GRIDS = ((3, 120.0), (4, 120.0), (4, 240.0), (3, 300.0))
"""(junctions per side, inflow of each flow in veh/h)."""


def _run(sc, controls, **kw) -> dict:
    with SumoSimulation(sumo_args(sc.net, sc.routes, end=900.0), controls, record=True,
                        **kw) as sim:
        return sim.run(900.0)


def main() -> None:
    print(machine_line(("eclipse-sumo", "libsumo", "numpy")))
    print("| grid | veh/h per flow | arrived (SUMO / law) | mean speed m/s (SUMO / law) | "
          "travel time s (SUMO / law) | collisions | teleports | emergency stops | clipped |")
    print("|---|---|---|---|---|---|---|---|---|")
    ablation = []
    for size, flow in GRIDS:
        with tempfile.TemporaryDirectory() as d:
            sc = city_grid(d, size=size, flow=flow, end=300.0, vtype_xml=VTYPE)
            ref, got = _run(sc, []), _run(sc, [parse_control(CONTROL)])
            if (size, flow) == GRIDS[0]:
                blind = _run(sc, [parse_control(CONTROL)], traffic_lights=False)
            no_turns = _run(sc, [parse_control(CONTROL)], slow_links=False)
            ablation.append((size, flow, no_turns))
        print(f"| {size} x {size} | {flow:g} | {ref['arrived']} / {got['arrived']} | "
              f"{ref['mean_speed']:.2f} / {got['mean_speed']:.2f} "
              f"({100 * (got['mean_speed'] / ref['mean_speed'] - 1):+.1f} %) | "
              f"{ref['mean_travel_time']:.1f} / {got['mean_travel_time']:.1f} "
              f"({100 * (got['mean_travel_time'] / ref['mean_travel_time'] - 1):+.1f} %) | "
              f"{got['collisions']} | {got['teleports']} | {got['emergency_stops']} | "
              f"{100 * got['clipped']:.1f} % |")
    print("\nthe slower turns ahead left out of the law (slow_links=False): mean speed "
          + ", ".join(f"{s} x {s} at {f:g}: {r['mean_speed']:.2f} m/s" for s, f, r in ablation))
    print(f"\nlights left out of the law, {GRIDS[0][0]} x {GRIDS[0][0]}: emergency stops "
          f"{blind['emergency_stops']}, clipped {100 * blind['clipped']:.1f} %, collisions "
          f"{blind['collisions']}")


if __name__ == "__main__":
    main()
