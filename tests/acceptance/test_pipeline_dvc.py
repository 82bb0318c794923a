"""Acceptance: the whole pipeline through DVC, in a temporary copy of the repository, on a
small experiment; then its failure paths, each recovered by the next ``dvc repro``.

This is what a user does: clone, ``dvc repro``, read the outputs, change one input, run
again. The checks are consistency checks between stages and recomputations from the
stored results, not numbers copied from a run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
NAME = "small"

pytestmark = pytest.mark.slow


def _dvc(repo: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
           "DVC_NO_ANALYTICS": "1"}
    dvc = shutil.which("dvc", path=env["PATH"]) or str(BIN / "dvc")
    proc = subprocess.run([dvc, *args], cwd=repo, env=env, capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"dvc {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo,
                   check=True, capture_output=True)


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """A copy of the tracked files, with a small experiment as the only one."""
    dst = tmp_path_factory.mktemp("repo")
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                           cwd=ROOT, check=True, capture_output=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if not src.is_file() or name.startswith(("outputs/", "metrics/", "data/processed/")) \
                or name == "dvc.lock":
            continue
        target = dst / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)
    experiment = yaml.safe_load((dst / "experiments" / "default.yaml").read_text())
    experiment["name"] = NAME
    experiment["sampling"]["n"] = 2048
    (dst / "experiments" / f"{NAME}.yaml").write_text(yaml.safe_dump(experiment, sort_keys=False))
    params = yaml.safe_load((dst / "params.yaml").read_text())
    params["experiments"] = [NAME]
    params["simulate"].update(chunk_size=500, band_points=61, band_points_normalized=41)
    params["sobol"]["n_base"] = 128
    params["calibration"]["n_bootstrap"] = 200
    (dst / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    dvc_yaml = (dst / "dvc.yaml").read_text().replace("experiments/default.yaml", f"experiments/{NAME}.yaml")
    dvc_yaml = dvc_yaml.replace("outputs/sobol/default.json", f"outputs/sobol/{NAME}.json")
    (dst / "dvc.yaml").write_text(dvc_yaml)
    _git(dst, "init", "-q")
    _git(dst, "add", "-A")
    _git(dst, "commit", "-qm", "copy")
    _dvc(dst, "repro")
    return dst


def test_every_output_exists_and_agrees(repo):
    out = repo / "outputs" / NAME
    for path in ["data/processed/table1.parquet", "metrics/calibration.json", "metrics/comparison.json",
                 "outputs/compare/fig4_dgb_inflation_time.png", f"outputs/sobol/{NAME}.json",
                 f"outputs/{NAME}/{NAME}.rrd", f"outputs/{NAME}/report.md"]:
        assert (repo / path).exists(), path
    cases = pd.read_parquet(out / "cases.parquet")
    results = pd.read_parquet(out / "results")
    assert len(cases) == len(results) == 2048
    assert (np.sort(results["case_id"].to_numpy()) == cases["case_id"].to_numpy()).all()

    envelope = json.loads((out / "envelope.json").read_text())
    ok = results.loc[results["status"] == "inflated", "peak_force_N"].to_numpy()
    force = envelope["peak_force_N"]
    assert force["n"] == ok.size and force["n"] + force["n_failed"] == len(results)
    assert force["p99"] == pytest.approx(np.percentile(ok, 99), rel=1e-12)
    assert force["max"] == ok.max()

    # the sample drew C_R / C_D and the force factor from the law the compare stage wrote
    # (the reconstruction scheme: no calibrated constant), and the cases carry those draws
    evidence = json.loads((repo / "metrics" / "model_form.json").read_text())
    experiment = json.loads((out / "experiment.json").read_text())
    law = evidence["types"]["disk_gap_band"]["schemes"]["reconstruction"]
    record = experiment["model_form"]
    assert record["scheme"] == "reconstruction" and experiment["calibration"]["used"] is False
    assert record["distribution"]["location"] == pytest.approx(law["location"])
    assert record["distribution"]["df"] == pytest.approx(law["df"])
    ln_ratio = np.log(cases["c_r_over_c_d"].to_numpy())
    assert np.median(ln_ratio) == pytest.approx(law["location"][0], abs=0.01)

    # the report names the design load of envelope.json
    report = (out / "report.md").read_text()
    design = envelope["design_load_N"]
    stated = re.search(r"\*\*Design load: ([0-9.eE+-]+) N\*\*", report)
    assert stated, "the report states no design load"
    assert float(stated.group(1)) == pytest.approx(design, rel=5e-4)  # 4 significant figures


def test_recording_reads_back(repo):
    from rerun.chunk import RrdReader

    path = repo / "outputs" / NAME / f"{NAME}.rrd"
    entities = str(RrdReader(str(path)).store().summary())
    assert "envelope" in entities


def test_paper_comparison_replays_table1(repo):
    """Table 1's disk-gap-band inflation times against the calibrated model: no bias
    beyond the data's own scatter (the paper's Fig. 4 'close agreement')."""
    comparison = json.loads((repo / "metrics" / "comparison.json").read_text())
    dgb = comparison["t_inflation_subsonic_c_d"]["disk_gap_band"]
    assert dgb["n"] == 8
    assert abs(dgb["mean_log_ratio"]) < 0.05
    assert dgb["std_log_ratio"] < 0.165  # Table 1's own repeat scatter (rows 9-10)


def test_second_repro_does_nothing_and_one_change_reruns_only_its_stages(repo):
    again = _dvc(repo, "repro")
    assert "Running stage" not in again.stdout
    status = _dvc(repo, "status")
    assert "up to date" in status.stdout

    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["simulate"]["n_random"] += 1
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    rerun = _dvc(repo, "repro")
    ran = {line.split("'")[1] for line in rerun.stdout.splitlines() if line.startswith("Running stage")}
    assert f"simulate@{NAME}" in ran
    assert not ran & {"ingest", "calibrate", "compare", f"sample@{NAME}", "sobol"}


def test_malformed_experiment_leaves_no_valid_output_and_is_recovered(repo):
    path = repo / "experiments" / f"{NAME}.yaml"
    good = path.read_text()
    path.write_text(good.replace("deployment:", "deployment:\n  altitude_feet: 140000", 1))
    failed = _dvc(repo, "repro", check=False)
    assert failed.returncode != 0
    assert "altitude_feet" in failed.stdout + failed.stderr
    assert not (repo / "outputs" / NAME / "cases.parquet").exists()
    path.write_text(good)
    _dvc(repo, "repro")
    assert (repo / "outputs" / NAME / "cases.parquet").exists()
    assert "up to date" in _dvc(repo, "status").stdout


def test_bad_test_data_file_is_refused_and_recovered(repo):
    bad = repo / "data" / "raw" / "tests" / "broken.csv"
    header = (repo / "data" / "raw" / "table1.csv").read_text().splitlines()[0]
    columns = header.split(",")
    row = ["1" if c == "row" else "" for c in columns]
    row[columns.index("parachute_type")] = "disk_gap_band"
    row[columns.index("d0_m")] = "-3"
    bad.write_text(header + "\n" + ",".join(row) + "\n")
    failed = _dvc(repo, "repro", check=False)
    assert failed.returncode != 0
    assert "broken.csv" in failed.stdout + failed.stderr
    assert not (repo / "data" / "processed" / "table1.parquet").exists()
    bad.unlink()
    _dvc(repo, "repro")
    assert (repo / "data" / "processed" / "table1.parquet").exists()


def test_interrupted_simulation_resumes_through_dvc_to_the_same_results(repo):
    import signal
    import time

    out = repo / "outputs" / NAME
    before = pd.read_parquet(out / "results").sort_values("case_id").reset_index(drop=True)
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["simulate"]["chunk_size"] = 25  # a new plan: every chunk is recomputed
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    proc = subprocess.Popen([str(BIN / "dvc"), "repro", f"simulate@{NAME}"], cwd=repo, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline and len(list((out / "results").glob("part-*.parquet"))) < 8:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # DVC and the stage it runs
    proc.wait()
    assert not (out / "results" / "_manifest.json").exists()

    _dvc(repo, "repro")
    after = pd.read_parquet(out / "results").sort_values("case_id").reset_index(drop=True)
    pd.testing.assert_frame_equal(after, before, check_exact=True)
    assert len(list((out / "results").glob("part-*.parquet"))) == 2048 // 25 + 1
    assert not list(out.rglob(".*.tmp")), "a killed write's temporary outlived the resumed run"
    assert "up to date" in _dvc(repo, "status").stdout


def _git_out(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo,
                          check=True, capture_output=True, text=True).stdout


def test_a_clean_clone_reproduces_the_committed_lock(repo, tmp_path):
    """What a new user does: clone, dvc repro (nothing in the cache), then git status."""
    _dvc(repo, "repro")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "lock and metrics")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(repo), str(clone)], check=True, capture_output=True)
    _dvc(clone, "repro")
    status = _git_out(clone, "status", "--porcelain")
    assert status == "", f"dvc repro changed tracked files:\n{status}{_git_out(clone, 'diff')}"
    assert "up to date" in _dvc(clone, "status").stdout
    assert (clone / "outputs" / NAME / f"{NAME}.rrd").exists()


def test_an_experiment_then_restoring_the_baseline(repo):
    """dvc exp run -S ..., then back: git checkout of the tracked files and dvc checkout."""
    _dvc(repo, "repro")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "baseline", "--allow-empty")
    out = repo / "outputs" / NAME
    before = pd.read_parquet(out / "results").sort_values("case_id").reset_index(drop=True)
    _dvc(repo, "exp", "run", "-S", f"experiments/{NAME}.yaml:deployment.altitude_m.mu=45000")
    changed = pd.read_parquet(out / "results").sort_values("case_id").reset_index(drop=True)
    assert not changed["peak_force_N"].equals(before["peak_force_N"])
    subprocess.run(["git", "checkout", "--", "experiments", "dvc.lock", "outputs", "metrics"], cwd=repo,
                   check=True, capture_output=True)
    _dvc(repo, "checkout")
    after = pd.read_parquet(out / "results").sort_values("case_id").reset_index(drop=True)
    pd.testing.assert_frame_equal(after, before, check_exact=True)
    assert "up to date" in _dvc(repo, "status").stdout
