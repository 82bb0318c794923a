"""Test files in engineering units: conversion to the model's groups against hand
formulas (the US 1976 state read from fluids directly), the refusals, the roles."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import pytest
from fluids.atmosphere import ATMOSPHERE_1976

from pipeline.errors import InputError
from pipeline.testdata import SourceRoles, ingest, read_roles, read_test_data

REPO = Path(__file__).resolve().parents[2]
RAW = REPO / "data" / "raw"

HEADER = ("parachute_type,d0_m,parachute_mass_kg,forebody_mass_kg,altitude_m,mach,velocity_m_s,"
          "density_kg_m3,density_factor,rp_over_d0,peak_force_N,inflation_time_s,dynamic_pressure_Pa,reference")
COLUMNS = HEADER.split(",")
GOOD = {
    "parachute_type": "disk_gap_band", "d0_m": "12.0", "parachute_mass_kg": "15", "forebody_mass_kg": "200",
    "altitude_m": "40000", "mach": "1.8", "velocity_m_s": "", "density_kg_m3": "", "density_factor": "",
    "rp_over_d0": "", "peak_force_N": "30000", "inflation_time_s": "0.4", "dynamic_pressure_Pa": "",
    "reference": "flight 7",
}


def line(**changes: str) -> str:
    cells = {**GOOD, **changes}
    return ",".join(cells[c] for c in COLUMNS)


def write(tmp_path: Path, *lines: str, header: str = HEADER, name: str = "flights.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join([header, *lines]) + "\n", encoding="utf-8")
    return path


def refused(path: Path) -> str:
    with pytest.raises(InputError) as info:
        read_test_data(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def hand_groups(rho, v0, d0, m_p, m_f, force, time, rp_over_d0=0.35):
    """The paper's groups written out: k = 3 m / (4 rho pi R_p^3), q0 = rho V0^2 / 2,
    S_p = pi R_p^2, t_i* = t V0 / R_p, f_x0 = F / (q0 S_p)."""
    rp = rp_over_d0 * d0
    q0 = 0.5 * rho * v0**2
    k_p = 3.0 * m_p / (4.0 * rho * math.pi * rp**3)
    k_f = 3.0 * m_f / (4.0 * rho * math.pi * rp**3)
    return {"k_p": k_p, "k_t": k_f + k_p, "t_inflation": time * v0 / rp,
            "fx_max": force / (q0 * math.pi * rp**2), "dynamic_pressure_Pa": q0, "rp_m": rp,
            "sp_m2": math.pi * rp**2}


def assert_groups(row, expected):
    for key, value in expected.items():
        assert row[key] == pytest.approx(value, rel=1e-12), key


# --- conversion ------------------------------------------------------------------------

def test_altitude_and_mach_against_hand_formulas(tmp_path):
    frame = read_test_data(write(tmp_path, line()))
    row = frame.iloc[0]
    state = ATMOSPHERE_1976(40000.0)
    v0 = 1.8 * state.v_sonic
    assert_groups(row, hand_groups(state.rho, v0, 12.0, 15.0, 200.0, 30000.0, 0.4))
    assert row["density_kg_m3"] == pytest.approx(state.rho, rel=1e-12)
    assert row["velocity_m_s"] == pytest.approx(v0, rel=1e-12)
    assert row["sound_speed_m_s"] == pytest.approx(state.v_sonic, rel=1e-12)
    assert (row["units_basis"], row["air_data"], row["mach"], row["altitude_m"]) == (
        "engineering", "us1976", 1.8, 40000.0)
    assert row["rp_over_d0"] == 0.35 and math.isnan(row["dynamic_pressure_reported_Pa"])


def test_velocity_density_factor_and_rp_over_d0(tmp_path):
    frame = read_test_data(write(tmp_path, line(mach="", velocity_m_s="520", density_factor="0.9",
                                                rp_over_d0="0.3", inflation_time_s="")))
    row = frame.iloc[0]
    state = ATMOSPHERE_1976(40000.0)
    expected = hand_groups(0.9 * state.rho, 520.0, 12.0, 15.0, 200.0, 30000.0, math.nan, rp_over_d0=0.3)
    expected.pop("t_inflation")
    assert_groups(row, expected)
    assert row["mach"] == pytest.approx(520.0 / state.v_sonic, rel=1e-12)
    assert math.isnan(row["t_inflation"]) and math.isnan(row["inflation_time_s"])


def test_planet_case_uses_the_given_density_and_no_atmosphere(tmp_path):
    # A Mars-like deployment: the density and speed are given, no altitude.
    frame = read_test_data(write(tmp_path, line(altitude_m="", mach="", density_kg_m3="0.0062",
                                                velocity_m_s="410"),
                                 line(altitude_m="", mach="1.7", density_kg_m3="0.0055", velocity_m_s="400",
                                      peak_force_N="28000")))
    first, second = frame.iloc[0], frame.iloc[1]
    assert_groups(first, hand_groups(0.0062, 410.0, 12.0, 15.0, 200.0, 30000.0, 0.4))
    assert_groups(second, hand_groups(0.0055, 400.0, 12.0, 15.0, 200.0, 28000.0, 0.4))
    assert first["air_data"] == "given_density"
    assert math.isnan(first["mach"]) and second["mach"] == 1.7
    assert math.isnan(first["sound_speed_m_s"]) and math.isnan(first["altitude_m"])


def test_infinite_forebody_mass_is_a_wind_tunnel_test(tmp_path):
    frame = read_test_data(write(tmp_path, line(forebody_mass_kg="inf")))
    assert frame["k_t"].iloc[0] == math.inf and math.isfinite(frame["k_p"].iloc[0])


# --- the dynamic pressure check --------------------------------------------------------

def q0_at(altitude_m: float, mach: float) -> float:
    state = ATMOSPHERE_1976(altitude_m)
    return 0.5 * state.rho * (mach * state.v_sonic) ** 2


def test_reported_dynamic_pressure_within_2_percent_is_kept(tmp_path):
    reported = 1.019 * q0_at(40000.0, 1.8)
    frame = read_test_data(write(tmp_path, line(dynamic_pressure_Pa=f"{reported:.6f}")))
    assert frame["dynamic_pressure_reported_Pa"].iloc[0] == pytest.approx(reported)
    assert frame["dynamic_pressure_Pa"].iloc[0] == pytest.approx(q0_at(40000.0, 1.8), rel=1e-12)


@pytest.mark.parametrize("factor", [1.021, 0.979])
def test_reported_dynamic_pressure_off_by_more_than_2_percent_is_refused(tmp_path, factor):
    reported = factor * q0_at(40000.0, 1.8)
    message = refused(write(tmp_path, line(), line(dynamic_pressure_Pa=f"{reported:.6f}", peak_force_N="1")))
    assert "data row 2" in message and "'dynamic_pressure_Pa'" in message and "2 %" in message.replace("2%", "2 %")


# --- refusals --------------------------------------------------------------------------

@pytest.mark.parametrize("column", ["parachute_type", "d0_m", "parachute_mass_kg", "forebody_mass_kg",
                                    "peak_force_N", "reference"])
def test_missing_required_column_refused(tmp_path, column):
    kept = [c for c in COLUMNS if c != column]
    values = {**GOOD}
    text = ",".join(values[c] for c in kept)
    message = refused(write(tmp_path, text, header=",".join(kept)))
    assert f"missing required column {column!r}" in message


@pytest.mark.parametrize(
    ("changes", "column", "expected"),
    [
        ({"parachute_type": "cruciform"}, "parachute_type", "known: disk_gap_band"),
        ({"d0_m": "0"}, "d0_m", "> 0 m"),
        ({"d0_m": "abc"}, "d0_m", "expected a number"),
        ({"parachute_mass_kg": ""}, "parachute_mass_kg", "got empty"),
        ({"parachute_mass_kg": "-2"}, "parachute_mass_kg", "> 0 kg"),
        ({"forebody_mass_kg": "0"}, "forebody_mass_kg", "> 0 kg"),
        ({"peak_force_N": ""}, "peak_force_N", "> 0 N"),
        ({"peak_force_N": "inf"}, "peak_force_N", "expected a number"),
        ({"inflation_time_s": "0"}, "inflation_time_s", "> 0 s"),
        ({"dynamic_pressure_Pa": "-5"}, "dynamic_pressure_Pa", "> 0 Pa"),
        ({"mach": "0"}, "mach", "Mach number > 0"),
        ({"velocity_m_s": "300"}, "velocity_m_s", "both given"),
        ({"mach": ""}, "velocity_m_s", "both empty"),
        ({"altitude_m": "90000"}, "altitude_m", "US 1976"),
        ({"density_factor": "0"}, "density_factor", "> 0"),
        ({"rp_over_d0": "0.6"}, "rp_over_d0", "(0, 0.5]"),
        ({"density_kg_m3": "0.004"}, "density_kg_m3", "both given"),
        ({"altitude_m": "", "mach": ""}, "density_kg_m3", "both empty"),
        ({"altitude_m": "", "mach": "", "density_kg_m3": "0.004"}, "velocity_m_s", "with a given density"),
        ({"altitude_m": "", "density_kg_m3": "-1", "velocity_m_s": "300"}, "density_kg_m3", "> 0 kg/m^3"),
        ({"altitude_m": "", "density_kg_m3": "0.004", "velocity_m_s": "300", "density_factor": "0.9"},
         "density_factor", "US 1976 density"),
        ({"reference": ""}, "reference", "its source"),
    ],
)
def test_bad_cell_is_refused(tmp_path, changes, column, expected):
    message = refused(write(tmp_path, line(), line(**changes)))
    assert "data row 2" in message and f"'{column}'" in message and expected in message, message


def test_mixed_header_refused(tmp_path):
    message = refused(write(tmp_path, f"{line()},20", header=f"{HEADER},k_p"))
    assert "mixes dimensionless columns (k_p)" in message and "engineering columns" in message


def test_unknown_column_refused(tmp_path):
    message = refused(write(tmp_path, f"{line()},x", header=f"{HEADER},payload_kg"))
    assert "unknown column 'payload_kg'" in message and "peak_force_N" in message


def test_identical_engineering_test_refused(tmp_path):
    message = refused(write(tmp_path, line(), line()))
    assert "data row 2" in message and "identical" in message


# --- roles -----------------------------------------------------------------------------

def raw_with(tmp_path: Path, *files: tuple[str, str]) -> Path:
    raw = tmp_path / "raw"
    (raw / "tests").mkdir(parents=True)
    for name in ("table1.csv", "table1_repairs.csv", "table1_scan.txt"):
        shutil.copy(RAW / name, raw / name)
    for name, text in files:
        (raw / "tests" / name).write_text(text, encoding="utf-8")
    return raw


def test_roles_are_recorded_per_source(tmp_path):
    raw = raw_with(tmp_path, ("flights.csv", f"{HEADER}\n{line()}\n"))
    table = ingest(raw, SourceRoles(calibrate=("table1",), validate=("flights",)))
    assert set(table.loc[table["source"] == "table1", "role"]) == {"calibrate"}
    assert list(table.loc[table["source"] == "flights", "role"]) == ["validate"]
    assert list(ingest(raw)["role"].unique()) == ["calibrate"]  # no roles given: all calibrate


def test_unlisted_and_absent_sources_refused(tmp_path):
    raw = raw_with(tmp_path, ("flights.csv", f"{HEADER}\n{line()}\n"))
    with pytest.raises(InputError, match=r"flights.csv: data row 1.*'flights' is in neither"):
        ingest(raw, SourceRoles(calibrate=("table1",)), origin="p.yaml")
    with pytest.raises(InputError, match=r"p.yaml: testdata: source 'drops' is listed"):
        ingest(raw, SourceRoles(calibrate=("table1",), validate=("flights", "drops")), origin="p.yaml")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("testdata:\n  calibrate: [table1]\n  validate: [table1]\n", "also in testdata.calibrate"),
        ("testdata:\n  calibrate: []\n", "at least one source"),
        ("testdata:\n  calibrate: [table1]\n  hold_out: [x]\n", "testdata.hold_out: unknown key"),
        ("curves:\n  n_points: 3\n", "section 'testdata'"),
    ],
)
def test_bad_testdata_section_refused(tmp_path, text, expected):
    params = tmp_path / "params.yaml"
    params.write_text(text)
    with pytest.raises(InputError, match=expected):
        read_roles(params)


# --- the shipped example -------------------------------------------------------------

def test_shipped_file_is_engineering_sourced_and_validates_only():
    table = ingest(RAW, read_roles(REPO / "params.yaml"))
    shipped = table[table["units_basis"] == "engineering"]
    assert len(shipped) >= 1
    assert (shipped["role"] == "validate").all()
    assert (shipped["reference"].str.len() > 20).all()
    readme = (RAW / "tests" / "README.md").read_text(encoding="utf-8")
    for source in shipped["source"].unique():
        assert f"{source}.csv" in readme
    # Every number of each shipped file is listed with its source in the file's README section.
    for source in shipped["source"].unique():
        heading = f"## The shipped file: `{source}.csv`"
        assert heading in readme, source
        section = readme.split(heading, 1)[1].split("\n## ", 1)[0]
        with open(RAW / "tests" / f"{source}.csv", newline="", encoding="utf-8") as handle:
            for record in csv.DictReader(handle):
                for column, value in record.items():
                    if column not in ("row", "reference", "parachute_type") and value:
                        assert f"| `{column}` | {value} |" in section, (source, record["row"], column)


def test_shipped_validation_tests_other_than_table1_row1_are_not_table1_tests():
    """A held-out test is no evidence if it is one of the calibrating flights: apart from
    pepp_flight_tests (Table 1 row 1 on purpose, tests/README.md), no shipped validation
    row has a Table 1 row of its type within 2 % of its diameter and 0.05 of its Mach number."""
    table = ingest(RAW, read_roles(REPO / "params.yaml"))
    table1 = table[table["source"] == "table1"]
    held_out = table[(table["role"] == "validate") & (table["source"] != "pepp_flight_tests")]
    assert len(held_out) >= 3
    for test in held_out.to_dict("records"):
        same = table1[(table1["parachute_type"] == test["parachute_type"])
                      & ((table1["d0_m"] / test["d0_m"] - 1.0).abs() < 0.02)
                      & ((table1["mach"] - test["mach"]).abs() < 0.05)]
        assert same.empty, (test["source"], test["row"], list(same["row"]))


def test_validate_stage_counts_only_independent_tests():
    """The validate stage's count of independent evidence: pepp_flight_tests repeats Table 1
    row 1 (tests/README.md says so), the three ASPIRE flights repeat no calibrating row."""
    from pipeline.analysis.validation import repeated_calibrating_rows, validation_tests

    table = ingest(RAW, read_roles(REPO / "params.yaml"))
    tests = validation_tests(table)
    repeats = dict(zip(zip(tests["source"], tests["row"]), repeated_calibrating_rows(tests, table)))
    assert repeats[("pepp_flight_tests", 1)] == "table1 row 1"
    aspire = [v for (source, _), v in repeats.items() if source == "aspire_flight_tests"]
    assert aspire == ["", "", ""]
