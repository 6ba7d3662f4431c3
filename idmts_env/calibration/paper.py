"""The paper's calibration results, Tables 3-5 (Kashifi, IDMTS paper).

Each table holds, per model, the mean, std, min and max of every calibrated parameter and of
the gap RMSE; v0 in km/h; gamma's 'mean' is its mode (gamma is categorical in the paper).
"""

from __future__ import annotations

from ..models import IDMTS_FIELDS, KMH, model_name

PAPER_MIN_DURATION = 60.0
"""Shortest pair the paper calibrates on (s), section 5.1."""

Stats = tuple[float, float, float, float]
"""mean, std, min, max of one row of a table."""

PAPER_TABLES: dict[str, dict[str, dict[str, Stats]]] = {
    "3": {  # driving simulator, normal driving
        "idm+": {"a": (3.45, 0.90, 0.88, 4.00), "b": (3.67, 1.25, 0.85, 4.50),
                 "s0": (6.94, 3.30, 1.00, 10.00), "v0": (79.49, 30.37, 32.45, 108.00),
                 "T": (1.29, 0.80, 0.20, 3.00), "rmse_cal": (2.77, 0.92, 0.82, 4.68),
                 "rmse_val": (3.63, 0.98, 0.93, 6.32)},
        "idmts": {"a": (3.55, 0.68, 1.06, 4.00), "b": (3.72, 1.15, 0.87, 4.50),
                  "s0": (6.20, 3.10, 1.00, 10.00), "v0": (79.06, 27.20, 33.93, 108.00),
                  "T": (1.29, 0.78, 0.20, 3.00), "delta": (0.59, 0.30, 0.04, 0.90),
                  "gamma": (3.00, 0.92, 1.00, 4.00), "rmse_cal": (2.53, 0.92, 0.72, 4.12),
                  "rmse_val": (2.63, 0.94, 0.76, 4.72)},
    },
    "4": {  # driving simulator, distracted driving
        "idm+": {"a": (3.01, 1.12, 0.73, 4.00), "b": (3.24, 1.44, 0.50, 4.50),
                 "s0": (5.97, 3.20, 1.00, 10.00), "v0": (78.74, 30.44, 27.37, 108.00),
                 "T": (1.68, 0.93, 0.20, 3.00), "rmse_cal": (2.25, 1.03, 0.31, 4.47),
                 "rmse_val": (3.21, 1.02, 0.39, 5.32)},
        "idmts": {"a": (3.09, 1.05, 0.69, 4.00), "b": (3.73, 1.08, 0.90, 4.50),
                  "s0": (6.13, 2.77, 1.00, 10.00), "v0": (77.81, 26.04, 27.55, 108.00),
                  "T": (1.55, 0.85, 0.20, 3.00), "delta": (0.60, 0.26, 0.05, 0.90),
                  "gamma": (3.00, 0.98, 1.00, 4.00), "rmse_cal": (1.92, 1.01, 0.32, 4.32),
                  "rmse_val": (2.32, 1.03, 0.36, 4.68)},
    },
    "5": {  # NGSIM I-80, 396 lane-2 pairs
        "idm+": {"a": (2.16, 1.23, 0.73, 4.00), "b": (2.92, 1.39, 0.50, 4.50),
                 "s0": (2.23, 1.57, 0.5, 4.30), "v0": (96.76, 25.17, 54.16, 113.99),
                 "T": (2.06, 0.54, 0.50, 2.50), "rmse_cal": (4.72, 1.90, 1.08, 12.15),
                 "rmse_val": (5.32, 1.80, 2.45, 12.09)},
        "idmts": {"a": (2.31, 1.15, 0.72, 4.00), "b": (2.52, 1.24, 0.50, 4.50),
                  "s0": (2.26, 1.28, 0.50, 5.23), "v0": (99.46, 23.39, 54.87, 115.54),
                  "T": (1.65, 0.58, 0.51, 2.50), "delta": (0.60, 0.29, 0.0, 0.9),
                  "gamma": (3.00, 1.06, 1.00, 4.00), "rmse_cal": (3.98, 2.08, 0.64, 12.23),
                  "rmse_val": (4.81, 1.72, 1.71, 11.45)},
    },
}
"""The paper's Tables 3 (simulator, normal driving), 4 (simulator, distracted driving) and 5
(NGSIM I-80, 396 lane-2 pairs), keyed by table number and model name."""

PAPER_TABLE5: dict[str, dict[str, Stats]] = PAPER_TABLES["5"]
"""The paper's Table 5 (NGSIM I-80), the reference of a calibration's ``summary.md``."""


def paper_mean_params(table: str, model: str = "idmts") -> dict[str, float]:
    """Mean parameters of one of the paper's tables, in SI units.

    Parameters
    ----------
    table : str
        ``"3"``, ``"4"`` or ``"5"``.
    model : str
        ``"idm+"`` or ``"idmts"`` (any form ``idmts_env.models.model_name`` accepts).

    Returns
    -------
    dict of str to float
        The table's mean of every parameter the model has; v0 converted from km/h to m/s,
        gamma the mode.
    """
    t = PAPER_TABLES[table][model_name(model)]
    out = {k: t[k][0] for k in IDMTS_FIELDS if k in t}
    out["v0"] *= KMH
    return out
