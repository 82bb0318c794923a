"""Each setting, default and conversion has one home, and a change there reaches every
reader: the stages' settings in params.yaml, the Monte Carlo's mode and held phase read
by validate and sobol from ``simulate``, the default suspension lines L_s = D_0, the
nominal-area C_D0, and the one refusal of a missing upstream file."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.analysis.calibration import CalibrationSettings
from pipeline.analysis.comparison import CompareSettings
from pipeline.analysis.validation import ValidationSettings, run_validation
from pipeline.analysis.validation_outputs import validation_metrics
from pipeline.coefficients import (
    drag_coefficient,
    load_drag_table,
    nominal_area_drag_coefficient,
    projected_area_drag_coefficient,
)
from pipeline.errors import InputError, require_upstream
from pipeline.experiments import build_cases, validate_experiment
from pipeline.montecarlo import sobol as sobol_module
from pipeline.montecarlo.simulate import SimulationSettings, simulation_settings
from pipeline.params import required_settings, settings_from_params
from tests.fixtures_params import PARAMS, shipped

#: settings class -> its params.yaml section, and the keys that may be left out (their
#: default is no setting: the seed of the kept histories is the experiment's).
STAGE_SETTINGS = [
    (SimulationSettings, "simulate", {"seed"}),
    (ValidationSettings, "validation", set()),
    (CompareSettings, "compare", set()),
    (CalibrationSettings, "calibration", set()),
]


@pytest.mark.parametrize(("cls", "section", "optional"), STAGE_SETTINGS)
def test_params_yaml_is_the_one_home_of_every_stage_setting(cls, section, optional):
    fields = {f.name for f in dataclasses.fields(cls)}
    given = set(shipped(section))
    # no default in the code beside the value of params.yaml: every key it gives is required
    assert set(required_settings(cls)) == fields - optional
    assert given <= fields and fields - optional <= given
    # and a key left out is refused by name, never filled from a second home
    key = sorted(given)[0]
    with pytest.raises(InputError, match=rf"p\.yaml: {section}\.{key}: required parameter missing"):
        settings_from_params(cls, {k: v for k, v in shipped(section).items() if k != key}, section, "p.yaml")


def _params_file(tmp_path, **simulate):
    data = yaml.safe_load(PARAMS.read_text())
    data["simulate"].update(simulate)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_sobol_takes_the_mode_and_held_phase_of_simulate(tmp_path, monkeypatch):
    """A value changed in params.yaml's simulate section reaches sobol: no second copy."""
    seen = {}

    def capture(*args, mode, post_inflation, **kwargs):
        seen.update(mode=mode, post_inflation=post_inflation)
        return {}

    monkeypatch.setattr(sobol_module, "sobol_to_file", capture)
    params = _params_file(tmp_path, mode="paper", post_inflation=0.375)
    sobol_module.sobol_from_params("e.yaml", tmp_path / "s.json", params, calibration_path=None)
    assert seen == {"mode": "paper", "post_inflation": 0.375}
    assert simulation_settings(params).post_inflation == 0.375


@pytest.mark.parametrize(("key", "value"), [("mode", "stop"), ("post_inflation", -1.0)])
def test_validate_and_sobol_refuse_a_bad_simulate_setting_as_simulate_does(tmp_path, key, value):
    params = _params_file(tmp_path, **{key: value})
    message = rf"params\.yaml: simulate\.{key}: expected"
    with pytest.raises(InputError, match=message):
        simulation_settings(params)
    with pytest.raises(InputError, match=message):
        sobol_module.sobol_from_params("e.yaml", tmp_path / "s.json", params, calibration_path=None)
    with pytest.raises(InputError, match=message):  # before any other input is read
        run_validation(tmp_path / "t.parquet", None, None, None, params, tmp_path, tmp_path / "out",
                       tmp_path / "v.json")


def _experiment(d0):
    raw = {
        "name": "lines",
        "parachute": {"type": "disk_gap_band", "d0_m": d0, "mass_kg": 14.1},
        "forebody": {"mass_kg": 104.1},
        "deployment": {"altitude_m": 30000.0, "mach": 1.5},
        "coefficients": {"c_r_over_c_d": 0.8},
        "sampling": {"method": "monte_carlo", "n": 16, "seed": 3},
    }
    return validate_experiment(raw, "lines.yaml")


def test_the_default_lines_have_one_home_for_a_constant_and_a_dispersed_diameter(monkeypatch):
    """L_s = D_0 (the paper's) comes from one constant: changed there, it reaches both the
    constant diameter (filled at validation) and the dispersed one (filled per case)."""
    from pipeline.experiments import schema

    dispersed = {"dist": "uniform", "low": 11.0, "high": 13.0}
    for ratio in (1.0, 1.25):
        monkeypatch.setattr(schema, "PAPER_LINE_LENGTH_OVER_D0", ratio)
        constant = _experiment(12.0)
        assert constant.inputs["parachute.line_length_m"] == pytest.approx(ratio * 12.0, rel=1e-15)
        cases = build_cases(_experiment(dispersed))
        np.testing.assert_allclose(cases["line_length_m"], ratio * cases["d0_m"], rtol=1e-15)
        # x0 = (L_s + D_0 / 2) / R_p, R_p = 0.35 D_0 (Eq. 8): (ratio + 0.5) / 0.35 for every case
        np.testing.assert_allclose(cases["x0"], (ratio + 0.5) / 0.35, rtol=1e-12)
    monkeypatch.undo()
    # the record of a dispersed diameter names the rule (a constant one records the value)
    assert _experiment(dispersed).to_dict()["parachute"]["line_length_m"] == {"equal_to": "parachute.d0_m",
                                                                            "times": 1.0}


def test_the_nominal_area_drag_coefficient_is_the_tables_cd_nominal():
    """C_D0 on S_0 (the handbook's, the table's own cd_nominal column) from the one
    conversion, and the case-area C_D built on it: C_D pi R_p^2 = C_D0 S_0."""
    table = load_drag_table()
    for kind, rows in table.groupby("parachute_type"):
        mach = rows["mach"].to_numpy(float)
        c_d0 = nominal_area_drag_coefficient(drag_coefficient(kind, mach))
        np.testing.assert_allclose(c_d0, rows["cd_nominal"].to_numpy(float), rtol=1e-9)
        for rp_over_d0 in (0.3, 0.35, 0.42):
            case = projected_area_drag_coefficient(kind, mach, rp_over_d0)
            np.testing.assert_allclose(case * math.pi * rp_over_d0**2, c_d0 * math.pi / 4.0, rtol=1e-12)


def test_a_missing_upstream_file_is_refused_in_one_line_naming_its_stage(tmp_path):
    absent = tmp_path / "comparison.json"
    with pytest.raises(InputError, match=r"comparison\.json: not found \(written by the compare stage; "
                                         r"needed for x\.yaml\)$"):
        require_upstream(absent, "compare", "x.yaml")
    with pytest.raises(InputError, match=r"^no file given \(the one written by the calibrate stage\)$"):
        require_upstream(None, "calibrate")
    absent.write_text("{}")
    assert require_upstream(absent, "compare") == absent
    # the experiments follow it: a comparison file given and absent is refused, not flagged
    raw = {"name": "x", "parachute": {"type": "disk_gap_band", "d0_m": 12.0, "mass_kg": 14.1},
           "forebody": {"mass_kg": 104.1}, "deployment": {"altitude_m": 30000.0, "mach": 1.5},
           "coefficients": {"c_r_over_c_d": 0.8}}
    with pytest.raises(InputError, match=r"none\.json: not found \(written by the compare stage"):
        validate_experiment(raw, "x.yaml", comparison_path=tmp_path / "none.json")
    unchecked = validate_experiment(raw, "x.yaml", comparison_path=None)
    assert not unchecked.data_domain["found"] and "no comparison file given" in unchecked.data_domain["reason"]


def _validation_table(rows):
    base = {"source": "t", "reference": "", "parachute_type": "disk_gap_band", "air_data": "us1976",
            "prediction": "predicted", "nominal_time_s": math.nan, "inflation_time_s": math.nan,
            "p50_N": 1.0, "p0_135_time_s": math.nan, "p50_time_s": math.nan, "p99_865_time_s": math.nan,
            "n_cases": 8, "n_inflated": 8, "model_form_key": "", "log_ratio_nominal_time": math.nan,
            "time_below_p99_865": False, "width_time": math.nan}
    frame = pd.DataFrame([{**base, **row} for row in rows])
    with np.errstate(divide="ignore", invalid="ignore"):
        frame["log_ratio_nominal"] = np.log(frame["nominal_N"] / frame["peak_force_N"])
        frame["below_p99_865"] = frame["peak_force_N"] < frame["p99_865_N"]
        frame["width_force"] = frame["p99_865_N"] / frame["peak_force_N"]
    return frame


def test_validate_counts_a_test_the_model_fails_to_predict():
    # four tests, every scheme: two predicted (ratios ln 1.1 and ln 0.9), one whose nominal
    # case did not inflate (a failure of the model), one of a type without evidence (not run:
    # no prediction by rule, not a failure); the failed one's Monte Carlo inflated nothing
    tests = [
        {"row": 1, "peak_force_N": 100.0, "nominal_N": 110.0, "nominal_status": "inflated", "p99_865_N": 150.0},
        {"row": 2, "peak_force_N": 200.0, "nominal_N": 180.0, "nominal_status": "inflated", "p99_865_N": 190.0},
        {"row": 3, "peak_force_N": 300.0, "nominal_N": math.nan, "nominal_status": "non_finite_state",
         "p99_865_N": math.nan, "n_inflated": 0},
        {"row": 4, "peak_force_N": 400.0, "nominal_N": math.nan, "nominal_status": "not run: no evidence",
         "p99_865_N": math.nan, "prediction": "no prediction: insufficient evidence (no evidence)"},
    ]
    table = _validation_table([{**t, "scheme": s} for t in tests for s in ("reconstruction", "residual_factor")])
    metrics = validation_metrics(table, {})
    assert metrics["n"] == 4 and metrics["n_log_ratio"] == 2 and metrics["n_failures"] == 1
    assert metrics["nominal_failures"]["force"] == ["t row 3: nominal status non_finite_state"]
    assert metrics["mean_log_ratio"] == pytest.approx((math.log(1.1) + math.log(0.9)) / 2, rel=1e-12)
    assert "never dropped" in metrics["log_ratio_rule"]
    force = metrics["schemes"]["reconstruction"]["force"]
    # the failed Monte Carlo is predicted and measured but not covered; it has no width
    assert force["n"] == 3 and force["coverage"]["n_below_p99_865"] == 1
    assert force["coverage"]["above_p99_865"] == ["t row 2", "t row 3"]
    assert force["failed"] == ["t row 3: no finite P99.865 (no case inflated)"]
    assert force["width"]["max"] == pytest.approx(1.5) and force["width"]["min"] == pytest.approx(0.95)
    assert "not covered" in force["rule"]
    assert metrics["schemes"]["reconstruction"]["n_predicted"] == 3
