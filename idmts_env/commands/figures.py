"""``idmts figures``: reproduce the paper's figures and tables.

Figs. 1-5, 9-10 and Tables 3-5 go into a folder with PNGs and ``report.md``.
"""

from __future__ import annotations

import argparse
import sys

from ..calibration.settings import CalibrationSettings


def configure_figures(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``idmts figures`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--calibration", default=None, metavar="DIR",
                        help="folder with params.csv from `idmts calibrate` (Table 5, Figs. "
                             "9-10); default: calibrate the bundled sample (or --data) here")
    parser.add_argument("--data", default=None, metavar="CSV",
                        help="pair CSV for Figs. 9-10 (default: the calibration's data, else "
                             "the bundled sample)")
    parser.add_argument("--table", action="append", default=[], metavar="LABEL=DIR",
                        help="another calibration in the Tables 3-5 layout; LABEL normal / "
                             "distracted compares with the paper's Table 3 / 4 (repeatable)")
    parser.add_argument("--calib-pop", type=int, default=CalibrationSettings.pop,
                        help="population when calibrating here (%(default)s)")
    parser.add_argument("--calib-iters", type=int, default=CalibrationSettings.iters,
                        help="iterations when calibrating here (%(default)s)")
    parser.add_argument("--quick", action="store_true",
                        help="coarse grids and a tiny calibration budget (a smoke test)")


def _command_line(args: argparse.Namespace) -> str:
    """The command line that reproduces ``args``."""
    parts = ["idmts figures", "--out", str(args.out)]
    for flag, value in (("--calibration", args.calibration), ("--data", args.data)):
        if value:
            parts += [flag, str(value)]
    for item in args.table:
        parts += ["--table", item]
    if args.calibration is None:
        parts += ["--calib-pop", str(args.calib_pop), "--calib-iters", str(args.calib_iters)]
    if args.quick:
        parts.append("--quick")
    return " ".join(parts)


def run_figures(args: argparse.Namespace) -> int:
    """Run ``idmts figures``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed flags (``configure_figures``).

    Returns
    -------
    int
        Exit status: 0, or 2 with a one-line message on bad input.
    """
    tables = {}
    for item in args.table:
        if "=" not in item:
            print(f"idmts figures: error: --table expects LABEL=DIR, got {item!r}",
                  file=sys.stderr)
            return 2
        label, folder = item.split("=", 1)
        tables[label] = folder
    from ..analysis.report import build_report

    try:
        build_report(args.out, calibration=args.calibration, data=args.data, tables=tables,
                     quick=args.quick, calib_pop=args.calib_pop, calib_iters=args.calib_iters,
                     command=_command_line(args))
    except (ValueError, FileNotFoundError) as exc:
        print(f"idmts figures: error: {exc}", file=sys.stderr)
        return 2
    return 0
