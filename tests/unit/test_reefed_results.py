"""The reefed stages through the simulation: their case inputs read into the model's
columns, their results in newtons, seconds and m/s against hand calculations, and the
unreefed results' units unchanged."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import InputError
from pipeline.experiments import load_experiment
from pipeline.experiments.sampling import run_sample
from pipeline.model import api as model_api
from pipeline.model.inputs import REEFED_RESULT_COLUMNS, REEFING_INPUTS
from pipeline.montecarlo.evaluate import model_columns
from pipeline.montecarlo.sobol import sobol_from_params
from pipeline.montecarlo.store import (
    REEFED_RESULT_UNITS,
    RESULT_UNITS,
    read_case_columns,
    result_units,
)
from pipeline.physics.dimensional import (
    REEFED_DIMENSIONAL_RESULTS,
    dimensional_columns,
    reefed_dimensional_columns,
)
from tests.unit.test_experiment_reefing import ROOT

# R_p = 10 m, V0 = 50 m/s, q0 = 1000 Pa: one t* is 0.2 s, S_p = 100 pi m^2, f_x = 1 is
# 100 pi kN, and a radial force f_r gives the hoop tension f_r q0 S_p / (2 pi) = 50 kN x f_r.
CASES = pd.DataFrame({"rp_m": [10.0, 10.0], "velocity_m_s": [50.0, 50.0],
                      "dynamic_pressure_Pa": [1000.0, 1000.0], "sp_m2": [100.0 * math.pi] * 2})


def _stage(i: int, **values: list[float]) -> dict[str, list[float]]:
    return {f"reefed_{i}_{name}": value for name, value in values.items()}


RESULTS = pd.DataFrame({
    "status": ["inflated", "inflated"], "t_inflation": [120.0, 80.0], "fx_max": [0.4, 0.5],
    "t_fx_max": [2.0, 3.0],
    **_stage(1, status=["reached", "skipped"], t_start=[0.0, 0.0], t_reached=[5.0, np.nan],
             t_disreef=[50.0, np.nan], fx_peak=[0.02, np.nan], t_fx_peak=[4.0, np.nan],
             velocity_ratio_at_disreef=[0.6, np.nan], line_force_peak=[0.004, np.nan],
             t_line_force_peak=[6.0, np.nan]),
    **_stage(2, status=["reached", "reached"], t_start=[50.0, 0.0], t_reached=[57.5, 9.0],
             t_disreef=[90.0, 60.0], fx_peak=[0.1, 0.3], t_fx_peak=[55.0, 8.0],
             velocity_ratio_at_disreef=[0.3, 0.4], line_force_peak=[0.01, 0.02],
             t_line_force_peak=[58.0, 10.0]),
    "full_t_start": [90.0, 60.0], "full_fx_peak": [0.25, 0.35], "full_t_fx_peak": [100.0, 70.0],
    "peak_stage": ["full", "full"],
})


def test_the_stages_results_convert_as_computed_by_hand():
    out = reefed_dimensional_columns(RESULTS, CASES)
    assert list(out) == [name for name in REEFED_DIMENSIONAL_RESULTS
                         if not name.startswith("reefed_3_")]  # no stage 3 columns: none made
    force = 1000.0 * 100.0 * math.pi  # q0 S_p [N]
    np.testing.assert_allclose(out["reefed_1_peak_force_N"], [0.02 * force, np.nan])
    np.testing.assert_allclose(out["reefed_1_time_of_peak_s"], [0.8, np.nan])
    np.testing.assert_allclose(out["reefed_1_inflation_time_s"], [1.0, np.nan])
    np.testing.assert_allclose(out["reefed_1_velocity_at_disreef_m_s"], [30.0, np.nan])
    np.testing.assert_allclose(out["reefed_1_line_tension_N"], [200.0, np.nan])  # 50 kN x 0.004
    np.testing.assert_allclose(out["reefed_2_peak_force_N"], [0.1 * force, 0.3 * force])
    np.testing.assert_allclose(out["reefed_2_time_of_peak_s"], [11.0, 1.6])
    np.testing.assert_allclose(out["reefed_2_inflation_time_s"], [1.5, 1.8])
    np.testing.assert_allclose(out["reefed_2_velocity_at_disreef_m_s"], [15.0, 20.0])
    np.testing.assert_allclose(out["reefed_2_line_tension_N"], [500.0, 1000.0])
    np.testing.assert_allclose(out["full_peak_force_N"], [0.25 * force, 0.35 * force])
    np.testing.assert_allclose(out["full_time_of_peak_s"], [20.0, 14.0])
    np.testing.assert_allclose(out["full_inflation_time_s"], [6.0, 4.0])  # (120 - 90) and (80 - 60) t*


def test_the_stage_columns_follow_the_unreefed_ones_and_only_where_the_kernel_gave_them():
    out = dimensional_columns(RESULTS, CASES)
    assert list(out)[:8] == ["inflation_time_s", "peak_force_N", "time_of_peak_s", "peak_force_inflation_N",
                             "time_of_peak_inflation_s", "force_at_inflation_N", "inflation_distance_m",
                             "velocity_at_inflation_m_s"]
    assert "reefed_2_line_tension_N" in out
    plain = RESULTS[["status", "t_inflation", "fx_max", "t_fx_max"]]
    assert not [c for c in dimensional_columns(plain, CASES) if c.startswith(("reefed_", "full_"))]
    only_full = RESULTS[["status", "t_inflation", "fx_max", "t_fx_max", "full_t_start", "full_fx_peak",
                         "full_t_fx_peak"]]
    assert list(reefed_dimensional_columns(only_full, CASES)) == ["full_peak_force_N", "full_time_of_peak_s",
                                                                  "full_inflation_time_s"]


def test_an_unreefed_part_keeps_its_units_and_a_reefed_one_adds_only_its_own():
    assert result_units(RESULT_UNITS) == RESULT_UNITS
    assert not set(RESULT_UNITS) & set(REEFED_RESULT_UNITS)
    reefed = result_units([*RESULT_UNITS, "reefed_1_fx_peak", "reefed_1_line_tension_N", "full_fx_peak"])
    assert list(reefed)[len(RESULT_UNITS):] == ["reefed_1_fx_peak", "full_fx_peak", "reefed_1_line_tension_N"]
    assert reefed["reefed_1_line_tension_N"] == "N" and reefed["reefed_1_fx_peak"] == "1"
    assert set(REEFED_RESULT_UNITS) == {*REEFED_RESULT_COLUMNS, *REEFED_DIMENSIONAL_RESULTS}


@pytest.fixture(scope="module")
def reefed_cases(tmp_path_factory):
    out = tmp_path_factory.mktemp("reefed")
    run_sample(ROOT / "experiments" / "ringsail_reefed.yaml", out, calibration_path=None, n=64)
    return out / "cases.parquet"


def test_the_simulation_reads_the_stage_inputs_into_the_models_columns(reefed_cases):
    rows = np.arange(10, 40)
    cases = read_case_columns(reefed_cases, rows)
    frame = pd.read_parquet(reefed_cases).iloc[rows]
    columns = model_columns(cases)
    for name in REEFING_INPUTS:
        np.testing.assert_array_equal(columns[name], frame[name].to_numpy(), err_msg=name)
    assert not [c for c in model_columns(frame.drop(columns=list(REEFING_INPUTS))) if c in REEFING_INPUTS]


def test_the_reefed_cases_reach_the_kernels_parameter_matrix(reefed_cases):
    columns = model_columns(read_case_columns(reefed_cases, np.arange(4)))
    try:
        params = model_api.batch_parameters(columns)
    except InputError as exc:
        if "reef_radius_1" not in str(exc):
            raise
        pytest.skip("the kernel's reefed phase is not in pipeline.model yet: it refuses the stage columns")
    assert params.shape[0] == 4


def test_the_sobol_stage_writes_no_indices_for_a_reefed_experiment(tmp_path):
    out = tmp_path / "sobol.json"
    lines: list[str] = []
    result = sobol_from_params(ROOT / "experiments" / "ringsail_reefed.yaml", out, ROOT / "params.yaml",
                               calibration_path=None, model_form_path=None, log=lines.append)
    written = json.loads(out.read_text())
    assert written == result and written["enabled"] is False
    assert "reefing" in written["reason"] and "Saltelli" in written["reason"]
    assert len(lines) == 1


def test_the_shipped_reefed_experiment_is_small_enough_and_a_power_of_two():
    experiment = load_experiment(ROOT / "experiments" / "ringsail_reefed.yaml", calibration_path=None,
                                 comparison_path=None, model_form_path=None)
    assert experiment.n == 2**14 and experiment.method == "sobol"
    assert [s.skip_probability for s in experiment.reefing.stages] == [0.05, 0.0]


@pytest.mark.parametrize("reefed", [True, False])
def test_the_kernels_stage_columns_are_kept_only_for_a_reefed_experiments_cases(monkeypatch, reefed):
    """A kernel that computes the stage columns for every case (no stage: status "none")
    leaves an unreefed experiment's results as they were; a reefed one's get them and
    their forms in units."""
    from pipeline.model.labels import Labels
    from pipeline.montecarlo import evaluate

    kernel = {name: RESULTS[name].to_numpy() for name in RESULTS if name not in ("status", "peak_stage")}
    kernel["status"] = Labels(np.zeros(2, dtype=np.int64), ("inflated",))
    kernel["peak_stage"] = Labels(np.zeros(2, dtype=np.int64), ("full",))
    for name in ("fx_peak", "t_fx_peak", "fx_at_inflation", "x_f_at_inflation", "velocity_ratio_at_inflation"):
        kernel[name] = np.ones(2)
    monkeypatch.setattr(evaluate.model_api, "result_label_columns", lambda out, status: dict(kernel))
    monkeypatch.setattr(evaluate, "status_reasons", lambda params, status, out: np.array(["", ""], dtype=object))
    cases = {"case_id": np.arange(2), **{c: CASES[c].to_numpy() for c in CASES},
             "d0_m": np.full(2, 40.0), "c_d_table": np.full(2, 0.8), "forebody_mass_kg": np.full(2, 1000.0)}
    if reefed:
        cases.update({name: np.full(2, 0.3 if name.startswith("reef_") else 50.0) for name in REEFING_INPUTS})
    columns = evaluate.case_result_labels(cases, np.empty((2, 0)), np.zeros(2, dtype=np.int64), params=np.empty((2, 0)))
    stage_columns = [c for c in columns if c in REEFED_RESULT_COLUMNS or c in REEFED_DIMENSIONAL_RESULTS]
    if reefed:
        assert "reefed_2_line_tension_N" in stage_columns and "full_fx_peak" in stage_columns
        np.testing.assert_allclose(columns["reefed_2_line_tension_N"], [500.0, 1000.0])
    else:
        assert stage_columns == []
