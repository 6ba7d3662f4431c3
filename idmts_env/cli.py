"""The ``idmts`` command line: calibrate, data, train, evaluate, figures, simulate.

Each command lives beside the code it drives; a command module provides
``configure_<name>(parser)`` and ``run_<name>(args) -> int`` (a ``-`` in the name read as
``_``) and keeps heavy imports inside
``run_<name>`` so that ``idmts --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

COMMANDS: dict[str, tuple[str, str]] = {
    "calibrate": ("idmts_env.calibration.command",
                  "fit IDM / IDM+ / IDMTS to leader-follower trajectories (Whale Optimization)"),
    "data": ("idmts_env.calibration.data_command",
             "describe a pair file, or extract pairs from raw NGSIM trajectories"),
    "train": ("idmts_env.rl.command", "train a Stable-Baselines3 agent in an idmts environment"),
    "evaluate": ("idmts_env.rl.command", "evaluate a trained agent against the env's baselines"),
    "figures": ("idmts_env.analysis.command", "reproduce the paper's figures and tables"),
    "simulate": ("idmts_env.cli", "simulate one driver behind a braking leader (built-in demo)"),
    "sensitivity": ("idmts_env.calibration.sensitivity_command",
                    "Sobol indices of the calibration objective per parameter (SALib)"),
    "recovery": ("idmts_env.calibration.sensitivity_command",
                 "synthetic recovery study: known parameters behind real leaders, coverage"),
    "sumo": ("idmts_env.sumo.command",
             "drive SUMO vehicle types with IDM / IDM+ / IDMTS through libsumo"),
    "sumo-sweep": ("idmts_env.sumo.sweep_command",
                   "sweep SUMO runs over seeds, control sets and demand scales (local or Dask)"),
}


"""Command name -> (module holding ``configure_<name>`` and ``run_<name>``, one-line help)."""


def configure_simulate(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``idmts simulate``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    from .models.laws import MODEL_NAMES

    parser.add_argument("--model", default="idmts", choices=MODEL_NAMES)
    parser.add_argument("--delta", type=float, default=0.8, help="risk sensitivity [0, 1)")
    parser.add_argument("--gamma", type=float, default=3.0, help="smoothness exponent (> 0)")
    parser.add_argument("--demand", type=float, default=0.0,
                        help="secondary-task demand during 20-40 s (units of task capacity)")


def run_simulate(args: argparse.Namespace) -> int:
    """Run ``idmts simulate``: a follower behind a leader that slows from 20 to 10 m/s.

    Prints the follower's speed, gap, acceleration and regime every 5 s of the 60 s run.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``configure_simulate``.

    Returns
    -------
    int
        0.
    """
    import numpy as np

    from .models import PAPER_EXAMPLE, REGIME_NAMES
    from .sim import follow_leader

    p = PAPER_EXAMPLE.replace(delta=args.delta, gamma=args.gamma)
    t = np.arange(0.0, 60.0 + 1e-9, 0.1)
    lv = np.where(t < 10, 20.0, np.maximum(10.0, 20.0 - (t - 10.0)))
    lx = 60.0 + np.concatenate([[0.0], np.cumsum(0.5 * (lv[1:] + lv[:-1]) * 0.1)])
    demand = np.where((t >= 20) & (t < 40), args.demand, 0.0)
    tr = follow_leader(args.model, p, t, lx, lv, 5.0, 0.0, 20.0, demand=demand)
    print(f"{'t (s)':>6} {'v (m/s)':>8} {'gap (m)':>8} {'acc':>6} regime")
    for k in range(0, len(t), 50):
        print(f"{t[k]:6.1f} {tr.v[k]:8.2f} {tr.gap[k]:8.2f} {tr.acc[k]:6.2f} "
              f"{REGIME_NAMES[tr.regime[k]]}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``idmts`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
        A parser with a sub-command for every entry of ``COMMANDS``.
    """
    parser = argparse.ArgumentParser(prog="idmts", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        configure = getattr(importlib.import_module(module),
                            f"configure_{name.replace('-', '_')}")
        p = sub.add_parser(name, help=help_text, description=help_text)
        configure(p)
        p.set_defaults(_module=module, _name=name)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``idmts`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad input.
    """
    args = build_parser().parse_args(argv)
    run = getattr(importlib.import_module(args._module),
                  f"run_{args._name.replace('-', '_')}")
    try:
        return int(run(args) or 0)
    except BrokenPipeError:  # output piped into a reader that stopped early (e.g. head)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
