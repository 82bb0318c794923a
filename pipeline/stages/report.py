"""Stage ``report``: the load-envelope report (DIR/report.md and DIR/figures/*.png)."""

from __future__ import annotations

import argparse


HELP = "the load-envelope report of an output folder (DIR/report.md, DIR/figures/*.png)"
DESCRIPTION = HELP + """

Reads, from --out DIR: experiment.json, results/ (the per-case results), envelope.json,
envelope.parquet, convergence.csv and sensitivity.csv (all required: the first missing one
stops the stage with exit code 2 and nothing is written), and cases.parquet when present.
Optional inputs, used when they exist: the Sobol' indices (--sobol, default
DIR/../sobol/<experiment name>.json), the test-data comparison (--metrics: comparison.json,
calibration.json) and its figures (--compare, default DIR/../compare: fig4_*, fig5_*,
fig6_*.png, copied into DIR/figures).

Writes, atomically: DIR/report.md (design load first; inputs and dispersions; the envelope
table with every number as in envelope.json to 4 significant figures; failed cases;
figures of the peak force distribution, force-history bands, sensitivity, convergence;
the model against the paper's Table 1; for a reefed experiment the loads per stage and the
staged drag-area cross-check) and DIR/figures/*.png.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="output folder DIR")
    parser.add_argument("--verify", action="store_true",
                        help="hash every part of DIR/results/ and DIR/bands/ and DIR/histories.parquet "
                             "against its record first (size, footer, rows and case ids: always)")
    parser.add_argument("--sobol", default=None,
                        help="Sobol' indices JSON [DIR/../sobol/<name>.json, if it exists]")
    parser.add_argument("--metrics", default="metrics",
                        help="folder of comparison.json and calibration.json, if they exist [metrics]")
    parser.add_argument("--compare", default=None,
                        help="folder of the comparison figures, if they exist [DIR/../compare]")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.contracts.plan import check_results_match_cases
    from pipeline.report import write_report

    if args.verify:
        check_results_match_cases(args.out, verify=True)
    path = write_report(args.out, sobol_path=args.sobol, metrics_dir=args.metrics, compare_dir=args.compare)
    print(f"report: {path}")
    return 0
