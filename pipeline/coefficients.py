"""Quasi-steady drag coefficient of each parachute type against Mach number.

The model of [1] needs C_D based on the projected area at full inflation, S_p. Where the
inflated shape is unknown the paper takes S_p = 0.5 S_0 [1], so the C_D it uses is twice
the nominal-area C_D0 that handbooks quote. Its Fig. 3 (disk-gap-band C_D against M, from
Bobbitt and Mayhue [2]) is lost from the scan; the shipped table
``data/coefficients/drag_coefficients.csv`` is a documented reconstruction from public
sources [3]-[5] (see ``data/coefficients/README.md``), one source named per row, and can
be replaced by any table of the same columns.

The table file, its columns and its metadata (S_p / S_0 of ``cd_projected``, stated beside
the table, never assumed) are :mod:`pipeline.drag_table`'s; this module interpolates it
and converts between the areas.

The model needs C_D on the case's own projected area, pi R_p^2 with R_p = (R_p / D_0) D_0,
which is the table's basis only when pi (R_p / D_0)^2 = S_p / S_0 / 4 x pi, i.e.
R_p / D_0 = 0.354 for 0.5. :func:`projected_area_drag_coefficient` converts:
C_D = C_D0 S_0 / (pi R_p^2) = C_D0 / (4 (R_p / D_0)^2), with C_D0 = ``cd_projected`` x
S_p / S_0, so that the steady drag C_D q pi R_p^2 = C_D0 q S_0 does not depend on R_p / D_0.

Between table points C_D is interpolated linearly in Mach number; outside the table it
is held at the end values (no extrapolation).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Bobbitt, P. J. and Mayhue, R. J., "Supersonic and Subsonic Wind-Tunnel Tests of
   Reefed and Unreefed Disk-Gap-Band Parachutes", AIAA Paper 70-1172, 1970.
.. [3] Maydew, R. C., Peterson, C. W. and Orlik-Rueckemann, K. J., "Design and Testing
   of High-Performance Parachutes", AGARD-AG-319, 1991.
.. [4] Eckstrom, C. V. and Preisser, J. S., "Flight Test of a 30-Foot-Nominal-Diameter
   Disk-Gap-Band Parachute Deployed at a Mach Number of 1.56 ...", NASA TM X-1451, 1967.
.. [5] Knacke, T. W., "Parachute Recovery Systems Design Manual", NWC TP 6575, 1991.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pipeline.drag_table import (  # the table file: re-exported, its one home is there
    AREA_RATIO_KEY,
    DEFAULT_DRAG_TABLE,
    DRAG_TABLE_COLUMNS,
    PARACHUTE_TYPES,
    CheckedTable,
    checked_table,
    load_drag_table,
    metadata_path,
    read_area_ratio,
)
from pipeline.errors import InputError

if TYPE_CHECKING:  # pandas is imported by the DataFrame functions, when they run: cases need only arrays
    import pandas as pd

__all__ = ["AREA_RATIO_KEY", "DEFAULT_DRAG_TABLE", "DRAG_TABLE_COLUMNS", "PARACHUTE_TYPES", "area_ratio",
           "case_area_drag_coefficient", "drag_coefficient", "drag_coefficient_uncertainty", "load_drag_table",
           "mach_range", "metadata_path", "nominal_area_drag_coefficient", "projected_area_drag_coefficient",
           "read_area_ratio"]


def area_ratio(table: pd.DataFrame | None = None) -> float:
    """S_p / S_0 on which the table's ``cd_projected`` is based [-] (the shipped table's
    metadata by default)."""
    return checked_table(table).area_ratio


def _points(parachute_type: str, column: str, checked: CheckedTable) -> tuple[np.ndarray, np.ndarray]:
    """Mach numbers and ``column`` of a type in a checked table."""
    if parachute_type not in PARACHUTE_TYPES:
        raise InputError(
            f"unknown parachute type {parachute_type!r}; known: {', '.join(PARACHUTE_TYPES)}"
        )
    if parachute_type not in checked.points:
        present = ", ".join(checked.points)
        raise InputError(f"{checked.origin}: no rows for parachute type {parachute_type!r} (has: {present})")
    return checked.points[parachute_type]["mach"], checked.points[parachute_type][column]


def _interpolate(mach, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    m = np.asarray(mach, dtype=float)
    if np.any(m < 0):
        raise InputError(f"Mach number must be >= 0, got {float(np.min(m)):g}")
    # np.interp holds the end values outside [xp[0], xp[-1]]: the clamping wanted here.
    return np.asarray(np.interp(m, xp, fp), dtype=float)


def mach_range(parachute_type: str, table: pd.DataFrame | None = None) -> tuple[float, float]:
    """The Mach numbers a type's rows of the drag table span.

    Parameters
    ----------
    parachute_type : one of :data:`PARACHUTE_TYPES`.
    table : a table as returned by :func:`load_drag_table`; default the shipped table.

    Returns
    -------
    (lowest, highest) tabulated Mach number [-]. Beyond them :func:`drag_coefficient`
    holds the end value: a case there is outside the data
    (:mod:`pipeline.experiments.domain` flags it).
    """
    xp, _ = _points(parachute_type, "cd_projected", checked_table(table))
    return float(xp[0]), float(xp[-1])


def drag_coefficient(
    parachute_type: str,
    mach: float | np.ndarray,
    table: pd.DataFrame | None = None,
) -> np.ndarray:
    """Drag coefficient of the table, on its own basis S_p = (S_p / S_0) S_0 (0.5 S_0 for
    the shipped table, the C_D of [1]); :func:`projected_area_drag_coefficient` gives it on a
    case's projected area.

    Parameters
    ----------
    parachute_type : str
        One of :data:`PARACHUTE_TYPES`.
    mach : float or array_like
        Mach number [-], >= 0; NaN gives NaN.
    table : pandas.DataFrame, optional
        A table as returned by :func:`load_drag_table`; default the shipped table.

    Returns
    -------
    numpy.ndarray
        ``cd_projected`` [-], shaped like ``mach``: linear in Mach between table points,
        the end value outside the table.

    Raises
    ------
    InputError
        Unknown parachute type (the message lists the known ones), a type absent from the
        table, or a negative Mach number.
    """
    xp, fp = _points(parachute_type, "cd_projected", checked_table(table))
    return _interpolate(mach, xp, fp)


def projected_area_drag_coefficient(
    parachute_type: str,
    mach: float | np.ndarray,
    rp_over_d0: float | np.ndarray,
    table: pd.DataFrame | None = None,
) -> np.ndarray:
    """C_D on the case's own projected area pi R_p^2, R_p = (R_p / D_0) D_0.

    C_D = C_D0 S_0 / (pi R_p^2) = C_D0 / (4 (R_p / D_0)^2), with the nominal-area
    C_D0 = :func:`drag_coefficient` x S_p / S_0 of the table (:func:`area_ratio`), so that
    the steady drag C_D q pi R_p^2 = C_D0 q S_0 is the table's whatever R_p / D_0.

    Parameters
    ----------
    parachute_type : str
        One of :data:`PARACHUTE_TYPES`.
    mach : float or array_like
        Mach number [-], >= 0.
    rp_over_d0 : float or array_like
        R_p / D_0 of the case [-], > 0 (broadcast with ``mach``).
    table : pandas.DataFrame, optional
        A table as returned by :func:`load_drag_table`; default the shipped table.

    Returns
    -------
    numpy.ndarray
        C_D on pi R_p^2 [-], shaped like ``mach`` and ``rp_over_d0`` broadcast.
    """
    checked = checked_table(table)
    xp, fp = _points(parachute_type, "cd_projected", checked)
    return _on_case_area(_interpolate(mach, xp, fp), checked.area_ratio, rp_over_d0)


def case_area_drag_coefficient(
    table_c_d: float | np.ndarray,
    rp_over_d0: float | np.ndarray,
    table: pd.DataFrame | None = None,
) -> np.ndarray:
    """:func:`projected_area_drag_coefficient` from the table's C_D already interpolated
    (:func:`drag_coefficient`), for a caller that keeps both: the same numbers.

    Parameters
    ----------
    table_c_d : float or array_like
        ``cd_projected`` at the case's Mach number [-].
    rp_over_d0 : float or array_like
        R_p / D_0 of the case [-], > 0.
    table : pandas.DataFrame, optional
        The table ``table_c_d`` comes from; default the shipped table.

    Returns
    -------
    numpy.ndarray
        C_D on pi R_p^2 [-].
    """
    return _on_case_area(np.asarray(table_c_d, dtype=float), checked_table(table).area_ratio, rp_over_d0)


def nominal_area_drag_coefficient(
    table_c_d: float | np.ndarray,
    table: pd.DataFrame | None = None,
) -> np.ndarray:
    """The handbook's C_D0 on the constructed area S_0 from the table's C_D on its own
    basis S_p = (S_p / S_0) S_0: C_D0 = ``cd_projected`` x S_p / S_0 (:func:`area_ratio`).

    Parameters
    ----------
    table_c_d : float or array_like
        ``cd_projected`` at the case's Mach number [-] (:func:`drag_coefficient`).
    table : pandas.DataFrame, optional
        The table ``table_c_d`` comes from; default the shipped table.

    Returns
    -------
    numpy.ndarray
        C_D0 on S_0 [-].
    """
    return _nominal(np.asarray(table_c_d, dtype=float), checked_table(table).area_ratio)


def _nominal(table_c_d: np.ndarray, ratio: float) -> np.ndarray:
    """C_D0 = table C_D x S_p / S_0: the one area conversion the others build on."""
    return table_c_d * ratio


def _on_case_area(table_c_d: np.ndarray, ratio: float, rp_over_d0) -> np.ndarray:
    """C_D on pi R_p^2 = C_D0 S_0 / (pi R_p^2) = C_D0 / (4 (R_p / D_0)^2)."""
    return np.asarray(_nominal(table_c_d, ratio) / (4.0 * np.asarray(rp_over_d0, dtype=float) ** 2), dtype=float)


def drag_coefficient_uncertainty(
    parachute_type: str,
    mach: float | np.ndarray,
    table: pd.DataFrame | None = None,
) -> np.ndarray:
    """Relative uncertainty (one standard deviation over the value) of :func:`drag_coefficient`.

    Parameters
    ----------
    parachute_type : str
        One of :data:`PARACHUTE_TYPES`.
    mach : float or array_like
        Mach number [-], >= 0.
    table : pandas.DataFrame, optional
        A table as returned by :func:`load_drag_table`; default the shipped table.

    Returns
    -------
    numpy.ndarray
        ``relative_uncertainty`` [-], interpolated as :func:`drag_coefficient`.
    """
    xp, fp = _points(parachute_type, "relative_uncertainty", checked_table(table))
    return _interpolate(mach, xp, fp)
