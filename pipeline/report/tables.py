"""The report's tables: the experiment's inputs and the load envelope, one row per key."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

import pandas as pd

from pipeline.errors import InputError
from pipeline.experiments.distributions import parse_distribution
from pipeline.experiments.reefing import stage_field_specs
from pipeline.experiments.schema import field_spec
from pipeline.outputs.summary import (
    QUANTITY_LABELS,
    as_float,
    format_sig,
    interval_text,
    markdown_table,
    quantities_of,
)
from pipeline.stats.keys import (
    PARAMETRIC_MODELS,
    cases_required_key,
    format_level,
    parse_key,
    rank_key,
    tolerance_key,
)

__all__ = ["NO_REFERENCE", "dispersion_table", "envelope_rows", "envelope_table", "walk"]

_NOT_PARAMETERS = ("column", "unit", "path", "reference")
#: What the inputs table prints for a dispersion without a ``reference`` (its source).
NO_REFERENCE = "—"
_SKIP_SECTIONS = {"name", "description", "kind", "source", "sampling", "numerics", "correlations",
                  "calibration", "notes", "dispersions", "model_form", "data_domain", "reefing"}
_SUMMARY_ROWS = (("successful cases", "n"), ("failed cases", "n_failed"), ("failure fraction", "failure_fraction"),
                 ("mean", "mean"), ("standard deviation", "std"), ("minimum", "min"), ("maximum", "max"),
                 ("degrees of freedom of the model-form factor", "factor_df"),
                 ("mean of ln(value), value in its unit", "mean_ln"),
                 ("standard deviation of ln(value)", "std_ln"))
#: Keys of a summary the table does not show (the report's text states them).
_NOT_ROWS = ("moments_omitted",)
#: A statistic whose population value does not exist prints as this.
DOES_NOT_EXIST = "does not exist"


def walk(tree: Mapping, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted path, leaf) of a nested mapping; a mapping with a ``dist`` key is a leaf."""
    out = []
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and "dist" not in value:
            out.extend(walk(value, path + "."))
        else:
            out.append((path, value))
    return out


def _field_info(path: str) -> tuple[str | None, str, str]:
    """(cases.parquet column, unit, meaning) of a dotted input name, as far as known."""
    stage = re.fullmatch(r"reefing\.stages\[(\d+)\]\.(\w+)", path)
    try:
        spec = stage_field_specs(int(stage.group(1)))[stage.group(2)] if stage else field_spec(path)
    except KeyError:  # not a schema field: the column is guessed from the name
        return None, "", ""
    return spec.column, ("-" if spec.unit == "1" else spec.unit), spec.doc


def _column_for(path: str, column: str | None, cases: pd.DataFrame | None) -> str | None:
    if cases is None:
        return None
    parts = path.split(".")
    for candidate in (column, "_".join(parts[-2:]), parts[-1]):
        if candidate and candidate in cases.columns:
            return candidate
    return None


def _params_text(spec: Mapping) -> str:
    items = []
    for key, value in spec.items():
        if key == "dist":
            continue
        if isinstance(value, (list, tuple)):
            value = "[" + ", ".join(f"{v:g}" if isinstance(v, (int, float)) else str(v) for v in value) + "]"
        elif isinstance(value, (int, float)):
            value = f"{value:g}"
        items.append(f"{key} {value}")
    return ", ".join(items)


def _dispersed_row(path: str, value: Mapping, column: str | None, unit: str, meaning: str,
                   cases: pd.DataFrame | None, reference: Any = None) -> dict[str, Any]:
    column = str(value.get("column") or column or "") or None
    reference = value.get("reference") or reference
    value = {k: v for k, v in value.items() if k not in _NOT_PARAMETERS}
    try:
        dist = parse_distribution(value, path)
        mean, std = dist.mean(), dist.std()
    except InputError:  # a kind this version does not know: show its parameters only
        mean = std = math.nan
    col = _column_for(path, column, cases)
    sampled = cases[col].astype(float) if col is not None else None
    return {
        "input": path, "unit": unit, "distribution": str(value["dist"]),
        "parameters": _params_text(value), "mean": mean, "std": std,
        "sampled_mean": sampled.mean() if sampled is not None else math.nan,
        "sampled_min": sampled.min() if sampled is not None else math.nan,
        "sampled_max": sampled.max() if sampled is not None else math.nan,
        "meaning": meaning,
        "reference": str(reference).strip() if reference else NO_REFERENCE,
    }


def dispersion_table(experiment: Mapping, cases: pd.DataFrame | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The experiment's inputs: dispersed ones with their distributions, and constants.

    Parameters
    ----------
    experiment : mapping
        The resolved experiment (``experiment.json``): sections of fields, each a number,
        a string, or a dispersion mapping with a ``dist`` key; a top-level
        ``dispersions`` mapping (dotted name -> dispersion) is read too.
    cases : pandas.DataFrame, optional
        ``cases.parquet``, for the sampled mean, minimum and maximum of each input.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        Dispersed inputs (``input``, ``unit``, ``distribution``, ``parameters``, ``mean``,
        ``std``, ``sampled_mean``, ``sampled_min``, ``sampled_max``, ``meaning``,
        ``reference``: the dispersion's ``reference`` key, its source, or
        :data:`NO_REFERENCE`) and
        constants (``input``, ``unit``, ``value``, ``meaning``).
    """
    leaves = walk({k: v for k, v in experiment.items() if k not in _SKIP_SECTIONS})
    # The nested copy of a dispersion may carry its reference where the flat one does not.
    nested_references = {p: v.get("reference") for p, v in leaves if isinstance(v, Mapping)}
    extra = experiment.get("dispersions")
    if isinstance(extra, Mapping):
        # The flat list is authoritative (it names each input's column); the nested copy
        # of the same dispersion is dropped.
        leaves = [(p, v) for p, v in leaves if p not in extra]
        leaves += [(str(p), v) for p, v in extra.items() if isinstance(v, Mapping) and "dist" in v]
    dispersed, constants = [], []
    for path, value in leaves:
        column, unit, meaning = _field_info(path)
        if isinstance(value, Mapping) and "dist" in value:
            dispersed.append(_dispersed_row(path, value, column, unit, meaning, cases, nested_references.get(path)))
        else:
            constants.append({"input": path, "unit": unit, "value": value, "meaning": meaning})
    return pd.DataFrame(dispersed), pd.DataFrame(constants)


def _tolerance_rows(content: float, confidence: float, keys: list[str]) -> list[tuple[str, str]]:
    """Rows of one order-statistic limit and everything keyed after it."""
    base = tolerance_key(content, confidence)
    name = f"{format_level(content)} % / {format_level(confidence)} %"
    rows = [(f"upper tolerance limit {name}, order statistics", base)]
    for label, key in ((f"cases needed for the {name} order-statistic limit", cases_required_key(content, confidence)),
                       (f"rank from the top of the {name} order-statistic limit", rank_key(content, confidence))):
        if key in keys:
            rows.append((label, key))
    for kind in PARAMETRIC_MODELS:
        if tolerance_key(content, confidence, kind) in keys:
            rows.append((f"upper tolerance limit {name}, {kind} model", tolerance_key(content, confidence, kind)))
            if f"tail_test_{kind}" in keys and not any(k == f"tail_test_{kind}" for _, k in rows):
                rows.append((f"upper-tail test of the {kind} model (p-value; the limit's assumption)",
                             f"tail_test_{kind}"))
    for k in keys:
        parsed = parse_key(k)
        if (parsed is not None and parsed.kind == "tolerance" and parsed.base == base
                and parsed.variant not in (None, *PARAMETRIC_MODELS)):
            rows.append((f"upper tolerance limit {name}, {parsed.variant.replace('_', ' ')}", k))
    return rows


def envelope_rows(envelope: Mapping) -> list[tuple[str, str]]:
    """(label, envelope.json key) of the envelope table's rows, in reading order."""
    keys: list[str] = []
    for q in quantities_of(envelope):
        keys += [k for k in envelope[q] if k not in keys]
    parsed = {k: parse_key(k) for k in keys}
    rows = [(label, k) for label, k in _SUMMARY_ROWS if k in keys]
    percentiles = sorted((p.level, k) for k, p in parsed.items() if p is not None and p.kind == "percentile")
    for level, key in percentiles:
        rows.append((f"P{format_level(level)}", key))
        for k, p in parsed.items():
            if p is not None and p.kind == "percentile_ci" and p.level == level:
                how = f", {p.variant.replace('_', ' ')}" if p.variant else ""
                rows.append((f"P{format_level(level)}, {format_level(p.confidence)} % confidence interval{how}", k))
    for p in parsed.values():
        if p is not None and p.kind == "tolerance" and p.variant is None:
            rows += _tolerance_rows(p.level, p.confidence, keys)
    # Anything else envelope.json holds, under its own key.
    listed = {k for _, k in rows}
    rows += [(k.replace("_", " "), k) for k in keys if k not in listed and k not in _NOT_ROWS]
    return rows


def _cell(summary: Mapping, key: str) -> str:
    value = summary.get(key)
    parsed = parse_key(key)
    if key not in summary and "moments_omitted" in summary and (
            key in ("mean", "std", "mean_ln", "std_ln") or (parsed is not None and parsed.variant in PARAMETRIC_MODELS)):
        return DOES_NOT_EXIST
    if key in ("mean_ln", "std_ln") and value is None and "moments_omitted" in summary:
        return DOES_NOT_EXIST
    if isinstance(value, Mapping) and "supported" in value:  # an upper-tail test
        verdict = {True: "not rejected", False: "rejected", None: "untested: too few cases"}[value.get("supported")]
        return verdict if value.get("p_value") is None else f"{format_sig(value['p_value'], 2)}, {verdict}"
    if (parsed is not None and parsed.kind == "percentile_ci") or isinstance(value, (list, tuple)):
        return interval_text(value)
    if parsed is not None and parsed.kind == "tolerance" and parsed.variant is None and math.isnan(as_float(value)):
        need = summary.get(cases_required_key(parsed.level, parsed.confidence))
        return f"n/a (needs {format_sig(need)})" if need is not None else "n/a"
    return format_sig(value)


def envelope_table(envelope: Mapping) -> str:
    """The envelope table (Markdown): one row per envelope.json key, one column per quantity.

    Parameters
    ----------
    envelope : mapping
        ``envelope.json``.

    Returns
    -------
    str
        A Markdown table. Each row names its key (in backticks); each cell is the value
        of that key for the column's quantity, formatted by :func:`format_sig`;
        intervals print as ``[lo, hi]``; an order-statistic limit that needs more cases
        than there are prints ``n/a (needs N)``; a statistic whose population value does
        not exist (the moments of a load with a log-Student-t factor) prints
        :data:`DOES_NOT_EXIST`; an upper-tail test prints its p-value and verdict.
    """
    qs = quantities_of(envelope)
    header = ["statistic", "key"] + [QUANTITY_LABELS.get(q, q) for q in qs]
    rows = [[label, f"`{key}`"] + [_cell(envelope[q], key) for q in qs] for label, key in envelope_rows(envelope)]
    return markdown_table(header, rows, ["---", "---"] + ["--:"] * len(qs))
