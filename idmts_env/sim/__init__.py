"""Vectorised simulators: followers behind observed leaders, ring roads and platoons.

One integrator (:func:`ballistic`) and one law (:func:`idmts_env.models.law`) serve every
simulator; nothing here imports highway-env.
"""

from .chain import (
           Chain,
           ChainRun,
           ChainState,
           chain_step,
           simulate_platoon,
           simulate_ring,
           uniform_ring,
)
from .follow import Trajectory, batch_gap_sse, follow_leader
from .integrator import ballistic

__all__ = ["Chain", "ChainRun", "ChainState", "Trajectory", "ballistic", "batch_gap_sse",
           "chain_step", "follow_leader", "simulate_platoon", "simulate_ring", "uniform_ring"]
