"""The package's IDM against SUMO's own IDM in signalised city grids (``city_grid``).

A user-style ``carFollowModel="IDM"`` type (a 2.6, b 4.5, s0 2.5, T 1.0, v0 33) is driven by
SUMO itself and by the package's IDM under the defaults (speed mode 24, lights, minor links,
lane ends and speed limits in the law) on the same files: inflows until 300 s, run to 900 s.
Prints, per grid, arrivals, mean speed (m/s) and mean travel time (s) of both, and the
package's collisions (inside junctions included), teleports, emergency stops and overridden
commands (``clipped``); then each grid with the slower turns ahead left out of the law, and
with no waiting at minor links; how fast drivers enter the turns with and without the slower
turns; the 3 x 3 grid with the lights left out; and for the densest grid, SUMO's and the law's
figures with SUMO's keep-clear rule switched off in the network (netconvert
``--default.junctions.keep-clear false``: vehicles may enter a junction they cannot leave) and
the vehicle-steps spent halted inside junctions by SUMO's and by the law's drivers.
Run: ``python experiments/sumo/grid_agreement.py``.
"""

from __future__ import annotations

import tempfile

from idmts_env.provenance import machine_line
from idmts_env.sumo import SumoSimulation, city_grid, parse_control, sumo_args, sumo_binary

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


def turn_entry_excess(size: int = 3, flow: float = 120.0, end: float = 150.0) -> dict[str, float]:
    """Mean speed above the limit (m/s) at which drivers enter a turn slower than 13 m/s over
    ``end`` seconds of a grid: the package's with and without ``slow_links``, and SUMO's own
    (the same type driven by SUMO)."""
    import numpy as np
    out = {}
    with tempfile.TemporaryDirectory() as d:
        sc = city_grid(d, size=size, flow=flow, end=end)
        for name, controls, on in (("with", [parse_control(CONTROL)], True),
                                   ("without", [parse_control(CONTROL)], False),
                                   ("SUMO", [], True)):
            with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]),
                                controls, slow_links=on) as sim:
                veh, lane = sim.ts.vehicle, sim.ts.lane
                seen: dict[tuple[str, str], float] = {}
                while sim.time < end:
                    sim.step()
                    for vid in veh.getIDList():
                        ln = veh.getLaneID(vid)
                        if ln.startswith(":") and (ln, vid) not in seen and \
                                lane.getMaxSpeed(ln) < 13.0:
                            seen[ln, vid] = veh.getSpeed(vid) - lane.getMaxSpeed(ln)
            out[name] = float(np.mean(list(seen.values())))
    return out


def without_keep_clear(sc) -> object:
    """The scenario with its network rebuilt by netconvert with keep-clear off at every
    junction."""
    import subprocess
    from pathlib import Path
    from types import SimpleNamespace

    net = Path(sc.net).with_name("no_keep_clear.net.xml")
    subprocess.run([sumo_binary("netconvert"), "-s", str(sc.net),
                    "--default.junctions.keep-clear", "false", "-o", str(net)],
                   check=True, capture_output=True)
    return SimpleNamespace(net=net, routes=sc.routes)


def junction_halts(sc, controls) -> int:
    """Vehicle-steps spent below 0.1 m/s on a junction's internal lanes (900 s)."""
    halted = 0

    def count(sim) -> None:
        nonlocal halted
        veh = sim.ts.vehicle
        halted += sum(1 for vid in veh.getIDList()
                      if veh.getSpeed(vid) < 0.1 and veh.getLaneID(vid).startswith(":"))

    with SumoSimulation(sumo_args(sc.net, sc.routes, end=900.0, extra=["--no-warnings"]),
                        controls) as sim:
        sim.run(900.0, on_step=count)
    return halted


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
            no_yield = _run(sc, [parse_control(CONTROL)], minor_links=False)
            ablation.append((size, flow, no_turns, no_yield))
            if (size, flow) == GRIDS[-1]:
                free = without_keep_clear(sc)
                kc = (_run(free, []), _run(free, [parse_control(CONTROL)]))
                halts = (junction_halts(sc, []), junction_halts(sc, [parse_control(CONTROL)]))
        print(f"| {size} x {size} | {flow:g} | {ref['arrived']} / {got['arrived']} | "
              f"{ref['mean_speed']:.2f} / {got['mean_speed']:.2f} "
              f"({100 * (got['mean_speed'] / ref['mean_speed'] - 1):+.1f} %) | "
              f"{ref['mean_travel_time']:.1f} / {got['mean_travel_time']:.1f} "
              f"({100 * (got['mean_travel_time'] / ref['mean_travel_time'] - 1):+.1f} %) | "
              f"{got['collisions']} | {got['teleports']} | {got['emergency_stops']} | "
              f"{100 * got['clipped']:.1f} % |")
    print("\nthe slower turns ahead left out of the law (slow_links=False): mean speed "
          + ", ".join(f"{s} x {s} at {f:g}: {r['mean_speed']:.2f} m/s" for s, f, r, _ in ablation))
    print("\nno waiting at minor links (minor_links=False): collisions inside junctions "
          + ", ".join(f"{s} x {s} at {f:g}: {y['collisions']} (mean speed {y['mean_speed']:.2f}"
                      " m/s)" for s, f, _, y in ablation))
    ex = turn_entry_excess()
    print(f"\nturns entered above their limit (3 x 3 at 120 veh/h, 150 s): {ex['with']:.1f} m/s "
          f"on average with the slower turns in the law, {ex['without']:.1f} without, "
          f"{ex['SUMO']:.1f} for SUMO's own drivers")
    print(f"\nlights left out of the law, {GRIDS[0][0]} x {GRIDS[0][0]}: emergency stops "
          f"{blind['emergency_stops']}, clipped {100 * blind['clipped']:.1f} %, collisions "
          f"{blind['collisions']}")
    size, flow = GRIDS[-1]
    print(f"\n{size} x {size} at {flow:g} veh/h with keep-clear off: mean speed SUMO "
          f"{kc[0]['mean_speed']:.2f} / law {kc[1]['mean_speed']:.2f} m/s, travel time "
          f"{kc[0]['mean_travel_time']:.1f} / {kc[1]['mean_travel_time']:.1f} s; vehicle-steps "
          f"halted inside junctions (keep-clear on): SUMO {halts[0]}, law {halts[1]}")


if __name__ == "__main__":
    main()
