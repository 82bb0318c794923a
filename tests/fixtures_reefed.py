"""A synthetic reefed output folder: :func:`tests.fixtures_envelope.write_envelope_fixture`
with two reefed stages whose per-stage results are built so that their statistics are
known by construction.

Construction (``n`` cases, none failed):

- stage 1: ``n_skipped`` cases skip it, ``n_released`` are released before reaching it,
  the rest reach it; its peak forces over the opened cases (reached or released) are
  1, 2, ..., n_opened N in a random order, so the k-th order statistic is k N; its line
  tension on the reached cases is the peak over 100;
- stage 2: every case reaches it; the cases that skipped stage 1 have the highest loads
  (5000 N and above), every other case below 2000 N; line tension the peak over 100;
- full: between 3000 and 4000 N; so the whole history's peak is set by stage 2 in the
  skipped cases and by the full stage in every other one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.montecarlo.envelope import (
    convergence_table,
    envelope_metrics,
    sensitivity_table,
    write_envelope_files,
)
from tests.fixtures_envelope import _write_results, write_envelope_fixture

#: experiment.json's reefing section of the fixture (two reefed stages and the cross-check).
REEFING = {
    "time_origin": "line_stretch",
    "stages": [
        {"drag_area_ratio": {"dist": "uniform", "low": 0.05, "high": 0.07}, "reefing_ratio": None,
         "disreef_time_s": {"dist": "truncated_normal", "mu": 4.0, "sigma": 0.2, "low": 3.4, "high": 4.6},
         "skip_probability": 0.015},
        {"drag_area_ratio": 0.22, "reefing_ratio": None, "disreef_time_s": 8.0, "skip_probability": 0.0},
    ],
    "cross_check": {"fill_constants": [8.0, 8.0, 8.0], "opening_exponents": [2.0, 1.0, 1.0],
                    "overinflation": [1.1, 1.1, 1.0], "overinflation_ramp_s": [0.5, 0.5, 0.0],
                    "velocity_exponent": 1.0},
}


def reefed_stage_columns(n: int, status: np.ndarray, rng: np.random.Generator, n_skipped: int = 60,
                         n_released: int = 40) -> tuple[pd.DataFrame, dict]:
    """The per-stage result columns of the module's construction, and what went in
    (``skipped``, ``released`` case indices, the stage loads)."""
    ok = np.asarray(status) == "inflated"
    order = rng.permutation(np.flatnonzero(ok))
    skipped, released = np.sort(order[:n_skipped]), np.sort(order[n_skipped:n_skipped + n_released])
    st1 = np.full(n, "reached", dtype=object)
    st1[skipped], st1[released], st1[~ok] = "skipped", "released_before_reached", "not_reached"
    st2 = np.full(n, "reached", dtype=object)
    st2[~ok] = "not_reached"
    opened1 = np.isin(st1, ("reached", "released_before_reached"))
    f1 = np.full(n, np.nan)
    f1[opened1] = rng.permutation(int(opened1.sum())) + 1.0
    f2 = 1000.0 + 999.0 * rng.random(n)
    f2[skipped] = 5000.0 + 1000.0 * rng.random(n_skipped)
    f2[~ok] = np.nan
    full = np.where(ok, 3000.0 + 1000.0 * rng.random(n), np.nan)
    columns = pd.DataFrame({
        "reefed_1_status": st1.astype(str), "reefed_1_peak_force_N": f1,
        "reefed_1_time_of_peak_s": np.where(opened1, 0.5, np.nan),
        "reefed_1_line_tension_N": np.where(st1 == "reached", f1 / 100.0, np.nan),
        "reefed_2_status": st2.astype(str), "reefed_2_peak_force_N": f2,
        "reefed_2_time_of_peak_s": np.where(ok, 4.5, np.nan),
        "reefed_2_line_tension_N": np.where(st2 == "reached", f2 / 100.0, np.nan),
        "reefed_3_status": "none", "reefed_3_peak_force_N": np.nan,
        "full_peak_force_N": full, "full_time_of_peak_s": np.where(ok, 9.0, np.nan),
        "peak_stage": np.where(np.isin(np.arange(n), skipped), "reefed_2", "full"),
    })
    peak = np.fmax(np.fmax(f1, f2), full)
    return columns, {"skipped": skipped, "released": released, "f1": f1, "f2": f2, "full": full, "peak": peak}


#: The fixture histories' stages on t / t_i: (stage code, start, reached, release, r_r).
HISTORY_STAGES = ((1, 0.0, 0.1, 0.3, 0.245), (2, 0.3, 0.4, 0.6, 0.469))


def reefed_histories(histories: pd.DataFrame) -> pd.DataFrame:
    """The fixture's histories as reefed ones: r_c rises to each stage's r_r, is held there
    (phase 2) until the release, then the full opening rises to 1 (``stage`` 0)."""
    h = histories.copy()
    s = h["t_normalized"].to_numpy(dtype=float)
    r_c, stage, phase = np.empty_like(s), np.zeros(s.size, dtype=np.int64), np.zeros(s.size, dtype=np.int64)
    start_r = 0.2
    for code, start, reached, release, r_r in HISTORY_STAGES:
        inside = (s >= start) & (s < release)
        rising = inside & (s < reached)
        r_c[rising] = start_r + (r_r - start_r) * (s[rising] - start) / (reached - start)
        r_c[inside & ~rising] = r_r
        stage[inside], phase[inside & ~rising] = code, 2
        start_r = r_r
    last = s >= HISTORY_STAGES[-1][3]
    r_c[last] = start_r + (1.0 - start_r) * (s[last] - HISTORY_STAGES[-1][3]) / (1.0 - HISTORY_STAGES[-1][3])
    h["r_c"], h["stage"], h["phase"] = r_c, stage, phase
    return h


def write_reefed_fixture(out_dir: str | Path, n: int = 4000, seed: int = 3, n_skipped: int = 60,
                         n_released: int = 40, **kwargs) -> dict:
    """Write the reefed output folder DIR; return what went in (as
    :func:`write_envelope_fixture`, with ``stage_inputs`` of :func:`reefed_stage_columns`)."""
    fx = write_envelope_fixture(out_dir, n=n, seed=seed, n_failed=0, **kwargs)
    d = Path(fx["dir"])
    rng = np.random.default_rng(seed + 1)
    results, cases = fx["results"].copy(), fx["cases"].copy()
    columns, built = reefed_stage_columns(n, results["status"].to_numpy(), rng, n_skipped, n_released)
    results = pd.concat([results, columns], axis=1)
    results["peak_force_N"] = np.where(results["status"] == "inflated", built["peak"], np.nan)
    cases["trajectory_angle_deg"] = 0.0
    cases["reefed_1_drag_area_ratio"], cases["reefed_2_drag_area_ratio"] = 0.06, 0.22
    cases["reefed_1_disreef_time_s"], cases["reefed_2_disreef_time_s"] = 4.0, 8.0
    cases["reefed_1_skipped"] = np.isin(np.arange(n), built["skipped"])
    cases["reefed_2_skipped"] = False
    cases.to_parquet(d / "cases.parquet", index=False)
    experiment = json.loads((d / "experiment.json").read_text())
    experiment["reefing"] = REEFING
    (d / "experiment.json").write_text(json.dumps(experiment, indent=2))
    _write_results(d, results)
    histories = reefed_histories(fx["histories"])
    histories.to_parquet(d / "histories.parquet", index=False)
    envelope = envelope_metrics(results, seed=seed)
    inputs = [spec["column"] for spec in experiment["dispersions"].values()]
    bands = stage_bands(fx["bands"])
    write_envelope_files(d, envelope, bands, convergence_table(results),
                         sensitivity_table(cases, results, inputs))
    return {**fx, "envelope": envelope, "results": results, "cases": cases, "stage_inputs": built,
            "histories": histories, "bands": bands,
            "experiment": experiment}


#: The per-stage t / t_i bands of the fixture: the whole case's, scaled by these factors.
STAGE_BAND_FACTORS = {"reefed_1": 0.9, "reefed_2": 1.1, "full": 0.4}


def stage_bands(bands: pd.DataFrame) -> pd.DataFrame:
    """envelope.parquet's bands with a reefed experiment's per-stage t / t_i bands
    (``t_normalized_<stage>``): the whole case's t / t_i rows, their values times
    :data:`STAGE_BAND_FACTORS` (the construction's, so that the stages differ)."""
    whole = bands[bands["axis"] == "t_normalized"]
    percentiles = [c for c in bands.columns if c.startswith("p") and c[1:2].isdigit()]
    rows = []
    for stage, factor in STAGE_BAND_FACTORS.items():
        part = whole.assign(axis=f"t_normalized_{stage}")
        part[percentiles] = part[percentiles] * factor
        rows.append(part)
    return pd.concat([bands, *rows], ignore_index=True)
