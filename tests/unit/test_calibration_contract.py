"""The contract of metrics/calibration.json: strict reading, checked writing, round trip."""

from __future__ import annotations

import inspect
import json
import math

import pytest

from pipeline.contracts.calibration import Calibration
from pipeline.errors import InputError
from pipeline.model import inflate
from tests.fixtures_calibration import calibration_contract


def write(tmp_path, data) -> str:
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(data))
    return str(path)


def test_round_trip_keeps_every_key_and_value(tmp_path):
    data = calibration_contract()
    calibration = Calibration.from_json(write(tmp_path, data))
    assert calibration.anchor.k_t == math.inf and calibration.anchor.wind_tunnel
    assert math.isnan(calibration.b_r_trade[0].c_r_over_c_d_single_point)
    assert calibration.lsq.c_r_over_c_d_ci95.lower == 0.72
    out = tmp_path / "again.json"
    calibration.to_json(out)
    assert json.loads(out.read_text()) == data  # inf and NaN written back as null


@pytest.mark.parametrize(("key", "value", "message"), [
    ("c_r_over_c_d_lsq", -0.1, "fits.subsonic.c_r_over_c_d: expected a positive number"),
    ("c_r_over_c_d", 0.0, "c_r_over_c_d: expected a positive number"),
    ("log_residual_std_paper", "0.1", "log_residual_std_paper: expected a finite number"),
    ("c_d_subsonic", "1.1", "c_d_subsonic: expected a finite number"),
    ("c_r_over_c_d_ci95", [0.9, 0.7], "c_r_over_c_d_ci95: expected \\[lower, upper\\]"),
    ("c_r_over_c_d_lsq_ci95", [0.7, None], "fits.subsonic.c_r_over_c_d_ci95: expected \\[lower, upper\\]"),
    ("n_points", 2.5, "n_points: expected an integer"),
    ("anchor", {"source": "table1"}, "anchor.row: missing required field"),
    ("points", {}, "points: expected a list"),
])
def test_a_bad_value_is_refused_naming_file_and_key(tmp_path, key, value, message):
    path = write(tmp_path, calibration_contract(**{key: value}))
    with pytest.raises(InputError, match=f"calibration.json: {message}"):
        Calibration.from_json(path)


def test_missing_keys_are_named_also_when_nested(tmp_path):
    data = calibration_contract()
    del data["b_r"]
    with pytest.raises(InputError, match="calibration.json: b_r: missing required field"):
        Calibration.from_json(write(tmp_path, data))
    data = calibration_contract()
    del data["anchor"]["k_p"]
    with pytest.raises(InputError, match=r"calibration.json: anchor\.k_p: missing required field"):
        Calibration.from_json(write(tmp_path, data))
    data = calibration_contract()
    data["points"][1]["t_inflation"] = None
    with pytest.raises(InputError, match=r"points\[1\]\.t_inflation: expected a finite number"):
        Calibration.from_json(write(tmp_path, data))


def test_null_stands_for_infinity_only_where_the_file_may_hold_one(tmp_path):
    data = calibration_contract()
    data["anchor"]["wind_tunnel"] = False  # k_t is null (infinite): a wind tunnel
    with pytest.raises(InputError, match="anchor.wind_tunnel"):
        Calibration.from_json(write(tmp_path, data))
    assert Calibration.from_json(write(tmp_path, calibration_contract(froude=None))).froude == math.inf
    with pytest.raises(InputError, match="x0: expected a finite number"):
        Calibration.from_json(write(tmp_path, calibration_contract(x0=None)))


def test_file_and_json_problems(tmp_path):
    with pytest.raises(InputError, match=r"missing.json: not found \(written by the calibrate stage\)"):
        Calibration.from_json(tmp_path / "missing.json")
    path = tmp_path / "calibration.json"
    path.write_text("[1, 2]")
    with pytest.raises(InputError, match="expected a JSON object"):
        Calibration.from_json(path)
    path.write_text('{"c_r_over_c_d": 0.8')
    with pytest.raises(InputError, match="calibration.json: not valid JSON"):
        Calibration.from_json(path)


def test_writing_refuses_what_reading_would_and_writes_nothing(tmp_path):
    calibration = Calibration.from_json(write(tmp_path, calibration_contract()))
    broken = Calibration(**{**vars(calibration), "c_r_over_c_d": math.nan})
    out = tmp_path / "out.json"
    with pytest.raises(InputError, match="c_r_over_c_d: expected a finite number"):
        broken.to_json(out)
    assert not out.exists()


def test_model_inputs_are_keyword_arguments_of_the_model(tmp_path):
    calibration = Calibration.from_json(write(tmp_path, calibration_contract()))
    inputs = calibration.model_inputs()
    assert set(inputs) <= set(inspect.signature(inflate).parameters)
    assert inputs == {"b_x": 0.5, "b_r": 1.0, "froude": 100.0, "x0": 1.5 / 0.35, "r0": 0.25}


# --------------------------------------------------------------------------- C_D rules


def test_each_fit_states_its_rule_and_has_its_intervals(tmp_path):
    calibration = Calibration.from_json(write(tmp_path, calibration_contract()))
    assert calibration.c_d_rule == "subsonic"
    assert set(calibration.fits) == {"subsonic", "mach_table"}
    for rule, fit in calibration.fits.items():
        assert fit.c_d_rule == rule
        for interval in (fit.c_r_over_c_d_ci95, fit.c_r_over_c_d_lr_ci95, fit.c_r_over_c_d_bootstrap_ci95):
            assert interval.lower <= fit.c_r_over_c_d <= interval.upper
        assert len(fit.c_d) == len(calibration.rows)
    assert calibration.fit("mach_table").c_r_over_c_d == 0.8
    assert calibration.lsq is calibration.fits["subsonic"]  # the top-level rule's fit, not a copy
    assert calibration.lsq.c_r_over_c_d == 0.75


@pytest.mark.parametrize(("change", "key", "message"), [
    (lambda d: d["fits"]["mach_table"].update(c_d_rule="subsonic"), "fits.mach_table.c_d_rule",
     "claims the rule 'subsonic'"),
    (lambda d: d["fits"].update(other=d["fits"]["mach_table"]), "fits.other", "unknown C_D rule"),
    (lambda d: d["fits"].pop("subsonic"), "fits.subsonic", "missing"),
    (lambda d: d["fits"]["mach_table"].update(c_d=[1.0]), "fits.mach_table.c_d", "one C_D per row"),
    (lambda d: d["fits"]["mach_table"].pop("c_r_over_c_d_bootstrap_ci95"),
     "fits.mach_table.c_r_over_c_d_bootstrap_ci95", "missing required field"),
    (lambda d: d.update(c_d_rule="table"), "c_d_rule", "unknown C_D rule"),
    (lambda d: d.pop("rp_over_d0"), "rp_over_d0", "missing required field"),
])
def test_a_fit_of_the_wrong_rule_is_refused(tmp_path, change, key, message):
    data = calibration_contract()
    change(data)
    path = write(tmp_path, data)
    with pytest.raises(InputError) as info:
        Calibration.from_json(path)
    text = str(info.value)
    assert text.startswith(f"{path}: {key}: ") and message in text and "\n" not in text


def test_asking_for_a_rule_without_a_fit_names_the_file_and_key(tmp_path):
    data = calibration_contract()
    del data["fits"]["mach_table"]
    path = write(tmp_path, data)
    calibration = Calibration.from_json(path)
    with pytest.raises(InputError, match=rf"^{path}: fits\.mach_table: missing"):
        calibration.fit("mach_table", path)
