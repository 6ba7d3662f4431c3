"""``idmts/workload-v0`` and ``-v1``: a fast in-vehicle workload manager behind real NGSIM I-80
leaders.

``NGSIMWorkloadEnv`` and ``WorkloadV1Env`` hold the descriptions in Gymnasium's sections,
``NGSIMWorkloadVectorEnv`` and ``WorkloadV1VectorEnv`` are their native vector environments,
and the guide (``docs/guide/workload.md``) says how the defaults were chosen. Everything that
moves is compiled. The modules, bottom up:

- ``kernel``: the state layout, the per-environment generator and the compiled kernel;
- ``data``: the NGSIM I-80 pairs and their train/test splits;
- ``state``: the specs of v0 and v1, the setup a config makes and the batch of state arrays;
- ``policies``: the compiled rules, the present-state planner and the clairvoyant rollout of
  the baselines;
- ``env`` and ``vector``: the single and the vector environments.
"""

from __future__ import annotations

from ...distraction import DEFAULT_TASKS
from .data import DATA_PATH, split_pairs, split_pairs_by_time
from .env import NGSIMWorkloadEnv, WorkloadV1Env
from .kernel import (
    DT,
    ENV_ID,
    EPISODE_NAMES,
    OBS_NAMES,
    OBS_NAMES_V1,
    STEP_KEYS,
    STREAMS,
    TERM_NAMES,
    combined_impairment,
    oracle_action,
    policy_actions,
    seed_state,
    seed_states,
    surrogate_measures,
)
from .policies import ForesightOracle, HeuristicPolicy, PresentStatePlanner
from .state import SPEC, SPEC_V1, default_config
from .vector import NGSIMWorkloadVectorEnv, WorkloadV1VectorEnv

__all__ = ["DATA_PATH", "DEFAULT_TASKS", "DT", "ENV_ID", "EPISODE_NAMES", "OBS_NAMES",
           "OBS_NAMES_V1", "SPEC", "SPEC_V1", "STEP_KEYS", "STREAMS", "TERM_NAMES",
           "ForesightOracle", "HeuristicPolicy", "NGSIMWorkloadEnv", "NGSIMWorkloadVectorEnv",
           "PresentStatePlanner",
           "WorkloadV1Env", "WorkloadV1VectorEnv", "combined_impairment", "default_config",
           "oracle_action", "policy_actions", "seed_state", "seed_states", "split_pairs",
           "split_pairs_by_time", "surrogate_measures"]
