"""Reading an experiment's output folder DIR, for the report and the recording.

DIR holds what the Monte Carlo stages wrote: ``experiment.json`` (sample),
``results/`` (simulate), ``envelope.json``, ``envelope.parquet``, ``convergence.csv``,
``sensitivity.csv`` (envelope), ``cases.parquet`` (sample) and ``histories.parquet``
(simulate). :func:`load_output_folder` checks first that every required file is there,
then reads each one, refusing an unreadable file or a missing column with an
:class:`InputError` that names it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.io import read_json_object
from pipeline.contracts.experiment import EXPERIMENT_FILE, read_experiment_record
from pipeline.contracts.plan import check_results_match_cases
from pipeline.errors import InputError
from pipeline.model.inputs import NORMALIZED_AXIS, REEFED_STAGES_MAX, stage_normalized_axes
from pipeline.physics.model_form import FACTORED_QUANTITY
from pipeline.stats.keys import percentile_key

__all__ = [
    "BAND_AXIS_UNITS",
    "BAND_COLUMNS",
    "BAND_QUANTITY_LABELS",
    "BAND_QUANTITY_UNITS",
    "FACTORED_BANDS_ABSENT",
    "BAND_UNITS",
    "BAND_PERCENTILES",
    "HISTORY_COLUMNS",
    "REQUIRED_FILES",
    "RESULT_COLUMNS",
    "stage_axes_of",
    "OutputFolder",
    "band_unit_columns",
    "has_factored_bands",
    "load_output_folder",
    "read_csv_columns",
]

#: Percentiles of the force-history bands of envelope.parquet [%].
BAND_PERCENTILES: tuple[float, ...] = (1.0, 5.0, 25.0, 50.0, 75.0, 95.0, 99.0, 99.865)
#: The band columns of envelope.parquet (``p1`` ... ``p99_865``).
BAND_COLUMNS: tuple[str, ...] = tuple(percentile_key(q) for q in BAND_PERCENTILES)
#: Unit of each axis of envelope.parquet (its ``x`` on that axis's rows; column ``x_unit``).
BAND_AXIS_UNITS: dict[str, str] = {"t_star": "1", "time_s": "s", NORMALIZED_AXIS: "1",
                                   **{a: "1" for a in stage_normalized_axes(REEFED_STAGES_MAX)}}
#: Unit of each quantity of envelope.parquet (its bands and ``bin_width``; column ``value_unit``).
BAND_QUANTITY_UNITS: dict[str, str] = {"f_x": "1", "force_N": "N", FACTORED_QUANTITY: "N"}
#: What each quantity of envelope.parquet is, as the figure, the recording and the report
#: name it: the model alone, or the force with each case's model-form factor on its
#: history (the envelope to hold against design_load_N).
BAND_QUANTITY_LABELS: dict[str, str] = {
    "f_x": "model alone",
    "force_N": "model alone",
    FACTORED_QUANTITY: "with model form, against the design load",
}
#: The sentence readers give where envelope.parquet has no factored bands.
FACTORED_BANDS_ABSENT = ("no case has a model-form factor other than 1 (no model form, or none "
                         "applied for want of a design load): the force with the model form is "
                         "the model's alone, whose bands are drawn")
#: Fixed units of envelope.parquet's columns; ``x``, the bands and ``bin_width`` take theirs
#: from each row's ``x_unit`` or ``value_unit`` (:func:`band_unit_columns`).
BAND_UNITS: dict[str, str] = {"axis": "", "quantity": "", "count": "1", "underflow": "1",
                              "overflow": "1", "relative_accuracy": "1", "x_unit": "",
                              "value_unit": ""}
#: Columns of results/ that the report reads (``case_id`` and ``status`` are required).
RESULT_COLUMNS: tuple[str, ...] = ("case_id", "status", "peak_force_N", "peak_force_model_N", "model_form_factor",
                                   "fx_max", "inflation_time_s", "t_inflation")
#: Columns of histories.parquet that a reader needs.
HISTORY_COLUMNS: tuple[str, ...] = ("case_id", "selection", "t", "r_c", "f_x")

#: What the report cannot do without (path inside DIR, what writes it).
REQUIRED_FILES: tuple[tuple[str, str], ...] = (
    (EXPERIMENT_FILE, "the sample stage"),
    ("results", "the model runs (results/part-*.parquet)"),
    ("envelope.json", "the envelope stage"),
    ("envelope.parquet", "the envelope stage"),
    ("convergence.csv", "the envelope stage"),
    ("sensitivity.csv", "the envelope stage"),
)


def has_factored_bands(bands: pd.DataFrame | None) -> bool:
    """Whether envelope.parquet's rows hold bands of the force with the model form (absent
    where every case's factor is 1: they would equal the model's, see
    :data:`FACTORED_BANDS_ABSENT`)."""
    return bands is not None and "quantity" in bands and bool((bands["quantity"] == FACTORED_QUANTITY).any())


def band_unit_columns() -> dict[str, str]:
    """Column of envelope.parquet -> the column that holds its unit on each row."""
    return {"x": "x_unit", "bin_width": "value_unit", **{c: "value_unit" for c in BAND_COLUMNS}}


def stage_axes_of(bands: pd.DataFrame | None) -> list[str]:
    """The per-stage t / t_i axes of envelope.parquet with a drawn force band, in stage
    order (reefed stage 1, 2, ..., the full stage: :func:`stage_normalized_axes`'s)."""
    if bands is None or bands.empty:
        return []
    drawn = bands[(bands["quantity"] == "force_N")
                  & np.isfinite(bands[percentile_key(50.0)].to_numpy(dtype=float))]
    present = set(drawn["axis"])
    return [a for a in stage_normalized_axes(REEFED_STAGES_MAX) if a in present]


@dataclass
class OutputFolder:
    """The content of an output folder DIR (see the module notes).

    ``experiment`` is the resolved experiment as a plain dict; ``envelope`` the content
    of envelope.json; the frames are None when their file was not read.
    """

    dir: Path
    experiment: dict
    envelope: dict
    bands: pd.DataFrame
    results: pd.DataFrame | None = None
    convergence: pd.DataFrame | None = None
    sensitivity: pd.DataFrame | None = None
    histories: pd.DataFrame | None = None
    cases: pd.DataFrame | None = None
    extras: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The experiment's name (the folder's name when there is no experiment.json)."""
        return str(self.experiment.get("name") or self.dir.name)


def read_csv_columns(path: str | os.PathLike, needed: Sequence[str]) -> pd.DataFrame:
    """A CSV file with at least the ``needed`` columns (an InputError names the missing ones)."""
    p = Path(path)
    try:
        frame = pd.read_csv(p)
    except (OSError, ValueError) as exc:
        raise InputError(f"{p}: expected a CSV file ({exc.__class__.__name__}: {exc})") from None
    missing = [c for c in needed if c not in frame.columns]
    if missing:
        raise InputError(f"{p}: missing column(s) {', '.join(missing)}")
    return frame


def load_output_folder(
    out_dir: str | os.PathLike,
    required: Sequence[tuple[str, str]] = REQUIRED_FILES,
    optional: Sequence[str] = ("cases.parquet", "histories.parquet"),
) -> OutputFolder:
    """Read an output folder, checking first that every required input is there.

    Parameters
    ----------
    out_dir : path
        The folder DIR.
    required : sequence of (str, str)
        (name inside DIR, what writes it) of the inputs that must exist; the first missing
        one raises.
    optional : sequence of str
        Further files read when present (``cases.parquet``, ``histories.parquet``).

    Returns
    -------
    OutputFolder

    Raises
    ------
    InputError
        Naming the first missing or unreadable file.
    """
    d = Path(out_dir)
    for name, what in required:
        if not (d / name).exists():
            raise InputError(f"{d / name}: missing input (written by {what})")
    names = {name for name, _ in required} | set(optional)

    def present(name: str) -> bool:
        return name in names and (d / name).exists()

    experiment = read_experiment_record(d).to_dict() if present(EXPERIMENT_FILE) else {}
    envelope = read_json_object(d / "envelope.json") if present("envelope.json") else {}
    bands = (io.read_parquet_columns(d / "envelope.parquet", ("axis", "quantity", "x"),
                                     ("axis", "quantity", "x", "count", *BAND_COLUMNS, "bin_width",
                                      "relative_accuracy", "underflow", "overflow", "x_unit",
                                      "value_unit"))
             if present("envelope.parquet") else pd.DataFrame())
    folder = OutputFolder(dir=d, experiment=experiment, envelope=envelope, bands=bands)
    if present("results"):
        # results of other cases than those beside them are refused
        folder.extras["manifest"] = check_results_match_cases(d)
        folder.results = io.read_parquet_columns(d / "results", ("case_id", "status"), RESULT_COLUMNS)
    if present("convergence.csv"):
        folder.convergence = read_csv_columns(d / "convergence.csv",
                                              ("quantity", "n_cases", "estimate", "ci_lo", "ci_hi"))
    if present("sensitivity.csv"):
        folder.sensitivity = read_csv_columns(d / "sensitivity.csv", ("input",))
    if present("histories.parquet"):
        folder.histories = io.read_parquet_columns(d / "histories.parquet", HISTORY_COLUMNS)
    if present("cases.parquet"):
        folder.cases = io.read_parquet_columns(d / "cases.parquet", ("case_id",))
    return folder
