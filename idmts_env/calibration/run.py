"""Run a calibration into a folder: chunks, resume, local or Dask workers, the output files.

Pairs are calibrated in chunks; each finished chunk is written at once (``<out>/chunks/``), so
an interrupted run loses at most the chunks in progress and a resumed run continues with the
pairs still missing. Chunks run in this process, in local worker processes or on a Dask
cluster; every pair's random stream comes from (seed, pair_id, model), so all three give the
same numbers. Output: ``params.csv`` (columns ``idmts_env.calibration.pipeline.RESULT_COLUMNS``,
described in the data README ``data/README.md``), ``summary.md``, ``population_<model>.yaml``,
each written atomically. ``idmts calibrate`` (``idmts_env.commands.calibrate``) is this
module's command line.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .settings import CalibrationSettings, auto_islands, config_defaults

if TYPE_CHECKING:
    import numpy as np
    import pandas as pd

    from .data import PairBatch

UNCERTAINTY_METHODS: tuple[str, ...] = ("none", "profile", "bootstrap", "mcmc")
"""Values of ``uncertainty``: profile or moving-block bootstrap intervals
(``idmts_env.calibration.uncertainty.intervals``) or posterior draws
(``idmts_env.calibration.uncertainty.posterior``)."""

POPULATION_SOURCES: tuple[str, ...] = ("point", "posterior")
"""Values of ``population_from``: the calibrated parameter sets or posterior draws."""

FILTERS: tuple[str, ...] = ("auto", "paper", "all")
"""Pair selections of ``select_pairs``: rows with ``paper_filter`` true, all rows, or paper
when the column exists."""

BACKENDS: tuple[str, ...] = ("local", "dask")
"""Where chunks run."""

SINGLE_THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Set to 1 for the worker processes: the polish calls BLAS on tiny arrays, and multithreaded
BLAS makes that several times slower."""

MANIFEST_KEYS = ("data", "selection", "pairs", "limit")
"""Entries of ``run.json`` beside the settings that a resumed run compares."""

Task = tuple[str, "np.ndarray"]
"""One chunk of work: a model name and the positions of its pairs in the batch."""


@dataclass(frozen=True)
class PairSelection:
    """The pairs of a run and how they were chosen (stored in ``run.json``).

    Attributes
    ----------
    batch : PairBatch
        The pairs.
    path : pathlib.Path
        The data file.
    used : str
        How the pairs were selected (``"paper_filter pairs"``, ``"all pairs"``,
        ``"raw NGSIM extraction"``).
    pairs : str or None
        The pair ids asked for, as given (``"0,3,10-20"``).
    limit : int or None
        Only the first ``limit`` pairs.
    """

    batch: PairBatch
    path: Path
    used: str
    pairs: str | None = None
    limit: int | None = None


def parse_pairs(text: str | None) -> list[int | str] | None:
    """Pair ids written as ``0,3,10-20`` (or names such as ``jiang_101``).

    Parameters
    ----------
    text : str or None
        Comma-separated ids and ranges.

    Returns
    -------
    list of int or str, or None
        The ids; None when ``text`` is None.
    """
    if text is None:
        return None
    out: list[int | str] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if not part.lstrip("-").replace("-", "").isdigit():
            out.append(part)                       # a named pair
            continue
        try:
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if not part.startswith("-") else (part, "")
                out += list(range(int(lo), int(hi) + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise ValueError(f"--pairs: cannot read {part!r}; use ids like 0,3,10-20") from None
    return out

def parse_models(text: str) -> list[str]:
    """Canonical model names of a comma-separated list, without repeats.

    Parameters
    ----------
    text : str
        Names such as ``"idm+,idmts"``.

    Returns
    -------
    list of str
    """
    from ..models import MODEL_NAMES, model_name

    out = [model_name(m.strip()) for m in text.split(",") if m.strip()]
    if not out:
        raise ValueError(f"--models: give at least one of {', '.join(MODEL_NAMES)}")
    return list(dict.fromkeys(out))


def settings_from(options: Mapping[str, Any]) -> CalibrationSettings:
    """The settings of a run from the options of ``idmts calibrate`` (underscored names).

    Options left out take ``config_defaults()``; ``islands`` None adapts to ``pop``
    (``auto_islands``); the restarts and the finish belong to the pattern polish and are 0
    with another polish.

    Parameters
    ----------
    options : mapping of str to Any
        Option values, e.g. ``{"pop": 20, "iters": 10}``.

    Returns
    -------
    CalibrationSettings

    Raises
    ------
    ValueError
        For an option out of range, named by its flag.
    """
    d = config_defaults()
    o = {**d, "islands": None, **options}
    if o["bootstrap_replicates"] < 2:
        raise ValueError("--bootstrap-replicates must be >= 2")
    if o["profile_points"] < 3 or o["profile_maxfev"] < 1 or o["profile_finish"] < 0:
        raise ValueError("--profile-points must be >= 3, --profile-maxfev >= 1 and "
                         "--profile-finish >= 0")
    if o["polish_kicks"] < 0 or o["kick_size"] <= 0:
        raise ValueError("--polish-kicks must be >= 0 and --kick-size > 0")
    if o["islands"] is None:
        islands = auto_islands(o["pop"], int(d["islands"]))
    elif o["islands"] < 1 or o["pop"] % o["islands"] or o["pop"] // o["islands"] < 2:
        raise ValueError(f"--islands {o['islands']} does not fit --pop {o['pop']}: the "
                         "population must be a multiple of the islands with >= 2 whales per "
                         "island (leave --islands out to adapt it to --pop)")
    else:
        islands = o["islands"]
    pattern = o["polish_method"] == "pattern"  # kicks and the finish belong to the pattern polish
    return CalibrationSettings(
        pop=o["pop"], iters=o["iters"], seed=o["seed"], method=o["method"], gamma=o["gamma"],
        gamma_max=o["gamma_max"], cal_fraction=float(d["cal_fraction"]),
        polish_method=o["polish_method"], polish_maxfev=o["polish_maxfev"],
        polish_starts=o["polish_starts"], islands=islands, greedy=bool(o["greedy"]),
        polish_kicks=o["polish_kicks"] if pattern else 0, kick_size=o["kick_size"],
        polish_finish=o["polish_finish"] if pattern else 0, uncertainty=o["uncertainty"],
        profile_points=o["profile_points"], profile_maxfev=o["profile_maxfev"],
        profile_finish=o["profile_finish"], mcmc_walkers=o["mcmc_walkers"],
        mcmc_steps=o["mcmc_steps"], mcmc_burn=o["mcmc_burn"], mcmc_thin=o["mcmc_thin"],
        bootstrap_replicates=o["bootstrap_replicates"])


def select_pairs(data: str | Path | None = None, pairs: str | None = None,
                 limit: int | None = None, filter: str = "auto", min_duration: float = 60.0,
                 min_initial_dv: float | None = None) -> PairSelection:
    """The pairs to calibrate.

    Parameters
    ----------
    data : str, pathlib.Path or None
        A pair CSV (gzip or not) or a raw NGSIM trajectory file; None: the bundled sample.
    pairs : str or None
        Pair ids (``parse_pairs``); None: all.
    limit : int or None
        Only the first ``limit`` pairs.
    filter : str
        One of ``FILTERS``.
    min_duration : float
        Raw NGSIM input: minimum pair duration (s).
    min_initial_dv : float or None
        Raw NGSIM input: minimum initial |speed difference| (m/s).

    Returns
    -------
    PairSelection

    Raises
    ------
    FileNotFoundError
        When ``data`` does not exist.
    """
    import pandas as pd

    from .data import SAMPLE_PATH, is_ngsim_raw, load_ngsim_pairs, load_pairs

    ids = parse_pairs(pairs)
    path = Path(data) if data else SAMPLE_PATH
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if is_ngsim_raw(path):
        batch = load_ngsim_pairs(path, min_duration=min_duration,
                                 min_initial_dv=min_initial_dv)
        if ids is not None:
            batch = batch.select(ids)
        used = "raw NGSIM extraction"
    else:
        flt = filter
        if flt == "auto":
            cols = pd.read_csv(path, nrows=0).columns
            flt = "paper" if "paper_filter" in cols else "all"
        batch = load_pairs(path, paper_filter=flt == "paper", pairs=ids)
        used = "paper_filter pairs" if flt == "paper" else "all pairs"
    if limit is not None:
        batch = batch.subset(slice(0, int(limit)))
    return PairSelection(batch, path, used, pairs, limit)



def _resume(out: Path, manifest: dict[str, Any], resume: bool, text_ids: bool = False
            ) -> tuple[list[pd.DataFrame], list[pd.DataFrame]]:
    """Prepare the output folder; with ``resume``, the rows of the chunks already written.

    A new run empties ``<out>/chunks`` and writes ``run.json``; resuming checks that
    ``run.json`` describes the same data and settings (ValueError otherwise). Returns the
    finished rows of ``params.csv`` and of ``intervals.csv``.
    """
    import pandas as pd

    from .report import write_atomic

    chunk_dir = out / "chunks"
    done_rows: list[pd.DataFrame] = []
    done_iv: list[pd.DataFrame] = []
    if resume and (out / "run.json").exists():
        old = json.loads((out / "run.json").read_text())
        diff = [k for k in MANIFEST_KEYS if old.get(k) != manifest[k]]
        diff += [k for k, v in manifest["settings"].items() if old["settings"].get(k) != v]
        if diff:
            raise ValueError(f"--resume: {out} holds a run with other settings ({diff}); use "
                             "the same flags or another --out")
        dtype = {"pair_id": str} if text_ids else None
        for f in sorted(chunk_dir.glob("chunk-*.csv")):
            done_rows.append(pd.read_csv(f, dtype=dtype))
        for f in sorted(chunk_dir.glob("intervals-*.csv")):
            done_iv.append(pd.read_csv(f, dtype={**(dtype or {}), "categories": str}
                                       ).fillna({"categories": ""}))
    else:
        chunk_dir.mkdir(parents=True, exist_ok=True)
        for f in [*chunk_dir.glob("chunk-*.csv"), *chunk_dir.glob("intervals-*.csv"),
                  *chunk_dir.glob("posterior-*.npz")]:
            f.unlink()
        write_atomic(out / "run.json", json.dumps(manifest, indent=1))
    chunk_dir.mkdir(parents=True, exist_ok=True)
    return done_rows, done_iv


def _done_pairs(done_rows: list[pd.DataFrame], wanted: set[tuple[int | str, str]],
                text_ids: bool = False) -> set[tuple[int | str, str]]:
    """The (pair id, model) of the finished rows that this run wants."""
    from .data import pair_key

    done = set()
    for d in done_rows:
        done |= {(pair_key(p, text_ids), str(m))
                 for p, m in zip(d["pair_id"], d["model"], strict=True)}
    return done & wanted


def _chunks(batch: PairBatch, done: set[tuple[int | str, str]], models: list[str], size: int
            ) -> list[Task]:
    """Chunks of at most ``size`` pairs still to do, heavier models first."""
    import numpy as np

    from ..models import model_id

    tasks = []
    # heavier models first (IDMTS, IDM+, IDM), so that parallel workers finish together
    for m in sorted(models, key=model_id, reverse=True):
        todo = np.array([i for i, p in enumerate(batch.keys()) if (p, m) not in done],
                        dtype=np.int64)
        for k in range(0, len(todo), size):
            tasks.append((m, todo[k:k + size]))
    return tasks


class _ChunkSink:
    """Writes each finished chunk, collects its rows and updates the progress bar."""

    def __init__(self, batch: PairBatch, chunk_dir: Path, results: list[pd.DataFrame],
                 bar: Any, intervals: list[pd.DataFrame] | None = None,
                 posteriors: list[Any] | None = None):
        self.batch, self.chunk_dir, self.results, self.bar = batch, chunk_dir, results, bar
        self.intervals = [] if intervals is None else intervals
        self.posteriors = [] if posteriors is None else posteriors
        self.best: dict[str, float] = {}

    def __call__(self, model: str, idx: np.ndarray,
                 out: tuple[pd.DataFrame, pd.DataFrame | None]) -> None:
        """Record the rows and intervals ``out`` of the chunk of ``model`` with pairs
        ``idx`` (the intervals first: a chunk's params file implies its intervals)."""
        import numpy as np

        from .report import write_atomic

        df, iv, *more = out
        post = more[0] if more else None
        first = "".join(c if c.isalnum() or c in "_." else "_"
                        for c in str(self.batch.keys()[int(idx[0])]))
        name = f"{model.replace('+', 'plus')}-{first}-{len(idx)}.csv"
        if iv is not None:
            write_atomic(self.chunk_dir / f"intervals-{name}", iv.to_csv(index=False))
            self.intervals.append(iv)
        if post is not None:
            from .uncertainty.posterior import save_posterior

            save_posterior(self.chunk_dir / f"posterior-{name[:-4]}.npz", post)
            self.posteriors.append(post)
        write_atomic(self.chunk_dir / f"chunk-{name}", df.to_csv(index=False))
        self.results.append(df)
        self.best[model] = min(self.best.get(model, np.inf), float(df["rmse_cal"].min()))
        self.bar.update(len(idx))
        self.bar.set_postfix_str(", ".join(f"{m} best {v:.2f} m" for m, v in self.best.items()))


def _execute(backend: str, workers: int, scheduler: str | None, batch: PairBatch,
             tasks: list[Task], settings: CalibrationSettings, finish: _ChunkSink) -> None:
    """Run the chunks on the chosen backend, calling ``finish`` as each ends."""
    from .uncertainty.posterior import calibrate_chunk_uncertainty as calibrate_chunk

    sdict = settings.to_dict()
    if backend == "dask":
        _run_dask(scheduler, workers, batch, tasks, sdict, finish)
    elif workers >= 1 and tasks:
        # worker processes start with single-threaded BLAS (SINGLE_THREAD_ENV)
        _run_processes(min(workers, len(tasks)), batch, tasks, sdict, finish)
    else:
        for m, idx in tasks:
            finish(m, idx, calibrate_chunk(batch.subset(idx), m, sdict))


def _collect(results: list[pd.DataFrame], batch: PairBatch, models: list[str],
             wanted: set[tuple[int | str, str]]) -> pd.DataFrame:
    """The rows of ``params.csv``: one per wanted pair and model, by model then pair order."""
    import pandas as pd

    from .pipeline import RESULT_COLUMNS

    params = pd.concat(results, ignore_index=True) if results else pd.DataFrame(
        columns=list(RESULT_COLUMNS))
    from .data import pair_key

    text = batch.text_ids
    params = params.assign(pair_id=[pair_key(p, text) for p in params["pair_id"]])
    params = params.drop_duplicates(["pair_id", "model"], keep="last")
    order = {p: i for i, p in enumerate(batch.keys())}
    params = params[[(p, m) in wanted for p, m in zip(params["pair_id"], params["model"],
                                                      strict=True)]]
    params = params.assign(_m=params["model"].map({m: i for i, m in enumerate(models)}),
                           _p=params["pair_id"].map(order)).sort_values(["_m", "_p"])
    return params[list(RESULT_COLUMNS)].reset_index(drop=True)


def _collect_intervals(intervals: list[pd.DataFrame], batch: PairBatch, models: list[str],
                       wanted: set[tuple[int | str, str]]) -> pd.DataFrame:
    """The rows of ``intervals.csv``: by model, pair and parameter order."""
    import pandas as pd

    from .data import pair_key
    from .pipeline import model_fields
    from .uncertainty.intervals import INTERVAL_COLUMNS

    if not intervals:
        return pd.DataFrame(columns=list(INTERVAL_COLUMNS))
    iv = pd.concat(intervals, ignore_index=True)
    text = batch.text_ids
    iv = iv.assign(pair_id=[pair_key(p, text) for p in iv["pair_id"]])
    iv = iv.drop_duplicates(["pair_id", "model", "param"], keep="last")
    iv = iv[[(p, m) in wanted for p, m in zip(iv["pair_id"], iv["model"], strict=True)]]
    order = {p: i for i, p in enumerate(batch.keys())}
    iv = iv.assign(_m=iv["model"].map({m: i for i, m in enumerate(models)}),
                   _p=iv["pair_id"].map(order),
                   _f=[model_fields(m).index(f) for m, f in zip(iv["model"], iv["param"],
                                                                 strict=True)])
    iv = iv.sort_values(["_m", "_p", "_f"])
    return iv[list(INTERVAL_COLUMNS)].reset_index(drop=True)


def run_calibration(selection: PairSelection, models: Sequence[str],
                    settings: CalibrationSettings, out: str | Path, *, resume: bool = False,
                    workers: int = 1, backend: str = "local", scheduler: str | None = None,
                    chunk_size: int = 8, compare: bool = False, population_from: str = "point",
                    progress: bool = True) -> list[Path]:
    """Calibrate ``models`` on the selected pairs and write the results into ``out``.

    Parameters
    ----------
    selection : PairSelection
        The pairs (``select_pairs``).
    models : sequence of str
        Model names (``parse_models``).
    settings : CalibrationSettings
        What the run computes (``settings_from``).
    out : str or pathlib.Path
        Output folder.
    resume : bool
        Continue the run in ``out`` (same data and settings) with the pairs still missing.
    workers : int
        Local worker processes (0: this process), or the local Dask cluster's workers.
    backend : str
        One of ``BACKENDS``.
    scheduler : str or None
        Dask scheduler address; None starts a local cluster.
    chunk_size : int
        Pairs per chunk.
    compare : bool
        Also compare the models (``comparison.csv`` and a section of ``summary.md``).
    population_from : str
        One of ``POPULATION_SOURCES``.
    progress : bool
        Show a progress bar (stderr).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        For settings that do not fit together, or a resumed run with other settings.
    """
    from tqdm.auto import tqdm

    from ..models import IDM, model_id
    from .report import write_atomic

    models = list(models)
    if population_from == "posterior" and settings.uncertainty != "mcmc":
        raise ValueError("--population-from posterior needs --uncertainty mcmc")
    if compare and len(models) < 2:
        raise ValueError("--compare needs at least two models in --models")
    if settings.uncertainty == "mcmc":
        from .uncertainty.posterior import check_mcmc_settings

        check_mcmc_settings(settings, models)
    batch, path, used = selection.batch, selection.path, selection.used
    out = Path(out)
    manifest = {"data": str(path.resolve()), "selection": used, "pairs": selection.pairs,
                "limit": selection.limit, "settings": settings.to_dict()}
    done_rows, done_iv = _resume(out, manifest, resume, batch.text_ids)
    wanted = {(p, m) for p in batch.keys() for m in models}
    done = _done_pairs(done_rows, wanted, batch.text_ids)
    tasks = _chunks(batch, done, models, chunk_size)
    n_total = len(wanted)
    print(f"calibrating {len(batch)} pairs ({used}) of {path.name} with "
          f"{', '.join(m.upper() for m in models)}: {settings.method}, pop {settings.pop} x "
          f"{settings.iters} iterations; {len(done)} of {n_total} pair-models done"
          + (" (resumed)" if done else ""), flush=True)
    t0 = time.perf_counter()
    results, intervals = list(done_rows), list(done_iv)
    posteriors: list[Any] = []
    if settings.uncertainty == "mcmc" and done:
        from .uncertainty.posterior import load_posterior

        posteriors = [load_posterior(f) for f in sorted((out / "chunks").glob("posterior-*.npz"))]
    bar = tqdm(total=n_total, initial=len(done), unit="pair", disable=not progress,
               dynamic_ncols=True, file=sys.stderr)
    try:
        _execute(backend, workers, scheduler, batch, tasks, settings,
                 _ChunkSink(batch, out / "chunks", results, bar, intervals, posteriors))
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    params = _collect(results, batch, models, wanted)
    write_atomic(out / "params.csv", params.to_csv(index=False, float_format="%.6g"))
    text = summary_text(batch, params, models, settings, path, used, wall)
    written = [out / "params.csv", out / "summary.md"]
    with_intervals = settings.uncertainty in ("profile", "bootstrap")
    if with_intervals:
        from .uncertainty.intervals import identifiability_markdown

        iv = _collect_intervals(intervals, batch, models, wanted)
        write_atomic(out / "intervals.csv", iv.to_csv(index=False, float_format="%.6g"))
        written.append(out / "intervals.csv")
        how = ("the profile deviance, with the effective sample size n / tau_int of the pair's "
               "residuals, rises above 2.706 on both sides of the estimate within the bounds"
               if settings.uncertainty == "profile" else
               f"the 5-95 % range of {settings.bootstrap_replicates} moving-block "
               "residual-bootstrap re-calibrations stays off both bounds")
        title = ("Profile-likelihood intervals (90 %)" if settings.uncertainty == "profile"
                 else "Moving-block bootstrap intervals (90 %)")
        text = text.replace("\n## Notes", f"\n## {title}\n\n"
                            f"Share of pairs where each parameter is identified ({how}), at a "
                            "bound, and the median interval width; per pair in intervals.csv "
                            "(low_n_eff: pairs with n_eff < 10, whose intervals rest on very "
                            "few independent errors)."
                            "\n\n" + identifiability_markdown(iv, settings.gamma_max)
                            + "\n\n## Notes", 1)
    if settings.uncertainty == "mcmc":
        from .uncertainty.posterior import write_posterior_outputs

        files, section = write_posterior_outputs(out, posteriors, batch, models)
        written += files
        text = text.replace("\n## Notes", "\n" + section + "\n\n## Notes", 1)
    if compare:
        from .comparison import comparison_section, runs_from_params

        runs = runs_from_params(params, models, settings)
        if len(runs) < 2:
            raise ValueError("--compare needs at least two models in --models")
        _, table, md = comparison_section(batch, runs, settings)
        write_atomic(out / "comparison.csv", table.to_csv(index=False, float_format="%.6g"))
        written.append(out / "comparison.csv")
        text = text.replace("\n## Notes", "\n## Model comparison\n\n" + md + "\n\n## Notes", 1)
    write_atomic(out / "summary.md", text)
    if population_from == "posterior":
        from .uncertainty.posterior import write_posterior_populations

        write_posterior_populations(out, posteriors, batch, models, settings, path, used)
    else:
        write_populations(out, params, models, settings, path, used,
                          iv if with_intervals else None)
    print(text.split("\n## Notes")[0])
    print(f"wrote {', '.join(str(w) for w in written)} and "
          + ", ".join(str(out / f"population_{m}.yaml") for m in models if model_id(m) != IDM))
    return written + [out / f"population_{m}.yaml" for m in models
                      if model_id(m) != IDM]


def _run_processes(workers: int, batch: PairBatch, tasks: list[Task], sdict: dict[str, Any],
                   finish: Callable[[str, np.ndarray, pd.DataFrame], None]) -> None:
    """Calibrate the chunks in local worker processes, calling ``finish`` as each ends."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from .uncertainty.posterior import calibrate_chunk_uncertainty as calibrate_chunk

    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["idmts_env.calibration.uncertainty.posterior"])
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = {ex.submit(calibrate_chunk, batch.subset(idx), m, sdict): (m, idx)
                for m, idx in tasks}
        try:
            for fut in as_completed(futs):
                m, idx = futs[fut]
                finish(m, idx, fut.result())
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _run_dask(scheduler: str | None, workers: int, batch: PairBatch, tasks: list[Task],
              sdict: dict[str, Any], finish: Callable[[str, np.ndarray, pd.DataFrame], None]
              ) -> None:
    """Calibrate the chunks on a Dask cluster (``--scheduler``, else a local one)."""
    from ..parallel import dask_client
    from .uncertainty.posterior import calibrate_chunk_uncertainty as calibrate_chunk

    with dask_client(scheduler, workers) as client:
        from distributed import as_completed

        futs, flist = {}, []
        for m, idx in tasks:
            f = client.submit(calibrate_chunk, batch.subset(idx), m, sdict, pure=False)
            futs[f.key] = (m, idx)
            flist.append(f)
        for fut in as_completed(flist):
            m, idx = futs[fut.key]
            finish(m, idx, fut.result())


def summary_text(batch: PairBatch, params: pd.DataFrame, models: list[str],
                 settings: CalibrationSettings, path: Path, used: str, wall: float) -> str:
    """The text of ``summary.md``.

    Parameters
    ----------
    batch : PairBatch
        The calibrated pairs.
    params : pandas.DataFrame
        The rows of ``params.csv``.
    models : list of str
        Model names, in order.
    settings : CalibrationSettings
        The run's settings.
    path : pathlib.Path
        The data file.
    used : str
        How the pairs were selected.
    wall : float
        Wall time of the calibration (s).

    Returns
    -------
    str
        Markdown: the Table 5 layout beside the paper's, IDMTS against IDM+ per pair, the
        split by driver and notes.
    """
    from ..models import IDM_PLUS, IDMTS, MODEL_NAMES
    from .report import (
        DRIVER_FRACTION,
        idmts_vs_idmplus,
        population_transfer,
        table5_markdown,
    )

    cat = settings.gamma == "categorical"
    lines = [f"# Calibration results: {path.name}", "",
             f"{len(batch)} leader-follower pairs ({used}), models "
             f"{', '.join(m.upper() for m in models)}; optimiser {settings.method}, population "
             f"{settings.pop} x {settings.iters} iterations, seed {settings.seed}; gamma "
             + (f"fixed at {settings.gamma_max:g}" if settings.gamma == "fixed" else
                f"{settings.gamma} in [1, {settings.gamma_max:g}]")
             + f"; wall time {wall:.1f} s.", "",
             "Goodness of fit: RMSE of the bumper-to-bumper gap (Eq. 43; spacing as measure of "
             "performance and RMSE as goodness of fit, Punzo et al. 2021). RMSE calibration: "
             f"first {settings.cal_fraction:.0%} of each pair; RMSE validation: last "
             f"{1 - settings.cal_fraction:.0%}, simulated from the observed follower state at "
             "its start with the calibrated parameters. v0 is in km/h in this table and in m/s "
             "in params.csv. Paper: Kashifi, Table 5 (NGSIM I-80, 396 lane-2 pairs).", "",
             "## Calibrated parameters (Table 5 layout)", "",
             table5_markdown(params, models, cat), "",
             "Median RMSE calibration / validation (m): " + "; ".join(
                 f"{m.upper()} {params[params.model == m].rmse_cal.median():.2f} / "
                 f"{params[params.model == m].rmse_val.median():.2f}" for m in models
                 if (params.model == m).any()) + ".", ""]
    if MODEL_NAMES[IDM_PLUS] in models and MODEL_NAMES[IDMTS] in models:
        cmp_ = idmts_vs_idmplus(params)
        worse = cmp_[cmp_["idmts_worse"]]
        lines += ["## IDMTS against IDM+ per pair", "",
                  f"IDMTS calibration RMSE lower than IDM+'s on "
                  f"{int((cmp_['diff'] < -1e-3).sum())} pairs, equal within 1 mm on "
                  f"{int((cmp_['diff'].abs() <= 1e-3).sum())}, higher on {len(worse)} "
                  f"(mean difference {cmp_['diff'].mean():+.3f} m). Within Table 2 bounds "
                  "IDMTS does not contain IDM+: a driver following closer than v*T has TS > 1, "
                  "and the BAR term brakes whatever delta is; raising gamma's upper bound "
                  "(--gamma-max) lets IDMTS approach IDM+ there.", ""]
        if len(worse):
            lines += ["| pair | IDM+ RMSE (m) | IDMTS RMSE (m) | IDMTS - IDM+ (m) |",
                      "|---|---|---|---|"]
            for pid, r in worse.sort_values("diff", ascending=False).iterrows():
                lines.append(f"| {pid} | {r['idm+']:.3f} | {r['idmts']:.3f} | "
                             f"{r['diff']:+.3f} |")
            lines.append("")
    lines += ["## Generalisation to unseen drivers (split by follower vehicle)", ""]
    rows = []
    for m in models:
        tr = population_transfer(batch, params, m, settings.seed)
        if tr:
            rows.append(f"| {m.upper()} | {tr['n_cal_drivers']} / {tr['n_val_drivers']} | "
                        f"{tr['own']:.2f} | {tr['median_set']:.2f} | {tr['random_member']:.2f}"
                        f" | {tr['best_member']:.2f} |")
    if rows:
        lines += [f"Follower vehicles split {100 * DRIVER_FRACTION:.0f}/"
                  f"{100 * (1 - DRIVER_FRACTION):.0f} (seeded). Each unseen driver's pair "
                  "simulated over its whole duration with: its own calibrated parameters; the "
                  "median parameter set of the calibration drivers; every calibration driver's set "
                  "(mean: a randomly drawn driver of the population); the best of them. Mean "
                  "gap RMSE (m) over the unseen drivers:", "",
                  "| model | drivers cal / val | own | population median | random member | "
                  "best member |", "|---|---|---|---|---|---|", *rows, ""]
    else:
        lines += ["Too few pairs for a split by driver.", ""]
    lines += ["## Notes", "",
              "* params.csv: one row per pair and model; v0 in m/s; delta and gamma empty for "
              "IDM and IDM+.",
              "* population_<model>.yaml: the per-pair parameter sets as an empirical driver "
              "population bootstrapping whole rows (the dependence between a driver's "
              "parameters kept), loadable with idmts_env.population.DriverPopulation"
              + ("; its notes give each parameter's identified share."
                 if settings.uncertainty in ("profile", "bootstrap") else
                 "; identification not checked (--uncertainty profile adds it to the notes)."),
              f"* Bounds: Table 2 (v0 36-120 km/h), gamma up to {settings.gamma_max:g}.", ""]
    return "\n".join(lines)


def write_populations(out: Path, params: pd.DataFrame, models: list[str],
                      settings: CalibrationSettings, path: Path, used: str,
                      intervals: pd.DataFrame | None = None) -> list[Path]:
    """Write ``population_<model>.yaml`` for every calibrated IDM+ and IDMTS model.

    Parameters
    ----------
    out : pathlib.Path
        Output folder.
    params : pandas.DataFrame
        The rows of ``params.csv``.
    models : list of str
        Model names; IDM gets no population.
    settings : CalibrationSettings
        The run's settings.
    path : pathlib.Path
        The data file.
    used : str
        How the pairs were selected.
    intervals : pandas.DataFrame or None
        The rows of ``intervals.csv``: their identified shares go into the populations'
        notes (``idmts_env.calibration.report.population_dict``).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from ..models import IDM, model_id
    from .report import population_dict, write_population

    written = []
    for m in models:
        if model_id(m) != IDM and (params["model"] == m).any():
            f = out / f"population_{m}.yaml"
            write_population(f, population_dict(
                params, m, name=f"calibrated_{m.replace('+', 'plus')}",
                source=f"idmts calibrate on {path.name} ({used}, "
                       f"{int((params['model'] == m).sum())} pairs), {settings.method} "
                       f"pop {settings.pop} x {settings.iters}",
                categorical_gamma=settings.gamma == "categorical",
                gamma_max=settings.gamma_max, intervals=intervals))
            written.append(f)
    return written
