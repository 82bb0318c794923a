"""Knacke's handbook estimate of the opening force: F = C_x X_1 q C_D S [1, Sec. 5].

The estimate is a cross-check of the model, not its answer: it knows nothing of the
inflation dynamics beyond two handbook numbers per parachute type.

- ``C_x`` is the opening-force coefficient of an infinite-mass opening (the peak force
  over the steady drag when the speed does not fall during the fill);
- ``X_1`` is the force-reduction factor of a finite mass, read against the mass ratio
  R_m = rho (C_D S)^(3/2) / m [1, Sec. 5]: a small R_m (a heavy payload under a small
  canopy, or thin air) is the infinite-mass opening, X_1 -> 1.

X_1 is computed here, not read off a chart, by Pflanz's integration [1, Sec. 5], [2]:
a horizontal opening without gravity, the drag area growing from zero as
C_D S (t / t_f)^j over the fill time t_f = n D_0 / V_0 (n the fill constant), the
system's mass m. Then m dv/dt = -1/2 rho v^2 C_D S (t / t_f)^j integrates to

    V_0 / v = 1 + tau^(j+1) / (A (j + 1)),   tau = t / t_f,
    A = 2 m / (rho C_D S V_0 t_f)            (Pflanz's ballistic parameter),

and the force over q_0 C_D S is tau^j (v / V_0)^2, whose largest value over the fill is

    X_1 = tau*^j ((j + 2) / (2 j + 2))^2,   tau*^(j+1) = j A (j + 1) / (j + 2),  if tau* < 1,
    X_1 = (1 + 1 / (A (j + 1)))^-2                                          otherwise.

With C_D S = C_D0 pi D_0^2 / 4 the ballistic parameter is A = sqrt(pi C_D0) / (n R_m):
X_1 is a function of the mass ratio for a given fill constant and growth law.

Every per-type number of :data:`HANDBOOK_TYPES` is an assumption (its ``basis`` says so):
typical handbook values, not checked here against the original tables.

References
----------
.. [1] Knacke, T. W., "Parachute Recovery Systems Design Manual", NWC TP 6575, Naval
       Weapons Center, China Lake, 1992, Sec. 5 (opening forces: the C_x X_1 method,
       the mass ratio, Pflanz's method).
.. [2] Ewing, E. G., Bixby, H. W. and Knacke, T. W., "Recovery Systems Design Guide",
       AFFDL-TR-78-151, Air Force Flight Dynamics Laboratory, 1978 (opening-force
       methods).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputError

__all__ = [
    "HANDBOOK_TYPES",
    "HandbookType",
    "ballistic_parameter",
    "force_reduction_factor",
    "handbook_opening_force",
    "knacke_estimate",
    "mass_ratio",
]


@dataclass(frozen=True)
class HandbookType:
    """The handbook's numbers of one parachute type.

    ``c_x`` the infinite-mass opening-force coefficient [-], ``fill_constant`` n = t_f V_0 / D_0
    [-], ``growth_exponent`` j of the drag area's growth (t / t_f)^j [-], ``basis`` where the
    numbers come from (an assumption, said so).
    """

    c_x: float
    fill_constant: float
    growth_exponent: float
    basis: str


_ASSUMED = ("assumption: typical handbook value of C_x for an infinite-mass opening of this type and a "
            "typical fill constant, not checked here against the tables of Knacke (1992); drag area "
            "growing linearly in time (j = 1)")

#: Parachute type -> its handbook numbers (all assumptions: see each ``basis``).
HANDBOOK_TYPES: dict[str, HandbookType] = {
    "disk_gap_band": HandbookType(1.3, 10.0, 1.0, _ASSUMED),
    "ringsail": HandbookType(1.1, 7.0, 1.0, _ASSUMED),
    "hemisflo": HandbookType(1.1, 12.0, 1.0, _ASSUMED),
    "hyperflo": HandbookType(1.1, 12.0, 1.0, _ASSUMED),
    "parasonic": HandbookType(1.1, 12.0, 1.0, _ASSUMED),
    "extended_skirt": HandbookType(1.4, 10.0, 1.0, _ASSUMED),
}


def mass_ratio(density_kg_m3, drag_area_m2, mass_kg) -> np.ndarray:
    """The mass ratio R_m = rho (C_D S)^(3/2) / m [1, Sec. 5].

    Parameters
    ----------
    density_kg_m3 : array_like
        Air density at the opening [kg/m^3].
    drag_area_m2 : array_like
        Drag area C_D S of the open canopy [m^2].
    mass_kg : array_like
        Mass decelerated by the parachute [kg].

    Returns
    -------
    numpy.ndarray
        R_m [-].
    """
    return np.asarray(density_kg_m3, dtype=float) * np.asarray(drag_area_m2, dtype=float) ** 1.5 / np.asarray(
        mass_kg, dtype=float)


def ballistic_parameter(mass_ratio_value, c_d0, fill_constant) -> np.ndarray:
    """Pflanz's ballistic parameter A = 2 m / (rho C_D S V_0 t_f) from the mass ratio.

    Parameters
    ----------
    mass_ratio_value : array_like
        R_m = rho (C_D S)^(3/2) / m [-].
    c_d0 : array_like
        Drag coefficient on the constructed area S_0 = pi D_0^2 / 4 [-].
    fill_constant : array_like
        n = t_f V_0 / D_0 [-].

    Returns
    -------
    numpy.ndarray
        A = sqrt(pi C_D0) / (n R_m) [-] (see the module notes).
    """
    return np.sqrt(math.pi * np.asarray(c_d0, dtype=float)) / (
        np.asarray(fill_constant, dtype=float) * np.asarray(mass_ratio_value, dtype=float))


def force_reduction_factor(ballistic_parameter_value, growth_exponent: float = 1.0) -> np.ndarray:
    """The force-reduction factor X_1: the largest force over the fill over q_0 C_D S.

    Parameters
    ----------
    ballistic_parameter_value : array_like
        Pflanz's A = 2 m / (rho C_D S V_0 t_f) [-], positive.
    growth_exponent : float
        j of the drag area's growth C_D S (t / t_f)^j [-], positive.

    Returns
    -------
    numpy.ndarray
        X_1 in (0, 1] [-] (the closed form of the module notes); 1 in the limit A -> inf.

    Raises
    ------
    InputError
        A non-positive A or j.
    """
    a = np.asarray(ballistic_parameter_value, dtype=float)
    j = float(growth_exponent)
    if j <= 0 or np.any(~(a > 0)):
        raise InputError(f"force_reduction_factor: the ballistic parameter A and the growth exponent j must be "
                         f"positive (j = {j:g}, smallest A = {np.nanmin(a) if a.size else float('nan'):g})")
    tau_peak = (j * a * (j + 1.0) / (j + 2.0)) ** (1.0 / (j + 1.0))
    inside = tau_peak ** j * ((j + 2.0) / (2.0 * j + 2.0)) ** 2
    at_end = (1.0 + 1.0 / (a * (j + 1.0))) ** -2
    return np.where(tau_peak < 1.0, inside, at_end)


def handbook_opening_force(c_x, x_1, dynamic_pressure_Pa, drag_area_m2) -> np.ndarray:
    """Knacke's opening force F = C_x X_1 q C_D S [1, Sec. 5].

    Parameters
    ----------
    c_x : array_like
        Infinite-mass opening-force coefficient [-].
    x_1 : array_like
        Force-reduction factor [-].
    dynamic_pressure_Pa : array_like
        q at the start of the opening [Pa].
    drag_area_m2 : array_like
        C_D S of the open canopy [m^2].

    Returns
    -------
    numpy.ndarray
        F [N].
    """
    return (np.asarray(c_x, dtype=float) * np.asarray(x_1, dtype=float)
            * np.asarray(dynamic_pressure_Pa, dtype=float) * np.asarray(drag_area_m2, dtype=float))


def knacke_estimate(parachute_type: str, cases: Mapping[str, np.ndarray], c_d0,
                    handbook: Mapping[str, HandbookType] | None = None) -> dict[str, np.ndarray | float | str]:
    """Knacke's estimate of each case's opening force.

    Parameters
    ----------
    parachute_type : str
        A key of ``handbook``.
    cases : column name -> one value per case
        ``d0_m`` [m], ``density_kg_m3`` [kg/m^3], ``dynamic_pressure_Pa`` [Pa],
        ``parachute_mass_kg`` and ``forebody_mass_kg`` [kg] (the mass decelerated is
        their sum).
    c_d0 : array_like
        Each case's drag coefficient on the constructed area [-].
    handbook : mapping, optional
        Type -> :class:`HandbookType` (default :data:`HANDBOOK_TYPES`).

    Returns
    -------
    dict
        ``mass_ratio`` R_m [-], ``ballistic_parameter`` A [-], ``x_1`` [-],
        ``force_N`` [N], per case; ``c_x``, ``fill_constant``, ``growth_exponent`` [-]
        and ``basis`` of the type.

    Raises
    ------
    InputError
        A type without handbook numbers, or a missing column.
    """
    table = HANDBOOK_TYPES if handbook is None else handbook
    if parachute_type not in table:
        raise InputError(f"handbook estimate: no handbook numbers for parachute type {parachute_type!r}; "
                         f"known: {', '.join(table)}")
    missing = [c for c in ("d0_m", "density_kg_m3", "dynamic_pressure_Pa", "parachute_mass_kg",
                           "forebody_mass_kg") if c not in cases]
    if missing:
        raise InputError(f"handbook estimate: the cases have no {', '.join(missing)} (a dimensionless experiment "
                         "has no handbook estimate)")
    t = table[parachute_type]
    drag_area = np.asarray(c_d0, dtype=float) * 0.25 * math.pi * np.asarray(cases["d0_m"], dtype=float) ** 2
    mass = np.asarray(cases["parachute_mass_kg"], dtype=float) + np.asarray(cases["forebody_mass_kg"], dtype=float)
    r_m = mass_ratio(cases["density_kg_m3"], drag_area, mass)
    a = ballistic_parameter(r_m, c_d0, t.fill_constant)
    x_1 = force_reduction_factor(a, t.growth_exponent)
    return {"mass_ratio": r_m, "ballistic_parameter": a, "x_1": x_1,
            "force_N": handbook_opening_force(t.c_x, x_1, cases["dynamic_pressure_Pa"], drag_area),
            "c_x": t.c_x, "fill_constant": t.fill_constant, "growth_exponent": t.growth_exponent,
            "basis": t.basis}
