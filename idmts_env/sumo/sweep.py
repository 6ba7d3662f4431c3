"""Scenario sweeps over SUMO runs: seeds x control sets x demand scales x distraction schedules.

A sweep is a grid (``SweepSpec``) expanded into runs (``expand``); each run starts its own
SUMO (one per worker process at a time: libsumo holds one simulation per process), drives the
chosen vehicle types with the package's laws (``SumoSimulation``) until ``end`` and returns
one row: the grid values and the run's summary (``SumoSimulation.summary``). The rows are
collected into one CSV (``COLUMNS``), rewritten atomically after every finished run, in grid
order whatever the order in which runs finish, so the file is the same byte for byte on every
backend and for any number of workers (one SUMO run is single-threaded and deterministic for
its seed). A sweep continues from an earlier output (``resume``): runs whose row is already
there are skipped.

Backends: ``"local"`` (``workers`` worker processes, 0: in the calling process) and
``"dask"`` (a ``distributed`` scheduler at ``scheduler``, else a ``LocalCluster`` of
``workers`` single-threaded worker processes), as ``idmts calibrate --backend``.

Demand levels are SUMO's ``--scale``: SUMO keeps, drops or duplicates the vehicles of the
route files (a flow's vehicles included) so that the demand is ``scale`` times the original.
Its choice does not depend on the seed (on the examples a run with fixed parameters gives the
same row for every seed); the seed acts through the drivers' parameter draws, the
distraction schedules and SUMO's own randomness (``sigma``, speed deviation: none in the
examples). On the ``ring`` example a scale below 1 removes cars and one above 1 adds cars
that wait for a free place to enter.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

GRID_KEYS: tuple[str, ...] = ("seeds", "controls", "scales", "distractions")
"""The grid dimensions of a ``SweepSpec``, expanded in this order (the last varies fastest)."""

SPEC_KEYS: tuple[str, ...] = ("example", "net", "routes", "sumocfg", "end", "warmup",
                              "step_length", "speed_mode", *GRID_KEYS)
"""Keys of a sweep mapping (``sweep_spec``; the YAML of ``idmts sumo-sweep --grid``)."""

KEY_COLUMNS: tuple[str, ...] = ("scenario", "end", "warmup", "step_length", "speed_mode",
                                "seed", "controls", "control_spec", "scale", "distraction")
"""Columns that identify a run (a resumed sweep skips the runs whose key is already written):
the scenario (example name, or the files), end time (s), warm-up left out of the flow (s),
step (s), speed mode of the
controlled vehicles (empty: ``LAW_SPEED_MODE``), seed (SUMO's ``--seed`` and the parameter draws),
control-set label and its ``VTYPE=MODEL:SOURCE`` specifications (``;``-separated; empty:
plain SUMO), demand scale (SUMO ``--scale``, dimensionless) and distraction schedule
(``make_schedule`` type; ``none``)."""

SUMMARY_COLUMNS: tuple[str, ...] = (
    "duration", "vehicles", "arrived", "controlled", "flow", "mean_speed", "hard_braking",
    "min_ttc", "share_fdr", "share_cfr", "share_bar", "clipped", "collisions", "teleports",
    "emergency_stops", "decel_capped", "mean_travel_time")
"""Columns from the run's summary (``SumoSimulation.summary``): recorded time (s), vehicles
entered, arrived and driven by the laws (counts), flow (arrivals per hour after the warm-up,
veh/h), mean speed over vehicle-steps (m/s), hard-braking events (count), minimum TTC (s;
``inf`` when nobody closed in), regime shares of the controlled vehicle-steps, the share of
them clipped by SUMO's speed-mode checks (dimensionless), SUMO's own collision, teleport and
emergency-stop counts, the controlled vehicle-steps braked at ``emergencyDecel`` instead of the
law's command, and the mean travel time of the trips that departed and arrived (s)."""

COLUMNS: tuple[str, ...] = (*KEY_COLUMNS, *SUMMARY_COLUMNS)
"""Columns of the sweep CSV, in order: one row per run."""

BACKENDS: tuple[str, ...] = ("local", "dask")
"""Where runs execute (``run_sweep(backend=...)``, ``--backend``)."""

DEFAULT_CONTROLS: dict[str, str] = {"idmts": "car=idmts:ngsim_i80"}
"""Control set of a sweep over a generated example when none is given."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the scenario, run settings and the grid (``sweep_spec``).

    Parameters
    ----------
    example : str or None
        Generated example (``idmts_env.sumo.EXAMPLES``), or None with files.
    net, routes, sumocfg : str or None
        Scenario files (``sumo_args``); ``routes`` comma-separated. Workers must see them at
        the same paths.
    end : float
        End time of every run (s).
    warmup : float
        Seconds from the start left out of each run's ``flow``.
    step_length : float
        SUMO step (s).
    speed_mode : int or None
        SUMO speed mode of the controlled vehicles; None: ``LAW_SPEED_MODE``.
    seeds : tuple of int
        Seeds (each run's SUMO ``--seed`` and the seed of its parameter draws).
    controls : tuple of (str, tuple of str)
        Control sets: a label and its ``VTYPE=MODEL:SOURCE`` specifications (none: plain
        SUMO).
    scales : tuple of float
        Demand scales (SUMO ``--scale``, dimensionless, > 0).
    distractions : tuple of str or None
        Distraction schedule types of the controlled drivers (None: none).
    """

    example: str | None
    net: str | None
    routes: str | None
    sumocfg: str | None
    end: float
    warmup: float
    step_length: float
    speed_mode: int | None
    seeds: tuple[int, ...]
    controls: tuple[tuple[str, tuple[str, ...]], ...]
    scales: tuple[float, ...]
    distractions: tuple[str | None, ...]

    @property
    def scenario(self) -> str:
        """The ``scenario`` column: the example name, else the files (``key=path``, ``;``)."""
        if self.example is not None:
            return self.example
        return ";".join(f"{k}={v}" for k, v in (("sumocfg", self.sumocfg), ("net", self.net),
                                                 ("routes", self.routes)) if v is not None)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (what workers receive).

        Returns
        -------
        dict
        """
        return asdict(self)


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Parameters
    ----------
    index : int
        Position in the grid order (``expand``).
    seed : int
    controls : str
        Control-set label.
    control_spec : tuple of str
        Its specifications.
    scale : float
    distraction : str or None
    """

    index: int
    seed: int
    controls: str
    control_spec: tuple[str, ...]
    scale: float
    distraction: str | None


def _as_list(value: Any, key: str) -> list[Any]:
    """A scalar, a comma-separated string or a sequence as a non-empty list."""
    if isinstance(value, str):
        items: list[Any] = [v.strip() for v in value.split(",")]
    elif isinstance(value, Iterable) and not isinstance(value, Mapping):
        items = list(value)
    else:
        items = [value]
    if not items or any(v == "" for v in items):
        raise ValueError(f"sweep {key!r}: expected a non-empty list, got {value!r}")
    return items


def _seeds(value: Any) -> tuple[int, ...]:
    out: list[int] = []
    for item in _as_list(value, "seeds"):
        if isinstance(item, str) and "-" in item.strip("-"):
            lo, _, hi = item.partition("-")
            try:
                a, b = int(lo), int(hi)
            except ValueError:
                raise ValueError(f"sweep 'seeds': bad range {item!r}; expected A-B") from None
            if b < a:
                raise ValueError(f"sweep 'seeds': empty range {item!r}")
            out.extend(range(a, b + 1))
            continue
        if isinstance(item, bool):
            raise ValueError(f"sweep 'seeds': {item!r} is not an integer")
        try:
            f = float(item)
        except (TypeError, ValueError):
            raise ValueError(f"sweep 'seeds': {item!r} is not an integer") from None
        if not f.is_integer():
            raise ValueError(f"sweep 'seeds': {item!r} is not an integer")
        out.append(int(f))
    bad = [s for s in out if not 0 <= s < 2**31]
    if bad:
        raise ValueError(f"sweep 'seeds': {bad} outside [0, 2^31) (SUMO's --seed)")
    dup = sorted({s for s in out if out.count(s) > 1})
    if dup:
        raise ValueError(f"sweep 'seeds': {dup} given twice")
    return tuple(out)


def _scales(value: Any) -> tuple[float, ...]:
    out: list[float] = []
    for item in _as_list(value, "scales"):
        try:
            f = float(item)
        except (TypeError, ValueError):
            raise ValueError(f"sweep 'scales': {item!r} is not a number") from None
        if not math.isfinite(f) or f <= 0:
            raise ValueError(f"sweep 'scales': {item!r} must be a finite number > 0")
        out.append(f)
    dup = sorted({s for s in out if out.count(s) > 1})
    if dup:
        raise ValueError(f"sweep 'scales': {dup} given twice")
    return tuple(out)


def parse_control_set(text: str) -> tuple[str, tuple[str, ...]]:
    """Parse ``LABEL=VTYPE=MODEL:SOURCE[;VTYPE=MODEL:SOURCE...]`` (``LABEL=``: plain SUMO).

    Parameters
    ----------
    text : str
        The control set, e.g. ``idm=car=idm:a=1.5,b=2,s0=2,v0=30,T=1.2`` or ``plain=``.

    Returns
    -------
    tuple
        The label and its specifications (each checked by ``parse_control``).

    Raises
    ------
    ValueError
        Naming the malformed part.
    """
    from .control import parse_control

    label, sep, rest = str(text).partition("=")
    label = label.strip()
    if not sep or not label or any(c in label for c in ",;:"):
        raise ValueError(f"sweep 'controls' {text!r}: expected LABEL=VTYPE=MODEL:SOURCE"
                         "[;...] or LABEL= (plain SUMO), LABEL without , ; :")
    specs = tuple(s.strip() for s in rest.split(";") if s.strip())
    for s in specs:
        try:
            parse_control(s)
        except (ValueError, FileNotFoundError) as exc:
            raise ValueError(f"sweep 'controls' {label!r}: {exc}") from None
    vtypes = [s.partition("=")[0].strip() for s in specs]
    dup = sorted({v for v in vtypes if vtypes.count(v) > 1})
    if dup:
        raise ValueError(f"sweep 'controls' {label!r}: vehicle type(s) {dup} given twice")
    return label, specs


def _controls(value: Any) -> tuple[tuple[str, tuple[str, ...]], ...]:
    if isinstance(value, Mapping):
        items = []
        for k, v in value.items():
            specs = v if isinstance(v, str) or v is None else ";".join(map(str, v))
            items.append(f"{k}={specs or ''}")
    elif isinstance(value, str):
        items = [value]
    else:
        items = _as_list(value, "controls")
    sets = tuple(parse_control_set(t) for t in items)
    labels = [label for label, _ in sets]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise ValueError(f"sweep 'controls': label(s) {dup} given twice")
    if not sets:
        raise ValueError("sweep 'controls': expected at least one control set")
    return sets


def _distractions(value: Any) -> tuple[str | None, ...]:
    from ..distraction import make_schedule

    out: list[str | None] = []
    for item in _as_list(value, "distractions"):
        if item is None or str(item).lower() == "none":
            out.append(None)
            continue
        try:
            sched = make_schedule(str(item))
        except (ValueError, FileNotFoundError, KeyError, TypeError) as exc:
            raise ValueError(f"sweep 'distractions': {item!r}: {exc}") from None
        if sched.switches:
            raise ValueError(f"sweep 'distractions': {item!r} switches parameter sets; only "
                             "'additive' schedules run under SUMO")
        out.append(str(item))
    dup = sorted({str(s) for s in out if out.count(s) > 1})
    if dup:
        raise ValueError(f"sweep 'distractions': {dup} given twice")
    return tuple(out)


def _positive(cfg: Mapping[str, Any], key: str) -> float:
    try:
        val = float(cfg[key])
    except (TypeError, ValueError):
        raise ValueError(f"sweep {key!r}: {cfg[key]!r} is not a number") from None
    if not math.isfinite(val) or val <= 0:
        raise ValueError(f"sweep {key!r}: {cfg[key]!r} must be a finite number > 0")
    return val


def sweep_spec(config: Mapping[str, Any]) -> SweepSpec:
    """Validate a sweep mapping (keys ``SPEC_KEYS``) into a ``SweepSpec``.

    Defaults: ``end`` 60 s, ``warmup`` 0 s, ``step_length`` 0.1 s, ``speed_mode`` None,
    ``seeds`` [0], ``scales`` [1], ``distractions`` [None]; ``controls`` ``DEFAULT_CONTROLS`` for an
    example (required with files). ``controls`` is a list of ``LABEL=SPEC[;SPEC]`` strings
    (``parse_control_set``) or a mapping label -> spec(s); the other grid keys are lists or
    comma-separated strings (``seeds`` may hold ranges ``A-B``).

    Parameters
    ----------
    config : Mapping
        The sweep.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ValueError
        For an unknown key (all named), a missing or doubly given scenario, a malformed or
        empty grid dimension, a duplicate grid value or a bad setting, naming it.
    FileNotFoundError
        For a missing scenario file.
    """
    from .scenarios import EXAMPLES

    if not isinstance(config, Mapping):
        raise ValueError(f"a sweep must be a mapping, got {type(config).__name__}")
    unknown = sorted(set(config) - set(SPEC_KEYS))
    if unknown:
        raise ValueError(f"unknown sweep key(s) {unknown}; expected some of {list(SPEC_KEYS)}")
    cfg: dict[str, Any] = {"example": None, "net": None, "routes": None, "sumocfg": None,
                           "end": 60.0, "warmup": 0.0, "step_length": 0.1, "speed_mode": None,
                           "seeds": [0], "controls": None, "scales": [1.0], "distractions": [None]}
    cfg.update({k: v for k, v in config.items() if v is not None})
    example = cfg["example"]
    files = {k: cfg[k] for k in ("net", "routes", "sumocfg") if cfg[k] is not None}
    if example is not None:
        if files:
            raise ValueError(f"sweep: give an 'example' or scenario files, not both "
                             f"({sorted(files)})")
        if example not in EXAMPLES:
            raise ValueError(f"sweep 'example': unknown {example!r}; expected one of "
                             f"{list(EXAMPLES)}")
    else:
        if "sumocfg" not in files and not {"net", "routes"} <= set(files):
            raise ValueError("sweep: give an 'example', a 'sumocfg', or a 'net' and 'routes'")
        for key, val in files.items():
            for p in str(val).split(","):
                if not Path(p.strip()).is_file():
                    raise FileNotFoundError(f"sweep {key!r}: no such file {p.strip()!r}")
        files = {k: ",".join(str(Path(p.strip()).resolve()) for p in str(v).split(","))
                 for k, v in files.items()}
    if cfg["controls"] is None:
        if example is None:
            raise ValueError("sweep 'controls': required with scenario files (e.g. "
                             "idmts=car=idmts:ngsim_i80, or plain= for plain SUMO)")
        cfg["controls"] = [f"{k}={v}" for k, v in DEFAULT_CONTROLS.items()]
    end = _positive(cfg, "end")
    step = _positive(cfg, "step_length")
    try:
        warmup = float(cfg["warmup"])
    except (TypeError, ValueError):
        raise ValueError(f"sweep 'warmup': {cfg['warmup']!r} is not a number") from None
    if not (math.isfinite(warmup) and 0.0 <= warmup < end):
        raise ValueError(f"sweep 'warmup': {cfg['warmup']!r} must be >= 0 and below 'end' "
                         f"({end:g})")
    sm = cfg["speed_mode"]
    if sm is not None and (isinstance(sm, bool) or not str(sm).lstrip("-").isdigit()):
        raise ValueError(f"sweep 'speed_mode': {sm!r} is not an integer")
    return SweepSpec(
        example=example, net=files.get("net"), routes=files.get("routes"),
        sumocfg=files.get("sumocfg"), end=end, warmup=warmup, step_length=step,
        speed_mode=None if sm is None else int(sm), seeds=_seeds(cfg["seeds"]),
        controls=_controls(cfg["controls"]), scales=_scales(cfg["scales"]),
        distractions=_distractions(cfg["distractions"]))


def expand(spec: SweepSpec) -> list[Run]:
    """The runs of a sweep, in grid order (seeds, then control sets, scales, distractions).

    Parameters
    ----------
    spec : SweepSpec

    Returns
    -------
    list of Run
        ``len(seeds) * len(controls) * len(scales) * len(distractions)`` runs.
    """
    grid = itertools.product(spec.seeds, spec.controls, spec.scales, spec.distractions)
    return [Run(i, seed, label, specs, scale, dist)
            for i, (seed, (label, specs), scale, dist) in enumerate(grid)]


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # shortest round-trip form: rows compare exactly
    return str(value)


def run_key(spec: SweepSpec, run: Run) -> dict[str, str]:
    """The ``KEY_COLUMNS`` of a run, as written in the CSV.

    Parameters
    ----------
    spec : SweepSpec
    run : Run

    Returns
    -------
    dict of str to str
    """
    return {"scenario": spec.scenario, "end": _fmt(spec.end), "warmup": _fmt(spec.warmup),
            "step_length": _fmt(spec.step_length), "speed_mode": _fmt(spec.speed_mode),
            "seed": str(run.seed), "controls": run.controls,
            "control_spec": ";".join(run.control_spec), "scale": _fmt(float(run.scale)),
            "distraction": run.distraction or "none"}


_EXAMPLE_DIRS: dict[str, Any] = {}


def _scenario_files(spec: Mapping[str, Any]) -> tuple[str | None, list[str] | None, str | None]:
    """Network, route files and configuration of a run; an example is generated once per
    process into a temporary folder."""
    from .scenarios import example

    name = spec["example"]
    if name is None:
        routes = spec["routes"].split(",") if spec["routes"] else None
        return spec["net"], routes, spec["sumocfg"]
    if name not in _EXAMPLE_DIRS:
        tmp = tempfile.TemporaryDirectory(prefix=f"idmts_sweep_{name}_")
        _EXAMPLE_DIRS[name] = (tmp, example(name, tmp.name))
    sc = _EXAMPLE_DIRS[name][1]
    return str(sc.net), [str(sc.routes)], None


def seeded_args(args: Sequence[str], seed: int) -> list[str]:
    """A SUMO command line with its ``--seed`` set to ``seed`` (SUMO refuses an option twice).

    Parameters
    ----------
    args : sequence of str
        Command line (``sumo_args``).
    seed : int
        SUMO's random seed.

    Returns
    -------
    list of str
    """
    out = list(args)
    for i, a in enumerate(out[:-1]):
        if a == "--seed":
            out[i + 1] = str(int(seed))
            return out
    return [*out, "--seed", str(int(seed))]


def run_one(spec: Mapping[str, Any], run: Mapping[str, Any]) -> dict[str, str]:
    """Run one sweep run in this process and return its CSV row (the worker entry point).

    Parameters
    ----------
    spec : Mapping
        ``SweepSpec.to_dict()``.
    run : Mapping
        ``dataclasses.asdict(Run)``.

    Returns
    -------
    dict of str to str
        The row, keyed by ``COLUMNS``.

    Raises
    ------
    RuntimeError
        If a libsumo simulation is already open in this process, or SUMO fails (naming the
        run).
    """
    import libsumo

    from .control import SumoSimulation, parse_control, sumo_args

    sp = SweepSpec(**{**spec, "seeds": tuple(spec["seeds"]),
                      "controls": tuple((a, tuple(b)) for a, b in spec["controls"]),
                      "scales": tuple(spec["scales"]), "distractions": tuple(spec["distractions"])})
    r = Run(**{**run, "control_spec": tuple(run["control_spec"])})
    key = run_key(sp, r)
    if libsumo.isLoaded():
        raise RuntimeError("a libsumo simulation is already open in this process (libsumo "
                           "runs one per process); close it or use --workers >= 1")
    net, routes, cfg = _scenario_files(spec)
    args = seeded_args(sumo_args(net, routes, cfg, sp.step_length, sp.end,
                                 extra=["--scale", repr(float(r.scale))]), r.seed)
    controls = [parse_control(s) for s in r.control_spec]
    try:
        with SumoSimulation(args, controls, distraction=r.distraction, seed=r.seed,
                            speed_mode=sp.speed_mode, warmup=sp.warmup) as sim:
            summary = sim.run(sp.end)
    except ValueError:
        raise
    except Exception as exc:  # SUMO refused the scenario or failed
        msg = str(exc).strip().splitlines()
        raise RuntimeError(f"run {key}: SUMO failed: {msg[0] if msg else exc!r}") from None
    row = dict(key)
    for c in SUMMARY_COLUMNS:
        v = summary[c]
        row[c] = _fmt(float(v) if isinstance(v, float) else v)
    return row


def read_rows(path: str | Path) -> list[dict[str, str]]:
    """The rows of an existing sweep CSV.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    list of dict
        Keyed by ``COLUMNS``.

    Raises
    ------
    ValueError
        If the file is not a sweep CSV (other columns) or a row is short.
    """
    path = Path(path)
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise ValueError(f"{path}: not a sweep CSV (columns {reader.fieldnames}; expected "
                             f"{list(COLUMNS)})")
        rows = list(reader)
    for i, row in enumerate(rows, start=2):
        if any(row.get(c) is None for c in COLUMNS) or None in row:
            raise ValueError(f"{path}: line {i} does not have {len(COLUMNS)} fields")
    return rows


def _text(rows: Iterable[Mapping[str, str]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


class _Sink:
    """Collects rows and rewrites the CSV after each: this grid's rows in grid order, then
    the file's rows of other runs as they were."""

    def __init__(self, path: Path, spec: SweepSpec, runs: list[Run],
                 existing: list[dict[str, str]]) -> None:
        self.path = path
        self.order = {tuple(run_key(spec, r).values()): r.index for r in runs}
        self.mine: dict[int, dict[str, str]] = {}
        self.other: list[dict[str, str]] = []
        for row in existing:
            idx = self.order.get(tuple(row[c] for c in KEY_COLUMNS))
            if idx is None:
                self.other.append(row)
            else:
                self.mine[idx] = row

    def add(self, row: dict[str, str]) -> None:
        self.mine[self.order[tuple(row[c] for c in KEY_COLUMNS)]] = row
        self.write()

    def write(self) -> None:
        from ..calibration.report import write_atomic  # temporary file + os.replace

        write_atomic(self.path, _text([*(self.mine[i] for i in sorted(self.mine)),
                                       *self.other]))


def _run_processes(workers: int, spec: dict[str, Any], todo: list[Run],
                   finish: Callable[[dict[str, str]], None]) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["idmts_env.sumo.sweep"])
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futs = [ex.submit(run_one, spec, asdict(r)) for r in todo]
        try:
            for fut in as_completed(futs):
                finish(fut.result())
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _run_dask(workers: int, scheduler: str | None, spec: dict[str, Any], todo: list[Run],
              finish: Callable[[dict[str, str]], None]) -> None:
    from ..parallel import dask_client

    with dask_client(scheduler, workers) as client:
        from distributed import as_completed

        futs = [client.submit(run_one, spec, asdict(r), pure=False) for r in todo]
        for fut in as_completed(futs):
            finish(fut.result())


def run_sweep(spec: SweepSpec | Mapping[str, Any], out: str | Path, backend: str = "local",
              workers: int = 1, scheduler: str | None = None, resume: bool = False,
              progress: Callable[[dict[str, str]], None] | None = None
              ) -> list[dict[str, str]]:
    """Run a sweep and write its CSV (``COLUMNS``, one row per run, grid order).

    Parameters
    ----------
    spec : SweepSpec or Mapping
        The sweep (a mapping is validated by ``sweep_spec``).
    out : str or Path
        The CSV; rewritten atomically after each finished run.
    backend : {"local", "dask"}, default "local"
        Local worker processes, or Dask.
    workers : int, default 1
        Local worker processes (0: in this process), or the workers of the Dask
        ``LocalCluster`` started when ``scheduler`` is None.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``).
    resume : bool, default False
        Continue from ``out``: runs whose key is there are skipped; its rows of other runs
        are kept after this grid's.
    progress : callable, optional
        Called with each new row.

    Returns
    -------
    list of dict
        This grid's rows, in grid order.

    Raises
    ------
    ValueError
        For a bad sweep or setting, an ``out`` that exists without ``resume`` or is not a
        sweep CSV (naming it); nothing written is lost.
    """
    if not isinstance(spec, SweepSpec):
        spec = sweep_spec(spec)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    if scheduler and backend != "dask":
        raise ValueError("--scheduler needs --backend dask")
    out = Path(out)
    existing: list[dict[str, str]] = []
    if out.exists():
        if not resume:
            raise ValueError(f"{out} exists; pass --resume to continue it (finished runs are "
                             "skipped) or choose another --out")
        existing = read_rows(out)
    runs = expand(spec)
    sink = _Sink(out, spec, runs, existing)
    todo = [r for r in runs if r.index not in sink.mine]
    sdict = spec.to_dict()

    def finish(row: dict[str, str]) -> None:
        sink.add(row)
        if progress is not None:
            progress(row)

    if not out.exists() or todo:
        sink.write()  # the header (and the kept rows) before the first run ends
    if backend == "dask" and todo:
        _run_dask(workers, scheduler, sdict, todo, finish)
    elif workers >= 1 and todo:
        _run_processes(min(workers, len(todo)), sdict, todo, finish)
    else:
        for r in todo:
            finish(run_one(sdict, asdict(r)))
    return [sink.mine[r.index] for r in runs]


def pending_runs(spec: SweepSpec, out: str | Path) -> list[Run]:
    """The runs of ``spec`` not yet in ``out`` (all of them if it does not exist).

    Parameters
    ----------
    spec : SweepSpec
    out : str or Path

    Returns
    -------
    list of Run
    """
    out = Path(out)
    done = ({tuple(r[c] for c in KEY_COLUMNS) for r in read_rows(out)} if out.exists()
            else set())
    return [r for r in expand(spec) if tuple(run_key(spec, r).values()) not in done]


__all__ = ["BACKENDS", "COLUMNS", "DEFAULT_CONTROLS", "GRID_KEYS", "KEY_COLUMNS", "SPEC_KEYS",
           "SUMMARY_COLUMNS", "Run", "SweepSpec", "expand", "parse_control_set", "pending_runs",
           "read_rows", "run_key", "run_one", "run_sweep", "seeded_args", "sweep_spec"]
