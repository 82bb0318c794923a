"""Figures of the test-data analysis: the paper's Figs. 4, 5 and 6 [1] with the Table 1
points, and the calibration of C_R / C_D.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas (no pyplot,
no global state, no display needed) and written as PNG by :func:`save_png`, atomically.
Each type of parachute keeps the symbol of Table 1 [1]: disk-gap-band circle, ringsail
square, Hemisflo triangle, Hyperflo cross, Parasonic inverted triangle, extended skirt
plus.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

from pipeline import io
from pipeline.contracts.calibration import Calibration

#: Table 1's symbol and a label for each type.
TYPE_STYLE: dict[str, dict[str, str]] = {
    "disk_gap_band": {"marker": "o", "label": "Disk-gap-band"},
    "ringsail": {"marker": "s", "label": "Ringsail"},
    "hemisflo": {"marker": "^", "label": "Hemisflo"},
    "hyperflo": {"marker": "X", "label": "Hyperflo"},
    "parasonic": {"marker": "v", "label": "Parasonic"},
    "extended_skirt": {"marker": "P", "label": "Extended skirt"},
}
TYPE_COLOR: dict[str, str] = {
    "disk_gap_band": "#1f77b4",
    "ringsail": "#d62728",
    "hemisflo": "#2ca02c",
    "hyperflo": "#9467bd",
    "parasonic": "#ff7f0e",
    "extended_skirt": "#8c564b",
}
DPI = 150


def new_figure(width: float = 6.4, height: float = 4.8) -> Figure:
    """An empty figure on the Agg canvas [in]."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path: str | os.PathLike) -> None:
    """Write ``fig`` as PNG to ``path`` atomically."""
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)


def _style(kind: str) -> dict[str, str]:
    return TYPE_STYLE.get(kind, {"marker": "D", "label": kind})


def _scatter_types(ax, frame: pd.DataFrame, x: str, y: str, types: Sequence[str] | None = None,
                   wind_tunnel_filled: bool = False) -> None:
    kinds = list(dict.fromkeys(frame["parachute_type"])) if types is None else list(types)
    for kind in kinds:
        rows = frame[frame["parachute_type"] == kind]
        rows = rows[np.isfinite(rows[x].to_numpy(float)) & np.isfinite(rows[y].to_numpy(float))]
        if rows.empty:
            continue
        style = _style(kind)
        color = TYPE_COLOR.get(kind, "k")
        wind = np.isinf(rows["k_t"].to_numpy(float)) if "k_t" in rows else np.zeros(len(rows), bool)
        if wind_tunnel_filled:
            ax.scatter(rows[x][~wind], rows[y][~wind], marker=style["marker"], s=46, facecolors="none",
                       edgecolors=color, linewidths=1.4, zorder=3, label=f"{style['label']}, flight (k_t finite)")
            ax.scatter(rows[x][wind], rows[y][wind], marker=style["marker"], s=46, color=color,
                       zorder=3, label=f"{style['label']}, wind tunnel (k_t = \u221e)")
        else:
            filled = style["marker"] in ("X", "P")
            ax.scatter(rows[x], rows[y], marker=style["marker"], s=50,
                       facecolors=color if filled else "none", edgecolors=color,
                       linewidths=1.4, zorder=3, label=style["label"])


def _row_labels(ax, frame: pd.DataFrame, x: str, y: str, fontsize: float = 6.5) -> None:
    for _, row in frame.iterrows():
        if np.isfinite(row[x]) and np.isfinite(row[y]):
            ax.annotate(str(row["row"]), (row[x], row[y]), xytext=(4, 3), textcoords="offset points",
                        fontsize=fontsize, color="0.35")


def inflation_time_figure(
    points: pd.DataFrame,
    curve: pd.DataFrame,
    curves: Mapping[str, tuple[str, dict]],
    title: str,
    types: Sequence[str] | None = None,
    band: tuple[str, str, str] | None = None,
    wind_tunnel_filled: bool = False,
    note: str | None = None,
) -> Figure:
    """t_i* against k_p, log-log (the paper's Figs. 4 and 5).

    Parameters
    ----------
    points : rows with ``parachute_type``, ``k_p``, ``t_inflation``, ``k_t``, ``row``.
    curve : DataFrame with ``k_p`` and the columns named in ``curves`` and ``band``.
    curves : column -> (legend label, line keyword arguments).
    title : figure title.
    types : the parachute types to draw, in legend order; default all in ``points``.
    band : (lower column, upper column, label) of a shaded band, or None.
    wind_tunnel_filled : draw k_t = inf points filled and finite-k_t ones open.
    note : a line of text in the lower right corner.
    """
    fig = new_figure(6.8, 5.0)
    ax = fig.add_subplot()
    if band is not None:
        lo, hi, label = band
        ax.fill_between(curve["k_p"], curve[lo], curve[hi], color="0.6", alpha=0.3, lw=0, label=label)
    for column, (label, kwargs) in curves.items():
        ax.plot(curve["k_p"], curve[column], label=label, **{"color": "k", "lw": 1.6, **kwargs})
    _scatter_types(ax, points, "k_p", "t_inflation", types, wind_tunnel_filled)
    _row_labels(ax, points, "k_p", "t_inflation")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # Plain numbers at 1, 2, 5 x 10^n: the range of t_i* spans little more than a decade.
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(r"parachute mass ratio $k_p$")
    ax.set_ylabel(r"dimensionless inflation time $t_i^* = t_i V_0 / R_p$")
    ax.set_title(title, fontsize=10.5)
    ax.grid(True, which="major", alpha=0.35)
    ax.grid(True, which="minor", alpha=0.12)
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
    if note:
        ax.text(0.99, 0.02, note, transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.3")
    return fig


def peak_force_figure(
    points: pd.DataFrame,
    curves: pd.DataFrame,
    machs: Sequence[float],
    mach_columns: Sequence[str],
    title: str,
    infinity_position: float | None = None,
    note: str | None = None,
) -> Figure:
    """f_x0 against k_t, log x (the paper's Fig. 6), curves and points coloured by Mach.

    Parameters
    ----------
    points : rows with ``parachute_type``, ``k_t``, ``fx_max``, ``mach``, ``row``.
    curves : DataFrame with ``k_t`` and the ``mach_columns``.
    machs : Mach number of each curve [-].
    mach_columns : column of each curve.
    title : figure title.
    infinity_position : x at which k_t = inf points are drawn (right of the curves);
        default 5 times the largest curve k_t.
    note : a line of text under the legend.
    """
    fig = new_figure(7.4, 5.2)
    ax = fig.add_subplot()
    finite_mach = points["mach"].to_numpy(float)
    finite_mach = finite_mach[np.isfinite(finite_mach)]
    top = max(max(machs), float(finite_mach.max()) if finite_mach.size else 0.0, 1.0)
    norm = Normalize(0.0, top)
    cmap = colormaps["viridis"]
    for mach, column in zip(machs, mach_columns):
        c_label = "subsonic" if mach < 0.6 else f"M = {mach:g}"
        ax.plot(curves["k_t"], curves[column], color=cmap(norm(mach)), lw=1.8,
                label=f"model, C_D({c_label})")
    x_inf = infinity_position or 5.0 * float(np.nanmax(curves["k_t"]))
    x_edge = float(np.nanmax(curves["k_t"])) * 1.6
    ax.axvline(x_edge, color="0.5", lw=0.8, ls=":")
    plotted = points[np.isfinite(points["fx_max"].to_numpy(float))].copy()
    plotted["x"] = np.where(np.isinf(plotted["k_t"].to_numpy(float)), x_inf, plotted["k_t"].to_numpy(float))
    for kind in dict.fromkeys(plotted["parachute_type"]):
        rows = plotted[plotted["parachute_type"] == kind]
        style = _style(kind)
        mach = rows["mach"].to_numpy(float)
        colors = [cmap(norm(m)) if np.isfinite(m) else (0.55, 0.55, 0.55, 1.0) for m in mach]
        ax.scatter(rows["x"], rows["fx_max"], marker=style["marker"], s=58, c=colors,
                   edgecolors="k", linewidths=0.7, zorder=3)
    _row_labels(ax, plotted, "x", "fx_max")
    ax.set_xscale("log")
    lo = float(np.nanmin(curves["k_t"]))
    ax.set_xlim(lo / 1.3, x_inf * 2.0)
    ticks = [t for t in 10.0 ** np.arange(-1, 7) if lo / 1.3 <= t <= x_edge]
    ax.set_xticks(ticks + [x_inf])
    ax.set_xticklabels([f"$10^{{{int(np.log10(t))}}}$" for t in ticks] + ["\u221e"])
    ax.minorticks_off()
    ax.annotate("k_t = \u221e\n(wind tunnel)", xy=(x_inf, 0.02), xycoords=("data", "axes fraction"),
                ha="center", va="bottom", fontsize=7, color="0.3")
    ax.set_xlabel(r"total system mass ratio $k_t$")
    ax.set_ylabel(r"maximum dimensionless force $f_{x0} = F_{x,max} / (q_0 S_p)$")
    ax.set_title(title, fontsize=10.5)
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    for kind in dict.fromkeys(plotted["parachute_type"]):
        style = _style(kind)
        handles.append(Line2D([], [], marker=style["marker"], ls="none", markerfacecolor="0.8",
                              markeredgecolor="k", markersize=7))
        labels.append(style["label"])
    ax.legend(handles, labels, fontsize=7.5, loc="upper left", framealpha=0.9)
    sm = ScalarMappable(norm=norm, cmap=cmap)
    bar = fig.colorbar(sm, ax=ax, pad=0.01)
    bar.set_label("Mach number (points: test; lines: C_D of the curve)", fontsize=8)
    if note:
        # The lower middle of the plot is empty: low forces occur at low k_t only.
        ax.text(0.56, 0.03, note, transform=ax.transAxes, ha="center", va="bottom", fontsize=7, color="0.3")
    return fig


def calibration_figure(
    profile: pd.DataFrame,
    calibration: Calibration,
    replicates: np.ndarray,
) -> Figure:
    """Three panels: the least-squares profile with its intervals, the per-point residuals,
    and the B_r - C_R / C_D trade.

    Parameters
    ----------
    profile : :attr:`pipeline.analysis.calibration.CalibrationResult.profile`.
    calibration : the calibration.
    replicates : bootstrap replicates of C_R / C_D.
    """
    contract = calibration.to_dict()
    lsq = contract["fits"][contract["c_d_rule"]]  # the least-squares fit of the points' rule
    fig = new_figure(13.0, 4.3)
    ax1, ax2, ax3 = fig.subplots(1, 3)
    n = contract["n_points"]
    ax1.plot(profile["c_r_over_c_d"], profile["log_residual_std"], color="k", lw=1.6,
             label=r"$s(a) = (RSS(a)/(n-1))^{1/2}$")
    threshold = float(np.sqrt(profile["threshold_rss"].iloc[0] / (n - 1)))
    ax1.axhline(threshold, color="0.4", ls="--", lw=1, label=f"profile threshold ({contract['profile_method'].upper()}, 95 %)")
    lo, hi = lsq["c_r_over_c_d_ci95"]
    ax1.axvspan(lo, hi, color="tab:blue", alpha=0.15, label=f"profile 95 %: [{lo:.3f}, {hi:.3f}]")
    ax1.axvline(lsq["c_r_over_c_d"], color="tab:blue", lw=1.5,
                label=f"least squares: {lsq['c_r_over_c_d']:.3f}")
    ax1.axvline(contract["paper_c_r_over_c_d"], color="tab:red", ls="--", lw=1.3,
                label=f"paper: {contract['paper_c_r_over_c_d']:.2f}")
    ax1.axvline(contract["c_r_over_c_d"], color="tab:green", ls="-.", lw=1.3,
                label=f"single point (row {contract['anchor']['row']}): {contract['c_r_over_c_d']:.3f}")
    ymin = float(np.nanmin(profile["log_residual_std"]))
    ymax = float(np.nanmax(profile["log_residual_std"]))
    b_lo, b_hi = lsq["c_r_over_c_d_bootstrap_ci95"]
    ax1.errorbar([np.median(replicates)], [ymin + 0.45 * (ymax - ymin)], xerr=[[np.median(replicates) - b_lo], [b_hi - np.median(replicates)]],
                 fmt="s", color="tab:purple", capsize=4, ms=4, label=f"bootstrap 95 %: [{b_lo:.3f}, {b_hi:.3f}]")
    s_lo, s_hi = contract["c_r_over_c_d_ci95"]
    ax1.errorbar([contract["c_r_over_c_d"]], [ymin + 0.35 * (ymax - ymin)], xerr=[[contract["c_r_over_c_d"] - s_lo], [s_hi - contract["c_r_over_c_d"]]],
                 fmt="o", color="tab:green", capsize=4, ms=4, label=f"single point 95 %: [{s_lo:.3f}, {s_hi:.3f}]")
    ax1.set_xlabel(r"$C_R / C_D$")
    ax1.set_ylabel("log-residual standard deviation of $t_i^*$")
    ax1.set_title(f"(a) least squares on log $t_i^*$, {n} DGB points", fontsize=10)
    # Head room for the legend above the arms of the profile.
    ax1.set_ylim(ymin * 0.8, ymin * 0.8 + (ymax - ymin * 0.8) * 1.85)
    ax1.legend(fontsize=6.5, loc="upper center", ncol=2)
    ax1.grid(True, alpha=0.3)

    pts = pd.DataFrame(contract["points"])
    k_p = pts["k_p"].to_numpy(float)
    wind = pts["wind_tunnel"].to_numpy(bool)
    for column, color, label in (("log_residual_lsq", "tab:blue", f"least squares ({lsq['c_r_over_c_d']:.3f})"),
                                 ("log_residual_paper", "tab:red", f"paper ({contract['paper_c_r_over_c_d']:.2f})")):
        r = pts[column].to_numpy(float)
        ax2.scatter(k_p[~wind], r[~wind], facecolors="none", edgecolors=color, s=40, label=f"{label}, flight")
        ax2.scatter(k_p[wind], r[wind], color=color, s=40, label=f"{label}, wind tunnel")
    for x, r, row in zip(k_p, pts["log_residual_lsq"], pts["row"]):
        ax2.annotate(str(row), (x, r), xytext=(4, 3), textcoords="offset points", fontsize=6.5, color="0.35")
    sd = lsq["log_residual_std"]
    ax2.axhspan(-2 * sd, 2 * sd, color="0.7", alpha=0.2, label=r"$\pm 2 s$ (least squares)")
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set_xscale("log")
    ax2.set_xlabel(r"$k_p$")
    ax2.set_ylabel(r"$\log(t_i^*\,{\rm model} / t_i^*\,{\rm measured})$")
    ax2.set_title("(b) residuals per point (Table 1 row)", fontsize=10)
    ax2.legend(fontsize=6.5, loc="lower left")
    ax2.grid(True, alpha=0.3)

    trade = pd.DataFrame(contract["b_r_trade"])
    ax3.plot(trade["b_r"], trade["c_r_over_c_d"], "o-", color="tab:blue", label="least squares")
    table = "\n".join(f"$B_r$ = {b:<4g}  s = {sd:.3f}" for b, sd in zip(trade["b_r"], trade["log_residual_std"]))
    ax3.text(0.03, 0.84, "least-squares residual std\n" + table, transform=ax3.transAxes, ha="left",
             va="top", fontsize=7, family="monospace", color="tab:blue",
             bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.9})
    if "c_r_over_c_d_single_point" in trade:
        ax3.plot(trade["b_r"], trade["c_r_over_c_d_single_point"], "s--", color="tab:green",
                 label=f"single point (row {contract['anchor']['row']})")
    ax3.axvline(contract["b_r"], color="0.5", lw=0.8, ls=":")
    ax3.set_xlabel(r"radial apparent-mass coefficient $B_r$")
    ax3.set_ylabel(r"fitted $C_R / C_D$")
    ax3.set_title(r"(c) $B_r$ against $C_R / C_D$: refit for each $B_r$", fontsize=10)
    ax3.legend(fontsize=7, loc="upper left")
    ax3.grid(True, alpha=0.3)
    return fig
