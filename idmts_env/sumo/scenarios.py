"""Small SUMO scenarios generated on demand with SUMO's own ``netconvert``.

Each generator writes plain node / edge / route XML into a folder, builds the network with the
``netconvert`` of the ``eclipse-sumo`` wheel and returns the paths of the network, route and
configuration files.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

EXAMPLES: tuple[str, ...] = ("ring", "road", "merge", "grid")
"""Names of the generated examples (``idmts sumo --example NAME``)."""


@dataclass(frozen=True)
class Scenario:
    """Files of one SUMO scenario.

    Parameters
    ----------
    net : Path
        Network file (.net.xml).
    routes : Path
        Route file (.rou.xml) with the vehicle types, routes and vehicles or flows.
    sumocfg : Path
        Configuration file (.sumocfg) naming both.
    """

    net: Path
    routes: Path
    sumocfg: Path


def sumo_binary(name: str = "sumo") -> str:
    """Path of a SUMO executable (``sumo``, ``netconvert``, ...).

    Looks in ``$SUMO_HOME/bin``, then in the ``eclipse-sumo`` wheel, then on ``PATH``.

    Parameters
    ----------
    name : str, default "sumo"
        Executable name.

    Returns
    -------
    str
        Its path.

    Raises
    ------
    FileNotFoundError
        If it is nowhere (install ``idmts-env[sumo]``).
    """
    homes = [os.environ.get("SUMO_HOME")]
    try:
        import sumo  # the eclipse-sumo wheel

        homes.append(sumo.SUMO_HOME)
    except ImportError:
        pass
    for home in homes:
        if home:
            cand = Path(home) / "bin" / name
            if cand.exists():
                return str(cand)
    found = shutil.which(name)
    if found:
        return found
    raise FileNotFoundError(f"SUMO executable {name!r} not found; pip install 'idmts-env[sumo]'")


def _netconvert(folder: Path, nodes: str, edges: str, net: Path) -> None:
    (folder / "nodes.nod.xml").write_text(nodes)
    (folder / "edges.edg.xml").write_text(edges)
    cmd = [sumo_binary("netconvert"), "-n", str(folder / "nodes.nod.xml"),
           "-e", str(folder / "edges.edg.xml"), "-o", str(net), "--no-turnarounds",
           "--no-warnings", "--offset.disable-normalization"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"netconvert failed: {res.stderr.strip()}")


def write_sumocfg(path: str | Path, net: str | Path, routes: str | Path, step_length: float = 0.1,
                  end: float = 3600.0) -> Path:
    """Write a .sumocfg naming ``net`` and ``routes`` (paths relative to the config's folder).

    Parameters
    ----------
    path : str or Path
        The configuration to write.
    net, routes : str or Path
        Network and route files.
    step_length : float, default 0.1
        Step (s).
    end : float, default 3600
        End time (s).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    rel = [os.path.relpath(Path(p).resolve(), path.parent.resolve()) for p in (net, routes)]
    path.write_text(
        "<configuration>\n"
        f'  <input><net-file value="{rel[0]}"/><route-files value="{rel[1]}"/></input>\n'
        f'  <time><begin value="0"/><end value="{end:g}"/>'
        f'<step-length value="{step_length:g}"/></time>\n'
        '  <processing><step-method.ballistic value="true"/></processing>\n'
        "</configuration>\n")
    return path


VTYPE = ('<vType id="{id}" length="5" minGap="2" accel="{accel:g}" decel="{decel:g}" '
         'emergencyDecel="9" sigma="0" speedFactor="1" speedDev="0" maxSpeed="{vmax:g}"{extra}/>')
"""Vehicle-type template of the examples (deterministic: no speed spread, no dawdling)."""


def straight_road(folder: str | Path, length: float = 5000.0, lanes: int = 4,
                  flow: float = 4000.0, speed_limit: float = 33.33, end: float = 3600.0,
                  vtype: str = "car", car_follow_model: str | None = None,
                  step_length: float = 0.1) -> Scenario:
    """A straight road fed by one flow of vehicles of one type.

    Parameters
    ----------
    folder : str or Path
        Where to write (created).
    length : float, default 5000
        Road length (m).
    lanes : int, default 4
        Number of lanes.
    flow : float, default 4000
        Inflow (veh/h), spread over the lanes (``departLane="best"``).
    speed_limit : float, default 33.33
        Lane speed limit (m/s).
    end : float, default 3600
        End of the inflow and of the run (s).
    vtype : str, default "car"
        Vehicle-type id.
    car_follow_model : str, optional
        SUMO car-following model of the type (e.g. "IDM"); SUMO's default (Krauss) if None.
    step_length : float, default 0.1
        Step written into the .sumocfg (s).

    Returns
    -------
    Scenario
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    net = folder / "road.net.xml"
    _netconvert(folder,
                '<nodes>\n  <node id="A" x="0" y="0"/>\n'
                f'  <node id="B" x="{length:g}" y="0"/>\n</nodes>\n',
                f'<edges>\n  <edge id="road" from="A" to="B" numLanes="{lanes}" '
                f'speed="{speed_limit:g}"/>\n</edges>\n', net)
    extra = (f' carFollowModel="{car_follow_model}" tau="1.2" delta="4" stepping="{step_length:g}"'
             if car_follow_model else "")
    routes = folder / "road.rou.xml"
    routes.write_text(
        "<routes>\n  " + VTYPE.format(id=vtype, accel=4.0, decel=4.5, vmax=33.0, extra=extra)
        + '\n  <route id="r" edges="road"/>\n'
        f'  <flow id="f" type="{vtype}" route="r" begin="0" end="{end:g}" '
        f'vehsPerHour="{flow:g}" departLane="best" departSpeed="max" departPos="base"/>\n'
        "</routes>\n")
    cfg = write_sumocfg(folder / "road.sumocfg", net, routes, step_length, end)
    return Scenario(net, routes, cfg)


def ring_road(folder: str | Path, circumference: float = 260.0, vehicles: int = 22,
              laps: int = 200, end: float = 300.0, step_length: float = 0.1) -> Scenario:
    """A one-lane ring (Sugiyama et al. 2008 scale) with ``vehicles`` cars of type "car".

    The ring is four edges on a circle (``netconvert`` makes the lanes a few per cent longer
    than ``circumference``); each vehicle's route repeats the ring ``laps`` times. The cars
    start at rest, evenly spaced.

    Parameters
    ----------
    folder : str or Path
        Where to write (created).
    circumference : float, default 260
        Ring length (m).
    vehicles : int, default 22
        Number of cars.
    laps : int, default 200
        Laps in each route (enough for ``end``).
    end : float, default 300
        End of the run (s).
    step_length : float, default 0.1
        Step written into the .sumocfg (s).

    Returns
    -------
    Scenario
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    r = circumference / (2.0 * math.pi)
    names = ["n0", "n1", "n2", "n3"]
    pts = [(r * math.cos(k * math.pi / 2), r * math.sin(k * math.pi / 2)) for k in range(4)]
    nodes = "<nodes>\n" + "".join(f'  <node id="{n}" x="{x:.4f}" y="{y:.4f}"/>\n'
                                   for n, (x, y) in zip(names, pts, strict=True)) + "</nodes>\n"
    edges = ["<edges>"]
    for k in range(4):
        shape = " ".join(
            f"{r * math.cos((k + j / 12) * math.pi / 2):.4f},"
            f"{r * math.sin((k + j / 12) * math.pi / 2):.4f}" for j in range(13))
        edges.append(f'  <edge id="e{k}" from="{names[k]}" to="{names[(k + 1) % 4]}" '
                     f'numLanes="1" speed="30" shape="{shape}"/>')
    edges.append("</edges>\n")
    net = folder / "ring.net.xml"
    _netconvert(folder, nodes, "\n".join(edges), net)
    import xml.etree.ElementTree as ET

    lens: dict[str, float] = {}
    internal = 0.0
    for e in ET.parse(net).getroot().iter("edge"):
        length = float(e.find("lane").get("length"))
        if e.get("function") == "internal":
            internal += length
        else:
            lens[e.get("id")] = length
    spacing = (sum(lens.values()) + internal) / vehicles
    lines = ["<routes>", "  " + VTYPE.format(id="car", accel=4.0, decel=4.5, vmax=33.0, extra="")]
    for i in range(vehicles):
        pos = 5.0 + i * spacing  # front bumper; the internal junction lanes are short
        k = 0
        while k < 3 and pos > lens[f"e{k}"]:
            pos -= lens[f"e{k}"]
            k += 1
        pos = min(max(pos, 5.0), lens[f"e{k}"])
        route = " ".join(f"e{(k + j) % 4}" for j in range(4 * laps))
        lines.append(f'  <vehicle id="v{i:02d}" type="car" depart="0" departPos="{pos:.2f}" '
                     f'departSpeed="0"><route edges="{route}"/></vehicle>')
    lines.append("</routes>\n")
    routes = folder / "ring.rou.xml"
    routes.write_text("\n".join(lines))
    cfg = write_sumocfg(folder / "ring.sumocfg", net, routes, step_length, end)
    return Scenario(net, routes, cfg)


def merge_road(folder: str | Path, main_flow: float = 2400.0, ramp_flow: float = 600.0,
               main_lanes: int = 2, upstream: float = 600.0, merge_length: float = 200.0,
               downstream: float = 700.0, ramp_length: float = 300.0,
               speed_limit: float = 30.0, ramp_speed: float = 22.0, end: float = 300.0,
               vtype: str = "car", vtype_xml: str | None = None,
               step_length: float = 0.1) -> Scenario:
    """A motorway with an on-ramp: the ramp's lane becomes an acceleration lane that ends.

    Edges: ``main_in`` (``main_lanes`` lanes, ``upstream`` m) and ``ramp`` (1 lane,
    ``ramp_length`` m, joining from the right) meet at node ``M``; ``merge`` (``main_lanes`` + 1
    lanes, ``merge_length`` m: the right lane is the acceleration lane) and ``main_out``
    (``main_lanes`` lanes, ``downstream`` m) follow, so ramp vehicles change lanes left before
    the acceleration lane ends (SUMO's lane-change model). Two flows of type ``vtype``:
    ``main`` (route ``main``) and ``ramp`` (route ``ramp``); vehicle ids are ``main.K`` and
    ``ramp.K``.

    Parameters
    ----------
    folder : str or Path
        Where to write (created).
    main_flow, ramp_flow : float, default 2400 and 600
        Inflows (veh/h).
    main_lanes : int, default 2
        Lanes of the main road.
    upstream, merge_length, downstream, ramp_length : float
        Edge lengths (m).
    speed_limit, ramp_speed : float, default 30 and 22
        Lane speed limits of the main road and the ramp (m/s).
    end : float, default 300
        End of the inflows and of the run (s).
    vtype : str, default "car"
        Vehicle-type id.
    vtype_xml : str or None
        The ``<vType .../>`` element to write (its id must be ``vtype``); None: the examples'
        deterministic type (accel 4, decel 4.5, maxSpeed 33, SUMO's default car-following
        model).
    step_length : float, default 0.1
        Step written into the .sumocfg (s).

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        For a non-positive length, flow below 0 or fewer than one main lane.
    """
    lengths = {"upstream": upstream, "merge_length": merge_length, "downstream": downstream,
               "ramp_length": ramp_length, "speed_limit": speed_limit, "ramp_speed": ramp_speed}
    for name, value in lengths.items():
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"merge_road: {name} must be finite and > 0, got {value!r}")
    for name, value in (("main_flow", main_flow), ("ramp_flow", ramp_flow)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"merge_road: {name} must be finite and >= 0, got {value!r}")
    if int(main_lanes) != main_lanes or main_lanes < 1:
        raise ValueError(f"merge_road: main_lanes must be an integer >= 1, got {main_lanes!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    xm = upstream
    xn = xm + merge_length
    xb = xn + downstream
    # the ramp leaves at 1:8, so its straight length is ramp_length
    dy = ramp_length / math.sqrt(65.0)
    xr = xm - 8.0 * dy
    nodes = ('<nodes>\n  <node id="A" x="0" y="0"/>\n'
             f'  <node id="R" x="{xr:.3f}" y="{-dy:.3f}"/>\n'
             f'  <node id="M" x="{xm:g}" y="0"/>\n  <node id="N" x="{xn:g}" y="0"/>\n'
             f'  <node id="B" x="{xb:g}" y="0"/>\n</nodes>\n')
    n = int(main_lanes)
    edges = ("<edges>\n"
             f'  <edge id="main_in" from="A" to="M" numLanes="{n}" speed="{speed_limit:g}"/>\n'
             f'  <edge id="ramp" from="R" to="M" numLanes="1" speed="{ramp_speed:g}"/>\n'
             f'  <edge id="merge" from="M" to="N" numLanes="{n + 1}" speed="{speed_limit:g}"/>\n'
             f'  <edge id="main_out" from="N" to="B" numLanes="{n}" speed="{speed_limit:g}"/>\n'
             "</edges>\n")
    net = folder / "merge.net.xml"
    _netconvert(folder, nodes, edges, net)
    routes = folder / "merge.rou.xml"
    routes.write_text(
        "<routes>\n  " + (vtype_xml or VTYPE.format(id=vtype, accel=4.0, decel=4.5, vmax=33.0,
                                                    extra=""))
        + '\n  <route id="main" edges="main_in merge main_out"/>\n'
        '  <route id="ramp" edges="ramp merge main_out"/>\n'
        f'  <flow id="main" type="{vtype}" route="main" begin="0" end="{end:g}" '
        f'vehsPerHour="{main_flow:g}" departLane="best" departSpeed="max"/>\n'
        f'  <flow id="ramp" type="{vtype}" route="ramp" begin="0" end="{end:g}" '
        f'vehsPerHour="{ramp_flow:g}" departLane="best" departSpeed="max"/>\n'
        "</routes>\n")
    cfg = write_sumocfg(folder / "merge.sumocfg", net, routes, step_length, end)
    return Scenario(net, routes, cfg)


def city_grid(folder: str | Path, size: int = 3, block: float = 200.0,
              speed_limit: float = 13.89, flow: float = 120.0, end: float = 300.0,
              vtype: str = "car", vtype_xml: str | None = None,
              step_length: float = 0.1) -> Scenario:
    """A city grid of signalised junctions (SUMO's ``netgenerate --grid``, one lane each way).

    ``size`` x ``size`` junctions ``block`` m apart, each with a traffic light of
    ``netgenerate``'s default programme, and 100 m fringe edges at the border. Every fringe
    edge feeds one flow to the fringe edge across the grid, straight on (ids ``f<K>``), and
    one to the fringe edge on its right, turning (ids ``t<K>``); SUMO routes them.

    Parameters
    ----------
    folder : str or Path
        Where to write (created).
    size : int, default 3
        Junctions per side (>= 2).
    block : float, default 200
        Distance between junctions (m).
    speed_limit : float, default 13.89
        Lane speed limit (m/s; 50 km/h).
    flow : float, default 120
        Inflow of each flow (veh/h).
    end : float, default 300
        End of the inflows and of the run (s).
    vtype : str, default "car"
        Vehicle-type id.
    vtype_xml : str or None
        The ``<vType .../>`` element to write (its id must be ``vtype``); None: the examples'
        type.
    step_length : float, default 0.1
        Step written into the .sumocfg (s).

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        For fewer than two junctions per side or a non-positive length, limit or flow.
    """
    if int(size) != size or size < 2:
        raise ValueError(f"city_grid: size must be an integer >= 2, got {size!r}")
    for name, value in (("block", block), ("speed_limit", speed_limit), ("flow", flow)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"city_grid: {name} must be finite and > 0, got {value!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    net = folder / "grid.net.xml"
    cmd = [sumo_binary("netgenerate"), "--grid", "--grid.number", str(int(size)),
           "--grid.length", f"{block:g}", "--grid.attach-length", "100",
           "--default.lanenumber", "1", "--default.speed", f"{speed_limit:g}",
           "--default-junction-type", "traffic_light", "--no-turnarounds", "true",
           "--no-warnings", "-o", str(net)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"netgenerate failed: {res.stderr.strip()}")
    n = int(size)
    cols = [chr(ord("A") + i) for i in range(n)]
    # fringe edges into and out of the grid, by side and index along it
    into = {("left", k): f"left{k}{cols[0]}{k}" for k in range(n)}
    into |= {("right", k): f"right{k}{cols[-1]}{k}" for k in range(n)}
    into |= {("bottom", k): f"bottom{k}{cols[k]}0" for k in range(n)}
    into |= {("top", k): f"top{k}{cols[k]}{n - 1}" for k in range(n)}
    out = {("left", k): f"{cols[0]}{k}left{k}" for k in range(n)}
    out |= {("right", k): f"{cols[-1]}{k}right{k}" for k in range(n)}
    out |= {("bottom", k): f"{cols[k]}0bottom{k}" for k in range(n)}
    out |= {("top", k): f"{cols[k]}{n - 1}top{k}" for k in range(n)}
    across = {"left": "right", "right": "left", "bottom": "top", "top": "bottom"}
    turn = {"left": "bottom", "bottom": "right", "right": "top", "top": "left"}
    flows = []
    for i, (side, k) in enumerate(sorted(into)):
        for tag, to in (("f", out[(across[side], k)]), ("t", out[(turn[side], k)])):
            flows.append(f'  <flow id="{tag}{i}" type="{vtype}" from="{into[(side, k)]}" '
                         f'to="{to}" begin="0" end="{end:g}" vehsPerHour="{flow:g}" '
                         'departLane="best" departSpeed="max"/>')
    vt = vtype_xml or VTYPE.format(id=vtype, accel=2.6, decel=4.5, vmax=33.0, extra="")
    routes = folder / "grid.rou.xml"
    routes.write_text("<routes>\n  " + vt + "\n" + "\n".join(flows) + "\n</routes>\n")
    cfg = write_sumocfg(folder / "grid.sumocfg", net, routes, step_length, end)
    return Scenario(net, routes, cfg)


def example(name: str, folder: str | Path) -> Scenario:
    """Generate one of ``EXAMPLES`` into ``folder``.

    Parameters
    ----------
    name : {"ring", "road", "merge", "grid"}
        "ring": 22 cars on a 260 m ring; "road": a 2-lane 2 km road at 2,000 veh/h; "merge":
        a 2-lane motorway at 2,400 veh/h with an on-ramp at 600 veh/h (``merge_road``);
        "grid": a 3 x 3 city grid of traffic lights, 24 flows of 120 veh/h (``city_grid``).
    folder : str or Path
        Where to write.

    Returns
    -------
    Scenario
    """
    if name == "ring":
        return ring_road(folder)
    if name == "road":
        return straight_road(folder, length=2000.0, lanes=2, flow=2000.0, end=300.0)
    if name == "merge":
        return merge_road(folder)
    if name == "grid":
        return city_grid(folder)
    raise ValueError(f"unknown example {name!r}; expected one of {list(EXAMPLES)}")
