"""Gymnasium registration of the package's environment ids, idempotent.

Gymnasium 1.x does not load plugin entry points, so ids are registered when ``idmts_env`` is
imported; ``gym.make("idmts_env:idmts/highway-v1")`` imports the package first and therefore
works in fresh ``SubprocVecEnv`` workers too. Importing ``idmts_env`` also imports highway-env,
which registers its stock ids, so ``gym.make("highway-v0", ...)`` works after
``import idmts_env`` alone.

``idmts/highway-v1`` and ``idmts/distraction-v1`` are compositions of the wrappers of
``idmts_env.wrappers`` over highway-env's ``HighwayEnv``; for other highway-env scenes wrap
them directly (``idmts_env.wrappers.make_wrapped("merge-v1", ...)``).
"""

from __future__ import annotations

import gymnasium as gym

ENV_IDS: dict[str, str] = {
    "idmts/highway-v1": "idmts_env.envs.highway:IDMTSHighwayEnv",
    "idmts/distraction-v1": "idmts_env.envs.workload:DistractionEnv",
    "idmts/platoon-v1": "idmts_env.envs.platoon:PlatoonEnv",
    "idmts/workload-v0": "idmts_env.envs.ngsim_workload:NGSIMWorkloadEnv",
    "idmts/workload-v1": "idmts_env.envs.ngsim_workload:WorkloadV1Env",
    "idmts/sumo-v2": "idmts_env.envs.sumo_env:SumoEnv",
    "idmts/sumo-workload-v2": "idmts_env.envs.sumo_env:SumoWorkloadEnv",
    "idmts/highway-fast-v0": "idmts_env.envs.highway_fast:HighwayFastEnv",
}
"""Environment id -> entry point of its single environment."""

VECTOR_ENTRY_POINTS: dict[str, str] = {
    "idmts/workload-v0": "idmts_env.envs.ngsim_workload:NGSIMWorkloadVectorEnv",
    "idmts/workload-v1": "idmts_env.envs.ngsim_workload:WorkloadV1VectorEnv",
    "idmts/highway-fast-v0": "idmts_env.envs.highway_fast:HighwayFastVectorEnv",
}
"""Environment id -> native vector environment, for
``gym.make_vec(id, num_envs, vectorization_mode="vector_entry_point")``."""


def register_envs() -> None:
    """Register every id of ``ENV_IDS`` that is not registered yet, and highway-env's."""
    import highway_env  # noqa: F401 - registers highway-env's stock ids (highway-v0, ...)

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point,
                         vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id))
