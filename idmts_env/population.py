"""Driver populations: per-driver parameter distributions read from YAML.

A population file describes how to draw one ``DriverParams`` per driver::

    name: ngsim_i80
    model: idmts                      # "idm+" | "idmts"
    source: "Kashifi, IDMTS paper, Table 5 (NGSIM I-80)"
    units: {v0: km/h}                 # optional; default SI
    bounds: {s0: [0.5, 10.0]}         # optional; overrides the Table 2 bounds per field
    parameters:
      a: {dist: truncnorm, mean: 2.31, std: 1.15, min: 0.72, max: 4.00}
      gamma: {dist: categorical, values: [1, 2, 3, 4], probs: [0.18, 0.12, 0.40, 0.30]}
      capacity: {value: 1.0}          # or {dist: fixed, value: 1.0}
    correlation:                      # optional Gaussian copula over some parameters
      fields: [a, b]
      matrix: [[1.0, 0.3], [0.3, 1.0]]

or, as calibration writes it (``population_<model>.yaml``), a bootstrap over fitted drivers::

    name: calibrated_idmts
    model: idmts
    source: "..."
    dist: empirical
    samples: [{a: 1.2, b: 2.0, s0: 2.1, v0: 25.0, T: 1.1, delta: 0.5, gamma: 3}, ...]
    parameters: {capacity: {value: 1.0}}   # optional, for fields the samples lack

Either layout may add ``impairment:`` (any value ``idmts_env.impairment.impairment_from_config``
reads, e.g. ``{phone_call: {reaction_delay: 0.4}}`` for a population of older drivers): how
secondary tasks impair this population's drivers, used by the environments and wrappers whenever
their own ``impairment`` is not set.

Distributions (every draw is truncated to the bounds of its field: the paper's Table 2 unless
``bounds`` overrides them, intersected with the distribution's own ``min``/``max``):

- ``truncnorm``: a normal truncated to [min, max], given either by ``mean`` and ``std``, the
  moments of the *truncated* distribution (what the draws have; the location and scale of the
  underlying normal are solved for, and moments no truncated normal on [min, max] reaches are
  an error naming the largest std it can have), or by ``loc`` and ``scale``, the location and
  scale of the underlying normal. The paper's tables give the mean and std of calibrated
  values that pile up at the bounds (a = 4.0 m/s2): no truncated normal has them, so the
  bundled populations transcribe the tables as ``loc``/``scale`` and their draws' moments
  differ from the tables' (their files say by how much).
- ``uniform``: ``min``, ``max``.
- ``lognormal``: ``mean``, ``std`` of the variable itself (moments matched), truncated.
- ``categorical``: ``values``, ``probs`` (summing to 1).
- ``fixed``: ``value`` (a bare ``{value: x}`` or a plain number means the same).
- ``empirical`` (top level): bootstrap whole rows of ``samples``, so the dependence between a
  driver's parameters is kept; ``jitter: h`` (optional, default 0) adds to each continuous
  field a normal kernel of sd h times its bound width, reflected into the bounds (a smoothed
  bootstrap; integer-valued fields such as a categorical gamma are not jittered).

Fields the file does not give take the DriverParams defaults (delta 0, gamma 1, capacity 1);
a, b, s0, v0 and T must be given. Anything malformed raises ``ValueError`` naming the key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.special import ndtr, ndtri

from .models import FIELDS, IDM_FIELDS, KMH, TABLE2_BOUNDS, DriverParams, model_name
from .paths import config_path
from .stats import lognormal_params

POPULATION_MODELS = ("idm+", "idmts")
"""Models a population can drive (IDM drivers have no population)."""
TOP_KEYS = ("name", "model", "source", "units", "bounds", "parameters", "correlation", "dist",
            "samples", "jitter", "notes", "impairment")
DISTS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # dist: (required keys, optional keys)
    "truncnorm": ((), ("mean", "std", "loc", "scale", "min", "max")),
    "normal": ((), ("mean", "std", "loc", "scale", "min", "max")),
    "uniform": (("min", "max"), ()),
    "lognormal": (("mean", "std"), ("min", "max")),
    "categorical": (("values", "probs"), ()),
    "fixed": (("value",), ()),
}
UNIT_FACTORS: dict[str, float] = {"km/h": KMH, "kmh": KMH, "m/s": 1.0, "si": 1.0}
# Fields that are speeds (the only ones a unit conversion applies to).
_SPEED_FIELDS = ("v0",)
# Admissible bounds of fields Table 2 does not bound.
_EXTRA_BOUNDS = {"capacity": (1e-6, 1e6)}


def _bounds_of(name: str) -> tuple[float, float]:
    return TABLE2_BOUNDS.get(name, _EXTRA_BOUNDS.get(name, (-math.inf, math.inf)))


def _num(where: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{where} must be finite, got {value!r}")
    return out


def _truncnorm_moments(loc: float, scale: float, lo: float, hi: float) -> tuple[float, float]:
    """Mean and sd of N(loc, scale^2) truncated to [lo, hi] (closed form)."""
    from scipy.stats import truncnorm

    a, b = (lo - loc) / scale, (hi - loc) / scale
    m, v = truncnorm.stats(a, b, loc=loc, scale=scale, moments="mv")
    return float(m), float(math.sqrt(max(float(v), 0.0)))


def _truncnorm_for_moments(mean: float, std: float, lo: float, hi: float, where: str
                           ) -> tuple[float, float]:
    """(loc, scale) of the normal whose truncation to [lo, hi] has this mean and std."""
    from scipy.optimize import least_squares

    width = hi - lo if math.isfinite(hi - lo) else max(abs(mean), std, 1.0) * 10
    if not lo < mean < hi:
        raise ValueError(f"{where}.mean={mean:g} (SI) lies outside [{lo:g}, {hi:g}]")
    if math.isfinite(hi - lo) and std >= (hi - lo) / math.sqrt(12.0):
        raise ValueError(f"{where}: std {std:g} (SI) is not reachable by a normal truncated to "
                         f"[{lo:g}, {hi:g}] (at most {(hi - lo) / math.sqrt(12.0):.4g}, the "
                         "uniform's); give loc/scale of the underlying normal instead, or "
                         "use dist: uniform")

    def resid(z: np.ndarray) -> np.ndarray:
        m, sd = _truncnorm_moments(z[0], math.exp(z[1]), lo, hi)
        return np.array([(m - mean) / width, (sd - std) / width])

    sol = least_squares(resid, [mean, math.log(std)], xtol=1e-14, ftol=1e-14, gtol=1e-14,
                        bounds=([lo - 50 * width, math.log(std) - 10],
                                [hi + 50 * width, math.log(std) + 10]))
    if np.max(np.abs(sol.fun)) > 1e-7:
        raise ValueError(f"{where}: no normal truncated to [{lo:g}, {hi:g}] has mean "
                         f"{mean:g} and std {std:g} (SI); give loc/scale instead")
    return float(sol.x[0]), float(math.exp(sol.x[1]))


class _Marginal:
    """One parameter's distribution, in SI, already truncated to [lo, hi]."""

    def __init__(self, field: str, spec: Any, factor: float, bounds: tuple[float, float],
                 where: str) -> None:
        self.field = field
        if not isinstance(spec, Mapping):
            spec = {"dist": "fixed", "value": spec}
        spec = dict(spec)
        dist = spec.pop("dist", "fixed" if "value" in spec else None)
        if dist not in DISTS:
            raise ValueError(f"{where}.dist: unknown distribution {dist!r}; expected one of "
                             f"{sorted(DISTS)} (or 'empirical' at the top level)")
        required, optional = DISTS[dist]
        unknown = sorted(set(spec) - set(required) - set(optional))
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown} for dist {dist!r}; "
                             f"allowed {list(required + optional)}")
        missing = [k for k in required if k not in spec]
        if missing:
            raise ValueError(f"{where}: missing key(s) {missing} for dist {dist!r}")
        self.dist = "truncnorm" if dist == "normal" else dist
        lo, hi = bounds
        if dist in ("truncnorm", "normal", "lognormal", "uniform"):
            if "min" in spec:
                lo = max(lo, _num(f"{where}.min", spec["min"]) * factor)
            if "max" in spec:
                hi = min(hi, _num(f"{where}.max", spec["max"]) * factor)
            if not lo < hi:
                raise ValueError(f"{where}: empty range [{lo:g}, {hi:g}] (SI) after truncating "
                                 f"to the bounds {bounds}")
        self.lo, self.hi = lo, hi
        if self.dist == "truncnorm":
            self._truncnorm(spec, factor, where)
        elif self.dist == "lognormal":
            self.mean = _num(f"{where}.mean", spec["mean"]) * factor
            self.std = _num(f"{where}.std", spec["std"]) * factor
            if self.std <= 0:
                raise ValueError(f"{where}.std must be > 0, got {spec['std']!r}")
            if self.dist == "lognormal":
                if self.mean <= 0:
                    raise ValueError(f"{where}.mean must be > 0 for lognormal")
                self._mu, self._sigma = lognormal_params(self.mean, self.std)
                zlo = (math.log(lo) - self._mu) / self._sigma if lo > 0 else -math.inf
                zhi = (math.log(hi) - self._mu) / self._sigma if hi < math.inf else math.inf
            else:
                zlo, zhi = (lo - self.mean) / self.std, (hi - self.mean) / self.std
            self._plo, self._phi = float(ndtr(zlo)), float(ndtr(zhi))
            if not self._phi - self._plo > 1e-12:
                raise ValueError(f"{where}: the range [{lo:g}, {hi:g}] has no probability mass "
                                 f"under the {dist} distribution")
        elif self.dist == "categorical":
            vals, probs = spec["values"], spec["probs"]
            if not isinstance(vals, list) or not isinstance(probs, list) or not vals:
                raise ValueError(f"{where}: values and probs must be non-empty lists")
            if len(vals) != len(probs):
                raise ValueError(f"{where}: {len(vals)} values but {len(probs)} probs")
            self.values = np.array([_num(f"{where}.values", v) * factor for v in vals])
            self.probs = np.array([_num(f"{where}.probs", p) for p in probs])
            if np.any(self.probs < 0) or abs(self.probs.sum() - 1.0) > 1e-6:
                raise ValueError(f"{where}.probs must be >= 0 and sum to 1, got {probs}")
            self.probs = self.probs / self.probs.sum()
            bad = (self.values < lo) | (self.values > hi)
            if np.any(bad):
                raise ValueError(f"{where}.values {self.values[bad].tolist()} lie outside the "
                                 f"bounds [{lo:g}, {hi:g}] (SI)")
            self._cdf = np.cumsum(self.probs)
        elif self.dist == "fixed":
            self.value = _num(f"{where}.value", spec["value"]) * factor
            if not lo <= self.value <= hi:
                raise ValueError(f"{where}.value={self.value:g} (SI) lies outside the bounds "
                                 f"[{lo:g}, {hi:g}]")
        self.spec_si = self._spec_si()

    def _truncnorm(self, spec: dict[str, Any], factor: float, where: str) -> None:
        """Location and scale of the underlying normal from loc/scale or matched moments."""
        by_moments = "mean" in spec or "std" in spec
        by_loc = "loc" in spec or "scale" in spec
        if by_moments == by_loc or (by_moments and not {"mean", "std"} <= set(spec)) or (
                by_loc and not {"loc", "scale"} <= set(spec)):
            raise ValueError(f"{where}: truncnorm needs either mean and std (moments after "
                             "truncation) or loc and scale (the underlying normal)")
        lo, hi = self.lo, self.hi
        if by_loc:
            self.mean = _num(f"{where}.loc", spec["loc"]) * factor
            self.std = _num(f"{where}.scale", spec["scale"]) * factor
            if self.std <= 0:
                raise ValueError(f"{where}.scale must be > 0, got {spec['scale']!r}")
            self.given = "loc"
        else:
            m = _num(f"{where}.mean", spec["mean"]) * factor
            sd = _num(f"{where}.std", spec["std"]) * factor
            if sd <= 0:
                raise ValueError(f"{where}.std must be > 0, got {spec['std']!r}")
            self.mean, self.std = _truncnorm_for_moments(m, sd, lo, hi, where)
            self.given = "moments"
        zlo, zhi = (lo - self.mean) / self.std, (hi - self.mean) / self.std
        self._plo, self._phi = float(ndtr(zlo)), float(ndtr(zhi))
        if not self._phi - self._plo > 1e-12:
            raise ValueError(f"{where}: the range [{lo:g}, {hi:g}] has no probability mass "
                             "under the truncnorm distribution")

    def moments(self) -> tuple[float, float]:
        """Mean and standard deviation of the draws (SI), exact for every distribution."""
        if self.dist == "fixed":
            return self.value, 0.0
        if self.dist == "uniform":
            return 0.5 * (self.lo + self.hi), (self.hi - self.lo) / math.sqrt(12.0)
        if self.dist == "categorical":
            m = float(self.probs @ self.values)
            return m, float(math.sqrt(max(self.probs @ (self.values - m) ** 2, 0.0)))
        if self.dist == "truncnorm":
            return _truncnorm_moments(self.mean, self.std, self.lo, self.hi)
        u = (np.arange(20000) + 0.5) / 20000  # lognormal: midpoint rule on the quantiles
        x = self.ppf(u)
        return float(x.mean()), float(x.std())

    def _spec_si(self) -> dict[str, Any]:
        if self.dist == "truncnorm":
            return {"dist": "truncnorm", "loc": self.mean, "scale": self.std, "min": self.lo,
                    "max": self.hi}
        if self.dist == "lognormal":
            return {"dist": self.dist, "mean": self.mean, "std": self.std, "min": self.lo,
                    "max": self.hi}
        if self.dist == "uniform":
            return {"dist": "uniform", "min": self.lo, "max": self.hi}
        if self.dist == "categorical":
            return {"dist": "categorical", "values": self.values.tolist(),
                    "probs": self.probs.tolist()}
        return {"dist": "fixed", "value": self.value}

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF of the truncated distribution at u in (0, 1)."""
        if self.dist == "fixed":
            return np.full(u.shape, self.value)
        if self.dist == "uniform":
            return self.lo + (self.hi - self.lo) * u
        if self.dist == "categorical":
            idx = np.minimum(np.searchsorted(self._cdf, u, side="right"), len(self.values) - 1)
            return self.values[idx]
        z = ndtri(self._plo + (self._phi - self._plo) * u)
        if self.dist == "lognormal":
            x = np.exp(self._mu + self._sigma * z)
        else:
            x = self.mean + self.std * z
        return np.clip(x, self.lo, self.hi)


class DriverPopulation:
    """A distribution of drivers; ``sample`` draws a batch of ``DriverParams``.

    Build one with ``from_yaml``, ``from_dict`` or
    ``load_population``; the constructor is internal.

    Attributes
    ----------
    name : str
        Label.
    model : {"idm+", "idmts"}
        The law the parameters are for.
    source : str
        Where the numbers come from.
    bounds : dict of (float, float)
        Truncation bounds per field (SI).
    impairment : TaskImpairments or None
        How tasks impair these drivers (``idmts_env.impairment``); None: not set.
    """

    def __init__(self, name: str, model: str, source: str, marginals: dict[str, _Marginal],
                 samples: dict[str, np.ndarray] | None = None,
                 correlation: tuple[list[str], np.ndarray] | None = None,
                 bounds: dict[str, tuple[float, float]] | None = None, notes: str = "",
                 impairment: Any = None, jitter: float = 0.0) -> None:
        from .impairment import impairment_from_config

        self.impairment_config = impairment
        self.impairment = impairment_from_config(impairment, "impairment")
        self.name = name
        self.model = model
        self.source = source
        self.notes = notes
        self._marginals = marginals
        self._samples = samples
        self._correlation = correlation
        self.bounds = dict(bounds or {})
        self.jitter = float(jitter)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_yaml(cls, path_or_name: str | Path) -> DriverPopulation:
        """Load a population from a YAML file.

        Parameters
        ----------
        path_or_name : str or Path
            A path, or a name under ``configs/populations`` (e.g. ``"ngsim_i80"``).

        Returns
        -------
        DriverPopulation

        Raises
        ------
        ValueError
            Naming the file and the malformed key.
        FileNotFoundError
            For an unknown name, listing the known ones.
        """
        path = config_path("populations", path_or_name)
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: not valid YAML: {exc}") from None
        if not isinstance(data, Mapping):
            raise ValueError(f"{path}: a population file must be a mapping")
        try:
            pop = cls.from_dict(data)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        return pop

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DriverPopulation:
        """Build from a mapping of the YAML layout (see the module docstring).

        Parameters
        ----------
        d : mapping
            The population's keys (``name``, ``model``, ``parameters``, ...).

        Returns
        -------
        DriverPopulation

        Raises
        ------
        ValueError
            Naming the malformed or unknown key.
        """
        if not isinstance(d, Mapping):
            raise ValueError(f"population must be a mapping, got {type(d).__name__}")
        unknown = sorted(set(d) - set(TOP_KEYS))
        if unknown:
            raise ValueError(f"unknown population key(s) {unknown}; allowed {list(TOP_KEYS)}")
        name = str(d.get("name", "population"))
        try:
            model = model_name(d.get("model", "idmts"))
        except ValueError:
            model = None
        if model not in POPULATION_MODELS:
            raise ValueError(f"model: {d.get('model')!r} is not one of {list(POPULATION_MODELS)}")
        source = str(d.get("source", ""))
        units = d.get("units") or {}
        if not isinstance(units, Mapping):
            raise ValueError("units must be a mapping field -> unit")
        factors = {}
        for field, unit in units.items():
            if field not in FIELDS:
                raise ValueError(f"units.{field}: unknown field; expected one of {list(FIELDS)}")
            key = str(unit).lower().replace(" ", "")
            if key not in UNIT_FACTORS or (field not in _SPEED_FIELDS and UNIT_FACTORS[key] != 1):
                raise ValueError(f"units.{field}: unsupported unit {unit!r}")
            factors[field] = UNIT_FACTORS[key]
        bounds = {f: _bounds_of(f) for f in FIELDS}
        for field, bd in (d.get("bounds") or {}).items():
            if field not in FIELDS:
                raise ValueError(f"bounds.{field}: unknown field; expected one of {list(FIELDS)}")
            if not isinstance(bd, (list, tuple)) or len(bd) != 2:
                raise ValueError(f"bounds.{field} must be [min, max]")
            f = factors.get(field, 1.0)
            lo, hi = (_num(f"bounds.{field}", x) * f for x in bd)
            if not lo < hi:
                raise ValueError(f"bounds.{field}: min must be < max, got {bd}")
            bounds[field] = (lo, hi)

        params = d.get("parameters") or {}
        if not isinstance(params, Mapping):
            raise ValueError("parameters must be a mapping field -> distribution")
        marginals: dict[str, _Marginal] = {}
        for field, spec in params.items():
            if field not in FIELDS:
                raise ValueError(f"parameters.{field}: unknown parameter; expected one of "
                                 f"{list(FIELDS)}")
            marginals[field] = _Marginal(field, spec, factors.get(field, 1.0), bounds[field],
                                         f"parameters.{field}")

        samples = None
        dist = d.get("dist")
        if dist is not None and dist != "empirical":
            raise ValueError(f"dist: top-level dist must be 'empirical', got {dist!r}")
        if (dist == "empirical") != ("samples" in d):
            raise ValueError("dist: 'empirical' and samples: must be given together")
        if dist == "empirical":
            rows = d["samples"]
            if not isinstance(rows, list) or not rows:
                raise ValueError("samples must be a non-empty list of per-driver mappings")
            cols: dict[str, list[float]] = {}
            keys = None
            for i, row in enumerate(rows):
                if not isinstance(row, Mapping):
                    raise ValueError(f"samples[{i}] must be a mapping")
                bad = sorted(set(row) - set(FIELDS))
                if bad:
                    raise ValueError(f"samples[{i}]: unknown field(s) {bad}")
                rk = {k for k, v in row.items() if v is not None}
                if keys is None:
                    keys = rk
                elif rk != keys:
                    raise ValueError(f"samples[{i}]: fields {sorted(rk)} differ from samples[0]'s "
                                     f"{sorted(keys)}")
                for k in rk:
                    cols.setdefault(k, []).append(
                        _num(f"samples[{i}].{k}", row[k]) * factors.get(k, 1.0))
            clash = sorted(set(cols) & set(marginals))
            if clash:
                raise ValueError(f"parameters: field(s) {clash} are given by samples too")
            samples = {k: np.array(v) for k, v in cols.items()}
            for k, arr in samples.items():
                lo, hi = bounds[k]
                if np.any(arr < lo - 1e-9) or np.any(arr > hi + 1e-9):
                    i = int(np.argmax((arr < lo - 1e-9) | (arr > hi + 1e-9)))
                    raise ValueError(f"samples[{i}].{k}={arr[i]:g} (SI) lies outside the bounds "
                                     f"[{lo:g}, {hi:g}]; widen them with bounds.{k}")

        given = set(marginals) | set(samples or {})
        needed = IDM_FIELDS + (("delta", "gamma") if model == "idmts" else ())
        missing = [f for f in needed if f not in given]
        if missing:
            raise ValueError(f"parameters: missing {missing} for model {model!r}")

        correlation = None
        corr = d.get("correlation")
        if corr is not None:
            if samples is not None:
                raise ValueError("correlation: not allowed with dist: empirical (the bootstrap "
                                 "keeps the samples' own correlation)")
            if not isinstance(corr, Mapping) or set(corr) != {"fields", "matrix"}:
                raise ValueError("correlation must be a mapping with keys 'fields' and 'matrix'")
            cf = list(corr["fields"])
            for f in cf:
                if f not in marginals:
                    raise ValueError(f"correlation.fields: {f!r} is not in parameters")
            try:
                mat = np.array(corr["matrix"], dtype=float)
            except (TypeError, ValueError):
                raise ValueError("correlation.matrix must be a numeric matrix") from None
            if mat.shape != (len(cf), len(cf)) or not np.allclose(mat, mat.T) or \
                    not np.allclose(np.diag(mat), 1.0):
                raise ValueError("correlation.matrix must be a symmetric matrix with unit "
                                 f"diagonal of shape ({len(cf)}, {len(cf)})")
            try:
                np.linalg.cholesky(mat)
            except np.linalg.LinAlgError:
                raise ValueError("correlation.matrix is not positive definite") from None
            correlation = (cf, mat)
        jitter = d.get("jitter", 0.0)
        if jitter and samples is None:
            raise ValueError("jitter: only with dist: empirical")
        jitter = _num("jitter", jitter)
        if not 0.0 <= jitter <= 0.5:
            raise ValueError(f"jitter must be in [0, 0.5] (a share of the bound width), got "
                             f"{d.get('jitter')!r}")
        return cls(name, model, source, marginals, samples, correlation,
                   {f: bounds[f] for f in FIELDS}, str(d.get("notes", "")),
                   d.get("impairment"), jitter)

    # -- use ----------------------------------------------------------------------------------
    @property
    def fields(self) -> tuple[str, ...]:
        """Fields the population draws (others take the DriverParams defaults)."""
        return tuple(f for f in FIELDS if f in self._marginals or f in (self._samples or {}))

    def sample(self, n: int, rng: np.random.Generator) -> DriverParams:
        """Draw ``n`` drivers.

        Parameters
        ----------
        n : int
            Number of drivers.
        rng : numpy.random.Generator
            Source of the draws.

        Returns
        -------
        DriverParams
            Fields of shape (n,), SI.
        """
        if int(n) != n or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        n = int(n)
        out: dict[str, np.ndarray] = {}
        if self._samples is not None:
            m = len(next(iter(self._samples.values())))
            idx = rng.integers(0, m, size=n)
            for f in FIELDS:
                if f in self._samples:
                    out[f] = self._samples[f][idx].copy()
            if self.jitter > 0:
                for f in FIELDS:  # smoothed bootstrap, reflected into the bounds
                    col = self._samples.get(f)
                    if col is None or np.all(col == np.round(col)):
                        continue
                    lo, hi = self.bounds.get(f, _bounds_of(f))
                    x = out[f] + self.jitter * (hi - lo) * rng.standard_normal(n)
                    x = np.where(x < lo, 2 * lo - x, x)
                    out[f] = np.clip(np.where(x > hi, 2 * hi - x, x), lo, hi)
        u: dict[str, np.ndarray] = {}
        if self._correlation is not None:
            cf, mat = self._correlation
            z = rng.standard_normal((n, len(cf))) @ np.linalg.cholesky(mat).T
            pu = np.clip(ndtr(z), 1e-12, 1 - 1e-12)
            for j, f in enumerate(cf):
                u[f] = pu[:, j]
        for f in FIELDS:  # fixed order: reproducible for a given rng state
            if f in self._marginals:
                uf = u[f] if f in u else rng.random(n)
                out[f] = self._marginals[f].ppf(uf)
        return DriverParams(**out) if n else DriverParams(
            **{f: np.zeros(0) for f in IDM_FIELDS})

    def sample_one(self, rng: np.random.Generator) -> DriverParams:
        """Draw one driver.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of the draw.

        Returns
        -------
        DriverParams
            Scalar fields, SI.
        """
        return self.sample(1, rng)[0]

    def to_dict(self) -> dict[str, Any]:
        """The population as a YAML-ready mapping.

        Returns
        -------
        dict of str to Any
            ``name``, ``model``, ``source`` and, where set, ``notes``, ``bounds`` (those that
            differ from the defaults), ``parameters``, ``correlation`` and the empirical
            samples, all in SI units; ``DriverPopulation.from_dict`` reads it back.
        """
        d: dict[str, Any] = {"name": self.name, "model": self.model, "source": self.source}
        if self.notes:
            d["notes"] = self.notes
        if self.impairment_config is not None:
            d["impairment"] = self.impairment_config
        changed = {f: list(b) for f, b in self.bounds.items() if b != _bounds_of(f)}
        if changed:
            d["bounds"] = changed
        if self._marginals:
            d["parameters"] = {f: m.spec_si for f, m in self._marginals.items()}
        if self._correlation is not None:
            d["correlation"] = {"fields": list(self._correlation[0]),
                                "matrix": self._correlation[1].tolist()}
        if self._samples is not None:
            d["dist"] = "empirical"
            if self.jitter:
                d["jitter"] = self.jitter
            m = len(next(iter(self._samples.values())))
            d["samples"] = [{k: float(v[i]) for k, v in self._samples.items()} for i in range(m)]
        return d

    def to_yaml(self, path: str | Path) -> Path:
        """Write the population (SI units) as YAML.

        Parameters
        ----------
        path : str or Path
            Output file.

        Returns
        -------
        Path
            ``path``.
        """
        path = Path(path)
        path.write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))
        return path

    def __repr__(self) -> str:
        kind = "empirical" if self._samples is not None else "parametric"
        return f"DriverPopulation(name={self.name!r}, model={self.model!r}, {kind})"


_CACHE: dict[str, DriverPopulation] = {}


def load_population(value: str | Path | Mapping[str, Any] | DriverPopulation) -> DriverPopulation:
    """A ``DriverPopulation`` from a population, a YAML name or path, or a mapping.

    Parameters
    ----------
    value : str, Path, mapping or DriverPopulation
        A population (returned as is); a name under ``configs/populations`` or a path of a YAML
        file (read once, then cached by that name or path); or a mapping of the YAML layout.

    Returns
    -------
    DriverPopulation

    Raises
    ------
    ValueError
        For any other type, or a malformed population (the message names the key).
    FileNotFoundError
        For an unknown name, listing the known ones.
    """
    if isinstance(value, DriverPopulation):
        return value
    if isinstance(value, Mapping):
        return DriverPopulation.from_dict(value)
    if isinstance(value, (str, Path)):
        key = str(value)
        if key not in _CACHE:
            _CACHE[key] = DriverPopulation.from_yaml(value)
        return _CACHE[key]
    raise ValueError(f"population must be a name, a path, a mapping or a DriverPopulation; "
                     f"got {type(value).__name__}")


def check_population(pop: DriverPopulation, model: str, where: str = "population") -> None:
    """Check that ``pop`` can drive vehicles of ``model``.

    IDMTS vehicles need an IDMTS population (an IDM+ one lacks delta and gamma); IDM+ vehicles
    take either.

    Parameters
    ----------
    pop : DriverPopulation
        The population.
    model : str
        The vehicles' model, ``"idm+"`` or ``"idmts"``.
    where : str, default "population"
        Name of the config entry, used in the error message.

    Raises
    ------
    ValueError
        Naming ``where``, the population and both models.
    """
    if model_name(model) == "idmts" and pop.model != "idmts":
        raise ValueError(f"{where}: population {pop.name!r} is for model {pop.model!r}; "
                         f"IDMTS vehicles need an 'idmts' population")


__all__ = ["DISTS", "POPULATION_MODELS", "DriverPopulation", "check_population",
           "load_population"]
