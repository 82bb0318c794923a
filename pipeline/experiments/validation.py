"""Validation of parsed experiment data: sections, keys, either-or rules, correlations.

Everything is checked before any case runs; the first problem raises
:class:`pipeline.errors.InputError` with a one-line message
``"<file>: <dotted.field>: <what was expected>"``. Single values are checked against
their field by :mod:`pipeline.experiments.fields`.
"""

from __future__ import annotations

import dataclasses
import difflib
import logging
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.coefficients import PARACHUTE_TYPES  # the types with a C_D(Mach) table
from pipeline.experiments.calibration import resolve_calibration
from pipeline.experiments.distributions import Distribution
from pipeline.experiments.domain import resolve_data_domain
from pipeline.experiments.fields import (
    ABSENT,
    CALIBRATION,
    DEFAULT_METHOD,
    DEFAULT_N,
    DEFAULT_SEED,
    DIMENSIONAL_FIELDS,
    DIMENSIONLESS_FIELDS,
    FIELDS,
    NUMERICS_FIELDS,
    REQUIRED,
    SAMPLING_KEYS,
    SAMPLING_METHODS,
    SECTIONS,
    TOP_LEVEL,
    FieldSpec,
    field_error,
    parse_integer,
    parse_value,
)
from pipeline.experiments.model_form import parse_model_form_section, resolve_model_form
from pipeline.experiments.reefing import parse_reefing_section
from pipeline.experiments.schema import Experiment, default_line_length_m
from pipeline.stats.design_load import DESIGN_LOAD_STATISTIC, design_load_cases_required

logger = logging.getLogger("pipeline.experiments")


def _check_keys(mapping: Mapping, allowed: tuple[str, ...], source: str, prefix: str) -> None:
    for key in mapping:
        if not isinstance(key, str) or key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f" (expected one of: {', '.join(allowed)})"
            raise field_error(source, f"{prefix}{key}", f"unknown field{hint}")


def _section(raw: Mapping, name: str, source: str) -> Mapping:
    value = raw.get(name, {})
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise field_error(source, name, f"expected a mapping of fields, got {value!r}")
    return value


def _parse_fields(sections: Mapping[str, Mapping], specs: tuple[FieldSpec, ...], source: str) -> dict:
    """Values of the given fields (absent ones -> their default or ABSENT)."""
    out: dict[str, Any] = {}
    for spec in specs:
        section, key = spec.path.split(".")
        mapping = sections.get(section, {})
        if key in mapping:
            out[spec.path] = parse_value(mapping[key], spec, source)
        elif spec.default is REQUIRED:
            raise field_error(source, spec.path, "missing required field")
        else:
            out[spec.path] = spec.default
    return out


def _parse_correlations(raw: Any, dispersed: list[str], source: str) -> tuple[tuple[str, str, float], ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise field_error(source, "correlations", "expected a list of [name_a, name_b, rho]")
    pairs: list[tuple[str, str, float]] = []
    seen: set[frozenset] = set()
    for i, entry in enumerate(raw):
        where = f"correlations[{i}]"
        if not isinstance(entry, list) or len(entry) != 3:
            raise field_error(source, where, f"expected [name_a, name_b, rho], got {entry!r}")
        a, b, rho = entry
        for name in (a, b):
            if not isinstance(name, str) or name not in FIELDS:
                raise field_error(source, f"{where}: {name}", "unknown field (name inputs by dotted path, "
                                                              "e.g. deployment.altitude_m)")
            if name not in dispersed:
                listed = ", ".join(dispersed) or "none"
                raise field_error(source, f"{where}: {name}",
                                  f"is not dispersed, so it cannot be correlated (dispersed inputs: {listed})")
        if a == b:
            raise field_error(source, where, f"correlates {a} with itself")
        if isinstance(rho, bool) or not isinstance(rho, (int, float)) or not -1 <= rho <= 1:
            raise field_error(source, where, f"rho must be a number in [-1, 1], got {rho!r}")
        key = frozenset((a, b))
        if key in seen:
            raise field_error(source, where, f"the pair {a}, {b} is given twice")
        seen.add(key)
        pairs.append((a, b, float(rho)))  # within [-1, 1]: a float
    if pairs:
        check_correlation_matrix(pairs, dispersed, source)
    return tuple(pairs)


def correlation_matrix(
    correlations: tuple[tuple[str, str, float], ...] | list, names: list[str]
) -> np.ndarray:
    """The copula's correlation matrix over ``names`` (identity where no pair is given)."""
    index = {name: i for i, name in enumerate(names)}
    matrix = np.eye(len(names))
    for a, b, rho in correlations:
        matrix[index[a], index[b]] = matrix[index[b], index[a]] = rho
    return matrix


def check_correlation_matrix(correlations, names: list[str], source: str) -> None:
    """Refuse a correlation matrix that is not positive definite."""
    matrix = correlation_matrix(correlations, names)
    smallest = float(np.linalg.eigvalsh(matrix).min())
    if smallest <= 1e-10:
        raise field_error(source, "correlations",
                          f"the correlation matrix is not positive definite (smallest eigenvalue {smallest:.3g})")



def validate_experiment(
    raw: Any,
    source: str = "<experiment>",
    calibration_path: str | os.PathLike | None = None,
    comparison_path: str | os.PathLike | None = None,
    model_form_path: str | os.PathLike | None = None,
) -> Experiment:
    """Check parsed experiment data and build the :class:`Experiment`.

    Parameters
    ----------
    raw : the parsed YAML (a mapping).
    source : the file name used in error messages.
    calibration_path : the calibration JSON read when ``c_r_over_c_d: calibration``
        (see :func:`resolve_calibration`); None means "not available" (refused where needed).
    comparison_path : the compare stage's metrics JSON: the test data's input ranges
        (:func:`pipeline.experiments.domain.resolve_data_domain`).
    model_form_path : the compare stage's per-type evidence, ``model_form.json``, read for
        a ``model_form`` section (:func:`pipeline.experiments.model_form.resolve_model_form`).

    Raises
    ------
    InputError
        On the first problem, naming ``source`` and the dotted field.
    """
    if raw is None:
        raise field_error(source, "", "the experiment is empty")
    if not isinstance(raw, Mapping):
        raise field_error(source, "", "expected a mapping of fields at the top level")
    _check_keys(raw, TOP_LEVEL, source, "")
    kind = "dimensionless" if "dimensionless" in raw else "dimensional"
    if kind == "dimensionless":
        mixed = [k for k in SECTIONS["dimensional"] if k in raw]
        if mixed:
            raise field_error(source, mixed[0], "a dimensionless experiment takes no engineering-unit sections "
                                                "(give either dimensionless or parachute/forebody/deployment/"
                                                "coefficients)")

    sections = {s: _section(raw, s, source) for s in (*SECTIONS[kind], "numerics", "sampling")}
    specs = DIMENSIONAL_FIELDS if kind == "dimensional" else DIMENSIONLESS_FIELDS
    _check_section_keys(sections, kind, specs, source)
    _check_required(raw, sections, kind, specs, source)
    name, description = _name_and_description(raw, source)

    if kind == "dimensional":
        parachute_type = _parachute_type(sections["parachute"].get("type"), source, "parachute.type")
        given = {"mach": "mach" in sections["deployment"], "velocity": "velocity_m_s" in sections["deployment"]}
        if given["mach"] == given["velocity"]:
            raise field_error(source, "deployment.mach",
                              "give exactly one of deployment.mach and deployment.velocity_m_s"
                              + (", not both" if given["mach"] else ""))
    else:
        _dimensionless_groups(sections["dimensionless"], source)
        parachute_type = None
        if "parachute_type" in sections["dimensionless"]:
            parachute_type = _parachute_type(sections["dimensionless"]["parachute_type"], source,
                                             "dimensionless.parachute_type")

    values = _parse_fields(sections, specs, source)
    numerics = {s.path.split(".")[1]: v for s, v in
                zip(NUMERICS_FIELDS, _parse_fields(sections, NUMERICS_FIELDS, source).values())}

    inputs = _fill_either_or_defaults(values, kind)
    model_form = parse_model_form_section(raw.get("model_form"), source, parachute_type, kind)
    if "reefing" in raw and raw["reefing"] is None:  # an empty section is no unreefed opening
        raise field_error(source, "reefing", "expected a mapping with stages, got nothing")
    reefing = parse_reefing_section(raw.get("reefing"), source, kind, parachute_type)
    method, n, seed = _sampling(sections["sampling"], source)

    # 'calibration' counts as dispersed here: it is, whenever the calibration has an interval.
    dispersed = [p for p, v in inputs.items() if isinstance(v, Distribution) or v == CALIBRATION]
    correlations = _parse_correlations(raw.get("correlations"), dispersed, source)

    experiment = Experiment(
        name=name.strip(), description=description.strip(), kind=kind, source=str(source),
        inputs=inputs, parachute_type=parachute_type, correlations=correlations,
        method=method, n=n, seed=seed, numerics=numerics, reefing=reefing,
    )
    # the model form first: it may draw C_R / C_D itself, or give the type's own calibration
    experiment = resolve_model_form(experiment, model_form, model_form_path)
    experiment = resolve_calibration(experiment, calibration_path)
    return resolve_data_domain(experiment, comparison_path)


def missing_required(raw: Mapping, sections: Mapping[str, Mapping], kind: str,
                     specs: tuple[FieldSpec, ...]) -> list[tuple[str, str, str]]:
    """Every required field that the file leaves out, as (dotted field, message).

    Parameters
    ----------
    raw : the parsed file.
    sections : its sections (each a mapping; absent ones empty).
    kind : ``"dimensional"`` or ``"dimensionless"``.
    specs : the fields of that kind.

    Returns
    -------
    list of (str, str, str)
        (dotted field, its one-line message, its name in a list of several), in the
        file's order: ``name``, then the sections' fields; an either-or pair of which
        neither is given counts as one missing field.
    """
    required = "missing required field"
    missing = []
    if raw.get("name") is None:
        missing.append(("name", required, "name"))
    if kind == "dimensional" and sections["parachute"].get("type") is None:
        missing.append(("parachute.type", required, "parachute.type"))
    for spec in specs:
        section, key = spec.path.split(".")
        if spec.default is REQUIRED and key not in sections.get(section, {}):
            missing.append((spec.path, required, spec.path))
    if kind == "dimensional":
        section, a, b = "deployment", "mach", "velocity_m_s"
        message = "give exactly one of deployment.mach and deployment.velocity_m_s"
    else:
        section, a, b = "dimensionless", "c_d", "mach"
        message = "give exactly one of c_d and mach (mach with parachute_type reads the C_D table)"
    if a not in sections[section] and b not in sections[section]:
        missing.append((f"{section}.{a}", message, f"{section}.{a} or {section}.{b}"))
    return missing


def _check_required(raw: Mapping, sections: Mapping[str, Mapping], kind: str, specs: tuple[FieldSpec, ...],
                    source: str) -> None:
    """Refuse a file that leaves out required fields, naming all of them in one line."""
    missing = missing_required(raw, sections, kind, specs)
    if len(missing) == 1:
        path, message, _ = missing[0]
        raise field_error(source, path, message)
    if missing:
        names = ", ".join(label for _, _, label in missing)
        raise field_error(source, "", f"missing required fields ({len(missing)}): {names}")


def check_case_count(experiment: Experiment, field: str = "sampling.n") -> Experiment:
    """Refuse n < 1; note a quick study too small for the design load; warn on a Sobol' n
    that is not a power of two.

    Any n >= 1 is sampled: a quick study before a long run is a look at the loads, not a
    design load. Below the cases the design load (:data:`DESIGN_LOAD_STATISTIC`) needs, the
    envelope stage gives none (``design_load_N`` null with its reason) and the statistics
    that exist.

    Parameters
    ----------
    experiment : the experiment, with the n it will be sampled with.
    field : how to name n in a message (``"sampling.n (--n)"`` for an override).

    Returns
    -------
    Experiment
        The same experiment; with a note (logged too) for an n below the design load's
        minimum and for a Sobol' design of an n that is not a power of two.

    Raises
    ------
    InputError
        n is below 1.
    """
    needed = design_load_cases_required()
    power = 1 << (needed - 1).bit_length()  # the smallest power of two that is enough
    n = experiment.n
    if n < 1:
        raise field_error(experiment.source, field, f"expected at least 1 case, got {n}")
    if n < needed:
        note = (f"{field}: {n} cases are a quick study: too few for the design load ({DESIGN_LOAD_STATISTIC}, "
                f"the one-sided 99.865 %/90 % upper tolerance limit by order statistics, needs at least {needed} "
                f"cases, e.g. n = {power}); the envelope gives no design load")
        logger.warning("%s: %s", experiment.source, note)
        experiment = dataclasses.replace(experiment, notes=(*experiment.notes, note))
    if experiment.method == "sobol" and n & (n - 1):
        note = (f"{field}: {n} is not a power of two; a Sobol' design keeps its balance properties "
                f"only for powers of two (e.g. {1 << (n - 1).bit_length()})")
        logger.warning("%s: %s", experiment.source, note)
        experiment = dataclasses.replace(experiment, notes=(*experiment.notes, note))
    return experiment


def _name_and_description(raw: Mapping, source: str) -> tuple[str, str]:
    name = raw.get("name")
    if not isinstance(name, str) or not name.strip():
        raise field_error(source, "name", "missing required field" if name is None else f"expected text, got {name!r}")
    description = raw.get("description", "")
    if description is None:
        description = ""
    if not isinstance(description, str):
        raise field_error(source, "description", f"expected text, got {description!r}")
    return name, description


def _check_section_keys(sections: Mapping[str, Mapping], kind: str, specs: tuple[FieldSpec, ...],
                        source: str) -> None:
    for section in (*SECTIONS[kind], "numerics"):
        allowed = tuple(s.path.split(".")[1] for s in (*specs, *NUMERICS_FIELDS) if s.path.startswith(section + "."))
        if section == "parachute":
            allowed = ("type", *allowed)
        if section == "dimensionless":
            allowed = ("parachute_type", *allowed)
        _check_keys(sections[section], allowed, source, f"{section}.")
    _check_keys(sections["sampling"], SAMPLING_KEYS, source, "sampling.")


def _fill_either_or_defaults(values: dict[str, Any], kind: str) -> dict[str, Any]:
    """The inputs: the defaults of the either-or groups filled in, absent fields left out."""
    if kind == "dimensional":
        if values["parachute.line_length_m"] is ABSENT and not isinstance(values["parachute.d0_m"], Distribution):
            values["parachute.line_length_m"] = default_line_length_m(values["parachute.d0_m"])
    else:
        if values["dimensionless.k_c"] is ABSENT and values["dimensionless.canopy_mass_fraction"] is ABSENT:
            values["dimensionless.canopy_mass_fraction"] = 0.5  # k_c = k_p / 2 [1]
        if values["dimensionless.mach"] is not ABSENT and values["dimensionless.c_d_factor"] is ABSENT:
            values["dimensionless.c_d_factor"] = 1.0
        if values["dimensionless.c_r"] is ABSENT and values["dimensionless.c_r_over_c_d"] is ABSENT:
            values["dimensionless.c_r_over_c_d"] = CALIBRATION
    return {p: v for p, v in values.items() if v is not ABSENT}


def _sampling(sampling: Mapping, source: str) -> tuple[str, int, int]:
    method = sampling.get("method", DEFAULT_METHOD)
    if method not in SAMPLING_METHODS:
        raise field_error(source, "sampling.method",
                          f"unknown sampling method {method!r} (expected one of: {', '.join(SAMPLING_METHODS)})")
    n = parse_integer(sampling.get("n", DEFAULT_N), source, "sampling.n", minimum=1)
    seed = parse_integer(sampling.get("seed", DEFAULT_SEED), source, "sampling.seed", minimum=0)
    return method, n, seed


def _parachute_type(value: Any, source: str, path: str) -> str:
    if value is None:
        raise field_error(source, path, "missing required field")
    if value not in PARACHUTE_TYPES:
        raise field_error(source, path,
                          f"unknown parachute type {value!r} (expected one of: {', '.join(PARACHUTE_TYPES)})")
    return value


def _dimensionless_groups(block: Mapping, source: str) -> None:
    """The either-or rules of the dimensionless block."""
    def given(key: str) -> bool:
        return key in block

    if given("k_c") and given("canopy_mass_fraction"):
        raise field_error(source, "dimensionless.k_c", "give k_c or canopy_mass_fraction, not both")
    if given("c_d") == given("mach"):
        raise field_error(source, "dimensionless.c_d",
                          "give exactly one of c_d and mach (mach with parachute_type reads the C_D table)"
                          + (", not both" if given("c_d") else ""))
    if given("mach") and not given("parachute_type"):
        raise field_error(source, "dimensionless.parachute_type", "missing required field (needed with mach)")
    if given("c_d") and given("c_d_factor"):
        raise field_error(source, "dimensionless.c_d_factor",
                          "applies to the C_D table only: give it with mach, not with c_d")
    if given("c_d") and given("parachute_type"):
        raise field_error(source, "dimensionless.parachute_type", "is used with mach only (c_d is given)")
    if given("c_r") and given("c_r_over_c_d"):
        raise field_error(source, "dimensionless.c_r", "give c_r or c_r_over_c_d, not both")

