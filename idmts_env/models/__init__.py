"""Pure car-following laws: parameters, IDM / IDM+ / IDMTS accelerations, equilibrium, stability.

Nothing here depends on highway-env or Gymnasium.
"""

from .equilibrium import (
    adaptation_level,
    capacity_flow,
    equilibrium_flow,
    equilibrium_gap,
    equilibrium_speed,
    equilibrium_speed_as_printed,
    free_road_speed,
)
from .laws import (
    BAR,
    CFR,
    FDR,
    FOLLOWING_HEADWAY,
    FREE_ROAD_SLOWDOWN,
    IDM,
    IDM_PLUS,
    IDMTS,
    MODEL_NAMES,
    MODELS,
    REGIME_NAMES,
    S_MIN,
    acceleration,
    accepts_model_first,
    desired_gap,
    law,
    max_admissible_delta,
    model_id,
    model_name,
    regime,
    task_saturation,
)
from .params import (
    FIELDS,
    IDM_FIELDS,
    IDMTS_FIELDS,
    KMH,
    PAPER_EXAMPLE,
    TABLE2_BOUNDS,
    UNITS,
    DriverParams,
)
from .stability import (
    equilibrium_derivatives,
    equilibrium_regime,
    fundamental_diagram_grid,
    local_stability_margin,
    partial_derivatives,
    phase_diagram,
    rational_driving,
    stability_grid,
    string_stability_margin,
)

__all__ = [
    "BAR", "CFR", "DriverParams", "FDR", "FIELDS", "FOLLOWING_HEADWAY", "FREE_ROAD_SLOWDOWN",
    "IDM", "IDMTS", "IDMTS_FIELDS", "IDM_FIELDS", "IDM_PLUS", "KMH", "MODELS", "MODEL_NAMES",
    "PAPER_EXAMPLE", "REGIME_NAMES", "S_MIN", "TABLE2_BOUNDS", "UNITS", "acceleration",
    "accepts_model_first", "adaptation_level", "capacity_flow", "desired_gap",
    "equilibrium_derivatives", "equilibrium_flow", "equilibrium_gap", "equilibrium_regime",
    "equilibrium_speed", "equilibrium_speed_as_printed", "free_road_speed",
    "fundamental_diagram_grid", "law", "local_stability_margin", "max_admissible_delta",
    "model_id", "model_name", "partial_derivatives", "phase_diagram", "rational_driving",
    "regime", "stability_grid", "string_stability_margin", "task_saturation",
]
