"""A small synthetic output folder in the exact format the Monte Carlo stages write.

``write_envelope_fixture(DIR)`` writes experiment.json, cases.parquet, results/ (two parts
and a manifest), histories.parquet, envelope.json, envelope.parquet, convergence.csv and
sensitivity.csv; optionally a Sobol' file and the test-data metrics and figures. The
inputs are synthetic (lognormal peak forces driven by the sampled inputs, analytic force
histories); envelope.json, envelope.parquet, convergence.csv and sensitivity.csv are
computed and written by the envelope stage's own functions
(:mod:`pipeline.montecarlo.envelope`), so a change of their keys or columns reaches the
tests of their readers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.montecarlo.band_table import bands_frame
from pipeline.montecarlo.envelope import (
    convergence_table,
    envelope_metrics,
    sensitivity_table,
    write_envelope_files,
)
from pipeline.model import PAPER_X0
from pipeline.montecarlo.bands import BandGrids
from pipeline.stats import QuantileBands

from pipeline.contracts.plan import cases_entry
from tests.fixtures_calibration import calibration_contract

FAILED_STATUSES = ("collapsed", "stalled", "not_inflated_by_t_max")
#: Inputs of the synthetic Sobol' file, in its order.
SOBOL_INPUTS = ("altitude_m", "mach", "c_d_factor", "b_x", "r0", "parachute_mass_kg")


def _experiment(name: str, n: int, seed: int) -> dict:
    experiment = {
        "name": name,
        "description": "Synthetic disk-gap-band deployment for tests.",
        "kind": "dimensional",
        "parachute": {
            "type": "disk_gap_band",
            "d0_m": 12.19,
            "mass_kg": {"dist": "truncated_normal", "mean": 14.1, "std": 0.42, "low": 12.8, "high": 15.4},
            "rp_over_d0": 0.35,
        },
        "forebody": {"mass_kg": 104.1},
        "deployment": {
            "altitude_m": {"dist": "truncated_normal", "mean": 42700.0, "std": 1000.0,
                           "low": 39700.0, "high": 45700.0},
            "mach": {"dist": "uniform", "low": 1.8, "high": 2.0},
            "trajectory_angle_deg": 0.0,
        },
        "coefficients": {
            "c_d_factor": {"dist": "lognormal", "median": 1.0, "sigma_log": 0.12},
            "c_r_over_c_d": 0.77,
            "b_x": {"dist": "uniform", "low": 0.25, "high": 1.0},
            "r0": {"dist": "triangular", "low": 0.2, "mode": 0.25, "high": 0.3},
        },
        "numerics": {"rtol": 1e-8, "atol": 1e-10, "t_max": 1e4},
        "sampling": {"method": "monte_carlo", "n": n, "seed": seed},
        "correlations": [["deployment.altitude_m", "deployment.mach", 0.5]],
        "notes": ["synthetic test folder"],
    }
    columns = {"parachute.mass_kg": "parachute_mass_kg", "deployment.altitude_m": "altitude_m",
               "deployment.mach": "mach", "coefficients.c_d_factor": "c_d_factor",
               "coefficients.b_x": "b_x", "coefficients.r0": "r0"}
    experiment["dispersions"] = {}
    for path, column in columns.items():
        section, leaf = path.split(".")
        experiment["dispersions"][path] = {**experiment[section][leaf], "column": column}
    return experiment


def _histories(t_i: np.ndarray, fx: np.ndarray, r0: np.ndarray, s: np.ndarray) -> np.ndarray:
    """f_x / fx_max and r_c at normalised times s (rows: cases): peak 1 at s = 0.85."""
    s_peak, k = 0.85, 3.0
    u = s[np.newaxis, :] / s_peak
    g = u**k * np.exp(k * (1.0 - u))
    f = fx[:, np.newaxis] * g
    r_c = r0[:, np.newaxis] + (1.0 - r0[:, np.newaxis]) * s[np.newaxis, :] ** 2
    return f, r_c


def _band_frame(f_ok: np.ndarray, force_ok: np.ndarray, t_i: np.ndarray, t_scale: np.ndarray,
                s_grid: np.ndarray) -> pd.DataFrame:
    """envelope.parquet of the inflated cases' histories, by the envelope stage's band table.

    Histories (rows: cases, on ``s_grid`` = t / t_i) are put on the run's grids as the
    simulation does: NaN after a case's inflation, time axes to 1.5 times the longest
    inflation, force bins to twice the largest peak.
    """
    grids = BandGrids(t_star_max=1.5 * float(t_i.max()), time_s_max=1.5 * float((t_i * t_scale).max()),
                      fx_max=2.0 * float(f_ok.max()), force_N_max=2.0 * float(force_ok.max()),
                      band_points=101, band_points_normalized=s_grid.size, band_bins=2000)

    def on_grid(values: np.ndarray, end: np.ndarray, grid: np.ndarray) -> np.ndarray:
        out = np.full((values.shape[0], grid.size), np.nan)
        for j in range(values.shape[0]):
            inside = grid <= end[j]
            out[j, inside] = np.interp(grid[inside] / end[j], s_grid, values[j])
        return out

    histories = {
        "t_star/f_x": on_grid(f_ok, t_i, grids.axis("t_star")),
        "time_s/force_N": on_grid(force_ok, t_i * t_scale, grids.axis("time_s")),
        "t_normalized/f_x": f_ok,
        "t_normalized/force_N": force_ok,
    }
    accumulators = {}
    for key, values in histories.items():
        axis, quantity = key.split("/")
        accumulators[key] = QuantileBands(grids.edges(quantity), grids.axis(axis).size).add(values)
    return bands_frame(grids, accumulators)


def _write_results(d: Path, results: pd.DataFrame) -> None:
    """results/ as the simulation leaves it: two parts and the manifest, written last."""
    (d / "results").mkdir(exist_ok=True)
    half = len(results) // 2
    parts = [results.iloc[:half], results.iloc[half:]]
    for i, part in enumerate(parts):
        part.to_parquet(d / "results" / f"part-{i:05d}.parquet", index=False)
    plan = {"cases": cases_entry(d / "cases.parquet"), "n_cases": len(results),
            "settings": {"mode": "continued", "post_inflation": 1.0}}
    (d / "results" / "_plan.json").write_text(json.dumps(plan))
    (d / "results" / "_manifest.json").write_text(json.dumps(
        {"parts": [f"part-{i:05d}.parquet" for i in range(len(parts))], "n_cases": len(results),
         "complete": True, "plan": plan}))


def _write_histories(d: Path, rng: np.random.Generator, results: pd.DataFrame, cases: pd.DataFrame,
                     ok: np.ndarray, s_grid: np.ndarray, curves: dict, n_random: int, n_highest: int) -> tuple:
    """histories.parquet: the highest-load cases and a random sample; returns (frame, highest ids)."""
    t_i, f_all, r_all, force_all, t_scale = (curves[k] for k in ("t_i", "f_x", "r_c", "force_N", "t_scale"))
    ok_ids = cases["case_id"].to_numpy()[ok]
    peak = results["peak_force_N"].to_numpy()
    highest = ok_ids[np.argsort(peak[ok])[::-1][:n_highest]]
    rest = np.setdiff1d(ok_ids, highest)
    random_ids = np.sort(rng.choice(rest, size=min(n_random, rest.size), replace=False))
    rows = []
    for selection, ids in (("highest_load", highest), ("random", random_ids)):
        for cid in ids:
            t = s_grid * t_i[cid]
            rows.append(pd.DataFrame({
                "case_id": np.int64(cid), "selection": selection, "t": t,
                "time_s": t * t_scale[cid], "t_normalized": s_grid, "x_f": 0.9 * t,
                "dxf_dt": 0.9, "r_c": r_all[cid], "drc_dt": np.gradient(r_all[cid], t),
                "gamma_rad": 0.0, "f_x": f_all[cid], "force_N": force_all[cid],
                "x0": cases["x0"].iloc[cid], "rp_m": cases["rp_m"].iloc[cid],
            }))
    histories = pd.concat(rows, ignore_index=True)
    histories.to_parquet(d / "histories.parquet", index=False)
    return histories, highest


def _write_sobol(d: Path, name: str) -> None:
    """DIR/../sobol/<name>.json with made-up indices."""
    sdir = d.parent / "sobol"
    sdir.mkdir(parents=True, exist_ok=True)
    names = list(SOBOL_INPUTS)
    s1 = dict(zip(names, [0.05, 0.25, 0.55, 0.08, 0.01, 0.0]))
    st = {k: v + 0.03 for k, v in s1.items()}
    conf = {k: 0.02 for k in names}
    block = {"S1": s1, "ST": st, "S1_conf": conf, "ST_conf": conf}
    for key in ("S1", "ST"):
        block[f"{key}_settled"] = {k: 2 * conf[k] <= abs(v) for k, v in block[key].items()}
    # Like the sobol stage's file: the indices of ln(output), and the correlations its
    # independent design leaves out.
    (sdir / f"{name}.json").write_text(json.dumps({
        "ln_peak_force_N": block, "ln_inflation_time_s": block, "experiment": name,
        "output_transform": "ln: the indices decompose the variance of the natural logarithm of each output",
        "correlations_ignored": [["deployment.altitude_m", "deployment.mach", 0.5]]}))


def _write_testdata(root: Path) -> None:
    """<root>/metrics/comparison.json, calibration.json and the comparison figures."""
    (root / "metrics").mkdir(parents=True, exist_ok=True)
    stat = {"n": 6, "mean_log_ratio": -0.031, "std_log_ratio": 0.142}
    comparison = {
        "t_inflation": {"disk_gap_band": stat, "ringsail": {"n": 3, "mean_log_ratio": 0.12,
                                                            "std_log_ratio": 0.2},
                        "all": {"n": 9, "mean_log_ratio": 0.02, "std_log_ratio": 0.17}},
        "fx_max": {"disk_gap_band": stat, "all": stat},
        # exp(|mean| + k_sigma std) of the log ratios, as the compare stage defines it.
        "symmetric_band_factor": {"k_sigma": 2.0, "t_inflation": math.exp(0.02 + 2 * 0.17),
                              "fx_max": math.exp(0.031 + 2 * 0.142)},
    }
    (root / "metrics" / "comparison.json").write_text(json.dumps(comparison))
    (root / "metrics" / "calibration.json").write_text(json.dumps(calibration_contract(
        c_r_over_c_d=0.78, c_r_over_c_d_ci95=[0.74, 0.82], c_r_over_c_d_lsq=0.775,
        c_r_over_c_d_lsq_ci95=[0.75, 0.80], n_points=6)))
    cdir = root / "outputs" / "compare"
    cdir.mkdir(parents=True, exist_ok=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    for fig_name in ("fig4_dgb_inflation_time", "fig5_all_types_inflation_time", "fig6_peak_force"):
        fig, ax = plt.subplots(figsize=(2, 2))
        ax.plot([0, 1], [0, 1])
        fig.savefig(cdir / f"{fig_name}.png")
        plt.close(fig)


def write_envelope_fixture(
    out_dir: str | Path,
    n: int = 2000,
    seed: int = 0,
    name: str = "fixture",
    n_random_histories: int = 12,
    n_highest_histories: int = 3,
    sobol: bool = False,
    testdata_root: str | Path | None = None,
    n_failed: int | None = None,
) -> dict:
    """Write a synthetic output folder DIR; return a dict of what went in.

    Parameters
    ----------
    out_dir : path
        The folder DIR (created).
    n : int
        Number of cases [-]; about 2 % fail, unless ``n_failed`` says how many.
    seed : int
        Seed of numpy's generator [-].
    name : str
        Experiment name.
    n_random_histories, n_highest_histories : int
        Cases in histories.parquet of each selection [-].
    sobol : bool
        Also write DIR/../sobol/<name>.json.
    testdata_root : path, optional
        If given, also write <root>/metrics/comparison.json, <root>/metrics/calibration.json
        and <root>/outputs/compare/fig*.png.

    Returns
    -------
    dict
        ``dir``, ``envelope`` (the envelope.json content), ``results``, ``cases``,
        ``histories``, ``highest_case_id``.
    """
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    experiment = _experiment(name, n, seed)
    (d / "experiment.json").write_text(json.dumps(experiment, indent=2))

    case_id = np.arange(n, dtype=np.int64)
    z_alt = np.clip(rng.standard_normal(n), -3, 3)
    altitude = 42700.0 + 1000.0 * z_alt
    mach = 1.8 + 0.2 * rng.random(n)
    c_d_factor = np.exp(0.12 * rng.standard_normal(n))
    b_x = 0.25 + 0.75 * rng.random(n)
    r0 = rng.triangular(0.2, 0.25, 0.3, n)
    mass = np.clip(14.1 + 0.42 * rng.standard_normal(n), 12.8, 15.4)
    sound = 320.0
    velocity = mach * sound
    density = 2.7114e-3 * np.exp(-(altitude - 42700.0) / 7000.0)
    q0 = 0.5 * density * velocity**2
    rp = np.full(n, 0.35 * 12.19)
    sp = math.pi * rp**2
    x0 = np.full(n, PAPER_X0)
    cases = pd.DataFrame({
        "case_id": case_id, "parachute_type": "disk_gap_band", "d0_m": 12.19,
        "parachute_mass_kg": mass, "forebody_mass_kg": 104.1, "altitude_m": altitude,
        "mach": mach, "c_d_factor": c_d_factor, "c_r_over_c_d": 0.77, "b_x": b_x, "r0": r0,
        "velocity_m_s": velocity, "density_kg_m3": density, "dynamic_pressure_Pa": q0,
        "rp_m": rp, "sp_m2": sp, "k_t": 134.0, "k_p": 16.0, "k_c": 8.0,
        "c_d": 1.1 * c_d_factor, "c_r": 0.77 * 1.1 * c_d_factor, "froude": 95.0, "x0": x0,
    })
    cases.to_parquet(d / "cases.parquet", index=False)

    # Outputs: f_x0 rises with C_D and B_x, t_i* falls with C_D; lognormal scatter.
    fx = 1.6 * c_d_factor**0.8 * (1.0 + 0.3 * (b_x - 0.625)) * np.exp(0.05 * rng.standard_normal(n))
    t_i = 8.0 * c_d_factor**-0.5 * np.exp(0.08 * rng.standard_normal(n))
    status = np.full(n, "inflated", dtype=object)
    failed = rng.random(n) < 0.02
    if n_failed is not None:
        failed = np.zeros(n, dtype=bool)
        failed[rng.choice(n, n_failed, replace=False)] = True
    status[failed] = rng.choice(FAILED_STATUSES, size=int(failed.sum()))
    ok = ~failed
    t_scale = rp / velocity
    results = pd.DataFrame({
        "case_id": case_id, "status": status.astype(str),
        "t_inflation": np.where(ok, t_i, np.nan), "fx_max": np.where(ok, fx, np.nan),
        "t_fx_max": np.where(ok, 0.85 * t_i, np.nan), "t_end": np.where(ok, t_i, 50.0),
        "x_f_end": np.where(ok, 0.9 * t_i, 40.0), "velocity_ratio_end": 0.8,
        "r_c_end": np.where(ok, 1.0, 0.1), "gamma_end_rad": 0.0, "fx_end": np.where(ok, 0.8 * fx, 0.0),
        "n_steps": np.int64(100), "n_rejected": np.int64(3), "n_rhs": np.int64(620),
    })
    results["inflation_time_s"] = results["t_inflation"] * t_scale
    results["peak_force_N"] = results["fx_max"] * q0 * sp
    results["time_of_peak_s"] = results["t_fx_max"] * t_scale
    results["inflation_distance_m"] = results["x_f_end"] * rp
    results["velocity_at_inflation_m_s"] = np.where(ok, 0.8 * velocity, np.nan)
    _write_results(d, results)

    # Force histories, on t / t_i.
    s_grid = np.linspace(0.0, 1.0, 81)
    f_all, r_all = _histories(t_i, fx, r0, s_grid)
    force_all = f_all * (q0 * sp)[:, np.newaxis]
    bands = _band_frame(f_all[ok], force_all[ok], t_i[ok], t_scale[ok], s_grid)
    curves = {"t_i": t_i, "f_x": f_all, "r_c": r_all, "force_N": force_all, "t_scale": t_scale}
    histories, highest = _write_histories(d, rng, results, cases, ok, s_grid, curves,
                                          n_random_histories, n_highest_histories)

    envelope = envelope_metrics(results, seed=seed)
    inputs = [spec["column"] for spec in experiment["dispersions"].values()]
    write_envelope_files(d, envelope, bands, convergence_table(results),
                         sensitivity_table(cases, results, inputs))
    if sobol:
        _write_sobol(d, name)
    if testdata_root is not None:
        _write_testdata(Path(testdata_root))
    return {
        "dir": d, "envelope": envelope, "results": results, "cases": cases,
        "histories": histories, "highest_case_id": int(highest[0]), "bands": bands,
    }
