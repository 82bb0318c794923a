"""The simulate stage: determinism across chunking, threads and engines; byte-identical
results folders from run to run; resumption after kill -9, Ctrl-C or a copied cases file;
dask workers started elsewhere; failed cases kept with their status; refusals."""

import importlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline import io
from pipeline.cli import main
from pipeline.model import inflate, inflate_batch_history
from pipeline.montecarlo import merged_bands
from tests.fixtures_model_form import MODEL_FORM_FIXTURE
from tests.fixtures_params import params_text

ROOT = Path(__file__).resolve().parents[2]
N_CASES = 700


def _params(tmp_path, **overrides):
    settings = {"chunk_size": 100, "band_points": 41, "band_points_normalized": 21,
                "band_bins": 200, "n_highest": 3, "n_random": 5, "history_points": 31}
    settings.update(overrides)
    path = tmp_path / "params.yaml"
    path.write_text(params_text(simulate=settings))
    return str(path)


@pytest.fixture(scope="module")
def sampled(tmp_path_factory):
    out = tmp_path_factory.mktemp("sampled")
    assert main(["sample", "--experiment", str(ROOT / "experiments/default.yaml"),
                 "--out", str(out), "--n", "2048", "--calibration", str(out / "none.json"),
                 "--model-form", str(MODEL_FORM_FIXTURE)]) == 0
    # The sample stage refuses designs too small for the design load; these tests need only
    # the simulation of a case table, so they keep its first 700 rows (schema and units as
    # written).
    table = pq.read_table(out / "cases.parquet")
    pq.write_table(table.slice(0, N_CASES), out / "cases.parquet")
    return out


def _copy_cases(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for name in ("cases.parquet", "experiment.json"):
        (dst / name).write_bytes((src / name).read_bytes())
    return dst


def _results(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "results").sort_values("case_id").reset_index(drop=True)


def _bands(out: Path):
    return {k: v.to_arrays() for k, v in merged_bands(out / "bands").items()}


def _same_bands(a, b):
    assert a.keys() == b.keys()
    for key in a:
        for name in a[key]:
            np.testing.assert_array_equal(a[key][name], b[key][name])


def test_results_do_not_depend_on_chunk_size_threads_or_engine(sampled, tmp_path):
    runs = {}
    before = numba.get_num_threads()
    try:
        for label, chunk, threads, engine in [("c100_t2", 100, 2, "local"), ("c33_t1", 33, 1, "local"),
                                              ("c700_t2", 700, 2, "local"), ("dask", 150, 2, "dask")]:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            out = _copy_cases(sampled, tmp_path / label)
            assert main(["simulate", "--out", str(out), "--params", _params(tmp_path),
                         "--chunk-size", str(chunk), "--engine", engine]) == 0
            runs[label] = out
    finally:
        numba.set_num_threads(before)
    reference = _results(runs["c100_t2"])
    assert len(reference) == 700 and reference["case_id"].tolist() == list(range(700))
    for label, out in runs.items():
        pd.testing.assert_frame_equal(_results(out), reference, check_exact=True)
        _same_bands(_bands(out), _bands(runs["c100_t2"]))
        pd.testing.assert_frame_equal(pd.read_parquet(out / "histories.parquet"),
                                      pd.read_parquet(runs["c100_t2"] / "histories.parquet"),
                                      check_exact=True)
    manifest = json.loads((runs["c33_t1"] / "results" / "_manifest.json").read_text())
    assert manifest["complete"] and manifest["n_chunks"] == math.ceil(700 / 33)
    assert sum(manifest["status_counts"].values()) == 700


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_threads_sharing_the_blocks_of_a_chunk_write_the_same_parts(sampled, tmp_path, monkeypatch):
    # Blocks of 16 cases: the second thread takes blocks of the chunks still running, and
    # of a lone chunk, adding to band counts of its own.
    from pipeline.montecarlo import engines

    monkeypatch.setattr(engines, "PROGRESS_BLOCK", 16)
    helpers = []
    finish = engines.finish_chunk

    def counted(out_dir, index, start, band_pass, counts, n_highest):
        helpers.append(len(counts))
        return finish(out_dir, index, start, band_pass, counts, n_highest)

    monkeypatch.setattr(engines, "finish_chunk", counted)
    before = numba.get_num_threads()
    runs = {}
    try:
        for chunk in (300, 700):
            for threads in (1, 2):
                numba.set_num_threads(threads)
                out = _copy_cases(sampled, tmp_path / f"c{chunk}_t{threads}")
                assert main(["simulate", "--out", str(out), "--params", _params(tmp_path),
                             "--chunk-size", str(chunk)]) == 0
                runs[chunk, threads] = out
    finally:
        numba.set_num_threads(before)
    assert max(helpers) == 2, "a chunk's blocks ran on both threads"
    for chunk in (300, 700):
        assert _outputs(runs[chunk, 1]) == _outputs(runs[chunk, 2])
    pd.testing.assert_frame_equal(_results(runs[300, 2]), _results(runs[700, 2]), check_exact=True)
    _same_bands(_bands(runs[300, 2]), _bands(runs[700, 2]))


def test_dimensional_results_follow_from_the_model_and_the_case(sampled, tmp_path):
    out = _copy_cases(sampled, tmp_path / "dim")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path)]) == 0
    results = _results(out)
    cases = pd.read_parquet(out / "cases.parquet")
    for i in (0, 123, 456):
        c = cases.iloc[i]
        inputs = dict(k_c=c.k_c, c_d=c.c_d, c_r=c.c_r, b_x=c.b_x, b_r=c.b_r, froude=c.froude,
                      x0=c.x0, r0=c.r0, gamma0=c.gamma0)
        single = inflate(c.k_t, c.k_p, mode="paper", **inputs)  # stops at r_c = 1
        continued = inflate(c.k_t, c.k_p, mode="continued", post_inflation=1.0, **inputs)
        row = results.iloc[i]
        assert row.status == single.status == "inflated"
        rho, v0 = c.density_kg_m3, c.velocity_m_s
        rp = c.rp_over_d0 * c.d0_m
        q_s = 0.5 * rho * v0**2 * math.pi * rp**2
        # a Monte Carlo run is in the continued mode: the peak of the whole history
        assert row.peak_force_model_N == pytest.approx(continued.fx_peak * q_s, rel=1e-9)
        assert row.peak_force_inflation_N == pytest.approx(single.fx_max * q_s, rel=1e-9)
        assert row.force_at_inflation_N == pytest.approx(single.fx_end * q_s, rel=1e-9)
        assert row.continued_status == continued.continued_status == "end_reached"
        assert row.inflation_time_model_s == pytest.approx(single.t_inflation * rp / v0, rel=1e-9)
        # the load with model form: the model's times the case's own factors
        assert row.peak_force_N == pytest.approx(row.peak_force_model_N * c.model_form_force_factor, rel=1e-12)
        assert row.inflation_time_s == pytest.approx(row.inflation_time_model_s * c.model_form_time_factor,
                                                    rel=1e-12)
        assert row.inflation_distance_m == pytest.approx(single.x_f_end * rp, rel=1e-9)
    hist = pd.read_parquet(out / "histories.parquet")
    top = results.nlargest(3, "peak_force_N")["case_id"].tolist()
    assert hist.loc[hist.selection == "highest_load", "case_id"].unique().tolist() == top
    assert hist.loc[hist.selection == "random", "case_id"].nunique() == 5
    peak_case = hist[hist.case_id == top[0]]
    assert peak_case["force_N"].max() <= results.loc[results.case_id == top[0], "peak_force_N"].item() * (1 + 1e-9)
    # the kept histories run past full inflation, the held phase marked
    assert peak_case["t_normalized"].max() == pytest.approx(2.0)
    assert set(peak_case.loc[peak_case.t_normalized <= 1.0, "phase"]) == {0.0}
    assert set(peak_case.loc[peak_case.t_normalized > 1.0, "phase"]) == {1.0}
    assert (peak_case.loc[peak_case.phase == 1.0, "r_c"] == 1.0).all()


def test_failed_cases_keep_their_rows_and_status(sampled, tmp_path):
    out = tmp_path / "failing"
    out.mkdir()
    cases = pd.read_parquet(sampled / "cases.parquet").iloc[:50].copy()
    cases.loc[3, "r0"] = 1.5           # invalid input
    cases.loc[7, "c_r"] = 0.3 * cases.loc[7, "c_d"]  # collapses
    cases.loc[9, "k_t"] = np.nan       # invalid input
    io.write_parquet(out / "cases.parquet", cases)
    shutil.copy(sampled / "experiment.json", out / "experiment.json")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path)]) == 0
    results = _results(out)
    assert len(results) == 50
    assert results.loc[3, "status"] == "invalid_input" and results.loc[9, "status"] == "invalid_input"
    assert results.loc[7, "status"] == "collapsed"
    assert math.isnan(results.loc[7, "peak_force_N"]) or results.loc[7, "status"] != "inflated"
    counts = json.loads((out / "results" / "_manifest.json").read_text())["status_counts"]
    assert counts == {"collapsed": 1, "inflated": 47, "invalid_input": 2}


def test_killed_run_resumes_to_the_same_dataset(sampled, tmp_path):
    reference = _copy_cases(sampled, tmp_path / "whole")
    params = _params(tmp_path, chunk_size=10)
    assert main(["simulate", "--out", str(reference), "--params", params]) == 0

    out = _copy_cases(sampled, tmp_path / "killed")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "simulate", "--out", str(out),
                             "--params", params], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "results").glob("part-*.parquet"))) < 5:
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    parts = list((out / "results").glob("part-*.parquet"))
    assert 5 <= len(parts) < 70, "the run must be killed part way"
    assert not (out / "results" / "_manifest.json").exists()
    # nothing half-written is visible: every part reads, with whole chunks only
    for part in parts:
        assert len(pd.read_parquet(part)) == 10

    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    pd.testing.assert_frame_equal(_results(out), _results(reference), check_exact=True)
    _same_bands(_bands(out), _bands(reference))
    # file for file, hidden ones included: what DVC hashes
    assert _outputs(out) == _outputs(reference)


def test_the_simulate_stage_loads_no_pandas(sampled, tmp_path):
    """From the command line to the results, bands and kept histories, on columns of
    arrays, and again on resuming (the chunks' summaries read back from the parts):
    pandas (0.2 s to import) is for the stages that analyse the results."""
    out = _copy_cases(sampled, tmp_path / "mc")
    args = f"['simulate', '--out', {str(out)!r}, '--params', {_params(tmp_path)!r}]"
    script = ("import sys; from pipeline.cli import main; "
              f"status = main({args}) + main({args}); "
              "print(status, 'pandas' in sys.modules)")
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True,
                         check=True)
    assert run.stdout.strip().splitlines()[-1] == "0 False"
    histories = pd.read_parquet(out / "histories.parquet")
    assert len(_results(out)) == N_CASES and histories["case_id"].nunique() == 3 + 5


def test_refuses_a_missing_cases_file(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "nothing"), "--params", _params(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "cases.parquet" in err and "sample" in err
    assert not (tmp_path / "nothing" / "results").exists()


def _files(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` by relative path, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _outputs(out: Path) -> dict[str, bytes]:
    return {**{f"results/{k}": v for k, v in _files(out / "results").items()},
            **{f"bands/{k}": v for k, v in _files(out / "bands").items()},
            "histories.parquet": (out / "histories.parquet").read_bytes()}


def test_two_runs_write_byte_identical_folders(sampled, tmp_path):
    params = _params(tmp_path)
    first = _copy_cases(sampled, tmp_path / "first")
    second = _copy_cases(sampled, tmp_path / "second")
    assert main(["simulate", "--out", str(first), "--params", params]) == 0
    time.sleep(1.1)  # a zip or JSON time stamp would now differ
    assert main(["simulate", "--out", str(second), "--params", params]) == 0
    a, b = _outputs(first), _outputs(second)
    assert "results/_manifest.json" in a and "results/_plan.json" in a
    assert a.keys() == b.keys()
    assert [name for name in a if a[name] != b[name]] == []
    for name in ("_manifest.json", "_plan.json"):
        text = (first / "results" / name).read_text()
        assert "seconds" not in text and "mtime" not in text


def test_copied_or_touched_cases_file_resumes(sampled, tmp_path, capsys):
    params = _params(tmp_path)
    out = _copy_cases(sampled, tmp_path / "copied")
    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    before = _outputs(out)
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "results").glob("part-*.parquet")}
    (out / "results" / "part-00003.parquet").unlink()
    # a plain cp: same content, new modification time
    copy = tmp_path / "elsewhere.parquet"
    shutil.copy(out / "cases.parquet", copy)
    shutil.copy(copy, out / "cases.parquet")
    os.utime(out / "cases.parquet", ns=(time.time_ns() + 10**9,) * 2)
    capsys.readouterr()
    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    assert "resuming: 6 of 7 chunks already done" in capsys.readouterr().out
    for name, mtime in kept.items():
        if name != "part-00003.parquet":
            assert (out / "results" / name).stat().st_mtime_ns == mtime, f"{name} was rewritten"
    assert _outputs(out) == before


_DIE_IN_A_WRITE = """
import os, sys
import pyarrow.parquet as pq
from pipeline.cli import main
from pipeline.montecarlo import store
module, name, n = {module!r}, {name!r}, {n}
target = pq if module == "pq" else store
real, calls = getattr(target, name), [0]
def dying(*args, **kwargs):
    real(*args, **kwargs)  # the file is whole in its temporary, not yet renamed
    calls[0] += 1
    if calls[0] == n:
        os._exit(137)  # as kill -9: no clean-up runs
setattr(target, name, dying)
sys.exit(main(["simulate", "--out", {out!r}, "--params", {params!r}]))
"""


@pytest.mark.parametrize("module, name, n, folder, what", [
    ("pq", "write_table", 3, "results", ".part-*.parquet.*.tmp"),  # the third results part
    ("store", "write_npz", 5, "bands", ".part-*.npz.*.tmp"),        # the fifth bands part
    ("pq", "write_table", 8, ".", ".histories.parquet.*.tmp"),      # after the 7 parts
])
def test_a_run_killed_in_the_middle_of_a_write_resumes_to_the_same_files(sampled, tmp_path, module,
                                                                        name, n, folder, what):
    """A kill between writing an output's temporary and renaming it leaves the temporary
    (hidden, beside the output); the resumed run clears it, so that the folders are the
    ones a whole run writes, file for file (DVC hashes every file of results/ and bands/)."""
    params = _params(tmp_path)  # 7 chunks of 100: 7 results parts, then histories.parquet
    reference = _copy_cases(sampled, tmp_path / "whole")
    assert main(["simulate", "--out", str(reference), "--params", params]) == 0

    out = _copy_cases(sampled, tmp_path / "killed")
    script = _DIE_IN_A_WRITE.format(module=module, name=name, n=n, out=str(out), params=params)
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 137, run.stderr
    assert list((out / folder).glob(what)), f"the kill leaves the temporary {folder}/{what}"

    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    assert _outputs(out) == _outputs(reference)
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == \
        sorted(p.relative_to(reference) for p in reference.rglob("*"))


def test_interrupted_run_says_so_in_one_line_and_resumes(sampled, tmp_path):
    params = _params(tmp_path, chunk_size=10)
    reference = _copy_cases(sampled, tmp_path / "whole")
    assert main(["simulate", "--out", str(reference), "--params", params]) == 0

    out = _copy_cases(sampled, tmp_path / "interrupted")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "simulate", "--out", str(out),
                             "--params", params], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "results").glob("part-*.parquet")):
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    # the count is what the rerun resumes from: its "already done" line says the same
    kept = len(list((out / "results").glob("_part-*.json")))
    assert 1 <= kept < 70, "the run must be interrupted part way"
    assert lines[0] == f"interrupted: {kept} of 70 chunks finished; a rerun resumes from them and computes the other {70 - kept}"
    assert not (out / "results" / "_manifest.json").exists()

    logged = []
    from pipeline.montecarlo.simulate import simulate, simulate_stage_settings
    simulate(out, simulate_stage_settings(params, out), log=logged.append)
    assert f"simulate: resuming: {kept} of 70 chunks already done" in logged
    assert _outputs(out) == _outputs(reference)


def test_dask_with_a_relative_out_and_workers_started_elsewhere(sampled, tmp_path):
    from dask.distributed import LocalCluster

    reference = _copy_cases(sampled, tmp_path / "local")
    params = _params(tmp_path, chunk_size=150)
    assert main(["simulate", "--out", str(reference), "--params", params]) == 0
    here = tmp_path / "client"
    out = _copy_cases(sampled, here / "rel")
    workers_cwd = tmp_path / "workers"
    workers_cwd.mkdir()
    start = os.getcwd()
    os.chdir(workers_cwd)  # the workers start in another folder than the client's
    try:
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
    finally:
        os.chdir(start)
    try:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        proc = subprocess.run([sys.executable, "-m", "pipeline", "simulate", "--out", "rel",
                               "--params", params, "--engine", "dask",
                               "--scheduler", cluster.scheduler_address],
                              check=False, cwd=here, env=env, capture_output=True, text=True,
                              timeout=300)
    finally:
        cluster.close()
    assert proc.returncode == 0, proc.stderr
    pd.testing.assert_frame_equal(_results(out), _results(reference), check_exact=True)
    _same_bands(_bands(out), _bands(reference))


def test_a_chunk_on_a_worker_that_cannot_see_the_folder_is_refused(tmp_path):
    from pipeline.errors import InputError
    from pipeline.montecarlo.engines import run_chunk

    missing = tmp_path / "not-shared"
    with pytest.raises(InputError, match="not visible .*same absolute path"):
        run_chunk(str(missing / "cases.parquet"), str(missing), 0, 0, 10, {})


def test_refuses_a_missing_experiment_record(sampled, tmp_path, capsys):
    out = tmp_path / "no_record"
    out.mkdir()
    shutil.copy(sampled / "cases.parquet", out / "cases.parquet")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "experiment.json" in err and "not found" in err
    assert not (out / "results").exists()


def _model_inputs(cases: pd.DataFrame) -> pd.DataFrame:
    return cases[["k_t", "k_p", "k_c", "c_d", "c_r", "b_x", "b_r", "froude", "x0", "r0", "gamma0"]]


def test_continued_bands_cover_every_case_through_its_whole_history(sampled, tmp_path):
    out = _copy_cases(sampled, tmp_path / "bands")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path)]) == 0
    results = _results(out)
    assert (results["status"] == "inflated").all()
    assert (results["continued_status"] == "end_reached").all()
    bands = merged_bands(out / "bands")
    cases = pd.read_parquet(out / "cases.parquet")
    # t / t_i runs to 1 + post_inflation = 2 and every case counts at every point
    grid = np.linspace(0.0, 2.0, 21)
    band = bands["t_normalized/f_x"]
    assert (band.count == len(cases)).all()
    _, hist = inflate_batch_history(_model_inputs(cases), grid, normalized=True, mode="continued")
    fx = hist[:, :, 6]
    assert np.isfinite(fx).all()
    qs = [5.0, 50.0, 95.0]
    exact = np.quantile(fx, np.array(qs) / 100, axis=0, method="inverted_cdf")
    assert np.all(np.abs(band.quantiles(qs) - exact) <= band.bin_width_at(qs) * (1 + 1e-9))
    # on t*: every case counts up to the end of the shortest history, 2 min(t_i*)
    t_axis = np.linspace(0.0, 2.0 * results["t_inflation"].max(), 41)
    star = bands["t_star/f_x"]
    inside = t_axis <= 2.0 * results["t_inflation"].min()
    assert inside.sum() >= 5 and (star.count[inside] == len(cases)).all()
    ended = (2.0 * results["t_inflation"].to_numpy()[:, None] < t_axis[None, :]).sum(axis=0)
    np.testing.assert_array_equal(star.count, len(cases) - ended)


def test_paper_mode_monte_carlo_stops_at_full_inflation(sampled, tmp_path):
    out = _copy_cases(sampled, tmp_path / "paper")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path, mode="paper")]) == 0
    results = _results(out)
    np.testing.assert_array_equal(results["peak_force_model_N"], results["peak_force_inflation_N"])
    assert set(results["continued_status"]) == {"not_continued"}
    hist = pd.read_parquet(out / "histories.parquet")
    assert hist["t_normalized"].max() == pytest.approx(1.0) and set(hist["phase"]) == {0.0}
    assert (merged_bands(out / "bands")["t_normalized/f_x"].count == len(results)).all()


def test_bands_parts_stored_otherwise_are_refused_in_one_line(sampled, tmp_path):
    from pipeline.errors import InputError
    from pipeline.montecarlo.store import write_npz

    out = _copy_cases(sampled, tmp_path / "layout")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path)]) == 0
    part = out / "bands" / "part-00001.npz"
    # the accumulators' own persistence layout, not a bands part's
    write_npz(part, {f"{key}/{name}": value for key, band in merged_bands(out / "bands").items()
                     for name, value in band.to_arrays().items()})
    with pytest.raises(InputError, match=r"part-00001\.npz: .*expected the fields edges, slots, "
                                         r"n_cases.*\(rerun simulate\)"):
        merged_bands(out / "bands")


def test_refuses_an_unknown_mode(sampled, tmp_path, capsys):
    out = _copy_cases(sampled, tmp_path / "badmode")
    assert main(["simulate", "--out", str(out), "--params", _params(tmp_path, mode="extended")]) == 2
    assert "simulate.mode" in capsys.readouterr().err


def test_refuses_more_band_bins_than_the_kernel_counts(sampled, tmp_path, capsys):
    from pipeline.model import kernel
    from pipeline.model.inputs import BAND_BINS_MAX

    # n_bins + 3 slots, the last at index n_bins + 2, each counted in NEAR_COUNT_DTYPE
    assert BAND_BINS_MAX + 2 <= np.iinfo(kernel.NEAR_COUNT_DTYPE).max
    out = _copy_cases(sampled, tmp_path / "badbins")
    assert main(["simulate", "--out", str(out), "--params",
                 _params(tmp_path, band_bins=BAND_BINS_MAX + 1)]) == 2
    err = capsys.readouterr().err
    assert "simulate.band_bins" in err and f"1 to {BAND_BINS_MAX}" in err and not (out / "results").exists()


def test_parts_of_other_code_are_computed_again_not_resumed(sampled, tmp_path, monkeypatch, capsys):
    """A finished run, then the same cases and settings under a changed simulation code
    (its digest in the plan): every chunk is computed again, none resumed, and the result
    is the same dataset (here the change is only in the digest)."""
    simulate_module = importlib.import_module("pipeline.montecarlo.simulate")

    out = _copy_cases(sampled, tmp_path / "run")
    params = _params(tmp_path, chunk_size=512)
    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    first = _outputs(out)
    capsys.readouterr()
    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    assert "resuming" in capsys.readouterr().out  # the same code: the finished chunks are kept

    real = simulate_module.code_digest
    monkeypatch.setattr(simulate_module, "code_digest", lambda root, sources: "0" * 64)
    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    assert "resuming" not in capsys.readouterr().out
    plan = json.loads((out / "results" / "_plan.json").read_text())
    assert plan["code"] == "0" * 64
    monkeypatch.setattr(simulate_module, "code_digest", real)
    assert main(["simulate", "--out", str(out), "--params", params]) == 0
    assert _outputs(out) == first


def test_the_code_digest_follows_every_source_byte_and_name(tmp_path):
    from pipeline.contracts.plan import code_digest

    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "pkg" / "sub" / "b.py").write_text("y = 2\n")
    (tmp_path / "c.py").write_text("z = 3\n")
    (tmp_path / "pkg" / "notes.txt").write_text("not code")
    base = code_digest(tmp_path, ["pkg", "c.py"])
    assert code_digest(tmp_path, ["c.py", "pkg"]) == base  # the order of the list is not the code's
    (tmp_path / "pkg" / "notes.txt").write_text("changed")
    assert code_digest(tmp_path, ["pkg", "c.py"]) == base  # only Python sources count
    (tmp_path / "pkg" / "sub" / "b.py").write_text("y = 3\n")
    changed = code_digest(tmp_path, ["pkg", "c.py"])
    assert changed != base
    (tmp_path / "pkg" / "sub" / "b.py").rename(tmp_path / "pkg" / "sub" / "d.py")
    assert code_digest(tmp_path, ["pkg", "c.py"]) not in (base, changed)
