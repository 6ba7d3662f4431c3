"""``idmts sensitivity`` and ``idmts recovery``: which parameters the calibration can pin down.

``idmts sensitivity`` computes variance-based (Sobol) indices of the calibration objective (gap
RMSE on each pair's calibration part) per parameter over the calibration bounds
(``idmts_env.calibration.uncertainty.sensitivity``) and writes ``indices.csv`` (per pair),
``aggregate.csv`` and ``summary.md`` (over the pairs), ``sobol.png`` and ``run.json``.

``idmts recovery`` runs the synthetic recovery study
(``idmts_env.calibration.uncertainty.recovery``): true parameters drawn across the bounds,
followers simulated behind the real leaders of a pair file, AR(1) gap noise added, calibration
and 90 % profile intervals as for data; it writes ``recovery.csv`` (after every seed),
``summary.csv``, ``summary.md``, ``recovery_<model>.png`` and ``run.json``.

Every file is written atomically; bad input (an unknown parameter, N not a power of 2, a
missing file) ends the command with exit status 2 and a one-line message naming it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from ..calibration.settings import GAMMA_MODES, CalibrationSettings

FILTERS: tuple[str, ...] = ("auto", "paper", "all")
"""Pair selection: ``paper`` the rows with ``paper_filter`` true, ``auto`` paper if the column
exists, ``all`` every pair."""


def _data_flags(parser: argparse.ArgumentParser, limit: int) -> None:
    parser.add_argument("--data", default=None, metavar="CSV",
                        help="pair CSV (gzip or not); default: the bundled NGSIM I-80 sample")
    parser.add_argument("--filter", default="auto", choices=FILTERS,
                        help="'paper': rows with paper_filter true; 'auto': paper if the column "
                             "exists (default %(default)s)")
    parser.add_argument("--pairs", default=None, help="pair ids, e.g. 0,3,10-20")
    parser.add_argument("--limit", type=int, default=limit,
                        help="use the first N pairs (default %(default)s; 0: all)")
    parser.add_argument("--gamma", default="categorical", choices=GAMMA_MODES,
                        help="IDMTS gamma: categorical in {1..gamma-max} (default), continuous, "
                             "or fixed at --gamma-max")
    parser.add_argument("--gamma-max", type=float, default=CalibrationSettings.gamma_max,
                        help="upper bound of gamma (Table 2: 4)")
    parser.add_argument("--out", required=True, help="output folder")


def configure_sensitivity(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``idmts sensitivity``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    _data_flags(parser, limit=25)
    parser.add_argument("--models", default="idm+,idmts",
                        help="comma-separated: idm, idm+, idmts (default %(default)s)")
    parser.add_argument("--n", type=int, default=1024,
                        help="Sobol base sample N, a power of 2 (N (D + 2) evaluations per "
                             "pair; default %(default)s)")
    parser.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                        help="hold a parameter at a value (SI, v0 in m/s); repeatable")
    parser.add_argument("--bound", action="append", default=[], metavar="NAME=LO:HI",
                        help="sample a parameter within these bounds instead of Table 2's")
    parser.add_argument("--transform", default="none", choices=("none", "log"),
                        help="analyse the gap RMSE or its logarithm (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the sample and the bootstrap (%(default)s)")
    parser.add_argument("--resamples", type=int, default=1000,
                        help="bootstrap resamples of the intervals (default %(default)s)")


def configure_recovery(parser: argparse.ArgumentParser) -> None:
    """Add the flags of ``idmts recovery``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    d = CalibrationSettings()
    _data_flags(parser, limit=20)
    parser.add_argument("--models", default="idmts",
                        help="comma-separated: idm, idm+, idmts (default %(default)s)")
    parser.add_argument("--seeds", default="0",
                        help="replicates: seeds such as 0,1,2 or 0-4 (default %(default)s)")
    parser.add_argument("--noise-sd", type=float, default=0.3,
                        help="gap noise standard deviation (m; default %(default)s)")
    parser.add_argument("--noise-r1", type=float, default=0.9,
                        help="gap noise lag-1 correlation in [0, 1) (default %(default)s)")
    parser.add_argument("--noise-process", default="ar1", choices=("ar1", "smooth", "residuals"),
                        help="gap noise: ar1; smooth (integrated OU speed error with "
                             "feedback, like real residuals); residuals (the real misfit of "
                             "IDM+ calibrated on each leader's pair; --noise-sd unused) "
                             "(default %(default)s)")
    parser.add_argument("--noise-tau", type=float, default=1.5,
                        help="time constant of the smooth noise (s; default %(default)s)")
    parser.add_argument("--pop", type=int, default=d.pop, help="WOA population (%(default)s)")
    parser.add_argument("--iters", type=int, default=d.iters,
                        help="WOA iterations (%(default)s)")
    parser.add_argument("--intervals", default="profile", choices=("profile", "bootstrap"),
                        help="profile-likelihood or moving-block bootstrap intervals "
                             "(default %(default)s)")
    parser.add_argument("--bootstrap-replicates", type=int, default=d.bootstrap_replicates,
                        help="bootstrap replicates per pair (%(default)s)")
    parser.add_argument("--profile-points", type=int, default=d.profile_points,
                        help="profile grid points per parameter (%(default)s)")
    parser.add_argument("--profile-maxfev", type=int, default=d.profile_maxfev,
                        help="pattern-search evaluations per profile point (%(default)s)")
    parser.add_argument("--profile-finish", type=int, default=d.profile_finish,
                        help="lockstep BFGS evaluations per profile point (%(default)s)")


def _fail(cmd: str, msg: str) -> int:
    print(f"idmts {cmd}: error: {msg}", file=sys.stderr)
    return 2


def _models(text: str) -> list[str]:
    from ..models import MODEL_NAMES, model_name

    out = []
    for m in (x.strip() for x in text.split(",")):
        if not m:
            continue
        if m.lower() not in MODEL_NAMES:
            raise ValueError(f"--models: unknown model {m!r}; use {', '.join(MODEL_NAMES)}")
        out.append(model_name(m))
    if not out:
        raise ValueError(f"--models: give at least one of {', '.join(MODEL_NAMES)}")
    return list(dict.fromkeys(out))


def _ints(text: str, flag: str) -> list[int]:
    out: list[int] = []
    for part in (x.strip() for x in text.split(",")):
        if not part:
            continue
        try:
            if "-" in part[1:]:
                a, b = part.split("-", 1)
                out += list(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise ValueError(f"{flag}: cannot read {part!r}; use e.g. 0,1,2 or 0-4") from None
    if not out:
        raise ValueError(f"{flag}: give at least one value")
    return out


def _pairs(text: str | None) -> list[int | str] | None:
    if text is None:
        return None
    out: list[int | str] = []
    for part in (x.strip() for x in text.split(",")):
        if part and not part.lstrip("-").replace("-", "").isdigit():
            out.append(part)                       # a named pair
        elif part:
            out += _ints(part, "--pairs")
    return out


def _load(args: argparse.Namespace):
    import pandas as pd

    from ..calibration.data import SAMPLE_PATH, load_pairs

    path = Path(args.data) if args.data else SAMPLE_PATH
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    flt = args.filter
    if flt == "auto":
        flt = "paper" if "paper_filter" in pd.read_csv(path, nrows=0).columns else "all"
    if args.limit is not None and args.limit < 0:
        raise ValueError(f"--limit must be >= 0, got {args.limit}")
    batch = load_pairs(path, paper_filter=flt == "paper", pairs=_pairs(args.pairs))
    if args.limit:
        batch = batch.subset(slice(0, int(args.limit)))
    return batch, path, ("paper_filter pairs" if flt == "paper" else "all pairs")


def _assignments(items: list[str], flag: str, ranged: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for it in items:
        name, sep, val = it.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"{flag}: expected NAME={'LO:HI' if ranged else 'VALUE'}, "
                             f"got {it!r}")
        try:
            if ranged:
                lo, sep2, hi = val.partition(":")
                if not sep2:
                    raise ValueError
                out[name.strip()] = (float(lo), float(hi))
            else:
                out[name.strip()] = float(val)
        except ValueError:
            raise ValueError(f"{flag}: cannot read {it!r}; expected NAME="
                             f"{'LO:HI' if ranged else 'VALUE'} with numbers") from None
    return out


def _versions() -> dict[str, str]:
    import importlib.metadata as md
    import platform

    out = {"python": platform.python_version()}
    for p in ("numpy", "numba", "scipy", "SALib", "pandas"):
        try:
            out[p] = md.version(p)
        except md.PackageNotFoundError:  # pragma: no cover
            out[p] = "?"
    return out


def _run_guarded(cmd: str, fn: Any, args: argparse.Namespace) -> int:
    from ..calibration.data import DataError

    try:
        return fn(args)
    except (DataError, ValueError, FileNotFoundError) as exc:
        return _fail(cmd, str(exc))


def run_sensitivity(args: argparse.Namespace) -> int:
    """Run ``idmts sensitivity``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed flags (``configure_sensitivity``).

    Returns
    -------
    int
        Exit status: 0; 2 with a one-line message on bad input.
    """
    return _run_guarded("sensitivity", _sensitivity, args)


def _sensitivity(args: argparse.Namespace) -> int:
    import pandas as pd

    from ..calibration.report import write_atomic
    from ..calibration.uncertainty.sensitivity import (
        _check_n,
        aggregate,
        aggregate_markdown,
        objective_sobol,
        parameter_space,
        plot_indices,
    )

    _check_n(args.n)
    if args.resamples < 2:
        raise ValueError(f"--resamples must be >= 2, got {args.resamples}")
    models = _models(args.models)
    fixed = _assignments(args.fix, "--fix", ranged=False)
    bounds = _assignments(args.bound, "--bound", ranged=True)
    s = CalibrationSettings(gamma=args.gamma, gamma_max=args.gamma_max)
    for m in models:                       # checks the names before loading any data
        parameter_space(m, {k: v for k, v in fixed.items() if k in _fields(m)},
                        {k: v for k, v in bounds.items() if k in _fields(m)}, s)
    every = set().union(*(_fields(m) for m in models))
    unknown = sorted((set(fixed) | set(bounds)) - every)
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for {', '.join(models)}; the "
                         f"parameters are {', '.join(sorted(every))}")
    batch, path, used = _load(args)
    out = Path(args.out)
    t0 = time.perf_counter()
    frames = []
    for m in models:
        frames.append(objective_sobol(
            batch, m, args.n, fixed={k: v for k, v in fixed.items() if k in _fields(m)},
            bounds={k: v for k, v in bounds.items() if k in _fields(m)}, settings=s,
            transform=args.transform, seed=args.seed, num_resamples=args.resamples))
    wall = time.perf_counter() - t0
    ind = pd.concat(frames, ignore_index=True)
    agg = aggregate(ind)
    table = aggregate_markdown(agg)
    write_atomic(out / "indices.csv", ind.to_csv(index=False))
    write_atomic(out / "aggregate.csv", agg.to_csv(index=False))
    what = "gap RMSE" if args.transform == "none" else "log gap RMSE"
    head = (f"# Sobol indices of the calibration objective: {path.name}\n\n"
            f"{len(batch)} pairs ({used}); objective: {what} on each pair's first "
            f"{100 * s.cal_fraction:.0f} %; N = {args.n} (N (D + 2) evaluations per pair and "
            f"model), seed {args.seed}; wall time {wall:.1f} s.\n"
            f"Fixed: {fixed or 'none'}; bounds replaced: {bounds or 'none (Table 2)'}; gamma "
            f"{args.gamma} up to {args.gamma_max:g}.\n\n"
            "Means over the pairs with Student-t 95 % intervals over the pairs.\n\n")
    write_atomic(out / "summary.md", head + table + "\n")
    plot_indices(ind, out / "sobol.png", title=f"{path.name}: {len(batch)} pairs, N={args.n}, "
                 f"{what}")
    write_atomic(out / "run.json", json.dumps(
        {"command": "sensitivity", "data": str(path), "selection": used, "pairs": len(batch),
         "models": models, "n": args.n, "fixed": fixed, "bounds": bounds,
         "transform": args.transform, "seed": args.seed, "resamples": args.resamples,
         "gamma": args.gamma, "gamma_max": args.gamma_max, "wall_s": round(wall, 2),
         "versions": _versions()}, indent=1) + "\n")
    print(table)
    print(f"wrote {out}/indices.csv, aggregate.csv, summary.md, sobol.png ({wall:.1f} s)")
    return 0


def _fields(model: str) -> tuple[str, ...]:
    from ..calibration.pipeline import model_fields

    return model_fields(model)


def run_recovery(args: argparse.Namespace) -> int:
    """Run ``idmts recovery``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed flags (``configure_recovery``).

    Returns
    -------
    int
        Exit status: 0; 2 with a one-line message on bad input.
    """
    return _run_guarded("recovery", _recovery, args)


def _recovery(args: argparse.Namespace) -> int:
    import numpy as np
    import pandas as pd

    from ..calibration.report import write_atomic
    from ..calibration.settings import auto_islands
    from ..calibration.uncertainty.recovery import (
        gap_noise,
        plot_recovery,
        recovery_study,
        summarize,
        summary_markdown,
    )

    models = _models(args.models)
    seeds = _ints(args.seeds, "--seeds")
    gap_noise(np.random.default_rng(0), (1, 2), args.noise_sd, args.noise_r1,
              args.noise_process, args.noise_tau)   # checks them
    if args.pop < 2 or args.iters < 1:
        raise ValueError("--pop must be >= 2 and --iters >= 1")
    if args.gamma == "fixed":
        raise ValueError("--gamma fixed: the profile intervals need gamma categorical or "
                         "continuous")
    s = CalibrationSettings(pop=args.pop, iters=args.iters, islands=auto_islands(args.pop),
                            gamma=args.gamma, gamma_max=args.gamma_max,
                            profile_points=args.profile_points,
                            profile_maxfev=args.profile_maxfev,
                            profile_finish=args.profile_finish,
                            bootstrap_replicates=args.bootstrap_replicates)
    if args.bootstrap_replicates < 2:
        raise ValueError("--bootstrap-replicates must be >= 2")
    batch, path, used = _load(args)
    out = Path(args.out)
    frames: list[pd.DataFrame] = []
    t0 = time.perf_counter()
    for m in models:
        for sd in seeds:
            t1 = time.perf_counter()
            frames.append(recovery_study(batch, m, args.noise_sd, args.noise_r1, s,
                                         seed=sd, process=args.noise_process,
                                         tau=args.noise_tau, intervals=args.intervals))
            write_atomic(out / "recovery.csv", pd.concat(frames).to_csv(index=False))
            print(f"{m} seed {sd}: {len(batch)} pairs in "
                  f"{time.perf_counter() - t1:.1f} s", file=sys.stderr)
    wall = time.perf_counter() - t0
    rows = pd.concat(frames, ignore_index=True)
    summ = summarize(rows)
    table = summary_markdown(summ)
    write_atomic(out / "summary.csv", summ.to_csv(index=False))
    sw = rows.drop_duplicates(["seed", "pair_id", "model"])
    noise = {"ar1": f"AR(1) gap noise sd {args.noise_sd:g} m, r1 {args.noise_r1:g}",
             "smooth": f"smooth gap noise (OU speed error integrated with feedback) sd "
                       f"{args.noise_sd:g} m, tau {args.noise_tau:g} s",
             "residuals": "gap errors: the real residuals of IDM+ calibrated on each "
                          "leader's pair"}[args.noise_process]
    head = (f"# Synthetic recovery behind real leaders: {path.name}\n\n"
            f"{len(batch)} leaders ({used}) x {len(seeds)} seed(s); truths uniform over the "
            f"Table 2 bounds (gamma {args.gamma} up to {args.gamma_max:g}); {noise}; "
            f"calibration pop {args.pop} x "
            f"{args.iters}, "
            + (f"90 % profile intervals ({args.profile_points} points)"
               if args.intervals == "profile" else
               f"90 % moving-block bootstrap intervals ({args.bootstrap_replicates} replicates)")
            + "; wall time "
            f"{wall:.1f} s.\n"
            f"True trajectories that switch between CFR and BAR: "
            f"{100 * sw['switches'].mean():.0f} %; mean parameter draws per pair (collisions "
            f"redrawn): {sw['draws'].mean():.2f}.\n\n")
    write_atomic(out / "summary.md", head + table + "\n")
    for m in models:
        plot_recovery(rows[rows["model"] == m], out / f"recovery_{m.replace('+', 'plus')}.png",
                      s, title=f"{m.upper()}: {len(batch)} leaders x {len(seeds)} seeds, noise "
                      f"sd {args.noise_sd:g} m, r1 {args.noise_r1:g}")
    write_atomic(out / "run.json", json.dumps(
        {"command": "recovery", "data": str(path), "selection": used, "pairs": len(batch),
         "models": models, "seeds": seeds,
         "noise_sd": args.noise_sd, "noise_r1": args.noise_r1, "settings": s.to_dict(),
         "wall_s": round(wall, 2), "versions": _versions()}, indent=1) + "\n")
    print(table)
    print(f"wrote {out}/recovery.csv, summary.csv, summary.md, figures ({wall:.1f} s)")
    return 0
