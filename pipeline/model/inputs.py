"""Names, defaults and units of the inflation model's inputs and results, and the paper's
constants: the one table that every other module reads.

This module imports neither numba nor the compiled kernel, so that the schema, the
physics, the report and the recording can read it without compiling anything.

All quantities are the dimensionless ones of [1] (see :mod:`pipeline.model.api`).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from pipeline.errors import InputError

# ---------------------------------------------------------------------------------------
# The paper's constants
# ---------------------------------------------------------------------------------------
#: Subsonic disk-gap-band drag coefficient based on S_p = 0.5 S_0 [-]: twice the
#: nominal-area C_D0 = 0.55, the middle of 0.53-0.58 (Maydew et al., AGARD-AG-319), the
#: basis of the paper's Fig. 3.
DGB_SUBSONIC_C_D = 1.1
#: The paper's radial-force coefficient ratio C_R / C_D, fitted to the low-altitude
#: subsonic disk-gap-band data [1].
PAPER_C_R_OVER_C_D = 0.77
#: The paper's canopy mass: half the parachute's, k_c = k_p / 2 [1].
PAPER_CANOPY_MASS_FRACTION = 0.5
#: The paper's apparent-mass coefficients (half the imporous guesses B_x = 1, B_r = 2).
PAPER_B_X = 0.5
PAPER_B_R = 1.0
PAPER_FROUDE = 100.0
#: The paper's inflated shape where it is unknown: R_p = 0.35 D_0 [1].
PAPER_RP_OVER_D0 = 0.35
#: The paper's suspension lines: one constructed diameter long, L_s = D_0 [1].
PAPER_LINE_LENGTH_OVER_D0 = 1.0
#: x0 = (L_s + R_0) / R_p with L_s = D_0 and R_p = 0.35 D_0 (R_0 = D_0 / 2).
PAPER_X0 = (PAPER_LINE_LENGTH_OVER_D0 + 0.5) / PAPER_RP_OVER_D0
PAPER_R0 = 0.25

# ---------------------------------------------------------------------------------------
# Numerics
# ---------------------------------------------------------------------------------------
#: Default tolerances. With rtol = 1e-8 the integration error in t_i* and f_x0 is about
#: 1e-7 relative (tested against an independent DOP853 solution at rtol 1e-12), four
#: orders below the scatter of any test data and below the uncertainty of any coefficient,
#: at about 100 steps a case. atol matters only for the components that start at zero
#: (gamma, dr_c/dt*), whose useful scale is far above 1e-10.
DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 1e-10
#: End of integration when the canopy has not opened [-] (t*); Table 1's largest
#: t_i* is under 300.
DEFAULT_T_MAX = 1.0e4
DEFAULT_MAX_STEPS = 100_000
#: The canopy counts as collapsed when r_c falls to this fraction of its initial value.
DEFAULT_COLLAPSE_FRACTION = 0.5
#: The system counts as stalled when dx_f/dt* falls to this [-]: the ballistic-path
#: assumption of Eq. 10 (dgamma/dt* ~ cos(gamma) / (Fr^2 dx_f/dt*)) fails as the velocity
#: vanishes, and the quasi-steady aerodynamics with it.
DEFAULT_STALL_VELOCITY_RATIO = 1e-3

#: How far a case is integrated, by name. "paper": to full inflation (r_c = 1) or another
#: end, as [1]. "continued", an extension beyond [1]: after full inflation the canopy is
#: held at r_c = 1 (dr_c/dt* = 0) and the forebody, the canopy and the trajectory are
#: integrated on (pipeline.model.kernel.rhs_held) to t* = (1 + post_inflation) t_i*, or
#: to an earlier stall, slack lines or t_max, so that the history runs through and after
#: the line force's peak.
MODES: dict[str, str] = {
    "paper": "stop at full inflation (r_c = 1): the paper's t_i* and f_x0",
    "continued": "after full inflation hold the canopy at r_c = 1 and integrate on to "
                 "t* = (1 + post_inflation) t_i*",
}
#: The default of every model entry point: the mode of a Monte Carlo run (stage simulate)
#: and of its Sobol' design, where the load of a case is the peak of its whole history.
#: The paper's analyses (compare, calibrate, curves) pass PAPER_MODE by name.
DEFAULT_MODE = "continued"
MONTE_CARLO_MODE = DEFAULT_MODE
PAPER_MODE = "paper"
#: Length of the continued mode's held phase, as a multiple of t_i* [-]: as long again
#: as the opening, which every default case needs for its force to pass its peak.
DEFAULT_POST_INFLATION = 1.0

#: Settings of the integrator and of its ends, with their defaults.
NUMERICS_DEFAULTS: dict[str, float | str] = {
    "rtol": DEFAULT_RTOL,
    "atol": DEFAULT_ATOL,
    "t_max": DEFAULT_T_MAX,
    "max_steps": DEFAULT_MAX_STEPS,
    "collapse_fraction": DEFAULT_COLLAPSE_FRACTION,
    "stall_velocity_ratio": DEFAULT_STALL_VELOCITY_RATIO,
    "mode": DEFAULT_MODE,
    "post_inflation": DEFAULT_POST_INFLATION,
}
#: The numerics that an experiment sets per case (columns of cases.parquet).
NUMERICS_INPUTS: tuple[str, ...] = ("rtol", "atol", "t_max")

# ---------------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------------
#: The model's inputs that a case carries (columns of cases.parquet), in the order of
#: :func:`pipeline.model.inflate`, with units.
MODEL_INPUT_UNITS: dict[str, str] = {
    "k_t": "1",
    "k_p": "1",
    "k_c": "1",
    "c_d": "1",
    "c_r": "1",
    "b_x": "1",
    "b_r": "1",
    "froude": "1",
    "x0": "1",
    "r0": "1",
    "gamma0": "rad",
}
MODEL_INPUTS: tuple[str, ...] = tuple(MODEL_INPUT_UNITS)


@dataclass(frozen=True)
class Proportional:
    """A default that is a fixed multiple of another input: ``factor * inputs[of]``."""

    factor: float
    of: str


#: Every input of :func:`pipeline.model.inflate` and its default: a number, a
#: :class:`Proportional` of an input earlier in the table, or None (required).
INPUT_DEFAULTS: dict[str, float | Proportional | None] = {
    "k_t": None,
    "k_p": None,
    "k_c": Proportional(PAPER_CANOPY_MASS_FRACTION, "k_p"),
    "c_d": DGB_SUBSONIC_C_D,
    "c_r": Proportional(PAPER_C_R_OVER_C_D, "c_d"),
    "b_x": PAPER_B_X,
    "b_r": PAPER_B_R,
    "froude": PAPER_FROUDE,
    "x0": PAPER_X0,
    "r0": PAPER_R0,
    "gamma0": 0.0,
    "dxdt0": 1.0,
    "drdt0": 0.0,
}

Value = TypeVar("Value")


def check_known(names: Iterable[str], known: Iterable[str], what: str) -> None:
    """Refuse names that are not inputs: InputError naming the first unknown one, with
    the closest known name (case ignored: ``C_R`` -> ``c_r``).

    Parameters
    ----------
    names : the names given (columns of a batch, keyword arguments).
    known : the names accepted.
    what : what the names are, for the message (e.g. "inflate_batch: column").
    """
    known = list(known)
    unknown = [str(n) for n in names if n not in known]
    if not unknown:
        return
    name = unknown[0]
    lower = {k.lower(): k for k in known}
    close = ([lower[name.lower()]] if name.lower() in lower
             else [lower[c] for c in difflib.get_close_matches(name.lower(), list(lower), n=1)])
    hint = f"; did you mean {close[0]!r}?" if close else f" (expected one of: {', '.join(known)})"
    more = f" (and {len(unknown) - 1} more: {', '.join(unknown[1:])})" if len(unknown) > 1 else ""
    raise InputError(f"{what} {name!r} is not an input of the model{hint}{more}")


def complete_inputs(given: Mapping[str, Value | None]) -> dict[str, Value | float]:
    """Every input of :data:`INPUT_DEFAULTS`: the given value, or its default where it is
    absent or None.

    Works alike on numbers and on arrays (a proportional default is computed element by
    element). Raises KeyError for a missing required input, TypeError for one that is not
    a number (:func:`check_numbers`).
    """
    check_numbers({name: value for name, value in given.items() if name in INPUT_DEFAULTS})
    values: dict[str, Value | float] = {}
    for name, default in INPUT_DEFAULTS.items():
        value = given.get(name)
        if value is None:
            if default is None:
                raise KeyError(f"missing required input {name!r}")
            value = default.factor * values[default.of] if isinstance(default, Proportional) else default
        values[name] = value
    return values


Named = TypeVar("Named", bound=Mapping)


def check_numbers(values: Named) -> Named:
    """``values`` (inputs or settings by name), refusing one that is not a number or an
    array of numbers: a text, a boolean. A programming error, raised at the call with the
    name; a number outside the domain (NaN, negative, ...) is not refused here but gives
    its case the status ``invalid_input``. ``mode`` (a name) and None (a default) pass.

    Raises
    ------
    TypeError
        ``<name>: expected a number, got <type> <value>``.
    """
    for name, value in values.items():
        if value is None or name == "mode":
            continue
        kind = "U" if isinstance(value, (str, bytes, bool)) else np.asarray(value).dtype.kind
        if kind not in "iuf":
            shown = repr(value) if np.ndim(value) == 0 else f"an array of {np.asarray(value).dtype}"
            raise TypeError(f"{name}: expected a number, got {type(value).__name__} {shown}")
    return values


def number_column(name: str, values: object) -> np.ndarray:
    """A column of inputs as float64, refusing one that is not numeric (:func:`check_numbers`)."""
    return np.asarray(check_numbers({name: np.asarray(values)})[name], dtype=float)


# ---------------------------------------------------------------------------------------
# Results and statuses
# ---------------------------------------------------------------------------------------
#: Result columns of :func:`pipeline.model.inflate_batch`, in the kernel's order, with units.
#: fx_max, t_fx_max are the paper's f_x0 (the peak up to full inflation; up to the end for
#: a case that did not inflate); fx_peak, t_fx_peak the peak over the whole history (the
#: same numbers in the paper mode); *_at_inflation the state and f_x at r_c = 1 (NaN
#: unless inflated); continued_status how the continued mode's held phase ended
#: (:data:`CONTINUED_STATUS_MEANINGS`); *_end the end of the history.
RESULT_COLUMNS: dict[str, str] = {
    "t_inflation": "1",
    "fx_max": "1",
    "t_fx_max": "1",
    "fx_peak": "1",
    "t_fx_peak": "1",
    "fx_at_inflation": "1",
    "x_f_at_inflation": "1",
    "velocity_ratio_at_inflation": "1",
    "continued_status": "",
    "t_end": "1",
    "x_f_end": "1",
    "velocity_ratio_end": "1",
    "r_c_end": "1",
    "gamma_end_rad": "rad",
    "fx_end": "1",
    "n_steps": "1",
    "n_rejected": "1",
    "n_rhs": "1",
}
# ---------------------------------------------------------------------------------------
# Reefed openings (docs/reefing.md): up to REEFED_STAGES_MAX reefed stages, then the full
# opening. Stages are numbered 1.. in the order they open; times t* from t* = 0.
# ---------------------------------------------------------------------------------------
REEFED_STAGES_MAX = 3
#: The most bins a band's histogram may have: the kernel counts its n_bins + 3 slots
#: (underflow, bins, overflow, NaN) in uint16 (pipeline.model.kernel.NEAR_COUNT_DTYPE).
BAND_BINS_MAX = 65_000
#: The stages' names, by the kernel's stage code: 0 the full opening, i the reefed stage i.
STAGE_LABELS: tuple[str, ...] = ("full", *(f"reefed_{i}" for i in range(1, REEFED_STAGES_MAX + 1)))
#: The reefed stages' per-case inputs (columns of cases.parquet of a reefed experiment only)
#: with units, and their defaults (no stage): reef_radius_i = R_r / R_p of stage i (NaN: no
#: such stage); disreef_t_star_i its release time t* from t* = 0 (a stage whose release is
#: not after its start, 0 or the previous release, is skipped).
REEFING_INPUT_UNITS: dict[str, str] = {
    **{f"reef_radius_{i}": "1" for i in range(1, REEFED_STAGES_MAX + 1)},
    **{f"disreef_t_star_{i}": "1" for i in range(1, REEFED_STAGES_MAX + 1)},
}
#: The t / t_i axis over the whole case (t_i its time to full inflation).
NORMALIZED_AXIS = "t_normalized"
#: A stage's own t / t_i axis (reefed experiments): (t - the stage's start) / its own
#: inflation time, for a stage label of :data:`STAGE_LABELS`.
STAGE_NORMALIZED_AXIS = "t_normalized_{stage}"


def stage_normalized_axes(reefed_stages: int) -> tuple[str, ...]:
    """The per-stage t / t_i axes of an experiment of ``reefed_stages`` reefed stages, in
    the kernel's order (each reefed stage, then the full stage); none unreefed."""
    if reefed_stages == 0:
        return ()
    labels = (*STAGE_LABELS[1:reefed_stages + 1], STAGE_LABELS[0])
    return tuple(STAGE_NORMALIZED_AXIS.format(stage=label) for label in labels)


def stage_of_axis(axis: str) -> str | None:
    """The stage label of a per-stage t / t_i axis ("t_normalized_reefed_1" -> "reefed_1");
    None for any other axis."""
    prefix = STAGE_NORMALIZED_AXIS.format(stage="")
    label = axis.removeprefix(prefix) if axis.startswith(prefix) else None
    return label if label in STAGE_LABELS else None


REEFING_INPUTS: tuple[str, ...] = tuple(REEFING_INPUT_UNITS)
REEFING_INPUT_DEFAULTS: dict[str, float] = {
    name: (math.nan if name.startswith("reef_radius_") else math.inf) for name in REEFING_INPUTS}
#: How a reefed stage ended (column reefed_{i}_status).
REEFED_STAGE_STATUS_MEANINGS: dict[str, str] = {
    "none": "the case has no such stage",
    "reached": "r_c reached the stage's reefed radius and the line held it until the release",
    "released_before_reached": "the release came before r_c reached the reefed radius",
    "skipped": "the release was not after the stage's start (line cut at line stretch, or failed): "
               "the canopy went straight on to the next stage",
    "not_reached": "the case ended (t_max, a stall, slack lines, a failure) before the stage's release",
}
REEFED_STAGE_STATUS_LABELS: tuple[str, ...] = tuple(REEFED_STAGE_STATUS_MEANINGS)
#: The kernel's results per reefed stage i (reefed experiments only), dimensionless as the
#: other results; their names are these with the prefix reefed_{i}_.
REEFED_STAGE_RESULT_UNITS: dict[str, str] = {
    "status": "",
    "t_start": "1",
    "t_reached": "1",
    "t_disreef": "1",
    "fx_peak": "1",
    "t_fx_peak": "1",
    "velocity_ratio_at_disreef": "1",
    "line_force_peak": "1",
    "t_line_force_peak": "1",
}
#: The full stage's results and the stage of the whole history's peak (reefed only).
FULL_STAGE_RESULT_UNITS: dict[str, str] = {
    "full_t_start": "1",
    "full_fx_peak": "1",
    "full_t_fx_peak": "1",
    "peak_stage": "",
}
REEFED_RESULT_COLUMNS: dict[str, str] = {
    **{f"reefed_{i}_{name}": unit for i in range(1, REEFED_STAGES_MAX + 1)
       for name, unit in REEFED_STAGE_RESULT_UNITS.items()},
    **FULL_STAGE_RESULT_UNITS,
}

#: Result columns that count (integers).
COUNT_COLUMNS: tuple[str, ...] = ("n_steps", "n_rejected", "n_rhs")

#: Columns of a time history, in the kernel's order. phase: 0 during an opening, 1 once
#: the canopy is held at full inflation (the continued mode), 2 while it is held at a
#: reefed stage's radius; stage: the kernel's stage code (0 the full stage, i the reefed
#: stage i, :data:`STAGE_LABELS`), 0 throughout an unreefed case.
HISTORY_COLUMNS = ["t", "x_f", "dxf_dt", "r_c", "drc_dt", "gamma_rad", "f_x", "phase", "stage"]

#: What each status of a case means (the kernel's codes: pipeline.model.api.STATUS_NAMES).
STATUS_MEANINGS: dict[str, str] = {
    "inflated": "r_c reached 1 (full inflation): t_inflation and fx_max are the paper's t_i* and f_x0",
    "collapsed": "r_c fell to the collapse radius (C_R too small to open the canopy)",
    "stalled": "the forebody's velocity fell to the stall ratio before full inflation (Eq. 10 is singular at zero)",
    "not_inflated_by_t_max": "no full inflation by t* = t_max",
    "invalid_input": "an input is NaN or out of its domain (see pipeline.model.api.inflate)",
    "geometry_impossible": "the cone-sphere of Eq. 6 does not exist (x0 - pi r_c / 2 <= r_c)",
    "step_size_underflow": "the step size fell below round-off at the current time",
    "step_limit": "max_steps accepted steps without reaching an end",
    "non_finite_state": "the state or its error estimate became non-finite",
    "slack_lines": "the line force f_x fell to zero before full inflation (the lines would be in "
                   "compression, which the model's inelastic lines cannot carry; seen at low "
                   "Froude numbers and steep trajectories); fx_max is the peak before it",
    "held_phase_failed": "r_c reached 1, but the continued mode's held phase then failed numerically "
                         "(its continued_status: step_limit, step_size_underflow or non_finite_state), "
                         "so the case's peak over its history is not known",
}

#: How the continued mode's held phase ended (column continued_status).
CONTINUED_STATUS_MEANINGS: dict[str, str] = {
    "not_continued": "no held phase: the paper mode, or the opening did not reach full inflation",
    "end_reached": "t* reached (1 + post_inflation) t_i*",
    "stalled": "the forebody's velocity fell to the stall ratio",
    "slack_lines": "the line force f_x fell to zero (the lines would be in compression), or "
                   "was already below zero when the canopy was first held",
    "t_max": "t* reached t_max first",
    "step_limit": "max_steps accepted steps (both phases) without reaching an end",
    "step_size_underflow": "the step size fell below round-off at the current time",
    "non_finite_state": "the state or its error estimate became non-finite",
}

#: Statuses that can end a case before its first step (geometry_impossible can also end
#: one later, when a step cannot stay inside the cone-sphere however small it is).
NOT_INTEGRATED = ("invalid_input", "geometry_impossible")
