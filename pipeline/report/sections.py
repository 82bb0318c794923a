"""The report's sections as Markdown lines: inputs, failed cases, sensitivity, convergence
and the model against the paper's Table 1."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.model.api import STATUS_MEANINGS
from pipeline.physics.model_form import FACTORED_QUANTITY
from pipeline.outputs.folder import (
    BAND_QUANTITY_LABELS,
    BAND_QUANTITY_UNITS,
    FACTORED_BANDS_ABSENT,
    OutputFolder,
    has_factored_bands,
)
from pipeline.outputs.summary import QUANTITY_LABELS, format_sig, interval_text, markdown_table
from pipeline.report.figures import sensitivity_outputs
from pipeline.report.tables import dispersion_table, walk
from pipeline.stats.keys import N_CASES_KEY, STATUS_COUNTS_KEY

__all__ = [
    "COMPARE_CAPTIONS",
    "bin_note",
    "comparison_section",
    "convergence_section",
    "doubling_sizes",
    "failures_section",
    "inputs_section",
    "model_form_note",
    "sampling_caveat",
    "sobol_caveat",
    "sensitivity_section",
]

#: Captions of the comparison figures.
COMPARE_CAPTIONS = {
    "fig4_dgb_inflation_time.png": "Fig. 4 of the paper, reproduced: t_i* against k_p (k_t infinite), "
                                   "disk-gap-band test data and the model",
    "fig5_all_types_inflation_time.png": "Fig. 5, reproduced: the same with every parachute type",
    "fig6_peak_force.png": "Fig. 6, reproduced: f_x0 against k_t, the model with C_D at several Mach numbers",
}


def _dispersion_lines(dispersed: pd.DataFrame, sampled: bool) -> list[str]:
    if dispersed.empty:
        return ["No input is dispersed.", ""]
    header = ["input", "unit", "distribution", "parameters", "mean", "std"]
    if sampled:
        header += ["sampled mean", "sampled min", "sampled max"]
    header.append("source")
    rows = []
    for r in dispersed.itertuples():
        row = [f"`{r.input}`", r.unit, r.distribution, r.parameters, format_sig(r.mean), format_sig(r.std)]
        if sampled:
            row += [format_sig(r.sampled_mean), format_sig(r.sampled_min), format_sig(r.sampled_max)]
        rows.append(row + [r.reference.replace("|", "/")])
    return [markdown_table(header, rows), ""]


def inputs_section(folder: OutputFolder) -> list[str]:
    """"Inputs and their dispersions": sampling, dispersed inputs, correlations, constants, notes."""
    exp = folder.experiment
    dispersed, constants = dispersion_table(exp, folder.cases)
    out = ["## Inputs and their dispersions", ""]
    sampling = exp.get("sampling") or {}
    if sampling:
        out.append(f"Sampling: **{sampling.get('method', '?')}**, n = {sampling.get('n', '?')}, "
                   f"seed {sampling.get('seed', '?')}. Dispersion parameters are in the input's unit; the source "
                   "of each dispersion is its `reference` in the experiment (— where it gives none).")
        out.append("")
    out += _dispersion_lines(dispersed, folder.cases is not None)
    corr = exp.get("correlations") or []
    if corr:
        out.append("Correlations (of the normal scores, Gaussian copula): "
                   + "; ".join(f"`{a}` with `{b}`: {float(r):g}" for a, b, r in corr) + ".")
        out.append("")
    if not constants.empty:
        rows = [[f"`{r.input}`", r.unit, r.value if isinstance(r.value, str) else f"{r.value:g}"
                 if isinstance(r.value, (int, float)) else json.dumps(r.value)]
                for r in constants.itertuples()]
        out += ["Constant inputs:", "", markdown_table(["input", "unit", "value"], rows), ""]
    notes = exp.get("notes") or []
    if notes:
        out += ["Notes from the sampling:", ""] + [f"- {n}" for n in notes] + [""]
    return out


def failures_section(folder: OutputFolder) -> list[str]:
    """"Failed cases": the cases by status and how the failures enter the statistics."""
    env = folder.envelope
    counts = env.get(STATUS_COUNTS_KEY) or {}
    total = sum(int(c) for c in counts.values()) or int(env.get(N_CASES_KEY, 0) or 0)
    out = ["## Failed cases", ""]
    ordered = sorted(counts.items(), key=lambda kv: (kv[0] != "inflated", -int(kv[1]), kv[0]))
    rows = [[f"`{s}`", format_sig(int(c)), format_sig(100.0 * int(c) / total) if total else "n/a",
             STATUS_MEANINGS.get(s, "")] for s, c in ordered]
    n_failed = total - int(counts.get("inflated", 0))
    if total and n_failed == 0:
        out += ["Every case inflated: nothing is left out of the statistics.", ""]
    if rows and n_failed:
        out += [markdown_table(["status", "cases", "% of cases", "meaning"], rows, ["---", "--:", "--:", "---"]), ""]
    if n_failed == 0 and total:
        return out
    out.append(
        "Only cases with status `inflated` have an inflation time and a peak opening force. "
        "The others are left out of every distribution, percentile, tolerance limit, band and "
        "correlation above, and counted beside them (`n_failed`, `failure_fraction`): the "
        "envelope is that of the load *given* a successful inflation. A failure is not a load "
        "below the limit; if failures were to count as loads above any limit, the unconditional "
        "p-quantile is the conditional one at level p / (1 - failure fraction), and the design "
        "load paragraph gives the order-statistic limit computed that way.")
    out.append("")
    return out


def sobol_caveat(sobol: Mapping, experiment: Mapping) -> str:
    """What the Sobol' indices leave out: the experiment's correlations between inputs.

    Parameters
    ----------
    sobol : mapping
        The Sobol' file (``correlations_ignored``: [a, b, rho] of each correlation left out).
    experiment : mapping
        ``experiment.json`` (``correlations``), used when the Sobol' file does not say.

    Returns
    -------
    str
        One or two sentences.
    """
    ignored = sobol.get("correlations_ignored")
    if not isinstance(ignored, list):
        ignored = experiment.get("correlations") or []
    head = ("The Sobol' design samples every input independently (the indices are defined for "
            "independent inputs)")
    if not ignored:
        return head + "; this experiment has no correlated inputs, so nothing is left out."
    pairs = "; ".join(f"`{a}` with `{b}` (rho {float(r):g})" for a, b, r in ignored)
    return (head + f", so these indices ignore the experiment's correlations: {pairs}. The Monte "
            "Carlo cases, the envelope and the rank correlations above include them; where inputs "
            "are correlated, read the Sobol' indices as the sensitivity of a model with those inputs "
            "uncorrelated.")


def _sobol_lines(sobol: Mapping, sobol_path: Path | None, experiment: Mapping) -> list[str]:
    transform = str(sobol.get("output_transform") or "")
    what = ("The indices decompose the variance of ln(output), ln(peak force) for the load: the load with "
            "a log-Student-t model-form factor has no variance of its own, its logarithm has one (for more "
            "than 2 degrees of freedom), and the factor enters it as one additive term. "
            if transform.startswith("ln") else
            "The indices decompose the variance of each output itself (a file written before the indices "
            "were taken on ln(output): with a model-form factor that variance does not exist; rerun sobol). ")
    out = [f"Sobol' indices (first order S1, total ST, each ± the half-width of its 95 % bootstrap interval "
           f"from SALib; from `{sobol_path}`). " + what + "An index whose interval is wider than the index "
           "itself (2 x half-width > |index|) is marked *not settled*: this design does not tell it from zero "
           "or from twice itself. " + sobol_caveat(sobol, experiment), ""]
    for q, block in sobol.items():
        if not isinstance(block, Mapping) or "S1" not in block:
            continue
        rows = []
        for k in block["S1"]:
            row = [f"`{k}`"]
            for key in ("S1", "ST"):
                v = (block.get(key) or {}).get(k)
                conf = (block.get(f"{key}_conf") or {}).get(k)
                settled = (block.get(f"{key}_settled") or {}).get(k)
                if settled is None and conf is not None and v is not None:
                    settled = 2.0 * float(conf) <= abs(float(v))
                row.append(format_sig(v, 3) + (f" ± {format_sig(conf, 2)}" if conf is not None else "")
                           + ("" if settled or settled is None else " (not settled)"))
            rows.append(row)
        out += [f"{q}:", "", markdown_table(["input", "S1", "ST"], rows, ["---", "--:", "--:"]), ""]
    return out


def sensitivity_section(folder: OutputFolder, figs: Mapping[str, str], sobol: Mapping | None,
                        sobol_path: Path | None) -> list[str]:
    """"Sensitivity": rank correlations (sensitivity.csv) and, if given, Sobol' indices."""
    s = folder.sensitivity
    out = ["## Sensitivity", ""]
    if s is not None and not s.empty:
        outs = sensitivity_outputs(s)
        out.append("Rank correlation of each sampled input with the outputs over the inflated cases: "
                   "Spearman's coefficient (monotone association) and the partial rank correlation "
                   "coefficient (PRCC, the input's own effect with the others' linear rank effects "
                   "removed).")
        out.append("")
        cols = [c for o in outs for c in (f"spearman_{o}", f"prcc_{o}") if c in s]
        rows = [[f"`{r['input']}`"] + [format_sig(r[c], 3) for c in cols] for _, r in s.iterrows()]
        out += [markdown_table(["input"] + cols, rows, ["---"] + ["--:"] * len(cols)), ""]
        if "tornado" in figs:
            out += [f"![Sensitivity tornado](figures/{figs['tornado']})", ""]
    if sobol is not None:
        out += _sobol_lines(sobol, sobol_path, folder.experiment)
        if "sobol" in figs:
            correlated = bool(sobol.get("correlations_ignored") or folder.experiment.get("correlations"))
            caption = ("Sobol' indices, inputs sampled independently"
                       + (": the correlations between inputs are ignored" if correlated else ""))
            out += [f"![{caption}](figures/{figs['sobol']})", "", f"*{caption}.*", ""]
    return out


def doubling_sizes(sizes: Sequence[int]) -> list[int]:
    """The sample sizes of a convergence table at about every doubling, the largest kept.

    Parameters
    ----------
    sizes : sequence of int
        Sample sizes N [-], in any order.

    Returns
    -------
    list of int
        Increasing: the smallest N, then each N at least twice the last one kept, and the
        largest N.
    """
    kept: list[int] = []
    ordered = sorted({int(n) for n in sizes})
    for n in ordered:
        if not kept or n >= 2 * kept[-1]:
            kept.append(n)
    if ordered and kept[-1] != ordered[-1]:
        kept.append(ordered[-1])
    return kept


def convergence_section(folder: OutputFolder, figs: Mapping[str, str]) -> list[str]:
    """"Convergence of P99.865": each quantity's estimate and interval at about every doubling of N."""
    c = folder.convergence
    if c is None or c.empty:
        return []
    out = ["## Convergence of P99.865", "",
           "The P99.865 estimate from the first N cases, with its distribution-free 95 % confidence "
           "interval (two order statistics), at about every doubling of N (convergence.csv); an upper "
           "end that needs a rank above N is open (n/a). The interval should narrow roughly as "
           "1/sqrt(N) and the estimate settle inside it.", ""]
    quantities = list(dict.fromkeys(c["quantity"].astype(str)))
    by_quantity = {q: c[c["quantity"].astype(str) == q].set_index("n_cases") for q in quantities}
    rows = []
    for n in doubling_sizes(c["n_cases"].astype(int)):
        row = [format_sig(n)]
        for q in quantities:
            f = by_quantity[q]
            row.append(f"{format_sig(f.at[n, 'estimate'])} [{format_sig(f.at[n, 'ci_lo'])}, "
                       f"{format_sig(f.at[n, 'ci_hi'])}]" if n in f.index else "")
        rows.append(row)
    header = ["N"] + [QUANTITY_LABELS.get(q, q) for q in quantities]
    out += [markdown_table(header, rows, ["--:"] * len(header)), ""]
    if "convergence" in figs:
        out += [f"![Convergence of P99.865](figures/{figs['convergence']})", ""]
    return out


#: What each C_R / C_D of calibration.json is, in the table of the Table 1 section.
_CALIBRATION_ROWS = (("c_r_over_c_d", "calibrated"),)  # the least-squares fits: under fits


def _calibration_lines(calibration: Mapping) -> list[str]:
    rows = [[what, f"`{key}`", format_sig(calibration[key]), interval_text(calibration.get(key + "_ci95"))]
            for key, what in _CALIBRATION_ROWS if key in calibration]
    rows += [[f"least squares, C_D rule `{rule}`", f"`fits.{rule}`", format_sig(fit.get("c_r_over_c_d")),
              interval_text(fit.get("c_r_over_c_d_ci95"))] for rule, fit in (calibration.get("fits") or {}).items()]
    if not rows:
        return []
    return ["C_R / C_D fitted to the test data (`metrics/calibration.json`):", "",
            markdown_table(["fit", "key", "C_R / C_D [-]", "95 % interval"], rows, ["---", "---", "--:", "--:"]), "",
            "The Monte Carlo applies C_D(Mach) (`mach_table`): under the `residual_factor` scheme with the "
            "type's own fit (`by_type`), under the `reconstruction` scheme with C_R / C_D drawn per case from "
            "the type's reconstructed tests (the evidence section); `experiment.json` records which.", ""]


#: The parachute type whose fits and figures the paper's Table 1 section shows (the
#: paper's Figs. 4-6 are of it).
TABLE1_FIGURES_TYPE = "disk_gap_band"


def comparison_section(calibration: Mapping | None, copied: Sequence[str],
                       parachute_type: str | None = TABLE1_FIGURES_TYPE) -> list[str]:
    """"The model against the paper's Table 1": the disk-gap-band's calibration under both
    C_D rules and the paper's Figs. 4-6, for an experiment of that type (or a dimensionless
    one without a type); nothing for another type, whose own evidence (tests, residuals,
    calibration) the evidence section gives."""
    if parachute_type not in (None, TABLE1_FIGURES_TYPE) or (calibration is None and not copied):
        return []
    out = ["## The model against the paper's Table 1", ""]
    if calibration is not None:
        out += _calibration_lines(calibration)
    for name in copied:
        out += [f"![{COMPARE_CAPTIONS.get(name, name)}](figures/{name})", "",
                f"*{COMPARE_CAPTIONS.get(name, name)}.*", ""]
    return out


def bands_kind_note(bands: pd.DataFrame | None) -> str:
    """Which band is which: the model alone, and (where there are any) the force with each
    case's model-form factor, the envelope held against the design load."""
    text = (f"The first row is the {BAND_QUANTITY_LABELS['force_N']}: each case's history without its "
            "model-form factor. ")
    if not has_factored_bands(bands):
        return text + f"There is no second row: {FACTORED_BANDS_ABSENT}."
    return text + (f"The second row is the force {BAND_QUANTITY_LABELS[FACTORED_QUANTITY]}: each case's "
                   "force times its own model-form factor, its time stretched by its time factor (on "
                   "t / t_i the stretch cancels), so that its peaks are the loads of the design load, "
                   "drawn there as a line. Its force axis turns logarithmic where the P99.865 band or the "
                   "design load is more than ten times the median (a heavy-tailed factor).")


#: envelope.parquet's axes in words.
_BAND_AXIS_WORDS = {"t_star": "t*", "time_s": "time", "t_normalized": "t / t_i"}


def _band_words(quantity: str) -> str:
    """A quantity of envelope.parquet in words: what it is, the model alone or with model form."""
    what = "f_x" if quantity == "f_x" else "the force"
    return f"{what} ({BAND_QUANTITY_LABELS.get(quantity, quantity)})"


def bin_note(bands: pd.DataFrame) -> str:
    """A sentence on the bands' histogram bin widths (their accuracy), if envelope.parquet has them."""
    if bands is None or "bin_width" not in bands or bands.empty:
        return ""
    parts, gaps = [], []
    for (axis_name, quantity_name), f in bands.groupby(["axis", "quantity"], sort=False):
        axis, quantity = _BAND_AXIS_WORDS.get(axis_name, axis_name), _band_words(quantity_name)
        relative = f["relative_accuracy"].to_numpy(dtype=float) if "relative_accuracy" in f else np.array([np.nan])
        if np.isfinite(relative).any():
            parts.append(f"{quantity} over {axis}: within {format_sig(100 * float(np.nanmax(relative)), 2)} % "
                         "of the value")
        else:
            w = float(np.nanmax(f["bin_width"].to_numpy(dtype=float)))
            parts.append(f"{quantity} over {axis}: within {format_sig(w, 2)}"
                         f"{' N' if BAND_QUANTITY_UNITS.get(quantity_name) == 'N' else ''}")
        for column, side in (("overflow", "above"), ("underflow", "below")):
            if column in f and quantity_name == FACTORED_QUANTITY and (f[column].to_numpy() > 0).any():
                gaps.append(f"{quantity} over {axis}: up to {int(f[column].max())} cases {side}")
    note = (" The bands come from fixed-bin histograms: each percentile is within one bin of the "
            "sample percentile (" + "; ".join(parts) + ").")
    if gaps:
        note += (" A percentile that falls outside the bins is not drawn (above or below the binned "
                 "range, never an edge): " + "; ".join(gaps) + ".")
    return note


def sampling_caveat(experiment: Mapping) -> str:
    """A sentence on the coverage of order-statistic limits under a non-random design."""
    method = str((experiment.get("sampling") or {}).get("method") or "")
    if not method or method == "monte_carlo":
        return ""
    return (f" The coverage of the order-statistic limits and intervals is exact for independent "
            f"random cases; these cases come from a {method.replace('_', ' ')} design, which is not "
            "independent random sampling, so read their confidence levels as approximate.")
