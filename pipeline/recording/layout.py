"""The recording's axes on its one timeline, and its default blueprint (see :mod:`pipeline.recording`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.model.inputs import PAPER_X0, REEFED_STAGES_MAX, stage_normalized_axes, stage_of_axis
from pipeline.outputs.folder import BAND_PERCENTILES, BAND_QUANTITY_LABELS
from pipeline.stats.keys import format_level, percentile_key

__all__ = [
    "AXES",
    "BAND_STYLE",
    "FOREBODY_LABEL_ROOM",
    "LEGEND_HEADROOM",
    "STAGE_AXES",
    "TIMELINE",
    "Y_AXIS",
    "view_title",
    "Axis",
    "axis_extents",
    "band_ranges",
    "blueprint",
]

#: The integer sequence timeline that every view plots on (see the module notes).
TIMELINE = "x"


@dataclass(frozen=True)
class Axis:
    """A horizontal axis of the recording: how its values sit on :data:`TIMELINE`.

    ``name`` is envelope.parquet's ``axis``, ``column`` the history column that holds it,
    ``scale`` the factor from its value to x [x per axis unit], ``label`` what x reads as,
    ``title`` the axis in words.
    """

    name: str
    column: str
    scale: float
    label: str
    title: str

    def to_x(self, values: np.ndarray) -> np.ndarray:
        """Axis values -> x (int64, rounded to the nearest unit)."""
        return np.rint(np.asarray(values, dtype=float) * self.scale).astype(np.int64)
#: The recording's axes, in tab order.
AXES: tuple[Axis, ...] = (
    Axis("t_star", "t", 1e3, "1000 t*", "t*"),
    Axis("time_s", "time_s", 1e6, "time [µs]", "time"),
    Axis("t_normalized", "t_normalized", 1e3, "1000 t / t_i", "t / t_i"),
)
#: The per-stage t / t_i axes of a reefed experiment's bands (envelope.parquet's
#: ``t_normalized_<stage>``), on the t / t_i scale; no history runs on them.
STAGE_AXES: tuple[Axis, ...] = tuple(
    Axis(name, "", 1e3, "1000 (t - stage start) / stage t_i", f"the stage's own t / t_i ({stage_of_axis(name)})")
    for name in stage_normalized_axes(REEFED_STAGES_MAX))
#: Band percentile [%] -> (RGBA, width [UI points]) on the viewer's dark background: dim outer
#: bands, brighter inwards, the median white, P99.865 red.
_BAND_LOOK: dict[float, tuple[tuple[int, int, int, int], float]] = {
    1.0: ((70, 100, 140, 255), 1.0),
    5.0: ((100, 150, 210, 255), 1.5),
    25.0: ((150, 200, 245, 255), 1.0),
    50.0: ((255, 255, 255, 255), 2.5),
    75.0: ((150, 200, 245, 255), 1.0),
    95.0: ((100, 150, 210, 255), 1.5),
    99.0: ((70, 100, 140, 255), 1.0),
    99.865: ((214, 39, 40, 255), 2.0),
}
#: band column of envelope.parquet -> (legend name, RGBA, width [UI points]).
BAND_STYLE: dict[str, tuple[str, tuple[int, int, int, int], float]] = {
    percentile_key(q): ("median (P50)" if q == 50.0 else f"P{format_level(q)}", *_BAND_LOOK[q])
    for q in BAND_PERCENTILES
}
#: Top of an envelope view over its largest band value: the legend sits in the room above.
LEGEND_HEADROOM = 1.6
#: Right edge of the canopy view ahead of the forebody [R_p]: room for its label.
FOREBODY_LABEL_ROOM = 2.4
#: The vertical axis of each plotted quantity, as the views' titles name it (rerun 0.41's
#: ScalarAxis has a range and a zoom lock but no label: the title carries it).
Y_AXIS: dict[str, str] = {
    "f_x": "f_x = F/(q0 S_p) [-]",
    "force_N": "force [N]",
    "force_factored_N": "force [N]",
    "log10_force_factored_N": "log10(force [N])",
    "r_c": "r_c = R_c / R_p [-]",
}


def view_title(quantity: str, what: str, axis: Axis | None = None) -> str:
    """A plot's title: its vertical axis (quantity and unit) first, then what it shows and x.

    Parameters
    ----------
    quantity : str
        A key of :data:`Y_AXIS`.
    what : str
        What the lines are (``"envelope, model alone"``, ...).
    axis : Axis, optional
        The horizontal axis; None where the view is too narrow to name it (its tab does).

    Returns
    -------
    str
        ``"y: <quantity [unit]> · <what>"``, then ``" · x: <axis label>"`` if ``axis``.
    """
    return f"y: {Y_AXIS[quantity]} · {what}" + (f" · x: {axis.label}" if axis is not None else "")


def _bounds(x0: float, scale: float):
    import rerun.blueprint as rrb

    # Room on the right for the forebody's label, centred on its flight-direction arrow.
    return rrb.VisualBounds2D(x_range=[-(x0 + 0.4) * scale, FOREBODY_LABEL_ROOM * scale],
                              y_range=[-1.5 * scale, 1.5 * scale])


def _plot(origin: str, name: str, extent: tuple[int, int] | None, legend: str | None,
          y_range: tuple[float, float] | None = None):
    """A time series view whose visible range and horizontal axis are ``extent`` (x).

    ``legend`` is the legend's corner (``"RightTop"`` ...), None for no legend;
    ``y_range`` the vertical axis (automatic if None).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    ranges = axis_x = None
    if extent is not None:
        start, end = (rrb.TimeRangeBoundary.absolute(seq=int(v)) for v in extent)
        ranges = rrb.VisibleTimeRange(TIMELINE, start=start, end=end)
        axis_x = rrb.TimeAxis(view_range=rr.TimeRange(start=start, end=end))
    axis_y = rrb.ScalarAxis(range=y_range) if y_range is not None else None
    return rrb.TimeSeriesView(origin=origin, name=name, time_ranges=ranges, axis_x=axis_x, axis_y=axis_y,
                              plot_legend=rrb.PlotLegend(corner=legend or "RightTop", visible=legend is not None))


def blueprint(x0: float = PAPER_X0, scale: float = 1.0, metres: bool = True,
              extents: Mapping[str, tuple[int, int]] | None = None,
              band_ranges: Mapping[str, tuple[float, float]] | None = None, active_tab: int = 0,
              factored: str | None = None, reefed: bool = False, stage_axes: tuple[str, ...] = ()):
    """The default layout: a tab per axis (bands, histories, r_c, canopy) beside the summary.

    Parameters
    ----------
    x0 : float
        (L_s + R_0) / R_p of the drawn canopy [-], for the 2-D view's bounds.
    scale : float
        R_p [m] when the canopy is drawn in metres, else 1.
    metres : bool
        Whether the canopy is drawn in metres (else in units of R_p), for the view's title.
    extents : mapping, optional
        Axis name -> (first, last) x of its data; a tab's plots show that range (the whole
        timeline for an axis not given).
    band_ranges : mapping, optional
        ``"<axis>/<quantity>"`` -> (low, high) of its bands, in the quantity's unit; the
        envelope views leave room above for the legend.
    active_tab : int
        The tab open at start (index into :data:`AXES`).
    factored : str, optional
        The quantity of the bands of the force with the model form that the recording
        holds (``force_factored_N``, or its log10): a view of them, against the design
        load, beside the model's over time and over t / t_i; None: none.
    reefed : bool
        A reefed opening: the canopy view also shows the reefed radii
        (``canopy/reefed/**``, :func:`pipeline.recording.write.write_recording`).
    stage_axes : tuple of str
        The per-stage t / t_i axes with bands (:data:`STAGE_AXES`' names, in stage order):
        a last tab of the model's force bands of each stage over its own t / t_i.

    Returns
    -------
    rerun.blueprint.Blueprint
    """
    import rerun.blueprint as rrb

    length_unit = "m" if metres else "R_p"
    extents = extents or {}
    band_ranges = band_ranges or {}

    def y_range(origin: str) -> tuple[float, float] | None:
        low, high = band_ranges.get(origin.removeprefix("envelope/"), (None, None))
        return None if low is None else (min(0.0, low), LEGEND_HEADROOM * high)

    def tab(axis: Axis, force_views: list[tuple[str, str, str, str | None]]) -> object:
        extent = extents.get(axis.name)
        # A row of three is too narrow for the x axis in every title: the tab's name gives it.
        named = axis if len(force_views) < 3 else None
        return rrb.Vertical(
            rrb.Horizontal(*(_plot(origin, view_title(quantity, what, named), extent, legend, y_range(origin))
                             for origin, quantity, what, legend in force_views)),
            rrb.Horizontal(
                _plot(f"histories/{axis.name}/r_c", view_title("r_c", "histories (red: highest)", axis), extent, legend=None),
                rrb.Spatial2DView(origin="canopy", name=f"canopy, highest-load case [{length_unit}], at the cursor",
                                  contents=[f"+ $origin/{axis.name}/**", "+ $origin/full_inflation/**",
                                            "+ $origin/forebody/**", *(["+ $origin/reefed/**"] if reefed else [])],
                                  visual_bounds=_bounds(x0, scale)),
            ),
            name=f"over {axis.title} (x = {axis.label})",
        )

    t_star, time_s, t_norm = AXES
    model = f"bands, {BAND_QUANTITY_LABELS['force_N']}"

    def factored_view(axis: Axis, legend: str) -> list[tuple[str, str, str, str | None]]:
        quantity = "force_factored_N" if factored == "force_factored_N" else "log10_force_factored_N"
        return [(f"envelope/{axis.name}/{factored}", quantity, "bands with model form", legend)] if factored else []

    histories = "histories (red: highest)"
    tabs = [
        # Legends where the bands leave room: after the peak over time, before it over t / t_i.
        tab(t_star, [("envelope/t_star/f_x", "f_x", model, "RightTop"),
                     ("histories/t_star/f_x", "f_x", histories, None)]),
        tab(time_s, [("envelope/time_s/force_N", "force_N", model, "RightTop"),
                     *factored_view(time_s, "RightTop"),
                     ("histories/time_s/force_N", "force_N", histories, None)]),
        tab(t_norm, [("envelope/t_normalized/force_N", "force_N", model, "LeftTop"),
                     *factored_view(t_norm, "LeftTop"),
                     ("envelope/t_normalized/f_x", "f_x", model, "LeftTop")]),
    ]
    if stage_axes:
        by_name = {a.name: a for a in STAGE_AXES}
        tabs.append(rrb.Horizontal(
            *(_plot(f"envelope/{name}/force_N",
                    view_title("force_N", f"{stage_of_axis(name)}: {model}", by_name[name]),
                    extents.get(name), "LeftTop" if i == 0 else None, y_range(f"envelope/{name}/force_N"))
              for i, name in enumerate(stage_axes)),
            name="per stage over its own t / t_i (x = 1000 (t - stage start) / stage t_i)"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(*tabs, active_tab=active_tab),
            rrb.TextDocumentView(origin="summary", name="summary"),
            column_shares=[3, 1],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
    )


def axis_extents(bands: pd.DataFrame, histories: pd.DataFrame) -> dict[str, tuple[int, int]]:
    """Axis name -> (first, last) x of its drawn bands and histories (axes without data left out).

    Parameters
    ----------
    bands : pandas.DataFrame
        envelope.parquet (``axis``, ``x``, band columns); rows where every band is NaN
        are not drawn and do not count.
    histories : pandas.DataFrame
        histories.parquet (the axes' columns).

    Returns
    -------
    dict
    """
    columns = [c for c in BAND_STYLE if c in bands]
    drawn = bands[np.isfinite(bands[columns].to_numpy(dtype=float)).any(axis=1)] if columns else bands.iloc[:0]
    out = {}
    for axis in (*AXES, *STAGE_AXES):
        values = [drawn.loc[drawn["axis"] == axis.name, "x"].to_numpy(dtype=float)]
        if axis.column in histories:
            values.append(histories[axis.column].to_numpy(dtype=float))
        v = np.concatenate(values)
        v = v[np.isfinite(v)]
        if v.size:
            lo, hi = axis.to_x(np.array([v.min(), v.max()]))
            out[axis.name] = (int(lo), int(max(hi, lo + 1)))
    return out


def band_ranges(bands: pd.DataFrame) -> dict[str, tuple[float, float]]:
    """``"<axis>/<quantity>"`` -> (smallest, largest) finite band value of envelope.parquet.

    Parameters
    ----------
    bands : pandas.DataFrame
        envelope.parquet (``axis``, ``quantity``, band columns).

    Returns
    -------
    dict
        Pairs without a finite band value are left out.
    """
    columns = [c for c in BAND_STYLE if c in bands]
    out = {}
    for (axis, quantity), frame in bands.groupby(["axis", "quantity"], sort=True):
        v = frame[columns].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if v.size and v.max() > 0:
            out[f"{axis}/{quantity}"] = (float(v.min()), float(v.max()))
    return out
