"""Running the cases of ``cases.parquet`` through the model in chunks, to Parquet.

Layout of an output folder DIR (details in :mod:`pipeline.montecarlo.store`)::

    DIR/cases.parquet             the cases (stage ``sample``)
    DIR/results/part-NNNNN.parquet one file per chunk: case_id, status, the model's results
                                   and their dimensional forms
    DIR/results/_manifest.json     written last: the plan, the parts, the status counts
    DIR/bands/part-NNNNN.npz       per chunk: histogram counts of the force histories of
                                   every case on common grids (pipeline.montecarlo.bands)
    DIR/histories.parquet          time histories of a subset: the highest-load cases and
                                   a random sample (pipeline.montecarlo.histories)

The parts of the run: :mod:`~pipeline.montecarlo.store` (cases, parts, plan, resumption),
:mod:`~pipeline.montecarlo.bands` (force-history bands), :mod:`~pipeline.montecarlo.engines`
(local and dask), :mod:`~pipeline.montecarlo.histories` (the kept histories).

Determinism: every case is integrated on its own (the kernel is the same for any thread
count); the band grids and bins are fixed before any chunk runs, from the first cases of
the file, whatever the chunk size; histogram counts add exactly. So results/ and bands/
hold the same numbers for any thread count, chunk size or engine.

Resumption: a run killed or interrupted at any point and started again recomputes only
the unfinished chunks, and the damaged ones (a part whose record, footer, rows or case
ids disagree: :func:`pipeline.montecarlo.store.done_chunks`); a different plan (the
cases file's content hash, chunks, band settings) clears the folder first. Nothing in results/ varies from run to run (no times):
the same cases and settings give byte-identical files.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from pipeline.contracts.experiment import read_experiment_record
from pipeline.contracts.parts import parquet_record
from pipeline.contracts.plan import cases_entry, code_digest
from pipeline.errors import INTERRUPTED_EXIT_CODE, InputError
from pipeline.model.inputs import BAND_BINS_MAX, MODES
from pipeline.montecarlo import store
from pipeline.montecarlo.bands import BAND_PART_FIELDS, band_grids_from_pilot
from pipeline.montecarlo.engines import Progress, run_dask, run_local
from pipeline.montecarlo.histories import read_chunk_summary, select_histories
from pipeline.params import load_params, settings_from_params

__all__ = ["SimulationInterrupted", "SimulationSettings", "simulate", "simulate_stage_settings",
           "simulation_settings"]


#: The package's root and the sources (relative to it) that compute a simulation's parts:
#: the model, the Monte Carlo, the physics and the statistics it runs, with the files they
#: read. Their digest is in the plan: a run never resumes from parts other code computed.
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
SIMULATION_SOURCES = ("model", "montecarlo", "physics", "stats", "contracts", "coefficients.py",
                      "drag_table.py", "io.py")

class SimulationInterrupted(Exception):
    """Ctrl-C during :func:`simulate`; the message says how many chunks were kept."""

    exit_code = INTERRUPTED_EXIT_CODE


@dataclass(frozen=True)
class SimulationSettings:
    """How a simulation runs (all that its numbers depend on besides the cases).

    Attributes
    ----------
    chunk_size : cases per chunk (a results part); by default one row group of the cases
        file as the sample stage writes it, so that each group is decoded once.
    mode : the model's mode (:data:`pipeline.model.inputs.MODES`): "continued" (after
        full inflation the canopy is held at r_c = 1 and the history goes on, so that
        every case has its force through and after its peak; peak_force_N is then the
        peak of the whole history) or "paper" (stop at r_c = 1, as the paper).
    post_inflation : length of the continued mode's held phase over t_i* [-].
    band_points : grid points of each force-history band on t* and on time [s].
    band_points_normalized : grid points on t / t_i, from 0 to 1 (paper mode) or to
        1 + post_inflation (continued mode).
    band_bins : histogram bins of f_x and of force [N] per grid point (the model's bands).
    band_relative_accuracy : the bands of the force with the model form, in ln(force):
        neighbouring bin edges within a factor 1 + this [-]
        (:func:`pipeline.montecarlo.bands.factored_log_range`).
    n_highest : histories kept for the highest-load cases.
    n_random : histories kept for a random sample of inflated cases.
    history_points : grid points (uniform in t / t_i) of each kept history.
    seed : seed of the random sample (the experiment's).

    Every field but ``seed`` has its one home in the ``simulate`` section of params.yaml
    (no default here: :func:`simulation_settings` refuses a missing key); validate and
    sobol take the mode and the held phase from there too.
    """

    chunk_size: int
    mode: str
    post_inflation: float
    band_points: int
    band_points_normalized: int
    band_bins: int
    band_relative_accuracy: float
    n_highest: int
    n_random: int
    history_points: int
    seed: int = 0


def simulation_settings(params_path: str | os.PathLike,
                        params: dict[str, Any] | None = None) -> SimulationSettings:
    """The ``simulate`` section of the params file as settings, checked: the one reading of
    it for every stage that runs the Monte Carlo's model (simulate, validate, sobol).

    Parameters
    ----------
    params_path : the params file (named in messages).
    params : its ``simulate`` section, when already read.

    Raises
    ------
    InputError
        One line naming ``params_path: simulate.KEY``: a missing, unknown or bad key, a
        mode not in :data:`pipeline.model.inputs.MODES`, a negative held phase.
    """
    params = load_params(params_path, "simulate") if params is None else params
    settings = settings_from_params(SimulationSettings, params, "simulate", str(params_path))
    if settings.mode not in MODES:
        raise InputError(f"{params_path}: simulate.mode: expected one of {', '.join(MODES)}, "
                         f"got {settings.mode!r}")
    if not 1 <= settings.band_bins <= BAND_BINS_MAX:
        raise InputError(f"{params_path}: simulate.band_bins: expected an integer from 1 to "
                         f"{BAND_BINS_MAX}, got {settings.band_bins!r}")
    if not (settings.post_inflation >= 0.0 and math.isfinite(settings.post_inflation)):
        raise InputError(f"{params_path}: simulate.post_inflation: expected a number >= 0, "
                         f"got {settings.post_inflation!r}")
    return settings


def simulate_stage_settings(params_path: str | os.PathLike, out_dir: str | os.PathLike,
                            chunk_size: int | None = None,
                            seed: int | None = None) -> SimulationSettings:
    """The settings of the simulate stage: the ``simulate`` section of the params file,
    then the command line's chunk size and seed.

    The seed of the random history sample is, in order: ``seed``, ``simulate.seed`` of
    the params file, the experiment's (``DIR/experiment.json``, which must then exist:
    :func:`pipeline.contracts.experiment.read_experiment_record`). The cases file is
    checked first, the stage's first input.
    """
    store.check_cases_file(Path(out_dir) / "cases.parquet")
    params = load_params(params_path, "simulate")
    settings = simulation_settings(params_path, params)
    if chunk_size is not None:
        settings = replace(settings, chunk_size=chunk_size)
    if seed is not None:
        settings = replace(settings, seed=seed)
    elif "seed" not in params:
        settings = replace(settings, seed=read_experiment_record(out_dir).seed)
    return settings


def simulate(out_dir: str | os.PathLike, settings: SimulationSettings, engine: str = "local",
             scheduler: str | None = None, log: Callable[[str], None] = print,
             verify: bool = False) -> dict[str, Any]:
    """Simulate every case of ``out_dir/cases.parquet`` into ``out_dir/results/``.

    Parameters
    ----------
    out_dir : the experiment's output folder (holds cases.parquet); made absolute before
        any task is sent, so that workers started in other folders find it.
    settings : chunking, bands and kept histories.
    engine : "local" (this process, numba threads) or "dask" (dask.distributed).
    scheduler : address of a running dask scheduler (engine "dask"); a LocalCluster when
        None.
    log : where the summary lines go (with the run's duration, kept out of the files).
    verify : hash every finished part against its record before it is kept (by default
        only the parts a complete manifest did not list: those of a killed run).

    Returns the manifest (also written to ``results/_manifest.json``).

    Raises
    ------
    SimulationInterrupted
        On Ctrl-C; the finished chunks stay and a rerun resumes from them.
    """
    if engine not in ("local", "dask"):
        raise InputError(f"--engine: expected local or dask, got {engine!r}")
    out = Path(out_dir).absolute()
    cases_path = out / "cases.parquet"
    n_cases = store.check_cases_file(cases_path)
    chunks = store.plan_chunks(n_cases, settings.chunk_size)
    try:
        return _run(out, n_cases, chunks, settings, engine, scheduler, log, verify)
    except KeyboardInterrupt:
        raise SimulationInterrupted(interrupted_line(out, chunks)) from None


def interrupted_line(out: Path, chunks: list[tuple[int, int, int]]) -> str:
    """The one line of an interrupted run: the chunks a rerun will resume from, counted
    by the rule the rerun applies (:func:`pipeline.montecarlo.store.done_chunks`: a record
    whose parts agree with it; a part written without its record is computed again)."""
    kept = len(store.done_chunks(out, chunks))
    return (f"interrupted: {kept} of {len(chunks)} chunks finished; a rerun resumes from them "
            f"and computes the other {len(chunks) - kept}")


def _run(out: Path, n_cases: int, chunks: list[tuple[int, int, int]],
         settings: SimulationSettings, engine: str, scheduler: str | None,
         log: Callable[[str], None], verify: bool = False) -> dict[str, Any]:
    cases_path = out / "cases.parquet"
    # The content hash reads the whole cases file (hashlib and the reads release the GIL):
    # on another core while the pilot loads the compiled kernel and runs.
    with ThreadPoolExecutor(max_workers=1) as pool:
        entry = pool.submit(cases_entry, cases_path)
        grids = band_grids_from_pilot(cases_path, settings.band_points,
                                      settings.band_points_normalized, settings.band_bins,
                                      settings.mode, settings.post_inflation,
                                      settings.band_relative_accuracy)
    plan = {"cases": entry.result(), "n_cases": n_cases,
            "settings": asdict(settings), "grids": asdict(grids),
            "band_part_fields": list(BAND_PART_FIELDS),
            "code": code_digest(PACKAGE_ROOT, SIMULATION_SOURCES)}
    listed = store.prepare(out, plan)
    done = store.done_chunks(out, chunks, listed, verify=verify, log=log)
    todo = [(str(cases_path), str(out), i, lo, hi, asdict(grids), settings.n_highest)
            for i, lo, hi in chunks if i not in done]
    if done:
        log(f"simulate: resuming: {len(done)} of {len(chunks)} chunks already done")
    start = time.perf_counter()
    progress = Progress(n_cases, sum(hi - lo for i, lo, hi in chunks if i in done),
                        len(chunks), len(done), "simulate")
    try:
        if engine == "local":
            summaries = run_local(todo, progress)
        else:
            summaries = run_dask(todo, progress, scheduler=scheduler)
    finally:
        progress.close()
    elapsed = time.perf_counter() - start

    ordered = [summaries[i] if i in summaries else
               read_chunk_summary(out / "results" / store.part_name(i), lo, settings.n_highest)
               for i, lo, _ in chunks]
    counts: dict[str, int] = {}
    for summary in ordered:  # first seen first, as the parts are read in order
        for name, count in summary.status_counts.items():
            counts[name] = counts.get(name, 0) + count
    select_histories(out, ordered, settings.n_highest, settings.n_random, settings.seed,
                     settings.history_points, settings.mode, settings.post_inflation)
    total = sum(counts.values())
    if total != n_cases:
        raise RuntimeError(f"simulate: {total} result rows for {n_cases} cases")
    # Another run on this folder with other settings would have replaced the plan and
    # parts: no manifest then, never a mixed dataset.
    if store.read_plan(out) != json.loads(json.dumps(plan)):
        raise InputError(f"{out / 'results' / '_plan.json'}: replaced by another simulate run "
                         "with other settings on this folder; rerun simulate when it has ended")
    manifest = {
        "complete": True, "n_cases": n_cases, "n_chunks": len(chunks),
        "parts": [store.part_name(i) for i, _, _ in chunks],
        "status_counts": counts, "plan": plan,
        "records": store.chunk_records(out, chunks),
        "histories": parquet_record(out / "histories.parquet", consecutive=False),
    }
    store.write_manifest(out, manifest)
    summary = ", ".join(f"{name} {count}" for name, count in sorted(counts.items()))
    log(f"simulate: {n_cases} cases in {len(chunks)} chunks ({len(todo)} run now on {engine}, "
        f"{elapsed:.1f} s): {summary}")
    return manifest
