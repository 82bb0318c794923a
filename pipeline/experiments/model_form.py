"""Model-form uncertainty as an input of every case: the ``model_form`` section.

The per-type evidence comes from the compare stage's ``metrics/model_form.json`` (its path
an argument here; the sample stage's ``--model-form``): for each parachute type its test
counts, its own C_R / C_D, whether the evidence is enough for a design load, and two
predictive distributions of a new opening, one per scheme (``scheme:``):

- ``reconstruction`` (the default): each calibrating test was reconstructed, the
  C_R / C_D that reproduces its inflation time and the force factor that then reproduces
  its peak load, and the type's (ln C_R/C_D, ln force factor) of a new opening is a
  bivariate Student-t (location m, scale matrix S, df): x = m + L z / sqrt(w), L the
  Cholesky factor of S, z ~ N(0, I), w ~ chi2(df) / df [1, 2]. Each case draws its own
  x from three dimensions of the sampling design (``model_form.c_r_score`` and
  ``model_form.force_score``, normal scores; ``model_form.chi2_weight``, w), so
  determinism, block independence and resume hold as for every other input. The case's
  ``c_r_over_c_d`` is exp(x_1) and its force factor exp(x_2) (peak_force_N = model x
  factor); there is no time factor: the time's scatter is in C_R / C_D itself. The
  coefficients the reconstruction was made at (``held``: c_d_factor, B_x, B_r, r0,
  R_p / D_0) are held there: the experiment's dispersions of them are not used, since the
  reconstructed scatter already contains their effect (each uncertainty counted once),
  and a note and the record say so.
- ``residual_factor``: the residuals r = ln(model / test) of the type make a factor on the
  force and one on the time, ln F = -b + sigma_log T_df (``schemes.residual_factor``: the
  bias b of the type, the pooled predictive scale, df; :data:`distributions` kind
  ``log_student_t``) [3]; C_R / C_D is the type's own calibration
  (``types.T.c_r_over_c_d``, a normal from its 95 % interval) where the experiment says
  ``c_r_over_c_d: calibration``, and the coefficient dispersions are the experiment's.

A type whose evidence gives no design load (``design_load_available: false``) gets no
factor (the factor columns are 1.0), its C_R / C_D from its calibration and the
experiment's dispersions: the record says ``design_load_available: false`` with the
file's reason. A type absent from the file is refused in one line.

Fields of the section (``experiments/README.md``):

- ``scheme``: ``reconstruction`` (default) or ``residual_factor``;
- ``parachute_type``: whose evidence (default: the experiment's ``parachute.type``);
- ``credit_favourable_bias``: false (default) takes the file's bias (a bias applied only
  where it makes the prediction more severe); true takes the residuals' out-of-sample
  mean as the bias (``residual_factor`` only);
- ``source``: the model-form file named in the record (a label; the file read is the caller's
  ``model_form_path``, recorded as ``read_from``, and the label when none is given).

A dimensionless experiment takes no ``model_form`` (its load is f_x0, not a force).

References
----------
.. [1] Romero, L. and Ray, E., "Application of Statistically Derived CPAS Parachute
       Parameters", AIAA Aerodynamic Decelerator Systems Technology Conference, 2013
       (reconstructed test parameters, dispersed).
.. [2] Kotz, S. and Nadarajah, S., "Multivariate t Distributions and Their Applications",
       Cambridge University Press, 2004.
.. [3] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991, Ch. 4 (prediction interval to contain one future observation).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import InputError, require_upstream
from pipeline.experiments.calibration import drop_constant_correlations, experiment_c_d_rule, ratio_dispersion
from pipeline.experiments.distributions import Distribution, parse_distribution
from pipeline.experiments.fields import CALIBRATION, field_error, field_spec
from pipeline.experiments.multivariate import MultivariateStudentT, parse_multivariate_student_t
from pipeline.experiments.schema import Experiment
from pipeline.io import read_json_object

logger = logging.getLogger("pipeline.experiments")

#: Keys of the ``model_form`` section.
MODEL_FORM_KEYS: tuple[str, ...] = ("scheme", "parachute_type", "credit_favourable_bias", "source")
SCHEMES: tuple[str, ...] = ("reconstruction", "residual_factor")
DEFAULT_SCHEME = "reconstruction"
#: factor -> (dotted input path, favourable direction of ln F: -1 a lower value flatters
#: the design, +1 a higher one).
FACTORS: dict[str, tuple[str, int]] = {
    "force": ("model_form.force_factor", -1),
    "time": ("model_form.time_factor", +1),
}
#: The reconstruction's variables, in model_form.json's order, and the case columns they make.
RECONSTRUCTED_VARIABLES: tuple[str, ...] = ("ln_c_r_over_c_d", "ln_force_factor")
#: The reconstruction's dimensions of the design: two normal scores, then w.
SCORE_INPUTS: tuple[str, ...] = ("model_form.c_r_score", "model_form.force_score")
WEIGHT_INPUT = "model_form.chi2_weight"
#: held coefficient of model_form.json -> the experiment's dotted input.
HELD_INPUTS: dict[str, str] = {
    "c_d_factor": "coefficients.c_d_factor", "b_x": "coefficients.b_x", "b_r": "coefficients.b_r",
    "r0": "coefficients.r0", "rp_over_d0": "parachute.rp_over_d0",
}
C_R_INPUT = "coefficients.c_r_over_c_d"


@dataclasses.dataclass(frozen=True)
class ModelFormSettings:
    """The parsed ``model_form`` section (see the module notes)."""

    parachute_type: str
    scheme: str = DEFAULT_SCHEME
    credit_favourable_bias: bool = False
    source: str | None = None


def parse_model_form_section(raw: Any, source: str, parachute_type: str | None, kind: str) -> ModelFormSettings | None:
    """Check the ``model_form`` section of an experiment file; None when it is absent.

    Raises
    ------
    InputError
        Unknown key, a value of the wrong kind, ``credit_favourable_bias: true`` with the
        reconstruction, or a section in a dimensionless experiment.
    """
    if raw is None:
        return None
    if kind != "dimensional":
        raise field_error(source, "model_form", "applies to a dimensional experiment (its peak_force_N and "
                                                "inflation_time_s); a dimensionless one takes none")
    if not isinstance(raw, Mapping):
        raise field_error(source, "model_form", f"expected a mapping of fields, got {raw!r}")
    for key in raw:
        if key not in MODEL_FORM_KEYS:
            raise field_error(source, f"model_form.{key}", f"unknown field (expected one of: {', '.join(MODEL_FORM_KEYS)})")
    scheme = raw.get("scheme", DEFAULT_SCHEME)
    if scheme not in SCHEMES:
        raise field_error(source, "model_form.scheme", f"expected one of {', '.join(SCHEMES)}, got {scheme!r}")
    kind_of = raw.get("parachute_type", parachute_type)
    if not isinstance(kind_of, str) or not kind_of:
        raise field_error(source, "model_form.parachute_type", f"expected a parachute type, got {kind_of!r}")
    credit = raw.get("credit_favourable_bias", False)
    if not isinstance(credit, bool):
        raise field_error(source, "model_form.credit_favourable_bias", f"expected true or false, got {credit!r}")
    if credit and scheme == "reconstruction":
        raise field_error(source, "model_form.credit_favourable_bias",
                          "applies to the residual_factor scheme; the reconstruction's location carries the "
                          "compare stage's bias rule")
    origin = raw.get("source")
    if origin is not None and (not isinstance(origin, str) or not origin):
        raise field_error(source, "model_form.source", f"expected a file name, got {origin!r}")
    return ModelFormSettings(kind_of, scheme, credit, origin)


def read_model_form(path: str | os.PathLike, needed_by: str) -> dict[str, Any]:
    """model_form.json as a dict; a missing file is refused naming the stage that writes it."""
    return read_json_object(require_upstream(path, "compare", needed_by))


def type_evidence(document: Mapping[str, Any], path: str | os.PathLike, parachute_type: str) -> Mapping[str, Any]:
    """The evidence block of one type (``types.<type>``); refused in one line when absent."""
    types = document.get("types")
    if not isinstance(types, Mapping):
        raise InputError(f"{path}: types: missing (expected the per-type evidence of the compare stage)")
    evidence = types.get(parachute_type)
    if not isinstance(evidence, Mapping):
        raise InputError(f"{path}: no test evidence for {parachute_type} in {path}")
    return evidence


def _node(evidence: Mapping, path: str | os.PathLike, key: str) -> Mapping[str, Any]:
    node: Any = evidence
    for part in key.split(".")[2:]:
        node = node.get(part) if isinstance(node, Mapping) else None
    if not isinstance(node, Mapping):
        raise InputError(f"{path}: {key}: missing")
    return node


def _number(node: Mapping, path: str | os.PathLike, key: str, name: str, positive: bool = False) -> float:
    value = node.get(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or (
            positive and value <= 0):
        raise InputError(f"{path}: {key}.{name}: expected a finite number{' > 0' if positive else ''}, got {value!r}")
    return float(value)


def type_ratio(evidence: Mapping, path: str | os.PathLike, parachute_type: str, rule: str) -> tuple[Any, dict]:
    """The type's own C_R / C_D as an input (:func:`ratio_dispersion`) and its record.

    Raises
    ------
    InputError
        No ``types.T.c_r_over_c_d``, or one fitted under another C_D rule than ``rule``.
    """
    key = f"types.{parachute_type}.c_r_over_c_d"
    node = _node(evidence, path, key)
    value = _number(node, path, key, "value", positive=True)
    if node.get("c_d_rule") != rule:
        raise InputError(f"{path}: {key}.c_d_rule: {node.get('c_d_rule')!r}, but the experiment applies the "
                         f"{rule} rule (a ratio belongs to the C_D rule it was fitted under)")
    ci95 = node.get("ci95")
    dist = ratio_dispersion(value, ci95, f"{path}: {key}")
    record = {"used": True, "found": True, "path": str(path), "source": "model_form", "key": key, "c_d_rule": rule,
              "value": value, "ci95": ci95, "basis": node.get("basis"), "n": node.get("n")}
    if isinstance(dist, Distribution):
        record.update(std=dist.params["std"], distribution=dist.to_dict())
    return dist, record


def factor_record(name: str, settings: ModelFormSettings, evidence: Mapping, path: str | os.PathLike
                  ) -> tuple[Distribution, dict[str, Any]]:
    """The residual-factor scheme's distribution of one factor and its record:
    ln F = -b + sigma_log T_df from ``types.T.schemes.residual_factor.<name>``, b the
    file's ``bias_log`` or, with ``credit_favourable_bias``, the residuals' out-of-sample
    mean (``residuals.<name>.loo.mean_log_ratio``)."""
    key = f"types.{settings.parachute_type}.schemes.residual_factor.{name}"
    node = _node(evidence, path, key)
    file_bias = _number(node, path, key, "bias_log")
    sigma_log = _number(node, path, key, "sigma_log", positive=True)
    df = _number(node, path, key, "df", positive=True)
    bias = file_bias
    if settings.credit_favourable_bias:
        loo_key = f"types.{settings.parachute_type}.residuals.{name}.loo"
        bias = _number(_node(evidence, path, loo_key), path, loo_key, "mean_log_ratio")
    dist = parse_distribution({"dist": "log_student_t", "median": math.exp(-bias), "sigma_log": sigma_log, "df": df},
                              f"{path}: {key}")
    record = {"key": key, "n": node.get("n"), "bias_log": bias, "file_bias_log": file_bias,
              "favourable_bias_credited": bool(settings.credit_favourable_bias), "sigma_log": sigma_log, "df": df,
              "column": field_spec(FACTORS[name][0]).column, "distribution": dist.to_dict()}
    return dist, record


def reconstruction_distribution(evidence: Mapping, path: str | os.PathLike, parachute_type: str
                                ) -> tuple[MultivariateStudentT, dict[str, float], str]:
    """The type's reconstructed (ln C_R/C_D, ln force factor) distribution, its held
    coefficients and its key in the file.

    Raises
    ------
    InputError
        Another list of variables, a location, scale or df that does not make a
        multivariate Student-t, or a held coefficient missing.
    """
    key = f"types.{parachute_type}.schemes.reconstruction"
    node = _node(evidence, path, key)
    if tuple(node.get("variables") or ()) != RECONSTRUCTED_VARIABLES:
        raise InputError(f"{path}: {key}.variables: expected {list(RECONSTRUCTED_VARIABLES)}, "
                         f"got {node.get('variables')!r}")
    dist = parse_multivariate_student_t(node.get("location"), node.get("scale"), node.get("df"), f"{path}: {key}")
    held_node = node.get("held")
    if not isinstance(held_node, Mapping):
        raise InputError(f"{path}: {key}.held: missing (the coefficients the reconstruction was made at)")
    held = {name: _number(held_node, path, f"{key}.held", name, positive=True) for name in HELD_INPUTS}
    return dist, held, key


def reconstructed_columns(record: Mapping[str, Any], columns: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A block's reconstructed columns: ``c_r_over_c_d`` = exp(x_1) and
    ``model_form_force_factor`` = exp(x_2) [-] from the case's scores and weight, and
    ``model_form_time_factor`` = 1; empty unless the record applies the reconstruction."""
    if not (record.get("applied") and record.get("scheme") == "reconstruction"):
        return {}
    spec = record["distribution"]
    dist = MultivariateStudentT(tuple(spec["location"]), tuple(tuple(r) for r in spec["scale"]), float(spec["df"]))
    z = np.column_stack([np.asarray(columns[field_spec(p).column], dtype=float) for p in SCORE_INPUTS])
    x = dist.values(z, np.asarray(columns[field_spec(WEIGHT_INPUT).column], dtype=float))
    return {"c_r_over_c_d": np.exp(x[:, 0]), field_spec(FACTORS["force"][0]).column: np.exp(x[:, 1]),
            field_spec(FACTORS["time"][0]).column: np.ones(len(x))}


def _record_base(settings: ModelFormSettings, path: str | os.PathLike, rule: str, document: Mapping,
                 evidence: Mapping) -> dict[str, Any]:
    available = evidence.get("design_load_available")
    if not isinstance(available, bool):
        raise InputError(f"{path}: types.{settings.parachute_type}.design_load_available: expected true or false, "
                         f"got {available!r}")
    if document.get("c_d_rule") not in (None, rule):
        raise InputError(f"{path}: c_d_rule: {document.get('c_d_rule')!r}, but the experiment applies the {rule} rule")
    reason = None if available else str(evidence.get("reason") or
                                        f"insufficient test evidence for {settings.parachute_type}")
    return {"applied": available, "scheme": settings.scheme, "parachute_type": settings.parachute_type,
            "design_load_available": available, "design_load_reason": reason, "source": settings.source or str(path),
            "read_from": str(path), "c_d_rule": rule, "mode": document.get("mode"),
            "credit_favourable_bias": settings.credit_favourable_bias,
            "evidence": {k: evidence.get(k) for k in ("n_tests", "n_force", "n_time")}}


def _with_ratio(experiment: Experiment, inputs: dict, evidence: Mapping, path, kind: str, rule: str
                ) -> Mapping[str, Any]:
    """The type's own C_R / C_D in place of ``calibration``; the calibration record."""
    if inputs.get(C_R_INPUT) != CALIBRATION:
        return experiment.calibration
    inputs[C_R_INPUT], calibration = type_ratio(evidence, path, kind, rule)
    return calibration


def resolve_model_form(experiment: Experiment, settings: ModelFormSettings | None,
                       model_form_path: str | os.PathLike | None) -> Experiment:
    """Apply the ``model_form`` section: the scheme's inputs, the held coefficients, the
    type's C_R / C_D, and the record.

    Returns
    -------
    Experiment
        With ``model_form`` = {``applied``: False, ``reason``} when the section is absent,
        else the record: ``applied``, ``scheme``, ``parachute_type``,
        ``design_load_available``, ``design_load_reason``, ``source``, ``read_from``,
        ``c_d_rule``, ``method``, ``distribution`` and ``df`` (the force factor's, or the
        reconstruction's joint one), ``held`` and ``held_inputs_replaced``
        (reconstruction), ``factors`` (force, and time for the residual factor).

    Raises
    ------
    InputError
        The file is missing, has no evidence of the type, or its evidence is malformed
        (one line naming the file and the key).
    """
    if settings is None:
        return dataclasses.replace(experiment, model_form={
            "applied": False, "reason": "the experiment has no model_form section: the loads are the model's alone"})
    document = read_model_form(model_form_path, f"{experiment.source}: model_form (--model-form)")
    path = Path(model_form_path)
    kind = settings.parachute_type
    evidence = type_evidence(document, path, kind)
    rule = experiment_c_d_rule(experiment)
    record = _record_base(settings, path, rule, document, evidence)
    inputs = dict(experiment.inputs)
    notes = list(experiment.notes)
    calibration = experiment.calibration
    if not record["design_load_available"]:
        for name, (input_path, _) in FACTORS.items():
            inputs[input_path] = 1.0
        calibration = _with_ratio(experiment, inputs, evidence, path, kind, rule)
        record.update(method=f"no model-form factor (factor columns 1.0): {record['design_load_reason']}",
                      distribution=None, df=None, held=None, factors={})
        notes.append(f"model_form: no design load for {kind}: {record['design_load_reason']}; the loads are the "
                     "model's alone")
    elif settings.scheme == "residual_factor":
        calibration = _with_ratio(experiment, inputs, evidence, path, kind, rule)
        factors = {}
        given = ((evidence.get("schemes") or {}).get("residual_factor") or {})
        for name, (input_path, _) in FACTORS.items():
            node = given.get(name)
            if name == "time" and (node is None or node.get("sigma_log") is None):  # its force tested only
                why = (node or {}).get("reason") or f"no time evidence for {kind}"
                inputs[input_path] = 1.0
                factors[name] = {"key": None, "reason": f"{path}: {why}: time factor 1"}
                continue
            inputs[input_path], factors[name] = factor_record(name, settings, evidence, path)
        record.update(
            method=("ln F = -b + sigma_log T_df, the predictive distribution of a new residual ln(model / test) "
                    "of the type (bias from its own rows, scale pooled over types; Hahn and Meeker, Statistical "
                    "Intervals, Ch. 4); peak_force_N = model x force factor, inflation_time_s = model x time "
                    "factor; C_R / C_D the type's own calibration, the coefficient dispersions the experiment's"),
            distribution=factors["force"]["distribution"], df=factors["force"]["df"], held=None, factors=factors)
    else:
        dist, held, key = reconstruction_distribution(evidence, path, kind)
        replaced = [p for p in (C_R_INPUT, *HELD_INPUTS.values()) if isinstance(inputs.get(p), Distribution)]
        inputs.pop(C_R_INPUT, None)
        for name, input_path in HELD_INPUTS.items():
            inputs[input_path] = held[name]
        for input_path in SCORE_INPUTS:
            inputs[input_path] = parse_distribution({"dist": "normal", "mean": 0.0, "std": 1.0}, input_path)
        inputs[WEIGHT_INPUT] = dist.weight_distribution()
        calibration = {"used": False, "reason": f"C_R / C_D drawn per case from the reconstruction ({path}: {key})"}
        record.update(
            key=key, distribution=dist.to_dict(), variables=list(RECONSTRUCTED_VARIABLES), df=dist.df, held=held,
            held_inputs_replaced=replaced,
            # the reconstruction's other settings (Fr, x0, m_c / m_p) are the case's own conditions and geometry
            reconstruction_settings=dict(_node(evidence, path, key)["held"]),
            method=("(ln C_R/C_D, ln force factor) of a new opening ~ multivariate Student-t of the type's "
                    "reconstructed tests (Romero and Ray, 2013): x = location + L z / sqrt(w), "
                    "z ~ N(0, I), w ~ chi2(df)/df from the case's own uniforms; c_r_over_c_d = exp(x_1), "
                    "peak_force_N = model x exp(x_2); no time factor (the time's scatter is in C_R / C_D); "
                    "c_d_factor, B_x, B_r, r0 and R_p / D_0 held at the reconstruction's values"),
            factors={"force": {"key": key, "n": evidence.get("n_force"), "df": dist.df,
                               "column": field_spec(FACTORS["force"][0]).column, "distribution": dist.to_dict()}})
        notes.append(f"model_form reconstruction: C_R / C_D and the force factor drawn from {kind}'s reconstructed "
                     f"tests; {', '.join(f'{n} {v:g}' for n, v in held.items())} held"
                     + (f" (the experiment's dispersions of {', '.join(replaced)} not used: their effect is in the "
                        "reconstructed scatter, counted once)" if replaced else ""))
    correlations = drop_constant_correlations(experiment, inputs, notes)
    for note in notes[len(experiment.notes):]:
        logger.warning("%s: %s", experiment.source, note)
    return dataclasses.replace(experiment, inputs=inputs, model_form=record, calibration=calibration,
                               notes=tuple(notes), correlations=correlations)


def factor_columns() -> dict[str, str]:
    """Dotted input path -> case column of each model-form factor."""
    return {path: field_spec(path).column for path, _ in FACTORS.values()}
