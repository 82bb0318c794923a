"""The contract of DIR/results/_plan.json and _manifest.json: results are read only beside
the cases they were computed from."""

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from pipeline.cli import main
from pipeline.contracts import cases_digest, check_results_match_cases
from pipeline.errors import InputError
from tests.fixtures_model_form import MODEL_FORM_FIXTURE
from tests.fixtures_params import params_text

ROOT = Path(__file__).resolve().parents[2]
PARAMS = params_text(simulate={"chunk_size": 512, "band_points": 21, "band_points_normalized": 11, "band_bins": 50,
                               "n_highest": 2, "n_random": 2, "history_points": 11})


def _sample(out: Path, seed: int) -> None:
    experiment = (ROOT / "experiments/default.yaml").read_text()
    path = out.parent / f"{out.name}-{seed}.yaml"
    path.write_text(experiment.replace("seed: 19740101", f"seed: {seed}"))
    assert "seed: 19740101" in experiment
    assert main(["sample", "--experiment", str(path), "--out", str(out), "--n", "2048",
                 "--calibration", str(out / "none.json"), "--model-form", str(MODEL_FORM_FIXTURE)]) == 0


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "run"
    _sample(out, 1)
    params = out.parent / "params.yaml"
    params.write_text(PARAMS)
    assert main(["simulate", "--out", str(out), "--params", str(params)]) == 0
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_digest_is_the_sha256_of_the_content(tmp_path):
    path = tmp_path / "x.bin"
    data = bytes(range(256)) * 10_000  # several hashing blocks
    path.write_bytes(data)
    assert cases_digest(path) == hashlib.sha256(data).hexdigest()


def test_results_from_the_real_simulate_pass(simulated):
    manifest = check_results_match_cases(simulated)
    assert manifest["complete"] is True
    plan = json.loads((simulated / "results" / "_plan.json").read_text())
    assert plan["cases"]["sha256"] == hashlib.sha256((simulated / "cases.parquet").read_bytes()).hexdigest()


def test_results_beside_resampled_cases_are_refused(simulated, tmp_path):
    out = _copy(simulated, tmp_path / "resampled")
    old = cases_digest(out / "cases.parquet")
    other = tmp_path / "other"
    _sample(other, 2)
    shutil.copy(other / "cases.parquet", out / "cases.parquet")
    new = cases_digest(out / "cases.parquet")
    assert new != old
    with pytest.raises(InputError) as info:
        check_results_match_cases(out)
    message = str(info.value)
    assert "\n" not in message
    assert message == (f"{out / 'results'} were computed from other cases than "
                       f"{out / 'cases.parquet'} (plan sha256 {old[:12]}, cases sha256 "
                       f"{new[:12]}): rerun simulate")


def test_missing_or_incomplete_manifest_is_refused(simulated, tmp_path):
    out = _copy(simulated, tmp_path / "unfinished")
    manifest = out / "results" / "_manifest.json"
    data = json.loads(manifest.read_text())
    manifest.write_text(json.dumps({**data, "complete": False}))
    with pytest.raises(InputError, match="_manifest.json: complete: .*rerun simulate"):
        check_results_match_cases(out)
    manifest.unlink()
    with pytest.raises(InputError, match="_manifest.json: not found.*rerun simulate"):
        check_results_match_cases(out)


def test_envelope_refuses_results_of_other_cases(simulated, tmp_path, capsys):
    out = _copy(simulated, tmp_path / "envelope")
    other = tmp_path / "other2"
    _sample(other, 3)
    shutil.copy(other / "cases.parquet", out / "cases.parquet")
    assert main(["envelope", "--out", str(out)]) == 2
    assert "rerun simulate" in capsys.readouterr().err
