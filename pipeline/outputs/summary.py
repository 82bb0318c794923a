"""The words and numbers of a load envelope that the report and the recording both print.

Every number taken from ``envelope.json`` is printed with ``SIG`` significant figures by
:func:`format_sig`, so that a text and the metrics file can be compared digit for digit.
Keys are read through the grammar of :mod:`pipeline.stats.keys`; nothing here computes a
statistic.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pipeline.stats.keys import (
    CONVERGENCE_KEY,
    DESIGN_LOAD_INFLATED_ONLY_KEY,
    PLAUSIBILITY_KEY,
    UNCERTAINTY_SCHEME_KEY,
    DESIGN_LOAD_BASIS_KEY,
    DESIGN_LOAD_MODEL_ONLY_KEY,
    DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY,
    DESIGN_LOAD_QUANTITY_KEY,
    DESIGN_LOAD_REASON_KEY,
    DESIGN_LOAD_STATISTIC_KEY,
    DESIGN_LOAD_VALUE_KEYS,
    FAILURES_AS_EXCEEDANCES,
    FRACTION_OUTSIDE_KEY,
    MODEL_FORM_KEY,
    N_CASES_KEY,
    OUTSIDE_AT_DESIGN_LOAD_KEY,
    STATUS_COUNTS_KEY,
    cases_required_key,
    format_level,
    parse_key,
    percentile_ci_key,
    percentile_key,
    rank_key,
    tolerance_key,
)

__all__ = [
    "QUANTITY_LABELS",
    "SIG",
    "SUMMARY_KEYS",
    "as_float",
    "describe_statistic",
    "design_load_of",
    "design_load_statement",
    "format_sig",
    "interval_text",
    "markdown_table",
    "model_form_statement",
    "ordinal",
    "outside_data_statement",
    "quantities_of",
    "summary_markdown",
]

#: Significant figures of every statistic printed from envelope.json.
SIG = 4

#: Quantities of envelope.json, in table order, with their column heading.
QUANTITY_LABELS: dict[str, str] = {
    "peak_force_N": "peak force [N]",
    "peak_force_model_N": "peak force, model only [N]",
    "fx_max": "f_x0 [-]",
    "inflation_time_s": "inflation time [s]",
    "t_inflation": "t_i* [-]",
    "opening_load_factor": "C_x [-]",
    "opening_load_factor_model": "C_x, model only [-]",
    "payload_load_factor": "payload load [g]",
    "payload_load_factor_model": "payload load, model only [g]",
}


def as_float(value: Any) -> float:
    """A JSON value as a float: None (JSON's stand-in for NaN) and non-numbers become NaN."""
    if value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def format_sig(value: Any, sig: int = SIG, missing: str = "n/a") -> str:
    """A number with ``sig`` significant figures, in fixed notation where it reads well.

    Parameters
    ----------
    value : float, int or None
        The number [any unit]; None and NaN print as ``missing``; Python and numpy
        integers print in full.
    sig : int, default 4
        Significant figures [-].
    missing : str, default "n/a"
        Text for a missing value.

    Returns
    -------
    str
        Fixed notation with trailing zeros kept to show the precision (``85920``,
        ``1.600``, ``0.02250``) for 1e-4 <= |value| < 1e9, else scientific (``1.235e+10``).
        ``float(result)`` equals ``float(f"{value:.{sig - 1}e}")``.
    """
    if isinstance(value, (bool, np.bool_)):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    v = as_float(value)
    if math.isnan(v):
        return missing
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == 0.0:
        return "0"
    rounded = float(f"{v:.{sig - 1}e}")
    exponent = int(math.floor(math.log10(abs(rounded))))
    if -4 <= exponent < 9:
        return f"{rounded:.{max(sig - 1 - exponent, 0)}f}"
    return f"{v:.{sig - 1}e}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]], align: Sequence[str] | None = None) -> str:
    """A Markdown table; ``|`` inside a cell is escaped. ``align``: one ``---``/``--:`` per column."""
    align = align or ["---"] * len(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |")
    return "\n".join(lines)


def interval_text(value: Any) -> str:
    """A [lo, hi] pair as ``[lo, hi]`` formatted by :func:`format_sig`; else ``n/a``."""
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return f"[{format_sig(value[0])}, {format_sig(value[1])}]"
    return "n/a"


def ordinal(k: int) -> str:
    """1 -> "1st", 2 -> "2nd", 11 -> "11th"."""
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def quantities_of(envelope: Mapping) -> list[str]:
    """The quantities summarised in envelope.json: the known ones in table order, then others."""
    qs = [q for q in QUANTITY_LABELS if isinstance(envelope.get(q), Mapping)]
    qs += [k for k, v in envelope.items() if k not in qs and isinstance(v, Mapping) and "n" in v]
    return qs


def design_load_of(envelope: Mapping) -> tuple[float, str, str, str]:
    """(value, quantity, statistic key, basis text) of the design load in envelope.json.

    Reads ``design_load_N`` (or ``design_load_fx`` for a dimensionless experiment, whose
    load is f_x0), ``design_load_quantity``, ``design_load_statistic`` (the key of the
    quantity's summary the value is, e.g. ``tl_99_865_90``) and ``design_load_basis``
    (words). A basis given as a key (no statistic) serves as both.
    """
    force_key, fx_key = DESIGN_LOAD_VALUE_KEYS["peak_force_N"], DESIGN_LOAD_VALUE_KEYS["fx_max"]
    quantity = str(envelope.get(DESIGN_LOAD_QUANTITY_KEY) or "peak_force_N")
    value = as_float(envelope.get(force_key) if quantity == "peak_force_N" or force_key in envelope
                     else envelope.get(fx_key))
    if math.isnan(value) and fx_key in envelope:
        value, quantity = as_float(envelope.get(fx_key)), "fx_max"
    basis = str(envelope.get(DESIGN_LOAD_BASIS_KEY) or "")
    statistic = str(envelope.get(DESIGN_LOAD_STATISTIC_KEY) or "")
    if not statistic and basis and " " not in basis.strip():
        statistic = basis.split(".")[-1].strip()
    if not basis or " " not in basis.strip():
        basis = describe_statistic(statistic) if statistic else "not stated"
    return value, quantity, statistic, basis


def describe_statistic(key: str) -> str:
    """Words for a summary key used as a design-load basis (else the key itself)."""
    parsed = parse_key(key)
    if parsed is not None and parsed.kind == "tolerance":
        how = {
            None: "by order statistics (distribution-free)",
            "normal": "assuming a normal distribution",
            "lognormal": "assuming a lognormal distribution",
            FAILURES_AS_EXCEEDANCES: "by order statistics, counting every failed case as a load above it",
        }[parsed.variant]
        return (f"one-sided upper tolerance limit {how}: at least {format_level(parsed.level)} % of "
                f"openings below it, with {format_level(parsed.confidence)} % confidence")
    if parsed is not None and parsed.kind == "percentile":
        return f"the {format_level(parsed.level)}th percentile (a point estimate)"
    if key == "max":
        return "the largest case"
    return key


def _order_statistic_sentences(summary: Mapping, unit: str) -> list[str]:
    """How the order-statistic limit sits in the sample, and its lognormal twin only with
    the test of the upper tail it rests on."""
    if not summary.get("n"):
        return []
    p, c = 99.865, 90.0
    out = []
    rank = as_float(summary.get(rank_key(p, c)))
    if math.isfinite(rank):
        which = "the largest" if rank == 1 else f"the {ordinal(int(rank))} largest"
        out.append(f"Over the inflated cases the order-statistic limit is {which} of the "
                   f"{format_sig(summary.get('n'))} values; it exists from "
                   f"{format_sig(summary.get(cases_required_key(p, c)))} cases on.")
    sentence = parametric_sentence(summary, unit)
    if sentence:
        out.append(sentence)
    return out


def parametric_sentence(summary: Mapping, unit: str) -> str:
    """The lognormal 99.865 %/90 % limit with the upper-tail test it rests on
    (:func:`pipeline.stats.existence.upper_tail_test`), or why it is not offered."""
    from pipeline.stats.existence import TAIL_TEST  # scipy: only when there is a test to cite

    limit = summary.get(tolerance_key(99.865, 90, "lognormal"))
    test = summary.get("tail_test_lognormal")
    if limit is None or not isinstance(test, Mapping):
        return ""
    if test.get("supported") is None:
        return ("No parametric limit is offered: too few cases to test the upper tail a lognormal "
                f"limit would rest on ({TAIL_TEST}, at least 5 cases expected above a tested level).")
    verdict = ("does not reject" if test["supported"] else "rejects")
    use = ("it may be read beside the order-statistic limit" if test["supported"]
           else "so it is no alternative to the order-statistic limit")
    return (f"A lognormal limit (the normal limit of ln(load)) would be {format_sig(limit)}{unit}; the test of "
            f"the upper tail it rests on ({TAIL_TEST}) {verdict} the lognormal tail "
            f"(p = {format_sig(test.get('p_value'), 2)}): {use}.")


def _inflated_only_sentence(envelope: Mapping, unit: str) -> list[str]:
    """The design load over the inflated cases alone, beside the conservative one."""
    only = envelope.get(DESIGN_LOAD_INFLATED_ONLY_KEY)
    if only is None:
        return []
    tail = ("the design load counts every failed case as a load above it, the conservative reading, since a case "
            "that gave no load may hide a high one" if envelope.get(DESIGN_LOAD_VALUE_KEYS["peak_force_N"]) is not None
            else "it is not a design load: counted as loads above it, the failures leave none")
    return [f"Over the inflated cases alone (failures left out rather than counted as exceedances) the same "
            f"limit is {format_sig(only)}{unit} (`{DESIGN_LOAD_INFLATED_ONLY_KEY}`); {tail}."]


def convergence_statement(envelope: Mapping, unit: str) -> str:
    """The design load at N/4, N/2 and N cases (envelope.json's ``design_load_convergence``),
    and whether the run is long enough for its tail."""
    entry = envelope.get(CONVERGENCE_KEY)
    if not isinstance(entry, Mapping):
        return ""
    parts = [f"N = {format_sig(n)}: {format_sig(v)}{unit if v is not None else ''}"
             for n, v in zip(entry.get("n_cases") or [], entry.get("design_load") or [])]
    what = ("Design load" if math.isfinite(design_load_of(envelope)[0])
            else "The same statistic (not a design load: there is none)")
    head = f"{what} from the first N/4, N/2 and N cases: " + "; ".join(parts) + "."
    if entry.get("converged") is False:
        return f"> **WARNING: {entry.get('note')}.** {head}"
    return f"{head} Convergence: {entry.get('note')}."


def plausibility_statement(envelope: Mapping) -> str:
    """The design load's opening-load factor C_x and payload load factor, flagged when C_x
    exceeds the stated bound (envelope.json's ``plausibility``)."""
    entry = envelope.get(PLAUSIBILITY_KEY)
    if not isinstance(entry, Mapping) or entry.get("design_opening_load_factor") is None:
        return ""
    bound = format_sig(entry.get("c_x_plausible_max"), 2)
    where = ("the design load's statistic" if math.isfinite(design_load_of(envelope)[0])
             else "the same statistic (no design load)")
    text = (f"At {where} the opening-load factor C_x = F / (q0 C_D0 S_0) is "
            f"{format_sig(entry.get('design_opening_load_factor'))} (model only "
            f"{format_sig(entry.get('design_opening_load_factor_model'))}) and the payload's load factor "
            f"{format_sig(entry.get('design_payload_load_factor'))} g (model only "
            f"{format_sig(entry.get('design_payload_load_factor_model'))} g). Knacke's Parachute Recovery Systems "
            f"Design Manual (NWC TP 6575, 1992, Ch. 5) gives C_x up to about 1.8-2 for infinite-mass openings; "
            f"with the 3-sigma scatter of the test residuals (a factor of about 2.5) a design C_x above {bound} "
            "is beyond what published openings support.")
    if entry.get("implausible"):
        return f"> **WARNING: implausible design load: its C_x exceeds {bound}.** " + text
    return text


def design_load_statement(envelope: Mapping) -> str:
    """The opening paragraph of a report: the design load, its basis, N, failures, how sure.

    Parameters
    ----------
    envelope : mapping
        ``envelope.json`` (``design_load_N`` or ``design_load_fx``,
        ``design_load_statistic``, ``design_load_basis``, ``design_load_reason``, the
        quantities' summaries, ``status_counts``, ``n_cases``).

    Returns
    -------
    str
        Markdown; the first bold number is the design load, formatted by
        :func:`format_sig`; without one (a null value), the first line is a warning
        that says why.
    """
    load, quantity, statistic, basis = design_load_of(envelope)
    unit = " N" if quantity == "peak_force_N" else ""
    symbol = "" if quantity == "peak_force_N" else "f_x0 = "
    summary = envelope.get(quantity) or {}
    n_ok = summary.get("n")
    n_failed = summary.get("n_failed", 0) or 0
    n_cases = envelope.get(N_CASES_KEY, (n_ok or 0) + n_failed)
    where = f"`{statistic}` of `{quantity}` in envelope.json" if statistic else f"`{quantity}`"
    reason = envelope.get(DESIGN_LOAD_REASON_KEY)
    scheme = envelope.get(UNCERTAINTY_SCHEME_KEY)
    scheme_text = f" Uncertainty scheme: `{scheme}`." if scheme else ""
    if math.isnan(load):
        why = f": {reason}" if reason else f" ({basis})"
        key = DESIGN_LOAD_VALUE_KEYS.get(quantity, "design load")
        lines = [f"> **WARNING: no design load{why}.** envelope.json gives `{key}: null`. "
                 f"No other statistic stands in for {f'`{statistic}`' if statistic else 'it'}; the statistics "
                 f"that exist are given below.{scheme_text}"]
    else:
        kn = f" ({format_sig(load / 1000.0)} kN)" if unit else " (dimensionless: F / (q0 S_p))"
        lines = [f"**Design load: {symbol}{format_sig(load)}{unit}**{kn}: {basis} ({where}).{scheme_text}"]
    fail_text = (f"{format_sig(n_failed)} failed ({format_sig(as_float(summary.get('failure_fraction')) * 100)} %)"
                 if n_failed else "none failed")
    tail = (" The distributions describe the load given a successful inflation; see "
            "[Failed cases](#failed-cases) for how the failures enter." if n_failed else "")
    lines += ["", f"It rests on N = {format_sig(n_ok)} cases that inflated, of {format_sig(n_cases)} run; "
              f"{fail_text}.{tail}"]
    sure = _inflated_only_sentence(envelope, unit) + _order_statistic_sentences(summary, unit)
    for level in (99.865, 99.0):
        if percentile_key(level) in summary:
            sure.append(f"P{format_level(level)} = {format_sig(summary.get(percentile_key(level)))}{unit}, "
                        f"95 % confidence interval {interval_text(summary.get(percentile_ci_key(level)))}{unit}.")
            break
    if sure:
        lines += ["", " ".join(sure)]
    for extra in (convergence_statement(envelope, unit), plausibility_statement(envelope),
                  model_form_statement(envelope), outside_data_statement(envelope)):
        if extra:
            lines += ["", extra]
    return "\n".join(lines)


def model_form_statement(envelope: Mapping) -> str:
    """How the model-form factor enters the design load (envelope.json's ``model_form``),
    with the model-only design load beside it; empty for an envelope without the entry."""
    entry = envelope.get(MODEL_FORM_KEY)
    if not isinstance(entry, Mapping):
        return ""
    only = as_float(envelope.get(DESIGN_LOAD_MODEL_ONLY_KEY))
    only_text = (f"{format_sig(only)} N ({format_sig(only / 1000.0)} kN)" if math.isfinite(only) else "n/a")
    quantity = envelope.get(DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY) or "peak_force_model_N"
    if envelope.get(DESIGN_LOAD_VALUE_KEYS["peak_force_N"]) is None and math.isfinite(only):
        return (f"The model alone gives {only_text} for the same statistic (`{DESIGN_LOAD_MODEL_ONLY_KEY}` of "
                f"`{quantity}`): it carries no model-form uncertainty and is not a design load.")
    if not entry.get("applied"):
        return (f"The design load is the model's alone: no model-form factor ({entry.get('method')}). "
                f"Model only: {only_text}.")
    force = entry.get("force_factor") or {}
    head = (f"**Design load of the model alone: {only_text}** (the same statistic of `{quantity}`, "
            f"`{DESIGN_LOAD_MODEL_ONLY_KEY}`). The design load above includes the model-form uncertainty")
    if entry.get("scheme") == "reconstruction":
        return (head + f" by the reconstruction scheme: each case draws its C_R / C_D and its force factor F "
                f"together from the type's reconstructed tests (a bivariate Student-t of {format_sig(force.get('df'))} "
                f"degrees of freedom, `{force.get('key')}` of `metrics/model_form.json`; the evidence section "
                "below); the peak force is the model's at that C_R / C_D times F, and the inflation time carries no "
                "further factor.")
    credit = ("a favourable bias (a model that over-predicts) is credited" if entry.get("credit_favourable_bias")
              else "a favourable bias (a model that over-predicts) is not credited")
    return (head + f" by the residual-factor scheme: each case's peak force is the model's times its own factor F, "
            f"ln F = -b + s T with T Student-t of {format_sig(force.get('df'))} degrees of freedom (the predictive "
            "distribution of a new residual, Hahn and Meeker, Statistical Intervals, Ch. 4), from the type's "
            f"leave-one-out residuals ln(model / test) (`{force.get('key')}` of `metrics/model_form.json`, "
            f"n = {format_sig(force.get('n'))}): b = {format_sig(force.get('bias_log'))} ({credit}), "
            f"s = {format_sig(force.get('sigma_log'))}. The inflation time carries its own factor "
            f"(`{entry.get('time_factor_key')}`).")


def outside_data_statement(envelope: Mapping) -> str:
    """The cases outside the test data's input ranges; a warning when some of them are
    among the cases that set the design load. Empty without the entries."""
    fraction = envelope.get(FRACTION_OUTSIDE_KEY)
    at = envelope.get(OUTSIDE_AT_DESIGN_LOAD_KEY)
    if fraction is None and not isinstance(at, Mapping):
        return ""
    share = f"{format_sig(100.0 * as_float(fraction))} %" if fraction is not None else "n/a"
    head = (f"Cases outside the test data's input ranges (k_t, k_p, Mach number of the type's "
            f"calibrating rows; `{FRACTION_OUTSIDE_KEY}`): {share} of all cases.")
    if not isinstance(at, Mapping) or not at.get("warning"):
        n = at.get("n_cases") if isinstance(at, Mapping) else None
        return head + (f" None of the {format_sig(n)} cases at or above the design load is among them." if n else "")
    inputs = ", ".join(f"{k or 'unknown'}: {v}" for k, v in (at.get("flagged_inputs") or {}).items())
    return (f"> **WARNING: {format_sig(at.get('n_flagged'))} of the {format_sig(at.get('n_cases'))} cases at or "
            f"above the design load lie outside the test data's input ranges** ({inputs}; case ids "
            f"{', '.join(str(c) for c in at.get('flagged_case_ids') or [])}): the load there is the model's "
            "extrapolation, not supported by a test (`" + OUTSIDE_AT_DESIGN_LOAD_KEY + "`). " + head)


#: Keys of a quantity's summary in :func:`summary_markdown`, in order.
SUMMARY_KEYS: tuple[str, ...] = (
    "n", "n_failed", percentile_key(50), percentile_key(99), percentile_key(99.865),
    tolerance_key(99, 90), tolerance_key(99, 95), tolerance_key(99.865, 90),
)


def summary_markdown(experiment: Mapping, envelope: Mapping) -> str:
    """A short summary for a viewer's text panel: experiment, design load, key numbers.

    Parameters
    ----------
    experiment : mapping
        ``experiment.json``.
    envelope : mapping
        ``envelope.json``.

    Returns
    -------
    str
        Markdown.
    """
    sampling = experiment.get("sampling") or {}
    out = [f"# {experiment.get('name', 'experiment')}", "", str(experiment.get("description", "")).strip(), "",
           "## Design load", "", design_load_statement(envelope), "",
           f"Sampling: {sampling.get('method', '?')}, n = {sampling.get('n', '?')}, seed {sampling.get('seed', '?')}.",
           ""]
    qs = quantities_of(envelope)
    keys = [k for k in SUMMARY_KEYS if any(k in envelope[q] for q in qs)]
    rows = [[k] + [format_sig(envelope[q].get(k)) for q in qs] for k in keys]
    out += ["## Envelope", "", markdown_table(["key"] + [QUANTITY_LABELS.get(q, q) for q in qs], rows), ""]
    counts = envelope.get(STATUS_COUNTS_KEY) or {}
    if counts:
        out += ["## Cases by status", "", markdown_table(["status", "cases"], [[s, c] for s, c in counts.items()]),
                ""]
    return "\n".join(out).rstrip() + "\n"
