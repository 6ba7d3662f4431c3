"""Settings of a calibration run and their defaults, defined once.

``CalibrationSettings`` holds what a run computes (its defaults are those of
``idmts calibrate``); ``RUN_DEFAULTS`` the defaults of how the command runs and where it
writes. ``configs/calibration/default.yaml`` lists both (a test checks that it agrees).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

GAMMA_MODES: tuple[str, ...] = ("categorical", "continuous", "fixed")
"""How IDMTS's gamma is searched: in {1, ..., gamma_max} (the paper), in [1, gamma_max], or
held at gamma_max (``fixed``: the nested variant with gamma not calibrated, e.g. 3 as the paper
suggests, six free parameters)."""


@dataclass(frozen=True)
class CalibrationSettings:
    """What a calibration run does: the one definition of the calibration defaults.

    ``idmts calibrate`` takes its defaults from here (``configs/calibration/default.yaml``
    repeats them, checked by a test); the settings are stored with the results so that
    ``--resume`` can check them.

    Attributes
    ----------
    pop : int
        WOA population per pair (dimensionless; the paper: 200).
    iters : int
        WOA iterations (dimensionless; the paper: 100).
    seed : int
        Base seed; each pair's stream derives from (seed, pair_id, model).
    method : str
        One of ``idmts_env.calibration.optimise.woa.METHODS``.
    gamma : str
        One of ``GAMMA_MODES``.
    gamma_max : float
        Upper bound of gamma (dimensionless; Table 2: 4); with ``gamma="fixed"`` the value
        gamma is held at.
    cal_fraction : float
        Share of each pair's samples used for calibration, the rest validates
        (dimensionless).
    polish_method : str
        One of ``idmts_env.calibration.optimise.polish.POLISH_METHODS``.
    polish_maxfev : int
        Objective evaluations per polish start (dimensionless).
    greedy : bool
        Per-whale elitist WOA variant (``idmts_env.calibration.optimise.woa.woa``).
    islands : int
        WOA pods searching independently (dimensionless; 1: the original algorithm).
    polish_starts : int
        Distinct starting points polished per pair (dimensionless).
    polish_kicks : int
        Pattern polish: restart rounds around each pair's best (dimensionless).
    kick_size : float
        Pattern polish: scale of the restart draws, share of each bound's width
        (dimensionless).
    polish_finish : int
        Pattern polish: evaluations of the final lockstep BFGS (dimensionless; 0: none).
    uncertainty : str
        One of ``idmts_env.calibration.run.UNCERTAINTY_METHODS``: ``"none"``,
        ``"profile"`` (90 % profile-likelihood intervals, ``intervals.csv``), ``"bootstrap"``
        (90 % moving-block residual-bootstrap intervals, ``intervals.csv``) or ``"mcmc"``
        (posterior draws, ``idmts_env.calibration.uncertainty.posterior``).
    profile_points : int
        Profile grid points per continuous parameter, across its bounds (dimensionless).
    profile_maxfev : int
        Pattern-search evaluations per profile point's re-optimisation (dimensionless).
    profile_finish : int
        Evaluations of the lockstep BFGS that ends each profile point's re-optimisation
        (dimensionless).
    mcmc_walkers : int
        ``uncertainty="mcmc"``: ensemble walkers per pair (even, >= 2 x the parameters;
        dimensionless).
    mcmc_steps : int
        Steps of every walker, burn-in included (dimensionless).
    mcmc_burn : int
        First steps discarded (dimensionless, < ``mcmc_steps``).
    mcmc_thin : int
        Every ``mcmc_thin``-th step after burn-in is stored in ``posterior_<model>.npz``; the
        diagnostics use every step (dimensionless).
    bootstrap_replicates : int
        ``uncertainty="bootstrap"``: re-calibrated replicates per pair (dimensionless, >= 2).
    """

    pop: int = 200
    iters: int = 100
    seed: int = 0
    method: str = "woa+polish"
    gamma: str = "categorical"
    gamma_max: float = 4.0
    cal_fraction: float = 0.7
    polish_method: str = "pattern"
    polish_maxfev: int = 800
    greedy: bool = False
    islands: int = 8
    polish_starts: int = 8
    polish_kicks: int = 2
    kick_size: float = 0.3
    polish_finish: int = 300
    uncertainty: str = "none"
    profile_points: int = 21
    profile_maxfev: int = 150
    profile_finish: int = 300
    mcmc_walkers: int = 24
    mcmc_steps: int = 5000
    mcmc_burn: int = 1000
    mcmc_thin: int = 20
    bootstrap_replicates: int = 100

    def to_dict(self) -> dict[str, Any]:
        """The settings as a plain mapping (stored in ``run.json``, sent to workers).

        Returns
        -------
        dict of str to Any
            Field name to value.
        """
        return asdict(self)


RUN_DEFAULTS: dict[str, Any] = {"models": "idm+,idmts", "chunk_size": 8, "workers": 1,
                                "filter": "auto", "out": "idmts-calibration",
                                "population_from": "point"}
"""Defaults of ``idmts calibrate`` beyond the settings: models, pairs per chunk, worker
processes, pair selection, output folder and what ``population_<model>.yaml`` is built from
(``point``: the calibrated parameter sets; ``posterior``: posterior draws)."""


def default_options() -> dict[str, Any]:
    """Every default of ``idmts calibrate``: the settings' and ``RUN_DEFAULTS``.

    Returns
    -------
    dict of str to Any
        Option name (underscores) to default value.
    """
    return {**RUN_DEFAULTS, **CalibrationSettings().to_dict()}


def auto_islands(pop: int, most: int = CalibrationSettings.islands) -> int:
    """The island count used when ``--islands`` is not given: adapted to the population.

    Parameters
    ----------
    pop : int
        WOA population per pair (dimensionless, >= 2).
    most : int
        The default island count (dimensionless; 8), the most islands used.

    Returns
    -------
    int
        The largest divisor of ``pop`` not above ``most`` that leaves at least 2 whales per
        island (200 -> 8, 60 -> 6, 50 -> 5, 7 -> 1), so that every island has the same size.
    """
    pop, most = int(pop), max(int(most), 1)
    return next(i for i in range(min(most, pop // 2), 0, -1) if pop % i == 0) if pop >= 2 else 1


def config_defaults(name: str = "default") -> dict[str, Any]:
    """The defaults of ``idmts calibrate``, overridden by a calibration config if present.

    Parameters
    ----------
    name : str
        Config name or path (see ``idmts_env.paths.config_path``).

    Returns
    -------
    dict of str to Any
        ``default_options()`` updated with the config's entries (dashes read as underscores).
    """
    out = default_options()
    try:
        import yaml

        from ..paths import config_path

        with open(config_path("calibration", name)) as fh:
            cfg = yaml.safe_load(fh) or {}
        out.update({k.replace("-", "_"): v for k, v in cfg.items()})
    except (FileNotFoundError, OSError):
        pass
    return out
