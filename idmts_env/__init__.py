"""idmts-env: IDMTS human drivers who adapt to workload, for traffic-flow and RL research.

Importing the package registers its Gymnasium environment ids (idempotently).
"""

from importlib.metadata import PackageNotFoundError, version

from .registration import register_envs

try:
    __version__ = version("idmts-env")
except PackageNotFoundError:  # pragma: no cover - source tree without install
    __version__ = "0.0.0"

register_envs()

__all__ = ["__version__", "register_envs"]
