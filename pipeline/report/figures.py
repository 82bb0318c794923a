"""The report's figures (matplotlib, Agg): the peak-force distribution, the force-history
bands, the sensitivity and Sobol' bars, and the convergence of P99.865."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats as sps

from pipeline.model.inputs import stage_of_axis
from pipeline.outputs.folder import (
    BAND_COLUMNS,
    BAND_QUANTITY_LABELS,
    FACTORED_BANDS_ABSENT,
    OutputFolder,
    stage_axes_of,
)
from pipeline.outputs.summary import as_float, design_load_of, format_sig
from pipeline.report.stages import stage_name
from pipeline.stats.keys import percentile_key, tolerance_key

__all__ = ["MIN_COUNT_P99_865", "make_figures", "sensitivity_outputs"]

#: Cases a band's P99.865 needs before the figure draws it: below 1 / (1 - 0.99865) = 741
#: the linear percentile lies between the two largest values, so it says nothing more
#: than the maximum.
MIN_COUNT_P99_865 = 741

_P99, _P99_865 = percentile_key(99), percentile_key(99.865)
_LIMIT_STYLE = {
    _P99: ("P99", "tab:blue", "--"),
    _P99_865: ("P99.865", "tab:orange", "--"),
    tolerance_key(99.865, 90): ("TL 99.865/90 (order stat., inflated cases only)", "tab:red", "-"),
    tolerance_key(99.865, 90, "normal"): ("TL 99.865/90 normal", "tab:purple", ":"),
    tolerance_key(99.865, 90, "lognormal"): ("TL 99.865/90 lognormal", "tab:green", "-."),
}
#: Shaded bands (lower, upper percentile) of the force-history figure, widest first.
_SHADED_BANDS = ((1, 99, 0.18), (5, 95, 0.3), (25, 75, 0.45))

#: Plot scale and unit of each quantity.
_UNITS = {"peak_force_N": (1e-3, "kN"), "peak_force_model_N": (1e-3, "kN"), "inflation_time_s": (1.0, "s"),
          "fx_max": (1.0, "-"),
          "t_inflation": (1.0, "-")}


def plot_unit(quantity: str) -> tuple[float, str]:
    """(factor from the quantity's SI value to the plotted one, plotted unit) of a quantity.

    Known quantities first (:data:`_UNITS`), then the unit suffix of the name (``_N`` in kN,
    ``_s`` in s); a payload load factor is in g; a name without a known unit is refused
    rather than labelled dimensionless.

    Raises
    ------
    KeyError
        A quantity whose unit is not known.
    """
    if quantity in _UNITS:
        return _UNITS[quantity]
    if quantity.endswith("_N"):
        return 1e-3, "kN"
    if quantity.endswith("_s"):
        return 1.0, "s"
    if quantity.startswith("payload_load_factor"):
        return 1.0, "g"
    if quantity.startswith("opening_load_factor"):
        return 1.0, "-"
    raise KeyError(f"no unit known for the quantity {quantity!r}")


def _title(quantity: str) -> str:
    if quantity.startswith("ln_"):
        return f"ln({_title(quantity[3:])})"
    return {"peak_force_N": "peak force", "peak_force_model_N": "peak force, model only", "fx_max": "f_x0",
            "inflation_time_s": "inflation time", "t_inflation": "t_i*", "opening_load_factor": "C_x",
            "opening_load_factor_model": "C_x, model only", "payload_load_factor": "payload load",
            "payload_load_factor_model": "payload load, model only"}.get(quantity, quantity)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "figure.dpi": 110})
    return plt


def _limit_lines(summary: Mapping, scale: float, unit: str, design: float | None, design_key: str | None):
    lines = []
    for key, (label, color, style) in _LIMIT_STYLE.items():
        v = as_float(summary.get(key))
        model = next((m for m in ("lognormal", "normal") if key.endswith("_" + m)), None)
        if model is not None:  # a parametric limit only with its upper-tail test
            test = summary.get(f"tail_test_{model}") or {}
            if test.get("supported") is None:
                continue
            label += f" (tail test {'not rejected' if test['supported'] else 'rejected'})"
        if math.isfinite(v):
            width = 2.6 if key == design_key else 1.2
            lines.append((f"{label} = {format_sig(v * scale)}{'' if unit == '-' else ' ' + unit}"
                          + (" = design load" if key == design_key else ""),
                          v * scale, color, style, width))
    if design is not None and math.isfinite(design) and design_key not in _LIMIT_STYLE:
        lines.append((f"design load = {format_sig(design * scale)}{'' if unit == '-' else ' ' + unit}",
                      design * scale, "black", "-", 2.6))
    return lines


def _inflated_loads(results: pd.DataFrame) -> tuple[str, np.ndarray]:
    """(quantity, sorted finite loads of the inflated cases): peak force, else f_x0."""
    x = np.empty(0)
    for q in ("peak_force_N", "fx_max"):  # f_x0 for a dimensionless experiment
        if q in results:
            x = results.loc[results["status"] == "inflated", q].to_numpy(dtype=float)
            x = np.sort(x[np.isfinite(x)])
            if x.size >= 2:
                return q, x
    return "", x


def _tail_label(model: str, summary: Mapping) -> str:
    test = summary.get(f"tail_test_{model}") or {}
    if test.get("supported") is None:
        return f"{model} fit (upper tail untested)"
    return (f"{model} fit (upper-tail test p = {format_sig(test.get('p_value'), 2)}, "
            f"{'not rejected' if test['supported'] else 'rejected'})")


def _exceedance_panel(ax, x: np.ndarray, scale: float, xlabel: str, summary: Mapping) -> list:
    """The empirical exceedance curve, with the normal and lognormal fits whose moments
    exist (``summary``: a load with a model-form factor has no normal fit, and a
    lognormal one only for df > 2), each labelled with its upper-tail test; returns the
    handles."""
    n = x.size
    # Survival at the i-th smallest value: the fraction of cases at or above it.
    surv = (n - np.arange(n)) / n
    if n > 20000:  # thin the bulk, keep the tail whole
        keep = np.unique(np.concatenate([np.rint(np.geomspace(1, n, 4000)).astype(int) - 1,
                                         np.arange(max(0, n - 2000), n)]))
        xs, ss = x[keep], surv[keep]
    else:
        xs, ss = x, surv
    handles = list(ax.step(xs * scale, ss, where="post", color="0.3", linewidth=1.2, label="Monte Carlo (empirical)"))
    logs = np.log(x)
    grid = np.linspace(x[0], x[-1] * 1.15, 400)
    factored = "moments_omitted" in summary
    if not factored or summary.get("std_ln") is not None:
        handles += ax.plot(grid * scale, sps.lognorm.sf(grid, logs.std(ddof=1), scale=np.exp(logs.mean())),
                           color="tab:green", linewidth=0.8, alpha=0.7, label=_tail_label("lognormal", summary))
    if not factored:
        handles += ax.plot(grid * scale, sps.norm.sf(grid, x.mean(), x.std(ddof=1)), color="tab:purple",
                           linewidth=0.8, alpha=0.7, label=_tail_label("normal", summary))
    ax.set_yscale("log")
    ax.set_ylim(0.5 / n, 1.2)
    for level, text in ((1e-2, "1 % (P99)"), (1.35e-3, "0.135 % (P99.865)")):
        ax.axhline(level, color="0.5", linewidth=0.7, linestyle=":")
        ax.annotate(text, (grid[0] * scale, level), fontsize=7, color="0.35", va="bottom")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of cases exceeding")
    ax.set_title("Exceedance (complementary CDF)")
    return handles


def _figure_distribution(plt, folder: OutputFolder, path: Path) -> bool:
    if folder.results is None:
        return False
    q, x = _inflated_loads(folder.results)
    if x.size < 2:
        return False
    env = folder.envelope
    scale, unit = _UNITS[q]
    design, design_quantity, design_key, _ = design_load_of(env)
    if design_quantity != q:
        design, design_key = math.nan, None
    lines = _limit_lines(env.get(q) or {}, scale, unit, design, design_key)
    xlabel = "peak opening force [kN]" if q == "peak_force_N" else "peak force f_x0 = F / (q0 S_p) [-]"
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    ax1.hist(x * scale, bins=min(80, max(10, int(np.sqrt(x.size)))), color="0.65", edgecolor="white",
             linewidth=0.4)
    ax1.set_xlabel(xlabel)
    ax1.set_ylabel("cases")
    ax1.set_title(f"Peak force of the {x.size} inflated cases")
    curves = _exceedance_panel(ax2, x, scale, xlabel, env.get(q) or {})
    handles = []
    for label, v, color, style, width in lines:
        for ax in (ax1, ax2):
            h = ax.axvline(v, color=color, linestyle=style, linewidth=width, label=label)
        handles.append(h)
    ax2.legend(handles=curves, fontsize=7, loc="lower left")
    fig.legend(handles=handles, loc="lower center", ncol=min(3, max(1, len(handles))), fontsize=7.5,
               frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(path)
    plt.close(fig)
    return True


def _valid_count(frame: pd.DataFrame) -> bool:
    """A usable ``count`` column: present and never negative."""
    return "count" in frame and bool((frame["count"].to_numpy() >= 0).all())


def _plot_bands(ax, frame: pd.DataFrame, scale: float, label_unit: str) -> None:
    x = frame["x"].to_numpy(dtype=float)

    def get(level: float) -> np.ndarray | None:
        column = percentile_key(level)
        return frame[column].to_numpy(dtype=float) * scale if column in frame else None

    for lo, hi, alpha in _SHADED_BANDS:
        a, b = get(lo), get(hi)
        if a is not None and b is not None:
            ax.fill_between(x, a, b, color="tab:blue", alpha=alpha, linewidth=0, label=f"P{lo}-P{hi}")
    median = get(50)
    if median is not None:
        ax.plot(x, median, color="navy", linewidth=1.5, label="median")
    top = get(99.865)
    if top is not None:
        if _valid_count(frame):  # below MIN_COUNT_P99_865 cases it is only the largest value
            top = np.where(frame["count"].to_numpy() >= MIN_COUNT_P99_865, top, np.nan)
        ax.plot(x, top, color="tab:red", linewidth=1.2, linestyle="--", label="P99.865")
    if median is not None and np.isfinite(median).any():
        inside = x[np.isfinite(median)]
        if inside.max() > inside.min():
            ax.set_xlim(inside.min(), inside.max())
    ax.set_ylabel(label_unit)


_BAND_PANELS = (
    ("time_s", "force_N", "time from the start of inflation [s]", 1e-3, "force [kN]", "Opening force against time"),
    ("t_normalized", "force_N", "t / t_i (time over the case's inflation time) [-]", 1e-3, "force [kN]",
     "Opening force against t / t_i"),
    ("t_star", "f_x", "t* = t V0 / R_p [-]", 1.0, "f_x = F / (q0 S_p) [-]", "Dimensionless force against t*"),
)
#: The panels of the force with each case's model-form factor on its history (second row).
_FACTORED_PANELS = (
    ("time_s", "force_factored_N", "time [s] (each case's stretched by its time factor)",
     1e-3, "force [kN]", "Force with model form against time"),
    ("t_normalized", "force_factored_N", "t / t_i [-]", 1e-3, "force [kN]",
     "Force with model form against t / t_i"),
)
#: The top of the factored bands (P99.865, or the design load) over their median beyond which
#: their force axis is logarithmic (a heavy-tailed factor).
_LOG_AXIS_RATIO = 10.0


def _count_axis(ax, frame: pd.DataFrame):
    """The cases contributing at each grid point, dotted on a twin axis."""
    twin = ax.twinx()
    twin.plot(frame["x"], frame["count"], color="0.55", linewidth=0.8, linestyle=":")
    twin.set_ylim(0, 1.05 * max(1, float(frame["count"].max())))
    twin.set_ylabel("cases contributing (dotted)", color="0.45", fontsize=7)
    twin.tick_params(axis="y", labelsize=7, colors="0.45")
    twin.grid(False)
    return twin


def _drawn(frames: Mapping[tuple[str, str], pd.DataFrame], panels: Sequence[tuple]) -> list[tuple]:
    median = percentile_key(50)
    return [p for p in panels if not frames[p[:2]].empty and np.isfinite(frames[p[:2]][median]).any()]


def _above_range_note(frame: pd.DataFrame) -> str:
    """Where a drawn percentile fell above (or below) the bins: said, not drawn."""
    columns = [c for c in BAND_COLUMNS if c in frame]
    values = frame[columns].to_numpy(dtype=float)
    counted = frame["count"].to_numpy() > 0 if "count" in frame else np.ones(len(frame), bool)
    missing = ~np.isfinite(values) & counted[:, None]
    notes = []
    for column, side in (("overflow", "above"), ("underflow", "below")):
        if column in frame and (missing & (frame[column].to_numpy() > 0)[:, None]).any():
            notes.append(side)
    return f"gaps: percentile {' or '.join(notes)} the binned range" if notes else ""


def _band_panel_notes(ax, frame: pd.DataFrame):
    """A band panel's gaps note and its count of cases contributing (dotted, on a twin
    axis, returned; None without counts)."""
    note = _above_range_note(frame)
    if note:
        ax.text(0.99, 0.02, note, transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                color="tab:red")
    return _count_axis(ax, frame) if _valid_count(frame) else None


def _figure_bands(plt, folder: OutputFolder, path: Path) -> bool:
    b = folder.bands
    if b is None or b.empty:
        return False
    frames = {(axis, quantity): b[(b["axis"] == axis) & (b["quantity"] == quantity)].sort_values("x")
              for axis, quantity, *_ in (*_BAND_PANELS, *_FACTORED_PANELS)}
    rows = [_drawn(frames, _BAND_PANELS), _drawn(frames, _FACTORED_PANELS)]
    if not rows[0]:
        return False
    rows = [r for r in rows if r]
    width = max(len(r) for r in rows)
    fig, axes = plt.subplots(len(rows), width, figsize=(4.3 * width, 3.9 * len(rows)), squeeze=False)
    design, quantity, _, _ = design_load_of(folder.envelope)
    legend_on = axes[0][0]
    for r, panels in enumerate(rows):
        for ax in axes[r][len(panels):]:
            ax.set_visible(False)
        for ax, (axis, qty, xlabel, scale, ylabel, title) in zip(axes[r], panels):
            frame = frames[(axis, qty)]
            factored = qty == "force_factored_N"
            _plot_bands(ax, frame, scale, ylabel)
            if factored:
                top, mid = (np.nanmax(frame[percentile_key(q)].to_numpy(dtype=float)) for q in (99.865, 50))
                if max(top, design if math.isfinite(design) else 0.0) > _LOG_AXIS_RATIO * mid > 0:
                    low = frame[percentile_key(1)].to_numpy(dtype=float)
                    low = low[np.isfinite(low) & (low > 0)]
                    ax.set_yscale("log")
                    ax.set_ylim(bottom=max(low.min() if low.size else 0.0, 1e-3 * mid) * scale)
                    ax.set_ylabel(f"{ylabel} (log scale)")
                if quantity == "peak_force_N" and math.isfinite(design):
                    line = ax.axhline(design * scale, color="black", linewidth=1.2)
                    ax.set_ylim(top=(3.0 if ax.get_yscale() == "log" else 1.15)
                                * max(design * scale, ax.get_ylim()[1]))
                    ax.legend([line], [f"design load {format_sig(design * scale)} kN"], fontsize=7,
                              loc="upper right", framealpha=0.9)
                else:
                    ax.text(0.01, 0.98, "no design load (see the headline)", transform=ax.transAxes,
                            ha="left", va="top", fontsize=7)
            ax.set_xlabel(xlabel, fontsize=8 if factored else None)
            ax.set_title(f"{title}\n({BAND_QUANTITY_LABELS[qty]})", fontsize=9)
            twin = _band_panel_notes(ax, frame)
            if twin is not None and ax is axes[0][0]:
                legend_on = twin  # drawn above the count line
    handles, labels = axes[0][0].get_legend_handles_labels()
    legend_on.legend(handles, labels, fontsize=7, loc="upper left", framealpha=0.9)
    if len(rows) == 1:
        fig.text(0.5, 0.005, f"With model form: {FACTORED_BANDS_ABSENT}.", ha="center", va="bottom",
                 fontsize=7, wrap=True)
        fig.tight_layout(rect=(0, 0.05, 1, 1))
    else:
        fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def sensitivity_outputs(sensitivity: pd.DataFrame) -> list[str]:
    """The outputs of sensitivity.csv (``spearman_<output>``, ``prcc_<output>`` columns), in order."""
    outs = []
    for c in sensitivity.columns:
        for prefix in ("spearman_", "prcc_"):
            if c.startswith(prefix) and c[len(prefix):] not in outs:
                outs.append(c[len(prefix):])
    return outs


#: One series of a paired bar panel: (values, error half-widths or None, colour, label).
BarSeries = tuple[np.ndarray | None, np.ndarray | None, str, str]


def _paired_bar_figure(plt, path: Path, names: Sequence[str], panels: Sequence[tuple[str, Sequence[BarSeries]]],
                       xlim: tuple[float, float], xlabel: str, legend_loc: str, zero_line: bool) -> None:
    """Horizontal bars, two series per name (offset up and down), one panel per output."""
    y = np.arange(len(names))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels), 0.45 * len(names) + 1.6),
                             squeeze=False, sharey=True)
    for ax, (title, series) in zip(axes[0], panels):
        for offset, (values, errors, color, label) in zip((-0.2, 0.2), series):
            if values is None:
                continue
            extra = {} if errors is None else {"xerr": errors, "error_kw": {"elinewidth": 0.8}}
            ax.barh(y + offset, values, height=0.38, color=color, label=label, **extra)
        if zero_line:
            ax.axvline(0, color="black", linewidth=0.7)
        ax.set_xlim(*xlim)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
    axes[0][0].set_yticks(y, list(names))
    axes[0][-1].legend(fontsize=7, loc=legend_loc)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _figure_stage_bands(plt, folder: OutputFolder, path: Path) -> bool:
    """A reefed experiment's force bands per stage, each over the stage's own t / t_i."""
    axes_names = stage_axes_of(folder.bands)
    if not axes_names:
        return False
    b = folder.bands
    fig, axes = plt.subplots(1, len(axes_names), figsize=(4.3 * len(axes_names), 3.9), squeeze=False)
    for ax, name in zip(axes[0], axes_names):
        frame = b[(b["axis"] == name) & (b["quantity"] == "force_N")].sort_values("x")
        _plot_bands(ax, frame, 1e-3, "force [kN]")
        ax.axvline(1.0, color="0.3", linewidth=0.8, linestyle="-.")
        ax.set_xlabel("(t - stage start) / stage inflation time [-]", fontsize=8)
        label = stage_of_axis(name)
        reached = "r_c = 1 at 1, to the case's end" if label == "full" else "r_c = r_r at 1, to the disreef"
        ax.set_title(f"{stage_name(label).capitalize()}: force over its own t / t_i\n"
                     f"({BAND_QUANTITY_LABELS['force_N']}; {reached})", fontsize=9)
        twin = _band_panel_notes(ax, frame)
        if twin is not None and ax is axes[0][0]:
            handles, labels = ax.get_legend_handles_labels()
            twin.legend(handles, labels, fontsize=7, loc="upper right", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def _figure_tornado(plt, folder: OutputFolder, path: Path) -> bool:
    s = folder.sensitivity
    if s is None or s.empty:
        return False
    outs = sensitivity_outputs(s)
    if not outs:
        return False
    sort_col = next((c for c in (f"prcc_{outs[0]}", f"spearman_{outs[0]}") if c in s), None)
    order = s.reindex(s[sort_col].abs().sort_values().index) if sort_col else s

    def column(name: str) -> np.ndarray | None:
        return order[name].to_numpy(dtype=float) if name in order else None

    panels = [(_title(out), [(column(f"spearman_{out}"), None, "tab:gray", "Spearman"),
                             (column(f"prcc_{out}"), None, "tab:blue", "PRCC")]) for out in outs]
    _paired_bar_figure(plt, path, order["input"].astype(str).tolist(), panels, (-1, 1),
                       "rank correlation with the output [-]", "best", zero_line=True)
    return True


def _figure_sobol(plt, sobol: Mapping, path: Path) -> bool:
    outs = [k for k, v in sobol.items() if isinstance(v, Mapping) and "S1" in v]
    if not outs:
        return False
    names = list(sobol[outs[0]]["S1"].keys())
    st0 = sobol[outs[0]].get("ST") or sobol[outs[0]]["S1"]
    names.sort(key=lambda k: as_float(st0.get(k)))

    def series(block: Mapping, key: str, color: str) -> BarSeries:
        if key not in block:
            return None, None, color, key
        conf = block.get(f"{key}_conf") or {}
        err = np.array([as_float(conf.get(k)) for k in names])
        return (np.array([as_float(block[key].get(k)) for k in names]), np.where(np.isfinite(err), err, 0.0),
                color, key)

    panels = [(_title(out), [series(sobol[out], "S1", "tab:blue"), series(sobol[out], "ST", "tab:orange")])
              for out in outs]
    _paired_bar_figure(plt, path, names, panels, (-0.05, 1.05), "Sobol' index [-]", "lower right",
                       zero_line=False)
    return True


def _convergence_panel(ax, f: pd.DataFrame, quantity: str) -> None:
    """P99.865 of one quantity against N with its order-statistic interval (open ends marked)."""
    n = f["n_cases"].to_numpy(dtype=float)
    est = f["estimate"].to_numpy(dtype=float)
    lo, hi = f["ci_lo"].to_numpy(dtype=float), f["ci_hi"].to_numpy(dtype=float)
    scale, unit = plot_unit(quantity)
    closed = np.isfinite(lo) & np.isfinite(hi)
    ax.fill_between(n, lo * scale, hi * scale, where=closed, color="tab:blue", alpha=0.2, linewidth=0,
                    label="95 % CI (order statistics)")
    ax.vlines(n[closed], lo[closed] * scale, hi[closed] * scale, color="tab:blue", linewidth=1.0)
    open_hi = np.isfinite(lo) & ~np.isfinite(hi)
    if open_hi.any():
        top = np.nanmax(np.concatenate([est, hi[np.isfinite(hi)], lo[np.isfinite(lo)]])) * 1.03
        ax.vlines(n[open_hi], lo[open_hi] * scale, top * scale, color="tab:blue", linewidth=1.0, linestyles=":")
        ax.plot(n[open_hi], lo[open_hi] * scale, "_", color="tab:blue", markersize=8)
        ax.plot(n[open_hi], np.full(open_hi.sum(), top * scale), "^", color="tab:blue", markersize=4,
                label="CI open above (needs more cases)")
    ax.plot(n, est * scale, "o-", color="navy", markersize=3, linewidth=1.2, label="P99.865 estimate")
    ax.axhline(est[-1] * scale, color="0.4", linewidth=0.7, linestyle=":")
    ax.set_xscale("log")
    ax.set_xlabel("number of cases N")
    ax.set_ylabel(f"P99.865 [{unit}]")
    ax.set_title(f"P99.865 of {_title(quantity)}")


def _figure_convergence(plt, folder: OutputFolder, path: Path) -> bool:
    c = folder.convergence
    if c is None or c.empty:
        return False
    qs = list(dict.fromkeys(c["quantity"].astype(str)))
    ncol = 2 if len(qs) > 1 else 1
    nrow = math.ceil(len(qs) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 3.4 * nrow), squeeze=False)
    for ax in axes.ravel()[len(qs):]:
        ax.set_visible(False)
    for ax, q in zip(axes.ravel(), qs):
        _convergence_panel(ax, c[c["quantity"].astype(str) == q].sort_values("n_cases"), q)
    axes[0][0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def make_figures(folder: OutputFolder, fig_dir: Path, sobol: Mapping | None = None) -> dict[str, str]:
    """Draw the report's figures (matplotlib, Agg) into ``fig_dir``.

    Parameters
    ----------
    folder : OutputFolder
        The output folder's content.
    fig_dir : Path
        Folder of the figures (created).
    sobol : mapping, optional
        Sobol' indices (output -> ``S1``, ``ST``, ``S1_conf``, ``ST_conf``).

    Returns
    -------
    dict of str to str
        Figure key -> file name inside ``fig_dir``, for the figures that had data.
    """
    plt = _pyplot()
    fig_dir.mkdir(parents=True, exist_ok=True)
    drawers: tuple[tuple[str, str, Callable[[Path], bool]], ...] = (
        ("distribution", "peak_force_distribution.png", lambda p: _figure_distribution(plt, folder, p)),
        ("bands", "force_envelope.png", lambda p: _figure_bands(plt, folder, p)),
        ("stage_bands", "stage_force_envelope.png", lambda p: _figure_stage_bands(plt, folder, p)),
        ("tornado", "sensitivity.png", lambda p: _figure_tornado(plt, folder, p)),
        ("sobol", "sobol.png", lambda p: sobol is not None and _figure_sobol(plt, sobol, p)),
        ("convergence", "convergence.png", lambda p: _figure_convergence(plt, folder, p)),
    )
    made = {}
    for key, name, draw in drawers:
        if draw(fig_dir / name):
            made[key] = name
    return made
