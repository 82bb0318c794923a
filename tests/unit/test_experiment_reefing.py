"""The experiment's reefing section: parsing and its refusals, the stages' sampling into
the kernel's inputs, the t_max refusal, and the unreefed experiment left as it was."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from scipy import stats

from pipeline.errors import InputError
from pipeline.experiments import load_experiment
from pipeline.experiments import reefing as reefing_section
from pipeline.experiments.reefing import FULL_OPENING_ALLOWANCE_T_STAR
from pipeline.experiments.sampling import (
    build_cases,
    case_tables,
    design_blocks,
    run_sample,
    uniform_blocks,
)
from pipeline.model.inputs import REEFING_INPUTS
from pipeline.physics.reefing import drag_area_ratio

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = yaml.safe_load((ROOT / "experiments" / "ringsail_reefed.yaml").read_text())
STAGE_COLUMNS = ("reefed_{i}_drag_area_ratio", "reefed_{i}_disreef_time_s", "reefed_{i}_skipped")


def _constant_reefed() -> dict:
    """The shipped experiment with constant conditions and stages: every number by hand."""
    data = copy.deepcopy(SHIPPED)
    data["deployment"].update(altitude_m=3000.0, velocity_m_s=70.0)
    data["reefing"]["stages"] = [{"drag_area_ratio": 0.06, "disreef_time_s": 10.0},
                                 {"drag_area_ratio": 0.22, "disreef_time_s": 16.0}]
    return data


def _write(tmp_path: Path, data: dict, name: str = "exp.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _load(tmp_path: Path, data: dict):
    return load_experiment(_write(tmp_path, data), calibration_path=None, comparison_path=None,
                           model_form_path=None)


def _refused(tmp_path: Path, data: dict, field: str, *words: str) -> str:
    path = _write(tmp_path, data)
    with pytest.raises(InputError) as info:
        load_experiment(path, calibration_path=None, comparison_path=None, model_form_path=None)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {field}: "), message
    for word in words:
        assert word in message, message
    return message


# ---------------------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------------------
def test_the_shipped_section_parses_to_its_stages_and_is_recorded_as_written(tmp_path):
    experiment = _load(tmp_path, SHIPPED)
    spec = experiment.reefing
    assert spec.time_origin == "line_stretch" and len(spec.stages) == 2
    first = spec.stages[0]
    assert first.reefing_ratio is None and first.drag_area_ratio.support() == (0.05, 0.07)
    assert first.disreef_time_s.support() == (9.4, 10.6) and first.skip_probability == 0.05
    assert spec.cross_check.fill_constants == (8.0, 8.0, 8.0) and spec.cross_check.velocity_exponent == 1.0
    record = json.loads(experiment.to_json())["reefing"]
    written = SHIPPED["reefing"]
    assert record["cross_check"] == written["cross_check"]
    for got, given in zip(record["stages"], written["stages"]):
        assert got == given  # the dispersions as written, reference: kept
    assert set(record) == {"time_origin", "stages", "cross_check"}
    listed = json.loads(experiment.to_json())["dispersions"]
    assert listed["reefing.stages[1].disreef_time_s"] == {**written["stages"][1]["disreef_time_s"],
                                                          "column": "reefed_2_disreef_time_s"}
    assert [p for p in listed if p.startswith("reefing.")] == [
        f"reefing.stages[{i}].{f}" for i in (0, 1) for f in ("drag_area_ratio", "disreef_time_s")]


def test_an_experiment_without_the_section_has_none_and_no_record_key(tmp_path):
    data = copy.deepcopy(SHIPPED)
    del data["reefing"]
    experiment = _load(tmp_path, data)
    assert experiment.reefing is None
    assert "reefing" not in experiment.to_dict()


@pytest.mark.parametrize("edit, field, words", [
    (lambda r: None, "reefing", ["expected a mapping"]),
    (lambda r: [1, 2], "reefing", ["expected a mapping"]),
    (lambda r: {**r, "cd_ratio": 1.0}, "reefing.cd_ratio", ["unknown field", "time_origin, stages, cross_check"]),
    (lambda r: {**r, "time_origin": "stage_start"}, "reefing.time_origin", ["'line_stretch'"]),
    (lambda r: {**r, "stages": []}, "reefing.stages", ["1 to 3"]),
    (lambda r: {**r, "stages": r["stages"] * 2}, "reefing.stages", ["1 to 3"]),
    (lambda r: {k: v for k, v in r.items() if k != "stages"}, "reefing.stages", ["1 to 3"]),
])
def test_a_malformed_section_is_refused_in_one_line(tmp_path, edit, field, words):
    data = copy.deepcopy(SHIPPED)
    data["reefing"] = edit(data["reefing"])
    _refused(tmp_path, data, field, *words)


@pytest.mark.parametrize("stage, field, words", [
    ({"disreef_time_s": 16.0}, "drag_area_ratio", ["exactly one of drag_area_ratio and reefing_ratio"]),
    ({"drag_area_ratio": 0.2, "reefing_ratio": 0.2, "disreef_time_s": 16.0}, "drag_area_ratio", ["not both"]),
    ({"drag_area_ratio": 0.2}, "disreef_time_s", ["missing required field"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": 16.0, "reef": 1}, "reef", ["unknown field"]),
    ({"drag_area_ratio": 1.0, "disreef_time_s": 16.0}, "drag_area_ratio", ["in (0, 1)", "got 1"]),
    ({"drag_area_ratio": 0.0, "disreef_time_s": 16.0}, "drag_area_ratio", ["in (0, 1)"]),
    ({"drag_area_ratio": "0.2", "disreef_time_s": 16.0}, "drag_area_ratio", ["expected a number"]),
    ({"drag_area_ratio": 10**400, "disreef_time_s": 16.0}, "drag_area_ratio", ["an integer of 401 digits"]),
    ({"drag_area_ratio": {"dist": "uniform", "low": 0.2, "high": 10**400}, "disreef_time_s": 16.0},
     "drag_area_ratio.high", ["an integer of 401 digits"]),
    ({"drag_area_ratio": {"dist": "uniform", "low": 0.5, "high": 1.2}, "disreef_time_s": 16.0},
     "drag_area_ratio", ["up to 1.2", "outside the valid range"]),
    ({"drag_area_ratio": {"dist": "normal", "mean": 0.2, "std": 0.01}, "disreef_time_s": 16.0},
     "drag_area_ratio", ["truncate it"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": 0.0}, "disreef_time_s", ["> 0"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": -1.0}, "disreef_time_s", ["> 0"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": float("inf")}, "disreef_time_s", ["got inf"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": 16.0, "skip_probability": 1.0}, "skip_probability", ["[0, 1)"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": 16.0, "skip_probability": -0.1}, "skip_probability", ["[0, 1)"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": 16.0, "skip_probability": {"dist": "uniform", "low": 0, "high": 1}},
     "skip_probability", ["expected a number"]),
    # ordered over the supports: stage 1's ratio reaches 0.07 and its disreef 10.6 s
    ({"drag_area_ratio": 0.07, "disreef_time_s": 16.0}, "drag_area_ratio", ["increase", "0.07"]),
    ({"drag_area_ratio": {"dist": "uniform", "low": 0.065, "high": 0.3}, "disreef_time_s": 16.0},
     "drag_area_ratio", ["its lowest, 0.065", "stage 1's highest, 0.07"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": 10.6}, "disreef_time_s", ["increase", "10.6 s"]),
    ({"drag_area_ratio": 0.2, "disreef_time_s": {"dist": "uniform", "low": 10.5, "high": 20.0}},
     "disreef_time_s", ["its earliest, 10.5 s", "stage 1's latest, 10.6 s"]),
])
def test_each_bad_stage_field_is_refused_naming_its_stage_and_field(tmp_path, stage, field, words):
    data = copy.deepcopy(SHIPPED)
    data["reefing"]["stages"][1] = stage
    _refused(tmp_path, data, f"reefing.stages[1].{field}", *words)


def test_a_reefing_ratio_of_a_type_without_a_curve_is_refused_naming_the_type(tmp_path):
    data = copy.deepcopy(SHIPPED)
    data["reefing"]["stages"][0] = {"reefing_ratio": 0.1, "disreef_time_s": 10.0}
    _refused(tmp_path, data, "reefing.stages[0].reefing_ratio", "type 'ringsail'", "no reefing-ratio curve",
             "drag_area_ratio works for every type")


@pytest.fixture
def ringsail_as_flat_circular(monkeypatch):
    """The ringsail read through the cited flat circular curve (no type of the project has
    a curve of its own): the path of a type that has one."""
    monkeypatch.setattr(reefing_section, "drag_area_ratio",
                        lambda parachute_type, tau: drag_area_ratio("flat_circular", tau))


def test_a_reefing_ratio_is_drawn_through_the_types_curve(tmp_path, ringsail_as_flat_circular):
    data = _constant_reefed()
    data["reefing"]["stages"][0] = {"reefing_ratio": 0.15, "disreef_time_s": 10.0}
    data["sampling"]["n"] = 8
    cases = build_cases(_load(tmp_path, data))
    # Knacke's flat circular curve as digitised by Hoult: tau_r 0.15 -> 0.103 (a table point)
    assert np.all(cases["reefed_1_reefing_ratio"] == 0.15)
    np.testing.assert_allclose(cases["reefed_1_drag_area_ratio"], 0.103, rtol=1e-12)
    np.testing.assert_allclose(cases["reef_radius_1"], math.sqrt(0.103), rtol=1e-12)


@pytest.mark.parametrize("tau, words", [(0.62, ["drag-area ratio of 1", "below 1"]),
                                        (0.05, ["outside the curve's range"])])
def test_a_reefing_ratio_outside_a_reefed_stage_is_refused(tmp_path, ringsail_as_flat_circular, tau, words):
    data = copy.deepcopy(SHIPPED)
    data["reefing"]["stages"][0] = {"reefing_ratio": tau, "disreef_time_s": 10.0}
    _refused(tmp_path, data, "reefing.stages[0].reefing_ratio", *words)


@pytest.mark.parametrize("edit, field, words", [
    (lambda c: {**c, "fill_constants": [8.0, 8.0]}, "fill_constants", ["a list of 3 numbers"]),
    (lambda c: {**c, "overinflation": [1.1, 0.9, 1.0]}, "overinflation[1]", [">= 1"]),
    (lambda c: {**c, "opening_exponents": [0.0, 1.0, 1.0]}, "opening_exponents[0]", ["> 0"]),
    (lambda c: {**c, "overinflation_ramp_s": [0.5, True, 0.0]}, "overinflation_ramp_s[1]", ["finite number"]),
    (lambda c: {**c, "velocity_exponent": -1.0}, "velocity_exponent", [">= 0"]),
    (lambda c: {**c, "velocity_exponent": 10**400}, "velocity_exponent", [">= 0"]),
    (lambda c: {**c, "fill_constants": [8.0, float("nan"), 8.0]}, "fill_constants[1]", ["finite number"]),
    (lambda c: {**c, "fill": 1.0}, "fill", ["unknown field"]),
])
def test_a_bad_cross_check_is_refused_in_one_line(tmp_path, edit, field, words):
    data = copy.deepcopy(SHIPPED)
    data["reefing"]["cross_check"] = edit(data["reefing"]["cross_check"])
    _refused(tmp_path, data, f"reefing.cross_check.{field}", *words)


def test_a_dimensionless_experiment_cannot_be_reefed(tmp_path):
    data = yaml.safe_load((ROOT / "experiments" / "dgb_dimensionless_sweep.yaml").read_text())
    data["reefing"] = SHIPPED["reefing"]
    _refused(tmp_path, data, "reefing", "dimensional experiment", "R_p and V_0")


def test_a_reefing_field_cannot_be_correlated(tmp_path):
    data = copy.deepcopy(SHIPPED)
    data["correlations"] = [["reefing.stages[0].drag_area_ratio", "deployment.altitude_m", 0.5]]
    _refused(tmp_path, data, "correlations[0]: reefing.stages[0].drag_area_ratio", "unknown field")


# ---------------------------------------------------------------------------------------
# Sampling
# ---------------------------------------------------------------------------------------
def test_each_case_carries_the_kernels_inputs_computed_by_hand(tmp_path):
    data = _constant_reefed()
    data["sampling"]["n"] = 16
    cases = build_cases(_load(tmp_path, data))
    rp = 0.35 * 35.4  # the default R_p / D_0 [m]
    np.testing.assert_allclose(cases["rp_m"], rp, rtol=1e-15)
    np.testing.assert_allclose(cases["reef_radius_1"], math.sqrt(0.06), rtol=1e-15)
    np.testing.assert_allclose(cases["reef_radius_2"], math.sqrt(0.22), rtol=1e-15)
    np.testing.assert_allclose(cases["disreef_t_star_1"], 10.0 * 70.0 / rp, rtol=1e-14)  # 56.497...
    np.testing.assert_allclose(cases["disreef_t_star_2"], 16.0 * 70.0 / rp, rtol=1e-14)
    assert cases["reef_radius_3"].isna().all() and np.isinf(cases["disreef_t_star_3"]).all()
    assert not cases["reefed_1_skipped"].any()
    assert {"reefed_3_drag_area_ratio", "reefed_1_reefing_ratio"}.isdisjoint(cases.columns)


def test_dispersed_stage_times_convert_case_by_case(tmp_path):
    cases = build_cases(_load(tmp_path, SHIPPED), n=256)
    for i in (1, 2):
        drawn = cases[f"reefed_{i}_disreef_time_s"]
        expected = drawn * cases["velocity_m_s"] / (cases["rp_over_d0"] * cases["d0_m"])
        kept = ~cases[f"reefed_{i}_skipped"]
        np.testing.assert_allclose(cases[f"disreef_t_star_{i}"][kept], expected[kept], rtol=1e-14)
        given = SHIPPED["reefing"]["stages"][i - 1]["disreef_time_s"]
        assert drawn.between(given["low"], given["high"]).all()
        np.testing.assert_allclose(cases[f"reef_radius_{i}"], np.sqrt(cases[f"reefed_{i}_drag_area_ratio"]))
    assert cases["disreef_t_star_1"].lt(cases["disreef_t_star_2"]).all()


@pytest.mark.parametrize("method", ["monte_carlo", "sobol", "latin_hypercube"])
def test_the_skip_share_is_within_binomial_bounds_and_a_skip_takes_the_previous_release(tmp_path, method):
    data = copy.deepcopy(SHIPPED)
    data["reefing"]["stages"][0]["skip_probability"] = 0.3
    data["reefing"]["stages"][1]["skip_probability"] = 0.2
    data["sampling"].update(method=method, n=4096)
    cases = build_cases(_load(tmp_path, data))
    n = len(cases)
    for i, p in ((1, 0.3), (2, 0.2)):
        skipped = int(cases[f"reefed_{i}_skipped"].sum())
        low, high = stats.binom.ppf([0.0005, 0.9995], n, p)  # 99.9 % of draws fall inside
        assert low <= skipped <= high, (method, i, skipped)
    one, two = cases["reefed_1_skipped"], cases["reefed_2_skipped"]
    assert (cases["disreef_t_star_1"][one] == 0.0).all() and (cases["disreef_t_star_1"][~one] > 0).all()
    # stage 2 skipped: stage 1's release as written (0 where stage 1 was skipped too)
    np.testing.assert_array_equal(cases["disreef_t_star_2"][two], cases["disreef_t_star_1"][two])
    assert (cases["disreef_t_star_2"][~two] > cases["disreef_t_star_1"][~two]).all()
    assert (one & two).any()  # independent draws: both skipped in about 6 % of the cases
    # the drawn times are kept as drawn
    assert cases["reefed_1_disreef_time_s"][one].between(9.4, 10.6).all()


@pytest.mark.parametrize("method", ["monte_carlo", "sobol", "latin_hypercube"])
def test_the_unreefed_inputs_take_the_values_they_take_without_the_section(tmp_path, method):
    data = copy.deepcopy(SHIPPED)
    data["sampling"].update(method=method, n=512)
    unreefed = copy.deepcopy(data)
    del unreefed["reefing"]
    reefed_cases = build_cases(_load(tmp_path, data))
    plain = build_cases(load_experiment(_write(tmp_path, unreefed, "plain.yaml"), calibration_path=None,
                                        comparison_path=None, model_form_path=None))
    assert not [c for c in plain.columns if c.startswith(("reef", "disreef"))]
    for column in plain.columns:
        np.testing.assert_array_equal(reefed_cases[column].to_numpy(), plain[column].to_numpy(), err_msg=column)


def test_an_unreefed_design_is_the_plain_uniform_design(tmp_path):
    data = copy.deepcopy(SHIPPED)
    del data["reefing"]
    experiment = _load(tmp_path, data)
    for got, plain in zip(design_blocks(experiment), uniform_blocks(experiment.method, experiment.n,
                                                                    len(experiment.dispersed), experiment.seed)):
        np.testing.assert_array_equal(got, plain)


def test_the_reefed_cases_do_not_depend_on_threads_or_on_n(tmp_path):
    data = copy.deepcopy(SHIPPED)
    data["reefing"]["stages"][0]["skip_probability"] = 0.3
    data["sampling"].update(method="monte_carlo", n=300)
    experiment = _load(tmp_path, data)
    one, two = (list(case_tables(experiment, threads=t)) for t in (1, 2))
    for a, b in zip(one, two, strict=True):
        for column in a.column_names:  # NaN is no Arrow equal of itself: compared as numpy arrays
            np.testing.assert_array_equal(a.column(column).to_numpy(), b.column(column).to_numpy(), err_msg=column)
    first = build_cases(experiment, n=100)
    whole = build_cases(experiment)
    for column in first.columns:
        np.testing.assert_array_equal(first[column].to_numpy(), whole[column].to_numpy()[:100], err_msg=column)


def test_the_cases_file_carries_the_stage_columns_with_units_and_the_record(tmp_path):
    data = copy.deepcopy(SHIPPED)
    data["sampling"]["n"] = 64
    out = tmp_path / "out"
    run_sample(_write(tmp_path, data), out, calibration_path=None)
    schema = pq.read_schema(out / "cases.parquet")
    units = json.loads(schema.metadata[b"units"])
    assert all(units[name] == "1" for name in REEFING_INPUTS)
    assert units["reefed_1_disreef_time_s"] == "s" and units["reefed_2_drag_area_ratio"] == "1"
    record = json.loads((out / "experiment.json").read_text())
    assert record["reefing"]["stages"][1]["disreef_time_s"]["mu"] == 16.0


# ---------------------------------------------------------------------------------------
# t_max
# ---------------------------------------------------------------------------------------
def test_a_t_max_without_room_for_the_full_opening_is_refused_and_nothing_written(tmp_path):
    data = _constant_reefed()
    rp = 0.35 * 35.4
    last = 16.0 * 70.0 / rp  # t* of the last disreef (constant: its support's top)
    data["numerics"]["t_max"] = last + FULL_OPENING_ALLOWANCE_T_STAR - 1.0
    path = _write(tmp_path, data)
    out = tmp_path / "out"
    with pytest.raises(InputError) as info:
        run_sample(path, out, calibration_path=None)
    message = str(info.value)
    assert message.startswith(f"{path}: numerics.t_max: {data['numerics']['t_max']:g} leaves no room")
    assert f"{last:.6g}" in message and f"{last + FULL_OPENING_ALLOWANCE_T_STAR:.6g}" in message
    assert "reefing.stages[1].disreef_time_s" in message and "raise numerics.t_max" in message
    assert not out.exists()
    data["numerics"]["t_max"] = last + FULL_OPENING_ALLOWANCE_T_STAR + 1.0
    assert run_sample(_write(tmp_path, data), out, calibration_path=None)


def test_the_t_max_check_takes_the_top_of_the_last_disreefs_support(tmp_path):
    data = _constant_reefed()
    data["sampling"]["n"] = 4
    data["reefing"]["stages"][1]["disreef_time_s"] = {"dist": "uniform", "low": 15.0, "high": 30.0}
    rp = 0.35 * 35.4
    data["numerics"]["t_max"] = 30.0 * 70.0 / rp + FULL_OPENING_ALLOWANCE_T_STAR - 1.0
    with pytest.raises(InputError, match="up to 30 s"):  # whatever times the 4 cases drew
        build_cases(_load(tmp_path, data))
