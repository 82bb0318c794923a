"""The source of each dispersion is data (``reference:``), carried into the experiment
record; a truncation that moves a truncated normal's mean is said in one line."""

import json
import logging
from pathlib import Path

import pytest
import yaml

from pipeline.experiments import load_experiment
from pipeline.experiments.distributions import Distribution
from pipeline.experiments.sampling import run_sample
from tests.fixtures_model_form import MODEL_FORM_FIXTURE

ROOT = Path(__file__).resolve().parents[2]

EXPERIMENT = """
name: shifted
parachute: {type: ringsail, d0_m: 10.0, mass_kg: 12.0}
forebody: {mass_kg: 600.0}
deployment:
  altitude_m: 3000.0
  velocity_m_s:
    dist: truncated_normal
    mu: 80.0
    sigma: 5.0
    low: 60.0
    high: 80.5
    reference: "assumption: the drop's speed, capped by the aircraft"
coefficients:
  c_r_over_c_d: 0.7
  b_x: {dist: uniform, low: 0.25, high: 1.0, reference: "the paper's B_x = 0.5; assumption: 0.25-1"}
sampling: {method: monte_carlo, n: 16, seed: 3}
"""


@pytest.mark.parametrize("name", ["default", "dgb_low_altitude", "dgb_dimensionless_sweep"])
def test_every_shipped_dispersion_names_its_source_as_data(name):
    path = ROOT / "experiments" / f"{name}.yaml"
    raw = yaml.safe_load(path.read_text())
    experiment = load_experiment(path, calibration_path=None, comparison_path=None, model_form_path=MODEL_FORM_FIXTURE)
    written = [p for p in experiment.dispersed if not p.startswith("model_form.") and "." in p]
    for dotted in written:
        section, key = dotted.split(".", 1)
        if isinstance(raw.get(section, {}).get(key), dict):  # a dispersion of the file, not the evidence's
            assert isinstance(experiment.inputs[dotted], Distribution)
            assert experiment.inputs[dotted].reference, f"{name}: {dotted} has no reference"
            assert experiment.to_dict()["dispersions"][dotted]["reference"] == experiment.inputs[dotted].reference


def test_sample_writes_the_references_and_says_when_truncation_moves_the_mean(tmp_path, caplog):
    path = tmp_path / "shifted.yaml"
    path.write_text(EXPERIMENT)
    with caplog.at_level(logging.WARNING, logger="pipeline.experiments"):
        run_sample(path, tmp_path / "out", None, comparison_path=None)
    lines = [r.getMessage() for r in caplog.records if "truncation" in r.getMessage()]
    assert len(lines) == 1 and "deployment.velocity_m_s" in lines[0] and "mu 80" in lines[0]
    assert "\n" not in lines[0]
    record = json.loads((tmp_path / "out" / "experiment.json").read_text())
    assert record["deployment"]["velocity_m_s"]["reference"] == "assumption: the drop's speed, capped by the aircraft"
    assert record["coefficients"]["b_x"]["reference"].startswith("the paper's B_x")
    assert any("deployment.velocity_m_s: the truncation" in note for note in record["notes"])
    # b_x is uniform: nothing said about it
    assert not any("b_x" in line for line in lines)
