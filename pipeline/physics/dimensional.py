"""The model's dimensionless results back in engineering units, case by case.

The inverse of :mod:`pipeline.physics.conditions` for the results of [1]: time [s] =
t* R_p / V_0; force [N] = f_x q_0 S_p; distance [m] = x R_p; velocity [m/s] = u V_0. A
case without R_p, V_0, q_0, S_p (a dimensionless experiment) has NaN dimensional results.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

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
    otherwise they are those whose ``status`` is "inflated"."""
    rp = np.asarray(cases["rp_m"], dtype=float)
    v0 = np.asarray(cases["velocity_m_s"], dtype=float)
    scale = force_scale(cases)
    if inflated is None:
        inflated = np.asarray(results["status"]) == "inflated"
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
