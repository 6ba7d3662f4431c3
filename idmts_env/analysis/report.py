"""``report.md`` with every reproduced figure and table, each with a reading of its data.

The numbers in the text come from the same arrays as the pixels.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..calibration.data import PairBatch
from ..calibration.paper import paper_mean_params
from ..models import BAR, CFR, FDR, IDM_PLUS, IDMTS, KMH, MODEL_NAMES, model_name
from . import plots
from .equilibrium import fig2_data, fig3_data
from .scenario import adaptation_table, fig1_data
from .stability import fig4_data, fig5_data
from .tables import comparison_table, read_params, summarize
from .trajectories import fig9_data

FIG5_DRIVER = {k: v for k, v in paper_mean_params("5").items() if k in ("a", "s0", "T")}
FIG5_DRIVER["b"] = paper_mean_params("5")["b"]
"""Fig. 5 driver: a, b, s0, T of the paper's Table 5 IDMTS means (a typical NGSIM driver)."""

TABLE_FOR_LABEL = {"ngsim": "5", "normal": "3", "distracted": "4"}
"""The paper table a ``--table`` label is compared with."""


def _versions() -> str:
    """Versions of Python and the numerical libraries, and the platform."""
    import matplotlib
    import numba
    import pandas
    import scipy

    return (f"Python {platform.python_version()}, numpy {np.__version__}, numba "
            f"{numba.__version__}, scipy {scipy.__version__}, pandas {pandas.__version__}, "
            f"matplotlib {matplotlib.__version__}; {platform.machine()}, {platform.system()}")


def _pct(x: float) -> str:
    """A share as a whole percentage."""
    return f"{100 * x:.0f} %"


# -- readings -----------------------------------------------------------------------------------
def read_fig1(d: dict[str, Any], tab: dict[str, Any]) -> str:
    """Reading of Fig. 1 computed from its data.

    Parameters
    ----------
    d : dict of str to Any
        ``idmts_env.analysis.fig1_data``.
    tab : dict of str to Any
        ``idmts_env.analysis.adaptation_table``.

    Returns
    -------
    str
        Markdown text.
    """
    r8, r2 = d["runs"][0.8], d["runs"][0.2]
    tm = d["times"]
    call = (d["t"] >= tm["t2"]) & (d["t"] < tm["t4"])
    pre = (d["t"] >= tm["t1"] + 20) & (d["t"] < tm["t2"])

    def share(run: dict[str, Any], mask: np.ndarray) -> float:
        return float(np.mean(run["regime"][mask] == BAR))

    e8, e2 = r8["equilibrium"], r2["equilibrium"]
    q = d["demand_value"]
    on = tab["bar_onset_demand"]
    slow = adaptation_table(v=5.0, driver=d["driver"])["bar_onset_demand"]
    gaps = tab["gap"]
    p = d["driver"]
    return (
        f"Driver: a {p.a:g} m/s², b {p.b:g} m/s², s0 {p.s0:g} m, T {p.T:g} s, γ {p.gamma:g}, "
        f"v0 {p.v0 / KMH:.0f} km/h; leader merges at t1 = {tm['t1']:g} s 35 m ahead and "
        f"settles at {d['v_final']:.0f} m/s; phone call t2 = {tm['t2']:g} s to t4 = "
        f"{tm['t4']:g} s as additive secondary-task demand {q:g} (units of task capacity, "
        f"Eq. 1). Before the call the risk-averse driver (δ 0.8) already follows in BAR "
        f"({_pct(share(r8['additive'], pre))} of the pre-call following time) at its "
        f"no-demand BAR gap of {e8['gap_no_demand']:.0f} m, larger than the CFR gap "
        f"{e8['cfr_gap']:.0f} m; the risk-taking driver (δ 0.2) is in CFR at "
        f"{e2['gap_no_demand']:.0f} m (BAR in {_pct(share(r2['additive'], pre))}). During the "
        f"call both adapt: BAR governs {_pct(share(r8['additive'], call))} (δ 0.8) and "
        f"{_pct(share(r2['additive'], call))} (δ 0.2) of the call; the equilibrium gap at "
        f"{d['v_final']:.0f} m/s grows from {e8['gap_no_demand']:.0f} to "
        f"{e8['gap_demand']:.0f} m (δ 0.8) and from {e2['gap_no_demand']:.0f} to "
        f"{e2['gap_demand']:.0f} m (δ 0.2), so the risk-averse driver adapts more (the speed dip "
        f"is {r8['additive']['v'][call].min():.1f} vs {r2['additive']['v'][call].min():.1f} m/s "
        f"minimum) but the risk-taker adapts too. BAR has no relative-speed term (f_dv = 0), so "
        f"the adaptation overshoots and oscillates before settling. With additive demand the "
        f"paper's Fig. 1b reading (\"the risk-taker does not adapt\") holds only for small "
        f"demand; in closed form BAR takes over for δ 0.2 as soon as the demand exceeds "
        f"{on[1]:.4f}, and the gap grows by {gaps[1, 1] - gaps[1, 0]:.1f} m at demand 0.05 vs "
        f"{gaps[0, 1] - gaps[0, 0]:.1f} m for δ 0.8. That onset depends on speed (it is "
        f"(1-δ)^(1/γ) - vT/(s0 + vT), the BAR ratio minus the CFR one): "
        f"{slow[1]:.2f} at 5 m/s against {on[1]:.4f} at {tab['v']:g} m/s, so with additive "
        f"demand the risk-taker's adaptation is small at speed and absent in slow traffic "
        f"below a demand of about {slow[1]:.2f}. The dashed lines switch to a distracted parameter "
        f"set instead (the paper's approach of calibrating normal and distracted driving "
        f"separately): a, b, s0, v0, T scaled by the Table 4 / Table 3 IDMTS means ("
        + ", ".join(f"{k} x{v:.3f}" for k, v in d["ratios"].items())
        + f"), no demand; the gap then moves to {e8['gap_switch']:.0f} m (δ 0.8) and "
        f"{e2['gap_switch']:.0f} m (δ 0.2), a milder adaptation than demand {q:g}.")


def adaptation_md(tab: dict[str, Any]) -> str:
    """The closed-form adaptation table as markdown.

    Parameters
    ----------
    tab : dict of str to Any
        ``idmts_env.analysis.adaptation_table``.

    Returns
    -------
    str
        Markdown text.
    """
    head = "| δ | " + " | ".join(f"demand {q:g}" for q in tab["demands"]) + " |"
    lines = [head, "|---|" + "---|" * len(tab["demands"])]
    for d, row in zip(tab["deltas"], tab["gap"], strict=False):
        lines.append(f"| {d:g} | " + " | ".join(f"{g:.1f} m" for g in row) + " |")
    return (f"Closed-form equilibrium gap at {tab['v']:g} m/s (CFR gap s0 + vT = "
            f"{tab['cfr_gap']:.1f} m; BAR gap vT / ((1-δ)^(1/γ) - demand)):\n\n"
            + "\n".join(lines))


def read_fig2(d: dict[str, Any]) -> str:
    """Reading of Fig. 2 computed from its data.

    Parameters
    ----------
    d : dict of str to Any
        ``idmts_env.analysis.fig2_data``.

    Returns
    -------
    str
        Markdown text.
    """
    dl = d["delta"]
    picks = [int(np.argmin(np.abs(dl - x))) for x in (0.0, 0.5, 0.9)]
    err = float(np.max(np.abs(d["q_max"] - d["q_max_cf"]) / d["q_max_cf"]))
    caps = "; ".join(f"δ {dl[i]:.1f}: {d['q_max_cf'][i]:.0f} veh/h corrected vs "
                     f"{d['q_max_printed'][i]:.0f} printed" for i in picks)
    p = d["params"]
    d_on = 1 - (p.v0 * p.T / (p.v0 * p.T + p.s0)) ** d["gamma"]
    d_pr = 1 - p.v0 * p.T / (p.v0 * p.T + p.s0)
    return (
        f"γ = {d['gamma']:g} (the paper does not state it; 3 is its calibrated mode), the "
        f"Fig. 3 driver (a 1.0, b 1.5, s0 2 m, v0 120 km/h, T 1.2 s), density ρ = 1/s "
        f"(the paper's convention, no vehicle length, so the jam density is 1/s0 = "
        f"{1000 / p.s0:.0f} veh/km). Surfaces: corrected Eqs. (13)-(16) with "
        f"(1-δ)^(1/γ); red wires and dashed lines: the printed (1-δ) form. The corrected "
        f"flow has the expected triangular-with-plateau shape: free branch v0ρ, BAR plateau "
        f"(1-δ)^(1/γ)/T, congested branch (1-ρs0)/T. Capacity (maximum of the surface, equal "
        f"to the closed form min[v0/(v0T+s0), (1-δ)^(1/γ)/T] within {100 * err:.2f} %): "
        f"{caps}. BAR caps the flow only for δ > {d_on:.3f}; below that, IDMTS has IDM+'s "
        f"capacity; the printed form starts the drop earlier (δ > {d_pr:.3f}) and makes it "
        f"much deeper: linear in δ instead of (1-δ)^(1/γ). The paper's qualitative reading "
        f"(higher δ, lower flow and speed) "
        f"holds for both forms; its numbers follow the printed form only for γ = 1.")


def read_fig3(d: dict[str, Any]) -> str:
    """Regime shares of Fig. 3 as a table and their reading.

    Parameters
    ----------
    d : dict of str to Any
        ``idmts_env.analysis.fig3_data``.

    Returns
    -------
    str
        Markdown text.
    """
    rows = []
    for ph in d["panels"]:
        sh = ph["share"]
        rows.append(f"| {ph['delta']:g} | {ph['gamma']:g} | {_pct(sh[0])} | {_pct(sh[1])} | "
                    f"{_pct(sh[2])} |")
    tab = "| δ | γ | FDR | CFR | BAR |\n|---|---|---|---|---|\n" + "\n".join(rows)
    p3 = [ph for ph in d["panels"] if ph["gamma"] == 3.0]
    hi = {ph["delta"]: ph["share"][2] for ph in p3}
    fdr = p3[0]
    fdr_v = fdr["speed"][np.any(fdr["regime"] == FDR, axis=1)]
    return (
        tab + "\n\n"
        f"50 x 50 grid, speed 1-25 m/s x gap 10-100 m at dv = 0, a 1.0, b 1.5, s0 2.0 m, v0 "
        f"120 km/h, T 1.2 s; γ is not given in the paper: the first row uses γ = 3, the second "
        f"γ = 1. White lines: task saturation TS = vT/s; black lines: closed-form curves where "
        f"two terms of Eq. (10) are equal. With γ = 3 the BAR share is {_pct(hi.get(0.8, 0))} "
        f"for δ 0.8 and {_pct(hi.get(0.2, 0))} for δ 0.2, as the paper says: the risk-averse "
        f"driver adapts over a much larger part of the plane (for δ 0.2 only where TS > ~0.9). "
        f"One statement of the paper does not hold: FDR is not 'confined to lower speeds and "
        f"larger spacings'. At dv = 0 the free term 1-(v/v0)^4 is the smallest only at high "
        f"speed and large gap (here v >= {fdr_v.min() if len(fdr_v) else float('nan'):.1f} "
        f"m/s), because it is close to 1 at low speed. With γ = 1 the BAR term "
        f"1 - TS/(1-δ) is below the other two almost everywhere, even at TS 0.1-0.3 for δ "
        f"0.2, which is why the paper's choice of γ matters for Fig. 3.")


def read_fig4(d: dict[str, Any]) -> str:
    """Reading of Fig. 4 computed from its data.

    Parameters
    ----------
    d : dict of str to Any
        ``idmts_env.analysis.fig4_data``.

    Returns
    -------
    str
        Markdown text.
    """
    parts = []
    for pn in d["panels"]:
        g = pn["grid"]
        ag = pn.get("agreement")
        st = g["stable"]
        mono = float(np.mean(np.all(np.diff(st.astype(int), axis=0) >= 0, axis=0)))
        s = (f"v0 {pn['v0_kmh']:g} km/h (v_e {pn['v_e'] * 3.6:.0f} km/h): "
             f"{_pct(st.mean())} of the T x a grid stable; stability never lost by raising a "
             f"in {_pct(mono)} of the T columns")
        if ag:
            s += (f"; simulation agrees with Eq. (37) at {ag['agree']} of {ag['n']} platoon "
                  f"points ({ag['agree_far']} of {ag['n_far']} away from the boundary, "
                  f"|Eq. 37| > 0.05)")
        parts.append(s)
    p = d["panels"][0]["params"]
    return (
        "; ".join(parts) + ". "
        f"Convention: the paper (after Sun et al. 2018) names desired speeds but the CFR "
        f"criterion depends on the equilibrium speed, and IDM+ has no CFR equilibrium at v0, so "
        f"each panel is evaluated at v_e = {d['v_ratio']:g} v0, s_e = s0 + v_e T (IDM+, i.e. "
        f"IDMTS with δ = 0), b {p.b:g} m/s², s0 {p.s0:g} m, length 5 m. The printed Eq. (38) "
        f"(orange dashed) coincides with the Eq. (37) boundary: Eq. (38) is right. Dots: a "
        f"platoon of 20 identical followers at equilibrium behind a head that makes a 0.2 m/s "
        f"Gaussian speed dip (widths 5, 15, 40 s); filled where the L2 norm of the last "
        f"follower's speed deviation exceeds the head's. Raising a or T stabilises, as the "
        f"paper says. 'Higher speed stabilises' holds only for a > b: at s_e = s0 + vT, "
        f"Eq. (38) is 1 - s0/(aT²) + (v/(aT))(sqrt(a/b) - 1), increasing in v iff a > b; with "
        f"b = {p.b:g} the 120 km/h panel is less stable for a < {p.b:g} m/s² and more "
        f"stable above it" + _speed_effect(d) + ".")


def _speed_effect(d: dict[str, Any]) -> str:
    """Stable shares below and above a = b in the two Fig. 4 panels."""
    if len(d["panels"]) != 2:
        return ""
    lo, hi = d["panels"]
    b = float(lo["params"].b)
    a = lo["grid"]["a"]
    below, above = a < b, a > b
    s_lo, s_hi = lo["grid"]["stable"], hi["grid"]["stable"]
    return (f" (stable share for a < b: {_pct(s_lo[below].mean())} at {lo['v0_kmh']:g} km/h vs "
            f"{_pct(s_hi[below].mean())} at {hi['v0_kmh']:g} km/h; for a > b: "
            f"{_pct(s_lo[above].mean())} vs {_pct(s_hi[above].mean())})")


def read_fig5(d: dict[str, Any], drv: dict[str, float]) -> str:
    """Reading of Fig. 5 computed from its data.

    Parameters
    ----------
    d : dict of str to Any
        ``idmts_env.analysis.fig5_data``.
    drv : dict of str to float
        The driver's a, b (m/s2), s0 (m) and T (s).

    Returns
    -------
    str
        Markdown text.
    """
    parts = []
    for pn in d["panels"]:
        g = pn["grid"]
        bar = g["regime"] == BAR
        st = g["stable"]
        hi_g = bar & (g["gamma"][None, :] > 1.5)
        ag = pn.get("agreement")
        s = (f"v_e {pn['v_kmh']:g} km/h: BAR governs {_pct(bar.mean())} of the γ x δ grid; "
             f"of those points {_pct(st[bar].mean())} are string stable by Eq. (37), "
             f"{_pct(st[hi_g].mean() if hi_g.any() else float('nan'))} of those with γ > 1.5 "
             f"(the printed Eq. (39) calls {_pct(np.mean(pn['printed'][hi_g] > 0))} of them "
             f"stable)")
        if ag:
            s += (f"; simulation agrees at {ag['agree']} of {ag['n']} points "
                  f"({ag['agree_far']} of {ag['n_far']} away from the boundary; "
                  f"{ag['n_skipped']} too slow to simulate)")
        parts.append(s)
    return (
        "; ".join(parts) + ". "
        f"Driver: a {drv['a']:.2f} m/s², b {drv['b']:.2f} m/s², s0 {drv['s0']:.2f} m, T "
        f"{drv['T']:.2f} s (the paper's Table 5 IDMTS means; it does not say which values Fig. "
        f"5 used), v0 = v_e / {d['v_ratio']:g} so that FDR is inactive. Below the dotted blue "
        f"line CFR governs the equilibrium (small δ: the BAR gap v T/(1-δ)^(1/γ) is shorter "
        f"than s0 + vT) and the CFR criterion applies. In BAR, Eq. (37) with f_s = aγ/s_e, "
        f"f_v = -aγ/v_e, f_dv = 0 gives a γ T / (v (1-δ)^(1/γ)) > 2 (README, corrections), not "
        f"the printed Eq. (39) (red dashed, which is not even dimensionless). The corrected "
        f"criterion reverses the paper's reading: stability falls with speed (v in the "
        f"denominator; compare the panels) and γ > 1.5 does not guarantee it. In γ it is "
        f"not monotone: γ (1-δ)^(-1/γ) is smallest at γ = -ln(1-δ), so stability rises "
        f"with γ only above that value, and the stable BAR points are those with small γ and "
        f"large δ, whose equilibrium gaps are very long. The platoon simulation (dots) "
        f"follows the corrected boundary, not the printed one.")


def read_fig9(d: dict[str, Any], source: str) -> str:
    """Reading of Figs. 9-10 computed from their data.

    Parameters
    ----------
    d : dict of str to Any
        ``idmts_env.analysis.fig9_data``.
    source : str
        Where the calibration comes from.

    Returns
    -------
    str
        Markdown text.
    """
    w = d["rmse"]
    parts = []
    for pr in d["pairs"]:
        ms = pr["models"]
        txt = f"pair {pr['pair_id']} ({pr['reason']}): " + ", ".join(
            f"{model_name(m).upper()} {s['rmse_cal']:.2f} / {s['rmse_val']:.2f} m"
            for m, s in ms.items())
        if MODEL_NAMES[IDMTS] in ms:
            reg = ms[MODEL_NAMES[IDMTS]]["regime"]
            txt += (f" (IDMTS in BAR {_pct(np.mean(reg == BAR))}, CFR "
                    f"{_pct(np.mean(reg == CFR))}, FDR {_pct(np.mean(reg == FDR))} of the time)")
        parts.append(txt)
    dev = max((abs(s["rmse_cal"] - s["rmse_cal_file"]) for pr in d["pairs"]
               for s in pr["models"].values()), default=float("nan"))
    diff = (w["rmse_cal_idmts"] - w["rmse_cal_idm+"]).to_numpy(float) if len(w) else np.zeros(0)
    vdiff = ((w["rmse_val_idmts"] - w["rmse_val_idm+"]).to_numpy(float)
             if len(w) and "rmse_val_idmts" in w else np.zeros(0))

    def three(x: np.ndarray) -> str:
        x = x[np.isfinite(x)]
        return (f"lower on {int(np.sum(x < -1e-3))}, equal within 1 mm on "
                f"{int(np.sum(np.abs(x) <= 1e-3))}, higher on {int(np.sum(x > 1e-3))}")

    med = ""
    if len(w) and "rmse_val_idmts" in w:
        med = (f"; median validation RMSE {np.nanmedian(w['rmse_val_idm+']):.2f} m (IDM+) vs "
               f"{np.nanmedian(w['rmse_val_idmts']):.2f} m (IDMTS)")
    return (
        f"Calibration: {source}. Gap RMSE calibration / validation: " + "; ".join(parts)
        + f". Pairs chosen by rule: the largest calibration-RMSE improvement of IDMTS over "
        f"IDM+ and the median IDMTS pair. The calibration part is simulated from the observed "
        f"state at the first sample, the validation part (after the dotted line) from the "
        f"observed state at the split, as `idmts calibrate` scores them; the recomputed "
        f"calibration RMSE matches params.csv within {dev:.1e} m. Over all {len(w)} pairs "
        f"IDMTS's calibration RMSE is {three(diff)} pairs, its validation RMSE "
        f"{three(vdiff)}{med} (second figure). IDMTS does not strictly contain IDM+ within the "
        f"Table 2 bounds (with TS > 1 its BAR term brakes for every δ), so a lower "
        f"calibration RMSE is not guaranteed; validation is the fair comparison.")


def read_table(ours: dict[str, Any], table: str | None) -> str:
    """Reading of a calibrated-parameter table.

    Parameters
    ----------
    ours : dict of str to Any
        ``idmts_env.analysis.summarize`` of a calibration.
    table : str or None
        The paper table it is compared with (``"5"`` adds the paper's RMSEs).

    Returns
    -------
    str
        Markdown text.
    """
    if not ours:
        return "No rows."
    txt = []
    for m in (MODEL_NAMES[IDM_PLUS], MODEL_NAMES[IDMTS]):
        if m in ours and "rmse_cal" in ours[m]:
            o = ours[m]
            txt.append(f"{model_name(m).upper()}: RMSE {o['rmse_cal'][0]:.2f} m "
                       f"calibration, {o.get('rmse_val', (np.nan,))[0]:.2f} m validation")
    s = "; ".join(txt) + "."
    if table == "5":
        s += (" The paper reports 4.72 / 5.32 m (IDM+) and 3.98 / 4.81 m (IDMTS) on 396 "
              "lane-2 pairs. Our data are smoothed, congested pairs from several lanes "
              "(see the data README), so both RMSEs are lower and the two models closer; v0 is "
              "poorly identified in congestion (the follower rarely drives freely), which "
              "explains the spread of v0.")
    return s


# -- the report ---------------------------------------------------------------------------------
def _calibrate(out: Path, data: str | None, pop: int, iters: int, log: Callable) -> Path:
    """Calibrate (``idmts calibrate``'s defaults otherwise) into ``out/calibration``; returns
    that folder."""
    from ..calibration.run import parse_models, run_calibration, select_pairs, settings_from
    from ..calibration.settings import config_defaults

    cal = out / "calibration"
    d = config_defaults()
    log(f"calibrating ({'bundled sample' if not data else data}, pop {pop} x {iters} iters)")
    run_calibration(select_pairs(data, filter=d["filter"]), parse_models(d["models"]),
                    settings_from({"pop": pop, "iters": iters}), cal, workers=d["workers"],
                    chunk_size=d["chunk_size"], population_from=d["population_from"],
                    progress=False)
    return cal


def _pairs_for(cal: Path, data: str | None) -> PairBatch:
    """The pairs of a calibration: ``data``, else the file in its ``run.json``, else the
    bundled sample."""
    from ..calibration.data import load_pairs

    if data is None:
        run = cal / "run.json"
        if run.exists():
            src = json.loads(run.read_text()).get("data")
            if src and Path(src).exists():
                data = src
    return load_pairs(data) if data else load_pairs()


def build_report(out: str | Path, calibration: str | Path | None = None,
                 data: str | Path | None = None, tables: dict[str, str] | None = None,
                 quick: bool = False, calib_pop: int = 200, calib_iters: int = 100,
                 log: Callable[[str], Any] = print, command: str | None = None) -> Path:
    """Write every figure (PNG) and ``report.md`` into a folder.

    Parameters
    ----------
    out : str or pathlib.Path
        Output folder.
    calibration : str, pathlib.Path or None
        A folder with ``params.csv`` from ``idmts calibrate`` (Table 5 and Figs. 9-10); None:
        the bundled sample (or ``data``) is calibrated here.
    data : str, pathlib.Path or None
        The pairs of Figs. 9-10 (default: the calibration's data, else the bundled sample).
    tables : dict of str to str or None
        More calibrations {label: folder}; labels ``normal`` and ``distracted`` are compared
        with the paper's Tables 3 and 4.
    quick : bool
        Coarser grids and a tiny calibration budget.
    calib_pop : int
        Population when calibrating here (dimensionless).
    calib_iters : int
        Iterations when calibrating here (dimensionless).
    log : callable
        Receives progress messages.
    command : str or None
        The command line printed in the report's header.

    Returns
    -------
    pathlib.Path
        The path of ``report.md``.

    Raises
    ------
    ValueError
        When the calibration's pair ids are not in the data.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    times: dict[str, float] = {}
    n_grid, n_sim = (30, 6) if quick else (50, 12)
    md: list[str] = []

    def timed(name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        r = fn()
        times[name] = time.perf_counter() - t0
        log(f"{name}: {times[name]:.1f} s")
        return r

    d1 = timed("Fig. 1", lambda: fig1_data())
    tab1 = adaptation_table()
    plots.plot_fig1(d1, out / "fig1_distraction.png")
    md += ["## Fig. 1: distraction scenario, risk-averse vs risk-taking driver",
           "![Fig. 1](fig1_distraction.png)", read_fig1(d1, tab1), adaptation_md(tab1)]

    d2 = timed("Fig. 2", lambda: fig2_data(deltas=np.linspace(0, 0.9, 46 if not quick else 19)))
    plots.plot_fig2(d2, out / "fig2_equilibrium.png")
    md += ["## Fig. 2: equilibrium flow and speed over density and δ",
           "![Fig. 2](fig2_equilibrium.png)", read_fig2(d2)]

    d3 = timed("Fig. 3", lambda: fig3_data(n=n_grid))
    plots.plot_fig3(d3, out / "fig3_phase.png")
    md += ["## Fig. 3: regime phase diagrams", "![Fig. 3](fig3_phase.png)", read_fig3(d3)]

    d4 = timed("Fig. 4", lambda: fig4_data(n=n_grid, n_sim=n_sim))
    plots.plot_fig4(d4, out / "fig4_stability_cfr.png")
    md += ["## Fig. 4: string stability, car-following regime (T x a)",
           "![Fig. 4](fig4_stability_cfr.png)", read_fig4(d4)]

    d5 = timed("Fig. 5", lambda: fig5_data(n=n_grid, n_sim=n_sim, **FIG5_DRIVER))
    plots.plot_fig5(d5, out / "fig5_stability_bar.png")
    md += ["## Fig. 5: string stability, behaviour-adaptation regime (γ x δ)",
           "![Fig. 5](fig5_stability_bar.png)", read_fig5(d5, FIG5_DRIVER)]

    if calibration is None:
        pop, iters = (16, 8) if quick else (calib_pop, calib_iters)
        cal = timed("calibration", lambda: _calibrate(out, data, pop, iters, log))
        source = (f"computed here on {'the bundled NGSIM I-80 sample' if not data else data} "
                  f"with `idmts calibrate --pop {pop} --iters {iters}` (the paper's budget is "
                  f"200 x 100)")
    else:
        cal = Path(calibration)
        source = f"read from `{cal}`"
        run = cal / "run.json"
        if run.exists():
            info = json.loads(run.read_text())
            st = info.get("settings", {})
            source += (f" ({Path(info.get('data', '?')).name}, {info.get('selection', '')}, "
                       f"{st.get('method', '?')} pop {st.get('pop', '?')} x "
                       f"{st.get('iters', '?')} iterations; made by `idmts calibrate --data "
                       f"{Path(info.get('data', '?')).name} --pop {st.get('pop', '?')} --iters "
                       f"{st.get('iters', '?')} --seed {st.get('seed', '?')} --method "
                       f"{st.get('method', '?')} --gamma {st.get('gamma', '?')}`)")
    df = read_params(cal)
    batch = _pairs_for(cal, None if data is None else str(data))
    common = set(df["pair_id"].astype(int)) & set(int(p) for p in batch.pair_id)
    if not common:
        raise ValueError(f"{cal / 'params.csv'}: none of its pair ids is in {batch.source}; "
                         f"pass the calibrated data with --data")
    d9 = timed("Figs. 9-10", lambda: fig9_data(df, batch))
    plots.plot_fig9(d9, out / "fig9_10_pairs.png")
    plots.plot_rmse(d9, out / "fig9_10_rmse.png")
    md += ["## Figs. 9-10: observed vs IDM+ vs IDMTS on NGSIM I-80 pairs",
           "![Figs. 9-10](fig9_10_pairs.png)", read_fig9(d9, source),
           "![RMSE per pair](fig9_10_rmse.png)"]

    ours = summarize(df)
    md += ["## Table 5: calibrated parameters on NGSIM I-80 (ours beside the paper's)",
           f"Calibration {source}; {df['pair_id'].nunique()} pairs. v0 in km/h; γ* is the "
           f"mode when γ is categorical.", comparison_table(ours, "5"), read_table(ours, "5")]
    for label, folder in (tables or {}).items():
        tno = TABLE_FOR_LABEL.get(label.lower())
        o = summarize(read_params(folder))
        title = {"3": "Table 3 layout (normal driving)", "4": "Table 4 layout (distracted "
                 "driving)"}.get(tno or "", f"Table 3-5 layout ({label})")
        md += [f"## {title}: `{folder}`", comparison_table(o, tno), read_table(o, tno)]

    total = time.perf_counter() - t_all
    head = [
        "# IDMTS paper reproduction: figures and tables",
        "Kashifi, *A Task-difficulty Car-following Model* (IDMTS). Every figure below is "
        "regenerated by `idmts figures` from functions of `idmts_env.analysis` that return "
        "the plotted data; the paper's printed errors (README, corrections: Eqs. 13, 15, 16, 39) "
        "are corrected and the printed forms drawn next to the corrected ones. SI units "
        "unless stated; regime colours FDR green, CFR vermillion, BAR blue (Okabe-Ito).",
        (f"Command: `{command}`. " if command else "")
        + f"Generated in {total:.0f} s ({', '.join(f'{k} {v:.1f} s' for k, v in times.items())})"
        f"{' with --quick' if quick else ''}; {_versions()}.",
    ]
    path = out / "report.md"
    path.write_text("\n\n".join(head + md) + "\n")
    log(f"wrote {path}")
    return path
