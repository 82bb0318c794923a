"""Writing the recording of an output folder (see :mod:`pipeline.recording`)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import uuid
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.contracts.experiment import EXPERIMENT_FILE
from pipeline.contracts.plan import check_results_match_cases
from pipeline.errors import InputError
from pipeline.geometry import canopy_outline
from pipeline.model.inputs import PAPER_X0
from pipeline.physics.model_form import FACTORED_QUANTITY
from pipeline.outputs.folder import (
    BAND_QUANTITY_LABELS,
    FACTORED_BANDS_ABSENT,
    has_factored_bands,
    load_output_folder,
    stage_axes_of,
)
from pipeline.outputs.summary import summary_markdown
from pipeline.recording.layout import (
    AXES,
    BAND_STYLE,
    STAGE_AXES,
    TIMELINE,
    axis_extents,
    band_ranges,
    blueprint,
)
from pipeline.stats.keys import design_load_key

__all__ = [
    "APP_ID",
    "REQUIRED_FILES",
    "highest_load_case",
    "recording_id",
    "recording_name",
    "summary_text",
    "write_recording",
]

#: Rerun application id of every recording the project writes.
APP_ID = "parachute_inflation"
#: Inputs of the recording (name inside DIR, what writes it).
REQUIRED_FILES: tuple[tuple[str, str], ...] = (
    (EXPERIMENT_FILE, "the sample stage"),
    ("envelope.json", "the envelope stage"),
    ("envelope.parquet", "the envelope stage"),
    ("histories.parquet", "the history stage (histories.parquet)"),
)
#: What the record stage hands to DVC in place of the .rrd (whose bytes differ at every
#: run, since Rerun's row ids carry the time): a file that is a function of the inputs.
RECORDING_MANIFEST = "recording.json"
_HISTORY_QUANTITIES = ("f_x", "force_N", "r_c")
_RANDOM_COLOR = (160, 160, 160, 150)
_HIGHEST_COLOR = (214, 39, 40, 255)
_DESIGN_COLOR = (240, 190, 30, 255)


def recording_id(experiment: Mapping) -> str:
    """A recording id that is a deterministic function of the resolved experiment.

    Parameters
    ----------
    experiment : mapping
        ``experiment.json``.

    Returns
    -------
    str
        A UUID (version 5) of the experiment's canonical JSON (sorted keys): the same
        experiment always gives the same id, so a viewer groups re-runs of it.
    """
    canonical = json.dumps(experiment, sort_keys=True, separators=(",", ":"), default=str)
    digest = hashlib.sha256(canonical.encode()).hexdigest()
    return str(uuid.uuid5(uuid.NAMESPACE_URL, f"{APP_ID}/{digest}"))


def recording_name(experiment: Mapping) -> str:
    """The name the viewer lists the recording under: ``<experiment name>: load envelope``."""
    return f"{experiment.get('name') or 'experiment'}: load envelope"


def highest_load_case(histories: pd.DataFrame) -> int:
    """case_id of the history with the largest force (``highest_load`` selection first).

    Parameters
    ----------
    histories : pandas.DataFrame
        histories.parquet (``case_id``, ``selection``, ``force_N`` and/or ``f_x``).

    Returns
    -------
    int
        The case whose largest ``force_N`` (``f_x`` where force_N is missing or all NaN)
        is the largest among the ``highest_load`` cases, or among all when there are none.
    """
    if histories.empty:
        raise InputError("histories.parquet: expected at least one history, got none")
    pool = histories[histories["selection"] == "highest_load"] if "selection" in histories else histories
    if pool.empty:
        pool = histories
    col = "force_N" if "force_N" in pool and np.isfinite(pool["force_N"]).any() else "f_x"
    peaks = pool.groupby("case_id")[col].max()
    return int(peaks.idxmax())


def _send_series(rec, path: str, x: np.ndarray, values: np.ndarray) -> None:
    import rerun as rr

    rr.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, sequence=x)],
                    columns=rr.Scalars.columns(scalars=values), recording=rec)


#: The recording's name of the log10 of the factored bands [log10 N].
LOG10_FACTORED_QUANTITY = "log10_force_factored_N"
#: Top of the factored bands over their median beyond which the recording draws their log10.
LOG_VIEW_RATIO = 10.0


def heavy_tailed(bands: pd.DataFrame, design_load_N: float) -> bool:
    """Whether the factored bands' top (P99.865, or the design load) lies more than
    :data:`LOG_VIEW_RATIO` times above their largest median: the viewer's linear axis would
    then flatten every inner band, so the recording draws their log10 instead."""
    rows = bands[bands["quantity"] == FACTORED_QUANTITY] if has_factored_bands(bands) else bands.iloc[:0]
    if rows.empty:
        return False
    top = max(np.nanmax(rows["p99_865"].to_numpy(dtype=float), initial=0.0),
              design_load_N if math.isfinite(design_load_N) else 0.0)
    median = np.nanmax(rows["p50"].to_numpy(dtype=float), initial=0.0)
    return median > 0.0 and top > LOG_VIEW_RATIO * median


def with_log10_factored(bands: pd.DataFrame) -> pd.DataFrame:
    """``bands`` with the factored rows once more as :data:`LOG10_FACTORED_QUANTITY`
    (log10 of each band [log10 N])."""
    rows = bands[bands["quantity"] == FACTORED_QUANTITY].copy()
    columns = [c for c in BAND_STYLE if c in rows]
    with np.errstate(divide="ignore", invalid="ignore"):
        rows[columns] = np.log10(rows[columns].to_numpy(dtype=float))
    rows["quantity"] = LOG10_FACTORED_QUANTITY
    return pd.concat([bands, rows], ignore_index=True)


def _log_bands(rec, bands: pd.DataFrame, design_load_N: float) -> list[str]:
    import rerun as rr

    axes = {a.name: a for a in (*AXES, *STAGE_AXES)}
    paths = []
    # The design load is held against the force with the model form; where there is none
    # (every factor 1), against the model's, which is then the same.
    design = {FACTORED_QUANTITY if has_factored_bands(bands) else "force_N": ("design load", design_load_N),
              LOG10_FACTORED_QUANTITY: ("log10 design load",
                                        math.log10(design_load_N) if design_load_N > 0 else math.nan)}
    for (name, quantity), frame in bands.groupby(["axis", "quantity"], sort=True):
        if name not in axes:
            continue
        axis = axes[name]
        frame = frame.sort_values("x")
        x = frame["x"].to_numpy(dtype=float)
        for band, (label, color, width) in BAND_STYLE.items():
            if band not in frame:
                continue
            v = frame[band].to_numpy(dtype=float)
            keep = np.isfinite(v) & np.isfinite(x)
            if not keep.any():
                continue
            path = f"envelope/{name}/{quantity}/{band}"
            rec.log(path, rr.SeriesLines(colors=[color], names=[label], widths=[width]), static=True)
            _send_series(rec, path, axis.to_x(x[keep]), v[keep])
            paths.append(path)
        label, level = design.get(quantity, ("", math.nan))
        if math.isfinite(level) and np.isfinite(x).any():
            path = f"envelope/{name}/{quantity}/design_load"
            rec.log(path, rr.SeriesLines(colors=[_DESIGN_COLOR], names=[label], widths=[1.5]), static=True)
            _send_series(rec, path, axis.to_x(np.array([np.nanmin(x), np.nanmax(x)])), np.full(2, level))
            paths.append(path)
    return paths


def _axis_x(case: pd.DataFrame) -> dict[str, np.ndarray]:
    """Axis name -> x of a history's points, for every axis whose values are all finite."""
    out = {}
    for axis in AXES:
        if axis.column in case:
            t = case[axis.column].to_numpy(dtype=float)
            if np.all(np.isfinite(t)):
                out[axis.name] = axis.to_x(t)
    return out


def _log_histories(rec, histories: pd.DataFrame, highest: int) -> list[str]:
    import rerun as rr

    paths = []
    for (selection, cid), case in histories.groupby(["selection", "case_id"], sort=True):
        case = case.sort_values("t")
        is_top = int(cid) == highest
        style = rr.SeriesLines(colors=[_HIGHEST_COLOR if is_top else _RANDOM_COLOR],
                               names=[f"highest load: case {int(cid)}" if is_top else f"case {int(cid)}"],
                               widths=[2.5 if is_top else 1.0])
        for name, x in _axis_x(case).items():
            for quantity in _HISTORY_QUANTITIES:
                if quantity not in case:
                    continue
                v = case[quantity].to_numpy(dtype=float)
                if not np.isfinite(v).any():
                    continue
                # The viewer draws entities in path order: the highest-load case's path sorts
                # last ("top"), so that its red line lies over the grey ones.
                group = "top" if is_top else selection
                path = f"histories/{name}/{quantity}/{group}/case_{int(cid):06d}"
                rec.log(path, style, static=True)
                _send_series(rec, path, x, v)
                paths.append(path)
    return paths


def _canopy_frame(case: pd.DataFrame) -> tuple[float, float, bool]:
    """(x0, scale, metres) of a history: scale = R_p [m] if known, else 1 (dimensionless)."""
    x0 = float(case["x0"].iloc[0]) if "x0" in case else PAPER_X0
    rp = float(case["rp_m"].iloc[0]) if "rp_m" in case else math.nan
    metres = math.isfinite(rp) and rp > 0
    return x0, (rp if metres else 1.0), metres


def _log_canopy(rec, case: pd.DataFrame) -> None:
    import rerun as rr

    case = case.sort_values("t")
    x0, scale, _ = _canopy_frame(case)
    lines, caps = [], []
    for r_c in case["r_c"].to_numpy(dtype=float):
        try:
            shape = canopy_outline(r_c, x0, x_f=0.0, scale=scale)
        except InputError:  # a point past the model's geometry: draw nothing there
            shape = {"line_upper": np.zeros((0, 2)), "line_lower": np.zeros((0, 2)), "cap": np.zeros((0, 2))}
        lines += [shape["line_upper"], shape["line_lower"]]
        caps.append(shape["cap"])
    for name, x in _axis_x(case).items():
        index = [rr.TimeColumn(TIMELINE, sequence=x)]
        # Style only: static strips would hide the animated ones (static data wins).
        rec.log(f"canopy/{name}/lines",
                rr.LineStrips2D.from_fields(colors=[(200, 200, 200, 255)], radii=[0.012 * scale]), static=True)
        rec.log(f"canopy/{name}/cap",
                rr.LineStrips2D.from_fields(colors=[(230, 120, 20, 255)], radii=[0.025 * scale]), static=True)
        rr.send_columns(f"canopy/{name}/lines", indexes=index,
                        columns=rr.LineStrips2D.columns(strips=lines).partition([2] * len(caps)), recording=rec)
        rr.send_columns(f"canopy/{name}/cap", indexes=index, columns=rr.LineStrips2D.columns(strips=caps),
                        recording=rec)
    full = canopy_outline(1.0, x0, x_f=0.0, scale=scale)
    rec.log("canopy/full_inflation",
            rr.LineStrips2D([full["line_upper"], full["line_lower"], full["cap"]],
                            colors=[(120, 120, 120, 160)], radii=[0.01 * scale]), static=True)
    rec.log("canopy/forebody",
            rr.Points2D([[0.0, 0.0]], radii=[0.06 * scale], colors=[(230, 230, 230, 255)]),
            rr.Arrows2D(origins=[[0.15 * scale, 0.0]], vectors=[[0.5 * scale, 0.0]],
                        labels=["forebody, flight direction"], colors=[(230, 230, 230, 255)]),
            static=True)


#: Colour of the stage marks (their starts on the r_c views, the reefed radii on the canopy).
_STAGE_COLOR = (80, 200, 120, 255)


def is_reefed_history(case: pd.DataFrame) -> bool:
    """Whether a history is a reefed opening's: it has a ``stage`` column with a reefed stage
    (1..3) somewhere (an unreefed history's ``stage`` is 0 throughout, or absent)."""
    return "stage" in case and bool((case["stage"].to_numpy() != 0).any())


def stage_starts(case: pd.DataFrame) -> list[tuple[int, int]]:
    """(row, stage code) of each stage's first point in a history sorted by ``t``: the
    first row, then every row whose ``stage`` differs from the one before (a release)."""
    code = case["stage"].to_numpy().astype(int)
    rows = [0, *(int(i) for i in np.flatnonzero(code[1:] != code[:-1]) + 1)] if code.size else []
    return [(r, int(code[r])) for r in rows]


def _stage_label(code: int) -> str:
    return "full opening" if code == 0 else f"reefed stage {code}"


def reefed_radii(case: pd.DataFrame) -> dict[int, float]:
    """Reefed stage code -> r_r of a history: r_c where the line held it (``phase`` 2)."""
    if "phase" not in case:
        return {}
    held = case[(case["phase"].to_numpy() == 2) & (case["stage"].to_numpy() != 0)]
    return {int(k): float(f["r_c"].median()) for k, f in held.groupby("stage")}


def _log_stages(rec, case: pd.DataFrame) -> list[str]:
    """The stages of a reefed history on every axis: a mark at each stage's start on the
    r_c view, the ``stage`` code as a series, a text log line per start; and the reefed
    radii drawn on the canopy (the animated canopy shows the reefed radius itself)."""
    import rerun as rr

    case = case.sort_values("t")
    starts = stage_starts(case)
    rows = np.array([r for r, _ in starts], dtype=int)
    r_c = case["r_c"].to_numpy(dtype=float)
    paths = []
    for name, x in _axis_x(case).items():
        mark = f"histories/{name}/r_c/stage_starts"
        rec.log(mark, rr.SeriesPoints(colors=[_STAGE_COLOR], names=["stage starts (highest-load case)"],
                                      markers=["diamond"], marker_sizes=[6.0]), static=True)
        _send_series(rec, mark, x[rows], r_c[rows])
        code = f"stages/{name}/stage"
        rec.log(code, rr.SeriesLines(colors=[_STAGE_COLOR], names=["stage (0 full, i reefed stage i)"], widths=[1.5]),
                static=True)
        _send_series(rec, code, x, case["stage"].to_numpy(dtype=float))
        log = f"stages/{name}/log"
        for row, stage in starts:
            rec.set_time(TIMELINE, sequence=int(x[row]))
            rec.log(log, rr.TextLog(f"{_stage_label(stage)} starts (highest-load case, t* = {case['t'].iloc[row]:.4g})"))
        rec.reset_time()
        paths += [mark, code, log]
    x0, scale, _ = _canopy_frame(case)
    for stage, r_r in sorted(reefed_radii(case).items()):
        try:
            shape = canopy_outline(r_r, x0, x_f=0.0, scale=scale)
        except InputError:  # a radius past the model's geometry: nothing to draw
            continue
        path = f"canopy/reefed/stage_{stage}"
        rec.log(path, rr.LineStrips2D([shape["line_upper"], shape["line_lower"], shape["cap"]],
                                      colors=[(*_STAGE_COLOR[:3], 140)], radii=[0.008 * scale],
                                      labels=[f"reefed stage {stage}: r_r = {r_r:.3g}"]), static=True)
        paths.append(path)
    return paths


def stages_text(envelope: Mapping) -> str:
    """The loads per stage (Markdown) of a reefed envelope, for the summary panel; "" unreefed."""
    from pipeline.outputs.summary import format_sig, markdown_table

    stages = envelope.get("stages")
    if not isinstance(stages, Mapping):
        return ""
    rows = []
    for label, entry in stages.items():
        force = entry.get("peak_force") or {}
        line = (entry.get("line_tension") or {}).get("summary") or {}
        rows.append([label, format_sig(entry.get("design_load_model_only_N")),
                     format_sig((force.get("summary") or {}).get("p99_865")), format_sig(line.get("p99_865"))])
    governing = (envelope.get("peak_stage") or {}).get("governing_stage")
    return ("Loads per stage, the model's own (no design load: the unreefed evidence carries to no stage; "
            "envelope.json's `stages`). Units as envelope.json's (N, or f_x for a dimensionless experiment).\n\n"
            + markdown_table(["stage", "model-only limit", "P99.865", "line tension P99.865 (model's own)"], rows)
            + f"\n\nStage that governs: {governing or 'none named (envelope.json peak_stage)'}. The green "
            "diamonds on the r_c views mark the highest-load case's stage starts; the green outlines on the "
            "canopy are its reefed radii.")


def bands_text(factored: bool, log10: bool = False) -> str:
    """Which band is which (Markdown), for the summary panel."""
    model, with_form = (BAND_QUANTITY_LABELS[q] for q in ("force_N", "force_factored_N"))
    text = (f"Bands of f_x and `force_N`: the **{model}**, each case's history without its model-form "
            "factor. ")
    if not factored:
        return text + f"There are no bands of the force with model form: {FACTORED_BANDS_ABSENT}."
    return text + (f"Bands of `force_factored_N`: **{with_form}**: each case's force times its own "
                   "model-form factor, its time stretched by its time factor (on t / t_i the stretch "
                   "cancels); the envelope whose peak is the design load's population. The design load "
                   "is drawn on them. They are histograms of ln(force): each percentile within the "
                   "relative accuracy of envelope.parquet's `relative_accuracy`; a gap is a percentile "
                   "above (or below) the binned range (`overflow`, `underflow`)."
                   + (f" Their top lies more than {LOG_VIEW_RATIO:g} times above their median (a "
                      "heavy-tailed factor): the view shows their log10 "
                      f"(`{LOG10_FACTORED_QUANTITY}`); the linear ones are in the recording too."
                      if log10 else ""))


def summary_text(experiment: Mapping, envelope: Mapping, factored: bool = False, log10: bool = False) -> str:
    """The summary panel: :func:`summary_markdown` with this recording's reading of the axes
    and of its bands.

    Parameters
    ----------
    experiment : mapping
        ``experiment.json``.
    envelope : mapping
        ``envelope.json``.
    factored : bool
        Whether envelope.parquet has the bands of the force with the model form.
    log10 : bool
        Whether the recording draws their log10 (:func:`heavy_tailed`).

    Returns
    -------
    str
        Markdown.
    """
    text = summary_markdown(experiment, envelope).rstrip()
    stages = stages_text(envelope)
    if stages:
        text += f"\n\n## Stages\n\n{stages}"
    scales = "; ".join(f"over {a.title}: x = {a.label}" for a in AXES)
    return (f"{text}\n\n## Bands\n\n{bands_text(factored, log10)}\n\n"
            f"## Axes\n\nEvery tab plots against the timeline `{TIMELINE}`, at its own scale "
            f"({scales}); t* = t V0 / R_p, t_i the case's inflation time. The time cursor moves the "
            "canopy of the tab in view.\n")


def write_recording(out_dir: str | os.PathLike, name: str | None = None, active_tab: int = 0) -> Path:
    """Write ``DIR/<name>.rrd`` from an output folder (see the module notes).

    Parameters
    ----------
    out_dir : path
        The output folder DIR.
    name : str, optional
        File name without ``.rrd`` [default: the experiment's name].
    active_tab : int
        The tab open at start (index into :data:`AXES`) [default: over t*].

    Returns
    -------
    Path
        The recording.

    Raises
    ------
    InputError
        A required input is missing or unreadable (nothing is written).

    Notes
    -----
    The recording is saved to a temporary file beside the target and renamed into place
    after it is flushed and closed.
    """
    import rerun as rr

    d = Path(out_dir)
    # The histories come from the simulation: refuse them beside other cases than theirs.
    check_results_match_cases(d)
    folder = load_output_folder(d, required=REQUIRED_FILES, optional=("histories.parquet",))
    histories = folder.histories
    stem = name or folder.name
    if not stem or "/" in stem or stem.startswith("."):
        raise InputError(f"--name: expected a plain file name, got {stem!r}")
    highest = highest_load_case(histories)
    design = float(folder.envelope.get(design_load_key("peak_force_N")) or math.nan)
    target = d / f"{stem}.rrd"
    top = histories[histories["case_id"] == highest]
    x0, scale, metres = _canopy_frame(top)
    factored = has_factored_bands(folder.bands)
    log10 = heavy_tailed(folder.bands, design)
    bands = with_log10_factored(folder.bands) if log10 else folder.bands
    ranges = band_ranges(bands)
    for axis in AXES:  # the design load in view
        key = f"{axis.name}/{LOG10_FACTORED_QUANTITY if log10 else FACTORED_QUANTITY if factored else 'force_N'}"
        if key in ranges and math.isfinite(design) and design > 0:
            low, high = ranges[key]
            ranges[key] = (low, max(high, math.log10(design) if log10 else design))
    layout = blueprint(x0, scale, metres, extents=axis_extents(folder.bands, histories),
                       band_ranges=ranges, active_tab=active_tab,
                       factored=LOG10_FACTORED_QUANTITY if log10 else FACTORED_QUANTITY if factored else None,
                       reefed=is_reefed_history(top), stage_axes=tuple(stage_axes_of(folder.bands)))
    with io.atomic_path(target) as staged:
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id(folder.experiment))
        rec.save(staged, default_blueprint=layout)
        try:
            rec.send_recording_name(recording_name(folder.experiment))
            rec.log("summary", rr.TextDocument(summary_text(folder.experiment, folder.envelope, factored, log10),
                                               media_type=rr.MediaType.MARKDOWN), static=True)
            entities = [*_log_bands(rec, bands, design), *_log_histories(rec, histories, highest)]
            _log_canopy(rec, top)
            if is_reefed_history(top):
                entities += _log_stages(rec, top)
            rec.flush()
        finally:
            rec.disconnect()
    io.write_json(d / RECORDING_MANIFEST, recording_manifest(d, target, folder.experiment, highest, entities))
    return target



def recording_manifest(out_dir: Path, rrd: Path, experiment: Mapping, highest: int,
                       entities: list[str]) -> dict:
    """The recording described by its inputs: the .rrd's name, its recording name and id,
    the SHA-256 of every input file, the highest-load case and the entities logged."""
    inputs = sorted({name for name, _ in REQUIRED_FILES} | {"histories.parquet"})
    return {
        "rrd": rrd.name,
        "recording_name": recording_name(experiment),
        "recording_id": recording_id(experiment),
        "inputs": {name: hashlib.sha256((out_dir / name).read_bytes()).hexdigest()
                   for name in inputs if (out_dir / name).is_file()},
        "highest_load_case_id": int(highest),
        "entities": sorted(entities),
    }
