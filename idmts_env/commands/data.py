"""The ``idmts data`` command: describe a pair file, or build one from raw NGSIM trajectories.

``idmts data info FILE`` prints what a leader-follower pair file holds (pairs, vehicles,
durations, speeds, gaps, periods, lanes and filter flags); ``idmts data extract --raw NGSIM.csv
--out pairs.csv.gz`` applies the pair filters of the paper's section 5.1 to a raw NGSIM
trajectory file (see ``idmts_env.calibration.extract_ngsim_pairs``) and writes a pair file
that ``idmts calibrate --data`` reads.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..calibration.paper import PAPER_MIN_DURATION


def configure_data(parser: argparse.ArgumentParser) -> None:
    """Add the ``info`` and ``extract`` sub-commands of ``idmts data``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``data`` command's parser.
    """
    sub = parser.add_subparsers(dest="data_command", required=True, metavar="ACTION")
    info = sub.add_parser("info", help="describe a pair file (or a raw NGSIM file)",
                          description="Pairs, vehicles, durations, speeds, gaps and filters of a "
                                      "leader-follower pair file.")
    info.add_argument("file", nargs="?", default=None,
                      help="pair CSV (gzip or not) or raw NGSIM file; default: the bundled sample")
    info.add_argument("--filter", choices=["none", "paper"], default="none",
                      help="describe only the rows with paper_filter true")
    info.add_argument("--json", action="store_true", help="print the figures as JSON")
    ext = sub.add_parser("extract", help="build a pair file from raw NGSIM trajectories",
                         description="Extract leader-follower pairs from a raw NGSIM trajectory "
                                     "file (feet, 10 Hz) into a pair CSV in SI units.")
    ext.add_argument("--raw", required=True, help="raw NGSIM trajectories (CSV with a header, or "
                                                   "the header-less trajectories-*.txt layout)")
    ext.add_argument("--out", required=True, help="output pair file (.csv or .csv.gz)")
    ext.add_argument("--min-duration", type=float, default=PAPER_MIN_DURATION,
                     help="shortest pair kept (s); default %(default)s as in the paper")
    ext.add_argument("--all-classes", action="store_true",
                     help="keep pairs with motorcycles and trucks (default: passenger cars only)")
    ext.add_argument("--min-initial-dv", type=float, default=None,
                     help="keep pairs whose initial |v_follower - v_leader| is at least this "
                          "(m/s); the paper used 5")
    ext.add_argument("--dt", type=float, default=0.1, help="time step of the file (s)")
    ext.add_argument("--period", default="", help="label stored in the period column")
    ext.add_argument("--force", action="store_true", help="overwrite --out if it exists")


def _format(d: dict[str, Any]) -> str:
    def q(name: str, unit: str, fmt: str = ".1f") -> str:
        v = d[name]
        return (f"min {v['min']:{fmt}}  median {v['median']:{fmt}}  mean {v['mean']:{fmt}}  "
                f"max {v['max']:{fmt}} {unit}")

    lines = [f"file              {d['source']}",
             f"pairs             {d['pairs']} ({d['samples']:,} samples, {d['hours']:.2f} h, "
             f"step {d['dt']:g} s)"]
    if "followers" in d:
        lines.append(f"vehicles          {d['followers']} followers, {d['leaders']} leaders")
    lines += [f"duration          {q('duration_s', 's')}",
              f"  >= 60 s         {d['pairs_at_least_60s']} pairs",
              f"follower speed    {q('follower_speed_ms', 'm/s')} (per-pair mean)",
              f"gap               {q('gap_m', 'm', '.2f')}",
              f"near standstill   {100 * d['standstill_share']:.1f} % of samples (v < 0.5 m/s)"]
    for key, label in (("periods", "periods"), ("lanes", "lanes")):
        if key in d:
            lines.append(f"{label:<18}" + ", ".join(f"{k}: {v}" for k, v in d[key].items()))
    if "paper_filter" in d:
        lines.append(f"paper_filter      {d['paper_filter']} pairs (use --filter paper)")
    return "\n".join(lines)


def _info(args: argparse.Namespace) -> int:
    from ..calibration.data import describe_pairs, load_any

    batch = load_any(args.file, paper_filter=args.filter == "paper")
    d = describe_pairs(batch)
    print(json.dumps(d, indent=1) if args.json else _format(d))
    return 0


def _extract(args: argparse.Namespace) -> int:
    from ..calibration.data import DataError, describe_pairs, extract_ngsim_pairs, load_pairs

    out = Path(args.out)
    if out.exists() and not args.force:
        raise DataError(f"{out}: exists; pass --force to overwrite it")
    if not out.parent.exists():
        raise DataError(f"{out.parent}: no such directory")
    if not out.name.endswith((".csv", ".csv.gz")):
        raise DataError(f"{out}: the output must end in .csv or .csv.gz")
    df = extract_ngsim_pairs(args.raw, min_duration=args.min_duration,
                             cars_only=not args.all_classes, min_initial_dv=args.min_initial_dv,
                             dt=args.dt, period=args.period)
    if df.empty:
        raise DataError(f"{args.raw}: no leader-follower pair passes the filters "
                        f"(min duration {args.min_duration:g} s, "
                        f"{'all classes' if args.all_classes else 'passenger cars only'})")
    if not args.all_classes:
        dur = df.groupby("pair_id")["t"].transform("max")
        df["paper_filter"] = dur >= PAPER_MIN_DURATION - 1e-9
    from ..calibration.report import atomic_file

    with atomic_file(out, "wb") as fh:  # a failed write leaves any previous file as it was
        df.to_csv(fh, index=False, compression="gzip" if out.name.endswith(".gz") else None)
    print(_format(describe_pairs(load_pairs(out))))
    return 0


def run_data(args: argparse.Namespace) -> int:
    """Run ``idmts data info`` or ``idmts data extract``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_data``.

    Returns
    -------
    int
        0, or 2 after bad input (one line on stderr).
    """
    from ..calibration.data import DataError

    try:
        return _info(args) if args.data_command == "info" else _extract(args)
    except (DataError, FileNotFoundError) as exc:
        print(f"idmts data: error: {exc}", file=sys.stderr)
        return 2
