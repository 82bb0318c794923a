"""The loads per stage of a reefed opening: envelope.json's ``stages``, ``peak_stage`` and
``skipped_share_of_highest`` (docs/reefing.md, docs/outputs.md).

A reefed experiment is told from its results: it has ``reefed_1_status`` with a status
other than ``none`` in some case (the results writer keeps the stage columns only where
some case has a stage). Its stages are the
reefed ones present (a status other than ``none`` in some case) and the full opening,
keyed by :data:`pipeline.model.inputs.STAGE_LABELS`.

Populations (each stage entry says its own in ``population``):

- a reefed stage's peak force: the cases in which the stage opened, i.e. ``reached`` or
  ``released_before_reached`` (each gives the stage's whole peak, from its start to its
  release, whatever happens to the case afterwards); ``not_reached`` (the case ended before
  the release: a failure, or t_max) is counted as a load above every limit, as the overall
  design load counts a failed case; ``skipped`` and ``none`` are outside it (the stage did
  not open: its load is the next stage's, where it counts), and are counted;
- the reefing line's tension of a stage: the cases that ``reached`` the stage (the line
  held); ``not_reached`` counted as exceedances; ``released_before_reached`` is outside (the
  line never held, and carried no load);
- the full stage's peak (from the last release to the end, held phase included): the
  cases that inflated, every other case counted as an exceedance: the overall design
  load's population.

Evidence (:data:`pipeline.stats.design_load.REEFED_STAGE_EVIDENCE`,
:data:`~pipeline.stats.design_load.FULL_STAGE_EVIDENCE`): no stage carries the model-form
evidence; every stage's loads are the model's own, with the design load's statistic as
``design_load_model_only_N`` and ``design_load_N`` null with the reason.

Statistics: distribution-free only (percentiles, their order-statistic intervals, the
order-statistic limits): these exist for every distribution; the moments of a stage's
peak would rest on a bound of that peak over the dispersed inputs which is not shown
(:data:`STAGE_MOMENTS_NOT_GIVEN`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from pipeline.model.inputs import REEFED_STAGE_STATUS_LABELS, REEFED_STAGES_MAX, STAGE_LABELS
from pipeline.stats.design_load import (
    DESIGN_LOAD_BASIS,
    DESIGN_LOAD_STATISTIC,
    FULL_STAGE_EVIDENCE,
    REEFED_STAGE_EVIDENCE,
    design_load_value,
)
from pipeline.stats.envelope import DEFAULT_PERCENTILES
from pipeline.stats.keys import PARAMETRIC_MODELS, STATUS_COUNTS_KEY, parse_key, percentile_key
from pipeline.stats.status import status_counts, values_with_status

__all__ = [
    "FULL_STAGE",
    "LINE_TENSION_SOURCE",
    "MIN_CASES_FOR_SHARE",
    "SHARE_LEVELS",
    "STAGE_MOMENTS_NOT_GIVEN",
    "is_reefed",
    "peak_stage_metrics",
    "reefed_stages_present",
    "skipped_share_of_highest",
    "stage_columns",
    "stage_metrics",
    "stage_result_columns",
]

#: The full opening's label (the kernel's stage code 0).
FULL_STAGE = STAGE_LABELS[0]
#: The reefed stages' statuses whose stage opened and gave its whole peak.
OPENED = ("reached", "released_before_reached")
#: The status of a stage the case ended in, or before (counted as an exceedance).
ENDED_BEFORE_RELEASE = "not_reached"
#: What the line tension rests on (the model alone).
LINE_TENSION_SOURCE = "the model's own; no test data (no reefing-line tension test is in data/raw/tests/)"
#: Why a stage's summary has no mean, standard deviation or parametric limit.
STAGE_MOMENTS_NOT_GIVEN = ("distribution-free statistics only: percentiles and order-statistic limits exist for "
                           "every distribution; a mean, a variance or a normal or lognormal limit of a stage's peak "
                           "would rest on a bound of that peak over the dispersed inputs, which is not shown here")
#: Levels [%] whose highest cases the skipped-stage share is taken over (the envelope's
#: P99 and P99.865).
SHARE_LEVELS: tuple[float, ...] = (99.0, 99.865)
#: Fewest cases a share is given from: the smallest m for which the exact (Clopper-Pearson)
#: 95 % interval of a share of m cases is at most 0.5 wide whatever the count (below it,
#: every share's interval spans more than half of [0, 1]: the count is given, not the share).
MIN_CASES_FOR_SHARE = 17


def stage_columns(label: str) -> dict[str, str]:
    """A stage's result columns by role: ``status`` (reefed only), ``peak_force_N``,
    ``fx_peak``, ``time_of_peak_s``, ``t_fx_peak``, and for a reefed stage
    ``line_tension_N``, ``line_force_peak`` (HELPERS' fixed names; the dimensional ones
    are pipeline.physics.dimensional's)."""
    if label == FULL_STAGE:
        return {"peak_force_N": "full_peak_force_N", "fx_peak": "full_fx_peak",
                "time_of_peak_s": "full_time_of_peak_s", "t_fx_peak": "full_t_fx_peak"}
    return {"status": f"{label}_status", "peak_force_N": f"{label}_peak_force_N", "fx_peak": f"{label}_fx_peak",
            "time_of_peak_s": f"{label}_time_of_peak_s", "t_fx_peak": f"{label}_t_fx_peak",
            "line_tension_N": f"{label}_line_tension_N", "line_force_peak": f"{label}_line_force_peak"}


def stage_result_columns() -> tuple[str, ...]:
    """Every results column the stage envelope may read (those a run has are read)."""
    names = [c for label in STAGE_LABELS for c in stage_columns(label).values()]
    return tuple(dict.fromkeys([*names, "peak_stage"]))


def is_reefed(results: pd.DataFrame) -> bool:
    """Whether results are a reefed experiment's: ``reefed_1_status`` is there and some case
    has a first stage (a status other than ``none``; a writer that kept the column for an
    unreefed run leaves the run unreefed)."""
    column = stage_columns("reefed_1")["status"]
    return column in results and bool((results[column].astype(str) != "none").any())


def reefed_stages_present(results: pd.DataFrame) -> list[str]:
    """The reefed stages some case has (a status other than ``none``), in order."""
    out = []
    for i in range(1, REEFED_STAGES_MAX + 1):
        column = stage_columns(f"reefed_{i}")["status"]
        if column in results and (results[column].astype(str) != "none").any():
            out.append(f"reefed_{i}")
    return out


def _finite_column(results: pd.DataFrame, columns: tuple[tuple[str, str], ...],
                   keep: np.ndarray) -> tuple[str, str] | None:
    """The first (column, unit) of ``columns`` (dimensional, then dimensionless) with a finite value on ``keep``."""
    for name, unit in columns:
        if name in results and np.isfinite(results[name].to_numpy(dtype=float)[keep]).any():
            return name, unit
    return None


def _distribution_free(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A summary without the statistics that rest on moments (module notes)."""
    out = {}
    for key, value in summary.items():
        parsed = parse_key(key)
        if key in ("mean", "std") or key.startswith("tail_test_") or (
                parsed is not None and parsed.kind == "tolerance" and parsed.variant in PARAMETRIC_MODELS):
            continue
        out[key] = value
    out["moments_not_given"] = STAGE_MOMENTS_NOT_GIVEN
    return out


def _summary(values: np.ndarray, n_exceed: int, seed: int) -> dict[str, Any]:
    from pipeline.montecarlo.envelope import summarize_loaded  # envelope imports this module

    return _distribution_free(summarize_loaded(values, n_exceed, seed))


def _stage_population(results: pd.DataFrame, label: str) -> tuple[np.ndarray, np.ndarray, dict[str, int], str]:
    """(loaded, counted as exceedance, status counts, population words) of a stage's peak."""
    if label == FULL_STAGE:
        status = results["status"].astype(str).to_numpy()
        loaded = status == "inflated"
        words = ("the cases that inflated (the full stage's whole peak, from the last release to the end); every "
                 "other case counted as a load above every limit (the overall design load's population)")
        return loaded, ~loaded, dict(sorted(status_counts(status).items())), words
    status = results[stage_columns(label)["status"]].astype(str).to_numpy()
    counts = {s: int(np.count_nonzero(status == s)) for s in REEFED_STAGE_STATUS_LABELS}
    counts.update({s: int(n) for s, n in status_counts(status).items() if s not in counts})
    words = ("the cases in which the stage opened (status reached or released_before_reached: the stage's whole "
             "peak, from its start to its release); not_reached (the case ended before the release) counted as a "
             "load above every limit; skipped and none are outside it (the stage did not open), counted")
    return np.isin(status, OPENED), status == ENDED_BEFORE_RELEASE, counts, words


def _loads_entry(results: pd.DataFrame, loaded: np.ndarray, exceed: np.ndarray,
                 columns: tuple[tuple[str, str], ...], seed: int, what: str, limit: bool = True) -> dict[str, Any]:
    """A stage quantity's distribution-free summary and (``limit``) its model-only
    design-load statistic; ``columns``: (column, unit) pairs, the first with a value is read."""
    found = _finite_column(results, columns, loaded)
    n_exceed = int(exceed.sum())
    if found is None:
        return {"quantity": None, "n": int(loaded.sum()), "n_failed": n_exceed,
                "reason": f"no case gives a finite {what} ({' or '.join(c for c, _ in columns)} absent or NaN)"}
    name, unit = found
    values = values_with_status(results[name].to_numpy(dtype=float), loaded, ok=f"{what} ({name})")
    if not limit:  # where the peak falls: its percentiles (a time is no load: no limit, no interval)
        x = np.sort(values)
        where = {"n": int(x.size), "min": float(x[0]) if x.size else None, "max": float(x[-1]) if x.size else None}
        where.update({percentile_key(q): float(np.percentile(x, q)) if x.size else None for q in DEFAULT_PERCENTILES})
        return {"quantity": name, "unit": unit, "summary": where}
    entry: dict[str, Any] = {"quantity": name, "unit": unit, "summary": _summary(values, n_exceed, seed)}
    if limit:
        value, reason = design_load_value(values, n_exceed)
        entry.update(model_only_limit=value, statistic=DESIGN_LOAD_STATISTIC)
        if reason is not None:
            entry["model_only_limit_reason"] = reason
    return entry


def stage_metrics(results: pd.DataFrame, seed: int = 0) -> dict[str, Any]:
    """envelope.json's ``stages``: per present stage its loads, their basis and reason,
    its status counts and (reefed stages) its reefing line's tension.

    Parameters
    ----------
    results : pandas.DataFrame
        Per-case results of a reefed experiment (``status``, the stages' columns of
        :func:`stage_columns`), in case order.
    seed : int
        Seed of the bootstrap intervals [-].

    Returns
    -------
    dict
        Stage label -> {``population`` (words), ``status_counts``, ``peak_force``
        (``quantity``: the column, ``unit`` ("N", or "1" for f_x of a dimensionless
        experiment), ``summary`` (distribution-free: ``n``, ``n_failed`` = counted as
        exceedances, ``p50`` ... ``p99_865`` with intervals, ``tl_*`` and
        ``tl_*_failures_as_exceedances``), ``model_only_limit`` (the design load's
        statistic of the model's own stage load; null with ``model_only_limit_reason``),
        ``statistic``), ``time_of_peak`` (``n``, ``min``, ``max`` and the percentiles of the peak's time),
        ``design_load_N`` (null: :data:`REEFED_STAGE_EVIDENCE` or
        :data:`FULL_STAGE_EVIDENCE`), ``design_load_model_only_N`` (the model-only
        limit, null where there is none), ``basis`` and ``reason`` (words), and for a
        reefed stage ``line_tension`` (as ``peak_force``, over the reached cases, with
        ``source`` :data:`LINE_TENSION_SOURCE`)}.
    """
    out: dict[str, Any] = {}
    for label in [*reefed_stages_present(results), FULL_STAGE]:
        cols = stage_columns(label)
        loaded, exceed, counts, words = _stage_population(results, label)
        force = _loads_entry(results, loaded, exceed, ((cols["peak_force_N"], "N"), (cols["fx_peak"], "1")), seed,
                             f"{label} peak force")
        time = _loads_entry(results, loaded, exceed, ((cols["time_of_peak_s"], "s"), (cols["t_fx_peak"], "1")),
                            seed, f"{label} time of peak", limit=False)
        evidence = FULL_STAGE_EVIDENCE if label == FULL_STAGE else REEFED_STAGE_EVIDENCE
        limit = force.get("model_only_limit")
        reason = evidence + ("" if limit is not None else
                             f"; nor is there a model-only limit: {force.get('model_only_limit_reason') or force.get('reason')}")
        entry = {"population": words, STATUS_COUNTS_KEY: counts, "peak_force": force, "time_of_peak": time,
                 "design_load_N": None, "design_load_model_only_N": limit,
                 "basis": f"the model's own stage load, no model-form factor; its statistic: {DESIGN_LOAD_BASIS}",
                 "reason": reason}
        if label != FULL_STAGE:
            status = results[cols["status"]].astype(str).to_numpy()
            line = _loads_entry(results, status == "reached", status == ENDED_BEFORE_RELEASE,
                                ((cols["line_tension_N"], "N"), (cols["line_force_peak"], "1")), seed, f"{label} line tension")
            line["source"] = LINE_TENSION_SOURCE
            line["population"] = ("the cases that reached the stage (the line held); not_reached counted as a load "
                                  "above every limit; released_before_reached is outside it (the line never held)")
            entry["line_tension"] = line
        out[label] = entry
    return out


def _model_load(results: pd.DataFrame, inflated: np.ndarray) -> tuple[str, np.ndarray] | None:
    """(column, values) of the whole history's model-only peak: the model's force, else f_x."""
    for name in ("peak_force_model_N", "peak_force_N", "fx_max"):
        if name in results and np.isfinite(results[name].to_numpy(dtype=float)[inflated]).any():
            return name, results[name].to_numpy(dtype=float)
    return None


def _skipped_before(results: pd.DataFrame, label: str) -> np.ndarray:
    """Whether each case skipped a reefed stage before ``label`` (all reefed ones for full)."""
    last = REEFED_STAGES_MAX + 1 if label == FULL_STAGE else int(label.rsplit("_", 1)[1])
    out = np.zeros(len(results), dtype=bool)
    for i in range(1, last):
        column = stage_columns(f"reefed_{i}")["status"]
        if column in results:
            out |= results[column].astype(str).to_numpy() == "skipped"
    return out


def share_entry(values: np.ndarray, flagged: np.ndarray, level: float) -> dict[str, Any]:
    """Among the values at or above their ``level`` percentile, how many are flagged.

    Parameters
    ----------
    values : the loads [any unit], finite.
    flagged : bool per value (e.g. the case skipped a stage).
    level : the percentile [%] (numpy's linear definition, as the envelope's).

    Returns
    -------
    dict: ``threshold`` (the percentile), ``n_cases`` at or above it, ``n_with_skipped_stage``,
    ``share`` with its exact (Clopper-Pearson) 95 % interval ``share_ci95`` from
    :data:`MIN_CASES_FOR_SHARE` cases on (scipy.stats.binomtest), else null with ``reason``.
    """
    from scipy import stats

    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return {"threshold": None, "n_cases": 0, "n_with_skipped_stage": 0, "share": None,
                "reason": "no case has a load"}
    threshold = float(np.percentile(x, level))
    top = x >= threshold
    m, k = int(top.sum()), int(np.count_nonzero(top & np.asarray(flagged, dtype=bool)))
    entry: dict[str, Any] = {"threshold": threshold, "n_cases": m, "n_with_skipped_stage": k}
    if m < MIN_CASES_FOR_SHARE:
        entry.update(share=None, reason=(f"{m} cases at or above it: a share needs at least {MIN_CASES_FOR_SHARE} "
                                         "(below that its exact 95 % interval spans more than half of [0, 1]); "
                                         "the counts are given"))
        return entry
    ci = stats.binomtest(k, m).proportion_ci(confidence_level=0.95, method="exact")
    entry.update(share=k / m, share_ci95=[float(ci.low), float(ci.high)])
    return entry


def skipped_share_of_highest(results: pd.DataFrame, stages: Mapping[str, Any]) -> dict[str, Any]:
    """envelope.json's ``skipped_share_of_highest``: the cases with a skipped stage among the
    highest loads, overall and per stage.

    Parameters
    ----------
    results : per-case results of a reefed experiment.
    stages : :func:`stage_metrics` of them (the stages present).

    Returns
    -------
    dict
        ``levels`` (:data:`SHARE_LEVELS`), ``min_cases`` (:data:`MIN_CASES_FOR_SHARE`),
        ``overall`` (over the inflated cases' whole-history model peak, ``quantity``
        naming it) and per stage label (over the stage's loads; skipped stages before
        it; ``reefed_1`` has none before it: ``not_applicable``), each with
        ``percentile_key(level)`` -> :func:`share_entry`.
    """
    out: dict[str, Any] = {"levels": list(SHARE_LEVELS), "min_cases": MIN_CASES_FOR_SHARE,
                           "skipped": "a reefed stage with status skipped (its release not after its start)"}
    inflated = (results["status"].astype(str) == "inflated").to_numpy()
    found = _model_load(results, inflated)
    if found is None:
        out["overall"] = {"reason": "no inflated case has a load"}
    else:
        name, load = found
        flagged = _skipped_before(results, FULL_STAGE)[inflated]  # any reefed stage
        out["overall"] = {"quantity": name, "population": "the inflated cases' whole-history peak, the model's own",
                          **{percentile_key(q): share_entry(load[inflated], flagged, q) for q in SHARE_LEVELS}}
    for label, entry in stages.items():
        if label == "reefed_1":
            out[label] = {"not_applicable": "no stage before the first can be skipped (a case that skips it is "
                                            "outside its population)"}
            continue
        column = (entry.get("peak_force") or {}).get("quantity")
        if column is None:
            out[label] = {"reason": "the stage has no load"}
            continue
        loaded, _, _, _ = _stage_population(results, label)
        flagged = _skipped_before(results, label)[loaded]
        values = results[column].to_numpy(dtype=float)[loaded]
        out[label] = {"quantity": column, "skipped": "an earlier reefed stage skipped",
                      **{percentile_key(q): share_entry(values, flagged, q) for q in SHARE_LEVELS}}
    return out


def peak_stage_metrics(results: pd.DataFrame) -> dict[str, Any]:
    """envelope.json's ``peak_stage``: which stage set the whole history's peak.

    Parameters
    ----------
    results : per-case results of a reefed experiment (``peak_stage``).

    Returns
    -------
    dict
        ``counts`` (stage -> inflated cases whose peak it set), ``population``,
        ``at_highest`` (per :data:`SHARE_LEVELS` key: stage -> cases at or above that
        percentile of the model load), ``governing_stage`` (the stage that set the peak
        of the case whose load is the overall model-only limit: the stage that sets the
        load; null with ``governing_reason`` where there is no limit) and
        ``governing_case_id``.
    """
    inflated = (results["status"].astype(str) == "inflated").to_numpy()
    if "peak_stage" not in results:
        return {"counts": None, "governing_stage": None, "governing_reason": "the results have no peak_stage column"}
    stage = results["peak_stage"].astype(str).to_numpy()
    out: dict[str, Any] = {"counts": dict(sorted(status_counts(stage[inflated]).items())) if inflated.any() else {},
                           "population": "the inflated cases (each with its whole history's peak)"}
    found = _model_load(results, inflated)
    out["at_highest"] = {}
    if found is not None:
        name, load = found
        x = load[inflated]
        for q in SHARE_LEVELS:
            top = x >= np.percentile(x, q)
            out["at_highest"][percentile_key(q)] = dict(sorted(status_counts(stage[inflated][top]).items()))
        out["quantity"] = name
    overall_limit, why = (design_load_value(found[1][inflated], int((~inflated).sum())) if found is not None
                          else (None, "no inflated case has a load"))
    if overall_limit is None:
        out.update(governing_stage=None, governing_case_id=None,
                   governing_reason=f"no overall model-only limit ({why}): no case sets it")
        return out
    name, load = found
    candidates = np.flatnonzero(inflated & (load == float(overall_limit)))
    if candidates.size == 0:
        out.update(governing_stage=None, governing_case_id=None,
                   governing_reason=f"no inflated case's {name} equals the overall model-only limit")
        return out
    case = int(candidates[0])
    out.update(governing_stage=str(stage[case]), governing_case_id=int(results["case_id"].iloc[case]),
               governing_basis=(f"the stage that set the peak of the case whose {name} is the overall model-only "
                                f"limit ({DESIGN_LOAD_STATISTIC}): that case's load is the limit"))
    return out
