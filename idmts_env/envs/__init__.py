"""Gymnasium environments (ids registered by ``idmts_env.registration``).

- ``idmts/highway-v1`` (``idmts_env.envs.highway``): drive amid IDMTS traffic
  (``idmts_env.wrappers.IDMTSTraffic`` over highway-env's ``highway-v0``);
- ``idmts/distraction-v1`` (``idmts_env.envs.workload``): manage an IDMTS driver's
  secondary tasks (``idmts_env.wrappers.WorkloadControl`` over the same);
- ``idmts/platoon-v1`` (``idmts_env.envs.platoon``): damp waves on a ring of IDMTS drivers;
- ``idmts/workload-v1`` and ``-v0`` (``idmts_env.envs.ngsim_workload``): manage an IDMTS
  driver's tasks behind a replayed NGSIM I-80 leader, compiled, with native vector envs;
- ``idmts/sumo-v2`` and ``idmts/sumo-workload-v2`` (``idmts_env.envs.sumo_env``): drive one
  vehicle, or manage its driver's tasks, inside a SUMO scenario amid IDMTS drivers;
- ``idmts/highway-fast-v0`` (``idmts_env.envs.highway_fast``): ``idmts/highway-v1``'s scene
  compiled, with a native vector env.

The names below are imported on first use, so that importing one environment does not import
the others (the ring does not need highway-env). Every environment reports the ``info`` keys
of ``INFO_KEYS`` (``idmts_env.traffic``) and lists its non-learning baselines in a
``baselines()`` class method.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from ..traffic import INFO_KEYS, SHARE_KEYS, Baseline, ConstantPolicy
    from .highway import ComposedHighwayEnv, IDMTSHighwayEnv, keep_lane
    from .highway_fast import HighwayFastEnv, HighwayFastVectorEnv
    from .ngsim_workload import (
        NGSIMWorkloadEnv,
        NGSIMWorkloadVectorEnv,
        WorkloadV1Env,
        WorkloadV1VectorEnv,
    )
    from .platoon import DEFAULT_DRIVER, PlatoonEnv
    from .spec import EnvSpec, Key
    from .sumo_env import SumoEnv, SumoWorkloadEnv
    from .workload import AlwaysDeliver, DistractionEnv, SaturationThreshold

_HOME: dict[str, str] = {
    "INFO_KEYS": "..traffic", "SHARE_KEYS": "..traffic", "Baseline": "..traffic",
    "ConstantPolicy": "..traffic", "ComposedHighwayEnv": ".highway",
    "IDMTSHighwayEnv": ".highway", "keep_lane": ".highway",
    "HighwayFastEnv": ".highway_fast", "HighwayFastVectorEnv": ".highway_fast",
    "NGSIMWorkloadEnv": ".ngsim_workload", "NGSIMWorkloadVectorEnv": ".ngsim_workload",
    "WorkloadV1Env": ".ngsim_workload", "WorkloadV1VectorEnv": ".ngsim_workload",
    "EnvSpec": ".spec", "Key": ".spec",
    "DEFAULT_DRIVER": ".platoon", "PlatoonEnv": ".platoon", "SumoEnv": ".sumo_env",
    "SumoWorkloadEnv": ".sumo_env", "AlwaysDeliver": ".workload",
    "DistractionEnv": ".workload", "SaturationThreshold": ".workload",
}


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use."""
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["DEFAULT_DRIVER", "INFO_KEYS", "SHARE_KEYS", "AlwaysDeliver", "Baseline",
           "ComposedHighwayEnv", "ConstantPolicy", "DistractionEnv", "EnvSpec",
           "HighwayFastEnv", "HighwayFastVectorEnv", "IDMTSHighwayEnv", "Key",
           "NGSIMWorkloadEnv", "NGSIMWorkloadVectorEnv", "PlatoonEnv",
           "SaturationThreshold", "SumoEnv", "SumoWorkloadEnv", "WorkloadV1Env",
           "WorkloadV1VectorEnv", "keep_lane"]
