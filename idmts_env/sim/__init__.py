"""Vectorised simulators: followers behind observed leaders, ring roads and platoons.

One integrator (``ballistic``), one law (``idmts_env.models.law``) and one perception of
impaired drivers (``idmts_env.sim.perception.perceive``) serve every simulator; nothing here
imports highway-env.
"""

from .chain import (
           RING_STAT_NAMES,
           Chain,
           ChainRun,
           ChainState,
           advance_ring,
           advance_ring_perceived,
           chain_step,
           chain_step_perceived,
           observe_ring,
           simulate_platoon,
           simulate_ring,
           uniform_ring,
)
from .follow import Trajectory, batch_gap_sse, follow_leader
from .integrator import ballistic

__all__ = ["RING_STAT_NAMES", "Chain", "ChainRun", "ChainState", "Trajectory", "advance_ring",
           "advance_ring_perceived", "ballistic", "batch_gap_sse", "chain_step",
           "chain_step_perceived", "follow_leader", "observe_ring", "simulate_platoon",
           "simulate_ring", "uniform_ring"]
