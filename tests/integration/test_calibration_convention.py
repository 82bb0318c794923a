"""One C_R / C_D convention and one C_D area basis from the calibration to the Monte Carlo:
a case sampled at a Table 1 row's nominal conditions is the compare stage's calibrated
prediction for that row."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.cli import main
from pipeline.model import inflate_batch
from pipeline.model.inputs import MODEL_INPUTS
from pipeline.physics import atmosphere
from tests.fixtures_params import params_text

RAW = Path(__file__).resolve().parents[2] / "data" / "raw"

#: The shipped settings with a short bootstrap and a small compare grid.
PARAMS = params_text(calibration={"n_bootstrap": 200, "b_r_trade": [1.0]}, compare={"n_k_p": 5, "n_k_t": 5})

#: Table 1, row 2: the 12.19 m DGB flight at 42.7 km and Mach 1.91, k_t = 134, k_p = 16.
ROW = 2
D0_M, ALTITUDE_M, MACH, K_T, K_P = 12.19, 42700.0, 1.91, 134.0, 16.0


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("convention")
    (root / "params.yaml").write_text(PARAMS)
    assert main(["ingest", "--raw", str(RAW), "--out", str(root / "table1.parquet")]) == 0
    assert main(["calibrate", "--table", str(root / "table1.parquet"), "--params", str(root / "params.yaml"),
                 "--out", str(root / "calibration.json")]) == 0
    return root


def _row2_masses() -> tuple[float, float]:
    """Parachute and forebody masses [kg] that give k_p = 16 and k_t = 134 at row 2: from
    k = 3 m / (4 rho pi R_p^3) with R_p = 0.35 D_0 and the US 1976 density at 42.7 km."""
    rho = float(atmosphere(ALTITUDE_M)[0][()])
    assert rho == pytest.approx(2.7114e-3, rel=1e-4)  # US 1976, 42.7 km (NOAA-S/T 76-1562)
    air = rho * 4.0 / 3.0 * math.pi * (0.35 * D0_M) ** 3
    return K_P * air, (K_T - K_P) * air


def _row2_experiment(path: Path) -> Path:
    m_p, m_f = _row2_masses()
    path.write_text(yaml.safe_dump({
        "name": "row2",
        "parachute": {"type": "disk_gap_band", "d0_m": D0_M, "mass_kg": m_p, "canopy_mass_fraction": 0.5,
                      "rp_over_d0": 0.35},
        "forebody": {"mass_kg": m_f},
        "deployment": {"altitude_m": ALTITUDE_M, "mach": MACH, "trajectory_angle_deg": 0.0, "density_factor": 1.0},
        "coefficients": {"c_d_factor": 1.0, "c_r_over_c_d": "calibration", "b_x": 0.5, "b_r": 1.0, "r0": 0.25},
        "sampling": {"method": "monte_carlo", "n": 2048, "seed": 1},  # the fewest the design load takes
    }))
    return path


def _sample_row2(root: Path, calibration: Path, name: str) -> pd.DataFrame:
    out = root / name
    assert main(["sample", "--experiment", str(_row2_experiment(root / f"{name}.yaml")), "--out", str(out),
                 "--calibration", str(calibration)]) == 0
    return pd.read_parquet(out / "cases.parquet")


def test_a_case_at_row_2_is_the_compare_stages_prediction(root):
    # The calibration's C_R / C_D is dispersed by its interval, and its Froude number is
    # the paper's 100 where the flight's is 95: a copy with the Mach rule's interval of zero
    # width and the case's own Froude number, so that only the conventions are compared.
    contract = json.loads((root / "calibration.json").read_text())
    mach_fit = contract["fits"]["mach_table"]
    value = mach_fit["c_r_over_c_d"]
    mach_fit["c_r_over_c_d_ci95"] = [value, value]
    nominal = root / "calibration_nominal.json"
    nominal.write_text(json.dumps(contract))
    case = _sample_row2(root, nominal, "first").iloc[0]
    assert case["k_t"] == pytest.approx(K_T, rel=1e-12) and case["k_p"] == pytest.approx(K_P, rel=1e-12)
    assert case["c_r_over_c_d"] == value  # the fit under the rule the case applies, C_D(Mach)
    assert case["x0"] == pytest.approx(contract["x0"], rel=1e-12)

    contract["froude"] = float(case["froude"])
    nominal.write_text(json.dumps(contract))
    case = _sample_row2(root, nominal, "second").iloc[:1]
    assert main(["compare", "--table", str(root / "table1.parquet"), "--calibration", str(nominal),
                 "--params", str(root / "params.yaml"), "--out", str(root / "compare"),
                 "--metrics", str(root / "comparison.json"),
                 "--model-form", str(root / "model_form.json")]) == 0
    predictions = pd.read_parquet(root / "compare" / "predictions.parquet")
    row = predictions[(predictions["source"] == "table1") & (predictions["row"] == ROW)].iloc[0]
    assert row["mach_used"] == MACH

    # The same C_D (the table's at M 1.91 on the case's projected area) and the same C_R.
    assert case["c_d"].iloc[0] == pytest.approx(row["c_d_mach_c_d"], rel=1e-12)
    assert case["c_r"].iloc[0] == pytest.approx(row["c_r_over_c_d_mach_c_d"] * row["c_d_mach_c_d"], rel=1e-12)
    result = inflate_batch(case[[*MODEL_INPUTS, "rtol", "atol", "t_max"]], mode="paper").iloc[0]
    assert result["status"] == "inflated"
    assert result["t_inflation"] == pytest.approx(row["t_inflation_mach_c_d"], rel=1e-6)
    assert result["fx_max"] == pytest.approx(row["fx_max_mach_c_d"], rel=1e-6)


def test_the_calibration_and_the_sample_use_one_c_d(root):
    # Row 2 in the calibration's Mach-rule fit and the case sampled at its conditions.
    contract = json.loads((root / "calibration.json").read_text())
    mach_fit = contract["fits"]["mach_table"]
    c_d_row2 = mach_fit["c_d"][contract["rows"].index(ROW)]
    case = _sample_row2(root, root / "calibration.json", "c_d").iloc[0]
    assert case["c_d"] == pytest.approx(c_d_row2, rel=1e-12)
    # and on the case's own projected area: C_D pi R_p^2 = C_D0 S_0, C_D0 = table x 0.5.
    table = pd.read_csv(Path(__file__).resolve().parents[2] / "data" / "coefficients" / "drag_coefficients.csv")
    dgb = table[table["parachute_type"] == "disk_gap_band"]
    c_d0 = float(np.interp(MACH, dgb["mach"], dgb["cd_nominal"]))
    assert case["c_d"] * case["sp_m2"] == pytest.approx(c_d0 * math.pi * D0_M**2 / 4, rel=1e-12)


def test_a_calibration_without_the_mach_rule_is_refused(root, capsys):
    contract = json.loads((root / "calibration.json").read_text())
    del contract["fits"]["mach_table"]
    bad = root / "calibration_subsonic_only.json"
    bad.write_text(json.dumps(contract))
    out = root / "refused"
    assert main(["sample", "--experiment", str(_row2_experiment(root / "refused.yaml")), "--out", str(out),
                 "--calibration", str(bad)]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and "fits.mach_table" in err
    assert not out.exists()
