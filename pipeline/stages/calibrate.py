"""Stage ``calibrate``: C_R / C_D fitted to the disk-gap-band inflation times of Table 1."""

from __future__ import annotations

import argparse


HELP = "fit C_R / C_D to the disk-gap-band inflation times (paper-style and least squares)"
DESCRIPTION = HELP + """

Reads the test-data table (--table, from the ingest stage) and the `calibration` section
of --params. Fits the radial-force coefficient ratio C_R / C_D of the inflation model two
ways: as the paper did, to the low-altitude subsonic DGB point (Table 1 row 8) alone, and
by least squares on log t_i* over every DGB row with a time (k_t as given), under each C_D
rule: "subsonic" (the type's subsonic C_D at every point) and "mach_table" (C_D(Mach) from
the drag table, the rule of the Monte Carlo), C_D on the projected area pi (R_p)^2.
Writes --out (JSON, the contract the later stages read, pipeline.contracts.calibration):
c_r_over_c_d and c_r_over_c_d_ci95 (single point, under c_d_rule: subsonic), fits.<rule>
(the least-squares fit of each rule, written once: fits.subsonic the paper's inflation-time
fit, fits.mach_table the Monte Carlo's, each with its profile, likelihood-ratio and
bootstrap intervals, scatter log_residual_std and point C_D), n_points,
c_d_subsonic, rp_over_d0, drag_table_area_ratio, b_x, b_r, b_r_trade, rows and points
(all of the disk-gap-band rows), and by_type: C_R / C_D of every parachute type under
C_D(Mach), fitted on the type's own rows where it has at least calibration.min_time_tests
with a time (with the fit without each row, for leave-one-out residuals), else pooled
over the types that have, with the prediction interval of a new type (basis says which).
With --figure, also a PNG of the profile, the residuals and the B_r trade.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--table", required=True, help="test-data table (Parquet, from ingest)")
    parser.add_argument("--params", default="params.yaml", help="parameters file [params.yaml]")
    parser.add_argument("--out", required=True, help="output JSON (metrics/calibration.json)")
    parser.add_argument("--figure", default=None, help="optional PNG of the calibration")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.analysis.calibration import run_calibration

    print(run_calibration(args.table, args.params, args.out, args.figure))
    return 0
