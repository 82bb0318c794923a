"""The report's first page: the answer in one page.

The design load and its interval as newtons, g and C_x; the model-only load; the evidence
it rests on (the type, its tests, the counts); the cases outside the test data; the figure
of the peak-force distribution; and Knacke's handbook estimate beside it, as a
cross-check (:mod:`pipeline.handbook.knacke`); for a reefed opening, the stage that governs
(:func:`pipeline.report.stages.governing_stage_line`). Every number is read from envelope.json,
experiment.json and the evidence files, or computed by the handbook module from the
cases' inputs; the sections after this page give the detail.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from pipeline.coefficients import area_ratio
from pipeline.errors import InputError
from pipeline.handbook.knacke import knacke_estimate
from pipeline.outputs.folder import OutputFolder
from pipeline.outputs.summary import as_float, design_load_of, format_sig, interval_text, markdown_table
from pipeline.physics.load_factors import G0_M_S2
from pipeline.report.stages import governing_stage_line
from pipeline.stats.keys import (
    DESIGN_LOAD_REASON_KEY,
    FRACTION_OUTSIDE_KEY,
    N_CASES_KEY,
    OUTSIDE_AT_DESIGN_LOAD_KEY,
    format_level,
    parse_key,
    percentile_ci_key,
    percentile_key,
)

__all__ = ["ANSWER_TITLE", "answer_section", "handbook_comparison"]

#: The first page's heading.
ANSWER_TITLE = "## The answer on one page"
#: The columns of the answer's table: (envelope.json quantity, its model-only twin, heading).
_COLUMNS = (("peak_force_N", "peak_force_model_N", "force [N]"),
            ("payload_load_factor", "payload_load_factor_model", "payload load [g]"),
            ("opening_load_factor", "opening_load_factor_model", "C_x = F / (q0 C_D0 S_0) [-]"))
#: The percentile of the load the page quotes with its interval [%].
_LEVEL = 99.865


def _value(envelope: Mapping, quantity: str, key: str) -> str:
    return format_sig((envelope.get(quantity) or {}).get(key))


def _load_table(envelope: Mapping, statistic: str, handbook: Mapping | None, has_design_load: bool) -> str:
    """The first page's table; without a design load its first row says so in every column
    (the statistic of the cases is not one: the rows below give what exists)."""
    columns = [c for c in _COLUMNS if c[0] in envelope]
    parsed = parse_key(statistic) if statistic else None
    words = (f"{format_level(parsed.level)} % / {format_level(parsed.confidence)} % upper tolerance limit"
             if parsed is not None and parsed.kind == "tolerance" else "its statistic")
    rows = [[f"design load: {words}" + (f" (`{statistic}`)" if statistic else "")]
            + [_value(envelope, q, statistic) if has_design_load else "none (above)" for q, _, _ in columns],
            [f"P{format_level(_LEVEL)} of the load, 95 % confidence interval"]
            + [f"{_value(envelope, q, percentile_key(_LEVEL))} "
               f"{interval_text((envelope.get(q) or {}).get(percentile_ci_key(_LEVEL)))}" for q, _, _ in columns],
            ["model alone, same statistic (no model-form uncertainty)"]
            + [_value(envelope, m, statistic) for _, m, _ in columns]]
    if handbook is not None:
        rows.append([f"Knacke's handbook estimate, P{format_level(_LEVEL)} over the cases (cross-check)"]
                    + [format_sig(handbook["p99_865"].get(q)) for q, _, _ in columns])
    return markdown_table(["", *(label for _, _, label in columns)], rows, ["---"] + ["--:"] * len(columns))


def handbook_comparison(parachute_type: str | None, cases: pd.DataFrame | None) -> dict | None:
    """Knacke's estimate of each case's opening force, summarised at P50 and P99.865.

    Parameters
    ----------
    parachute_type : str, optional
        The experiment's parachute type.
    cases : pandas.DataFrame, optional
        ``cases.parquet`` (``c_d_table`` [-] and the columns of
        :func:`pipeline.handbook.knacke.knacke_estimate`).

    Returns
    -------
    dict or None
        ``p50`` and ``p99_865``: quantity (``peak_force_N`` [N], ``payload_load_factor``
        [g], ``opening_load_factor`` C_x X_1 [-]) -> numpy's linear percentile over the
        cases; ``mass_ratio``, ``x_1`` (P50 and range), the type's ``c_x``,
        ``fill_constant``, ``basis``; ``reason`` and nothing else where there is no
        estimate (a dimensionless experiment, a type without handbook numbers).
    """
    if cases is None or parachute_type is None or "c_d_table" not in cases:
        return {"reason": "the experiment has no dimensional cases (cases.parquet with C_D, density and masses)"}
    try:
        est = knacke_estimate(parachute_type, {c: cases[c].to_numpy() for c in cases.columns},
                              cases["c_d_table"].to_numpy(dtype=float) * area_ratio())
    except InputError as err:
        return {"reason": str(err)}
    force = np.asarray(est["force_N"], dtype=float)
    per_quantity = {"peak_force_N": force,
                    "payload_load_factor": force / (cases["forebody_mass_kg"].to_numpy(dtype=float) * G0_M_S2),
                    "opening_load_factor": est["c_x"] * np.asarray(est["x_1"], dtype=float)}
    out: dict = {key: {q: float(np.percentile(v, level)) for q, v in per_quantity.items()}
                 for key, level in (("p50", 50.0), ("p99_865", _LEVEL))}
    out.update({k: est[k] for k in ("c_x", "fill_constant", "growth_exponent", "basis")})
    for name in ("mass_ratio", "x_1"):
        v = np.asarray(est[name], dtype=float)
        out[name] = {"p50": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}
    return out


def _handbook_lines(handbook: Mapping, envelope: Mapping, reefed: bool = False) -> list[str]:
    if "reason" in handbook:
        return [f"- **Handbook cross-check**: none ({handbook['reason']}).", ""]
    model = envelope.get("peak_force_model_N") or {}
    r_m, x_1 = handbook["mass_ratio"], handbook["x_1"]
    return [f"- **Handbook cross-check** (Knacke, Parachute Recovery Systems Design Manual, NWC TP 6575, 1992, "
            f"Sec. 5): F = C_x X_1 q C_D S per case, with C_x = {format_sig(handbook['c_x'], 3)} (infinite mass) and "
            f"X_1 from the mass ratio R_m = rho (C_D S)^(3/2) / m by Pflanz's integration with the fill constant "
            f"n = {format_sig(handbook['fill_constant'], 3)}; C_x and n are assumptions (typical handbook values, not "
            "checked against the handbook's tables; `pipeline/handbook/knacke.py`). Here R_m = "
            f"{format_sig(r_m['p50'], 3)} (median; {format_sig(r_m['min'], 3)} to {format_sig(r_m['max'], 3)}), "
            f"X_1 = {format_sig(x_1['p50'], 3)} ({format_sig(x_1['min'], 3)} to {format_sig(x_1['max'], 3)}). "
            f"Median {format_sig(handbook['p50']['peak_force_N'])} N against the model's "
            f"{format_sig(model.get(percentile_key(50)))} N; P{format_level(_LEVEL)} "
            f"{format_sig(handbook['p99_865']['peak_force_N'])} N against the model's "
            f"{format_sig(model.get(percentile_key(_LEVEL)))} N. It is a cross-check, not the answer: the handbook "
            "has neither the inflation dynamics nor the model-form uncertainty of the test evidence."
            + (" For this reefed opening it is the full canopy opened unreefed at the deployment's q0, which the "
               "reefed sequence never does: the staged cross-check is under [Loads per stage](#loads-per-stage)."
               if reefed else ""), ""]


def _evidence_line(experiment: Mapping, envelope: Mapping, validation: Mapping | None) -> str:
    record = experiment.get("model_form") or {}
    kind = record.get("parachute_type") or (experiment.get("parachute") or {}).get("type")
    n_cases = envelope.get(N_CASES_KEY)
    summary = envelope.get("peak_force_N") or envelope.get("fx_max") or {}
    cases = (f"{format_sig(summary.get('n'))} of {format_sig(n_cases)} cases inflated, "
             f"{format_sig(summary.get('n_failed', 0) or 0)} failed")
    if not record.get("applied"):
        return (f"- **Evidence**: {cases}; no model-form uncertainty from test data "
                f"({record.get('reason') or 'the experiment applies none'}): the loads are the model's alone.")
    counts = record.get("evidence") or {}
    held = ((((validation or {}).get("by_type") or {}).get(kind) or {}).get("schemes") or {}).get(
        record.get("scheme")) or {}
    force = held.get("force") or {}
    held_text = (f"{(force.get('coverage') or {}).get('n_below_p99_865')} of {force.get('n')} held-out peak forces "
                 "measured below the predicted P99.865" if force.get("n") else "no held-out test of the type")
    return (f"- **Evidence**: parachute type {str(kind).replace('_', ' ')}, scheme `{record.get('scheme')}`; "
            f"{counts.get('n_tests')} calibrating tests of the type ({counts.get('n_force')} with a peak force, "
            f"{counts.get('n_time')} with an inflation time); {held_text}; {cases}.")


def _outside_line(envelope: Mapping) -> str:
    fraction = envelope.get(FRACTION_OUTSIDE_KEY)
    at = envelope.get(OUTSIDE_AT_DESIGN_LOAD_KEY)
    share = f"{format_sig(100.0 * as_float(fraction))} % of all cases" if fraction is not None else "not checked"
    if isinstance(at, Mapping) and at.get("n_cases"):
        return (f"- **Cases outside the test data** (k_t, k_p, Mach of the type's calibrating tests): {share}; "
                f"{format_sig(at.get('n_flagged', 0) or 0)} of the {format_sig(at.get('n_cases'))} cases at or above "
                "the design load" + (" (**the load there is an extrapolation**)." if at.get("warning") else "."))
    return f"- **Cases outside the test data** (k_t, k_p, Mach of the type's calibrating tests): {share}."


def answer_section(folder: OutputFolder, figs: Mapping[str, str], validation: Mapping | None = None) -> list[str]:
    """The report's first page (Markdown lines), ending in a page break.

    Parameters
    ----------
    folder : OutputFolder
        The output folder's content (envelope.json, experiment.json, cases.parquet).
    figs : mapping of str to str
        Figure key -> file name (``distribution``: the peak-force distribution).
    validation : mapping, optional
        ``metrics/validation.json`` (the type's held-out tests).

    Returns
    -------
    list of str
    """
    env, exp = folder.envelope, folder.experiment
    load, quantity, statistic, basis = design_load_of(env)
    out = [ANSWER_TITLE, ""]
    if math.isnan(load):
        out += [f"> **No design load: {env.get(DESIGN_LOAD_REASON_KEY) or basis}.** The numbers below are "
                "statistics of the cases, not a design load.", ""]
    elif quantity == "peak_force_N":
        out += [f"**Design load {format_sig(load)} N ({format_sig(load / 1e3)} kN)**: {basis}.", ""]
    else:
        out += [f"**Design load f_x0 = {format_sig(load)}** (dimensionless, F / (q0 S_p)): {basis}.", ""]
    kind = (exp.get("parachute") or {}).get("type")
    handbook = handbook_comparison(kind, folder.cases) if quantity == "peak_force_N" else None
    if quantity == "peak_force_N":
        out += [_load_table(env, statistic, handbook if handbook and "reason" not in handbook else None,
                            not math.isnan(load)), ""]
    out += [_evidence_line(exp, env, validation), _outside_line(env)]
    governing = governing_stage_line(env)  # a reefed opening only
    if governing:
        out.append(governing)
    out += _handbook_lines(handbook, env, bool(exp.get("reefing"))) if handbook is not None else [""]
    if "distribution" in figs:
        out += [f"![Peak force distribution](figures/{figs['distribution']})", "",
                "*Peak force of the inflated cases: histogram and exceedance curve with the percentiles and the "
                "tolerance limits marked (details in [Peak force distribution](#peak-force-distribution)).*", ""]
    out += ["The sections below give each number's derivation and the statistics behind it.", "",
            '<div style="page-break-after: always"></div>', ""]
    return out
