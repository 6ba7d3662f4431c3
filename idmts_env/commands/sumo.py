"""``idmts sumo``: a SUMO scenario with chosen vehicle types driven by the package's laws."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

FCD_COLUMNS: tuple[str, ...] = ("t", "id", "x", "v", "gap", "lane", "regime", "task_saturation")
"""Columns of ``--fcd``: time (s), vehicle id, position along the route (m), speed (m/s), gap to
the leader (m; empty without one), lane id, regime name (empty for SUMO-driven vehicles), task
saturation (dimensionless; empty for SUMO-driven vehicles)."""


def configure_sumo(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``idmts sumo``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("--net", help="SUMO network (.net.xml)")
    parser.add_argument("--routes", help="route file(s) (.rou.xml), comma-separated")
    parser.add_argument("--sumocfg", help="SUMO configuration (.sumocfg); --net/--routes "
                                          "override its files")
    parser.add_argument("--example", choices=("ring", "road", "merge", "grid"),
                        help="run a generated example (ring: 22 cars on 260 m; road: 2 lanes, "
                             "2 km, 2,000 veh/h; merge: a 2-lane motorway at 2,400 veh/h with "
                             "an on-ramp at 600 veh/h; grid: a 3 x 3 city grid of traffic "
                             "lights); drives its type 'car' as IDMTS from ngsim_i80 unless "
                             "--control or --plain")
    parser.add_argument("--step-length", type=float, default=0.1, help="step (s)")
    parser.add_argument("--end", type=float, default=300.0, help="end time (s)")
    parser.add_argument("--warmup", type=float, default=0.0,
                        help="seconds from the start left out of the flow (s; default 0)")
    parser.add_argument("--control", action="append", default=[], metavar="VTYPE=MODEL:SOURCE",
                        help="drive vehicle type VTYPE with MODEL (idm, idm+, idmts) and SOURCE "
                             "a population name/file (car=idmts:ngsim_i80) or parameters "
                             "(car=idm:a=1.5,b=2.0,s0=2.0,v0=30,T=1.2); repeatable")
    parser.add_argument("--plain", action="store_true",
                        help="with --example: plain SUMO, no vehicle type controlled")
    parser.add_argument("--speed-mode", type=int, default=None,
                        help="SUMO speed mode of the controlled vehicles (default 24: right of "
                             "way and the red-light backstop only, so the law decides; SUMO's "
                             "own default, 31, lets the type's car-following model cap it)")
    parser.add_argument("--distraction", default=None,
                        help="distraction schedule: a type (fixed, stochastic) with its "
                             "defaults, or a YAML/JSON mapping such as '{type: fixed, "
                             "intervals: [[10, 40]], demand: 0.4, task: message}'")
    parser.add_argument("--impairment", default=None,
                        help="how the schedule's tasks impair the controlled drivers while "
                             "they last: 'default' (reaction delay for calls, glances away "
                             "too for visual-manual tasks), a task kind (message, phone_call, "
                             "...) for every task, or a YAML/JSON mapping (reaction_delay, "
                             "glances, noise); needs --distraction")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter draws")
    parser.add_argument("--fcd", help="write one CSV row per vehicle and step here")
    parser.add_argument("--out", help="write summary.json and time_space.png (and the FCD if "
                                      "--fcd is a bare file name) into this folder")


def _config_value(text: str | None, what: str) -> Any:
    """A command-line value that is a name or a YAML/JSON mapping."""
    if text is None or not text.lstrip().startswith("{"):
        return text
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{what}: malformed mapping {text!r} ({str(exc).splitlines()[0]})"
                         ) from None
    if not isinstance(value, dict):
        raise ValueError(f"{what}: expected a mapping, got {text!r}")
    return value


def _fail(msg: str) -> int:
    print(f"idmts sumo: error: {msg}", file=sys.stderr)
    return 2


def _check_xml(path: str | None, what: str) -> None:
    if path is None:
        return
    for p in str(path).split(","):
        f = Path(p)
        if not f.is_file():
            raise FileNotFoundError(f"{what}: no such file {p!r}")
        try:
            root = ET.parse(f).getroot()
        except ET.ParseError as exc:
            raise ValueError(f"{what}: malformed XML in {p!r} ({exc})") from None
        if what == "--sumocfg":  # the files it names, relative to its folder
            for key in ("net-file", "route-files"):
                for el in root.iter(key):
                    for name in (el.get("value") or "").split(","):
                        if name.strip() and not (f.parent / name.strip()).is_file():
                            raise FileNotFoundError(f"--sumocfg: {key} {name.strip()!r} named "
                                                    f"in {p!r} does not exist")


SPEED_MODE_BITS = 7
"""SUMO's speed mode (TraCI ``vehicle.setSpeedMode``, command 0xb3) is a set of seven bits:
safe speed, maximum acceleration, maximum deceleration, right of way at intersections,
braking hard for a red light, disregarding right of way within intersections, disregarding
the speed limit; so 0 ... 127."""


def _route_files(routes: str | None, cfg: str | None) -> list[Path]:
    """The route files of the scenario: ``--routes`` and those a ``--sumocfg`` names."""
    files = [Path(p) for p in routes.split(",")] if routes else []
    if cfg is not None:
        root = ET.parse(cfg).getroot()
        for el in root.iter("route-files"):
            files += [Path(cfg).parent / n.strip() for n in (el.get("value") or "").split(",")
                      if n.strip()]
    return files


def type_distributions(files: list[Path]) -> dict[str, list[str]]:
    """The ``vTypeDistribution`` ids of route files and their member types.

    Parameters
    ----------
    files : list of Path
        Route files (.rou.xml).

    Returns
    -------
    dict
        Distribution id -> the ids of its ``vType`` children or of its ``vTypes`` attribute.
    """
    out: dict[str, list[str]] = {}
    for f in files:
        for d in ET.parse(f).getroot().iter("vTypeDistribution"):
            members = [v.get("id") for v in d.iter("vType") if v.get("id")]
            members += (d.get("vTypes") or "").split()
            out[d.get("id", "")] = members
    return out


def _expand(controls: list[Any], dists: dict[str, list[str]]) -> list[Any]:
    """Controls with a distribution's id replaced by one control per member type; two controls
    of one type are refused by name."""
    import dataclasses

    out = []
    for c in controls:
        if c.vtype in dists:
            if not dists[c.vtype]:
                raise ValueError(f"--control: vTypeDistribution {c.vtype!r} has no member "
                                 "types")
            out += [dataclasses.replace(c, vtype=m) for m in dists[c.vtype]]
        else:
            out.append(c)
    seen: set[str] = set()
    for c in out:
        if c.vtype in seen:
            raise ValueError(f"--control: vehicle type {c.vtype!r} is controlled twice")
        seen.add(c.vtype)
    return out


def _writable(path: Path, what: str) -> None:
    """Refuse an output path that cannot be written, before the run."""
    if path.exists() and path.is_dir():
        raise ValueError(f"{what}: {str(path)!r} is a folder")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ValueError(f"{what}: cannot write {str(path)!r}")


class _FcdWriter:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.fh = path.open("w", newline="")
        self.w = csv.writer(self.fh)
        self.w.writerow(FCD_COLUMNS)

    def __call__(self, frame: dict[str, Any]) -> None:
        from ..models import REGIME_NAMES

        t = f"{frame['t']:.3f}"
        rows = []
        for i, vid in enumerate(frame["id"]):
            g = frame["gap"][i]
            r = int(frame["regime"][i])
            ts = frame["task_saturation"][i]
            rows.append((t, vid, f"{frame['x'][i]:.4f}", f"{frame['v'][i]:.4f}",
                         "" if math.isnan(g) else f"{g:.4f}", frame["lane"][i],
                         REGIME_NAMES[r] if r >= 0 else "", "" if math.isnan(ts) else f"{ts:.4f}"))
        self.w.writerows(rows)

    def close(self) -> None:
        self.fh.close()


def _time_space(path: Path, points: list[tuple[Any, Any, Any]]) -> None:
    """Time-space diagram: each vehicle's position along its route (m) over time (s), coloured
    by speed (m/s), one sample per vehicle and second."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.concatenate([p[0] for p in points])
    x = np.concatenate([p[1] for p in points])
    v = np.concatenate([p[2] for p in points])
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    sc = ax.scatter(t, x, c=v, s=1.0, cmap="viridis", linewidths=0, rasterized=True)
    fig.colorbar(sc, ax=ax, label="speed (m/s)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position along the route (m)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run_sumo(args: argparse.Namespace) -> int:
    """Run ``idmts sumo``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_sumo``.

    Returns
    -------
    int
        0 on success; 2 for a missing or malformed file, an unknown vehicle type or bad
        parameters (one line on stderr naming it).
    """
    import numpy as np

    try:
        import libsumo  # noqa: F401
    except ImportError:
        return _fail("libsumo is not installed; pip install 'idmts-env[sumo]'")
    from ..sumo import control as ctl
    from ..sumo.scenarios import example

    tmp = None
    controls_text = list(args.control)
    net, routes, cfg = args.net, args.routes, args.sumocfg
    if args.example and (net or routes or cfg):
        return _fail("--example writes its own scenario: give it without --net, --routes and "
                     "--sumocfg")
    if args.plain and controls_text:
        return _fail("--plain runs SUMO's own drivers: give it without --control")
    if not (args.end > args.step_length) or not math.isfinite(args.end):
        return _fail(f"--end must be a time after the first step (> --step-length "
                     f"{args.step_length}), got {args.end}")
    if not (math.isfinite(args.warmup) and 0.0 <= args.warmup < args.end):
        return _fail(f"--warmup must be >= 0 and below --end ({args.end:g}), got "
                     f"{args.warmup:g}")
    if args.speed_mode is not None and not 0 <= args.speed_mode < 2 ** SPEED_MODE_BITS:
        return _fail(f"--speed-mode must be a SUMO speed mode in [0, "
                     f"{2 ** SPEED_MODE_BITS - 1}], got {args.speed_mode}")
    out = Path(args.out) if args.out else None
    fpath = None
    try:
        if out is not None and out.exists() and not out.is_dir():
            raise ValueError(f"--out: {str(out)!r} is a file, not a folder")
        if out is not None:
            _writable(out / "summary.json", "--out")
        if args.fcd:
            fpath = Path(args.fcd)
            if out is not None and fpath.parent == Path("."):
                fpath = out / fpath
            _writable(fpath, "--fcd")
    except ValueError as exc:
        return _fail(str(exc))
    try:
        if args.example:
            tmp = tempfile.TemporaryDirectory(prefix=f"idmts_sumo_{args.example}_")
            sc = example(args.example, tmp.name)
            net, routes, cfg = str(sc.net), str(sc.routes), None
            if not controls_text and not args.plain:
                controls_text = ["car=idmts:ngsim_i80"]
        if cfg is None and (net is None or routes is None):
            return _fail("give --net and --routes, a --sumocfg, or --example")
        _check_xml(net, "--net")
        _check_xml(routes, "--routes")
        _check_xml(cfg, "--sumocfg")
        if args.step_length <= 0 or not math.isfinite(args.step_length):
            return _fail(f"--step-length must be > 0, got {args.step_length}")
        controls = _expand([ctl.parse_control(c) for c in controls_text],
                           type_distributions(_route_files(routes, cfg)))
        distraction = _config_value(args.distraction, "--distraction")
        impairment = _config_value(args.impairment, "--impairment")
        if impairment is not None and distraction is None:
            return _fail("--impairment acts while a secondary task lasts: give --distraction")
        log = out / "sumo_warnings.log" if out is not None else None
        if log is not None:
            out.mkdir(parents=True, exist_ok=True)
        sumo_cmd = ctl.sumo_args(net, routes.split(",") if routes else None, cfg,
                                 args.step_length, args.end,
                                 extra=["--error-log", str(log)] if log is not None else ())
        try:
            sim = ctl.SumoSimulation(sumo_cmd, controls, distraction=distraction,
                                     seed=args.seed, speed_mode=args.speed_mode,
                                     record=fpath is not None, warmup=args.warmup,
                                     impairment=impairment)
        except ValueError:
            raise
        except Exception as exc:  # SUMO refused the scenario
            msg = str(exc).strip().splitlines()
            return _fail(f"SUMO could not load the scenario: {msg[0] if msg else exc!r}")
    except (ValueError, FileNotFoundError) as exc:
        if tmp is not None:
            tmp.cleanup()
        return _fail(str(exc).splitlines()[0])
    fcd = None
    if fpath is not None:
        try:
            fcd = _FcdWriter(fpath)
        except OSError as exc:
            sim.close()
            if tmp is not None:
                tmp.cleanup()
            return _fail(f"--fcd: cannot write {str(fpath)!r} ({exc.strerror})")
    ts_points: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    every = max(1, int(round(1.0 / args.step_length)))  # one sample per second

    def on_frame(frame: dict[str, Any]) -> None:
        if fcd is not None:
            fcd(frame)
        if out is not None and len(frame["id"]) and int(round(frame["t"] / args.step_length)
                                                        ) % every == 0:
            ts_points.append((np.full(len(frame["id"]), frame["t"]), frame["x"], frame["v"]))

    def on_step(sim: ctl.SumoSimulation) -> None:   # without FCD: sample by direct reads
        if int(round(sim.time / args.step_length)) % every == 0:
            ids, x, v = sim.positions()
            if ids:
                ts_points.append((np.full(len(ids), sim.time), x, v))

    try:
        if fcd is not None:
            summary = sim.run(args.end, fcd=on_frame)
        else:
            summary = sim.run(args.end, on_step=on_step if out is not None else None)
    except Exception as exc:  # SUMO stopped mid-run (e.g. a route with an unknown edge)
        msg = str(exc).strip().splitlines()
        kept = f"; the FCD written so far is kept in {str(fpath)!r}" if fpath else ""
        return _fail(f"SUMO stopped at t = {sim.time:g} s: {msg[0] if msg else exc!r}{kept}")
    finally:
        sim.close()
        if fcd is not None:
            fcd.close()
        if tmp is not None:
            tmp.cleanup()
    summary["controls"] = controls_text
    summary["step_length"] = args.step_length
    if log is not None and log.exists():  # SUMO's warnings, also on stderr
        summary["sumo_warnings"] = sum(1 for line in log.open() if line.strip())
    keys = ["flow", "mean_speed", "hard_braking", "min_ttc", "share_fdr", "share_cfr",
            "share_bar", "clipped", "collisions", "teleports", "emergency_stops", "decel_capped"]
    if impairment is not None or any(c.impairment not in (None, False) for c in controls):
        keys += ["share_impaired", "share_glancing"]
    for k in keys:
        if k in summary:
            print(f"{k:>14}: {summary[k]:.4g}" if isinstance(summary[k], float)
                  else f"{k:>14}: {summary[k]}")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        if ts_points:
            _time_space(out / "time_space.png", ts_points)
        (out / "summary.json").write_text(json.dumps(
            {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in summary.items()}, indent=2) + "\n")
    return 0
