"""The README's promises: its quickstart, its experiment example, its CLI names."""

import json
import re
from pathlib import Path

import pandas as pd
import yaml
from scipy import stats

from pipeline.cli import STAGES, build_parser, main
from pipeline.experiments import load_experiment
from tests.fixtures_calibration import calibration_contract

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def _example() -> str:
    """The experiment file of the README's "Writing an experiment", as printed."""
    return re.search(r"Any number may be a dispersion:\s+```yaml\n(.*?)```", README, re.S).group(1)


def test_quickstart_is_two_commands_and_ci_runs_the_test_one():
    block = re.search(r"## Quickstart\s+```sh\n(.*?)```", README, re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 2
    assert "pip install" in commands[0] and commands[0].endswith(" && dvc repro")
    assert "pytest" in commands[1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert commands[1] in ci
    # CI installs as the first line does, command for command (its `dvc repro` is the
    # acceptance tier's, in a clean clone: tests/acceptance/conftest.py)
    install = commands[0].removesuffix(" && dvc repro")
    ci_lines = [line.strip() for line in ci.splitlines()]
    for step in install.split(" && "):
        assert any(line.startswith(step) for line in ci_lines), f".ci/run does not run `{step}`"
    # Both install the dependency set the committed dvc.lock was made with.
    assert "-c constraints.txt" in commands[0] and "-c constraints.txt" in ci
    pinned = [line for line in (ROOT / "constraints.txt").read_text().splitlines()
              if line.strip() and not line.startswith("#")]
    assert all(re.fullmatch(r"[A-Za-z0-9_.\-\[\]]+==[^=\s]+", line) for line in pinned), pinned
    names = {line.split("==")[0].lower().replace("_", "-") for line in pinned}
    assert {"numpy", "numba", "pandas", "pyarrow", "dvc", "rerun-sdk", "scipy", "pytest"} <= names


def test_experiment_example_is_valid(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(_example())
    calibration = tmp_path / "calibration.json"
    calibration.write_text(json.dumps(calibration_contract()))
    loaded = load_experiment(path, calibration_path=calibration)
    for name in ("deployment.altitude_m", "deployment.mach", "coefficients.c_d_factor",
                 "coefficients.b_r", "coefficients.r0", "parachute.canopy_mass_fraction"):
        assert name in loaded.dispersed


def test_experiment_example_runs_as_printed(tmp_path, capsys):
    """Copied into experiments/mine.yaml, the example samples without another word."""
    path = tmp_path / "experiments" / "mine.yaml"
    path.parent.mkdir()
    path.write_text(_example())
    out = tmp_path / "outputs" / "mine"
    calibration = tmp_path / "calibration.json"  # the calibrate stage's file, as dvc repro leaves it
    calibration.write_text(json.dumps(calibration_contract()))
    assert main(["sample", "--experiment", str(path), "--out", str(out), "--calibration", str(calibration)]) == 0
    n = yaml.safe_load(_example())["sampling"]["n"]
    # n as printed is enough for the design load: the 99.865 %/90 % order-statistic limit
    # exists once the largest of n cases has coverage >= 0.99865 with 90 % confidence,
    # i.e. P(Binom(n, 1 - 0.99865) >= 1) >= 0.9.
    assert stats.binom.sf(0, n, 1 - 0.99865) >= 0.90
    assert n & (n - 1) == 0  # a power of two, for the default Sobol' design
    assert len(pd.read_parquet(out / "cases.parquet", columns=["case_id"])) == n
    assert "error" not in capsys.readouterr().err


def test_every_stage_in_the_readme_table_exists():
    names = {name for name, _ in STAGES}
    listed = set(re.findall(r"`python -m pipeline (\w+)`", README))
    assert listed <= names and listed
    build_parser()  # every stage module imports and declares its arguments
