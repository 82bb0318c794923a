"""Experiments: files that describe a deployment and its dispersions, and their sampling.

- :mod:`pipeline.experiments.fields`: the fields of an experiment file (path, column,
  unit, default, valid range) and the checks of one value against its field.
- :mod:`pipeline.experiments.schema`: :class:`Experiment`, the validated experiment.
- :mod:`pipeline.experiments.validation`: sections, keys, either-or rules, correlations.
- :mod:`pipeline.experiments.loading`: read ``experiments/*.yaml`` (field reference:
  ``experiments/README.md``) and validate it.
- :mod:`pipeline.experiments.calibration`: C_R / C_D from the calibration file.
- :mod:`pipeline.experiments.model_form`: the model form of each case from the per-type
  test evidence (section ``model_form``: the reconstruction or the residual factor).
- :mod:`pipeline.experiments.domain`: the flags of cases outside the test data's ranges.
- :mod:`pipeline.experiments.distributions`: the dispersions and their inverse CDFs
  (:mod:`pipeline.experiments.student_t`: the Student-t quantile table;
  :mod:`pipeline.experiments.multivariate`: the reconstruction's multivariate Student-t).
- :mod:`pipeline.experiments.sampling`: Monte Carlo, Latin hypercube and Sobol' designs,
  Gaussian copula, case tables in bounded-memory blocks.
"""

from pipeline.experiments.distributions import Distribution, parse_distribution
from pipeline.experiments.fields import SAMPLING_METHODS
from pipeline.experiments.loading import load_experiment
from pipeline.experiments.sampling import (
    BLOCK_SIZE,
    build_cases,
    case_blocks,
    sample,
    sample_blocks,
    uniform_blocks,
    uniforms,
    write_cases,
)
from pipeline.experiments.schema import Experiment
from pipeline.experiments.validation import check_case_count, validate_experiment

__all__ = [
    "BLOCK_SIZE",
    "SAMPLING_METHODS",
    "Distribution",
    "Experiment",
    "build_cases",
    "case_blocks",
    "check_case_count",
    "load_experiment",
    "parse_distribution",
    "sample",
    "sample_blocks",
    "uniform_blocks",
    "uniforms",
    "validate_experiment",
    "write_cases",
]
