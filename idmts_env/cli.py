"""The ``idmts`` command line: dispatches to the modules of ``idmts_env.commands``.

A command module provides ``configure_<name>(parser)`` and ``run_<name>(args) -> int`` (a
``-`` in the name read as ``_``) and keeps heavy imports inside ``run_<name>`` so that
``idmts --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

COMMANDS: dict[str, tuple[str, str]] = {
    "calibrate": ("idmts_env.commands.calibrate",
                  "fit IDM / IDM+ / IDMTS to leader-follower trajectories (Whale Optimization)"),
    "data": ("idmts_env.commands.data",
             "describe a pair file, or extract pairs from raw NGSIM trajectories"),
    "train": ("idmts_env.commands.rl", "train a Stable-Baselines3 agent in an idmts environment"),
    "evaluate": ("idmts_env.commands.rl", "evaluate a trained agent against the env's baselines"),
    "figures": ("idmts_env.commands.figures", "reproduce the paper's figures and tables"),
    "simulate": ("idmts_env.commands.simulate",
                 "simulate one driver behind a braking leader (built-in demo)"),
    "sensitivity": ("idmts_env.commands.sensitivity",
                    "Sobol indices of the calibration objective per parameter (SALib)"),
    "recovery": ("idmts_env.commands.sensitivity",
                 "synthetic recovery study: known parameters behind real leaders, coverage"),
    "sumo": ("idmts_env.commands.sumo",
             "drive SUMO vehicle types with IDM / IDM+ / IDMTS through libsumo"),
    "sumo-sweep": ("idmts_env.commands.sumo_sweep",
                   "sweep SUMO runs over seeds, control sets and demand scales (local or Dask)"),
}
"""Command name -> (module holding ``configure_<name>`` and ``run_<name>``, one-line help)."""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``idmts`` argument parser.

    Parameters
    ----------
    only : str, optional
        Configure this sub-command's options only (the others are listed, with their help
        line), so that a command imports its own module and no other.

    Returns
    -------
    argparse.ArgumentParser
        A parser with a sub-command for every entry of ``COMMANDS``.
    """
    parser = argparse.ArgumentParser(prog="idmts", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only is None or name == only:
            configure = getattr(importlib.import_module(module),
                                f"configure_{name.replace('-', '_')}")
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
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv[0] if argv and argv[0] in COMMANDS else None).parse_args(argv)
    run = getattr(importlib.import_module(args._module),
                  f"run_{args._name.replace('-', '_')}")
    try:
        return int(run(args) or 0)
    except BrokenPipeError:  # output piped into a reader that stopped early (e.g. head)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
