"""C_R / C_D of an experiment from the calibration: ``c_r_over_c_d: calibration``.

The calibration (``metrics/calibration.json``) is read through its contract,
:class:`pipeline.contracts.calibration.Calibration`, which refuses a malformed file.

A ratio C_R / C_D belongs to the C_D rule it was fitted under, so the experiment takes the
fit of the rule it applies itself (:func:`experiment_c_d_rule`): ``mach_table`` where C_D
comes from the drag table at the case's Mach number (every dimensional experiment, and a
dimensionless one with ``mach``), ``subsonic`` where C_D is one given value for every
case (a dimensionless ``c_d``, as the paper's parametric study held it).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path
from typing import Any

from scipy import special

from pipeline.contracts.calibration import Calibration
from pipeline.experiments.distributions import Distribution, parse_distribution
from pipeline.experiments.fields import CALIBRATION
from pipeline.experiments.schema import Experiment
from pipeline.model.inputs import PAPER_C_R_OVER_C_D

logger = logging.getLogger("pipeline.experiments")

#: Where the calibration stage writes its fit.
DEFAULT_CALIBRATION_PATH = os.path.join("metrics", "calibration.json")


def experiment_c_d_rule(experiment: Experiment) -> str:
    """The C_D rule of an experiment's cases (one of
    :data:`pipeline.contracts.calibration.C_D_RULES`): ``mach_table`` when C_D is the drag
    table's at the case's Mach number (x ``c_d_factor``), ``subsonic`` when it is one given
    ``dimensionless.c_d``."""
    return "subsonic" if "dimensionless.c_d" in experiment.inputs else "mach_table"


def calibration_key(rule: str) -> str:
    """The dotted key of the calibration file that a rule's C_R / C_D is read from."""
    return f"fits.{rule}.c_r_over_c_d"


def resolve_calibration(
    experiment: Experiment, calibration_path: str | os.PathLike | None = DEFAULT_CALIBRATION_PATH
) -> Experiment:
    """Replace ``c_r_over_c_d: calibration`` by the calibrated value and its uncertainty.

    The calibration JSON holds a least-squares fit per C_D rule, ``fits.<rule>``: its
    ``c_r_over_c_d`` and ``c_r_over_c_d_ci95`` = [lo, hi], its 95 % profile interval. The
    fit of the experiment's own rule (:func:`experiment_c_d_rule`) is taken. The input
    becomes a normal with that mean and std = (hi - lo) / (2 x 1.95996), truncated to
    C_R/C_D > 0; an interval of zero width (lo = hi) leaves it the constant. If the file is absent the paper's 0.77 [1]
    is used as a constant, a warning is logged, ``experiment.calibration["found"]`` is
    False, and any correlation on it is dropped (a constant cannot be correlated), all
    recorded in ``experiment.notes``.

    Raises
    ------
    InputError
        The calibration file exists but breaks its contract
        (:meth:`pipeline.contracts.calibration.Calibration.from_json`), or it has no fit of
        the experiment's C_D rule, or a fit of another rule under that rule's key
        (one line naming the file and the key ``fits.<rule>``).
    """
    path_key = next((p for p, v in experiment.inputs.items() if v == CALIBRATION), None)
    if path_key is None:
        return dataclasses.replace(experiment, calibration={"used": False, "reason": "c_r_over_c_d given in the experiment"})
    inputs = dict(experiment.inputs)
    notes = list(experiment.notes)
    record: dict[str, Any] = {"used": True, "path": None if calibration_path is None else str(calibration_path)}
    if calibration_path is None or not Path(calibration_path).is_file():
        inputs[path_key] = PAPER_C_R_OVER_C_D
        missing = "no calibration file given" if calibration_path is None else \
            f"calibration file {calibration_path} not found"
        message = f"{missing}: c_r_over_c_d = {PAPER_C_R_OVER_C_D} (the paper's value), not dispersed"
        record.update(found=False, source="paper", value=PAPER_C_R_OVER_C_D)
        notes.append(message)
    else:
        rule = experiment_c_d_rule(experiment)
        key = calibration_key(rule)
        fit = Calibration.from_json(calibration_path).fit(rule, str(calibration_path))
        value = fit.c_r_over_c_d
        ci = fit.c_r_over_c_d_ci95
        record.update(found=True, source="calibration", c_d_rule=rule, key=key, value=value, ci95=ci.to_list())
        if ci.lower == ci.upper:
            inputs[path_key] = value
            notes.append(f"{calibration_path} gives an interval of zero width for {key}: "
                         f"c_r_over_c_d = {value:g}, not dispersed")
        else:
            std = (ci.upper - ci.lower) / (2.0 * float(special.ndtri(0.975)))  # z of 97.5 %
            dist = parse_distribution(
                {"dist": "truncated_normal", "mean": value, "std": std, "low": 0.0},
                f"{calibration_path}: {key}",
            )
            inputs[path_key] = dist
            record.update(std=std, distribution=dist.to_dict())
    correlations = experiment.correlations
    if not isinstance(inputs[path_key], Distribution) and any(path_key in c[:2] for c in correlations):
        dropped = [c for c in correlations if path_key in c[:2]]
        correlations = tuple(c for c in correlations if path_key not in c[:2])
        notes.append(f"correlations dropped because {path_key} is constant: {[list(c) for c in dropped]}")
    for note in notes[len(experiment.notes):]:
        logger.warning("%s: %s", experiment.source, note)
    return dataclasses.replace(experiment, inputs=inputs, calibration=record, notes=tuple(notes),
                               correlations=correlations)


