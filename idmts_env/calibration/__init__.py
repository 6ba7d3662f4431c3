"""Calibration of IDM / IDM+ / IDMTS on leader-follower trajectories (paper §5-§6).

Pairs are loaded into a ``PairBatch`` (``idmts_env.calibration.data``), calibrated per pair on the
gap RMSE with the Whale Optimization Algorithm and a local polish
(``idmts_env.calibration.pipeline``, ``idmts_env.calibration.optimise.woa``,
``idmts_env.calibration.optimise.polish``; differential evolution as a baseline in
``idmts_env.calibration.optimise.baselines``) and summarised beside the paper's Table 5
(``idmts_env.calibration.report``, ``idmts_env.calibration.paper``). The names below are imported
on first use, so that ``idmts`` starts without compiling the simulation kernels; the optimiser
functions ``woa`` and ``polish`` share their modules' names and are imported from
``idmts_env.calibration.optimise.woa`` and ``idmts_env.calibration.optimise.polish``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .comparison import (
        ModelRun,
        aicc,
        comparison_section,
        cv_by_driver,
        driver_folds,
        goodness_of_fit,
        information_criteria,
        paired_bootstrap,
        runs_from_params,
    )
    from .data import (
        SAMPLE_PATH,
        DataError,
        PairBatch,
        describe_pairs,
        extract_ngsim_pairs,
        is_ngsim_raw,
        load_any,
        load_ngsim_pairs,
        load_pairs,
        numeric_columns,
        read_ngsim,
    )
    from .optimise.baselines import differential_evolution
    from .optimise.polish import POLISH_METHODS, pattern_polish
    from .optimise.problem import OptimizeResult, child_seeds
    from .optimise.woa import METHODS, minimize
    from .paper import PAPER_TABLE5, PAPER_TABLES, paper_mean_params
    from .pipeline import (
        PARAM_COLUMNS,
        RESULT_COLUMNS,
        GapObjective,
        bounds_for,
        calibrate,
        calibrate_chunk,
        model_fields,
        pair_seeds,
        params_matrix,
        simulate_rmse,
        split_index,
    )
    from .report import (
        driver_split,
        idmts_vs_idmplus,
        population_dict,
        population_transfer,
        table5,
        table5_markdown,
        write_atomic,
        write_population,
    )
    from .run import PairSelection, parse_pairs, run_calibration, select_pairs, settings_from
    from .settings import GAMMA_MODES, RUN_DEFAULTS, CalibrationSettings
    from .uncertainty.intervals import (
        LOW_N_EFF,
        effective_sample_size,
        identifiability_markdown,
        integrated_autocorrelation_time,
        profile_intervals,
    )
    from .uncertainty.posterior import (
        DIAGNOSTIC_COLUMNS,
        Posterior,
        bulk_ess,
        load_posterior,
        population_posterior,
        rank_rhat,
        sample_posterior,
        save_posterior,
    )
    from .uncertainty.recovery import ar1_noise, recovery_study, synthetic_pairs
    from .uncertainty.sensitivity import objective_sobol, sobol_indices

_HOMES: dict[str, tuple[str, ...]] = {
    "optimise.baselines": ("differential_evolution",),
    "comparison": ("ModelRun", "aicc", "comparison_section", "cv_by_driver", "driver_folds",
                   "goodness_of_fit", "information_criteria", "paired_bootstrap",
                   "runs_from_params"),
    "data": ("SAMPLE_PATH", "DataError", "PairBatch", "extract_ngsim_pairs", "is_ngsim_raw",
             "load_any", "load_ngsim_pairs", "load_pairs", "numeric_columns", "read_ngsim",
             "describe_pairs"),
    "paper": ("PAPER_TABLE5", "PAPER_TABLES", "paper_mean_params"),
    "pipeline": ("PARAM_COLUMNS", "RESULT_COLUMNS", "GapObjective", "bounds_for", "calibrate",
                 "calibrate_chunk", "model_fields", "pair_seeds", "params_matrix",
                 "simulate_rmse", "split_index"),
    "optimise.polish": ("POLISH_METHODS", "pattern_polish"),
    "uncertainty.posterior": ("DIAGNOSTIC_COLUMNS", "Posterior", "bulk_ess", "load_posterior",
                  "population_posterior", "rank_rhat", "sample_posterior", "save_posterior"),
    "optimise.problem": ("OptimizeResult", "child_seeds"),
    "uncertainty.recovery": ("ar1_noise", "recovery_study", "synthetic_pairs"),
    "uncertainty.sensitivity": ("objective_sobol", "sobol_indices"),
    "run": ("PairSelection", "parse_pairs", "run_calibration", "select_pairs", "settings_from"),
    "report": ("driver_split", "idmts_vs_idmplus", "population_dict", "population_transfer",
               "table5", "table5_markdown", "write_atomic", "write_population"),
    "settings": ("GAMMA_MODES", "RUN_DEFAULTS", "CalibrationSettings"),
    "uncertainty.intervals": ("LOW_N_EFF", "effective_sample_size", "identifiability_markdown",
                    "integrated_autocorrelation_time", "profile_intervals"),
    "optimise.woa": ("METHODS", "minimize"),
}
_MODULE_OF = {name: mod for mod, names in _HOMES.items() for name in names}

__all__ = [
    "CalibrationSettings", "DataError", "GAMMA_MODES", "GapObjective", "METHODS", "ModelRun",
    "aicc", "comparison_section", "cv_by_driver", "driver_folds", "goodness_of_fit",
    "information_criteria", "paired_bootstrap", "runs_from_params",
    "OptimizeResult", "PAPER_TABLE5", "PAPER_TABLES", "PARAM_COLUMNS", "POLISH_METHODS",
    "PairBatch", "RESULT_COLUMNS", "RUN_DEFAULTS", "SAMPLE_PATH", "bounds_for", "calibrate",
    "calibrate_chunk", "child_seeds", "describe_pairs", "differential_evolution", "driver_split",
    "effective_sample_size", "extract_ngsim_pairs", "identifiability_markdown",
    "integrated_autocorrelation_time", "LOW_N_EFF",
    "idmts_vs_idmplus", "is_ngsim_raw", "load_any", "load_ngsim_pairs", "load_pairs", "minimize",
    "model_fields", "numeric_columns", "pair_seeds", "paper_mean_params", "params_matrix",
    "pattern_polish", "population_dict", "population_transfer", "profile_intervals", "read_ngsim",
    "simulate_rmse", "split_index", "table5", "table5_markdown", "write_atomic",
    "write_population",
    "DIAGNOSTIC_COLUMNS", "Posterior", "bulk_ess", "load_posterior", "population_posterior",
    "rank_rhat", "sample_posterior", "save_posterior",
    "PairSelection", "parse_pairs", "run_calibration", "select_pairs", "settings_from",
    "ar1_noise", "objective_sobol", "recovery_study", "sobol_indices", "synthetic_pairs",
]


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use."""
    mod = _MODULE_OF.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
