"""A quick look at an experiment: sample, simulate, envelope and report of a few hundred
cases into one folder, outside DVC, in seconds once numba's cache exists.

Too few cases for the design load (its 99.865 %/90 % order-statistic limit needs 1705,
:func:`pipeline.stats.design_load.design_load_cases_required`): the envelope gives
``design_load_N`` null with the reason, and the report's first line says "quick look: no
design load" with it. The distribution, the bands and the model-only percentiles are
there to look at; the Sobol' indices are not computed (the sobol stage's N (d + 2)
extra cases are the DVC pipeline's, ``sobol.n_base``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

from pipeline import io
from pipeline.experiments.sampling import run_sample
from pipeline.montecarlo.envelope import envelope_line, write_envelope
from pipeline.montecarlo.simulate import simulate, simulate_stage_settings
from pipeline.report import write_report
from pipeline.stats.keys import DESIGN_LOAD_QUANTITY_KEY, DESIGN_LOAD_REASON_KEY, design_load_key

__all__ = ["QUICK_N", "quick_look", "quick_mark"]

#: Cases of a quick look: a power of two (Sobol' balance), far below the design load's 1705.
QUICK_N = 256


def quick_mark(envelope: dict) -> str:
    """The first line of a quick look's report: "quick look: no design load" and why, or,
    for a quick look large enough to have one, that it is a quick look all the same."""
    quantity = envelope[DESIGN_LOAD_QUANTITY_KEY]
    if envelope.get(design_load_key(quantity)) is None:
        reason = envelope.get(DESIGN_LOAD_REASON_KEY) or "not computed"
        return f"**quick look: no design load** ({reason}). Not a DVC output: rerun `dvc repro` for the design load."
    return (f"**quick look** ({envelope['n_cases']} cases, outside DVC: no Sobol' indices; the design load below "
            "is this run's, not the pipeline's).")


def quick_look(experiment_path: str | os.PathLike, out_dir: str | os.PathLike, n: int = QUICK_N,
               seed: int | None = None, params_path: str | os.PathLike = "params.yaml",
               calibration_path: str | os.PathLike | None = None,
               comparison_path: str | os.PathLike | None = None,
               model_form_path: str | os.PathLike | None = None,
               metrics_dir: str | os.PathLike | None = "metrics",
               log: Callable[[str], None] = print) -> Path:
    """Run a quick look of an experiment into ``out_dir`` (see the module notes).

    Parameters
    ----------
    experiment_path : the experiment YAML.
    out_dir : the folder written: cases.parquet, experiment.json, results/, bands/,
        histories.parquet, envelope.json, envelope.parquet, convergence.csv,
        sensitivity.csv, report.md and figures/, as the DVC stages write them.
    n, seed : cases and seed (default :data:`QUICK_N`, the experiment's seed).
    params_path : the parameters file (its ``simulate`` section).
    calibration_path, comparison_path, model_form_path : as for the sample stage.
    metrics_dir : folder of comparison.json and calibration.json for the report.
    log : where each step's line goes, with its time [s].

    Returns
    -------
    Path of the report, whose first line is :func:`quick_mark`.
    """
    out = Path(out_dir)
    start = time.perf_counter()
    log(run_sample(experiment_path, out, calibration_path, n=n, seed=seed, comparison_path=comparison_path,
                   model_form_path=model_form_path))
    simulate(out, simulate_stage_settings(params_path, out), log=log)
    envelope = write_envelope(out)
    log(envelope_line(envelope))
    # no Sobol' indices: the report is pointed at a file the quick look never writes, not at
    # a DVC run's indices of another n
    report = write_report(out, sobol_path=out / "sobol.json", metrics_dir=metrics_dir)
    io.write_text(report, quick_mark(envelope) + "\n\n" + report.read_text())
    log(f"quick: {n} cases in {time.perf_counter() - start:.1f} s -> {report}")
    return report
