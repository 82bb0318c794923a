"""Stage ``sobol``: first- and total-order Sobol' indices from a Saltelli design."""

from __future__ import annotations

import argparse


HELP = "Sobol' sensitivity indices of ln(peak force) and ln(inflation time) (Saltelli design, SALib)"
DESCRIPTION = HELP + """

Reads --experiment, --model-form (as sample: the compare stage's per-type evidence, for
an experiment with a model_form section) and the `sobol` section of --params (n_base: the
Saltelli base sample, N (d + 2) model runs for d dispersed inputs), runs a separate design
through the model, and writes --out (JSON): per output (ln_peak_force_N,
ln_inflation_time_s: the indices decompose the variance of ln(output), which exists where
the load's log-Student-t model-form factor has none), S1, ST, their 95 % bootstrap
half-widths S1_conf, ST_conf and S1_settled, ST_settled (false where the interval is wider
than the index), by input column; the number of runs and of failed runs. Correlations
between inputs are ignored (the indices assume independence). The test data's ranges
(compare's metrics) are not read: the indices do not depend on the cases' flags.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--experiment", required=True, help="experiment YAML file")
    parser.add_argument("--params", default="params.yaml", help="parameters file [params.yaml]")
    parser.add_argument("--calibration", default=None,
                        help="calibration JSON for c_r_over_c_d: calibration [metrics/calibration.json]")
    parser.add_argument("--model-form", default=None, dest="model_form",
                        help="per-type model-form evidence JSON (from compare) [metrics/model_form.json]")
    parser.add_argument("--out", required=True, help="output JSON file")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.montecarlo.sobol import sobol_from_params
    from pipeline.stages import CALIBRATION_METRICS, MODEL_FORM_METRICS

    calibration = CALIBRATION_METRICS if args.calibration is None else args.calibration
    model_form = MODEL_FORM_METRICS if args.model_form is None else args.model_form
    sobol_from_params(args.experiment, args.out, args.params, calibration_path=calibration,
                      model_form_path=model_form)
    return 0
