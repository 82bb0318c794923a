"""The quick look (``python -m pipeline quick``): 256 cases end to end into one folder, the
report marked "quick look: no design load" with the reason; the sobol stage's switch."""

import json
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats

from pipeline.cli import main
from pipeline.montecarlo.sobol import sobol_from_params

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_a_quick_look_of_256_cases_runs_end_to_end_with_its_marked_report(tmp_path, capsys):
    out = tmp_path / "quick" / "default"
    args = ["quick", "--experiment", str(ROOT / "experiments/default.yaml"), "--n", "256", "--out", str(out),
            "--params", str(ROOT / "params.yaml"), "--calibration", str(ROOT / "metrics/calibration.json"),
            "--comparison", str(ROOT / "metrics/comparison.json"),
            "--model-form", str(ROOT / "metrics/model_form.json"), "--metrics", str(ROOT / "metrics")]
    assert main(args) == 0
    for name in ("cases.parquet", "experiment.json", "results", "envelope.json", "envelope.parquet",
                 "convergence.csv", "report.md"):
        assert (out / name).exists(), name
    assert len(pd.read_parquet(out / "results")) == 256
    envelope = json.loads((out / "envelope.json").read_text())
    # 256 cases cannot give the 99.865 %/90 % order-statistic limit: the largest of n
    # covers 99.865 % with 90 % confidence only if 1 - 0.99865^n >= 0.9 (n >= 1705)
    assert stats.binom.sf(0, 256, 1 - 0.99865) < 0.90 <= stats.binom.sf(0, 1705, 1 - 0.99865)
    assert envelope["design_load_N"] is None and "1705" in envelope["design_load_reason"]
    first = (out / "report.md").read_text().splitlines()[0]
    assert first.startswith("**quick look: no design load**") and "1705" in first
    assert "quick: 256 cases" in capsys.readouterr().out


def test_sobol_enabled_false_switches_the_stage_off(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("sobol:\n  enabled: false\n  n_base: 1024\n")
    out = tmp_path / "sobol" / "x.json"
    lines = []
    # the experiment is not even read: nothing of the design is run
    result = sobol_from_params(tmp_path / "absent.yaml", out, params, calibration_path=None, log=lines.append)
    assert result["enabled"] is False and json.loads(out.read_text())["enabled"] is False
    assert len(lines) == 1 and "switched off" in lines[0]
    params.write_text("sobol:\n  enabled: 'no'\n  n_base: 1024\n")
    with pytest.raises(Exception, match="sobol.enabled: expected true or false"):
        sobol_from_params(tmp_path / "absent.yaml", out, params, calibration_path=None)
