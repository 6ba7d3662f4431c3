"""Vectorised simulators: followers behind observed leaders, ring roads and platoons.

One integrator (``ballistic``) and one law (``idmts_env.models.law``) serve every
simulator; nothing here imports highway-env.
"""

from .chain import (
           RING_STAT_NAMES,
           Chain,
           ChainRun,
           ChainState,
           advance_ring,
           chain_step,
           observe_ring,
           simulate_platoon,
           simulate_ring,
           uniform_ring,
)
from .follow import Trajectory, batch_gap_sse, follow_leader
from .integrator import ballistic

__all__ = ["RING_STAT_NAMES", "Chain", "ChainRun", "ChainState", "Trajectory", "advance_ring",
           "ballistic", "batch_gap_sse", "chain_step", "follow_leader", "observe_ring",
           "simulate_platoon", "simulate_ring", "uniform_ring"]
