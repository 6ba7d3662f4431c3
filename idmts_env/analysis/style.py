"""Plot style shared by every figure.

Okabe-Ito colour-blind-safe palette, one colour per regime and per model, matplotlib on the
non-interactive Agg backend.
"""

from __future__ import annotations

from typing import Any

OKABE_ITO: dict[str, str] = {
    "black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "purple": "#CC79A7",
    "grey": "#999999",
}
"""Okabe & Ito (2008) palette, safe for the common colour-vision deficiencies."""

REGIME_COLORS: tuple[str, str, str] = (OKABE_ITO["green"], OKABE_ITO["vermillion"],
                                       OKABE_ITO["blue"])
"""Colours of FDR, CFR, BAR (indexed by regime id), the same in every figure."""

MODEL_COLORS: dict[str, str] = {"observed": OKABE_ITO["black"], "leader": OKABE_ITO["grey"],
                                "idm+": OKABE_ITO["orange"], "idmts": OKABE_ITO["purple"]}
"""Colours of the observed follower, the leader and the two simulated models."""

DPI = 100
"""Resolution of the saved figures (dots per inch)."""


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend with the project's rc settings.

    Returns
    -------
    module
        ``matplotlib.pyplot``.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcParams.update({
        "figure.dpi": DPI, "savefig.dpi": DPI, "font.size": 9, "axes.titlesize": 10,
        "axes.labelsize": 9, "legend.fontsize": 8, "axes.grid": True, "grid.alpha": 0.3,
        "axes.prop_cycle": matplotlib.cycler(color=[OKABE_ITO[k] for k in (
            "blue", "orange", "green", "vermillion", "purple", "sky", "black")]),
    })
    return plt


def regime_cmap() -> Any:
    """A discrete colormap FDR/CFR/BAR for images of regime ids.

    Returns
    -------
    matplotlib.colors.ListedColormap
        One colour per regime id (``REGIME_COLORS``).
    """
    from matplotlib.colors import ListedColormap

    return ListedColormap(list(REGIME_COLORS))
