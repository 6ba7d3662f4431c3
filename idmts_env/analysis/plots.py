"""Figures from the data functions of ``idmts_env.analysis`` (matplotlib, Agg backend).

Every ``plot_*`` takes the dict its ``*_data`` function returns and a PNG path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..models import BAR, IDM_PLUS, MODEL_NAMES, REGIME_NAMES, model_name
from .style import DPI, MODEL_COLORS, OKABE_ITO, REGIME_COLORS, pyplot, regime_cmap


def _save(fig: Any, path: str | Path) -> Path:
    """Save a figure as PNG, close it and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    pyplot().close(fig)
    return path


def _regime_handles() -> list[Any]:
    """Legend patches of the regime colours."""
    from matplotlib.patches import Patch

    return [Patch(color=c, label=n) for c, n in zip(REGIME_COLORS, REGIME_NAMES, strict=False)]


def _regime_strip(ax: Any, t: np.ndarray, reg: np.ndarray, y0: float, h: float) -> None:
    """Coloured horizontal bar of the regime over time."""
    change = np.flatnonzero(np.diff(reg) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(t) - 1]])
    for s, e in zip(starts, ends, strict=False):
        ax.broken_barh([(t[s], t[e] - t[s])], (y0, h), color=REGIME_COLORS[int(reg[s])])


# -- Fig. 1 -------------------------------------------------------------------------------------
def plot_fig1(data: dict[str, Any], path: str | Path) -> Path:
    """Fig. 1: speed, gap, task saturation and regime of the distraction scenario.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig1_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    deltas = list(data["runs"])
    fig, axes = plt.subplots(4, len(deltas), figsize=(5.2 * len(deltas), 9.0), sharex=True,
                             gridspec_kw={"height_ratios": [1, 1, 1, 0.45]}, squeeze=False)
    t = data["t"]
    tm = data["times"]
    for j, d in enumerate(deltas):
        run = data["runs"][d]
        kind = "risk-averse" if d >= 0.5 else "risk-taking"
        col = axes[:, j]
        for ax in col:
            ax.axvspan(tm["t2"], tm["t4"], color=OKABE_ITO["grey"], alpha=0.18, lw=0)
            ax.axvline(tm["t1"], color=OKABE_ITO["grey"], lw=0.8, ls=":")
        for name, ls, lab in (("additive", "-", f"additive demand {data['demand_value']:g}"),
                              ("switch", "--", "distracted parameter set")):
            r = run[name]
            col[0].plot(t, r["v"], ls=ls, color=OKABE_ITO["blue"], label=lab)
            col[1].plot(t, r["gap"], ls=ls, color=OKABE_ITO["blue"], label=lab)
            col[2].plot(t, r["ts"], ls=ls, color=OKABE_ITO["blue"], label=lab)
        col[0].plot(t, data["leader_v"], color=MODEL_COLORS["leader"], lw=1, label="leader")
        eq = run["equilibrium"]
        col[1].axhline(eq["gap_no_demand"], color=OKABE_ITO["black"], lw=0.8, ls=":",
                       label=f"equilibrium gap, no demand ({eq['gap_no_demand']:.0f} m)")
        col[1].axhline(eq["gap_demand"], color=OKABE_ITO["orange"], lw=0.8, ls=":",
                       label=f"equilibrium gap, demand ({eq['gap_demand']:.0f} m)")
        after = t > tm["t1"] + 1.0
        top = max(float(np.max(run[k]["gap"][after])) for k in ("additive", "switch"))
        col[1].set_ylim(0, 1.1 * max(top, eq["gap_demand"]))
        col[2].axhline(1.0, color=OKABE_ITO["black"], lw=0.6)
        col[2].axhline((1 - d) ** (1 / float(run["params"].gamma)), color=OKABE_ITO["black"],
                       lw=0.8, ls=":", label="BAR equilibrium level (1-δ)^(1/γ)")
        col[2].set_ylim(0, 1.6)
        _regime_strip(col[3], t, run["additive"]["regime"], 1.1, 0.8)
        _regime_strip(col[3], t, run["switch"]["regime"], 0.1, 0.8)
        col[3].set_yticks([0.5, 1.5], ["switch", "additive"])
        col[3].set_ylim(0, 2)
        col[3].grid(False)
        col[0].set_title(f"({'ab'[j]}) {kind} driver, δ = {d:g}")
        col[0].set_ylabel("speed (m/s)")
        col[1].set_ylabel("gap (m)")
        col[2].set_ylabel("task saturation incl. demand (-)")
        col[3].set_ylabel("regime")
        col[3].set_xlabel("time (s)")
        for ax, k in zip(col[:3], range(3), strict=False):
            ax.legend(loc="lower right" if k == 0 else "upper right", fontsize=7)
        for name, x in (("t1 merge", tm["t1"]), ("t2 call", tm["t2"]), ("t4 end", tm["t4"])):
            col[0].annotate(name, (x, 1.0), xycoords=("data", "axes fraction"), fontsize=7,
                            ha="left", va="top")
    axes[-1, -1].legend(handles=_regime_handles(), loc="upper right", ncol=3, fontsize=7,
                        bbox_to_anchor=(1.0, -0.6))
    fig.tight_layout()
    return _save(fig, path)


# -- Fig. 2 -------------------------------------------------------------------------------------
def plot_fig2(data: dict[str, Any], path: str | Path) -> Path:
    """Fig. 2: equilibrium flow and speed surfaces, capacity and cuts.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig2_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    fig = plt.figure(figsize=(14, 8))
    rho, dl = data["rho"], data["delta"]
    R, D = np.meshgrid(rho, dl)
    for k, (key, zl) in enumerate((("flow", "flow (veh/h)"), ("speed", "speed (km/h)"))):
        ax = fig.add_subplot(2, 3, k + 1, projection="3d")
        ax.plot_surface(R, D, data[key], cmap="viridis", linewidth=0, alpha=0.9)
        step = max(1, len(dl) // 9), max(1, len(rho) // 30)
        ax.plot_wireframe(R, D, data[key + "_printed"], rstride=step[0], cstride=step[1],
                          color=OKABE_ITO["vermillion"], linewidth=0.5)
        ax.set_xlabel("density ρ = 1/s (veh/km)")
        ax.set_ylabel("risk sensitivity δ")
        ax.set_zlabel(zl)
        ax.set_title(f"({'ab'[k]}) equilibrium {key}: surface corrected, red wires printed")
        ax.view_init(elev=25, azim=-125 if key == "flow" else -60)
    ax = fig.add_subplot(2, 3, 3)
    ax.plot(dl, data["q_max_cf"], color=OKABE_ITO["blue"], label="corrected, closed form")
    ax.plot(dl, data["q_max"], "o", ms=3, color=OKABE_ITO["blue"], mfc="none",
            label="corrected, max of surface")
    ax.plot(dl, data["q_max_printed"], "--", color=OKABE_ITO["vermillion"],
            label="printed Eq. (16)")
    ax.set_xlabel("risk sensitivity δ")
    ax.set_ylabel("capacity (veh/h)")
    ax.set_title(f"(c) capacity vs δ (γ = {data['gamma']:g})")
    ax.legend()
    picks = [int(np.argmin(np.abs(dl - x))) for x in (0.0, 0.3, 0.6, 0.9)]
    colors = [OKABE_ITO[c] for c in ("green", "orange", "sky", "purple")]
    for k, (key, yl) in enumerate((("flow", "flow (veh/h)"), ("speed", "speed (km/h)"))):
        ax = fig.add_subplot(2, 3, 4 + k)
        for i, c in zip(picks, colors, strict=False):
            ax.plot(rho, data[key][i], color=c, label=f"δ = {dl[i]:.1f} corrected")
            ax.plot(rho, data[key + "_printed"][i], "--", color=c, lw=1,
                    label=f"δ = {dl[i]:.1f} printed")
        ax.set_xlabel("density ρ = 1/s (veh/km)")
        ax.set_ylabel(yl)
        ax.set_title(f"({'de'[k]}) {key}-density cuts")
        if key == "speed":
            ax.set_xlim(0, 150)
        ax.legend(ncol=2, fontsize=7)
    ax = fig.add_subplot(2, 3, 6)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = 100 * (data["flow_printed"] - data["flow"]) / data["flow"]
    im = ax.pcolormesh(rho, dl, rel, cmap="cividis", shading="auto")
    fig.colorbar(im, ax=ax, label="printed - corrected flow (%)")
    ax.set_xlabel("density ρ = 1/s (veh/km)")
    ax.set_ylabel("risk sensitivity δ")
    ax.set_title("(f) error of the printed Eqs. (15)-(16)")
    fig.tight_layout()
    return _save(fig, path)


# -- Fig. 3 -------------------------------------------------------------------------------------
def plot_fig3(data: dict[str, Any], path: str | Path) -> Path:
    """Fig. 3: regime phase diagrams with TS contours and closed-form boundaries.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig3_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    panels = data["panels"]
    ncol = 2
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(11, 4.6 * nrow), squeeze=False)
    for k, (ax, ph) in enumerate(zip(axes.flat, panels, strict=False)):
        ax.pcolormesh(ph["speed"], ph["gap"], ph["regime"].T, cmap=regime_cmap(), vmin=-0.5,
                      vmax=2.5, shading="nearest")
        cs = ax.contour(ph["speed"], ph["gap"], ph["ts"].T, levels=[0.25, 0.5, 0.75, 1.0, 1.5],
                        colors="white", linewidths=0.7)
        ax.clabel(cs, fmt="TS=%.2f", fontsize=7)
        b = ph["boundaries"]
        for key, ls in (("fdr_cfr", "--"), ("cfr_bar", ":"), ("fdr_bar", "-.")):
            ax.plot(b["speed"], b[key], ls=ls, color="black", lw=1.0,
                    label={"fdr_cfr": "FDR = CFR term", "cfr_bar": "CFR = BAR term",
                           "fdr_bar": "FDR = BAR term"}[key])
        ax.set_ylim(ph["gap"][0], ph["gap"][-1])
        ax.set_xlim(ph["speed"][0], ph["speed"][-1])
        sh = ph["share"]
        kind = "risk-averse" if ph["delta"] >= 0.5 else "risk-taking"
        ax.set_title(f"({'abcdefgh'[k]}) {kind}, δ = {ph['delta']:g}, γ = {ph['gamma']:g}: "
                     f"FDR {sh[0]:.0%}, CFR {sh[1]:.0%}, BAR {sh[2]:.0%}")
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel("gap s (m)")
        ax.grid(False)
    handles = _regime_handles() + axes.flat[0].get_legend_handles_labels()[0]
    fig.legend(handles=handles, loc="lower center", ncol=6, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return _save(fig, path)


# -- Figs. 4-5 ----------------------------------------------------------------------------------
def _stability_panel(ax: Any, xn: str, yn: str, grid: dict[str, Any], sim: dict[str, Any] | None,
                     extra: list[tuple[np.ndarray, str, str, str]]) -> None:
    """Stable region, Eq. (37) boundary, extra curves and platoon simulation dots."""
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D

    x, y = grid[xn], grid[yn]
    ax.pcolormesh(x, y, grid["stable"].astype(float), shading="auto",
                  cmap=ListedColormap(["#d9d9d9", "#ffffff"]), vmin=0, vmax=1)
    ax.contour(x, y, grid["margin"], levels=[0.0], colors="black", linewidths=1.6)
    handles = [Line2D([], [], color="black", lw=1.6, label="Eq. (37) boundary"),
               Line2D([], [], marker="s", ls="", color="#d9d9d9", label="unstable by Eq. (37)")]
    for z, color, ls, label in extra:
        ax.contour(x, y, z, levels=[0.0], colors=color, linestyles=ls, linewidths=1.3)
        handles.append(Line2D([], [], color=color, ls=ls, label=label))
    if sim is not None:
        X, Y = np.meshgrid(sim[xn], sim[yn])
        g, m = sim["growth"], sim["margin"]
        un = g > 1.0
        done = np.isfinite(g)
        dis = done & (un != (m < 0))
        ax.plot(X[un & ~dis], Y[un & ~dis], "o", color="black", ms=3.5)
        ax.plot(X[done & ~un & ~dis], Y[done & ~un & ~dis], "o", mfc="none", color="black",
                ms=3.5, mew=0.5, alpha=0.5)
        if dis.any():
            ax.plot(X[dis], Y[dis], "X", color=OKABE_ITO["purple"], ms=7)
        if (~done).any():
            ax.plot(X[~done], Y[~done], "+", color=OKABE_ITO["grey"], ms=5)
        handles += [Line2D([], [], marker="o", ls="", color="black", ms=3.5,
                           label="platoon grows (simulation)"),
                    Line2D([], [], marker="o", ls="", mfc="none", color="black", ms=3.5,
                           label="platoon decays (simulation)"),
                    Line2D([], [], marker="X", ls="", color=OKABE_ITO["purple"],
                           label="simulation disagrees"),
                    Line2D([], [], marker="+", ls="", color=OKABE_ITO["grey"],
                           label="too slow to simulate")]
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13),
              ncol=3, framealpha=0.9)
    ax.grid(False)


def plot_fig4(data: dict[str, Any], path: str | Path) -> Path:
    """Fig. 4: CFR string stability over T x a with the platoon simulation.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig4_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, len(data["panels"]), figsize=(6 * len(data["panels"]), 6),
                             squeeze=False)
    for k, (ax, pn) in enumerate(zip(axes.flat, data["panels"], strict=False)):
        _stability_panel(ax, "T", "a", pn["grid"], pn.get("sim"),
                         [(pn["grid"]["eq38"], OKABE_ITO["orange"], "--", "printed Eq. (38)")])
        ax.set_xlabel("desired time headway T (s)")
        ax.set_ylabel("maximum acceleration a (m/s²)")
        ax.set_title(f"({'ab'[k]}) CFR, v0 = {pn['v0_kmh']:g} km/h, "
                     f"v_e = {pn['v_e'] * 3.6:.0f} km/h")
    fig.tight_layout()
    return _save(fig, path)


def plot_fig5(data: dict[str, Any], path: str | Path) -> Path:
    """Fig. 5: BAR string stability over gamma x delta with the platoon simulation.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig5_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, len(data["panels"]), figsize=(6 * len(data["panels"]), 6),
                             squeeze=False)
    for k, (ax, pn) in enumerate(zip(axes.flat, data["panels"], strict=False)):
        is_bar = (pn["grid"]["regime"] == BAR).astype(float) - 0.5
        _stability_panel(ax, "gamma", "delta", pn["grid"], pn.get("sim"), [
            (pn["printed"], OKABE_ITO["vermillion"], "--", "printed Eq. (39)"),
            (is_bar, OKABE_ITO["blue"], ":", "BAR governs the equilibrium above"),
        ])
        ax.set_xlabel("smoothness exponent γ (-)")
        ax.set_ylabel("risk sensitivity δ (-)")
        ax.set_title(f"({'ab'[k]}) v_e = {pn['v_kmh']:g} km/h")
    fig.tight_layout()
    return _save(fig, path)


# -- Figs. 9-10 ---------------------------------------------------------------------------------
def plot_fig9(data: dict[str, Any], path: str | Path) -> Path:
    """Figs. 9-10: observed vs simulated position, gap and speed of pairs.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig9_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    pairs = data["pairs"]
    fig, axes = plt.subplots(3, max(1, len(pairs)), figsize=(6 * max(1, len(pairs)), 9),
                             sharex="col", squeeze=False)
    for j, pr in enumerate(pairs):
        t = pr["t"]
        col = axes[:, j]
        x0 = pr["follower_x"][0]
        col[0].plot(t, pr["leader_x"] - x0, color=MODEL_COLORS["leader"], label="leader")
        col[0].plot(t, pr["follower_x"] - x0, color=MODEL_COLORS["observed"], lw=1.6,
                    label="observed follower")
        col[1].plot(t, pr["gap"], color=MODEL_COLORS["observed"], lw=1.6, label="observed")
        col[2].plot(t, pr["leader_v"], color=MODEL_COLORS["leader"], label="leader")
        col[2].plot(t, pr["follower_v"], color=MODEL_COLORS["observed"], lw=1.6,
                    label="observed follower")
        for model, sim in pr["models"].items():
            name = model_name(model).upper()
            lab = f"{name} (RMSE {sim['rmse_cal']:.2f} / {sim['rmse_val']:.2f} m)"
            plus = model_name(model) == MODEL_NAMES[IDM_PLUS]
            ls = "--" if plus else "-"
            col[0].plot(t, sim["x"] - x0, ls=ls, color=MODEL_COLORS[model], label=name)
            col[2].plot(t, sim["v"], ls=ls, color=MODEL_COLORS[model], label=name)
            if plus:
                col[1].plot(t, sim["gap"], ls=ls, color=MODEL_COLORS[model], label=lab)
            else:
                col[1].plot(t, sim["gap"], color=MODEL_COLORS[model], lw=0.6, alpha=0.6)
                for r in range(len(REGIME_NAMES)):
                    mask = sim["regime"] == r
                    if mask.any():
                        col[1].scatter(t[mask], sim["gap"][mask], s=4, color=REGIME_COLORS[r],
                                       label=f"IDMTS {REGIME_NAMES[r]}", zorder=3)
                col[1].plot([], [], color=MODEL_COLORS[model], label=lab)
        for ax in col:
            ax.axvline(t[pr["k_cal"]], color=OKABE_ITO["grey"], ls=":", lw=1)
        col[0].annotate("calibration | validation", (t[pr["k_cal"]], 0.02),
                        xycoords=("data", "axes fraction"), ha="center", fontsize=7)
        ts_ = pr["models"].get("idmts", {}).get("params")
        extra = (f", δ = {float(ts_.delta):.2f}, γ = {float(ts_.gamma):.2f}"
                 if ts_ is not None else "")
        col[0].set_title(f"({'abcd'[j]}) pair {pr['pair_id']} ({pr['reason']}){extra}",
                         fontsize=9)
        col[0].set_ylabel("position (m)")
        col[1].set_ylabel("gap (m)")
        col[2].set_ylabel("speed (m/s)")
        col[2].set_xlabel("time (s)")
        for ax in col:
            ax.legend(fontsize=7, loc="best", ncol=2 if ax is col[1] else 1)
    fig.tight_layout()
    return _save(fig, path)


def plot_rmse(data: dict[str, Any], path: str | Path) -> Path:
    """IDMTS against IDM+ gap RMSE per pair, calibration and validation.

    Parameters
    ----------
    data : dict of str to Any
        What ``idmts_env.analysis.fig9_data`` returns.
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    plt = pyplot()
    w = data["rmse"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, part in zip(axes, ("cal", "val"), strict=False):
        a = w.get(f"rmse_{part}_idm+")
        b = w.get(f"rmse_{part}_idmts")
        if a is None or b is None:
            continue
        ok = np.isfinite(a.to_numpy(float)) & np.isfinite(b.to_numpy(float))
        a, b = a.to_numpy(float)[ok], b.to_numpy(float)[ok]
        lim = max(1.0, float(np.max(np.concatenate([a, b]))) * 1.05) if len(a) else 1.0
        ax.plot([0, lim], [0, lim], color=OKABE_ITO["grey"], lw=1, label="equal RMSE")
        ax.plot(a, b, "o", color=MODEL_COLORS["idmts"], ms=4,
                label=f"pairs (IDMTS better on {np.mean(b < a):.0%})")
        ax.set_xlim(0, lim)
        ax.set_ylim(0, lim)
        ax.set_aspect("equal")
        ax.set_xlabel(f"IDM+ gap RMSE, {'calibration' if part == 'cal' else 'validation'} (m)")
        ax.set_ylabel(f"IDMTS gap RMSE, {'calibration' if part == 'cal' else 'validation'} (m)")
        ax.legend()
    fig.tight_layout()
    return _save(fig, path)
