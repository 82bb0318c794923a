"""Command ``quick``: a quick look at an experiment (not a DVC stage)."""

from __future__ import annotations

import argparse


HELP = "a quick look: sample, simulate, envelope and report of a few hundred cases into one folder"
DESCRIPTION = HELP + """

Runs the stages sample, simulate, envelope and report on --n cases (default 256) of
--experiment into --out (not tracked by DVC; quick/ is git-ignored), in seconds once
numba's cache exists. Too few cases for the design load (its 99.865 %/90 % limit needs
1705): the report's first line says "quick look: no design load" with the reason; the
distribution, the bands and the percentiles are there to look at. No Sobol' indices.

Example:
  python -m pipeline quick --experiment experiments/default.yaml --n 256 --out quick/default
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--experiment", required=True, help="experiment YAML file")
    parser.add_argument("--out", required=True, help="output folder (e.g. quick/default)")
    parser.add_argument("--n", type=int, default=256, help="number of cases [256]")
    parser.add_argument("--seed", type=int, default=None, help="seed [the experiment's sampling.seed]")
    parser.add_argument("--params", default="params.yaml", help="parameters file: its simulate section [params.yaml]")
    parser.add_argument("--calibration", default="metrics/calibration.json",
                        help="calibration JSON for c_r_over_c_d: calibration [metrics/calibration.json]")
    parser.add_argument("--comparison", default="metrics/comparison.json",
                        help="comparison metrics JSON: the test-data ranges [metrics/comparison.json]")
    parser.add_argument("--model-form", default="metrics/model_form.json", dest="model_form",
                        help="per-type model-form evidence JSON [metrics/model_form.json]")
    parser.add_argument("--metrics", default="metrics", help="folder of comparison.json and calibration.json [metrics]")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a command's library only to run it.
    from pipeline.quick import quick_look

    quick_look(args.experiment, args.out, n=args.n, seed=args.seed, params_path=args.params,
               calibration_path=args.calibration, comparison_path=args.comparison,
               model_form_path=args.model_form, metrics_dir=args.metrics)
    return 0
