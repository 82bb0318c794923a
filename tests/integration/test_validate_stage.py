"""The ``validate`` stage through the command line: the model against the held-out tests.

The nominal prediction is checked against the model run here at groups computed from the
raw engineering values with the US 1976 atmosphere of ``fluids`` directly, at the test's
own type's C_R / C_D; the Monte Carlo's P99.865 is checked on synthetic tests whose
"measured" loads are drawn, here and independently of the stage, from the residual-factor
scheme's predictive distribution (the base experiment's coefficient dispersions, the
type's C_R / C_D and the model-form factor of model_form.json).
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from fluids.atmosphere import ATMOSPHERE_1976
from scipy import stats

from pipeline.cli import main
from pipeline.coefficients import projected_area_drag_coefficient
from pipeline.io import parquet_field_units
from pipeline.model import inflate
from tests.figures import assert_drawn
from tests.fixtures_model_form import MODEL_FORM_FIXTURE

ROOT = Path(__file__).resolve().parents[2]
RAW = ROOT / "data" / "raw"
PARAMS = ROOT / "params.yaml"
CALIBRATION = ROOT / "metrics" / "calibration.json"
COMPARISON = ROOT / "metrics" / "comparison.json"
EXPERIMENTS = ROOT / "experiments"
G = 9.80665  # standard gravity [m/s^2]
ENGINEERING_HEADER = ["row", "parachute_type", "d0_m", "parachute_mass_kg", "forebody_mass_kg", "altitude_m",
                      "mach", "density_kg_m3", "velocity_m_s", "density_factor", "rp_over_d0", "peak_force_N",
                      "inflation_time_s", "reference"]
SCHEMES = ("reconstruction", "residual_factor")


def run_ingest(raw: Path, params: Path, table: Path) -> None:
    assert main(["ingest", "--raw", str(raw), "--out", str(table), "--params", str(params)]) == 0


def validate_args(table: Path, params: Path, out: Path, metrics: Path, experiments: Path = EXPERIMENTS) -> list[str]:
    return ["validate", "--table", str(table), "--calibration", str(CALIBRATION), "--comparison", str(COMPARISON),
            "--model-form", str(MODEL_FORM_FIXTURE), "--params", str(params), "--experiments", str(experiments),
            "--out", str(out), "--metrics", str(metrics)]


def run_stage(root: Path, raw: Path, params: Path) -> tuple[pd.DataFrame, dict]:
    """Ingest ``raw`` and validate it into ``root``: the table and the metrics."""
    table = root / "table1.parquet"
    run_ingest(raw, params, table)
    assert main(validate_args(table, params, root / "validation", root / "validation.json")) == 0
    return pd.read_parquet(root / "validation" / "validation.parquet"), json.loads((root / "validation.json").read_text())


def params_with(tmp: Path, validate: list[str], **validation) -> Path:
    """The repository's params.yaml with other validate sources and validation settings."""
    params = yaml.safe_load(PARAMS.read_text())
    params["testdata"]["validate"] = validate
    params["validation"].update(validation)
    path = tmp / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


def raw_with(tmp: Path, files: dict[str, list[dict]]) -> Path:
    """A copy of data/raw with only Table 1 and the given engineering files in tests/."""
    raw = tmp / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("tests"))
    (raw / "tests").mkdir()
    for stem, rows in files.items():
        with open(raw / "tests" / f"{stem}.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=ENGINEERING_HEADER)
            writer.writeheader()
            for i, row in enumerate(rows, start=1):
                writer.writerow({"row": i, "parachute_type": "disk_gap_band", **row})
    return raw


def evidence(kind: str = "disk_gap_band") -> dict:
    return json.loads(MODEL_FORM_FIXTURE.read_text())["types"][kind]


def mach_table_ratio(kind: str = "disk_gap_band") -> float:
    """The type's own C_R / C_D under C_D(Mach) (model_form.json)."""
    return evidence(kind)["c_r_over_c_d"]["value"]


def expected_peak(d0, m_p, m_f, rho, v0, mach, rp_over_d0=0.35, c_d_factor=1.0, ratio=None, b_x=0.5, b_r=1.0,
                  r0=0.25, kind="disk_gap_band") -> tuple[float, str, float]:
    """The model's whole-history peak force [N] (continued mode), its status and its
    inflation time [s], at groups computed here."""
    rp = rp_over_d0 * d0
    air_mass = rho * 4.0 / 3.0 * math.pi * rp**3
    k_p, k_t = m_p / air_mass, (m_p + m_f) / air_mass
    c_d = float(projected_area_drag_coefficient(kind, mach, rp_over_d0)) * c_d_factor
    c_r = (mach_table_ratio(kind) if ratio is None else ratio) * c_d
    simulate = yaml.safe_load(PARAMS.read_text())["simulate"]  # validate runs the model as simulate does
    result = inflate(k_t, k_p, k_c=0.5 * k_p, c_d=c_d, c_r=c_r, b_x=b_x, b_r=b_r, froude=v0 / math.sqrt(G * rp),
                     x0=1.5 * d0 / rp, r0=r0, mode=simulate["mode"], post_inflation=simulate["post_inflation"])
    return result.fx_peak * 0.5 * rho * v0**2 * math.pi * rp**2, result.status, result.t_inflation * rp / v0


# ------------------------------------------------------------------ the shipped data


def shipped_rows() -> list[dict]:
    """Every raw row of the shipped sources of role validate (params.yaml), with its source."""
    rows = []
    for stem in yaml.safe_load(PARAMS.read_text())["testdata"]["validate"]:
        rows += [{"source": stem, **r} for r in pd.read_csv(RAW / "tests" / f"{stem}.csv").to_dict("records")]
    return rows


@pytest.fixture(scope="module")
def shipped(tmp_path_factory) -> tuple[Path, pd.DataFrame, dict]:
    root = tmp_path_factory.mktemp("validate")
    table, metrics = run_stage(root, RAW, PARAMS)
    return root, table, metrics


def test_the_stage_writes_its_three_outputs_with_units(shipped):
    root, table, metrics = shipped
    assert_drawn(root / "validation" / "validation.png")
    assert metrics["n"] == len(shipped_rows()) >= 3 and len(table) == 2 * metrics["n"]
    assert set(table["scheme"]) == set(SCHEMES)
    units = parquet_field_units(root / "validation" / "validation.parquet")
    assert set(units) == set(table.columns)
    assert units["peak_force_N"]["unit"] == units["nominal_N"]["unit"] == units["p99_865_N"]["unit"] == "N"
    assert units["inflation_time_s"]["unit"] == units["p99_865_time_s"]["unit"] == "s"
    settings = metrics["settings"]
    assert settings["base_experiment"] == "default"
    # the model runs as the Monte Carlo's: simulate's mode and held phase, read from there
    simulate = yaml.safe_load(PARAMS.read_text())["simulate"]
    assert (settings["mode"], settings["post_inflation"]) == (simulate["mode"], simulate["post_inflation"])
    forms = settings["model_form"]["disk_gap_band"]
    assert forms["reconstruction"]["scheme"] == "reconstruction" and forms["residual_factor"]["applied"] is True


def test_the_nominal_prediction_is_the_model_at_the_tests_own_groups(shipped):
    _, table, _ = shipped
    for raw in shipped_rows():
        assert raw["parachute_type"] == "disk_gap_band"  # expected_peak's drag table
        air = ATMOSPHERE_1976(float(raw["altitude_m"]))
        factor = raw.get("density_factor", math.nan)
        rho = air.rho * (1.0 if math.isnan(factor) else float(factor))
        v0 = float(raw["mach"]) * air.v_sonic
        expected, status, time = expected_peak(raw["d0_m"], raw["parachute_mass_kg"], raw["forebody_mass_kg"], rho,
                                               v0, float(raw["mach"]))
        assert status == "inflated"
        rows = table[(table["source"] == raw["source"]) & (table["row"] == raw["row"])]
        assert len(rows) == 2
        for row in rows.to_dict("records"):  # the same nominal under both schemes
            assert row["nominal_N"] == pytest.approx(expected, rel=1e-9)
            assert row["nominal_time_s"] == pytest.approx(time, rel=1e-9)
            assert row["peak_force_N"] == raw["peak_force_N"]
            assert row["log_ratio_nominal"] == pytest.approx(math.log(expected / raw["peak_force_N"]), rel=1e-9)
            measured_time = raw.get("inflation_time_s", math.nan)
            if not math.isnan(measured_time):
                assert row["log_ratio_nominal_time"] == pytest.approx(math.log(time / measured_time), rel=1e-9)
            else:
                assert math.isnan(row["inflation_time_s"])


def test_coverage_and_width_agree_with_the_table(shipped):
    _, table, metrics = shipped
    assert (table["p50_N"] <= table["p99_865_N"]).all()
    assert (table["p0_135_time_s"] <= table["p50_time_s"]).all() and (table["p50_time_s"] <= table["p99_865_time_s"]).all()
    assert (table["below_p99_865"] == (table["peak_force_N"] < table["p99_865_N"])).all()
    # a held-out test that repeats a calibrating one is shown in the table, counted nowhere
    counted = table[table["repeats_calibrating"] == ""]
    assert metrics["n_independent"] == len(counted) // len(SCHEMES) < metrics["n"]
    for scheme in SCHEMES:
        rows = counted[counted["scheme"] == scheme]
        entry = metrics["schemes"][scheme]
        for quantity, measured, upper in (("force", "peak_force_N", "p99_865_N"),
                                          ("time", "inflation_time_s", "p99_865_time_s")):
            given = rows[np.isfinite(rows[measured])]
            below = int((given[measured] < given[upper]).sum())
            assert entry[quantity]["n"] == len(given) and entry[quantity]["coverage"]["n_below_p99_865"] == below
            if not len(given):  # no independent test measured it: no figure, never a zero
                assert entry[quantity]["coverage"]["fraction_below_p99_865"] is None
                assert entry[quantity]["width"]["median"] is None
                continue
            assert entry[quantity]["coverage"]["fraction_below_p99_865"] == pytest.approx(below / len(given))
            assert entry[quantity]["width"]["median"] == pytest.approx(float(np.median(given[upper] / given[measured])))
    # each type's own tests, counted from the table
    assert set(metrics["by_type"]) == set(table["parachute_type"])
    for kind, block in metrics["by_type"].items():
        for scheme in SCHEMES:
            rows = counted[(counted["scheme"] == scheme) & (counted["parachute_type"] == kind)]
            given = rows[np.isfinite(rows["peak_force_N"])]
            force = block["schemes"][scheme]["force"]
            assert force["n"] == len(given)
            assert force["coverage"]["n_below_p99_865"] == int((given["peak_force_N"] < given["p99_865_N"]).sum())
    first = counted[counted["scheme"] == SCHEMES[0]]
    assert metrics["fraction_below_p99_865"] == pytest.approx(first["below_p99_865"].mean())
    assert metrics["mean_log_ratio"] == pytest.approx(first["log_ratio_nominal"].mean())
    assert metrics["std_log_ratio"] == pytest.approx(float(np.std(first["log_ratio_nominal"], ddof=1)))


# ------------------------------------------------- synthetic tests from the model itself


def scipy_distribution(spec) -> stats.rv_continuous:
    """A dispersion of an experiment file as a scipy distribution (the kinds default.yaml uses)."""
    kind = spec["dist"]
    if kind == "uniform":
        return stats.uniform(spec["low"], spec["high"] - spec["low"])
    if kind == "triangular":
        width = spec["high"] - spec["low"]
        return stats.triang((spec["mode"] - spec["low"]) / width, loc=spec["low"], scale=width)
    if kind == "truncated_normal":
        low, high = spec.get("low", -np.inf), spec.get("high", np.inf)
        mean, std = spec["mu"], spec["sigma"]
        return stats.truncnorm((low - mean) / std, (high - mean) / std, loc=mean, scale=std)
    raise AssertionError(f"no scipy form here for {kind}")


def predictive_draws(rng: np.random.Generator) -> dict[str, float]:
    """One draw of the base experiment's coefficients, the type's C_R / C_D and the force's
    model-form factor under the residual-factor scheme, from their documented
    distributions (experiments/README.md, model_form; model_form.json)."""
    base = yaml.safe_load((EXPERIMENTS / "default.yaml").read_text())
    draw = {name: float(scipy_distribution(spec).rvs(random_state=rng))
            for name, spec in base["coefficients"].items() if isinstance(spec, dict)}
    fit = evidence()["c_r_over_c_d"]
    lo, hi = fit["ci95"]
    draw["c_r_over_c_d"] = float(scipy_distribution(
        {"dist": "truncated_normal", "mu": fit["value"], "sigma": (hi - lo) / (2 * 1.959964), "low": 0.0}
    ).rvs(random_state=rng))
    force = evidence()["schemes"]["residual_factor"]["force"]
    t = stats.t(force["df"]).rvs(random_state=rng)
    draw["force_factor"] = math.exp(-force["bias_log"] + force["sigma_log"] * t)
    return draw


def synthetic_tests(n_tests: int, seed: int) -> list[dict]:
    """Engineering-unit DGB tests at varied conditions whose measured peak force is one
    opening drawn from the model's predictive distribution."""
    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < n_tests:
        d0 = float(rng.choice([9.144, 12.19, 16.2]))
        altitude, mach = float(rng.uniform(25e3, 45e3)), float(rng.uniform(1.2, 2.2))
        m_p, m_f = float(rng.uniform(10.0, 40.0)), float(rng.uniform(90.0, 900.0))
        air = ATMOSPHERE_1976(altitude)
        v0 = mach * air.v_sonic
        draw = predictive_draws(rng)
        force, status, _ = expected_peak(d0, m_p, m_f, air.rho, v0, mach, c_d_factor=draw["c_d_factor"],
                                      ratio=draw["c_r_over_c_d"], b_x=draw["b_x"], b_r=draw["b_r"], r0=draw["r0"])
        if status != "inflated":  # the stage's percentiles are over inflated cases
            continue
        rows.append({"d0_m": d0, "parachute_mass_kg": f"{m_p:.6g}", "forebody_mass_kg": f"{m_f:.6g}",
                     "altitude_m": f"{altitude:.6g}", "mach": f"{mach:.6g}",
                     "peak_force_N": f"{force * draw['force_factor']:.8g}",
                     "reference": "synthetic: one opening drawn from the model's predictive distribution"})
    return rows


@pytest.mark.slow
def test_loads_drawn_from_the_predictive_distribution_fall_below_its_p99_865(tmp_path):
    raw = raw_with(tmp_path, {"synthetic": synthetic_tests(20, seed=7)})
    table, metrics = run_stage(tmp_path, raw, params_with(tmp_path, ["synthetic"], n=512))
    assert metrics["n"] == 20
    rows = table[table["scheme"] == "residual_factor"]  # the scheme the loads were drawn from
    assert metrics["schemes"]["residual_factor"]["force"]["coverage"]["fraction_below_p99_865"] >= 0.9
    # the centre too: about half of the draws below the predicted median (binomial 20, 1/2)
    assert 4 <= int((rows["peak_force_N"] < rows["p50_N"]).sum()) <= 16
    assert metrics["std_log_ratio"] is not None
    assert (table["p50_N"] <= table["p99_865_N"]).all()


# ------------------------------------------------------------------- other cases


def test_a_test_on_another_planet_is_predicted_at_its_given_density_and_mach(tmp_path):
    # A Mars-like deployment: density and speed given, the Mach number from the test itself
    # (an illustration of the format, not a published test).
    planet = {"d0_m": 21.5, "parachute_mass_kg": 80.0, "forebody_mass_kg": 1000.0, "density_kg_m3": 0.0065,
              "velocity_m_s": 420.0, "mach": 1.75, "peak_force_N": 150000.0, "reference": "illustration"}
    raw = raw_with(tmp_path, {"planet": [planet]})
    table, metrics = run_stage(tmp_path, raw, params_with(tmp_path, ["planet"], n=256))
    expected, status, _ = expected_peak(21.5, 80.0, 1000.0, 0.0065, 420.0, 1.75)
    assert status == "inflated"
    row = table.iloc[0]
    assert row["air_data"] == "given_density"
    assert row["nominal_N"] == pytest.approx(expected, rel=1e-9)
    assert 0 < row["p50_N"] <= row["p99_865_N"]
    assert metrics["n"] == 1


def test_the_planet_cases_carry_the_given_density_and_mach(tmp_path):
    from pipeline.analysis.validation import ValidationSettings, cases_at, experiment_at, read_base

    paths = {"calibration": CALIBRATION, "comparison": COMPARISON, "model_form": MODEL_FORM_FIXTURE}
    test = {"source": "planet", "row": 1, "parachute_type": "disk_gap_band", "d0_m": 21.5, "rp_over_d0": 0.35,
            "parachute_mass_kg": 80.0, "forebody_mass_kg": 1000.0, "air_data": "given_density",
            "density_kg_m3": 0.0065, "velocity_m_s": 420.0, "mach": 1.75}
    base_path, base = read_base(EXPERIMENTS, "default")
    experiment = experiment_at(test, base_path, base, ValidationSettings.from_params({**yaml.safe_load(PARAMS.read_text())["validation"], "n": 64}), "residual_factor", paths)
    cases = cases_at(experiment, test)
    rp = 0.35 * 21.5
    assert np.allclose(cases["k_p"], 80.0 / (0.0065 * 4 / 3 * math.pi * rp**3), rtol=1e-12)
    assert np.allclose(cases["dynamic_pressure_Pa"], 0.5 * 0.0065 * 420.0**2, rtol=1e-12)
    table_c_d = float(projected_area_drag_coefficient("disk_gap_band", 1.75, 0.35))
    assert np.allclose(cases["c_d"], table_c_d * cases["c_d_factor"], rtol=1e-12)
    assert np.allclose(cases["c_r"], cases["c_r_over_c_d"] * cases["c_d"], rtol=1e-12)
    assert cases["altitude_m"].isna().all() and (cases["mach"] == 1.75).all()
    assert cases["c_d_factor"].std() > 0 and cases["model_form_force_factor"].std() > 0


def test_no_validate_rows_gives_n_zero(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("tests"))
    table, metrics = run_stage(tmp_path, raw, params_with(tmp_path, []))
    assert len(table) == 0 and metrics["n"] == 0
    assert metrics["mean_log_ratio"] is None and metrics["std_log_ratio"] is None
    assert metrics["fraction_below_p99_865"] is None
    assert metrics["schemes"]["reconstruction"]["force"]["n"] == 0
    assert (tmp_path / "validation" / "validation.png").is_file()


def test_several_files_and_types_each_predicted_by_its_own_type(tmp_path):
    dgb = {"d0_m": 10.0, "parachute_mass_kg": 12.3, "forebody_mass_kg": 90.7, "altitude_m": 38860, "mach": 1.56,
           "density_factor": 0.956, "peak_force_N": 17400.0, "inflation_time_s": 0.21, "reference": "illustration"}
    ringsail = {**dgb, "parachute_type": "ringsail", "d0_m": 16.6, "parachute_mass_kg": 30.0,
                "forebody_mass_kg": 180.0, "altitude_m": 39000, "mach": 1.4, "peak_force_N": 40000.0,
                "inflation_time_s": ""}  # no time measured: not evidence for the time
    hemisflo = {**dgb, "parachute_type": "hemisflo", "d0_m": 2.0, "parachute_mass_kg": 2.0}
    raw = raw_with(tmp_path, {"a_dgb": [dgb], "b_mixed": [ringsail, hemisflo]})
    table, metrics = run_stage(tmp_path, raw, params_with(tmp_path, ["a_dgb", "b_mixed"], n=64))
    assert metrics["n"] == 3 and len(table) == 6
    for scheme in SCHEMES:
        rows = table[table["scheme"] == scheme].set_index("parachute_type")
        assert "ringsail" in rows.loc["ringsail", "model_form_key"]  # its own type, not the base's DGB
        assert "disk_gap_band" in rows.loc["disk_gap_band", "model_form_key"]
        # the hemisflo test has no prediction (too few tests of its type): counted, not dropped
        assert rows.loc["hemisflo", "prediction"].startswith("no prediction: insufficient evidence (insufficient "
                                                             "test evidence for hemisflo")
        assert math.isnan(rows.loc["hemisflo", "p99_865_N"])
        entry = metrics["schemes"][scheme]
        assert entry["n_tests"] == 3 and entry["n_predicted"] == 2 and len(entry["no_prediction"]) == 1
        assert entry["force"]["n"] == 2 and entry["time"]["n"] == 1  # the ringsail test measured no time
    assert metrics["n_no_prediction"] == 1
    # the ringsail test's nominal is the model at ringsail's own C_R / C_D
    air = ATMOSPHERE_1976(39000.0)
    force, status, _ = expected_peak(16.6, 30.0, 180.0, air.rho * 0.956, 1.4 * air.v_sonic, 1.4, kind="ringsail")
    assert status == "inflated"
    assert table[table["parachute_type"] == "ringsail"]["nominal_N"].iloc[0] == pytest.approx(force, rel=1e-9)


# ------------------------------------------------------------------------- refusals


def refusal(capsys, args: list[str]) -> str:
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    return lines[0]


def test_an_unknown_base_experiment_is_refused(tmp_path, capsys):
    params = params_with(tmp_path, yaml.safe_load(PARAMS.read_text())["testdata"]["validate"],
                         base_experiment="nonesuch")
    run_ingest(RAW, params, tmp_path / "table1.parquet")
    line = refusal(capsys, validate_args(tmp_path / "table1.parquet", params, tmp_path / "out", tmp_path / "m.json"))
    assert "validation.base_experiment" in line and "nonesuch" in line
    assert not (tmp_path / "out").exists() and not (tmp_path / "m.json").exists()


def test_a_validate_row_without_a_measured_load_is_refused(tmp_path, capsys):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("tests"))
    (raw / "tests").mkdir()
    (raw / "tests" / "tunnel.csv").write_text(
        "parachute_type,d0_m,altitude_km,mach,k_t,k_p,t_inflation,fx_max,reference\n"
        "hemisflo,1.0,,2.5,inf,30,60,,tunnel run 4\n")
    params = params_with(tmp_path, ["tunnel"])
    run_ingest(raw, params, tmp_path / "table1.parquet")
    line = refusal(capsys, validate_args(tmp_path / "table1.parquet", params, tmp_path / "out", tmp_path / "m.json"))
    assert "peak_force_N" in line and "'tunnel' row 1" in line


def test_a_given_density_without_a_mach_number_is_refused(tmp_path, capsys):
    row = {"d0_m": 16.0, "parachute_mass_kg": 40.0, "forebody_mass_kg": 900.0, "density_kg_m3": 0.006,
           "velocity_m_s": 420.0, "peak_force_N": 60000.0, "reference": "illustration"}
    raw = raw_with(tmp_path, {"planet": [row]})
    params = params_with(tmp_path, ["planet"])
    run_ingest(raw, params, tmp_path / "table1.parquet")
    line = refusal(capsys, validate_args(tmp_path / "table1.parquet", params, tmp_path / "out", tmp_path / "m.json"))
    assert "mach" in line and "'planet' row 1" in line
