"""Load envelopes of a finished simulation: statistics, force-history bands, convergence
and rank-correlation sensitivity.

Statistics are over the cases that inflated; the others are counted by status and stated
beside every summary (``n_failed``). The design load counts each failure as an
exceedance (the conservative reading, :mod:`pipeline.stats.design_load`); the limit over
the inflated cases alone is ``design_load_inflated_only_N``.

The distribution-free tolerance limits (Wilks) assume independent random cases. With Latin
hypercube or scrambled Sobol' sampling the cases are not independent; the empirical
distribution then converges at least as fast as for random sampling, so the limits are
used as stated, and the report says which sampling produced them.

Model form: with a ``model_form`` section the results' ``peak_force_N`` is the model's
peak force times the case's model-form factor (:mod:`pipeline.physics.model_form`), and
``design_load_N`` is the design-load statistic of it; ``design_load_model_only_N`` is the
same statistic of ``peak_force_model_N``, the model's alone. A factored quantity (the
load, the inflation time, the load factors) has no mean or variance: its summary gives
only the statistics that exist (:func:`pipeline.stats.existence.existing_statistics`; those
that do not are not computed either), and ``moments_existence`` says per quantity why its
moments are given or left out (under the reconstruction scheme the inflation time carries
no factor and keeps them: :mod:`pipeline.stats.existence`).
Where the experiment record says ``design_load_available: false``, ``design_load_N`` is
null with the record's reason. Cases flagged outside the test data
(``outside_data_range`` of cases.parquet) are counted over all cases and among those at
or above the design load, the cases that set it.

A reefed experiment (a case of its results has a ``reefed_1_status`` other than ``none``)
has no design load: the evidence carries to none of its stages
(:data:`pipeline.stats.design_load.REEFED_NO_DESIGN_LOAD_REASON`); its envelope.json adds
``stages``, ``peak_stage`` and ``skipped_share_of_highest``
(:mod:`pipeline.montecarlo.stage_envelope`). An unreefed experiment's is as before.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.errors import InputError
from pipeline.contracts.experiment import ExperimentRecord, read_experiment_record
from pipeline.montecarlo.band_table import band_table
from pipeline.montecarlo.store import read_results, result_columns_present
from pipeline.outputs.folder import (
    BAND_UNITS,
    band_unit_columns,
)
from pipeline.stats import (
    bootstrap_percentile_ci,
    convergence,
    percentile_ci_order_statistics,
    summarize,
)
from pipeline.stats.status import status_counts, values_with_status
from pipeline.stats.design_load import (
    C_X_PLAUSIBLE_MAX,
    DESIGN_LOAD_BASIS,
    DESIGN_LOAD_INFLATED_ONLY_STATISTIC,
    DESIGN_LOAD_STATISTIC,
    REEFED_NO_DESIGN_LOAD_REASON,
    design_load_convergence,
    design_load_value,
)
from pipeline.stats.envelope import DEFAULT_TOLERANCE
from pipeline.stats.existence import MOMENTS_EXIST_REASON, NO_MOMENTS_REASON, existing_statistics, factor_df
from pipeline.stats.keys import (
    BOOTSTRAP,
    CONVERGENCE_KEY,
    DESIGN_LOAD_INFLATED_ONLY_KEY,
    PLAUSIBILITY_KEY,
    PRICE_OF_EVIDENCE_KEY,
    UNCERTAINTY_SCHEME_KEY,
    DESIGN_LOAD_BASIS_KEY,
    DESIGN_LOAD_MODEL_ONLY_KEY,
    DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY,
    DESIGN_LOAD_QUANTITY_KEY,
    DESIGN_LOAD_REASON_KEY,
    DESIGN_LOAD_STATISTIC_KEY,
    MOMENTS_EXISTENCE_KEY,
    FAILURES_AS_EXCEEDANCES,
    FRACTION_OUTSIDE_KEY,
    MODEL_FORM_KEY,
    N_CASES_KEY,
    NOT_APPLICABLE_KEY,
    OUTSIDE_AT_DESIGN_LOAD_KEY,
    PEAK_STAGE_KEY,
    SKIPPED_SHARE_KEY,
    STAGES_KEY,
    STATUS_COUNTS_KEY,
    design_load_key,
    percentile_ci_key,
    percentile_key,
    rank_key,
    tolerance_key,
)
from pipeline.stats.price_of_evidence import design_load_by_test_count
from pipeline.stats.order_statistics import Sample, tolerance_upper_index, tolerance_upper_limit
from pipeline.stats.sensitivity import rank_correlations
from pipeline.montecarlo import stage_envelope

#: The quantities of the envelope, with their units (``peak_force_model_N`` where the
#: results have it: the model's peak force before its model-form factor).
QUANTITIES = {"peak_force_N": "N", "peak_force_model_N": "N", "fx_max": "1", "inflation_time_s": "s",
              "t_inflation": "1", "opening_load_factor": "1", "opening_load_factor_model": "1",
              "payload_load_factor": "1", "payload_load_factor_model": "1"}
#: The quantities of convergence.csv (the load factors are the load over a per-case scale).
CONVERGENCE_QUANTITIES = ("peak_force_N", "peak_force_model_N", "fx_max", "inflation_time_s", "t_inflation")
#: The quantities that carry a model-form factor, and which ("force" or "time").
FACTORED = {"peak_force_N": "force", "inflation_time_s": "time", "opening_load_factor": "force",
            "payload_load_factor": "force"}

#: The results column that says the model-form factors were applied.
MODEL_FORM_COLUMN = "model_form_factor"
#: The results column of each kind of factor.
FACTOR_COLUMNS = {"force": MODEL_FORM_COLUMN, "time": "model_form_time_factor"}
#: At most this many case ids of flagged cases at the design load are listed.
MAX_LISTED_CASES = 20
#: Percentiles that get a 95 % confidence interval.
CI_PERCENTILES = (50.0, 90.0, 95.0, 99.0, 99.865)
def summarize_quantity(values: np.ndarray, status: np.ndarray, seed: int = 0,
                       df: float = math.inf) -> dict[str, Any]:
    """Summary, percentile intervals and tolerance limits of one result column.

    Parameters
    ----------
    values : numpy.ndarray
        One result per case [unit of the quantity]; NaN for failed cases.
    status : numpy.ndarray of str
        Each case's status.
    seed : int
        Seed of the bootstrap interval [-].
    df : float
        Degrees of freedom of the log-Student-t model-form factor the quantity carries
        [-]; ``inf`` (default) for none.

    Returns
    -------
    dict
        :func:`pipeline.stats.summarize` (of the inflated cases, with ``n_failed``), the
        95 % intervals ``pP_ci95`` of ``CI_PERCENTILES``, ``p99_865_ci95_bootstrap`` and,
        for each tolerance limit ``tl_P_C``: ``rank_from_top_P_C`` (which of the values it
        is, 1 the largest; None where it does not exist) and
        ``tl_P_C_failures_as_exceedances``; only the statistics that exist for ``df``
        (:func:`pipeline.stats.existence.existing_statistics`: those that do not are not
        computed either).
    """
    s = np.asarray(status).astype(str).ravel()
    inflated = s == "inflated"
    return summarize_loaded(values_with_status(values, inflated), int((~inflated).sum()), seed, df)


def summarize_loaded(ok_values: np.ndarray, n_failed: int, seed: int = 0, df: float = math.inf) -> dict[str, Any]:
    """:func:`summarize_quantity` of the values of the cases that gave one (finite),
    ``n_failed`` others (counted as exceedances where the key says so): one sort of the
    values serves every order statistic."""
    sample = Sample(ok_values)
    n = sample.size
    summary: dict[str, Any] = summarize(sample, n_failed=n_failed, factor_df=df)
    # Exact distribution-free intervals (binomial order statistics) for every percentile;
    # a bootstrap interval beside the 3-sigma one, as a check that needs no iid theory.
    nan_pair = [float("nan"), float("nan")]
    for q in CI_PERCENTILES:
        summary[percentile_ci_key(q)] = (
            list(percentile_ci_order_statistics(sample, q, confidence=0.95)) if n >= 2 else nan_pair)
    summary[percentile_ci_key(99.865, method=BOOTSTRAP)] = (
        list(bootstrap_percentile_ci(sample, 99.865, confidence=0.95, seed=seed)) if n >= 2 else nan_pair)
    for p, conf in DEFAULT_TOLERANCE:
        summary[tolerance_key(100 * p, 100 * conf, FAILURES_AS_EXCEEDANCES)] = (
            tolerance_upper_limit(sample, p, conf, n_exceed=n_failed) if n else float("nan"))
    for p, conf in DEFAULT_TOLERANCE:
        k = tolerance_upper_index(n, p, conf)
        summary[rank_key(100 * p, 100 * conf)] = None if k is None else n - k + 1
    return existing_statistics(summary, sample, df)


def design_load(values: np.ndarray, status: np.ndarray) -> tuple[float | None, str | None]:
    """The design load of a load column, or why there is none
    (:func:`pipeline.stats.design_load.design_load_value`: every failed case counted as
    an exceedance).

    Parameters
    ----------
    values : the load of each case [unit of the load]; NaN for failed cases.
    status : each case's status, or whether each inflated (bool).

    Returns
    -------
    (float or None, str or None): (the value, None), or (None, the reason).
    """
    status = np.asarray(status)
    ok = status if status.dtype == bool else status.astype(str) == "inflated"
    return design_load_value(np.asarray(values, dtype=float)[ok], int((~ok).sum()))


def envelope_metrics(results: pd.DataFrame, seed: int = 0,
                     model_form: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The contents of envelope.json for a results table (keys: :mod:`pipeline.stats.keys`).

    Parameters
    ----------
    results : pandas.DataFrame
        Per-case results (``status`` and every column of ``QUANTITIES``), in case order.
    seed : int
        Seed of the bootstrap intervals (the experiment's) [-].
    model_form : mapping, optional
        experiment.json's ``model_form`` (its factors' degrees of freedom, ``scheme``,
        ``design_load_available`` and ``design_load_reason``); None: no model form.

    Returns
    -------
    dict
        One summary per quantity (:func:`summarize_quantity`; ``not_applicable`` for a
        dimensional quantity of a dimensionless experiment), ``status_counts``,
        ``n_cases``, the design load (``design_load_N`` or ``design_load_fx``, null with
        ``design_load_reason`` when it does not exist; ``design_load_inflated_only_N``,
        ``design_load_model_only_N``), ``uncertainty_scheme``,
        ``design_load_convergence`` and ``plausibility``.
    """
    record = dict(model_form or {})
    reefed = stage_envelope.is_reefed(results)
    if reefed:  # the evidence carries to no stage (pipeline.stats.design_load, Reefed openings)
        given = record.get("design_load_reason") if record.get("design_load_available") is False else None
        record.update(design_load_available=False,
                      design_load_reason=REEFED_NO_DESIGN_LOAD_REASON + (f"; besides, {given}" if given else ""))
    applied = bool(record.get("applied")) and MODEL_FORM_COLUMN in results.columns
    status = results["status"]
    inflated = (status == "inflated").to_numpy(dtype=bool)
    n_failed = int((~inflated).sum())
    metrics: dict[str, Any] = {}
    existence: dict[str, str] = {}
    for name in QUANTITIES:
        if name not in results.columns:
            continue
        values = results[name].to_numpy(dtype=float)
        if inflated.any() and not np.isfinite(values[inflated]).any():
            # a dimensionless experiment has no newtons or seconds
            metrics[name] = {NOT_APPLICABLE_KEY: "dimensionless experiment: no R_p, V0 or q0"}
            continue
        df = factor_df(record, FACTORED[name]) if applied and _carries_factor(results, name) else math.inf
        metrics[name] = summarize_loaded(values_with_status(values, inflated), n_failed, seed, df)
        existence[name] = MOMENTS_EXIST_REASON if math.isinf(df) else NO_MOMENTS_REASON
    metrics[STATUS_COUNTS_KEY] = dict(sorted(status_counts(status).items()))
    metrics[N_CASES_KEY] = int(len(results))
    # a dimensionless experiment's load is f_x0
    quantity = "fx_max" if NOT_APPLICABLE_KEY in metrics["peak_force_N"] else "peak_force_N"
    metrics[DESIGN_LOAD_QUANTITY_KEY] = quantity
    value, reason = design_load(results[quantity].to_numpy(dtype=float), inflated)
    if record.get("design_load_available") is False:
        value, reason = None, str(record.get("design_load_reason") or "the experiment record gives no design load")
    metrics[design_load_key(quantity)] = value
    metrics[DESIGN_LOAD_STATISTIC_KEY] = DESIGN_LOAD_STATISTIC
    metrics[DESIGN_LOAD_BASIS_KEY] = DESIGN_LOAD_BASIS
    if reason is not None:
        metrics[DESIGN_LOAD_REASON_KEY] = reason
    inflated_only = metrics[quantity].get(DESIGN_LOAD_INFLATED_ONLY_STATISTIC)
    # beside the design load, or where the failures alone left none (labelled: it stands in for nothing)
    metrics[DESIGN_LOAD_INFLATED_ONLY_KEY] = (
        float(inflated_only) if record.get("design_load_available") is not False and inflated_only is not None
        and np.isfinite(inflated_only) else None)
    if quantity == "peak_force_N":
        only = "peak_force_model_N" if "peak_force_model_N" in metrics else "peak_force_N"
        metrics[DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY] = only
        metrics[DESIGN_LOAD_MODEL_ONLY_KEY] = design_load(results[only].to_numpy(dtype=float), inflated)[0]
    metrics[UNCERTAINTY_SCHEME_KEY] = str(record.get("scheme") or ("residual_factor" if applied else "none"))
    metrics[CONVERGENCE_KEY] = design_load_convergence(inflated, results[quantity].to_numpy(dtype=float))
    metrics[PLAUSIBILITY_KEY] = plausibility(results, inflated, value is not None)
    if quantity == "peak_force_N" and applied:
        metrics[PRICE_OF_EVIDENCE_KEY] = design_load_by_test_count(
            results["peak_force_model_N"].to_numpy(dtype=float), inflated, record, seed=seed)
    metrics[MOMENTS_EXISTENCE_KEY] = existence
    if reefed:
        metrics[STAGES_KEY] = stage_envelope.stage_metrics(results, seed=seed)
        metrics[PEAK_STAGE_KEY] = stage_envelope.peak_stage_metrics(results)
        metrics[SKIPPED_SHARE_KEY] = stage_envelope.skipped_share_of_highest(results, metrics[STAGES_KEY])
    return metrics


def _carries_factor(results: pd.DataFrame, name: str) -> bool:
    """Whether a quantity carries a model-form factor: one of :data:`FACTORED` whose
    factor column is not 1 throughout (the reconstruction scheme has no time factor: its
    time scatter is in the cases' C_R / C_D)."""
    if name not in FACTORED:
        return False
    column = FACTOR_COLUMNS[FACTORED[name]]
    return column in results.columns and bool(np.any(results[column].to_numpy(dtype=float) != 1.0))


def plausibility(results: pd.DataFrame, status: np.ndarray, has_design_load: bool) -> dict[str, Any]:
    """The design-load statistic of the opening-load factor C_x and of the payload's load
    factor [-] (with and without the model form), and whether C_x exceeds the bound
    :data:`pipeline.stats.design_load.C_X_PLAUSIBLE_MAX` (its justification there).
    ``status``: each case's status, or whether each inflated (bool)."""
    status = np.asarray(status)
    inflated = status if status.dtype == bool else status.astype(str) == "inflated"
    out: dict[str, Any] = {"c_x_plausible_max": C_X_PLAUSIBLE_MAX}
    for name in ("opening_load_factor", "opening_load_factor_model", "payload_load_factor",
                 "payload_load_factor_model"):
        column = results[name].to_numpy(dtype=float) if name in results.columns else None
        finite = column is not None and np.isfinite(column[inflated]).any()
        out[f"design_{name}"] = design_load(column, inflated)[0] if finite else None
    c_x = out["design_opening_load_factor"]
    out["implausible"] = bool(has_design_load and c_x is not None and c_x > C_X_PLAUSIBLE_MAX)
    return out


def model_form_entry(experiment: Mapping[str, Any], results: pd.DataFrame, origin: str = "experiment.json") -> dict:
    """envelope.json's ``model_form``: whether the design load includes the model-form
    factor, and the residual it came from (experiment.json's ``model_form``).

    Raises
    ------
    InputError
        experiment.json applies model form but the results have no ``model_form_factor``
        (they would be the model's alone under the name of a load with model form).
    """
    record = dict(experiment.get(MODEL_FORM_KEY) or {})
    applied = bool(record.get("applied"))
    in_results = MODEL_FORM_COLUMN in results.columns
    if applied and not in_results:
        raise InputError(f"{origin}: model_form.applied: true, but the results have no {MODEL_FORM_COLUMN} column: "
                         "the simulation did not apply the factors (rerun simulate)")
    force = (record.get("factors") or {}).get("force") or {}
    return {
        "applied": applied and in_results,
        "design_load_includes_model_form": applied and in_results,
        "method": record.get("method") or record.get("reason") or "no model-form factor: the model's loads alone",
        "scheme": record.get("scheme"),
        "force_factor": {k: force[k] for k in ("key", "n", "bias_log", "sigma_log", "df", "distribution")
                         if k in force},
        "credit_favourable_bias": record.get("credit_favourable_bias"),
        "time_factor_key": ((record.get("factors") or {}).get("time") or {}).get("key"),
    }


def outside_data_metrics(results: pd.DataFrame, flags: pd.DataFrame | None, metrics: Mapping[str, Any]) -> dict:
    """The fraction of cases outside the test data's ranges, and those among the cases
    that set the design load (inflated, with a load at or above it).

    Parameters
    ----------
    results : per-case results, in case order.
    flags : ``case_id``, ``outside_data_range``, ``outside_data_inputs`` of cases.parquet,
        in case order; None when the cases carry no flags.
    metrics : envelope.json so far (its design load).

    Returns
    -------
    dict: ``fraction_outside_data_range`` (None without flags) and
    ``outside_data_range_at_design_load`` = {``n_cases`` at or above the design load,
    ``n_flagged``, ``flagged_case_ids`` (at most :data:`MAX_LISTED_CASES`),
    ``flagged_inputs`` (input text -> cases), ``warning`` (bool)}; the same for the
    model-only design load under ``model_only``.
    """
    if flags is None:
        return {FRACTION_OUTSIDE_KEY: None, OUTSIDE_AT_DESIGN_LOAD_KEY: None}
    flagged = flags["outside_data_range"].to_numpy(dtype=bool)
    text = flags["outside_data_inputs"].to_numpy()
    inflated = (results["status"] == "inflated").to_numpy(dtype=bool)

    def at_or_above(value: Any, column: str) -> dict[str, Any] | None:
        if value is None or column not in results.columns:
            return None
        top = inflated & (results[column].to_numpy(dtype=float) >= float(value))
        hit = top & flagged
        names, counts = np.unique(text[hit].astype(str), return_counts=True)
        return {"design_load": float(value), "quantity": column, "n_cases": int(top.sum()),
                "n_flagged": int(hit.sum()),
                "flagged_case_ids": [int(c) for c in results["case_id"].to_numpy()[hit][:MAX_LISTED_CASES]],
                "flagged_inputs": {str(k): int(v) for k, v in zip(names, counts)}, "warning": bool(hit.any())}

    quantity = metrics[DESIGN_LOAD_QUANTITY_KEY]
    entry = at_or_above(metrics.get(design_load_key(quantity)), quantity)
    if entry is not None and DESIGN_LOAD_MODEL_ONLY_KEY in metrics:
        entry["model_only"] = at_or_above(metrics[DESIGN_LOAD_MODEL_ONLY_KEY],
                                          metrics[DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY])
    return {FRACTION_OUTSIDE_KEY: float(flagged.mean()) if flagged.size else None, OUTSIDE_AT_DESIGN_LOAD_KEY: entry}


def convergence_table(results: pd.DataFrame, q: float = 99.865, n_points: int = 20) -> pd.DataFrame:
    """P99.865 (by default) of each quantity against the number of cases, in case order."""
    frames = []
    inflated = (results["status"] == "inflated").to_numpy(dtype=bool)
    for name in (q for q in CONVERGENCE_QUANTITIES if q in results.columns):
        values = results[name].to_numpy(dtype=float)[inflated]
        values = values[np.isfinite(values)]
        if values.size < 2:
            continue
        table = convergence(values, q, n_points=n_points, n_min=min(100, values.size))
        table.insert(0, "quantity", name)
        frames.append(table)
    if not frames:
        return pd.DataFrame(columns=["quantity", "n_cases", "estimate", "ci_lo", "ci_hi", "ci_width"])
    return pd.concat(frames, ignore_index=True)


def sensitivity_table(cases: pd.DataFrame, results: pd.DataFrame, inputs: list[str]) -> pd.DataFrame:
    """Spearman and partial rank correlation of every dispersed input with peak force and
    inflation time (f_x0 and t_i* for a dimensionless experiment), over inflated cases."""
    ok = (results["status"] == "inflated").to_numpy()
    x = cases.loc[ok, inputs].reset_index(drop=True)
    outputs = {}
    for output, fallback in (("peak_force_N", "fx_max"), ("inflation_time_s", "t_inflation")):
        y = results.loc[ok, output].to_numpy(dtype=float)
        if not np.isfinite(y).all():
            y = results.loc[ok, fallback].to_numpy(dtype=float)
        outputs[output] = y
    table = pd.DataFrame({"input": inputs})
    # the inputs are ranked once for both outputs and both coefficients
    for output, (rho, prcc) in rank_correlations(x, outputs).items():
        table[f"spearman_{output}"] = rho.reindex(inputs).to_numpy()
        table[f"prcc_{output}"] = prcc.reindex(inputs).to_numpy()
    return table


#: The results columns the envelope reads (those a run has; the others are not read).
ENVELOPE_COLUMNS = ("case_id", "status", *QUANTITIES, *FACTOR_COLUMNS.values(),
                    *stage_envelope.stage_result_columns())


def load_run(out_dir: str | os.PathLike) -> tuple[pd.DataFrame, ExperimentRecord]:
    """The results of a finished simulation that the envelope reads
    (:data:`ENVELOPE_COLUMNS`; refuses an unfinished run) and its experiment.json."""
    out = Path(out_dir)
    results = read_results(out, columns=result_columns_present(out, ENVELOPE_COLUMNS))
    return results, read_experiment_record(out)


def write_envelope_files(out_dir: str | os.PathLike, metrics: Mapping[str, Any], bands: pd.DataFrame,
                         convergence_frame: pd.DataFrame, sensitivity: pd.DataFrame) -> None:
    """Write envelope.parquet, convergence.csv, sensitivity.csv and, last, envelope.json.

    envelope.json comes last: the stage's metrics file says the other three are there.
    envelope.parquet carries a unit for every column: a fixed one (``BAND_UNITS``), or for
    ``x``, the bands and ``bin_width`` the row's ``x_unit`` or ``value_unit`` column.
    """
    out = Path(out_dir)
    io.write_parquet(out / "envelope.parquet", bands, units=BAND_UNITS, unit_columns=band_unit_columns())
    io.write_text(out / "convergence.csv", convergence_frame.to_csv(index=False))
    io.write_text(out / "sensitivity.csv", sensitivity.to_csv(index=False))
    io.write_json(out / "envelope.json", metrics)


def write_envelope(out_dir: str | os.PathLike) -> dict[str, Any]:
    """The envelope stage: read a finished run of DIR and write its envelope files.

    Parameters
    ----------
    out_dir : path
        The output folder DIR (results/, bands/, cases.parquet, experiment.json).

    Returns
    -------
    dict
        The content of envelope.json.

    Raises
    ------
    InputError
        An input is missing or invalid (the simulation unfinished, experiment.json
        without a seed, cases.parquet without a dispersed column).
    """
    out = Path(out_dir)
    results, experiment = load_run(out)
    metrics = envelope_metrics(results, seed=experiment.seed, model_form=experiment.data.get(MODEL_FORM_KEY))
    metrics[MODEL_FORM_KEY] = model_form_entry(experiment.data, results, str(experiment.path))
    bands = band_table(out)
    inputs = experiment.dispersed_columns()
    flag_columns = ["outside_data_range", "outside_data_inputs"]
    cases = io.read_parquet_columns(out / "cases.parquet", ["case_id", *inputs], ["case_id", *inputs, *flag_columns])
    if not (cases["case_id"].to_numpy() == results["case_id"].to_numpy()).all():
        raise RuntimeError(f"{out}: results are not in case order")
    flags = cases[["case_id", *flag_columns]] if all(c in cases.columns for c in flag_columns) else None
    metrics.update(outside_data_metrics(results, flags, metrics))
    write_envelope_files(out, metrics, bands, convergence_table(results), sensitivity_table(cases, results, inputs))
    return metrics


def envelope_line(metrics: Mapping[str, Any]) -> str:
    """One line on an envelope: cases, P99.865 and the design load with its basis."""
    quantity = metrics[DESIGN_LOAD_QUANTITY_KEY]
    force, unit = metrics[quantity], QUANTITIES[quantity]
    value = metrics.get(design_load_key(quantity))
    design = (f"design load {value:.6g} {unit} ({metrics[DESIGN_LOAD_STATISTIC_KEY]})" if value is not None
              else f"NO DESIGN LOAD: {metrics.get(DESIGN_LOAD_REASON_KEY, 'not computed')}")
    only = metrics.get(DESIGN_LOAD_MODEL_ONLY_KEY)
    form = (f" with model form; model only {only:.6g} {unit}" if (metrics.get(MODEL_FORM_KEY) or {}).get("applied")
            and only is not None else "")
    flagged = metrics.get(OUTSIDE_AT_DESIGN_LOAD_KEY) or {}
    warn = (f"; WARNING: {flagged['n_flagged']} of the {flagged['n_cases']} cases at or above it lie outside the "
            "test data's ranges" if flagged.get("warning") else "")
    return (f"envelope: {force['n']} inflated of {metrics[N_CASES_KEY]} cases; P99.865 "
            f"{force[percentile_key(99.865)]:.6g} {unit}; {design}{form}{warn}")
