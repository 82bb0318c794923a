"""Stage ``envelope``: load statistics, tolerance limits and force-history bands."""

from __future__ import annotations

import argparse
from pathlib import Path


HELP = "load envelope of a simulation: statistics, tolerance limits, bands, sensitivity"
DESCRIPTION = HELP + """

Reads DIR/results/ (stage simulate; refuses an unfinished run, or a damaged part, in one
line: pipeline/contracts/parts.py), DIR/bands/,
DIR/cases.parquet and DIR/experiment.json, and writes:
  DIR/envelope.json     for peak_force_N [N], fx_max (f_x0), inflation_time_s
                        [s] and t_inflation (t_i*): n, n_failed, mean, std, min, max,
                        p50..p99_865 with 95 % intervals (pNN_ci95), one-sided upper
                        tolerance limits by order statistics (tl_99_90, tl_99_95,
                        tl_99_865_90, with n_required_* and rank_from_top_*), normal and
                        lognormal limits beside them, and the order-statistic limits with
                        failures counted as exceedances; status_counts; design_load_N
                        (always tl_99_865_90 of peak_force_N; null, with design_load_reason,
                        when too few cases inflated for it) and its basis. Key grammar:
                        pipeline/stats/keys.py. A reefed experiment (results with
                        reefed_1_status): no design load (the unreefed evidence carries
                        to no stage), and stages, peak_stage, skipped_share_of_highest
                        (docs/outputs.md)
  DIR/metrics.json      DVC metrics: the design loads, the percentiles of the loads and
                        the inflation time, the design load's C_x and g (the selection of
                        envelope.json that runs are compared by: pipeline/outputs/metrics.py)
  DIR/envelope.parquet  force-history percentile bands: axis (t_star, time_s,
                        t_normalized; reefed: also t_normalized_<stage>), quantity (f_x, force_N), x, count, p1..p99_865,
                        bin_width, overflow, and each row's units: x_unit (of x),
                        value_unit (of p1..p99_865 and bin_width)
  DIR/convergence.csv   P99.865 of each quantity against the number of cases, with CI
  DIR/sensitivity.csv   Spearman and partial rank correlations of each dispersed input
                        with peak force and inflation time
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="the experiment's output folder DIR")
    parser.add_argument("--verify", action="store_true",
                        help="hash every part of DIR/results/ and DIR/bands/ and DIR/histories.parquet "
                             "against its record first (size, footer, rows and case ids: always)")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.contracts.plan import check_results_match_cases
    from pipeline import io
    from pipeline.montecarlo.envelope import envelope_line, write_envelope
    from pipeline.outputs.metrics import METRICS_FILE, headline_metrics

    if args.verify:
        check_results_match_cases(args.out, verify=True)
    envelope = write_envelope(args.out)
    io.write_json(Path(args.out) / METRICS_FILE, headline_metrics(envelope))
    print(envelope_line(envelope))
    return 0
