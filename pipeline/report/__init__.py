"""The load-envelope report: a Markdown document with its figures, from an output folder.

An output folder DIR holds what the Monte Carlo stages wrote (``experiment.json``,
``results/``, ``envelope.json``, ``envelope.parquet``, ``convergence.csv``,
``sensitivity.csv``, optionally ``cases.parquet``); :mod:`pipeline.outputs` reads it.
:func:`write_report` writes ``DIR/report.md`` and ``DIR/figures/*.png``.

- :mod:`pipeline.report.tables`: the inputs and the envelope table (one row per
  envelope.json key);
- :mod:`pipeline.report.sections`: the report's sections as Markdown;
- :mod:`pipeline.report.stages`: a reefed opening's loads per stage and the staged
  drag-area cross-check;
- :mod:`pipeline.report.figures`: the figures;
- :mod:`pipeline.report.render`: the whole text and the writing.

Every number the report takes from ``envelope.json`` is printed with ``SIG`` significant
figures by :func:`pipeline.outputs.summary.format_sig`, so that the report and the metrics
file can be compared digit for digit; each row of the envelope table names its
``envelope.json`` key.

References
----------
.. [1] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991 (tolerance limits, distribution-free intervals).
.. [2] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from pipeline.outputs.folder import REQUIRED_FILES, OutputFolder, load_output_folder
from pipeline.outputs.summary import (
    QUANTITY_LABELS,
    SIG,
    describe_statistic,
    design_load_of,
    design_load_statement,
    format_sig,
    summary_markdown,
)
from pipeline.report.figures import make_figures
from pipeline.report.render import COMPARE_FIGURES, render_report, write_report
from pipeline.report.tables import dispersion_table, envelope_rows, envelope_table

__all__ = [
    "COMPARE_FIGURES",
    "QUANTITY_LABELS",
    "REQUIRED_FILES",
    "SIG",
    "OutputFolder",
    "describe_statistic",
    "design_load_of",
    "design_load_statement",
    "dispersion_table",
    "envelope_rows",
    "envelope_table",
    "format_sig",
    "load_output_folder",
    "make_figures",
    "render_report",
    "summary_markdown",
    "write_report",
]
