"""Plausibility of a case's load: its opening-load factor and its load factor on the payload.

- ``opening_load_factor`` C_x = F / (q0 C_D0 S_0): the peak force over the steady drag of
  the constructed (nominal) area, the handbook's opening-load (shock) factor [1, Ch. 5]
  with the case's own dynamic pressure q0, C_D0 the parachute type's tabulated
  nominal-area drag coefficient at the case's Mach number (the drag table's
  ``cd_nominal`` = ``c_d_table`` x S_p / S_0) and S_0 = pi D_0^2 / 4;
- ``payload_load_factor`` n = F / (m_payload g0), g0 = 9.80665 m/s^2: the deceleration of
  the payload in g (the payload is the forebody).

Each also as ``..._model`` from the model's own peak force (``peak_force_model_N``),
without the model-form factor. A case without the inputs (a dimensionless experiment)
has NaN.

References
----------
.. [1] Knacke, T. W., "Parachute Recovery Systems Design Manual", NWC TP 6575, Naval
       Weapons Center, China Lake, 1992 (Para Publishing, 1992), Ch. 5.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from pipeline.coefficients import nominal_area_drag_coefficient
from pipeline.physics.atmosphere import G0 as G0_M_S2  # standard gravity [m/s^2] (CGPM 1901), its one home

__all__ = ["G0_M_S2", "LOAD_FACTOR_INPUTS", "LOAD_FACTOR_RESULTS", "load_factor_columns"]

#: Case columns the load factors need besides ``dynamic_pressure_Pa``: D_0 [m], the drag
#: table's C_D at the case's Mach number on the table's area basis [-], the payload's mass [kg].
LOAD_FACTOR_INPUTS = ["d0_m", "c_d_table", "forebody_mass_kg"]
#: Results added by :func:`load_factor_columns`, with units.
LOAD_FACTOR_RESULTS = {
    "opening_load_factor": "1",
    "opening_load_factor_model": "1",
    "payload_load_factor": "1",
    "payload_load_factor_model": "1",
}


def _column(cases: Mapping[str, np.ndarray], name: str, n: int) -> np.ndarray:
    return np.asarray(cases[name], dtype=float) if name in cases else np.full(n, np.nan)


def load_factor_columns(cases: Mapping[str, np.ndarray], peak_force_N: np.ndarray,
                        peak_force_model_N: np.ndarray) -> dict[str, np.ndarray]:
    """The columns of :data:`LOAD_FACTOR_RESULTS` of a table of cases.

    Parameters
    ----------
    cases : column name -> one value per case: ``dynamic_pressure_Pa`` [Pa] and
        :data:`LOAD_FACTOR_INPUTS` (``d0_m`` [m], ``c_d_table`` [-], ``forebody_mass_kg``
        [kg]); an absent column gives NaN.
    peak_force_N : the case's peak force with its model-form factor [N].
    peak_force_model_N : the model's own peak force [N].

    Returns
    -------
    dict of str to numpy.ndarray: C_x = F / (q0 C_D0 S_0) [-] and F / (m_payload g0) [-]
    of each force (see the module notes).
    """
    force = np.asarray(peak_force_N, dtype=float)
    model = np.asarray(peak_force_model_N, dtype=float)
    n = force.shape[0]
    s0_m2 = 0.25 * math.pi * _column(cases, "d0_m", n) ** 2
    c_d0 = nominal_area_drag_coefficient(_column(cases, "c_d_table", n))
    drag_N = _column(cases, "dynamic_pressure_Pa", n) * c_d0 * s0_m2
    weight_N = _column(cases, "forebody_mass_kg", n) * G0_M_S2
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"opening_load_factor": force / drag_N, "opening_load_factor_model": model / drag_N,
                "payload_load_factor": force / weight_N, "payload_load_factor_model": model / weight_N}
