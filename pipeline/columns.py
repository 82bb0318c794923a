"""The reference of every output column: ``docs/columns.md`` is generated from here.

The files and their units come from the code that writes them (``RESULT_UNITS`` and its
kin); only the one-line meaning of each column name is written here, once for a name
that several files share. A column without a meaning stops the generation with its name,
so the reference cannot fall behind the code (``tests/unit/test_columns_reference.py``
keeps the file equal to :func:`column_reference`).

Write the file with ``python -m pipeline.columns docs/columns.md``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path

#: One line per column name: what the column holds (its unit comes from the code).
MEANINGS: dict[str, str] = {
    # identity and status
    "case_id": "the case's number, its row in cases.parquet",
    "parachute_type": "parachute type; picks the C_D(Mach) table and the type's evidence",
    "status": "how the case ended (docs/model.md, statuses): inflated, collapsed, stalled, ...",
    "status_reason": "for invalid_input: the input and the bound it broke; empty otherwise",
    "invalid_input_reason": "for invalid_input: the input and the bound it broke; empty otherwise",
    "continued_status": "continued mode: how the held phase after full inflation ended",
    "outside_data_range": "1 where an input lies outside the range the calibrating tests cover",
    "outside_data_inputs": "the inputs outside the tested range, comma-separated",
    "selection": "why the history was kept: highest (a highest-load case) or random",
    # the model's results (dimensionless, the paper's groups)
    "t_inflation": "t_i*: dimensionless inflation time t V_0 / R_p to r_c = 1",
    "fx_max": "f_x0: peak line-force coefficient up to full inflation (the paper's)",
    "t_fx_max": "t* of fx_max",
    "fx_peak": "peak line-force coefficient of the whole history (continued mode: held phase included)",
    "t_fx_peak": "t* of fx_peak",
    "fx_at_inflation": "line-force coefficient at full inflation",
    "x_f_at_inflation": "forebody distance at full inflation, over R_p",
    "velocity_ratio_at_inflation": "forebody speed at full inflation, over V_0",
    "t_end": "t* at the end of the integration",
    "x_f_end": "forebody distance at the end, over R_p",
    "velocity_ratio_end": "forebody speed at the end, over V_0",
    "r_c_end": "canopy radius at the end, over R_p",
    "gamma_end_rad": "trajectory angle at the end, positive below the horizontal",
    "fx_end": "line-force coefficient at the end",
    "n_steps": "accepted integrator steps",
    "n_rejected": "rejected integrator steps",
    "n_rhs": "right-hand-side evaluations",
    # the results in units
    "inflation_time_s": "inflation time (with the model-form time factor where one applies)",
    "peak_force_N": "peak line force of the whole history (with the model-form force factor where one applies)",
    "time_of_peak_s": "time of peak_force_N after the start of inflation",
    "peak_force_inflation_N": "the paper's f_x0 in newtons: the peak up to full inflation",
    "time_of_peak_inflation_s": "time of peak_force_inflation_N",
    "force_at_inflation_N": "line force at full inflation",
    "inflation_distance_m": "distance the forebody travels during inflation",
    "velocity_at_inflation_m_s": "forebody speed at full inflation",
    "model_form_factor": "the case's model-form factor on the peak force (1: none)",
    "model_form_time_factor": "the case's model-form factor on the inflation time (1: none)",
    "peak_force_model_N": "the model's own peak force, before the model-form factor",
    "inflation_time_model_s": "the model's own inflation time, before the model-form factor",
    "opening_load_factor": "C_x = peak_force_N / (q_0 C_D0 S_0)",
    "opening_load_factor_model": "C_x of peak_force_model_N",
    "payload_load_factor": "peak_force_N / (m_payload g_0), in g",
    "payload_load_factor_model": "payload_load_factor of peak_force_model_N",
    # conditions of a case
    "d0_m": "constructed (nominal) diameter D_0",
    "canopy_mass_fraction": "canopy mass over parachute mass, m_c / m_p (the paper: 1/2)",
    "line_length_m": "suspension-line length L_s (the paper: L_s = D_0)",
    "c_r_over_c_d": "C_R / C_D of the case (drawn, calibrated or the paper's 0.77)",
    "sound_speed_m_s": "speed of sound (US 1976)",
    "temperature_K": "air temperature (US 1976)",
    "pressure_Pa": "air pressure (US 1976)",
    "density_kg_m3": "air density (US 1976 times density_factor)",
    "dynamic_pressure_Pa": "dynamic pressure q_0 = rho V_0^2 / 2 at the start of inflation",
    "rp_m": "projected radius R_p at full inflation",
    "sp_m2": "projected area S_p = pi R_p^2",
    "c_d_table": "the drag table's C_D at the case's Mach number, on the table's own area basis",
    "k_f": "forebody mass ratio",
    "froude": "Froude number V_0 / sqrt(g R_p); inf: no gravity (the paper: 100)",
    "b_x": "axial apparent-mass coefficient B_x",
    "b_r": "radial apparent-mass coefficient B_r",
    "r0": "initial r_c = R_c / R_p",
    "rtol": "integrator's relative tolerance",
    "atol": "integrator's absolute tolerance",
    "model_form_force_factor": "the case's model-form factor on the peak force (1: none)",
    # histories
    "t": "t* = t V_0 / R_p",
    "time_s": "time after the start of inflation",
    "t_normalized": "t / t_i: time over the case's inflation time",
    "x_f": "forebody distance over R_p",
    "dxf_dt": "forebody speed over V_0",
    "r_c": "canopy radius R_c / R_p",
    "drc_dt": "dr_c / dt*",
    "gamma_rad": "trajectory angle, positive below the horizontal",
    "f_x": "line-force coefficient F / (q_0 S_p)",
    "phase": "0 opening, 1 held at full inflation (continued mode), 2 held at a reefed radius by the reefing line",
    "stage": "the stage: 0 the full opening (every case of an unreefed experiment), i the reefed stage i",
    "force_N": "line force",
    # envelope.parquet
    "axis": "the band's horizontal axis: t_star, time_s or t_normalized; a reefed experiment's "
            "stages also t_normalized_<stage> ((t - the stage's start) / its own inflation time)",
    "quantity": "the banded quantity: f_x, force_N (the model's) or force_factored_N (with model form)",
    "x": "grid point on the row's axis, in x_unit",
    "x_unit": "unit of x on this row",
    "value_unit": "unit of the percentiles and bin_width on this row",
    "count": "cases with a value at this grid point",
    "bin_width": "histogram bin width at this grid point, in value_unit",
    "relative_accuracy": "factored bands: each percentile within this factor (1 + it) of the sample's",
    "underflow": "values below the binned range",
    "overflow": "values above the binned range",
    # test data (table1.parquet)
    "row": "the test's row in its source file",
    "reference": "the test's published source",
    "source": "the file the test came from: table1, or a file stem of data/raw/tests/",
    "role": "calibrate or validate (params.yaml testdata)",
    "time_corrected_to_r0_025": "the paper's flag: inflation time corrected to r_c(0) = 0.25",
    "typical_average": "the paper's flag: a typical or averaged test",
    "repaired_columns": "columns whose scanned text was repaired (data/raw/table1_repairs.csv)",
    "units_basis": "how the row was given: dimensionless or engineering units",
    "air_data": "where the air data came from (US 1976, or measured density)",
    "altitude_m": "geometric altitude at the start of inflation",
    "dynamic_pressure_reported_Pa": "dynamic pressure as the source reports it",
    # validation.parquet
    "scheme": "model-form scheme of the prediction: reconstruction or residual_factor",
    "prediction": "predicted, or why there is none",
    "repeats_calibrating": "the calibrating rows the test repeats (not independent evidence); empty if none",
    "nominal_N": "the model's nominal peak force at the test's conditions",
    "nominal_time_s": "the model's nominal inflation time",
    "nominal_status": "status of the nominal case",
    "p50_N": "Monte Carlo median of the peak force with model form",
    "p99_865_N": "Monte Carlo P99.865 of the peak force with model form",
    "p0_135_time_s": "Monte Carlo P0.135 of the inflation time",
    "p50_time_s": "Monte Carlo median of the inflation time",
    "p99_865_time_s": "Monte Carlo P99.865 of the inflation time",
    "n_cases": "Monte Carlo cases of the prediction",
    "n_inflated": "of them, the cases that inflated",
    "model_form_key": "the key of metrics/model_form.json the prediction's model form came from",
    "log_ratio_nominal": "ln(nominal_N / measured peak force)",
    "log_ratio_nominal_time": "ln(nominal_time_s / measured inflation time)",
    "below_p99_865": "1 where the measured peak force lies below p99_865_N",
    "time_below_p99_865": "1 where the measured inflation time lies below p99_865_time_s",
    "width_force": "p99_865_N / measured peak force",
    "width_time": "p99_865_time_s / measured inflation time",
}

#: The reefed stages' columns (a reefed experiment's files only; docs/reefing.md), {i} the
#: stage 1..3; times t* and seconds from line stretch (t* = 0).
_STAGE_MEANINGS: dict[str, str] = {
    # cases.parquet
    "reef_radius_{i}": "stage {i}'s reefed radius r_r = R_r / R_p = sqrt(drag-area ratio) (kernel input; NaN: no such stage)",
    "disreef_t_star_{i}": "stage {i}'s release t* (kernel input; a skipped stage's is the previous stage's, 0 for stage 1)",
    "reefed_{i}_drag_area_ratio": "stage {i}'s drag-area ratio (C_D S)_r / (C_D S)_0 as drawn",
    "reefed_{i}_reefing_ratio": "stage {i}'s reefing ratio tau_r = D_r / D_0 as drawn (stages that give it)",
    "reefed_{i}_disreef_time_s": "stage {i}'s disreef time from line stretch, as drawn (before any skip)",
    "reefed_{i}_skipped": "1 where stage {i} was drawn skipped (its skip_probability)",
    # results: the kernel's
    "reefed_{i}_status": "how stage {i} ended: none, reached, released_before_reached, skipped, not_reached",
    "reefed_{i}_t_start": "t* at which stage {i} began",
    "reefed_{i}_t_reached": "t* at which r_c reached stage {i}'s reefed radius (NaN unless reached)",
    "reefed_{i}_t_disreef": "t* of stage {i}'s release (NaN unless released)",
    "reefed_{i}_fx_peak": "peak line-force coefficient over stage {i} (its start to its release or the end)",
    "reefed_{i}_t_fx_peak": "t* of reefed_{i}_fx_peak",
    "reefed_{i}_velocity_ratio_at_disreef": "forebody speed over V_0 at stage {i}'s release",
    "reefed_{i}_line_force_peak": "the reefing line's peak radial force F_R / (q_0 S_p) while stage {i} is held",
    "reefed_{i}_t_line_force_peak": "t* of reefed_{i}_line_force_peak",
    # results: in units
    "reefed_{i}_peak_force_N": "peak line force over stage {i} (the model's own)",
    "reefed_{i}_time_of_peak_s": "time of reefed_{i}_peak_force_N from line stretch",
    "reefed_{i}_inflation_time_s": "stage {i}'s inflation time, its start to reaching its reefed radius",
    "reefed_{i}_velocity_at_disreef_m_s": "forebody speed at stage {i}'s release",
    "reefed_{i}_line_tension_N": "the reefing line's peak hoop tension F_R / (2 pi) while stage {i} is held (the model's own)",
}
MEANINGS.update({name.format(i=i): text.format(i=i) for name, text in _STAGE_MEANINGS.items() for i in (1, 2, 3)})
MEANINGS.update({
    "full_t_start": "t* at which the full stage began (the last release; 0 unreefed)",
    "full_fx_peak": "peak line-force coefficient from full_t_start to the end (held phase included)",
    "full_t_fx_peak": "t* of full_fx_peak",
    "peak_stage": "the stage that set fx_peak: full, reefed_1, reefed_2 or reefed_3",
    "full_peak_force_N": "peak line force of the full stage (the model's own)",
    "full_time_of_peak_s": "time of full_peak_force_N from line stretch",
    "full_inflation_time_s": "the full stage's inflation time, the last release to r_c = 1",
})


def _files() -> dict[str, tuple[str, dict[str, str]]]:
    """Each output file: (the stage that writes it, its columns -> units), from the code."""
    # Imported here: ``python -m pipeline --help`` never loads this module's libraries.
    from pipeline.analysis.validation_outputs import VALIDATION_UNITS
    from pipeline.experiments.domain import DOMAIN_COLUMNS
    from pipeline.experiments.fields import FIELDS
    from pipeline.experiments.reefing import STAGE_COLUMN_UNITS
    from pipeline.experiments.sampling import case_units
    from pipeline.model.inputs import (
        MODEL_INPUT_UNITS,
        REEFED_STAGES_MAX,
        REEFING_INPUTS,
    )
    from pipeline.montecarlo.histories import HISTORY_UNITS
    from pipeline.montecarlo.store import REEFED_RESULT_UNITS, RESULT_UNITS
    from pipeline.outputs.folder import BAND_PERCENTILES, BAND_UNITS
    from pipeline.physics.conditions import DERIVED_UNITS
    from pipeline.stats.keys import percentile_key
    from pipeline.testdata.columns import TABLE1_UNITS

    stages = [name.format(i=i) for i in range(1, REEFED_STAGES_MAX + 1) for name in STAGE_COLUMN_UNITS]
    candidates = ["case_id", *(spec.column for spec in FIELDS.values()), *DERIVED_UNITS, *MODEL_INPUT_UNITS,
                  *stages, *REEFING_INPUTS]
    cases = {"parachute_type": "", **case_units(list(dict.fromkeys(candidates))), **DOMAIN_COLUMNS}
    bands = {**BAND_UNITS, "x": "x_unit", "bin_width": "value_unit",
             **{percentile_key(p): "value_unit" for p in BAND_PERCENTILES}}
    return {
        "outputs/E/cases.parquet": ("sample", cases),
        "outputs/E/results/part-*.parquet": ("simulate", {**RESULT_UNITS, **REEFED_RESULT_UNITS}),
        "outputs/E/histories.parquet": ("simulate", dict(HISTORY_UNITS)),
        "outputs/E/envelope.parquet": ("envelope", bands),
        "data/processed/table1.parquet": ("ingest", dict(TABLE1_UNITS)),
        "outputs/validation/validation.parquet": ("validate", dict(VALIDATION_UNITS)),
    }


def _meaning(name: str, field_docs: Mapping[str, str]) -> str:
    if name in MEANINGS:
        return MEANINGS[name]
    if field_docs.get(name):
        return field_docs[name]
    if name.startswith("p") and name[1:].replace("_", "").isdigit():  # a band percentile
        return f"P{name[1:].replace('_', '.')} of the quantity at this grid point"
    raise KeyError(f"pipeline/columns.py: column {name!r} has no meaning in MEANINGS: add one line")


def _unit(unit: str) -> str:
    return {"": "text", "1": "1", "x_unit": "of `x_unit`", "value_unit": "of `value_unit`"}.get(unit, unit)


def column_reference() -> str:
    """The Markdown text of ``docs/columns.md``: per output file, every column with its
    unit (from the code that writes it) and its meaning (:data:`MEANINGS`, or the
    experiment field's own text).

    Raises
    ------
    KeyError : a column has no meaning; its name is in the message.
    """
    from pipeline.experiments.fields import FIELDS

    field_docs: dict[str, str] = {}
    for spec in FIELDS.values():
        field_docs.setdefault(spec.column, spec.doc)
    lines = ["# Output columns", "",
             "Generated by `python -m pipeline.columns docs/columns.md` from the code that writes each",
             "file (`pipeline/columns.py`); do not edit by hand. Unit `1`: dimensionless; `text`: a",
             "string column. Every Parquet file also holds these units in its schema metadata",
             "(`units`, and `unit` on each field). `E` is an experiment's name.", ""]
    for path, (stage, units) in _files().items():
        lines += [f"## `{path}` (stage `{stage}`)", "", "| column | unit | meaning |", "|---|---|---|"]
        lines += [f"| `{name}` | {_unit(unit)} | {_meaning(name, field_docs)} |" for name, unit in units.items()]
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Write the reference to the path given (``docs/columns.md``), or print it."""
    args = sys.argv[1:] if argv is None else argv
    text = column_reference()
    if args:
        from pipeline import io

        io.write_text(Path(args[0]), text)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
