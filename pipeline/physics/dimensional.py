"""The model's dimensionless results back in engineering units, case by case.

The inverse of :mod:`pipeline.physics.conditions` for the results of [1]: time [s] =
t* R_p / V_0; force [N] = f_x q_0 S_p; distance [m] = x R_p; velocity [m/s] = u V_0. A
case without R_p, V_0, q_0, S_p (a dimensionless experiment) has NaN dimensional results.
A reefed experiment's per-stage results (docs/reefing.md) convert alike, and the reefing
line's radial force f_r = F_R / (q_0 S_p) to its hoop tension T = f_r q_0 S_p / (2 pi) [N]
(:func:`pipeline.physics.reefing.reefing_line_tension_N`); times stay measured from
t* = 0 (line stretch).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from pipeline.model.inputs import REEFED_STAGES_MAX
from pipeline.physics.reefing import reefing_line_tension_N

if TYPE_CHECKING:  # only in the hints: the sample stage, which imports this, needs no pandas
    import pandas as pd

#: Columns of a case that the conversion reads: R_p [m], V_0 [m/s], q_0 [Pa], S_p [m^2].
DIMENSIONAL_INPUTS = ["rp_m", "velocity_m_s", "dynamic_pressure_Pa", "sp_m2"]

#: Dimensional results added to the model's, with units. peak_force_N is the peak line
#: force of the case over its whole history (the model's fx_peak: in the continued mode
#: it includes the held phase after full inflation; in the paper mode it is f_x0's force);
#: peak_force_inflation_N is always the paper's f_x0 force, the peak up to full inflation.
DIMENSIONAL_RESULTS = {
    "inflation_time_s": "s",
    "peak_force_N": "N",
    "time_of_peak_s": "s",
    "peak_force_inflation_N": "N",
    "time_of_peak_inflation_s": "s",
    "force_at_inflation_N": "N",
    "inflation_distance_m": "m",
    "velocity_at_inflation_m_s": "m/s",
}


#: A reefed stage's dimensional results, with units ({i}: the stage, 1..3), from the
#: kernel's reefed_{i}_* columns (pipeline.model.inputs.REEFED_STAGE_RESULT_UNITS):
#: its peak line force over the stage (start to release, or to the case's end) and its
#: time from line stretch; its inflation time, start to reaching its reefed radius (NaN
#: unless reached); the forebody's speed at its release (NaN unless released); the
#: reefing line's peak hoop tension while held.
REEFED_STAGE_DIMENSIONAL_RESULTS = {
    "reefed_{i}_peak_force_N": "N",
    "reefed_{i}_time_of_peak_s": "s",
    "reefed_{i}_inflation_time_s": "s",
    "reefed_{i}_velocity_at_disreef_m_s": "m/s",
    "reefed_{i}_line_tension_N": "N",
}
#: The full stage's: its peak from the last release to the end (held phase included), its
#: time from line stretch, and its inflation time, the last release to r_c = 1.
FULL_STAGE_DIMENSIONAL_RESULTS = {
    "full_peak_force_N": "N",
    "full_time_of_peak_s": "s",
    "full_inflation_time_s": "s",
}
REEFED_DIMENSIONAL_RESULTS = {
    **{name.format(i=i): unit for i in range(1, REEFED_STAGES_MAX + 1)
       for name, unit in REEFED_STAGE_DIMENSIONAL_RESULTS.items()},
    **FULL_STAGE_DIMENSIONAL_RESULTS,
}


#: Model results that a frame from before the continued mode lacks, and the paper mode's
#: equal column that stands in for each (fx_peak = fx_max there, and the state at full
#: inflation is the end state of an inflated case).
PAPER_MODE_EQUIVALENTS = {
    "fx_peak": "fx_max",
    "t_fx_peak": "t_fx_max",
    "fx_at_inflation": "fx_end",
    "x_f_at_inflation": "x_f_end",
    "velocity_ratio_at_inflation": "velocity_ratio_end",
}


def result_column(results: pd.DataFrame | Mapping[str, np.ndarray], name: str) -> np.ndarray:
    """A model result column as floats; for results without it, its paper-mode
    equivalent (:data:`PAPER_MODE_EQUIVALENTS`), or NaN where they have neither.
    ``results`` is a DataFrame or a mapping of column names to arrays, with ``status``."""
    if name not in results and name in PAPER_MODE_EQUIVALENTS:
        name = PAPER_MODE_EQUIVALENTS[name]
        if name not in results:
            return np.full(len(results["status"]), np.nan)
    return np.asarray(results[name], dtype=float)


def force_scale(cases: pd.DataFrame | Mapping[str, np.ndarray]) -> np.ndarray:
    """q0 S_p [N] of every case: the force of f_x = 1."""
    return (np.asarray(cases["dynamic_pressure_Pa"], dtype=float)
            * np.asarray(cases["sp_m2"], dtype=float))


def dimensional_columns(results: pd.DataFrame | Mapping[str, np.ndarray],
                        cases: pd.DataFrame | Mapping[str, np.ndarray],
                        inflated: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The columns of :data:`DIMENSIONAL_RESULTS`, in its order, from the dimensionless
    results [1] of the cases (each a DataFrame or a mapping of column names to arrays,
    row by row alike): time [s] = t* R_p / V0, force [N] = f_x q0 S_p, distance [m] =
    x_f R_p, velocity [m/s] = u V0; the quantities at full inflation for inflated cases
    only (NaN otherwise). ``inflated`` marks those cases (bool per row), when given;
    otherwise they are those whose ``status`` is "inflated". Then a reefed experiment's
    per-stage columns (:func:`reefed_dimensional_columns`)."""
    rp = np.asarray(cases["rp_m"], dtype=float)
    v0 = np.asarray(cases["velocity_m_s"], dtype=float)
    scale = force_scale(cases)
    if inflated is None:
        inflated = np.asarray(results["status"]) == "inflated"
    return {**_unreefed_columns(results, rp, v0, scale, inflated), **reefed_dimensional_columns(results, cases)}


def _unreefed_columns(results, rp: np.ndarray, v0: np.ndarray, scale: np.ndarray,
                      inflated: np.ndarray) -> dict[str, np.ndarray]:
    return {
        "inflation_time_s": np.asarray(results["t_inflation"]) * rp / v0,
        "peak_force_N": result_column(results, "fx_peak") * scale,
        "time_of_peak_s": result_column(results, "t_fx_peak") * rp / v0,
        "peak_force_inflation_N": np.asarray(results["fx_max"]) * scale,
        "time_of_peak_inflation_s": np.asarray(results["t_fx_max"]) * rp / v0,
        "force_at_inflation_N": np.where(
            inflated, result_column(results, "fx_at_inflation") * scale, np.nan),
        "inflation_distance_m": np.where(
            inflated, result_column(results, "x_f_at_inflation") * rp, np.nan),
        "velocity_at_inflation_m_s": np.where(
            inflated, result_column(results, "velocity_ratio_at_inflation") * v0, np.nan),
    }


def reefed_dimensional_columns(results: pd.DataFrame | Mapping[str, np.ndarray],
                               cases: pd.DataFrame | Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The columns of :data:`REEFED_DIMENSIONAL_RESULTS` that the results have the kernel's
    columns for (none for an unreefed experiment's): a stage i's where ``reefed_{i}_fx_peak``
    is there, the full stage's where ``full_fx_peak`` is.

    Time [s] = t* R_p / V0 (from line stretch, t* = 0), force [N] = f_x q0 S_p, velocity
    [m/s] = u V0, and the line's hoop tension [N] = f_r q0 S_p / (2 pi) of its peak radial
    force ``reefed_{i}_line_force_peak``; an inflation time is the difference of two t*:
    ``reefed_{i}_t_reached - reefed_{i}_t_start``, ``t_inflation - full_t_start``.

    Parameters
    ----------
    results : the model's results, with the kernel's reefed columns
        (:data:`pipeline.model.inputs.REEFED_RESULT_COLUMNS`) where present.
    cases : the cases, row by row alike, with ``rp_m`` [m], ``velocity_m_s`` [m/s],
        ``dynamic_pressure_Pa`` [Pa], ``sp_m2`` [m^2].
    """
    if "full_fx_peak" not in results and not any(f"reefed_{i}_fx_peak" in results
                                                  for i in range(1, REEFED_STAGES_MAX + 1)):
        return {}
    rp = np.asarray(cases["rp_m"], dtype=float)
    v0 = np.asarray(cases["velocity_m_s"], dtype=float)
    q0 = np.asarray(cases["dynamic_pressure_Pa"], dtype=float)
    sp = np.asarray(cases["sp_m2"], dtype=float)
    seconds = rp / v0

    def column(name: str) -> np.ndarray:
        return np.asarray(results[name], dtype=float)

    out: dict[str, np.ndarray] = {}
    for i in range(1, REEFED_STAGES_MAX + 1):
        stage = f"reefed_{i}_"
        if stage + "fx_peak" not in results:
            continue
        out[stage + "peak_force_N"] = column(stage + "fx_peak") * q0 * sp
        out[stage + "time_of_peak_s"] = column(stage + "t_fx_peak") * seconds
        out[stage + "inflation_time_s"] = (column(stage + "t_reached") - column(stage + "t_start")) * seconds
        out[stage + "velocity_at_disreef_m_s"] = column(stage + "velocity_ratio_at_disreef") * v0
        out[stage + "line_tension_N"] = reefing_line_tension_N(column(stage + "line_force_peak"), q0, sp)
    if "full_fx_peak" in results:
        out["full_peak_force_N"] = column("full_fx_peak") * q0 * sp
        out["full_time_of_peak_s"] = column("full_t_fx_peak") * seconds
        out["full_inflation_time_s"] = (column("t_inflation") - column("full_t_start")) * seconds
    return out


def dimensional_results(results: pd.DataFrame, cases: pd.DataFrame) -> pd.DataFrame:
    """Add inflation time [s], peak force [N] and its time [s] (over the whole history, and
    up to full inflation), the force at full inflation [N], inflation distance [m] and
    velocity at full inflation [m/s] to the dimensionless results [1].

    Parameters
    ----------
    results : the model's results (pipeline.model.inflate_batch), row by row with
        ``cases``.
    cases : the cases, with the columns of :data:`DIMENSIONAL_INPUTS`.

    Returns
    -------
    A copy of ``results`` with the columns of :data:`DIMENSIONAL_RESULTS`
    (:func:`dimensional_columns`).
    """
    out = results.copy()
    for name, values in dimensional_columns(results, cases).items():
        out[name] = values
    return out
