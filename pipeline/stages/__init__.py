"""The DVC stages, one module each: its command-line arguments (``add_arguments``) and a
``run`` that calls the library (see :mod:`pipeline.cli`)."""

import os

#: Where the stages read and write the metrics files by default (paths relative to the
#: repository root, where `dvc repro` runs). Only the stages know these; the library takes
#: every path as an argument.
METRICS_DIR = "metrics"
CALIBRATION_METRICS = os.path.join(METRICS_DIR, "calibration.json")
COMPARISON_METRICS = os.path.join(METRICS_DIR, "comparison.json")
MODEL_FORM_METRICS = os.path.join(METRICS_DIR, "model_form.json")
