"""One opening in engineering units (``pipeline.opening_load``, ``python -m pipeline case``):
the same cases sampled and simulated by the stages give the same model-only load and time;
the engineering figures against their definitions and a textbook atmosphere; the
coefficients from the evidence file; the refusals."""

import inspect
import json
import math
from pathlib import Path

import pandas as pd
import pytest
import yaml

import pipeline
from pipeline.cli import main
from pipeline.errors import InputError
from pipeline.montecarlo import opening

ROOT = Path(__file__).resolve().parents[2]
EVIDENCE = ROOT / "metrics" / "model_form.json"
G0 = 9.80665  # standard gravity [m/s^2] (CGPM 1901)

EXPERIMENT = """
name: case_check
parachute:
  type: ringsail
  d0_m: 10.0
  mass_kg: {dist: uniform, low: 8.0, high: 16.0}
  line_length_m: 11.0
forebody:
  mass_kg: {dist: uniform, low: 300.0, high: 900.0}
deployment:
  altitude_m: {dist: uniform, low: 1000.0, high: 6000.0}
  velocity_m_s: {dist: uniform, low: 50.0, high: 90.0}
  trajectory_angle_deg: {dist: uniform, low: 0.0, high: 45.0}
  density_factor: 1.05
coefficients:
  c_d_factor: 0.9
  c_r_over_c_d: {dist: uniform, low: 0.6, high: 0.9}
  b_x: {dist: uniform, low: 0.3, high: 0.8}
  b_r: 1.2
  r0: 0.2
sampling: {method: monte_carlo, n: 4, seed: 7}
"""

CASE = dict(parachute_type="ringsail", d0_m=10.0, parachute_mass_kg=12.0, payload_mass_kg=600.0,
            altitude_m=3000.0, velocity_m_s=70.0)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """Four dispersed cases through the sample and simulate stages."""
    tmp = tmp_path_factory.mktemp("case")
    experiment = tmp / "case_check.yaml"
    experiment.write_text(EXPERIMENT)
    params = tmp / "params.yaml"
    # the shipped simulate settings (the continued mode), with small bands and few histories
    simulate = yaml.safe_load((ROOT / "params.yaml").read_text())["simulate"]
    simulate.update(band_points=21, band_points_normalized=11, band_bins=50, n_highest=1, n_random=1,
                    history_points=11)
    params.write_text(yaml.safe_dump({"simulate": simulate}))
    out = tmp / "out"
    assert main(["sample", "--experiment", str(experiment), "--out", str(out),
                 "--calibration", str(tmp / "none.json"),
                 "--comparison", str(ROOT / "metrics" / "comparison.json")]) == 0
    assert main(["simulate", "--out", str(out), "--params", str(params)]) == 0
    cases = pd.read_parquet(out / "cases.parquet")
    results = pd.read_parquet(out / "results")
    return cases.merge(results, on="case_id")


def test_opening_load_agrees_with_sample_and_simulate_case_by_case(simulated):
    assert (simulated["status"] == "inflated").all()
    for _, row in simulated.iterrows():
        result = pipeline.opening_load(
            parachute_type="ringsail", d0_m=row["d0_m"], parachute_mass_kg=row["parachute_mass_kg"],
            payload_mass_kg=row["forebody_mass_kg"], altitude_m=row["altitude_m"],
            velocity_m_s=row["velocity_m_s"], trajectory_angle_deg=row["trajectory_angle_deg"],
            density_factor=1.05, line_length_m=11.0,
            coefficients={"c_r_over_c_d": row["c_r_over_c_d"], "b_x": row["b_x"], "b_r": 1.2, "r0": 0.2,
                          "c_d_factor": 0.9})
        assert result.status == "inflated"
        assert result.peak_force_N == pytest.approx(row["peak_force_model_N"], rel=1e-12)
        assert result.inflation_time_s == pytest.approx(row["inflation_time_model_s"], rel=1e-12)
        assert result.payload_load_factor == pytest.approx(row["payload_load_factor_model"], rel=1e-12)
        assert result.opening_load_factor == pytest.approx(row["opening_load_factor_model"], rel=1e-12)


def test_figures_against_their_definitions_and_the_standard_atmosphere():
    result = pipeline.opening_load(**CASE, coefficients={"c_r_over_c_d": 0.65})
    assert result.status == "inflated" and result.status_reason == ""
    # US 1976 at 3 km: rho = 0.90925 kg/m^3 (NOAA-S/T 76-1562, Table I), a = 328.58 m/s
    q0 = 0.5 * 0.90925 * 70.0**2
    assert result.dynamic_pressure_Pa == pytest.approx(q0, rel=1e-4)
    assert result.mach == pytest.approx(70.0 / 328.58, rel=1e-4)
    assert result.payload_load_factor == pytest.approx(result.peak_force_N / (600.0 * G0), rel=1e-12)
    assert result.fill_constant == pytest.approx(result.inflation_time_s * 70.0 / 10.0, rel=1e-12)
    # steady drag C_D q0 S_p = C_D0 q0 S_0 (the C_D on S_p keeps the nominal-area drag), and
    # C_x its ratio to the peak
    assert result.steady_drag_N == pytest.approx(result.peak_force_N / result.opening_load_factor, rel=1e-9)
    history = result.history
    assert {"time_s", "force_N", "r_c", "velocity_m_s", "distance_m", "phase"} <= set(history.columns)
    # the history's largest force is the peak, to the grid's resolution; it starts at V0
    assert 0.98 * result.peak_force_N <= history["force_N"].max() <= result.peak_force_N * (1 + 1e-9)
    assert history["velocity_m_s"].iloc[0] == pytest.approx(70.0)
    assert history["r_c"].iloc[0] == pytest.approx(0.25)
    # full inflation at inflation_time_s: r_c reaches 1 there and is held after
    assert history.loc[history["time_s"] > result.inflation_time_s * 1.001, "r_c"].min() == pytest.approx(1.0)


def test_the_paper_mode_stops_at_full_inflation_with_the_same_opening():
    continued = pipeline.opening_load(**CASE, coefficients={"c_r_over_c_d": 0.65})
    paper = pipeline.opening_load(**CASE, coefficients={"c_r_over_c_d": 0.65}, mode="paper")
    assert paper.inflation_time_s == pytest.approx(continued.inflation_time_s, rel=1e-12)
    assert paper.history["time_s"].max() == pytest.approx(paper.inflation_time_s, rel=1e-9)
    assert paper.peak_force_N <= continued.peak_force_N * (1 + 1e-12)
    assert inspect.signature(opening.opening_load).parameters["mode"].default == "continued"


def test_coefficients_from_the_evidence_are_the_types_central_reconstruction():
    node = json.loads(EVIDENCE.read_text())["types"]["ringsail"]["schemes"]["reconstruction"]
    result = pipeline.opening_load(**CASE, evidence=EVIDENCE)
    assert result.coefficients["c_r_over_c_d"] == pytest.approx(math.exp(node["location"][0]), rel=1e-12)
    for name in ("c_d_factor", "b_x", "b_r", "r0", "rp_over_d0"):
        assert result.coefficients[name] == node["held"][name]
    # an explicit coefficient overrides the evidence's, the others stay
    mixed = pipeline.opening_load(**CASE, evidence=EVIDENCE, coefficients={"b_x": 0.8})
    assert mixed.coefficients["b_x"] == 0.8
    assert mixed.coefficients["c_r_over_c_d"] == result.coefficients["c_r_over_c_d"]


def test_without_coefficients_or_evidence_it_refuses_naming_both(capsys):
    with pytest.raises(InputError, match="coefficients.*evidence"):
        pipeline.opening_load(**CASE)
    with pytest.raises(InputError, match="c_r_over_c_d"):
        pipeline.opening_load(**CASE, coefficients={"b_x": 0.5})
    with pytest.raises(InputError, match="did you mean 'c_r_over_c_d'"):
        pipeline.opening_load(**CASE, coefficients={"C_R_over_C_D": 0.7})
    with pytest.raises(InputError, match="d0_m"):
        pipeline.opening_load(**{**CASE, "d0_m": -1.0}, coefficients={"c_r_over_c_d": 0.7})
    args = ["case", "--type", "ringsail", "--d0-m", "10", "--parachute-mass-kg", "12", "--payload-mass-kg", "600",
            "--altitude-m", "3000", "--velocity-m-s", "70"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--evidence" in err and "--c-r-over-c-d" in err


def test_a_canopy_that_cannot_open_keeps_its_status_and_reason():
    result = pipeline.opening_load(**CASE, coefficients={"c_r_over_c_d": 0.45})
    assert result.status == "collapsed"
    assert "c_r_over_c_d" in result.status_reason and "opening limit" in result.status_reason


def test_the_command_prints_the_figures_and_writes_the_history_and_the_figure(tmp_path, capsys):
    csv, png = tmp_path / "history.csv", tmp_path / "case.png"
    args = ["case", "--type", "ringsail", "--d0-m", "10", "--parachute-mass-kg", "12", "--payload-mass-kg", "600",
            "--altitude-m", "3000", "--velocity-m-s", "70", "--evidence", str(EVIDENCE),
            "--history-csv", str(csv), "--plot", str(png)]
    assert main(args) == 0
    out = capsys.readouterr().out
    for label in ("peak force", "payload load", "inflation time", "C_x", "fill constant", "steady drag",
                  "one deterministic opening", "model-form"):
        assert label in out
    history = pd.read_csv(csv)
    assert len(history) == 201 and "force_N" in history.columns
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
