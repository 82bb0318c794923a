"""The report of a reefed opening: a section per stage and the staged drag-area cross-check.

Every number is read from envelope.json's ``stages``, ``peak_stage`` and
``skipped_share_of_highest`` (:mod:`pipeline.montecarlo.stage_envelope`), except the
cross-check, which runs the empirical staged drag-area model
(:func:`pipeline.handbook.staged_drag_area.staged_opening`) once on the nominal case with
experiment.json's ``reefing.cross_check`` parameters. An unreefed experiment (no
``stages`` in envelope.json) has none of these sections.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from pipeline.errors import InputError
from pipeline.model.inputs import REEFED_STAGE_STATUS_MEANINGS
from pipeline.outputs.folder import OutputFolder
from pipeline.outputs.summary import format_sig, interval_text, markdown_table
from pipeline.stats.keys import (
    PEAK_STAGE_KEY,
    SKIPPED_SHARE_KEY,
    STAGES_KEY,
    format_level,
    percentile_ci_key,
    percentile_key,
    rank_key,
    tolerance_key,
)

__all__ = ["CROSS_CHECK_LABEL", "cross_check", "governing_stage_line", "stage_name", "stages_section"]

#: How the report names the comparison with the staged drag-area model.
CROSS_CHECK_LABEL = "a cross-check, not a calibration"
#: cases.parquet columns of the nominal case of the cross-check (their median over the cases).
NOMINAL_COLUMNS = ("d0_m", "forebody_mass_kg", "parachute_mass_kg", "velocity_m_s", "altitude_m",
                   "trajectory_angle_deg", "c_d", "sp_m2")
#: Time after the last disreef the cross-check integrates at least [s] (longer where the
#: full stage's fill and ramp need it).
CROSS_CHECK_AFTER_LAST_DISREEF_S = 60.0


def stage_name(label: str) -> str:
    """A stage label in words: "reefed_2" -> "reefed stage 2", "full" -> "full opening"."""
    return "full opening" if label == "full" else f"reefed stage {label.rsplit('_', 1)[1]}"


def _unit_text(unit: str | None) -> str:
    return "" if unit in (None, "1") else f" {unit}"


def _load_rows(entry: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(label, key) of a stage table's rows."""
    p, c = 99.865, 90.0
    return [("cases with a load", "n"), ("counted as loads above every limit", "n_failed"),
            ("P50", percentile_key(50)), ("P99", percentile_key(99)),
            ("P99, 95 % confidence interval", percentile_ci_key(99)),
            (f"P{format_level(p)}", percentile_key(p)),
            (f"P{format_level(p)}, 95 % confidence interval", percentile_ci_key(p)),
            (f"{format_level(p)} % / {format_level(c)} % upper tolerance limit, order statistics",
             tolerance_key(p, c)),
            ("the same, the cases counted above taken as loads above it (the design load's statistic)",
             tolerance_key(p, c, "failures_as_exceedances")),
            (f"rank from the top of the {format_level(p)} % / {format_level(c)} % limit", rank_key(p, c))]


def _cell(summary: Mapping[str, Any] | None, key: str) -> str:
    if not summary:
        return "—"
    value = summary.get(key)
    if isinstance(value, (list, tuple)):
        return interval_text(value)
    return format_sig(value)


def _heading(what: str, entry: Mapping[str, Any], symbol: str) -> str:
    unit = entry.get("unit")
    return f"{what} [{unit}]" if unit not in (None, "1") else f"{what} {symbol} [-]"


def _loads_table(entry: Mapping[str, Any]) -> str:
    force = entry.get("peak_force") or {}
    line = entry.get("line_tension")
    header = ["statistic", "key", _heading("peak force", force, "f_x")]
    if line is not None:
        header.append(_heading("reefing-line tension, the model's own", line, "f_r"))
    rows = []
    for label, key in _load_rows(entry):
        row = [label, f"`{key}`", _cell(force.get("summary"), key)]
        if line is not None:
            row.append(_cell(line.get("summary"), key))
        rows.append(row)
    return markdown_table(header, rows, ["---", "---"] + ["--:"] * (len(header) - 2))


def _status_lines(label: str, entry: Mapping[str, Any], total: int) -> list[str]:
    counts = entry.get("status_counts") or {}
    if label == "full":
        text = ", ".join(f"`{s}` {format_sig(int(n))}" for s, n in counts.items())
        return [f"Cases by status (the case's own, [Failed cases](#failed-cases)): {text}.", ""]
    rows = [[f"`{s}`", format_sig(int(n)), format_sig(100.0 * int(n) / total) if total else "n/a",
             REEFED_STAGE_STATUS_MEANINGS.get(s, "")] for s, n in counts.items() if int(n) or s != "none"]
    return ["How the stage ended, per case (`status_counts`):", "",
            markdown_table(["status", "cases", "% of cases", "meaning"], rows, ["---", "--:", "--:", "---"]), ""]


def _share_text(entry: Mapping[str, Any] | None, what: str) -> str:
    if not isinstance(entry, Mapping):
        return ""
    if "not_applicable" in entry:
        return f"Skipped stages among its highest loads: not applicable ({entry['not_applicable']})."
    parts = []
    for key, value in entry.items():
        if not (isinstance(value, Mapping) and "n_cases" in value):
            continue
        level = key.removeprefix("p").replace("_", ".")
        head = (f"at or above P{level} ({format_sig(value.get('threshold'))}): {format_sig(value['n_cases'])} cases, "
                f"{format_sig(value['n_with_skipped_stage'])} {what}")
        share = value.get("share")
        parts.append(head + (f", a share of {format_sig(share, 3)} (exact 95 % interval "
                             f"{interval_text(value.get('share_ci95'))})" if share is not None
                             else f" (no share: {value.get('reason')})"))
    return ("Skipped stages among the highest loads (`" + SKIPPED_SHARE_KEY + "`): " + "; ".join(parts) + "."
            if parts else "")


def _model_only_text(entry: Mapping[str, Any]) -> str:
    force = entry.get("peak_force") or {}
    limit = entry.get("design_load_model_only_N")
    unit = _unit_text(force.get("unit"))
    if limit is None:
        return (f"No model-only limit either: "
                f"{force.get('model_only_limit_reason') or force.get('reason') or 'not computed'}.")
    return (f"**Model only: {format_sig(limit)}{unit}** (`design_load_model_only_N`, the design load's statistic "
            f"`{force.get('statistic')}` of `{force.get('quantity')}`): {entry.get('basis')}. It is not a design load.")


def governing_stage_line(envelope: Mapping[str, Any]) -> str:
    """One line on the stage that sets the load (envelope.json's ``peak_stage``); "" unreefed."""
    peak = envelope.get(PEAK_STAGE_KEY)
    if not isinstance(peak, Mapping):
        return ""
    counts = ", ".join(f"{stage_name(s)} {format_sig(int(n))}" for s, n in (peak.get("counts") or {}).items())
    if peak.get("governing_stage") is None:
        return (f"- **Stage that governs**: none can be named ({peak.get('governing_reason')}). The stage that set "
                f"each inflated case's peak: {counts or 'none'}.")
    return (f"- **Stage that governs: the {stage_name(str(peak['governing_stage']))}** (`{peak['governing_stage']}`): "
            f"{peak.get('governing_basis')} (case {peak.get('governing_case_id')}). The stage that set each inflated "
            f"case's peak: {counts}.")


def stages_section(folder: OutputFolder) -> list[str]:
    """"Loads per stage": the governing stage, then a section per stage (its loads, its
    status counts, its line tension, the skipped-stage share), then the cross-check;
    nothing for an unreefed experiment."""
    env = folder.envelope
    stages = env.get(STAGES_KEY)
    if not isinstance(stages, Mapping):
        return []
    shares = env.get(SKIPPED_SHARE_KEY) or {}
    total = int(env.get("n_cases") or 0)
    out = ["## Loads per stage", "",
           "A reefed opening: up to three reefed stages, each held by its reefing line until its disreef time, "
           "then the full opening (docs/reefing.md). Each stage's peak force is the model's own (no model-form "
           "factor: the evidence was fitted on unreefed openings and carries to no stage, the reason under each "
           "stage), with the design load's statistic beside its percentiles as the model-only limit. The statistics "
           "are distribution-free only: percentiles and order-statistic limits exist for every distribution.", "",
           governing_stage_line(env), ""]
    overall = _share_text(shares.get("overall"), "with a skipped stage")
    if overall:
        out += [f"Over the whole history's peak ({(shares.get('overall') or {}).get('quantity')}): {overall}", ""]
    for label, entry in stages.items():
        time = (entry.get("time_of_peak") or {})
        time_summary = time.get("summary") or {}
        out += [f"### {stage_name(label).capitalize()} (`{label}`)", "",
                f"Population: {entry.get('population')}.", "",
                f"> **No design load**: {entry.get('reason')}.", "", _model_only_text(entry), "",
                _loads_table(entry), ""]
        if time_summary:
            out += [f"Time of the peak (`{time.get('quantity')}`): median {format_sig(time_summary.get('p50'))}"
                    f"{_unit_text(time.get('unit'))}, from {format_sig(time_summary.get('min'))} to "
                    f"{format_sig(time_summary.get('max'))}{_unit_text(time.get('unit'))}.", ""]
        line = entry.get("line_tension")
        if line is not None:
            out += [f"Reefing-line tension (`{line.get('quantity')}`): {line.get('source')}. Population: "
                    f"{line.get('population')}.", ""]
        out += _status_lines(label, entry, total)
        share = _share_text(shares.get(label), "after a skipped earlier stage")
        if share:
            out += [share, ""]
    out += cross_check_section(folder)
    return out


def _nominal(value: Any, where: str) -> float:
    """A field's nominal value: the number, or a dispersion's median."""
    from pipeline.experiments.distributions import parse_distribution

    if isinstance(value, Mapping):
        return parse_distribution({k: v for k, v in value.items() if k not in ("column", "unit", "path")},
                                  where).median()
    return float(value)


def _stage_ratio(stage: Mapping[str, Any], parachute_type: str | None, where: str) -> float:
    if stage.get("drag_area_ratio") is not None:
        return _nominal(stage["drag_area_ratio"], f"{where}.drag_area_ratio")
    from pipeline.physics.reefing import drag_area_ratio

    tau = _nominal(stage["reefing_ratio"], f"{where}.reefing_ratio")
    return float(drag_area_ratio(str(parachute_type), tau))


def cross_check(experiment: Mapping[str, Any], cases: pd.DataFrame | None) -> dict[str, Any]:
    """The staged drag-area model on the nominal case, per stage.

    Parameters
    ----------
    experiment : mapping
        experiment.json (``reefing.stages``: each stage's ``drag_area_ratio`` or
        ``reefing_ratio`` and ``disreef_time_s``, numbers or dispersions, their nominal
        value the number or the median; ``reefing.cross_check``: ``fill_constants``,
        ``opening_exponents``, ``overinflation``, ``overinflation_ramp_s``, one per
        stage, reefed then full, and ``velocity_exponent``; ``parachute.type``).
    cases : pandas.DataFrame, optional
        cases.parquet: the nominal case is the median over the cases of each of
        :data:`NOMINAL_COLUMNS` (D0 [m], masses [kg], V0 [m/s], altitude [m], path angle
        [deg]) and of the full drag area C_D S_p [m^2] (= C_D0 S_0, docs/reefing.md).

    Returns
    -------
    dict
        ``stages``: per stage label, ``drag_area_ratio`` [-], ``disreef_time_s`` [s],
        ``status``, ``peak_drag_N`` [N] and ``peak_riser_force_N`` [N] (the forebody's
        share m_f / m of it, the like of the inflation model's line force),
        ``time_of_peak_s`` [s]; ``nominal`` (the case's values); or ``reason`` alone where
        there is no cross-check (no cross_check section, no cases, a time origin other
        than line stretch, a bad value).
    """
    from pipeline.handbook.staged_drag_area import DragAreaStage, staged_opening

    reefing = experiment.get("reefing") or {}
    params = reefing.get("cross_check")
    if not isinstance(params, Mapping):
        return {"reason": "experiment.json's reefing section has no cross_check parameters"}
    if cases is None or any(c not in cases for c in NOMINAL_COLUMNS):
        return {"reason": "no dimensional cases.parquet (the nominal case needs " + ", ".join(NOMINAL_COLUMNS) + ")"}
    origin = str(reefing.get("time_origin") or "line_stretch")
    if origin != "line_stretch":
        return {"reason": f"reefing.time_origin {origin!r}: the cross-check takes disreef times from line stretch"}
    specs = list(reefing.get("stages") or [])
    try:
        ratios = [_stage_ratio(s, (experiment.get("parachute") or {}).get("type"), f"reefing.stages[{i}]")
                  for i, s in enumerate(specs)]
        disreef = [_nominal(s["disreef_time_s"], f"reefing.stages[{i}].disreef_time_s") for i, s in enumerate(specs)]
        lists = {k: list(params[k]) for k in ("fill_constants", "opening_exponents", "overinflation",
                                               "overinflation_ramp_s")}
        if any(len(v) != len(specs) + 1 for v in lists.values()):
            raise InputError(f"reefing.cross_check: expected {len(specs) + 1} entries per list (the reefed stages, "
                             "then the full one)")
        nominal = {c: float(np.median(cases[c].to_numpy(dtype=float))) for c in NOMINAL_COLUMNS}
        full = float(np.median(cases["c_d"].to_numpy(dtype=float) * cases["sp_m2"].to_numpy(dtype=float)))
        nominal["full_drag_area_m2"] = full

        def stage(k: int, area: float, t_disreef: float = math.inf) -> DragAreaStage:
            return DragAreaStage(area, lists["fill_constants"][k], lists["opening_exponents"][k],
                                 lists["overinflation"][k], lists["overinflation_ramp_s"][k], t_disreef)

        stages = [stage(k, ratio * full, t) for k, (ratio, t) in enumerate(zip(ratios, disreef))]
        stages.append(stage(len(specs), full))
        t_end = max(disreef, default=0.0) + CROSS_CHECK_AFTER_LAST_DISREEF_S

        def run(end: float):
            return staged_opening(stages, nominal["d0_m"], nominal["forebody_mass_kg"], nominal["parachute_mass_kg"],
                                  nominal["velocity_m_s"], nominal["altitude_m"], nominal["trajectory_angle_deg"],
                                  t_end_s=end, velocity_exponent=float(params.get("velocity_exponent", 1.0)))

        result = run(t_end)
        last = result.stages[-1]
        need = last.t_start_s + 2.0 * (last.fill_time_s + stages[-1].overinflation_ramp_s)
        if math.isfinite(need) and need > t_end:  # the full stage's fill and ramp within the run
            result = run(need)
    except (InputError, KeyError, TypeError, ValueError) as err:
        return {"reason": f"experiment.json's reefing: {err}"}
    labels = [f"reefed_{i + 1}" for i in range(len(specs))] + ["full"]
    out = {}
    for k, (label, peak) in enumerate(zip(labels, result.stages)):
        out[label] = {"drag_area_ratio": ratios[k] if k < len(specs) else 1.0,
                      "disreef_time_s": disreef[k] if k < len(specs) else None, "status": peak.status,
                      "peak_drag_N": peak.peak_force_N, "peak_riser_force_N": peak.peak_riser_force_N,
                      "time_of_peak_s": peak.time_of_peak_s}
    return {"stages": out, "nominal": nominal}


def cross_check_section(folder: OutputFolder) -> list[str]:
    """"Cross-check: the staged drag-area model": its per-stage peak and time on the
    nominal case beside the inflation model's median per stage."""
    check = cross_check(folder.experiment, folder.cases)
    out = ["### Cross-check: the staged drag-area model", ""]
    if "reason" in check:
        return out + [f"None: {check['reason']}.", ""]
    nominal = check["nominal"]
    out += [f"The empirical staged drag-area growth of NASA's CPAS simulations (fill constant, opening exponent, "
            f"overinflation and its ramp per stage; `pipeline/handbook/staged_drag_area.py`, its forms this "
            f"project's own) on a point mass, with experiment.json's `reefing.cross_check` parameters, on the "
            f"nominal case: the median over the cases of each input (D0 {format_sig(nominal['d0_m'])} m, m_f "
            f"{format_sig(nominal['forebody_mass_kg'])} kg, m_p {format_sig(nominal['parachute_mass_kg'])} kg, V0 "
            f"{format_sig(nominal['velocity_m_s'])} m/s at {format_sig(nominal['altitude_m'])} m, "
            f"{format_sig(nominal['trajectory_angle_deg'])} deg, C_D0 S_0 {format_sig(nominal['full_drag_area_m2'])} "
            "m^2, US 1976 density), each stage at its nominal drag-area ratio and disreef time. Beside it, the "
            "inflation model's median per stage over the Monte Carlo cases (envelope.json's `stages`). This is "
            f"**{CROSS_CHECK_LABEL}**: the two models share no parameter fitted to the other, and their "
            "agreement is not evidence of either's accuracy.", ""]
    stages = folder.envelope.get(STAGES_KEY) or {}
    rows = []
    for label, c in check["stages"].items():
        model = stages.get(label) or {}
        force, time = (model.get("peak_force") or {}).get("summary") or {}, (model.get("time_of_peak") or {}).get(
            "summary") or {}
        rows.append([stage_name(label), format_sig(c["drag_area_ratio"], 3),
                     format_sig(c["disreef_time_s"]) if c["disreef_time_s"] is not None else "—", c["status"],
                     format_sig(c["peak_drag_N"]), format_sig(c["peak_riser_force_N"]), format_sig(c["time_of_peak_s"]),
                     format_sig(force.get(percentile_key(50))), format_sig(time.get(percentile_key(50)))])
    out += [markdown_table(["stage", "drag-area ratio [-]", "disreef [s]", "drag-area model", "its peak drag [N]",
                            "its riser force m_f/m x drag [N]", "at [s]", "inflation model, median peak force [N]",
                            "median time of peak [s]"], rows, ["---"] + ["--:"] * 2 + ["---"] + ["--:"] * 5), "",
            "The riser force is the drag-area model's like of the inflation model's force (the lines' pull on the "
            "forebody). A skipped stage is one whose disreef time is not after its start.", ""]
    return out
