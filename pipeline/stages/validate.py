"""Stage ``validate``: the model against the held-out tests, measured peak load and
inflation time against each test's own type's predictions, under both model-form schemes."""

from __future__ import annotations

import argparse

HELP = "model against the held-out tests: measured peak loads and times against each type's model form"
DESCRIPTION = HELP + """

Reads the test-data table (--table; its rows of role `validate`, engineering units, from
every file params.yaml testdata.validate lists), the per-type evidence (--model-form: each
test is predicted by its own parachute type's calibration and model form, never the base
experiment's type), the calibrating tests' ranges (--comparison), the calibration
(--calibration, for a base experiment that says c_r_over_c_d: calibration outside a model
form), the base experiment named by the `validation` section of --params
(--experiments/NAME.yaml: its coefficients and numerics) and the model's mode and held
phase from the `simulate` section of --params (the Monte Carlo's own). For every test it
runs the model at the test's conditions (nominal) and, per scheme (reconstruction,
residual_factor), a Monte Carlo of `validation.n` cases. A test of a type without evidence
enough for a design load gets "no prediction: insufficient evidence" (counted). Writes
into --out:

  validation.parquet   per test and scheme: measured peak_force_N and inflation_time_s,
                       nominal_N, nominal_time_s, p50_N, p99_865_N, p0_135_time_s,
                       p50_time_s, p99_865_time_s, log_ratio_nominal(_time) =
                       ln(nominal / measured), below_p99_865, time_below_p99_865,
                       width_force and width_time = P99.865 / measured, prediction
  validation.png       predicted against measured, log-log, the 1:1 line and the bands

and to --metrics (JSON): n, mean_log_ratio and std_log_ratio of the force's ln(nominal /
measured) with n_failures and nominal_failures (a test the model fails to predict is a
failure, counted and named, never dropped), per scheme and quantity the coverage
(measured below the predicted P99.865: count and fraction; a failed Monte Carlo counts as
not covered, listed in failed) and the width (P99.865 / measured: median, min, max), the
tests with no prediction, and the settings. No validate row: n = 0, not an error. Nothing is written
if an input is refused.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--table", required=True, help="test-data table (Parquet, from ingest)")
    parser.add_argument("--calibration", required=True, help="calibration JSON (from calibrate)")
    parser.add_argument("--comparison", required=True,
                        help="comparison metrics JSON (from compare): the calibrating tests' ranges")
    parser.add_argument("--model-form", required=True, dest="model_form",
                        help="per-type evidence JSON (from compare): each test's own type's model form")
    parser.add_argument("--params", default="params.yaml", help="parameters file [params.yaml]")
    parser.add_argument("--experiments", default="experiments",
                        help="folder of the experiment files, the base experiment's [experiments]")
    parser.add_argument("--out", required=True, help="output directory (outputs/validation)")
    parser.add_argument("--metrics", required=True, help="output metrics JSON (metrics/validation.json)")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.analysis.validation import run_validation

    print(run_validation(args.table, args.calibration, args.comparison, args.model_form, args.params,
                         args.experiments, args.out, args.metrics))
    return 0
