"""The report's Markdown text and the writing of ``DIR/report.md`` with ``DIR/figures/``."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from pipeline import io
from pipeline.errors import InputError
from pipeline.contracts.calibration import Calibration
from pipeline.io import read_json_object
from pipeline.outputs.folder import OutputFolder, load_output_folder
from pipeline.outputs.summary import SIG, design_load_statement, format_sig
from pipeline.report.answer import answer_section
from pipeline.report.evidence import evidence_section
from pipeline.report.figures import MIN_COUNT_P99_865, make_figures
from pipeline.report.sections import (
    bands_kind_note,
    bin_note,
    comparison_section,
    convergence_section,
    failures_section,
    inputs_section,
    sampling_caveat,
    sensitivity_section,
    TABLE1_FIGURES_TYPE,
)
from pipeline.report.stages import stages_section
from pipeline.report.tables import envelope_table

__all__ = ["COMPARE_FIGURES", "read_calibration", "read_evidence", "render_report", "write_report"]

#: The comparison stage's figures that the report copies when they exist.
COMPARE_FIGURES = ("fig4_dgb_inflation_time.png", "fig5_all_types_inflation_time.png", "fig6_peak_force.png")


def read_calibration(metrics_dir: Path | None) -> dict | None:
    """calibration.json of ``metrics_dir``; None where it is absent."""
    if metrics_dir is None or not (metrics_dir / "calibration.json").is_file():
        return None
    return Calibration.from_json(metrics_dir / "calibration.json").to_dict()


def parachute_type(experiment: Mapping) -> str | None:
    """The experiment's parachute type (``parachute.type``, or a dimensionless one's)."""
    return ((experiment.get("parachute") or {}).get("type")
            or (experiment.get("dimensionless") or {}).get("parachute_type"))


#: The evidence files the report reads for an experiment with model form, and their stages.
EVIDENCE_FILES = {"model_form.json": "compare", "validation.json": "validate"}


def read_evidence(metrics_dir: Path | None, experiment: Mapping) -> dict[str, dict | None]:
    """``model_form.json`` and ``validation.json`` of ``metrics_dir`` for an experiment with
    model form (None each without one, or without ``metrics_dir``).

    Raises
    ------
    InputError
        One is missing: named, with the stage that writes it.
    """
    out: dict[str, dict | None] = dict.fromkeys(EVIDENCE_FILES)
    if metrics_dir is None or not (experiment.get("model_form") or {}).get("parachute_type"):
        return out
    for name, stage in EVIDENCE_FILES.items():
        path = metrics_dir / name
        if not path.is_file():
            raise InputError(f"{path}: not found (written by the {stage} stage; the report of an experiment with "
                             "model form states its evidence)")
        out[name] = read_json_object(path)
    return out


def _envelope_section(folder: OutputFolder) -> list[str]:
    from pipeline.stats.existence import NO_MOMENTS_REASON, TAIL_TEST

    factored = [q for q, v in folder.envelope.items() if isinstance(v, Mapping) and "moments_omitted" in v]
    moments = ("" if not factored else
               " Columns with the model-form factor (" + ", ".join(f"`{q}`" for q in factored) + "): "
               + NO_MOMENTS_REASON + "; where a statistic does not exist the table says so.")
    return ["## Load envelope", "",
            "Statistics of the inflated cases (envelope.json). Percentiles: numpy's linear "
            "definition. Confidence intervals of percentiles: distribution-free, from two order "
            "statistics (a row marked bootstrap is a bootstrap percentile interval, as a check). "
            "Upper tolerance limits (content / confidence): by order statistics, distribution-free, "
            "where there are enough cases (else n/a with the cases needed). A normal or lognormal limit "
            "(exact noncentral-t factors) is shown only with the test of the upper tail it assumes "
            f"beside it: the {TAIL_TEST}; read it only where that test does not reject. C_x = F / "
            "(q0 C_D0 S_0) is the opening-load factor on the constructed area and the payload load F / "
            "(m_payload g0) in g. f_x0 = F / (q0 S_p) and t_i* = t V0 / R_p are the paper's dimensionless "
            "peak force and inflation time." + moments
            + sampling_caveat(folder.experiment), "",
            envelope_table(folder.envelope), ""]


def _figure_sections(folder: OutputFolder, figs: Mapping[str, str]) -> list[str]:
    out = []
    if "distribution" in figs:
        out += ["## Peak force distribution", "",
                "Histogram and exceedance curve (fraction of inflated cases whose peak force is at or "
                "above a value, log scale) with the percentiles and 99.865 % / 90 % tolerance limits "
                "marked. A fitted normal or lognormal curve is drawn only where its moments exist (a load "
                "with a log-Student-t model-form factor has no normal fit, and a lognormal one only for "
                "more than 2 degrees of freedom), labelled with the test of its upper tail. The figure is on the "
                "first page ([The answer on one page](#the-answer-on-one-page)).", ""]
    if "bands" in figs:
        out += ["## Force-history envelope", "",
                "Percentile bands of the opening force at each time over the inflated cases (envelope.parquet): "
                "against time [s], against time over each case's own inflation time, and in the paper's "
                "dimensionless form. " + mode_note(folder) + " Towards the end of the time axes fewer cases "
                "are still running (dotted: the cases contributing) and the bands get noisy; P99.865 is "
                f"drawn only where at least {MIN_COUNT_P99_865} cases contribute (with fewer it is no more "
                "than the largest value). " + bands_kind_note(folder.bands) + bin_note(folder.bands), "",
                f"![Force-history envelope](figures/{figs['bands']})", ""]
    if "stage_bands" in figs:
        out += ["## Force-history envelope per stage", "",
                "The reefed opening's force bands stage by stage, each over the stage's own t / t_i: "
                "(t - the stage's start) / its inflation time (from its start to r_c = r_r, or to "
                "r_c = 1 for the full stage), from its start to its disreef (the full stage's to the "
                "case's end), so that every case's opening of the stage lies on [0, 1] whatever its "
                "start. The whole sequence is in the envelope above (over time, and over t / t_i of "
                "the time to full inflation from line stretch). A case counts in a stage's bands only "
                "if it inflated to the stage's radius from its start: the skipped, tight and "
                "released-before-reached stages count as ended there (dotted: the cases "
                "contributing).", "",
                f"![Force-history envelope per stage](figures/{figs['stage_bands']})", ""]
    return out


def mode_note(folder: OutputFolder) -> str:
    """Which mode of the model the Monte Carlo ran, from the results' plan."""
    settings = ((folder.extras.get("manifest") or {}).get("plan") or {}).get("settings") or {}
    if settings.get("mode") == "continued":
        return ("The Monte Carlo ran the model in its continued mode (an extension beyond the paper): "
                "after full inflation the canopy is held at r_c = 1 and the system integrated on for "
                f"{format_sig(settings.get('post_inflation'))} x t_i* more, so each case's force runs "
                "through its peak; stopping the radial motion drops the line force at once, seen at "
                "t / t_i = 1. The calibration and the comparison with the test data use the paper's "
                "mode (stop at r_c = 1).")
    if settings.get("mode") == "paper":
        return "The Monte Carlo ran the model in the paper's mode: each case stops at full inflation (r_c = 1)."
    return ""


def _sources(folder: OutputFolder, sobol: Mapping | None, sobol_path: Path | None,
             metrics_dir: Path | None) -> list[str]:
    return ["## Sources", "",
            f"Written from `{folder.dir}`: experiment.json, results/, envelope.json, envelope.parquet, "
            "convergence.csv, sensitivity.csv"
            + (", cases.parquet" if folder.cases is not None else "")
            + (f", `{sobol_path}`" if sobol is not None else "")
            + (f", `{metrics_dir}`" if metrics_dir is not None and (metrics_dir / 'comparison.json').is_file() else "")
            + f". Numbers from envelope.json are printed with {SIG} significant figures.", ""]


def render_report(
    folder: OutputFolder,
    figs: Mapping[str, str],
    sobol: Mapping | None = None,
    sobol_path: Path | None = None,
    metrics_dir: Path | None = None,
    copied: Sequence[str] = (),
) -> str:
    """The report's Markdown text (figures referenced as ``figures/<name>``).

    Parameters
    ----------
    folder : OutputFolder
        The output folder's content.
    figs : mapping of str to str
        Figure key -> file name, as :func:`pipeline.report.figures.make_figures` returns.
    sobol : mapping, optional
        Sobol' indices; ``sobol_path`` is where they came from.
    metrics_dir : Path, optional
        Folder of ``comparison.json`` and ``calibration.json``.
    copied : sequence of str
        Comparison figures copied into ``figures/``.

    Returns
    -------
    str
        Markdown, design load first.
    """
    exp = folder.experiment
    out = [f"# Opening-load envelope: {folder.name}", ""]
    if exp.get("description"):
        out += [str(exp["description"]).strip(), ""]
    calibration = read_calibration(metrics_dir)
    evidence = read_evidence(metrics_dir, exp)
    out += answer_section(folder, figs, evidence["validation.json"])
    out += ["## Design load", "", design_load_statement(folder.envelope), ""]
    out += evidence_section(exp, folder.envelope, evidence["model_form.json"], evidence["validation.json"])
    out += inputs_section(folder)
    out += _envelope_section(folder)
    out += stages_section(folder)
    out += failures_section(folder)
    out += _figure_sections(folder, figs)
    out += sensitivity_section(folder, figs, sobol, sobol_path)
    out += convergence_section(folder, figs)
    out += comparison_section(calibration, copied, parachute_type(exp))
    out += _sources(folder, sobol, sobol_path, metrics_dir)
    return "\n".join(out)


def write_report(
    out_dir: str | os.PathLike,
    sobol_path: str | os.PathLike | None = None,
    metrics_dir: str | os.PathLike | None = None,
    compare_dir: str | os.PathLike | None = None,
) -> Path:
    """Write ``DIR/report.md`` and ``DIR/figures/*.png`` from an output folder.

    Parameters
    ----------
    out_dir : path
        The output folder DIR.
    sobol_path : path, optional
        Sobol' indices JSON; used if it exists (default ``DIR/../sobol/<name>.json``).
    metrics_dir : path, optional
        Folder of ``comparison.json`` and ``calibration.json``; used if they exist.
    compare_dir : path, optional
        Folder of the comparison figures (``fig4_dgb_inflation_time.png``, ...); those
        present are copied into ``DIR/figures`` (default ``DIR/../compare``).

    Returns
    -------
    Path
        The report file.

    Raises
    ------
    InputError
        A required input is missing or unreadable (nothing is written).

    Notes
    -----
    Everything is built in a temporary folder inside DIR; then ``figures/`` and then
    ``report.md`` are renamed into place, so a visible report always has its figures.
    """
    d = Path(out_dir)
    folder = load_output_folder(d, optional=("cases.parquet",))
    sobol_file = Path(sobol_path) if sobol_path is not None else d.parent / "sobol" / f"{folder.name}.json"
    sobol = read_json_object(sobol_file) if sobol_file.is_file() else None
    if sobol is not None and sobol.get("enabled") is False:  # the sobol stage switched off
        sobol = None
    mdir = Path(metrics_dir) if metrics_dir is not None else None
    cdir = Path(compare_dir) if compare_dir is not None else d.parent / "compare"
    tmp = Path(tempfile.mkdtemp(prefix=".report.", suffix=".tmp", dir=d))
    try:
        fig_tmp = tmp / "figures"
        figs = make_figures(folder, fig_tmp, sobol)
        copied = []
        for fname in COMPARE_FIGURES if parachute_type(folder.experiment) in (None, TABLE1_FIGURES_TYPE) else ():
            src = cdir / fname
            if src.is_file():
                shutil.copyfile(src, fig_tmp / fname)
                copied.append(fname)
        text = render_report(folder, figs, sobol, sobol_file if sobol else None, mdir, copied)
        with io.atomic_path(d / "figures") as staged:
            os.replace(fig_tmp, staged)
        io.write_text(d / "report.md", text)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return d / "report.md"
