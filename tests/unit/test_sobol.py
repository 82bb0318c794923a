"""Sobol' indices: the Ishigami function's analytic indices as the oracle, then the stage."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.montecarlo.sobol import sobol_indices
from tests.fixtures_model_form import MODEL_FORM_FIXTURE
from tests.fixtures_params import params_text

ROOT = Path(__file__).resolve().parents[2]


def _ishigami(design, a=7.0, b=0.1):
    x = -math.pi + 2 * math.pi * design
    return {"y": np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])}


def test_ishigami_indices_match_the_analytic_values():
    # Ishigami & Homma (1990); analytic values for a = 7, b = 0.1 (e.g. Saltelli et al.,
    # Global Sensitivity Analysis: The Primer, 2008)
    a, b = 7.0, 0.1
    var = a**2 / 8 + b * math.pi**4 / 5 + b**2 * math.pi**8 / 18 + 0.5
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    s1 = [v1 / var, v2 / var, 0.0]
    st = [(v1 + v13) / var, v2 / var, v13 / var]
    got = sobol_indices(["x1", "x2", "x3"], _ishigami, n_base=2**14, seed=3)["y"]
    for i, name in enumerate(["x1", "x2", "x3"]):
        assert got["S1"][name] == pytest.approx(s1[i], abs=0.02)
        assert got["ST"][name] == pytest.approx(st[i], abs=0.02)
    # x3 has no first-order effect: its S1 is not told apart from zero; x2's is
    assert got["S1_settled"] == {"x1": True, "x2": True, "x3": False}
    assert all(got["ST_settled"].values())


def test_an_index_wider_than_its_interval_is_settled_and_a_narrow_one_is_not():
    # y = x1 + 0.01 x2: S1(x2) = 1e-4 / (1 + 1e-4), far below its interval at this size
    got = sobol_indices(["x1", "x2"], lambda d: {"y": d[:, 0] + 0.01 * d[:, 1]}, n_base=256, seed=1)["y"]
    for key in ("S1", "ST"):
        for name in ("x1", "x2"):
            assert got[f"{key}_settled"][name] == (2 * got[f"{key}_conf"][name] <= abs(got[key][name]))
    assert got["S1_settled"]["x1"] and not got["S1_settled"]["x2"]


def test_failed_runs_give_no_indices_rather_than_biased_ones():
    def model(design):
        y = design.sum(axis=1)
        y[:3] = np.nan
        return {"y": y}

    got = sobol_indices(["a", "b"], model, n_base=64, seed=0)["y"]
    assert got["n_failed"] == 3 and math.isnan(got["S1"]["a"])


@pytest.mark.slow
def test_stage_on_the_default_experiment(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(params_text(sobol={"n_base": 128}))
    out = tmp_path / "sobol.json"
    assert main(["sobol", "--experiment", str(ROOT / "experiments/default.yaml"), "--params",
                 str(params), "--out", str(out), "--calibration", str(tmp_path / "none.json"),
                 "--model-form", str(MODEL_FORM_FIXTURE)]) == 0
    result = json.loads(out.read_text())
    force = result["ln_peak_force_N"]  # the indices decompose the variance of ln(load)
    assert result["output_transform"].startswith("ln")
    assert result["n_runs"] == 128 * (len(result["inputs"]) + 2)
    assert force["n_failed"] == 0
    # Reconstruction (the default scheme): the force factor's and C_R / C_D's scores are
    # inputs; the force factor's ln scatter (0.3) dominates ln(load), the atmosphere
    # (through q0) comes next
    assert {"model_form_force_score", "model_form_c_r_score"} <= set(result["inputs"])
    assert result["mode"] == "continued"
    top = sorted(force["ST"], key=lambda k: -force["ST"][k])[:1]
    assert top == ["model_form_force_score"]
    assert sum(force["S1"].values()) <= 1.15
