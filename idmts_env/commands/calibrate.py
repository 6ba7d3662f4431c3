"""``idmts calibrate``: fit IDM / IDM+ / IDMTS to leader-follower pairs and write the results.

The flags of ``idmts_env.calibration.run.run_calibration``: pairs are calibrated in chunks,
each written at once, so an interrupted run loses at most the chunks in progress and
``--resume`` continues with the pairs still missing; chunks run in this process, in local
worker processes (``--workers N``) or on a Dask cluster (``--backend dask --scheduler ADDR``)
with the same numbers. Output: ``params.csv``, ``summary.md``, ``population_<model>.yaml``.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..calibration.optimise.polish import POLISH_METHODS
from ..calibration.optimise.woa import METHODS
from ..calibration.paper import PAPER_MIN_DURATION
from ..calibration.run import BACKENDS, FILTERS, POPULATION_SOURCES, UNCERTAINTY_METHODS
from ..calibration.settings import GAMMA_MODES, config_defaults, default_options

DEFAULTS: dict[str, Any] = default_options()
"""Built-in defaults (``idmts_env.calibration.settings``); ``configs/calibration/default.yaml``
repeats them and overrides them when edited."""


def configure_calibrate(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``idmts calibrate`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser; defaults come from ``config_defaults``.
    """
    d = config_defaults()
    parser.add_argument("--data", default=None, metavar="CSV",
                        help="pair CSV (gzip or not) or raw NGSIM trajectory file; default: the "
                             "bundled NGSIM I-80 sample")
    parser.add_argument("--models", default=d["models"],
                        help="comma-separated: idm, idm+, idmts (default %(default)s)")
    parser.add_argument("--pop", type=int, default=d["pop"], help="population (%(default)s)")
    parser.add_argument("--iters", type=int, default=d["iters"],
                        help="iterations (%(default)s; pop x iters evaluations per pair)")
    parser.add_argument("--seed", type=int, default=d["seed"], help="seed (%(default)s)")
    parser.add_argument("--method", default=d["method"], choices=METHODS,
                        help="optimiser: Whale Optimization, optionally polished by a bounded "
                             "local search, or differential evolution (default %(default)s)")
    parser.add_argument("--islands", type=int, default=None,
                        help="WOA pods searching independently in one population (1 = the "
                             "original algorithm); default: the largest divisor of --pop not "
                             f"above {d['islands']} with >= 2 whales per island")
    parser.add_argument("--greedy", action=argparse.BooleanOptionalAction, default=d["greedy"],
                        help="per-whale elitist WOA variant")
    parser.add_argument("--polish-method", default=d["polish_method"],
                        choices=POLISH_METHODS,
                        help="pattern: bounded pattern search of all pairs and starts in "
                             "lockstep (one batched call per iteration); L-BFGS-B, "
                             "Nelder-Mead: scipy, one run per pair and start "
                             "(default %(default)s)")
    parser.add_argument("--polish-kicks", type=int, default=d["polish_kicks"],
                        help="pattern polish: restart rounds from points drawn around each "
                             "pair's best (%(default)s)")
    parser.add_argument("--kick-size", type=float, default=d["kick_size"],
                        help="pattern polish: scale of the restart draws, as a share of each "
                             "bound's width (%(default)s)")
    parser.add_argument("--polish-finish", type=int, default=d["polish_finish"],
                        help="pattern polish: evaluations of a final L-BFGS-B refinement of "
                             "each pair's best point (%(default)s; 0 = none)")
    parser.add_argument("--polish-starts", type=int, default=d["polish_starts"],
                        help="distinct starting points polished per pair (%(default)s)")
    parser.add_argument("--polish-maxfev", type=int, default=d["polish_maxfev"],
                        help="evaluations per polish start (%(default)s)")
    parser.add_argument("--uncertainty", default=d["uncertainty"],
                        choices=UNCERTAINTY_METHODS,
                        help="profile: also 90 %% profile-likelihood intervals of every "
                             "parameter (intervals.csv; effective sample size n / tau_int); "
                             "bootstrap: 90 %% moving-block residual-bootstrap intervals "
                             "(intervals.csv); mcmc: "
                             "posterior draws (posterior_<model>.npz, mcmc_diagnostics.csv) "
                             "(default %(default)s)")
    parser.add_argument("--bootstrap-replicates", type=int, default=d["bootstrap_replicates"],
                        help="bootstrap: re-calibrated moving-block replicates per pair "
                             "(%(default)s)")
    parser.add_argument("--mcmc-walkers", type=int, default=d["mcmc_walkers"],
                        help="mcmc: ensemble walkers per pair, even and >= 2 x the "
                             "parameters (%(default)s)")
    parser.add_argument("--mcmc-steps", type=int, default=d["mcmc_steps"],
                        help="mcmc: steps per walker, burn-in included (%(default)s)")
    parser.add_argument("--mcmc-burn", type=int, default=d["mcmc_burn"],
                        help="mcmc: first steps discarded (%(default)s)")
    parser.add_argument("--mcmc-thin", type=int, default=d["mcmc_thin"],
                        help="mcmc: every N-th step after burn-in stored (%(default)s)")
    parser.add_argument("--population-from", default=d["population_from"],
                        choices=POPULATION_SOURCES,
                        help="population_<model>.yaml from the calibrated parameter sets "
                             "(point) or from posterior draws of every pair (posterior; "
                             "needs --uncertainty mcmc) (default %(default)s)")
    parser.add_argument("--profile-points", type=int, default=d["profile_points"],
                        help="profile grid points per continuous parameter (%(default)s)")
    parser.add_argument("--profile-maxfev", type=int, default=d["profile_maxfev"],
                        help="pattern-search evaluations per profile point's "
                             "re-optimisation (%(default)s)")
    parser.add_argument("--profile-finish", type=int, default=d["profile_finish"],
                        help="then lockstep BFGS evaluations per profile point (%(default)s)")
    parser.add_argument("--compare", action="store_true",
                        help="also compare the models (by-driver 5-fold cross-validation, "
                             "driver-bootstrap 95 %% intervals, AIC/BIC, other goodness-of-fit "
                             "measures): comparison.csv and a section of summary.md")
    parser.add_argument("--gamma", default=d["gamma"], choices=GAMMA_MODES,
                        help="IDMTS gamma in {1..gamma-max}, in [1, gamma-max], or fixed: "
                             "held at --gamma-max (the nested variant, e.g. --gamma-max 3)")
    parser.add_argument("--gamma-max", type=float, default=d["gamma_max"],
                        help="upper bound of gamma (Table 2: 4)")
    parser.add_argument("--pairs", default=None,
                        help="pair ids to calibrate, e.g. 0,3,10-20")
    parser.add_argument("--limit", type=int, default=None, help="calibrate the first N pairs")
    parser.add_argument("--filter", default=d["filter"], choices=FILTERS,
                        help="'paper': rows with paper_filter true; 'auto': paper if the "
                             "column exists (default %(default)s)")
    parser.add_argument("--min-initial-dv", type=float, default=None,
                        help="raw NGSIM input: minimum initial |speed difference| (m/s)")
    parser.add_argument("--min-duration", type=float, default=PAPER_MIN_DURATION,
                        help="raw NGSIM input: minimum pair duration (s)")
    parser.add_argument("--workers", type=int, default=d["workers"],
                        help="local worker processes (default %(default)s; 0 = in this "
                             "process)")
    parser.add_argument("--backend", default="local", choices=BACKENDS)
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="Dask scheduler address (tcp://host:port); without it a local "
                             "Dask cluster of --workers processes is started")
    parser.add_argument("--chunk-size", type=int, default=d["chunk_size"],
                        help="pairs per chunk (%(default)s)")
    parser.add_argument("--out", default=d["out"], help="output folder (%(default)s)")
    parser.add_argument("--resume", action="store_true",
                        help="continue an interrupted run in --out")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _fail(msg: str) -> int:
    """Print a one-line error and return exit status 2."""
    print(f"idmts calibrate: error: {msg}", file=sys.stderr)
    return 2


def run_calibrate(args: argparse.Namespace) -> int:
    """Run ``idmts calibrate``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed flags (``configure_calibrate``).

    Returns
    -------
    int
        Exit status: 0; 2 with a one-line message on bad input; 130 when interrupted.
    """
    import os
    import warnings

    from ..calibration.data import DataError
    from ..calibration.run import SINGLE_THREAD_ENV

    for k in SINGLE_THREAD_ENV:
        os.environ.setdefault(k, "1")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            _run(args)
            return 0
    except DataError as exc:
        return _fail(str(exc))
    except (ValueError, FileNotFoundError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        print(f"\nidmts calibrate: interrupted; finished chunks are kept, continue with "
              f"--resume --out {args.out}", file=sys.stderr)
        return 130


def _run(args: argparse.Namespace) -> None:
    """Check the flags, select the pairs and run the calibration."""
    from ..calibration.run import parse_models, run_calibration, select_pairs, settings_from

    if args.pop < 2 or args.iters < 1:
        raise ValueError("--pop must be >= 2 and --iters >= 1")
    if args.chunk_size < 1 or args.workers < 0:
        raise ValueError("--chunk-size must be >= 1 and --workers >= 0")
    if args.gamma_max < 1:
        raise ValueError("--gamma-max must be >= 1")
    if args.population_from == "posterior" and args.uncertainty != "mcmc":
        raise ValueError("--population-from posterior needs --uncertainty mcmc")
    if args.gamma == "fixed" and args.uncertainty != "none":
        raise ValueError("--gamma fixed: --uncertainty is not available (the intervals "
                         "profile gamma over its categories); leave --uncertainty out")
    models = parse_models(args.models)
    if args.compare and len(models) < 2:
        raise ValueError("--compare needs at least two models in --models")
    settings = settings_from(vars(args))
    selection = select_pairs(args.data, args.pairs, args.limit, args.filter, args.min_duration,
                             args.min_initial_dv)
    run_calibration(selection, models, settings, args.out, resume=args.resume,
                    workers=args.workers, backend=args.backend, scheduler=args.scheduler,
                    chunk_size=args.chunk_size, compare=args.compare,
                    population_from=args.population_from, progress=not args.no_progress)
