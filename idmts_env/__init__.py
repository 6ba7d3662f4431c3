"""idmts-env: IDMTS human drivers who adapt to workload, for traffic-flow and RL research.

Importing the package registers its Gymnasium environment ids (idempotently).
"""

from importlib.metadata import PackageNotFoundError, version

from . import _numba_cache

_numba_cache.refresh()  # before any compiled kernel is loaded

from .registration import register_envs  # noqa: E402

try:
    __version__ = version("idmts-env")
except PackageNotFoundError:  # pragma: no cover - source tree without install
    __version__ = "0.0.0"

register_envs()

__all__ = ["__version__", "register_envs"]
