"""idmts-env: IDMTS human drivers who adapt to workload, for traffic-flow and RL research.

Importing the package registers its Gymnasium environment ids (idempotently). The names a user
needs first are importable from here, each from its module on first use:

>>> from idmts_env import DriverParams, acceleration
>>> p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=33.3, T=1.2, delta=0.8, gamma=3.0)
>>> round(float(acceleration("idm+", 1000.0, 0.0, 0.0, p)), 3)  # standing, free road: a
1.0
"""

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from . import _numba_cache

_numba_cache.refresh()  # before any compiled kernel is loaded

from .registration import register_envs  # noqa: E402

try:
    __version__ = version("idmts-env")
except PackageNotFoundError:  # pragma: no cover - source tree without install
    __version__ = "0.0.0"

register_envs()

_HOME: dict[str, str] = {
    "DriverParams": "models", "acceleration": "models", "regime": "models",
    "task_saturation": "models", "follow_leader": "sim", "DriverPopulation": "population",
    "load_population": "population", "Impairment": "impairment",
    "make_schedule": "distraction", "IDMTSVehicle": "vehicles", "IDMPlusVehicle": "vehicles",
    "IDMTSTraffic": "wrappers", "WorkloadControl": "wrappers", "make_wrapped": "wrappers",
    "IDMTSHighwayEnv": "envs", "DistractionEnv": "envs", "PlatoonEnv": "envs",
    "NGSIMWorkloadEnv": "envs", "NGSIMWorkloadVectorEnv": "envs", "SumoEnv": "envs",
    "SumoWorkloadEnv": "envs", "HighwayFastEnv": "envs", "HighwayFastVectorEnv": "envs",
    "WorkloadV1Env": "envs", "WorkloadV1VectorEnv": "envs",
    "ENV_IDS": "registration", "INFO_KEYS": "traffic",
}
"""Public name -> the module of the package that defines it."""


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use."""
    if name in _HOME:
        return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["__version__", "register_envs", *sorted(_HOME)]
