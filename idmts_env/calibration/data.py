"""Leader-follower pairs for calibration: loading, validation and the padded batch.

Two inputs are read:

* the tidy pair CSV described in the data README, ``data/README.md`` (gzip or not; one row
  per pair and time step; SI units):
  ``pair_id, t, leader_x, leader_v, leader_length, follower_x, follower_v`` required;
  ``spacing`` (the observed bumper-to-bumper gap) used when present, else
  ``leader_x - follower_x - leader_length``; ``period, leader_id, follower_id, lane,
  paper_filter`` kept as metadata when present;
* raw NGSIM trajectory files (``Vehicle_ID, Frame_ID, Local_Y, v_Vel, v_Length, v_Class,
  Lane_ID, Preceding``, feet and ft/s, 10 Hz), from which pairs are extracted with the filters of
  the paper's §5.1 (passenger cars, same lane and same leader throughout, >= 60 s, optional
  minimum initial speed difference).

Bad input raises ``DataError`` (a ``ValueError``) naming the file, the column or pair and
the line of the file. Pairs become a ``PairBatch``: arrays of shape (P, N) padded with NaN
plus each pair's length, the layout ``idmts_env.sim.batch_gap_sse`` reads.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..paths import DATA_DIR
from .paper import PAPER_MIN_DURATION

FT = 0.3048
"""One foot in metres."""

SAMPLE_PATH = DATA_DIR / "ngsim_i80_sample.csv.gz"
"""The bundled sample of NGSIM I-80 pairs (see ``idmts_env/data/README.md``)."""

REQUIRED = ("pair_id", "t", "leader_x", "leader_v", "leader_length", "follower_x", "follower_v")
"""Columns the tidy pair CSV must have."""

META = ("period", "leader_id", "follower_id", "lane", "paper_filter")
"""Optional per-pair columns kept as metadata."""

NGSIM_COLUMNS = ("Vehicle_ID", "Frame_ID", "Local_Y", "v_Vel", "v_Length", "v_Class",
                 "Lane_ID", "Preceding")
"""Columns of a raw NGSIM trajectory file that pair extraction needs."""

# the column order of the header-less NGSIM ``trajectories-*.txt`` files
_NGSIM_TXT_ORDER = ("Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "Local_X",
                    "Local_Y", "Global_X", "Global_Y", "v_Length", "v_Width", "v_Class",
                    "v_Vel", "v_Acc", "Lane_ID", "Preceding", "Following", "Space_Headway",
                    "Time_Headway")

MAX_GAP = 500.0
"""Largest plausible bumper-to-bumper gap (m); larger means wrong units or a wrong leader."""
MAX_SPEED = 70.0
"""Largest plausible speed (m/s, 252 km/h)."""


class DataError(ValueError):
    """Input trajectories that cannot be calibrated on; the message names file, column, row."""


@dataclass
class PairBatch:
    """P leader-follower pairs as padded arrays (SI units).

    Attributes
    ----------
    pair_id : numpy.ndarray
        (P,) pair ids: int64, or object (str) for named pairs such as ``jiang_101``.
    t : numpy.ndarray
        (P, N) time (s); this and the other (P, N) arrays are padded with NaN after ``n[p]``
        samples.
    leader_x, leader_v : numpy.ndarray
        (P, N) leader front position (m) and speed (m/s).
    follower_x, follower_v : numpy.ndarray
        (P, N) follower front position (m) and speed (m/s).
    gap : numpy.ndarray
        (P, N) observed bumper-to-bumper gap (m).
    leader_length : numpy.ndarray
        (P,) leader length (m).
    n : numpy.ndarray
        (P,) samples per pair.
    meta : pandas.DataFrame
        One row per pair: ``pair_id`` and whatever of ``period, leader_id, follower_id, lane,
        paper_filter`` the input had.
    source : str
        The file name.
    """

    pair_id: np.ndarray
    t: np.ndarray
    leader_x: np.ndarray
    leader_v: np.ndarray
    follower_x: np.ndarray
    follower_v: np.ndarray
    gap: np.ndarray
    leader_length: np.ndarray
    n: np.ndarray
    meta: pd.DataFrame = field(default_factory=pd.DataFrame)
    source: str = ""

    def __len__(self) -> int:
        """Number of pairs."""
        return int(self.pair_id.shape[0])

    @property
    def duration(self) -> np.ndarray:
        """Duration of each pair (s)."""
        idx = np.arange(len(self))
        return self.t[idx, self.n - 1] - self.t[idx, 0]

    def subset(self, index: ArrayLike | slice) -> PairBatch:
        """The pairs at some positions, padding trimmed.

        Parameters
        ----------
        index : array_like of int or bool, or slice
            Positions or a boolean mask over the pairs.

        Returns
        -------
        PairBatch
            The selected pairs.
        """
        idx = np.arange(len(self))[index]
        idx = np.atleast_1d(idx)
        n = self.n[idx]
        N = int(n.max()) if len(n) else 0
        return PairBatch(
            pair_id=self.pair_id[idx], t=self.t[idx, :N], leader_x=self.leader_x[idx, :N],
            leader_v=self.leader_v[idx, :N], follower_x=self.follower_x[idx, :N],
            follower_v=self.follower_v[idx, :N], gap=self.gap[idx, :N],
            leader_length=self.leader_length[idx], n=n,
            meta=self.meta.iloc[idx].reset_index(drop=True), source=self.source)

    def select(self, pair_ids: Sequence[int | str]) -> PairBatch:
        """The pairs with the given ids, in that order.

        Parameters
        ----------
        pair_ids : sequence of int
            Pair ids.

        Returns
        -------
        PairBatch
            The selected pairs.

        Raises
        ------
        DataError
            Naming the ids that are not in the batch.
        """
        text = self.text_ids
        pos = {pair_key(p, text): i for i, p in enumerate(self.pair_id)}
        want = [pair_key(p, text) for p in pair_ids]
        missing = [p for p in want if p not in pos]
        if missing:
            raise DataError(f"{self.source}: unknown pair_id(s) {missing[:10]}")
        return self.subset([pos[p] for p in want])

    @property
    def text_ids(self) -> bool:
        """Whether the pair ids are names (strings) rather than integers."""
        return self.pair_id.dtype.kind not in "iu"

    def keys(self) -> list[int | str]:
        """The pair ids as plain Python values: int, or str for named pairs.

        Returns
        -------
        list of int or str
            One per pair, in batch order.
        """
        return [pair_key(p, self.text_ids) for p in self.pair_id]

    def driver_keys(self) -> np.ndarray:
        """One key per pair identifying the follower vehicle.

        Returns
        -------
        numpy.ndarray
            ``period:follower_id`` when known (NGSIM ids are unique within a period only),
            else the pair id, as strings.
        """
        if "follower_id" in self.meta:
            per = self.meta["period"].astype(str) if "period" in self.meta else ""
            return (per + ":" + self.meta["follower_id"].astype(str)).to_numpy()
        return np.array([str(p) for p in self.pair_id])


def pair_key(p: object, text: bool) -> int | str:
    """A pair id as a plain, hashable Python value.

    Parameters
    ----------
    p : object
        A pair id as read (int, numpy integer, float from a CSV or str).
    text : bool
        Whether the batch's ids are names: then ``str(p)``, else ``int(p)``.

    Returns
    -------
    int or str
        The key used to match rows of ``params.csv``, chunks and intervals to pairs.
    """
    return str(p) if text else int(p)


def _where(path: object) -> str:
    """The name of an input for messages."""
    return str(path) if path is not None else "<data>"


def _line(df: pd.DataFrame, i: int) -> int:
    """Line of the file holding row ``i`` (header is line 1)."""
    return int(df.index[i]) + 2


def numeric_columns(df: pd.DataFrame, columns: Sequence[str], where: object,
                    error: type[Exception] | None = None,
                    context: Callable[[int], str] | None = None) -> None:
    """Convert columns of a frame read from a file to numbers, in place.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows as read (row ``i`` is line ``i + 2`` of the file).
    columns : sequence of str
        Columns to convert.
    where : object
        The file, named in messages.
    error : type or None
        Exception raised (None: ``DataError``).
    context : callable or None
        ``context(i)`` adds text about row ``i`` (e.g. its pair) to the message.

    Raises
    ------
    DataError
        (or ``error``) at the first missing or non-numeric value, naming the file, the column
        and the line.
    """
    error = DataError if error is None else error
    for c in columns:
        vals = pd.to_numeric(df[c], errors="coerce")
        bad = np.flatnonzero(~np.isfinite(vals.to_numpy(dtype=float)))
        if len(bad):
            i = bad[0]
            extra = context(i) if context is not None else ""
            raise error(f"{where}: column {c!r} has a missing or non-numeric value "
                        f"{df[c].iloc[i]!r} at line {_line(df, i)}{extra}")
        df[c] = vals


def _read_csv(path: Path) -> pd.DataFrame:
    """Read a CSV, any failure as DataError naming the file."""
    if not path.exists():
        raise DataError(f"{path}: no such file")
    try:
        return pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError,
            EOFError) as exc:
        raise DataError(f"{path}: cannot be read as CSV ({exc})") from None


def load_pairs(
    path: str | Path | None = None,
    *,
    paper_filter: bool = False,
    pairs: Sequence[int] | None = None,
    limit: int | None = None,
    frame: pd.DataFrame | None = None,
    expect_units: str = "m",
) -> PairBatch:
    """Load leader-follower pairs from a tidy pair CSV.

    Parameters
    ----------
    path : str, pathlib.Path or None
        The CSV (gzip or not); None: the bundled sample ``SAMPLE_PATH``.
    paper_filter : bool
        Keep only the rows whose ``paper_filter`` column is true.
    pairs : sequence of int or None
        Keep these pair ids.
    limit : int or None
        Keep the first ``limit`` pairs.
    frame : pandas.DataFrame or None
        An already loaded frame instead of a file.
    expect_units : str
        ``"m"``: warn (with the evidence) when the values look like feet.

    Returns
    -------
    PairBatch
        The pairs, in file order.

    Raises
    ------
    DataError
        For a missing file or column, a bad value, an unknown pair id or no rows left; the
        message names the file, the column or pair and the line.
    """
    where = _where(path if frame is None else (path or "<DataFrame>"))
    if frame is None:
        path = SAMPLE_PATH if path is None else Path(path)
        where = str(path)
        df = _read_csv(path)
    else:
        df = frame.reset_index(drop=True)
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise DataError(f"{where}: missing column(s) {missing}; a pair CSV needs {list(REQUIRED)}"
                        f" (found {list(df.columns)[:20]})")
    if paper_filter:
        if "paper_filter" not in df.columns:
            raise DataError(f"{where}: --filter paper needs a 'paper_filter' column")
        pf = df["paper_filter"]
        if pf.dtype != bool:
            pf = pf.astype(str).str.lower().isin(["true", "1", "yes"])
        df = df[pf.to_numpy()]
    cols = list(REQUIRED) + (["spacing"] if "spacing" in df.columns else [])
    if df["pair_id"].isna().any():
        i = int(np.flatnonzero(df["pair_id"].isna().to_numpy())[0])
        raise DataError(f"{where}: column 'pair_id' has a missing value at line {_line(df, i)}")
    text_ids = not pd.api.types.is_numeric_dtype(df["pair_id"]) and pd.to_numeric(
        df["pair_id"], errors="coerce").isna().any()
    numeric_columns(df, [c for c in cols if c != "pair_id" or not text_ids], where,
                    context=lambda i: f" (pair {df['pair_id'].iloc[i]!r})")
    for c in cols:
        if c != "pair_id":
            df[c] = df[c].astype(float)
    if text_ids:                      # names such as 'jiang_101': kept as given, as strings
        df["pair_id"] = df["pair_id"].astype(str).str.strip()
    else:
        pid = pd.to_numeric(df["pair_id"])
        if (pid != np.round(pid)).any():
            i = int(np.flatnonzero(pid != np.round(pid))[0])
            raise DataError(f"{where}: pair_id must be an integer or a name, got "
                            f"{df['pair_id'].iloc[i]!r} at line {_line(df, i)}")
        df["pair_id"] = pid.astype(np.int64)
    if pairs is not None:
        names = [p for p in pairs if not text_ids and isinstance(p, str)
                 and not p.strip().lstrip("-").isdigit()]
        if names:
            raise DataError(f"{where}: unknown pair_id(s) {names[:10]}: the ids of this data "
                            "are integers (--pairs: use ids like 0,3,10-20)")
        want = [pair_key(p, text_ids) for p in pairs]
        unknown = sorted(set(want) - set(df["pair_id"].unique()))
        if unknown:
            raise DataError(f"{where}: unknown pair_id(s) {unknown[:10]}")
        df = df[df["pair_id"].isin(want)]
    if len(df) == 0:
        raise DataError(f"{where}: no rows left to calibrate on")
    order = list(dict.fromkeys(df["pair_id"].tolist()))
    if limit is not None:
        order = order[: int(limit)]
    groups = {pid: g for pid, g in df.groupby("pair_id", sort=False)}
    batch = _to_batch(df, [groups[p] for p in order], where)
    if expect_units == "m":
        _check_units(batch, where)
    return batch


def _to_batch(df: pd.DataFrame, groups: list[pd.DataFrame], where: str) -> PairBatch:
    """Check every pair's rows and pad them into a batch."""
    P = len(groups)
    n = np.array([len(g) for g in groups], dtype=np.int64)
    N = int(n.max())
    arrs = {k: np.full((P, N), np.nan) for k in
            ("t", "leader_x", "leader_v", "follower_x", "follower_v", "gap")}
    ll = np.empty(P)
    meta_rows = []
    for p, g in enumerate(groups):
        pid = g["pair_id"].iloc[0]
        pid = pid if isinstance(pid, str) else int(pid)
        if len(g) < 3:
            raise DataError(f"{where}: pair {pid} has {len(g)} sample(s) (line "
                            f"{_line(g, 0)}); at least 3 are needed")
        t = g["t"].to_numpy(float)
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.flatnonzero(dt <= 0)[0]) + 1
            raise DataError(f"{where}: pair {pid}: time is not increasing at line "
                            f"{_line(g, i)} (t = {t[i - 1]:g} then {t[i]:g})")
        step = float(np.median(dt))
        irregular = np.abs(dt - step) > max(1e-3 * step, 1e-6)
        if np.any(irregular):
            i = int(np.flatnonzero(irregular)[0]) + 1
            raise DataError(f"{where}: pair {pid}: irregular sampling at line {_line(g, i)} "
                            f"(step {dt[i - 1]:g} s where the pair's step is {step:g} s); "
                            "resample to a uniform step or split the pair at the hole")
        lengths = g["leader_length"].to_numpy(float)
        if np.any(lengths <= 0) or np.ptp(lengths) > 1e-6:
            i = int(np.flatnonzero((lengths <= 0) | (lengths != lengths[0]))[0]) \
                if np.any((lengths <= 0) | (lengths != lengths[0])) else 0
            raise DataError(f"{where}: pair {pid}: leader_length must be one positive value "
                            f"per pair, got {lengths[i]:g} at line {_line(g, i)}")
        if "spacing" in g.columns:
            gap = g["spacing"].to_numpy(float)
        else:
            gap = (g["leader_x"] - g["follower_x"] - g["leader_length"]).to_numpy(float)
        bad = (gap < 0) | (gap > MAX_GAP)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            what = "negative (the follower overlaps its leader)" if gap[i] < 0 else \
                f"absurd (> {MAX_GAP:g} m)"
            raise DataError(f"{where}: pair {pid}: gap {gap[i]:.3f} m at line {_line(g, i)} "
                            f"is {what}")
        for c in ("leader_v", "follower_v"):
            v = g[c].to_numpy(float)
            if np.any(v < 0):
                i = int(np.flatnonzero(v < 0)[0])
                raise DataError(f"{where}: pair {pid}: column {c!r} is negative ({v[i]:g}) "
                                f"at line {_line(g, i)}")
        k = len(g)
        arrs["t"][p, :k] = t
        for c in ("leader_x", "leader_v", "follower_x", "follower_v"):
            arrs[c][p, :k] = g[c].to_numpy(float)
        arrs["gap"][p, :k] = gap
        ll[p] = lengths[0]
        row = {"pair_id": pid}
        for c in META:
            if c in g.columns:
                row[c] = g[c].iloc[0]
        meta_rows.append(row)
    ids = [r["pair_id"] for r in meta_rows]
    text = any(isinstance(p, str) for p in ids)
    return PairBatch(pair_id=np.array(ids, object if text else np.int64),
                     leader_length=ll, n=n, meta=pd.DataFrame(meta_rows), source=where, **arrs)


def _check_units(batch: PairBatch, where: str) -> None:
    """Warn when the data look like feet although metres are expected."""
    vmax = float(np.nanmax(np.maximum(batch.leader_v, batch.follower_v)))
    med_len = float(np.median(batch.leader_length))
    evidence = []
    if med_len > 8.0:
        evidence.append(f"median leader_length {med_len:.1f} (cars are 3-6 m, 10-20 ft)")
    if vmax > 45.0:
        evidence.append(f"largest speed {vmax:.1f} (> 45 m/s = 162 km/h)")
    if evidence:
        warnings.warn(f"{where}: values look like feet, not metres: " + "; ".join(evidence)
                      + f". Multiply lengths, positions and speeds by {FT} to convert.",
                      UserWarning, stacklevel=3)
    if vmax > MAX_SPEED / FT:
        raise DataError(f"{where}: speeds up to {vmax:g} are implausible in m/s and in ft/s")


# ---------------------------------------------------------------------------------- NGSIM raw
def read_ngsim(path: str | Path) -> pd.DataFrame:
    """Read a raw NGSIM trajectory file.

    Parameters
    ----------
    path : str or pathlib.Path
        A CSV with a header, or the header-less whitespace separated ``trajectories-*.txt``
        layout (feet, ft/s).

    Returns
    -------
    pandas.DataFrame
        At least the columns of ``NGSIM_COLUMNS``, numeric.

    Raises
    ------
    DataError
        For a missing, unreadable or incomplete file.
    """
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such file")
    try:
        head = pd.read_csv(path, nrows=1, header=None, sep=None, engine="python")
        first = str(head.iloc[0, 0]).strip()
        if first.replace(".", "", 1).isdigit():
            df = pd.read_csv(path, header=None, sep=r"\s+|,", engine="python")
            if df.shape[1] < len(_NGSIM_TXT_ORDER):
                raise DataError(f"{path}: a header-less NGSIM file needs "
                                f"{len(_NGSIM_TXT_ORDER)} columns, found {df.shape[1]}")
            df = df.iloc[:, : len(_NGSIM_TXT_ORDER)]
            df.columns = list(_NGSIM_TXT_ORDER)
        else:
            df = pd.read_csv(path, sep=None, engine="python")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as exc:
        raise DataError(f"{path}: cannot be read ({exc})") from None
    df.columns = [str(c).strip() for c in df.columns]
    missing = [c for c in NGSIM_COLUMNS if c not in df.columns]
    if missing:
        raise DataError(f"{path}: missing NGSIM column(s) {missing}; found {list(df.columns)}")
    numeric_columns(df, NGSIM_COLUMNS, path)
    return df


def extract_ngsim_pairs(
    path: str | Path | pd.DataFrame,
    *,
    min_duration: float = 60.0,
    cars_only: bool = True,
    min_initial_dv: float | None = None,
    dt: float = 0.1,
    period: str | None = None,
) -> pd.DataFrame:
    """Extract leader-follower pairs from raw NGSIM trajectories (paper §5.1 filters).

    A pair is a maximal run of consecutive frames in which the follower keeps the same
    ``Preceding`` vehicle and both stay in the same lane. Feet are converted to metres.

    Parameters
    ----------
    path : str, pathlib.Path or pandas.DataFrame
        A raw NGSIM file (``read_ngsim``) or its rows.
    min_duration : float
        Shortest pair kept (s).
    cars_only : bool
        Keep only pairs of two passenger cars (``v_Class`` 2).
    min_initial_dv : float or None
        Smallest initial |v_follower - v_leader| kept (m/s; the paper used 5 m/s after Ossen
        & Hoogendoorn 2011); None: no such filter.
    dt : float
        Frame period (s).
    period : str or None
        Written to the ``period`` column.

    Returns
    -------
    pandas.DataFrame
        A tidy frame with the columns of the pair CSV (``spacing`` = gap, m).

    Raises
    ------
    DataError
        For an unreadable file or a vehicle appearing twice in a frame.
    """
    if isinstance(path, pd.DataFrame):
        raw, where = path, "<DataFrame>"
    else:
        raw, where = read_ngsim(path), str(path)
    raw = raw.sort_values(["Vehicle_ID", "Frame_ID"]).reset_index(drop=True)
    key = raw.set_index(["Vehicle_ID", "Frame_ID"])
    if key.index.duplicated().any():
        vid, fr = key.index[key.index.duplicated()][0]
        raise DataError(f"{where}: vehicle {vid} appears twice in frame {fr}")
    lookup = key[["Local_Y", "v_Vel", "v_Length", "v_Class", "Lane_ID"]]
    rows = []
    next_id = 0
    for vid, g in raw.groupby("Vehicle_ID", sort=True):
        f = g["Frame_ID"].to_numpy()
        lead = g["Preceding"].to_numpy()
        lane = g["Lane_ID"].to_numpy()
        brk = np.flatnonzero((np.diff(f) != 1) | (np.diff(lead) != 0) | (np.diff(lane) != 0)) + 1
        for seg in np.split(np.arange(len(g)), brk):
            lid = int(lead[seg[0]])
            if lid <= 0 or (len(seg) - 1) * dt < min_duration - 1e-9:
                continue
            idx = pd.MultiIndex.from_arrays([np.full(len(seg), lid), f[seg]])
            ld = lookup.reindex(idx)
            ok = ld["Local_Y"].notna().to_numpy() & (ld["Lane_ID"].to_numpy() == lane[seg])
            # keep the longest stretch in which the leader is present in the same lane
            if not ok.all():
                runs = np.split(np.arange(len(seg)), np.flatnonzero(np.diff(ok.astype(int))) + 1)
                runs = [r for r in runs if ok[r[0]]]
                if not runs:
                    continue
                r = max(runs, key=len)
                seg, ld = seg[r], ld.iloc[r]
                if (len(seg) - 1) * dt < min_duration - 1e-9:
                    continue
            fol = g.iloc[seg]
            if cars_only and not ((fol["v_Class"] == 2).all() and (ld["v_Class"] == 2).all()):
                continue
            fv = fol["v_Vel"].to_numpy(float) * FT
            lv = ld["v_Vel"].to_numpy(float) * FT
            if min_initial_dv is not None and abs(fv[0] - lv[0]) < min_initial_dv:
                continue
            L = float(ld["v_Length"].iloc[0]) * FT
            lx = ld["Local_Y"].to_numpy(float) * FT
            fx = fol["Local_Y"].to_numpy(float) * FT
            rows.append(pd.DataFrame({
                "pair_id": next_id, "period": period if period is not None else "",
                "leader_id": lid, "follower_id": int(vid), "lane": lane[seg[0]],
                "t": np.round((f[seg] - f[seg[0]]) * dt, 6), "leader_x": lx, "leader_v": lv,
                "leader_length": L, "follower_x": fx, "follower_v": fv,
                "spacing": lx - fx - L}))
            next_id += 1
    cols = ["pair_id", "period", "leader_id", "follower_id", "lane", "t", "leader_x",
            "leader_v", "leader_length", "follower_x", "follower_v", "spacing"]
    if not rows:
        return pd.DataFrame(columns=cols)
    return pd.concat(rows, ignore_index=True)[cols]


def load_ngsim_pairs(path: str | Path, **filters: Any) -> PairBatch:
    """Pairs extracted from a raw NGSIM file, as a batch.

    Parameters
    ----------
    path : str or pathlib.Path
        The raw NGSIM file.
    **filters : Any
        Keyword arguments of ``extract_ngsim_pairs``.

    Returns
    -------
    PairBatch
        The extracted pairs.

    Raises
    ------
    DataError
        When no pair passes the filters.
    """
    df = extract_ngsim_pairs(path, **filters)
    if len(df) == 0:
        raise DataError(f"{path}: no leader-follower pair passes the filters {filters or ''}")
    return load_pairs(str(path), frame=df)


def is_ngsim_raw(path: str | Path) -> bool:
    """Whether a file looks like raw NGSIM trajectories rather than a pair CSV.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    bool
        True for a header naming ``Vehicle_ID`` or a numeric header-less NGSIM layout.
    """
    try:
        head = pd.read_csv(path, nrows=2, header=None, sep=None, engine="python")
    except Exception:  # unreadable: let load_pairs report it
        return False
    first = [str(x).strip() for x in head.iloc[0]]
    if "Vehicle_ID" in first:
        return True
    return first[0].replace(".", "", 1).isdigit() and head.shape[1] >= len(_NGSIM_TXT_ORDER)


def load_any(path: str | Path | None = None, **kwargs: Any) -> PairBatch:
    """Load a pair CSV or extract pairs from a raw NGSIM file, whichever ``path`` is.

    Parameters
    ----------
    path : str, pathlib.Path or None
        The file; None: the bundled sample.
    **kwargs : Any
        Options of ``load_pairs`` or ``extract_ngsim_pairs`` (``pairs`` and
        ``limit`` apply to both).

    Returns
    -------
    PairBatch
        The pairs.
    """
    if path is not None and Path(path).exists() and is_ngsim_raw(path):
        ngsim_keys = {"min_duration", "cars_only", "min_initial_dv", "dt", "period"}
        batch = load_ngsim_pairs(path, **{k: v for k, v in kwargs.items() if k in ngsim_keys})
        if kwargs.get("pairs") is not None:
            batch = batch.select(kwargs["pairs"])
        if kwargs.get("limit") is not None:
            batch = batch.subset(slice(0, int(kwargs["limit"])))
        return batch
    keys = {"paper_filter", "pairs", "limit", "expect_units"}
    return load_pairs(path, **{k: v for k, v in kwargs.items() if k in keys})


def _quantiles(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"min": float("nan"), "median": float("nan"), "mean": float("nan"),
                "max": float("nan")}
    return {"min": float(x.min()), "median": float(np.median(x)), "mean": float(x.mean()),
            "max": float(x.max())}


def _label(x: Any) -> str:
    """A metadata value as text: integral floats without '.0', missing as 'unknown'."""
    if x is None or (isinstance(x, float) and not np.isfinite(x)) or str(x).strip() == "":
        return "unknown"
    if isinstance(x, (float, np.floating)) and float(x).is_integer():
        return str(int(x))
    return str(x)


def describe_pairs(batch: Any) -> dict[str, Any]:
    """Figures that describe a pair batch.

    Parameters
    ----------
    batch : PairBatch
        Pairs as loaded by ``idmts_env.calibration.load_pairs``.

    Returns
    -------
    dict
        ``pairs``, ``samples``, ``hours``; ``followers`` and ``leaders`` (distinct vehicles,
        when the file names them); ``dt`` (s); ``duration_s``, ``follower_speed_ms`` (per-pair
        mean follower speed, m/s), ``gap_m`` (every observed gap, m), each as min, median,
        mean and max; ``standstill_share`` (share of samples with a follower speed below
        0.5 m/s); ``periods`` and ``lanes`` (pairs per value) and ``paper_filter`` (pairs
        flagged), when present.
    """
    valid = np.isfinite(batch.t)
    dur = batch.duration
    steps = np.diff(batch.t, axis=1)
    steps = steps[np.isfinite(steps)]
    fv = np.where(valid, batch.follower_v, np.nan)
    with np.errstate(invalid="ignore"):
        mean_v = np.nanmean(fv, axis=1)
    out: dict[str, Any] = {
        "source": batch.source,
        "pairs": len(batch),
        "samples": int(batch.n.sum()),
        "hours": float(dur.sum() / 3600.0),
        "dt": float(np.median(steps)) if steps.size else float("nan"),
        "duration_s": _quantiles(dur),
        "follower_speed_ms": _quantiles(mean_v),
        "gap_m": _quantiles(batch.gap[valid]),
        "standstill_share": float(np.mean(fv[valid] < 0.5)) if valid.any() else 0.0,
        "pairs_at_least_60s": int(np.sum(dur >= PAPER_MIN_DURATION - 1e-9)),
    }
    meta = batch.meta
    periods = [_label(x) for x in meta["period"]] if "period" in meta else [""] * len(meta)
    for col, key in (("follower_id", "followers"), ("leader_id", "leaders")):
        if col in meta:  # NGSIM vehicle ids are unique within a period only
            out[key] = len({(p, _label(x)) for p, x in zip(periods, meta[col], strict=True)})
    for col in ("period", "lane"):
        if col in meta:
            labels = [_label(x) for x in meta[col]]
            values, counts = np.unique(labels, return_counts=True)
            out[col + "s"] = {str(k): int(c) for k, c in zip(values, counts, strict=True)}
    if "paper_filter" in meta:
        pf = meta["paper_filter"]
        if pf.dtype != bool:
            pf = pf.astype(str).str.lower().isin(["true", "1", "yes"])
        out["paper_filter"] = int(pf.sum())
    return out
