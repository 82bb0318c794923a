"""The ``calibrate`` stage through the command line, on the paper's Table 1."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pipeline.cli import main
from tests.fixtures_params import params_text
from pipeline.model import inflate
from tests.figures import assert_drawn

RAW = Path(__file__).resolve().parents[2] / "data" / "raw"

PARAMS = params_text(calibration={"n_bootstrap": 400, "b_r_trade": [0.5, 1.0, 2.0]})

CONTRACT_NUMBERS = ("c_r_over_c_d", "c_d_subsonic", "b_x", "b_r")
CONTRACT_INTERVALS = ("c_r_over_c_d_ci95",)
#: The least-squares fit of each C_D rule, written once under fits.<rule> (no top-level copy).
FIT_NUMBERS = ("c_r_over_c_d", "log_residual_std")
FIT_INTERVALS = ("c_r_over_c_d_ci95", "c_r_over_c_d_lr_ci95", "c_r_over_c_d_bootstrap_ci95")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("calibrate")
    (root / "params.yaml").write_text(PARAMS)
    assert main(["ingest", "--raw", str(RAW), "--out", str(root / "table1.parquet")]) == 0
    code = main([
        "calibrate", "--table", str(root / "table1.parquet"), "--params", str(root / "params.yaml"),
        "--out", str(root / "metrics" / "calibration.json"), "--figure", str(root / "fig" / "calibration.png"),
    ])
    assert code == 0
    return root


@pytest.fixture(scope="module")
def contract(run_dir) -> dict:
    return json.loads((run_dir / "metrics" / "calibration.json").read_text())


def test_contract_keys_exist_and_are_finite(contract):
    for key in CONTRACT_NUMBERS:
        assert math.isfinite(contract[key]), key
    for key in CONTRACT_INTERVALS:
        lo, hi = contract[key]
        assert math.isfinite(lo) and math.isfinite(hi) and lo < hi, key
    assert set(contract["fits"]) == {"subsonic", "mach_table"}
    for fit in contract["fits"].values():
        for key in FIT_NUMBERS:
            assert math.isfinite(fit[key]), key
        for key in FIT_INTERVALS:
            lo, hi = fit[key]
            assert math.isfinite(lo) and math.isfinite(hi) and lo < hi, key
    # one home for each fit: no top-level least-squares copy beside fits.<rule>
    assert not [key for key in contract if key.startswith("c_r_over_c_d_lsq")]
    assert "log_residual_std" not in contract and "bootstrap" not in contract
    assert contract["n_points"] == 8
    # Table 1's disk-gap-band rows with a time are rows 1-8.
    assert contract["rows"] == list(range(1, 9))
    assert [p["row"] for p in contract["points"]] == contract["rows"]
    assert [entry["b_r"] for entry in contract["b_r_trade"]] == [0.5, 1.0, 2.0]
    for entry in contract["b_r_trade"]:
        assert math.isfinite(entry["c_r_over_c_d"]) and math.isfinite(entry["log_residual_std"])


def test_intervals_hold_their_estimates(contract):
    lo, hi = contract["c_r_over_c_d_ci95"]
    assert lo < contract["c_r_over_c_d"] < hi
    for fit in contract["fits"].values():
        for interval in FIT_INTERVALS:
            lo, hi = fit[interval]
            assert lo < fit["c_r_over_c_d"] < hi


def test_single_point_fit_matches_row_8(contract):
    # The paper fitted C_R / C_D to the low-altitude subsonic DGB point: Table 1 row 8,
    # k_p = 0.14, k_t = inf, t_i* = 10, with the subsonic C_D.
    ratio, c_d = contract["c_r_over_c_d"], contract["c_d_subsonic"]
    result = inflate(math.inf, 0.14, c_d=c_d, c_r=ratio * c_d)
    assert result.t_inflation == pytest.approx(10.0, rel=1e-6)


def test_paper_ratio_lies_in_the_least_squares_interval(contract):
    # "A value of C_R = 0.77 C_D was selected to fit the low-altitude subsonic data" and
    # the resulting curve agreed closely with the DGB data [paper, Fig. 4]: the paper's
    # value should be compatible with a fit to all the DGB times.
    lo, hi = contract["fits"]["subsonic"]["c_r_over_c_d_ci95"]
    assert lo <= 0.77 <= hi
    lo, hi = contract["c_r_over_c_d_ci95"]
    assert lo <= 0.77 <= hi


def test_figure_is_a_png(run_dir):
    assert_drawn(run_dir / "fig" / "calibration.png")


def test_bad_table_path_exits_2_and_writes_nothing(run_dir, tmp_path, capsys):
    out = tmp_path / "calibration.json"
    code = main(["calibrate", "--table", str(tmp_path / "missing.parquet"),
                 "--params", str(run_dir / "params.yaml"), "--out", str(out)])
    assert code == 2
    assert "missing.parquet" in capsys.readouterr().err
    assert not out.exists()


def test_table_that_is_not_parquet_exits_2(run_dir, tmp_path, capsys):
    bad = tmp_path / "table.parquet"
    bad.write_text("row,k_t\n1,2\n")
    out = tmp_path / "calibration.json"
    code = main(["calibrate", "--table", str(bad), "--params", str(run_dir / "params.yaml"), "--out", str(out)])
    assert code == 2
    assert "Parquet" in capsys.readouterr().err
    assert not out.exists()


def test_missing_params_section_exits_2(run_dir, tmp_path, capsys):
    params = tmp_path / "params.yaml"
    params.write_text("curves:\n  k_p_min: 0.1\n")
    out = tmp_path / "calibration.json"
    code = main(["calibrate", "--table", str(run_dir / "table1.parquet"), "--params", str(params), "--out", str(out)])
    assert code == 2
    assert "'calibration'" in capsys.readouterr().err
    assert not out.exists()


def test_only_calibrate_role_rows_are_fitted(run_dir, contract):
    # The shipped engineering file is a disk-gap-band test with an inflation time, held
    # out by params.yaml (role "validate"): the fit keeps Table 1's eight points.
    import pandas as pd
    import yaml

    from pipeline.analysis.calibration import (
        CalibrationSettings,
        calibrate,
        calibration_rows,
    )

    table = pd.read_parquet(run_dir / "table1.parquet")
    held_out = table[(table["role"] == "validate") & (table["parachute_type"] == "disk_gap_band")
                     & table["t_inflation"].notna()]
    assert len(held_out) >= 1
    assert len(calibration_rows(table)) == int((table["role"] == "calibrate").sum())
    assert [p["source"] for p in contract["points"]] == ["table1"] * 8
    params = yaml.safe_load(PARAMS)["calibration"] | {"n_bootstrap": 20, "b_r_trade": [1.0]}
    settings = CalibrationSettings.from_params(params)
    flipped = table.assign(role=["calibrate"] * len(table))
    fit = calibrate(flipped, settings).calibration
    assert fit.n_points == 8 + len(held_out)
    assert calibrate(table, settings).calibration.n_points == 8
