"""``idmts sumo-sweep``: a grid of SUMO runs (seeds x control sets x demand scales x
distraction schedules), locally or on Dask, collected into one CSV (``idmts_env.sumo.sweep``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

GRID_OPTIONS: dict[str, str] = {"seeds": "seeds", "control": "controls", "scales": "scales",
                                "distractions": "distractions", "example": "example",
                                "net": "net", "routes": "routes", "sumocfg": "sumocfg",
                                "end": "end", "warmup": "warmup", "step_length": "step_length",
                                "speed_mode": "speed_mode"}
"""Option (argparse destination) -> sweep key it sets (over the ``--grid`` file's)."""


def configure_sumo_sweep(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``idmts sumo-sweep``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("--grid", help="YAML mapping of the sweep (keys: example, net, routes, "
                                       "sumocfg, end, warmup, step_length, speed_mode, seeds, "
                                       "controls, "
                                       "scales, distractions); options below override it")
    from ..sumo.scenarios import EXAMPLES

    parser.add_argument("--example", choices=EXAMPLES, default=None,
                        help="sweep a generated example (as idmts sumo --example)")
    parser.add_argument("--net", help="SUMO network (.net.xml)")
    parser.add_argument("--routes", help="route file(s) (.rou.xml), comma-separated")
    parser.add_argument("--sumocfg", help="SUMO configuration (.sumocfg)")
    parser.add_argument("--seeds", default=None,
                        help="seeds, e.g. 0,1,2 or 0-9 (SUMO --seed and the parameter draws; "
                             "default 0)")
    parser.add_argument("--control", action="append", default=None,
                        metavar="LABEL=VTYPE=MODEL:SOURCE[;...]",
                        help="a control set: label and the vehicle types it drives "
                             "(idmts=car=idmts:ngsim_i80; plain= for plain SUMO); repeatable; "
                             "default with --example: idmts=car=idmts:ngsim_i80")
    parser.add_argument("--scales", default=None,
                        help="demand scales, SUMO --scale, e.g. 0.5,1,1.5 (default 1)")
    parser.add_argument("--distractions", default=None,
                        help="distraction schedules of the controlled drivers, e.g. "
                             "none,stochastic (default none)")
    parser.add_argument("--end", type=float, default=None, help="end time of each run (s; 60)")
    parser.add_argument("--warmup", type=float, default=None,
                        help="seconds from the start left out of each run's flow (s; 0)")
    parser.add_argument("--step-length", type=float, default=None, help="step (s; 0.1)")
    parser.add_argument("--speed-mode", type=int, default=None,
                        help="SUMO speed mode of the controlled vehicles (default 24: the "
                             "law decides, SUMO keeps right of way and its red-light backstop)")
    parser.add_argument("--out", required=True, help="the sweep CSV (one row per run)")
    parser.add_argument("--resume", action="store_true",
                        help="continue --out: runs already in it are skipped")
    parser.add_argument("--backend", default="local", choices=("local", "dask"))
    parser.add_argument("--workers", type=int, default=1,
                        help="local worker processes (0 = in this process), or the workers "
                             "of the local Dask cluster (default %(default)s)")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="Dask scheduler address (tcp://host:port); without it a local "
                             "Dask cluster of --workers processes is started")
    parser.add_argument("--dry-run", action="store_true",
                        help="print the runs still to do and exit")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _fail(msg: str) -> int:
    print(f"idmts sumo-sweep: error: {msg}", file=sys.stderr)
    return 2


def sweep_mapping(args: argparse.Namespace) -> dict[str, Any]:
    """The sweep mapping of the options: the ``--grid`` file's, overridden by the options.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_sumo_sweep``.

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        For a malformed or missing ``--grid`` file, or one that is not a mapping.
    """
    cfg: dict[str, Any] = {}
    if args.grid:
        import yaml

        path = Path(args.grid)
        if not path.is_file():
            raise ValueError(f"--grid: no such file {args.grid!r}")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"--grid {args.grid}: malformed YAML ({exc})".replace(
                "\n", " ")) from None
        if not isinstance(data, dict):
            raise ValueError(f"--grid {args.grid}: expected a mapping of sweep keys")
        cfg.update(data)
    given = {key: getattr(args, dest) for dest, key in GRID_OPTIONS.items()
             if getattr(args, dest) is not None}
    if {"example", "net", "routes", "sumocfg"} & set(given):  # the options' scenario wins
        for k in ("example", "net", "routes", "sumocfg"):
            cfg.pop(k, None)
    cfg.update(given)
    return cfg


def run_sumo_sweep(args: argparse.Namespace) -> int:
    """Run ``idmts sumo-sweep``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_sumo_sweep``.

    Returns
    -------
    int
        0 on success; 2 for a bad grid, option or file, or a failed run (one line on stderr
        naming it; the rows already written stay); 130 when interrupted.
    """
    try:
        import libsumo  # noqa: F401
    except ImportError:
        return _fail("libsumo is not installed; pip install 'idmts-env[sumo]'")
    from tqdm.auto import tqdm

    from ..sumo.sweep import expand, pending_runs, run_sweep, sweep_spec

    try:
        spec = sweep_spec(sweep_mapping(args))
        if args.workers < 0:
            raise ValueError(f"--workers must be >= 0, got {args.workers}")
        runs = expand(spec)
        todo = pending_runs(spec, args.out) if args.resume else runs
    except (ValueError, FileNotFoundError) as exc:
        return _fail(str(exc).splitlines()[0])
    print(f"sweep of {spec.scenario}: {len(spec.seeds)} seeds x {len(spec.controls)} control "
          f"sets x {len(spec.scales)} scales x {len(spec.distractions)} distractions = "
          f"{len(runs)} runs of {spec.end:g} s; {len(runs) - len(todo)} done"
          + (" (resumed)" if len(todo) < len(runs) else ""), flush=True)
    if args.dry_run:
        for r in todo:
            print(f"  seed {r.seed}, controls {r.controls}, scale {r.scale:g}, distraction "
                  f"{r.distraction or 'none'}")
        return 0
    bar = tqdm(total=len(runs), initial=len(runs) - len(todo), unit="run",
               disable=args.no_progress, dynamic_ncols=True, file=sys.stderr)
    try:
        rows = run_sweep(spec, args.out, backend=args.backend, workers=args.workers,
                         scheduler=args.scheduler, resume=args.resume,
                         progress=lambda row: bar.update(1))
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        return _fail(str(exc).splitlines()[0])
    except KeyboardInterrupt:
        print(f"\nidmts sumo-sweep: interrupted; finished runs are kept, continue with "
              f"--resume --out {args.out}", file=sys.stderr)
        return 130
    finally:
        bar.close()
    print(f"wrote {len(rows)} rows to {args.out}")
    return 0
