"""Reading the configs of the environments and wrappers.

Unknown keys are rejected by name (``check_keys``, ``CheckedConfig``), numbers checked against
their ranges (``number``, ``integer``), and populations, distraction schedules, coupled
normal/distracted driver pairs and highway-env traffic settings resolved from config values.

Nothing here imports highway-env at module level, so the ring environment stays free of it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .distraction import DistractionSchedule, make_schedule
from .models import FIELDS, DriverParams
from .population import DriverPopulation, check_population, load_population


def check_keys(config: Mapping[str, Any] | None, allowed: Iterable[str], env_name: str) -> None:
    """Reject config keys that are not allowed.

    Parameters
    ----------
    config : Mapping or None
        The user's configuration.
    allowed : Iterable of str
        The allowed keys.
    env_name : str
        The environment's class name, used in messages.

    Raises
    ------
    ValueError
        If ``config`` is not a mapping or has keys that ``allowed`` lacks (all named).
    """
    if not config:
        return
    if not isinstance(config, Mapping):
        raise ValueError(f"{env_name} config must be a mapping, got {type(config).__name__}")
    unknown = sorted(set(config) - set(allowed))
    if unknown:
        raise ValueError(f"unknown {env_name} config key(s) {unknown}; see "
                         f"{env_name}.default_config() for the allowed keys")


class CheckedConfig:
    """Mixin for highway-env environments that checks every config key.

    ``configure`` rejects keys that ``default_config()`` lacks (``ValueError`` naming them),
    then calls the subclass's ``_validate()`` on the merged config.
    """

    def configure(self, config: dict | None) -> None:
        """Merge ``config`` over the current configuration and validate it.

        Parameters
        ----------
        config : dict or None
            Keys to set.

        Raises
        ------
        ValueError
            If a key is unknown or a value is invalid.
        """
        check_keys(config, self.default_config(), type(self).__name__)
        super().configure(config)
        self._validate()

    def _validate(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


def number(config: Mapping[str, Any], key: str, low: float | None = None,
           high: float | None = None, strict: bool = False) -> float:
    """Read ``config[key]`` as a finite float in ``[low, high]``.

    Parameters
    ----------
    config : Mapping
        The configuration.
    key : str
        The key to read.
    low, high : float or None
        Bounds (None: unbounded), in the key's unit.
    strict : bool
        Exclude ``low`` itself.

    Returns
    -------
    float
        The value.

    Raises
    ------
    ValueError
        If the value is not a finite number within the bounds (the message names ``key``).
    """
    raw = config[key]
    try:
        val = float(raw)
    except (TypeError, ValueError):
        raise ValueError(f"config[{key!r}] must be a number, got {raw!r}") from None
    if not math.isfinite(val):
        raise ValueError(f"config[{key!r}] must be finite, got {raw!r}")
    if low is not None and (val <= low if strict else val < low):
        raise ValueError(f"config[{key!r}]={raw!r} must be {'>' if strict else '>='} {low}")
    if high is not None and val > high:
        raise ValueError(f"config[{key!r}]={raw!r} must be <= {high}")
    return val


def hard_braking_threshold(config: Mapping[str, Any], key: str = "hard_braking") -> float:
    """Read the hard-braking threshold: an applied acceleration (m/s2) at or below 0.

    Every env and wrapper counts a hard-braking event when a vehicle's acceleration falls
    below this value (the default -3.0 m/s2).

    Parameters
    ----------
    config : Mapping[str, Any]
        The config.
    key : str
        Its key.

    Returns
    -------
    float
        The threshold (m/s2, <= 0).

    Raises
    ------
    ValueError
        For a positive value (a deceleration magnitude), naming the sign convention.
    """
    val = number(config, key)
    if val > 0.0:
        raise ValueError(f"config[{key!r}]={config[key]!r}: the hard-braking threshold is an "
                         f"acceleration (m/s2, <= 0), e.g. {-val!r}")
    return val


def driver_overrides(value: Any, where: str) -> dict[str, float]:
    """Read DriverParams fields that override a driver (a config's ``driver``, ``ego_driver``,
    ``driver_overrides``).

    Parameters
    ----------
    value : Mapping or None
        Field -> value (SI); None: no override.
    where : str
        The config key, for error messages (e.g. ``"config['ego_driver']"``).

    Returns
    -------
    dict of str to float
        The overrides (empty for None).

    Raises
    ------
    ValueError
        For a value that is not a mapping, an unknown field (all named) or a value that is not
        a finite number.
    """
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a mapping of DriverParams fields, got {value!r}")
    bad = sorted(set(value) - set(FIELDS))
    if bad:
        raise ValueError(f"{where}: unknown field(s) {bad}; expected some of {list(FIELDS)}")
    out = {}
    for key, raw in value.items():
        try:
            val = float(raw)
        except (TypeError, ValueError):
            raise ValueError(f"{where}[{key!r}] must be a number, got {raw!r}") from None
        if isinstance(raw, bool) or not math.isfinite(val):
            raise ValueError(f"{where}[{key!r}] must be a finite number, got {raw!r}")
        out[str(key)] = val
    return out


def integer(config: Mapping[str, Any], key: str, low: int) -> int:
    """Read ``config[key]`` as an integer ``>= low`` (bool rejected).

    Parameters
    ----------
    config : Mapping
        The configuration.
    key : str
        The key to read.
    low : int
        Smallest allowed value.

    Returns
    -------
    int
        The value.

    Raises
    ------
    ValueError
        If the value is not an integer ``>= low`` (the message names ``key``).
    """
    val = config[key]
    if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < low:
        raise ValueError(f"config[{key!r}] must be an integer >= {low}, got {val!r}")
    return int(val)


def check_traffic_config(config: Mapping[str, Any], population: DriverPopulation,
                         integer_keys: Iterable[str]) -> type:
    """Check the highway-env keys that both highway-env based environments share.

    Parameters
    ----------
    config : Mapping
        The merged configuration.
    population : DriverPopulation
        The traffic's population.
    integer_keys : Iterable of str
        Keys that must be integers (>= 0 for ``vehicles_count``, else >= 1).

    Returns
    -------
    type
        The traffic's vehicle class, resolved once: ``other_vehicles_type`` if given, else the
        class bound to ``population`` (``idmts_env.vehicles.population_class``).

    Raises
    ------
    ValueError
        If a key has a bad value (the message names it).
    """
    from highway_env import utils

    from .vehicles import population_class

    for key in integer_keys:
        integer(config, key, 0 if key == "vehicles_count" else 1)
    if config["simulation_frequency"] < config["policy_frequency"]:
        raise ValueError("config['simulation_frequency'] must be >= policy_frequency")
    number(config, "duration", low=0.0, strict=True)
    number(config, "vehicles_density", low=0.0, strict=True)
    if config["other_vehicles_type"] is not None:
        try:
            return utils.class_from_path(config["other_vehicles_type"])
        except (ImportError, AttributeError, ValueError) as exc:
            raise ValueError(f"config['other_vehicles_type']: {exc}") from None
    return population_class(config["population"] if isinstance(config["population"], str)
                            else population)


def resolve_population(value: Any, where: str, model: str | None = None) -> DriverPopulation:
    """Load a population (name, path, mapping or DriverPopulation); errors name ``where``.

    Parameters
    ----------
    value : str, Path, Mapping or DriverPopulation
        The population.
    where : str
        Prefix of error messages, e.g. ``"config['population']"``.
    model : str or None
        Model the population must suit (``"idmts"`` requires an IDMTS population).

    Returns
    -------
    DriverPopulation
        The population (cached by name or path).

    Raises
    ------
    ValueError
        If it cannot be loaded or does not suit ``model``.
    """
    try:
        pop = load_population(value)
        if model is not None:
            check_population(pop, model, where)
    except (ValueError, FileNotFoundError, KeyError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None
    return pop


def population_from_config(config: Mapping[str, Any], key: str = "population",
                           model: str | None = None) -> DriverPopulation:
    """Load ``config[key]`` as a population (see ``resolve_population``).

    Parameters
    ----------
    config : Mapping
        The configuration.
    key : str
        The key holding the population.
    model : str or None
        Model the population must suit.

    Returns
    -------
    DriverPopulation
        The population.

    Raises
    ------
    ValueError
        If it cannot be loaded (the message names ``key``).
    """
    return resolve_population(config[key], f"config[{key!r}]", model)


def schedule_from_config(config: Mapping[str, Any], key: str = "distraction"
                         ) -> DistractionSchedule:
    """Build ``config[key]`` as a distraction schedule.

    Parameters
    ----------
    config : Mapping
        The configuration.
    key : str
        The key holding a ``make_schedule`` config or a schedule.

    Returns
    -------
    DistractionSchedule
        The schedule (its distracted population, if any, is checked to load).

    Raises
    ------
    ValueError
        If the schedule or its distracted population is invalid (the message names ``key``).
    """
    try:
        sched = make_schedule(config[key])
    except (ValueError, FileNotFoundError) as exc:
        raise ValueError(f"config[{key!r}]: {exc}") from None
    if sched.switches and not isinstance(sched.distracted, DriverParams):
        resolve_population(sched.distracted, f"config[{key!r}]")
    return sched


def paired_drivers(normal: DriverPopulation | DriverParams,
                   distracted: DriverPopulation | DriverParams | None, n: int,
                   rng: np.random.Generator) -> tuple[DriverParams, DriverParams | None]:
    """Draw ``n`` drivers from ``normal`` and, with the same uniforms, from ``distracted``.

    With identical parameter lists both draws are quantile-coupled (a driver keeps its rank in
    every parameter when distracted), as one driver calibrated twice in the paper (Tables 3-4).
    One seed is drawn from ``rng`` whatever the sources.

    Parameters
    ----------
    normal : DriverPopulation or DriverParams
        Source of the normal drivers (DriverParams are returned as they are).
    distracted : DriverPopulation, DriverParams or None
        Source of the distracted parameter sets (None: none).
    n : int
        Number of drivers.
    rng : numpy.random.Generator
        Generator the common seed is drawn from.

    Returns
    -------
    tuple
        The normal drivers and the distracted ones (or None).
    """
    seed = int(rng.integers(0, 2**63 - 1))

    def draw(source: DriverPopulation | DriverParams) -> DriverParams:
        if isinstance(source, DriverParams):
            return source
        return source.sample(n, np.random.default_rng(seed))

    return draw(normal), (None if distracted is None else draw(distracted))


__all__ = ["CheckedConfig", "check_keys", "check_traffic_config", "driver_overrides",
           "hard_braking_threshold",
           "integer", "number",
           "paired_drivers", "population_from_config", "resolve_population",
           "schedule_from_config"]
