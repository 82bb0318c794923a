"""The report's section on the evidence behind the load: the experiment's own parachute
type only (its tests, failures, calibration, predictive distribution, held-out tests and
what more tests would buy), from ``metrics/model_form.json`` and ``metrics/validation.json``
(``docs/model_form.md``). Nothing of another type is quoted: a ringsail's report says
nothing of the disk-gap-band's fit."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from pipeline.outputs.summary import format_sig, interval_text, markdown_table
from pipeline.stats.keys import STAGES_KEY

#: What each scheme does, in one sentence.
SCHEME_TEXT = {
    "reconstruction": ("each calibrating test of the type was reconstructed on its own (the C_R / C_D that "
                       "reproduces its inflation time, then the force factor that reproduces its peak force); "
                       "every case draws the pair from the type's predictive Student-t of those values, with "
                       "B_x, B_r, r0, c_d_factor and R_p / D_0 held at the values the reconstruction used "
                       "(each uncertainty counted once)"),
    "residual_factor": ("every case carries a force factor (and a time factor) drawn from the predictive "
                        "Student-t of the type's out-of-sample residuals ln(model / test), on top of the "
                        "experiment's coefficient dispersions"),
}


def _pct(value: Any) -> str:
    return "n/a" if not isinstance(value, (int, float)) or not math.isfinite(value) else f"{100 * value:.3g} %"


def _residual_rows(evidence: Mapping) -> list[list[str]]:
    rows = []
    for quantity, label in (("force", "peak force f_x0"), ("time", "inflation time t_i*")):
        block = (evidence.get("residuals") or {}).get(quantity) or {}
        loo, ins = block.get("loo") or {}, block.get("in_sample") or {}
        rows.append([label, format_sig(block.get("n"), 3), format_sig(loo.get("n_failures", 0), 3),
                     f"{format_sig(loo.get('mean_log_ratio'), 3)} ({format_sig(ins.get('mean_log_ratio'), 3)})",
                     f"{format_sig(loo.get('std_log_ratio'), 3)} ({format_sig(ins.get('std_log_ratio'), 3)})"])
    return rows


def _law_lines(record: Mapping, evidence: Mapping, pooling: Mapping) -> list[str]:
    scheme = record.get("scheme")
    law = record.get("distribution") or {}
    df = record.get("df")
    homogeneity = pooling.get("homogeneity") or {}
    levene = pooling.get("homogeneity_levene") or {}
    pooled = (f"scatter pooled over {len(pooling.get('types') or [])} types with {format_sig(pooling.get('df'), 3)} "
              f"degrees of freedom where a common variance holds (Bartlett p = {format_sig(homogeneity.get('p_value'), 2)}, "
              f"Levene p = {format_sig(levene.get('p_value'), 2)} for the force)")
    if scheme == "reconstruction" and law:
        loc, scale = law["location"], law["scale"]
        sd = [math.sqrt(scale[i][i]) for i in range(2)]
        rho = scale[0][1] / (sd[0] * sd[1]) if sd[0] > 0 and sd[1] > 0 else float("nan")
        node = (evidence.get("schemes") or {}).get("reconstruction") or {}
        out = [f"A new opening of the type draws (ln C_R / C_D, ln force factor) from a Student-t of "
               f"{format_sig(df, 3)} degrees of freedom: median C_R / C_D {format_sig(math.exp(loc[0]), 3)} "
               f"(scale {format_sig(sd[0], 3)} in ln), median force factor {format_sig(math.exp(loc[1]), 3)} "
               f"(scale {format_sig(sd[1], 3)} in ln), correlation {format_sig(rho, 2)}; {pooled}."]
        below = node.get("p_below_opening_limit")
        if isinstance(below, (int, float)) and below > 0:
            out.append(f"Of that distribution {_pct(below)} lies below C_R / C_D = "
                       f"{format_sig(node.get('c_r_over_c_d_opening_limit'), 3)}, where the model's canopy cannot "
                       "open (C_R must exceed C_D / (2 cos theta)): those cases end as failures, and the design load "
                       "counts each as an exceedance.")
        return out
    force = (record.get("factors") or {}).get("force") or {}
    if scheme == "residual_factor" and force:
        return [f"Each case's force factor: ln F = -b + s T, b = {format_sig(force.get('bias_log'), 3)}, "
                f"s = {format_sig(force.get('sigma_log'), 3)}, T Student-t of {format_sig(force.get('df'), 3)} degrees "
                f"of freedom (the residuals' leave-one-out mean where it makes the load more severe; {pooled})."]
    return []


def _validation_lines(kind: str, validation: Mapping | None) -> list[str]:
    by_type = ((validation or {}).get("by_type") or {}).get(kind)
    if not by_type:
        return [f"Held-out tests: none of {kind.replace('_', ' ')} (`params.yaml` `testdata.validate`): the model "
                "form of this type is not checked on independent data.", ""]
    rows = []
    for scheme, block in (by_type.get("schemes") or {}).items():
        for quantity in ("force", "time"):
            q = block.get(quantity) or {}
            if not q.get("n"):
                continue
            cov, width = q.get("coverage") or {}, q.get("width") or {}
            rows.append([scheme, quantity, format_sig(q.get("n"), 3),
                         f"{cov.get('n_below_p99_865')} of {q.get('n')}",
                         f"{format_sig(width.get('median'), 3)} ({format_sig(width.get('min'), 3)} to "
                         f"{format_sig(width.get('max'), 3)})"])
    out = [f"Held-out tests of {kind.replace('_', ' ')} (never used to calibrate), each predicted by the type's own "
           "calibration and model form (`metrics/validation.json`):", ""]
    if rows:
        out += [markdown_table(["scheme", "quantity", "tests", "measured below the predicted P99.865",
                                "width: P99.865 / measured, median (range)"], rows,
                               ["---", "---", "--:", "--:", "--:"]), ""]
    missing = by_type.get("no_prediction") or []
    if missing:
        out += ["No prediction (counted, not dropped): " + "; ".join(missing) + ".", ""]
    return out


def _price_lines(price: Sequence[Mapping] | None, kind: str) -> list[str]:
    if not price:
        return []
    rows = [[format_sig(p.get("n_tests"), 3) + (" (today)" if p.get("today") else ""),
             format_sig(p.get("force_factor_p99865"), 3),
             format_sig(p["design_load_N"] / 1e3, 4) if p.get("design_load_N") is not None else
             f"none: {p.get('reason')}"] for p in price]
    return [f"What more tests would buy: the design load expected with n tests of {kind.replace('_', ' ')} at "
            "today's scatter and bias (each test narrows the force factor's predictive law; the cases' model-only "
            "peaks held as they are, so the curve is conservative).", "",
            markdown_table(["tests of the type", "force factor P99.865 [-]", "design load [kN]"], rows,
                           ["--:", "--:", "--:"]), ""]


def evidence_section(experiment: Mapping, envelope: Mapping | None, model_form: Mapping | None,
                     validation: Mapping | None) -> list[str]:
    """"The evidence behind the load": the experiment's parachute type only.

    Parameters
    ----------
    experiment : mapping
        ``experiment.json`` (its ``model_form`` record and ``parachute.type``).
    envelope : mapping, optional
        ``envelope.json`` (its ``price_of_evidence``).
    model_form : mapping, optional
        ``metrics/model_form.json``.
    validation : mapping, optional
        ``metrics/validation.json``.

    Returns
    -------
    list of str
        Markdown lines; empty for an experiment without model form.
    """
    record = experiment.get("model_form") or {}
    kind = record.get("parachute_type")
    if not kind:
        return []
    out = ["## The evidence behind the load", ""]
    scheme = record.get("scheme")
    out += [f"Parachute type: {kind.replace('_', ' ')}. Uncertainty scheme: `{scheme}`: "
            f"{SCHEME_TEXT.get(scheme, '')}.", ""]
    if isinstance((envelope or {}).get(STAGES_KEY), Mapping):  # a reefed opening
        out += ["For this reefed opening the evidence below, fitted on unreefed openings, carries to none of its "
                "stages ([Loads per stage](#loads-per-stage)): it is that of the type, not of these loads.", ""]
    evidence = ((model_form or {}).get("types") or {}).get(kind)
    if evidence is None:
        out += [f"No test evidence of {kind.replace('_', ' ')} was read (`metrics/model_form.json`).", ""]
        return out
    if not record.get("design_load_available", True):
        out += [f"No design load: {record.get('design_load_reason')}. The loads given are the model's alone.", ""]
    ratio = evidence.get("c_r_over_c_d") or {}
    out += [f"Calibrating tests of the type: {evidence.get('n_tests')} ({evidence.get('n_force')} with a peak force, "
            f"{evidence.get('n_time')} with an inflation time). C_R / C_D of the type "
            f"{format_sig(ratio.get('value'), 4)}, 95 % interval {interval_text(ratio.get('ci95'))}, "
            f"{ratio.get('basis')} ({ratio.get('n')} time tests, C_D rule `{ratio.get('c_d_rule')}`).", ""]
    failures = evidence.get("failures") or []
    out += [("Failures of the model on the type's tests (counted, never dropped): "
             + "; ".join(f"{f.get('source')} row {f.get('row')} ({f.get('quantity')}): {f.get('reason')}"
                         for f in failures) + ".") if failures else
            "Every calibrating test of the type is predicted by the model (no failure).", ""]
    out += ["Residuals ln(model / test) of the type, leave-one-out (each test predicted with C_R / C_D fitted "
            "without it), in-sample in brackets:", "",
            markdown_table(["quantity", "tests", "failures", "mean", "standard deviation"], _residual_rows(evidence),
                           ["---", "--:", "--:", "--:", "--:"]), ""]
    if record.get("design_load_available", True):
        out += _law_lines(record, evidence, (model_form or {}).get("pooling") or {})
        out += [""]
    out += _validation_lines(kind, validation)
    out += _price_lines((envelope or {}).get("price_of_evidence"), kind)
    return out
