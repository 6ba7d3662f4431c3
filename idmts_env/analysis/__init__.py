"""Analysis: the data behind the paper's figures and tables, their plots and the report.

Every figure has a ``figN_data`` function returning the plotted arrays (tests check those
numbers) and a ``plot_figN`` function in ``idmts_env.analysis.plots``;
``build_report`` writes all of them with a reading each (``idmts figures``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .equilibrium import (
    base_params,
    capacity_closed_form,
    capacity_printed,
    fig2_data,
    fig3_data,
    phase_boundaries,
)
from .scenario import adaptation_table, fig1_data, leader_trajectory
from .stability import (
    bar_criterion,
    fig4_data,
    fig5_data,
    head_trajectory,
    platoon_growth,
    platoon_response,
    printed_eq39,
)
from .tables import PAPER_TABLES, comparison_table, read_params, summarize
from .trajectories import (
    fig9_data,
    params_of,
    representative_pairs,
    rmse_by_pair,
    simulate_pair,
)


def build_report(*args: Any, **kwargs: Any) -> Path:
    """Write every figure and ``report.md``; imports matplotlib on first use.

    Parameters
    ----------
    *args : Any
        Positional arguments of ``idmts_env.analysis.report.build_report``.
    **kwargs : Any
        Keyword arguments of ``idmts_env.analysis.report.build_report``.

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    from .report import build_report as _build

    return _build(*args, **kwargs)


__all__ = [
    "PAPER_TABLES", "adaptation_table", "bar_criterion", "base_params", "build_report",
    "capacity_closed_form", "capacity_printed", "comparison_table", "fig1_data", "fig2_data",
    "fig3_data", "fig4_data", "fig5_data", "fig9_data", "head_trajectory", "leader_trajectory",
    "params_of", "phase_boundaries", "platoon_growth", "platoon_response", "printed_eq39",
    "read_params", "representative_pairs", "rmse_by_pair", "simulate_pair", "summarize",
]
