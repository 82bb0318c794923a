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
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from tests.acceptance.conftest import BIN, N_CASES, NAME, run_dvc as _dvc, run_git

pytestmark = pytest.mark.slow


@pytest.fixture
def repo(published) -> Path:
    """The published copy (tests/acceptance/conftest.py): each test leaves it as it found it."""
    return published


def test_every_output_exists_and_agrees(repo):
    out = repo / "outputs" / NAME
    for path in ["data/processed/table1.parquet", "metrics/calibration.json", "metrics/comparison.json",
                 "outputs/compare/fig4_dgb_inflation_time.png", f"outputs/sobol/{NAME}.json",
                 f"outputs/{NAME}/{NAME}.rrd", f"outputs/{NAME}/report.md"]:
        assert (repo / path).exists(), path
    cases = pd.read_parquet(out / "cases.parquet")
    results = pd.read_parquet(out / "results")
    assert len(cases) == len(results) == N_CASES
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
    assert len(list((out / "results").glob("part-*.parquet"))) == N_CASES // 25 + 1
    assert not list(out.rglob(".*.tmp")), "a killed write's temporary outlived the resumed run"
    assert "up to date" in _dvc(repo, "status").stdout


def test_a_clean_clone_reproduces_the_committed_lock(clean_clone):
    """What a new user does: clone, dvc repro (nothing in the cache), then git status."""
    # every output is deterministic but the .rrd, which is in git and left alone when its
    # inputs are unchanged (dvc.yaml, stage record): nothing tracked may change
    changed = [line for line in clean_clone.status.splitlines() if line.strip()]
    assert changed == [], f"dvc repro changed tracked files:\n{clean_clone.status}\n{clean_clone.lock_diff}"
    committed = run_git(clean_clone.path, "show", "HEAD:dvc.lock")
    assert (clean_clone.path / "dvc.lock").read_text() == committed, clean_clone.lock_diff
    assert "up to date" in clean_clone.dvc_status
    assert (clean_clone.path / "outputs" / NAME / f"{NAME}.rrd").exists()
