"""C_R / C_D of an experiment from the calibration: ``c_r_over_c_d: calibration``, or the
paper's value by name: ``c_r_over_c_d: paper``.

The calibration (``metrics/calibration.json``) is read through its contract,
:class:`pipeline.contracts.calibration.Calibration`, which refuses a malformed file. A
missing calibration is refused (one line naming the file and the calibrate stage that
writes it): the Monte Carlo never takes the paper's value, nor the model API's defaults,
in place of a calibration. The paper's 0.77 [1] is taken only when the experiment says
``paper``; it was fitted under the subsonic C_D (one C_D for every case), and the record
says so, with a note where the experiment applies C_D(Mach).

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
from collections.abc import Sequence
from typing import Any

from scipy import special

from pipeline.contracts.calibration import Calibration
from pipeline.errors import InputError, require_upstream
from pipeline.experiments.distributions import Distribution, parse_distribution
from pipeline.experiments.fields import CALIBRATION, PAPER
from pipeline.experiments.schema import Experiment
from pipeline.model.inputs import PAPER_C_R_OVER_C_D

logger = logging.getLogger("pipeline.experiments")

#: The C_D rule the paper's C_R / C_D was fitted under: one subsonic C_D for every case [1].
PAPER_C_D_RULE = "subsonic"


def experiment_c_d_rule(experiment: Experiment) -> str:
    """The C_D rule of an experiment's cases (one of
    :data:`pipeline.contracts.calibration.C_D_RULES`): ``mach_table`` when C_D is the drag
    table's at the case's Mach number (x ``c_d_factor``), ``subsonic`` when it is one given
    ``dimensionless.c_d``."""
    return "subsonic" if "dimensionless.c_d" in experiment.inputs else "mach_table"


def calibration_key(rule: str) -> str:
    """The dotted key of the calibration file that a rule's C_R / C_D is read from."""
    return f"fits.{rule}.c_r_over_c_d"


def ratio_dispersion(value: float, ci95: Sequence[float] | None, where: str) -> float | Distribution:
    """C_R / C_D [-] of a fit as an input: a normal of mean ``value`` and std
    (hi - lo) / (2 x 1.95996) from its 95 % interval [lo, hi], truncated to C_R/C_D > 0;
    the constant ``value`` when there is no interval or it has zero width."""
    if ci95 is None or float(ci95[0]) == float(ci95[1]):
        return float(value)
    std = (float(ci95[1]) - float(ci95[0])) / (2.0 * float(special.ndtri(0.975)))  # z of 97.5 %
    return parse_distribution({"dist": "truncated_normal", "mean": float(value), "std": std, "low": 0.0}, where)


def drop_constant_correlations(experiment: Experiment, inputs: dict[str, Any], notes: list[str]) -> tuple:
    """The experiment's correlations without those on an input that is no longer
    dispersed (a constant cannot be correlated), each drop noted."""
    kept, dropped = [], []
    for c in experiment.correlations:
        # 'calibration' is resolved later, to a dispersion whenever the fit has an interval
        (kept if all(isinstance(inputs.get(p), Distribution) or inputs.get(p) == CALIBRATION for p in c[:2])
         else dropped).append(c)
    if dropped:
        notes.append(f"correlations dropped because an input of theirs is not dispersed: {[list(c) for c in dropped]}")
    return tuple(kept)


def resolve_calibration(experiment: Experiment, calibration_path: str | os.PathLike | None) -> Experiment:
    """Replace ``c_r_over_c_d: calibration`` by the calibrated value and its uncertainty, and
    ``c_r_over_c_d: paper`` by the paper's 0.77 [1].

    The calibration JSON holds a least-squares fit per C_D rule, ``fits.<rule>``: its
    ``c_r_over_c_d`` and ``c_r_over_c_d_ci95`` = [lo, hi], its 95 % profile interval. The
    fit of the experiment's own rule (:func:`experiment_c_d_rule`) is taken, as
    :func:`ratio_dispersion`. ``paper`` is a constant, recorded with the rule it belongs
    to (``subsonic``) and a note where the experiment applies another.

    Raises
    ------
    InputError
        ``calibration`` without a calibration file (one line naming the file and the
        calibrate stage), a file that breaks its contract
        (:meth:`pipeline.contracts.calibration.Calibration.from_json`), that has no fit of
        the experiment's C_D rule, or that fits another parachute type than the
        experiment's.
    """
    path_key = next((p for p, v in experiment.inputs.items() if isinstance(v, str) and v in (CALIBRATION, PAPER)),
                    None)
    if path_key is None:
        return experiment if experiment.calibration else dataclasses.replace(
            experiment, calibration={"used": False, "reason": "c_r_over_c_d given in the experiment"})
    inputs = dict(experiment.inputs)
    notes = list(experiment.notes)
    rule = experiment_c_d_rule(experiment)
    if inputs[path_key] == PAPER:
        inputs[path_key] = PAPER_C_R_OVER_C_D
        record: dict[str, Any] = {"used": False, "source": "paper", "value": PAPER_C_R_OVER_C_D,
                                  "c_d_rule": PAPER_C_D_RULE,
                                  "reason": f"c_r_over_c_d: paper, the paper's {PAPER_C_R_OVER_C_D}, fitted under the "
                                            "subsonic C_D (one C_D for every case)"}
        if rule != PAPER_C_D_RULE:
            notes.append(f"c_r_over_c_d: paper ({PAPER_C_R_OVER_C_D}) was fitted under the subsonic C_D; this "
                         f"experiment applies the {rule} rule")
    else:
        require_upstream(calibration_path, "calibrate", f"{experiment.source}: {path_key}: calibration; give a "
                                                        f"number, or 'paper' for the paper's {PAPER_C_R_OVER_C_D}")
        key = calibration_key(rule)
        calibration = Calibration.from_json(calibration_path)
        kind = experiment.parachute_type
        if kind is not None and calibration.parachute_type != kind:
            raise InputError(f"{calibration_path}: parachute_type: fits {calibration.parachute_type}, not the "
                             f"experiment's {kind} ({experiment.source}: {path_key}: calibration); give a "
                             "model_form section (the type's own C_R / C_D) or a number")
        fit = calibration.fit(rule, str(calibration_path))
        value, ci = fit.c_r_over_c_d, fit.c_r_over_c_d_ci95
        inputs[path_key] = ratio_dispersion(value, ci.to_list(), f"{calibration_path}: {key}")
        record = {"used": True, "found": True, "path": str(calibration_path), "source": "calibration",
                  "c_d_rule": rule, "key": key, "value": value, "ci95": ci.to_list()}
        if isinstance(inputs[path_key], Distribution):
            record.update(std=inputs[path_key].params["std"], distribution=inputs[path_key].to_dict())
        else:
            notes.append(f"{calibration_path} gives an interval of zero width for {key}: "
                         f"c_r_over_c_d = {value:g}, not dispersed")
    correlations = drop_constant_correlations(experiment, inputs, notes)
    for note in notes[len(experiment.notes):]:
        logger.warning("%s: %s", experiment.source, note)
    return dataclasses.replace(experiment, inputs=inputs, calibration=record, notes=tuple(notes),
                               correlations=correlations)
