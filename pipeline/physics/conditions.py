"""Deployment conditions and the model's dimensionless inputs, case by case.

From an engineering-unit case (altitude, Mach or speed, masses, diameter, coefficients)
to the inputs of the inflation model of [1]:

- atmosphere: US 1976 [2] density times ``density_factor``, speed of sound a(h);
- V_0 = M a(h) (or M = V_0 / a(h)), q_0 = rho V_0^2 / 2;
- R_p = (R_p / D_0) D_0, S_p = pi R_p^2, R_0 = D_0 / 2;
- mass ratios k = 3 m / (4 rho pi R_p^3) [1]: k_f (forebody), k_p (parachute),
  k_c = k_p m_c / m_p, k_t = k_f + k_p (the OCR's "k_f + k_b" read as k_p);
- Fr = V_0 / sqrt(g R_p), g = 9.80665 m/s^2 (standard gravity; its variation with
  altitude, 1.3 % at 43 km, is below the model's sensitivity to Fr ~ 100);
- x0 = (L_s + R_0) / R_p (Eq. 8 of [1], the OCR's R_s read as R_p);
- C_D on the case's own projected area S_p = pi R_p^2: C_D = C_D0(type, M) S_0 / S_p x
  ``c_d_factor``, with C_D0 = the drag table's C_D x its area basis (S_p / S_0 = 0.5 in its
  metadata) via :func:`pipeline.coefficients.projected_area_drag_coefficient`, so that the
  steady drag C_D q S_p does not depend on R_p / D_0 (the C_D rule ``mach_table`` of the
  calibration); C_R = (C_R / C_D) x C_D. A dimensionless case converts at its
  ``rp_over_d0`` if it has one, else at the paper's R_p = 0.35 D_0 (the x0 default's);
- gamma_0 = trajectory angle in radians, positive below the horizontal.

``density_factor`` scales the density only; temperature, pressure and speed of sound stay
those of the standard (an off-standard day is mostly a density change at fixed Mach).

A dimensional result of the model converts back as: time [s] = t* R_p / V_0; force [N] =
f_x q_0 S_p; distance [m] = x R_p; velocity [m/s] = u V_0.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] U.S. Standard Atmosphere, 1976, NOAA-S/T 76-1562, 1976.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from pipeline.coefficients import case_area_drag_coefficient, drag_coefficient
from pipeline.errors import InputError
from pipeline.model.inputs import MODEL_INPUT_UNITS, MODEL_INPUTS, NUMERICS_INPUTS, PAPER_RP_OVER_D0
from pipeline.physics.atmosphere import G0, atmosphere  # standard gravity [m/s^2], written there once

if TYPE_CHECKING:  # pandas is imported by the functions on DataFrames, when they run
    import pandas as pd


#: Derived columns of a dimensional case, with units.
DERIVED_UNITS: dict[str, str] = {
    "velocity_m_s": "m/s",
    "mach": "1",
    "density_kg_m3": "kg/m^3",
    "sound_speed_m_s": "m/s",
    "temperature_K": "K",
    "pressure_Pa": "Pa",
    "dynamic_pressure_Pa": "Pa",
    "rp_m": "m",
    "sp_m2": "m^2",
    "c_d_table": "1",  # the table's C_D on its own basis, before the area conversion
    "k_f": "1",
}

#: Geometry limit: the cone-sphere of Eq. 6 exists at full inflation (r_c = 1) only if
#: x0 - pi/2 > 1.
X0_MIN = 1.0 + math.pi / 2


def column_units(columns: list[str]) -> dict[str, str]:
    """Unit of each column among ``columns`` that :func:`dimensionless_inputs` computes:
    the derived quantities (:data:`DERIVED_UNITS`) and the model inputs
    (:data:`pipeline.model.inputs.MODEL_INPUT_UNITS`). Other columns are left out."""
    units = {**DERIVED_UNITS, **MODEL_INPUT_UNITS}
    return {c: units[c] for c in columns if c in units}


def mass_ratio(mass_kg, density_kg_m3, radius_m) -> np.ndarray:
    """Mass ratio k = 3 m / (4 rho pi R^3) of [1].

    Parameters
    ----------
    mass_kg : array_like
        Mass [kg].
    density_kg_m3 : array_like
        Air density [kg/m^3].
    radius_m : array_like
        Reference radius, R_p [m].

    Returns
    -------
    ndarray : k [-], the mass over that of the air in a sphere of radius R.
    """
    m = np.asarray(mass_kg, dtype=float)
    return 3.0 * m / (4.0 * np.asarray(density_kg_m3, dtype=float) * np.pi * np.asarray(radius_m, dtype=float) ** 3)


def line_ratio(line_length_m, d0_m, rp_m) -> np.ndarray:
    """x0 = (L_s + R_0) / R_p [-] (Eq. 8 of [1]), with R_0 = D_0 / 2.

    Parameters
    ----------
    line_length_m : suspension-line length L_s [m].
    d0_m : constructed diameter D_0 [m].
    rp_m : projected radius at full inflation R_p [m].
    """
    return (np.asarray(line_length_m, dtype=float) + 0.5 * np.asarray(d0_m, dtype=float)) / np.asarray(rp_m, dtype=float)


def froude_number(velocity_m_s, radius_m, g: float = G0) -> np.ndarray:
    """Froude number Fr = V_0 / sqrt(g R_p) [-] of [1].

    Parameters
    ----------
    velocity_m_s : array_like
        Initial velocity V_0 [m/s].
    radius_m : array_like
        Projected radius at full inflation R_p [m].
    g : float
        Gravitational acceleration [m/s^2].
    """
    return np.asarray(velocity_m_s, dtype=float) / np.sqrt(g * np.asarray(radius_m, dtype=float))


def deployment_conditions(
    altitude_m,
    mach=None,
    velocity_m_s=None,
    density_factor=1.0,
) -> dict[str, np.ndarray]:
    """Air data at deployment from altitude and Mach number or speed.

    Parameters
    ----------
    altitude_m : array_like
        Geometric altitude [m].
    mach : array_like, optional
        Mach number [-]; give exactly one of ``mach`` and ``velocity_m_s``.
    velocity_m_s : array_like, optional
        True airspeed V_0 [m/s].
    density_factor : array_like
        Multiplies the US 1976 density [-].

    Returns
    -------
    dict of ndarray
        ``density_kg_m3``, ``sound_speed_m_s``, ``temperature_K``, ``pressure_Pa``,
        ``velocity_m_s``, ``mach``, ``dynamic_pressure_Pa`` (q_0 = rho V_0^2 / 2); the
        given ``mach`` or ``velocity_m_s``, a float array of the altitude's shape, is
        passed through, not copied.
    """
    if (mach is None) == (velocity_m_s is None):
        raise ValueError("give exactly one of mach and velocity_m_s")
    rho_std, sound, temperature, pressure = atmosphere(altitude_m)
    rho = rho_std * np.asarray(density_factor, dtype=float)
    if mach is not None:
        mach = _full_shape(mach, sound.shape)
        velocity = mach * sound
    else:
        velocity = _full_shape(velocity_m_s, sound.shape)
        mach = velocity / sound
    return {
        "density_kg_m3": _full_shape(rho, sound.shape),
        "sound_speed_m_s": sound,
        "temperature_K": temperature,
        "pressure_Pa": pressure,
        "velocity_m_s": velocity,
        "mach": mach,
        "dynamic_pressure_Pa": 0.5 * rho * velocity**2,
    }


def _full_shape(values, shape: tuple[int, ...]) -> np.ndarray:
    """``values`` as floats of ``shape``: a float array of that shape itself, else a new one
    (a scalar or a smaller array broadcast, or other numbers converted)."""
    values = np.asarray(values, dtype=float)
    return values if values.shape == shape else np.array(np.broadcast_to(values, shape))


def _type_rows(types: np.ndarray) -> list[tuple[str, np.ndarray | slice]]:
    """(parachute type, its rows) for each type among ``types``; one slice of every row
    when all cases have the same type (the sampled experiments: no masks to build)."""
    types = np.asarray(types, dtype=object)
    if types.size == 0:
        return []
    first = types[0]
    if types.strides == (0,) or (types == first).all():  # stride 0: a view of one value
        return [(str(first), slice(None))]
    return [(str(kind), types == kind) for kind in dict.fromkeys(types.tolist())]


def _table_c_d(groups: list[tuple[str, np.ndarray | slice]], mach: np.ndarray) -> np.ndarray:
    """The drag table's C_D of each case, on the table's own area basis."""
    out = np.empty(len(mach))
    for kind, rows in groups:
        out[rows] = np.asarray(drag_coefficient(kind, mach[rows]), dtype=float)
    return out


def _case_c_d(table_c_d: np.ndarray, rp_over_d0, c_d_factor) -> np.ndarray:
    """C_D on each case's projected area from the table's (:func:`_table_c_d`), x the factor."""
    return case_area_drag_coefficient(table_c_d, rp_over_d0) * np.asarray(c_d_factor, dtype=float)


def case_drag_coefficient(types, mach: np.ndarray, rp_over_d0: np.ndarray,
                          c_d_factor: np.ndarray) -> np.ndarray:
    """C_D of each case on its own projected area pi R_p^2 (the C_D rule ``mach_table``).

    Parameters
    ----------
    types : parachute type of each case (array-like of str).
    mach : Mach number [-].
    rp_over_d0 : R_p / D_0 [-].
    c_d_factor : multiplies the table's C_D [-].

    Returns
    -------
    numpy.ndarray: C_D = C_D0(type, M) S_0 / (pi R_p^2) x ``c_d_factor`` [-].
    """
    return _case_c_d(_table_c_d(_type_rows(types), np.asarray(mach, dtype=float)), rp_over_d0, c_d_factor)


def _refuse(mask: np.ndarray, cases: Mapping[str, np.ndarray], source: str | None, what: str,
            values: np.ndarray) -> None:
    if not np.any(mask):
        return
    first = int(np.flatnonzero(mask)[0])
    case_id = int(cases["case_id"][first]) if "case_id" in cases else first
    prefix = f"{source}: " if source else ""
    raise InputError(
        f"{prefix}{what} in {int(mask.sum())} of {mask.size} cases of this block "
        f"(first: case_id {case_id}, value {values[first]:.6g})"
    )


def dimensionless_inputs(cases: pd.DataFrame, source: str | None = None) -> pd.DataFrame:
    """Add the derived quantities and the model's dimensionless inputs to sampled cases.

    Parameters
    ----------
    cases : DataFrame
        Sampled inputs as :func:`pipeline.experiments.sampling.sample` returns them: a
        dimensional case has ``altitude_m``, ``mach`` or ``velocity_m_s``,
        ``density_factor``, ``d0_m``, ``rp_over_d0``, ``line_length_m``,
        ``parachute_mass_kg``, ``canopy_mass_fraction``, ``forebody_mass_kg``,
        ``trajectory_angle_deg``, ``parachute_type``, ``c_d_factor``, ``c_r_over_c_d``,
        ``b_x``, ``b_r``, ``r0``; a dimensionless case has ``k_t``, ``k_p`` and the model
        inputs or their substitutes (``canopy_mass_fraction``, ``mach`` with
        ``parachute_type`` and ``c_d_factor``, ``c_r_over_c_d``).
    source : str, optional
        Experiment file named in error messages.

    Returns
    -------
    DataFrame
        ``case_id``, the inputs, the derived dimensional quantities (dimensional cases:
        ``velocity_m_s`` or ``mach``, ``density_kg_m3`` [kg/m^3], ``sound_speed_m_s``
        [m/s], ``temperature_K`` [K], ``pressure_Pa`` [Pa], ``dynamic_pressure_Pa`` [Pa],
        ``rp_m`` [m], ``sp_m2`` [m^2], ``c_d_table``, ``k_f``), then :data:`MODEL_INPUTS`
        and the numerics columns present; on the index of ``cases``.

    Raises
    ------
    InputError
        Cases outside the model's domain: x0 <= 1 + pi/2 (lines too short for the
        cone-sphere at full inflation), k_p > k_t or k_c > k_p (dimensionless input).
    """
    import pandas as pd

    given = {name: cases[name].to_numpy() for name in cases.columns}
    out = dimensionless_columns(given, source)
    # the columns passed through keep their pandas dtype (text stays str)
    return pd.DataFrame({name: cases[name] if value is given.get(name) else value for name, value in out.items()},
                        index=cases.index)


def dimensionless_columns(cases: Mapping[str, np.ndarray], source: str | None = None) -> dict[str, np.ndarray]:
    """:func:`dimensionless_inputs` on a block of cases held as columns.

    Parameters
    ----------
    cases : column name -> 1-d array, every array of one length (the sampled inputs).
    source : str, optional
        Experiment file named in error messages.

    Returns
    -------
    dict
        The columns of :func:`dimensionless_inputs`, in its order; the given arrays are
        passed through, not copied.
    """
    out = dict(cases)
    if "altitude_m" in out:
        _add_dimensional(out, source)
    else:
        _add_dimensionless(out, source)
    first = [c for c in ("case_id", "parachute_type") if c in out]
    tail = [*MODEL_INPUTS, *[c for c in NUMERICS_INPUTS if c in out]]
    derived = [c for c in DERIVED_UNITS if c in out and c not in cases]
    inputs = [c for c in cases if c not in first and c not in tail]
    return {c: out[c] for c in first + inputs + derived + tail}


def _add_dimensional(out: dict[str, np.ndarray], source: str | None) -> None:
    """The derived quantities and the model's inputs of dimensional cases, added to ``out``."""
    air = deployment_conditions(
        np.asarray(out["altitude_m"], dtype=float),
        mach=np.asarray(out["mach"], dtype=float) if "mach" in out else None,
        velocity_m_s=np.asarray(out["velocity_m_s"], dtype=float) if "velocity_m_s" in out else None,
        density_factor=np.asarray(out["density_factor"], dtype=float),
    )
    out.update(air)
    d0 = np.asarray(out["d0_m"], dtype=float)
    rp_over_d0 = np.asarray(out["rp_over_d0"], dtype=float)
    rp = rp_over_d0 * d0
    rho = air["density_kg_m3"]
    groups = _type_rows(out["parachute_type"])
    out["rp_m"] = rp
    out["sp_m2"] = np.pi * rp**2
    out["c_d_table"] = _table_c_d(groups, air["mach"])
    k_f = mass_ratio(out["forebody_mass_kg"], rho, rp)
    k_p = mass_ratio(out["parachute_mass_kg"], rho, rp)
    out["k_f"] = k_f
    out["k_t"] = k_f + k_p
    out["k_p"] = k_p
    out["k_c"] = k_p * np.asarray(out["canopy_mass_fraction"], dtype=float)
    out["c_d"] = _case_c_d(out["c_d_table"], rp_over_d0, out["c_d_factor"])
    out["c_r"] = np.asarray(out["c_r_over_c_d"], dtype=float) * out["c_d"]
    out["froude"] = froude_number(air["velocity_m_s"], rp)
    out["x0"] = line_ratio(out["line_length_m"], d0, rp)
    out["gamma0"] = np.radians(np.asarray(out["trajectory_angle_deg"], dtype=float))
    _refuse(~(out["x0"] > X0_MIN), out, source,
            "parachute.line_length_m: x0 = (L_s + R_0)/R_p must exceed 1 + pi/2 (the cone-sphere "
            "must exist at full inflation)", out["x0"])


def _add_dimensionless(out: dict[str, np.ndarray], source: str | None) -> None:
    """The model's inputs of dimensionless cases that are not given, added to ``out``."""
    k_p = np.asarray(out["k_p"], dtype=float)
    k_t = np.asarray(out["k_t"], dtype=float)
    _refuse(k_p > k_t, out, source, "dimensionless.k_p: k_p exceeds k_t (k_f = k_t - k_p < 0)", k_p)
    if "k_c" not in out:
        out["k_c"] = k_p * np.asarray(out["canopy_mass_fraction"], dtype=float)
    else:
        k_c = np.asarray(out["k_c"], dtype=float)
        _refuse(k_c > k_p, out, source, "dimensionless.k_c: k_c exceeds k_p", k_c)
    if "c_d" not in out:
        mach = np.asarray(out["mach"], dtype=float)
        rp_over_d0 = np.asarray(out["rp_over_d0"], dtype=float) if "rp_over_d0" in out else PAPER_RP_OVER_D0
        out["c_d_table"] = _table_c_d(_type_rows(out["parachute_type"]), mach)
        out["c_d"] = _case_c_d(out["c_d_table"], rp_over_d0, out["c_d_factor"])
    if "c_r" not in out:
        out["c_r"] = np.asarray(out["c_r_over_c_d"], dtype=float) * np.asarray(out["c_d"], dtype=float)
