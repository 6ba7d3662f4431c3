"""``idmts simulate``: one driver behind a braking leader, printed every 5 s (a built-in demo)."""

from __future__ import annotations

import argparse


def configure_simulate(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``idmts simulate``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    from ..models.laws import MODEL_NAMES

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

    from ..models import PAPER_EXAMPLE, REGIME_NAMES
    from ..sim import follow_leader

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
