"""SUMO vehicles driven by the package's laws (IDM, IDM+, IDMTS) through libsumo.

Needs the ``sumo`` extra (``pip install 'idmts-env[sumo]'``: the ``eclipse-sumo`` and
``libsumo`` wheels). Importing this package does not import libsumo; starting a
``SumoSimulation`` does.
"""

from .control import (
    DRIVER_BLOCK,
    HARD_BRAKING,
    Control,
    SumoSimulation,
    backend_module,
    control_step,
    parse_control,
    sumo_args,
)
from .scenarios import (
    EXAMPLES,
    Scenario,
    example,
    ring_road,
    straight_road,
    sumo_binary,
    write_sumocfg,
)

__all__ = [
    "DRIVER_BLOCK", "EXAMPLES", "HARD_BRAKING", "Control", "Scenario", "SumoSimulation",
    "backend_module", "control_step", "example", "parse_control", "ring_road", "straight_road",
    "sumo_args", "sumo_binary", "write_sumocfg",
]
