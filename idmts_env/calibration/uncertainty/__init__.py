"""How well the calibration pins each parameter down: intervals, posteriors, sensitivity and
recovery studies.

- ``intervals``: profile-likelihood and moving-block bootstrap intervals, the effective sample
  size of the residuals, identifiability tables;
- ``posterior``: posterior draws (ensemble MCMC) and their diagnostics;
- ``sensitivity``: Sobol indices of the calibration objective;
- ``recovery``: synthetic recovery studies with known parameters behind real leaders.

The names of ``intervals`` are importable from here too.
"""

from __future__ import annotations

from .intervals import (
    INTERVAL_COLUMNS,
    LOW_N_EFF,
    bootstrap_intervals,
    effective_sample_size,
    identifiability_markdown,
    integrated_autocorrelation_time,
    profile_intervals,
)

__all__ = ["INTERVAL_COLUMNS", "LOW_N_EFF", "bootstrap_intervals", "effective_sample_size",
           "identifiability_markdown", "integrated_autocorrelation_time", "profile_intervals"]
