"""SUMO vehicles driven by the package's laws (IDM, IDM+, IDMTS) through libsumo.

Needs the ``sumo`` extra (``pip install 'idmts-env[sumo]'``: the ``eclipse-sumo`` and
``libsumo`` wheels). Importing this package does not import libsumo; starting a
``SumoSimulation`` does.
"""

from .control import (
    DRAW_BATCH,
    DRIVER_BLOCK,
    HARD_BRAKING,
    LAW_SPEED_MODE,
    PERCEPTION_STREAM,
    Control,
    SumoSimulation,
    backend_module,
    control_step,
    couple_step,
    parse_control,
    sumo_args,
)
from .scenarios import (
    EXAMPLES,
    Scenario,
    city_grid,
    example,
    merge_road,
    ring_road,
    straight_road,
    sumo_binary,
    write_sumocfg,
)

__all__ = [
    "DRAW_BATCH", "DRIVER_BLOCK", "EXAMPLES", "HARD_BRAKING", "PERCEPTION_STREAM", "Control",
    "LAW_SPEED_MODE", "Scenario", "SumoSimulation", "backend_module", "city_grid",
    "control_step", "couple_step", "example",
    "merge_road", "parse_control", "ring_road", "straight_road", "sumo_args", "sumo_binary",
    "write_sumocfg",
]
