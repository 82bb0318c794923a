"""The ``reefing`` section of an experiment: reefed stages, their sampling into the
kernel's per-case inputs, and the staged drag-area cross-check's parameters.

An experiment (dimensional only: a disreef time in seconds needs R_p and V_0) may give

.. code-block:: yaml

    reefing:
      time_origin: line_stretch          # the only value: t* = 0 of the model [1]
      stages:                            # 1 to 3 reefed stages, then the full opening
        - drag_area_ratio: 0.06          # (C_D S)_r / (C_D S)_0 in (0, 1), or
          # reefing_ratio: 0.1           # tau_r = D_r / D_0, by the type's cited curve
          disreef_time_s: 10.0           # [s] from line stretch, > 0
          skip_probability: 0.0          # [0, 1): the stage's line cut at line stretch
      cross_check:                       # optional: the staged drag-area model [2]
        fill_constants: [8.0, 8.0, 8.0]  # one per stage: the reefed ones, then full
        opening_exponents: [2.0, 1.0, 1.0]
        overinflation: [1.1, 1.1, 1.0]
        overinflation_ramp_s: [0.5, 0.5, 0.0]
        velocity_exponent: 1.0

Each ratio and disreef time is a number or a dispersion, as any field of the file
(:mod:`pipeline.experiments.distributions`, ``reference:`` kept). Checked over the
dispersions' whole supports: each drag-area ratio in (0, 1) (a reefing ratio through
:func:`pipeline.physics.reefing.drag_area_ratio`, refused for a type without a cited
curve), every stage's above the previous stage's, every disreef time after the previous
stage's. Errors name the file and the field, ``reefing.stages[i].<field>`` with i the
list's index from 0 (the stage number is i + 1).

Per case (:func:`reefing_columns`): each stage's drag-area ratio gives its reefed radius
r_r = sqrt(ratio) (:func:`pipeline.physics.reefing.reefed_radius`, kappa = 1, the
model's one C_D at every radius, docs/reefing.md s. 1) and its disreef time
t* = t V_0 / R_p; a stage drawn skipped (probability ``skip_probability``) gets the
previous stage's disreef t* (0 for stage 1), which the kernel reads as skipped.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Ray, E. S., "Reefing Line Tension in CPAS Main Parachute Clusters", 2013,
       NTRS 20130011075; the parameter set of NASA's Orion chute model (``cml``,
       ``models/fhw/effectors/chute``): :mod:`pipeline.handbook.staged_drag_area`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.experiments.distributions import Distribution
from pipeline.experiments.fields import FieldSpec, field_error, parse_number, parse_value
from pipeline.model.inputs import REEFED_STAGES_MAX, REEFING_INPUT_DEFAULTS
from pipeline.physics.reefing import drag_area_ratio, reefed_radius

#: A number or a dispersion: what an experiment's field holds once parsed.
Field = float | Distribution

SECTION = "reefing"
#: Where stage times are measured from: line stretch, the model's t* = 0 (docs/reefing.md:
#: the first, skirt-filling phase is not modelled and takes no time in t*).
TIME_ORIGINS = ("line_stretch",)
REEFING_KEYS = ("time_origin", "stages", "cross_check")
STAGE_KEYS = ("drag_area_ratio", "reefing_ratio", "disreef_time_s", "skip_probability")
CROSS_CHECK_LISTS = ("fill_constants", "opening_exponents", "overinflation", "overinflation_ramp_s")
CROSS_CHECK_KEYS = (*CROSS_CHECK_LISTS, "velocity_exponent")
#: Each list of the cross-check, its lower bound and whether the bound is open (the ranges
#: of pipeline.handbook.staged_drag_area.DragAreaStage).
_CROSS_CHECK_BOUNDS = {"fill_constants": (0.0, False), "opening_exponents": (0.0, True),
                       "overinflation": (1.0, False), "overinflation_ramp_s": (0.0, False)}

#: The room t_max must leave after the last disreef, in t*: an unreefed opening's whole
#: inflation (the paper's Table 1 has every t_i* under 300; a full stage opening from a
#: reefed radius takes less) and the continued mode's held phase as long again
#: (params.yaml simulate.post_inflation: 1).
FULL_OPENING_ALLOWANCE_T_STAR = 600.0

#: Per-case columns of a stage besides the kernel's inputs (reports only): {i} the stage.
STAGE_COLUMN_UNITS = {"reefed_{i}_drag_area_ratio": "1", "reefed_{i}_reefing_ratio": "1",
                      "reefed_{i}_disreef_time_s": "s", "reefed_{i}_skipped": "1"}


@dataclass(frozen=True)
class ReefedStageSpec:
    """One reefed stage as the file gives it: exactly one of ``drag_area_ratio``
    (C_D S)_r / (C_D S)_0 [-] and ``reefing_ratio`` tau_r = D_r / D_0 [-] (the other
    None), ``disreef_time_s`` [s] from line stretch, ``skip_probability`` [-]."""

    drag_area_ratio: Field | None
    reefing_ratio: Field | None
    disreef_time_s: Field
    skip_probability: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The stage as written (dispersions normalised, their references kept)."""
        out = {key: _plain(getattr(self, key)) for key in ("drag_area_ratio", "reefing_ratio")
               if getattr(self, key) is not None}
        return {**out, "disreef_time_s": _plain(self.disreef_time_s), "skip_probability": self.skip_probability}


@dataclass(frozen=True)
class StagedDragAreaSpec:
    """The staged drag-area model's parameters (:mod:`pipeline.handbook.staged_drag_area`),
    one entry per stage (the reefed ones, then the full opening): fill constants n [-],
    opening exponents alpha [-], overinflation factors C_k [-], their ramp-down times
    t_k [s]; and the fill time's velocity exponent e [-]."""

    fill_constants: tuple[float, ...]
    opening_exponents: tuple[float, ...]
    overinflation: tuple[float, ...]
    overinflation_ramp_s: tuple[float, ...]
    velocity_exponent: float = 1.0

    def to_dict(self) -> dict[str, Any]:
        return {key: list(getattr(self, key)) for key in CROSS_CHECK_LISTS} | {
            "velocity_exponent": self.velocity_exponent}


@dataclass(frozen=True, kw_only=True)
class ReefingSpec:
    """The validated ``reefing`` section: where times start, the reefed stages in the order
    they open, and the cross-check's parameters (None when not given)."""

    time_origin: str = "line_stretch"
    stages: tuple[ReefedStageSpec, ...]
    cross_check: StagedDragAreaSpec | None = None

    def to_dict(self) -> dict[str, Any]:
        """The section as plain JSON data, as written in the experiment record."""
        return {"time_origin": self.time_origin, "stages": [s.to_dict() for s in self.stages],
                "cross_check": None if self.cross_check is None else self.cross_check.to_dict()}

    def dispersions(self) -> dict[str, dict[str, Any]]:
        """The section's dispersions as the record's flat ``dispersions`` lists the others:
        dotted path (``reefing.stages[i].<field>``) -> the distribution and its column in
        cases.parquet (so the envelope's rank correlations and the report's inputs table
        take them in)."""
        out = {}
        for i, stage in enumerate(self.stages):
            specs = stage_field_specs(i)
            for key in (ratio_field(stage), "disreef_time_s"):
                value = getattr(stage, key)
                if isinstance(value, Distribution):
                    out[specs[key].path] = {**value.to_dict(), "column": specs[key].column}
        return out


def _plain(value: Field) -> Any:
    return value.to_dict() if isinstance(value, Distribution) else value


def _support(value: Field) -> tuple[float, float]:
    return value.support() if isinstance(value, Distribution) else (float(value), float(value))


def stage_field_specs(index: int) -> dict[str, FieldSpec]:
    """The :class:`FieldSpec` of each field of stage ``index`` (0-based, the file's list):
    path ``reefing.stages[index].<field>``, column ``reefed_<index + 1>_<field>``."""
    path, n = f"{SECTION}.stages[{index}]", index + 1
    return {
        "drag_area_ratio": FieldSpec(f"{path}.drag_area_ratio", f"reefed_{n}_drag_area_ratio", "1", None,
                                     0.0, 1.0, low_open=True, high_open=True,
                                     doc="(C_D S)_r / (C_D S)_0 of the reefed stage"),
        "reefing_ratio": FieldSpec(f"{path}.reefing_ratio", f"reefed_{n}_reefing_ratio", "1", None,
                                   0.0, 1.0, low_open=True, doc="tau_r = D_r / D_0"),
        "disreef_time_s": FieldSpec(f"{path}.disreef_time_s", f"reefed_{n}_disreef_time_s", "s", None,
                                    0.0, math.inf, low_open=True, doc="disreef time from line stretch"),
        "skip_probability": FieldSpec(f"{path}.skip_probability", f"reefed_{n}_skip_probability", "1", 0.0,
                                      0.0, 1.0, high_open=True, dispersible=False,
                                      doc="probability that the stage is skipped"),
    }


def _mapping(value: Any, source: str, path: str, allowed: tuple[str, ...]) -> Mapping:
    if not isinstance(value, Mapping):
        raise field_error(source, path, f"expected a mapping of fields, got {value!r}")
    for key in value:
        if not isinstance(key, str) or key not in allowed:
            raise field_error(source, f"{path}.{key}", f"unknown field (expected one of: {', '.join(allowed)})")
    return value


def parse_reefing_section(raw: Any, source: str, kind: str, parachute_type: str | None) -> ReefingSpec | None:
    """The ``reefing`` section, validated, or None when the file has none.

    Parameters
    ----------
    raw : the section as parsed (None when absent).
    source : the file, named in messages.
    kind : ``"dimensional"`` or ``"dimensionless"`` (refused: no seconds without R_p, V_0).
    parachute_type : the experiment's type, for a stage that gives a reefing ratio.

    Raises
    ------
    InputError
        One line ``<source>: reefing.<field>: <what was expected>``.
    """
    if raw is None:
        return None
    if kind != "dimensional":
        raise field_error(source, SECTION, "a reefed opening needs a dimensional experiment (parachute, "
                                           "forebody, deployment): its disreef times in seconds need R_p and V_0")
    section = _mapping(raw, source, SECTION, REEFING_KEYS)
    origin = section.get("time_origin", TIME_ORIGINS[0])
    if origin not in TIME_ORIGINS:
        raise field_error(source, f"{SECTION}.time_origin", f"expected {TIME_ORIGINS[0]!r} (the model's t* = 0; "
                                                            f"the only origin), got {origin!r}")
    entries = section.get("stages")
    if not isinstance(entries, list) or not 1 <= len(entries) <= REEFED_STAGES_MAX:
        raise field_error(source, f"{SECTION}.stages", f"expected a list of 1 to {REEFED_STAGES_MAX} reefed stages, "
                                                       f"got {entries!r}")
    stages = tuple(_parse_stage(entry, i, source) for i, entry in enumerate(entries))
    _check_order(stages, source, parachute_type)
    cross = section.get("cross_check")
    cross_check = None if cross is None else _parse_cross_check(cross, len(stages) + 1, source)
    return ReefingSpec(time_origin=origin, stages=stages, cross_check=cross_check)


def _parse_stage(entry: Any, index: int, source: str) -> ReefedStageSpec:
    path = f"{SECTION}.stages[{index}]"
    entry = _mapping(entry, source, path, STAGE_KEYS)
    specs = stage_field_specs(index)
    given = [key for key in ("drag_area_ratio", "reefing_ratio") if key in entry]
    if len(given) != 1:
        raise field_error(source, f"{path}.drag_area_ratio",
                          "give exactly one of drag_area_ratio and reefing_ratio" + (", not both" if given else ""))
    if "disreef_time_s" not in entry:
        raise field_error(source, f"{path}.disreef_time_s", "missing required field (seconds from line stretch)")
    values = {key: parse_value(entry[key], specs[key], source) for key in (*given, "disreef_time_s")}
    skip = parse_number(entry.get("skip_probability", 0.0), specs["skip_probability"], source)
    return ReefedStageSpec(values.get("drag_area_ratio"), values.get("reefing_ratio"),
                           values["disreef_time_s"], skip)


def ratio_field(stage: ReefedStageSpec) -> str:
    """The name of the ratio a stage gives: ``drag_area_ratio`` or ``reefing_ratio``."""
    return "drag_area_ratio" if stage.drag_area_ratio is not None else "reefing_ratio"


def stage_drag_area_ratio(stage: ReefedStageSpec, values: np.ndarray | float,
                          parachute_type: str | None) -> np.ndarray:
    """The drag-area ratio (C_D S)_r / (C_D S)_0 [-] of a stage's ratio values: themselves,
    or the type's curve of a reefing ratio (:func:`pipeline.physics.reefing.drag_area_ratio`)."""
    if stage.drag_area_ratio is not None:
        return np.asarray(values, dtype=float)
    return drag_area_ratio(str(parachute_type), values)


def _check_order(stages: Sequence[ReefedStageSpec], source: str, parachute_type: str | None) -> None:
    """Ratios in (0, 1) and increasing, disreef times increasing, over the whole supports."""
    previous_ratio = previous_time = None
    for i, stage in enumerate(stages):
        key = ratio_field(stage)
        path = f"{SECTION}.stages[{i}]"
        try:
            low, high = stage_drag_area_ratio(stage, np.array(_support(getattr(stage, key))), parachute_type)
        except InputError as exc:  # the type has no curve, or tau_r leaves it
            raise field_error(source, f"{path}.{key}",
                              f"{exc} (the field drag_area_ratio works for every type)") from None
        if not high < 1.0:
            raise field_error(source, f"{path}.{key}", f"reaches a drag-area ratio of {high:g} (the full "
                                                               "canopy's): a reefed stage needs one below 1")
        if previous_ratio is not None and not low > previous_ratio:
            raise field_error(source, f"{path}.{key}",
                              f"the drag-area ratio must increase from stage to stage over the whole supports: its "
                              f"lowest, {low:g}, is not above stage {i}'s highest, {previous_ratio:g}")
        t_low, t_high = _support(stage.disreef_time_s)
        if previous_time is not None and not t_low > previous_time:
            raise field_error(source, f"{path}.disreef_time_s",
                              f"the disreef times must increase from stage to stage over the whole supports: its "
                              f"earliest, {t_low:g} s, is not after stage {i}'s latest, {previous_time:g} s")
        previous_ratio, previous_time = high, t_high


def _finite(value: Any) -> float | None:
    """A finite number as a float, or None (text, a boolean, NaN, inf, an integer beyond floats)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        out = float(value)
    except OverflowError:
        return None
    return out if math.isfinite(out) else None


def _parse_cross_check(raw: Any, n_stages: int, source: str) -> StagedDragAreaSpec:
    path = f"{SECTION}.cross_check"
    raw = _mapping(raw, source, path, CROSS_CHECK_KEYS)
    lists = {}
    for key in CROSS_CHECK_LISTS:
        where = f"{path}.{key}"
        values = raw.get(key)
        if not isinstance(values, list) or len(values) != n_stages:
            raise field_error(source, where, f"expected a list of {n_stages} numbers (one per stage: the reefed "
                                             f"ones, then the full opening), got {values!r}")
        bound, open_ = _CROSS_CHECK_BOUNDS[key]
        for j, value in enumerate(values):
            value = _finite(value)
            if value is None or not (value > bound if open_ else value >= bound):
                raise field_error(source, f"{where}[{j}]", f"expected a finite number {'>' if open_ else '>='} "
                                                           f"{bound:g}, got {value!r}")
        lists[key] = tuple(_finite(v) for v in values)
    exponent = raw.get("velocity_exponent", 1.0)
    if _finite(exponent) is None or exponent < 0:
        raise field_error(source, f"{path}.velocity_exponent", f"expected a finite number >= 0, got {exponent!r}")
    return StagedDragAreaSpec(**lists, velocity_exponent=float(exponent))


# ---------------------------------------------------------------------------------------
# Sampling
# ---------------------------------------------------------------------------------------
#: Mixed with the experiment's seed into the reefing design's (:func:`reefing_seed`).
REEFING_STREAM = 0x2EEF


def reefing_seed(seed: int) -> int:
    """The seed of a reefed experiment's second design (the stages' draws):
    ``numpy.random.SeedSequence([seed, REEFING_STREAM])``'s first 32-bit word, a stream
    apart from the experiment's own."""
    return int(np.random.SeedSequence([seed, REEFING_STREAM]).generate_state(1)[0])


def design_fields(spec: ReefingSpec | None) -> list[tuple[int, str]]:
    """The reefing section's dimensions of the design, in order: (stage index, field) for
    each dispersed ratio and disreef time, and (stage index, ``skip_probability``) for each
    stage that may be skipped; stage by stage."""
    out: list[tuple[int, str]] = []
    for i, stage in enumerate(spec.stages if spec is not None else ()):
        out += [(i, key) for key in (ratio_field(stage), "disreef_time_s")
                if isinstance(getattr(stage, key), Distribution)]
        if stage.skip_probability > 0.0:
            out.append((i, "skip_probability"))
    return out


def reefing_columns(spec: ReefingSpec, u: np.ndarray, parachute_type: str | None) -> dict[str, np.ndarray]:
    """A block's sampled stage columns, from the reefing design's uniforms.

    Parameters
    ----------
    spec : the reefing section.
    u : uniforms in [0, 1), shape (rows, len(design_fields(spec))) [-].
    parachute_type : the experiment's type (the reefing ratio's curve).

    Returns
    -------
    dict: per stage i = 1..: ``reefed_{i}_drag_area_ratio`` [-], ``reefed_{i}_reefing_ratio``
    [-] (stages that give it), ``reefed_{i}_disreef_time_s`` [s] as drawn, ``reefed_{i}_skipped``
    (bool: u < skip_probability).
    """
    rows = u.shape[0]
    design = {key: u[:, j] for j, key in enumerate(design_fields(spec))}
    columns: dict[str, np.ndarray] = {}
    for i, stage in enumerate(spec.stages):
        n = i + 1
        key = ratio_field(stage)
        values = {}
        for name in (key, "disreef_time_s"):
            value = getattr(stage, name)
            values[name] = value.ppf(design[(i, name)]) if isinstance(value, Distribution) else np.full(rows, value)
        columns[f"reefed_{n}_drag_area_ratio"] = stage_drag_area_ratio(stage, values[key], parachute_type)
        if key == "reefing_ratio":
            columns[f"reefed_{n}_reefing_ratio"] = values[key]
        columns[f"reefed_{n}_disreef_time_s"] = values["disreef_time_s"]
        skip = design.get((i, "skip_probability"))
        columns[f"reefed_{n}_skipped"] = np.zeros(rows, bool) if skip is None else skip < stage.skip_probability
    return columns


def kernel_reefing_inputs(columns: Mapping[str, np.ndarray], n_stages: int) -> dict[str, np.ndarray]:
    """The kernel's per-case reefing inputs (:data:`pipeline.model.inputs.REEFING_INPUTS`)
    of a block of complete cases (with ``rp_m`` [m], ``velocity_m_s`` [m/s] and the stage
    columns of :func:`reefing_columns`).

    ``reef_radius_i`` = sqrt(drag-area ratio) (kappa = 1); ``disreef_t_star_i`` =
    t V_0 / R_p, or for a skipped stage the previous stage's (0 for stage 1); stages
    beyond ``n_stages`` take :data:`pipeline.model.inputs.REEFING_INPUT_DEFAULTS`.
    """
    rows = len(columns["rp_m"])
    scale = np.asarray(columns["velocity_m_s"], dtype=float) / np.asarray(columns["rp_m"], dtype=float)
    radius, release = {}, {}
    previous = np.zeros(rows)
    for n in range(1, REEFED_STAGES_MAX + 1):
        if n > n_stages:
            radius[f"reef_radius_{n}"] = np.full(rows, REEFING_INPUT_DEFAULTS[f"reef_radius_{n}"])
            release[f"disreef_t_star_{n}"] = np.full(rows, REEFING_INPUT_DEFAULTS[f"disreef_t_star_{n}"])
            continue
        radius[f"reef_radius_{n}"] = reefed_radius(columns[f"reefed_{n}_drag_area_ratio"])
        t_star = np.asarray(columns[f"reefed_{n}_disreef_time_s"], dtype=float) * scale
        previous = np.where(np.asarray(columns[f"reefed_{n}_skipped"], dtype=bool), previous, t_star)
        release[f"disreef_t_star_{n}"] = previous
    return radius | release


def check_room_for_full_opening(spec: ReefingSpec, columns: Mapping[str, np.ndarray], t_max: float,
                                source: str) -> None:
    """Refuse cases whose latest possible last disreef, in t*, plus
    :data:`FULL_OPENING_ALLOWANCE_T_STAR` exceeds ``t_max``: the last stage's disreef
    time at the top of its support [s] times the case's V_0 / R_p [1/s].

    Raises
    ------
    InputError
        ``<source>: numerics.t_max: ...`` naming both numbers and the fix.
    """
    latest_s = _support(spec.stages[-1].disreef_time_s)[1]
    scale = np.asarray(columns["velocity_m_s"], dtype=float) / np.asarray(columns["rp_m"], dtype=float)
    needed = latest_s * scale + FULL_OPENING_ALLOWANCE_T_STAR
    worst = int(np.argmax(needed)) if needed.size else 0
    if needed.size and not needed[worst] <= t_max:
        case_id = int(columns["case_id"][worst]) if "case_id" in columns else worst
        last = f"reefing.stages[{len(spec.stages) - 1}].disreef_time_s"
        raise field_error(source, "numerics.t_max",
                          f"{t_max:g} leaves no room for the full opening: the last disreef ({last}, up to "
                          f"{latest_s:g} s) comes at t* up to {needed[worst] - FULL_OPENING_ALLOWANCE_T_STAR:.6g} "
                          f"(case_id {case_id}), which with the full opening's allowance of "
                          f"{FULL_OPENING_ALLOWANCE_T_STAR:g} needs t_max >= {needed[worst]:.6g}; raise "
                          "numerics.t_max or make the disreef earlier")
