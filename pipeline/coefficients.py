"""Quasi-steady drag coefficient of each parachute type against Mach number.

The model of [1] needs C_D based on the projected area at full inflation, S_p. Where the
inflated shape is unknown the paper takes S_p = 0.5 S_0 [1], so the C_D it uses is twice
the nominal-area C_D0 that handbooks quote. Its Fig. 3 (disk-gap-band C_D against M, from
Bobbitt and Mayhue [2]) is lost from the scan; the shipped table
``data/coefficients/drag_coefficients.csv`` is a documented reconstruction from public
sources [3]-[5] (see ``data/coefficients/README.md``), one source named per row, and can
be replaced by any table of the same columns.

Table columns: ``parachute_type``, ``mach`` [-], ``cd_nominal`` (based on S_0) [-],
``cd_projected`` (based on the table's S_p = ratio x S_0, i.e. cd_nominal / ratio) [-],
``relative_uncertainty`` (one standard deviation over the value) [-], ``source``. The
ratio S_p / S_0 of ``cd_projected`` (0.5 for the shipped table, the paper's) is stated in
the table's metadata file beside it, ``<name>.meta.yaml`` (key ``projected_area_ratio``),
and read with the table: never assumed.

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

import csv
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pipeline.errors import InputError

if TYPE_CHECKING:  # pandas is imported by the DataFrame functions, when they run: cases need only arrays
    import pandas as pd

#: Parachute types of Table 1 of [1], in the paper's order.
PARACHUTE_TYPES: tuple[str, ...] = (
    "disk_gap_band",
    "ringsail",
    "hemisflo",
    "hyperflo",
    "parasonic",
    "extended_skirt",
)

#: The shipped table, found from the repository root.
DEFAULT_DRAG_TABLE = (
    Path(__file__).resolve().parents[1] / "data" / "coefficients" / "drag_coefficients.csv"
)

#: Key of the metadata file that gives S_p / S_0 of ``cd_projected``.
AREA_RATIO_KEY = "projected_area_ratio"

DRAG_TABLE_COLUMNS: tuple[str, ...] = (
    "parachute_type",
    "mach",
    "cd_nominal",
    "cd_projected",
    "relative_uncertainty",
    "source",
)

_NUMERIC = ("mach", "cd_nominal", "cd_projected", "relative_uncertainty")

# cd_projected must equal cd_nominal / (S_p / S_0) to this relative tolerance (both are
# written with a few decimals).
_AREA_RTOL = 1e-9


def metadata_path(path: str | os.PathLike) -> Path:
    """The metadata file of a drag table: ``<name>.meta.yaml`` beside ``<name>.csv``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.meta.yaml")


def read_area_ratio(path: str | os.PathLike) -> float:
    """S_p / S_0 on which the table's ``cd_projected`` is based, from its metadata file.

    Parameters
    ----------
    path : the drag table (CSV); its metadata is :func:`metadata_path`.

    Returns
    -------
    float: S_p / S_0 [-], in (0, 1].

    Raises
    ------
    InputError
        The metadata file is missing or not YAML, or ``projected_area_ratio`` is missing
        or not a number in (0, 1]; the message names the file and the key.
    """
    import yaml

    meta = metadata_path(path)
    try:
        data = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(
            f"{meta}: metadata of {Path(path).name} not found; it must state {AREA_RATIO_KEY} "
            "(S_p / S_0 of cd_projected)"
        ) from None
    except yaml.YAMLError as exc:
        raise InputError(f"{meta}: not valid YAML ({type(exc).__name__})") from None
    if not isinstance(data, dict) or AREA_RATIO_KEY not in data:
        raise InputError(f"{meta}: {AREA_RATIO_KEY}: missing required field (S_p / S_0 of cd_projected)")
    value = data[AREA_RATIO_KEY]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1:
        raise InputError(f"{meta}: {AREA_RATIO_KEY}: expected a number in (0, 1], got {value!r}")
    return float(value)


def load_drag_table(path: str | os.PathLike | None = None) -> pd.DataFrame:
    """Read and validate a drag-coefficient table.

    Parameters
    ----------
    path : str or path-like, optional
        CSV file with the columns of :data:`DRAG_TABLE_COLUMNS`; default the shipped
        table :data:`DEFAULT_DRAG_TABLE`.

    Returns
    -------
    pandas.DataFrame
        One row per table point, sorted by parachute type (in the order of
        :data:`PARACHUTE_TYPES`) and Mach number; ``mach`` [-], ``cd_nominal`` [-],
        ``cd_projected`` [-], ``relative_uncertainty`` [-] as float.

    Raises
    ------
    InputError
        One line naming the file, the data row (1-based, as in the file) and the column:
        unknown or missing columns, text in a number cell, an unknown parachute type,
        Mach < 0 or repeated within a type, C_D <= 0, ``cd_projected`` not equal to
        ``cd_nominal`` / (S_p / S_0), a relative uncertainty outside (0, 1), an empty
        source; or a missing or bad metadata file (:func:`read_area_ratio`).

    The frame's ``attrs`` hold ``origin`` (the file) and ``projected_area_ratio``
    (S_p / S_0 of ``cd_projected``).
    """
    file = Path(path) if path is not None else DEFAULT_DRAG_TABLE
    rows, ratio = _read_checked(file)
    return _as_frame(rows, str(file), ratio)


def _read_checked(file: Path) -> tuple[list[dict], float]:
    """The checked rows of a drag table file (:func:`_validated`) and its S_p / S_0."""
    ratio = read_area_ratio(file)
    return _validated(_read_rows(file), ratio), ratio


def _read_rows(file: Path) -> list[dict]:
    """The data rows of a drag table file, parsed (dicts with a ``_where`` key), not yet checked."""
    with open(file, newline="", encoding="utf-8-sig") as handle:
        records = list(csv.reader(handle))
    if not records:
        raise InputError(f"{file}: empty file, expected a header with {', '.join(DRAG_TABLE_COLUMNS)}")
    header = [name.strip() for name in records[0]]
    unknown = [name for name in header if name not in DRAG_TABLE_COLUMNS]
    if unknown:
        raise InputError(
            f"{file}: unknown column {unknown[0]!r}; expected {', '.join(DRAG_TABLE_COLUMNS)}"
        )
    missing = [name for name in DRAG_TABLE_COLUMNS if name not in header]
    if missing:
        raise InputError(f"{file}: missing column {missing[0]!r}; expected {', '.join(DRAG_TABLE_COLUMNS)}")
    if len(set(header)) != len(header):
        raise InputError(f"{file}: a column name appears twice in the header")

    rows: list[dict] = []
    data_row = 0
    for line_index, record in enumerate(records[1:], start=2):
        if not record or all(not cell.strip() for cell in record):
            continue
        data_row += 1
        where = f"{file}: data row {data_row} (line {line_index})"
        if len(record) != len(header):
            raise InputError(f"{where}: {len(record)} fields, expected {len(header)}")
        cells = {name: cell.strip() for name, cell in zip(header, record)}
        parsed: dict = {"_where": where}
        for name in _NUMERIC:
            text = cells[name]
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(f"{where}, column {name!r}: expected a finite number, got {text!r}")
            parsed[name] = value
        parsed["parachute_type"] = cells["parachute_type"]
        parsed["source"] = cells["source"]
        rows.append(parsed)
    if not rows:
        raise InputError(f"{file}: no data rows")
    return rows


def _validated(rows: list[dict], area_ratio: float) -> list[dict]:
    """Check parsed table rows (dicts with a ``_where`` key); the rows without it, sorted
    by parachute type (in the order of :data:`PARACHUTE_TYPES`) and Mach number."""
    seen: dict[tuple[str, float], str] = {}
    for row in rows:
        where = row["_where"]
        kind = row["parachute_type"]
        if kind not in PARACHUTE_TYPES:
            raise InputError(
                f"{where}, column 'parachute_type': unknown type {kind!r}; "
                f"known: {', '.join(PARACHUTE_TYPES)}"
            )
        if row["mach"] < 0:
            raise InputError(f"{where}, column 'mach': expected >= 0, got {row['mach']:g}")
        key = (kind, row["mach"])
        if key in seen:
            raise InputError(
                f"{where}, column 'mach': Mach {row['mach']:g} repeated for {kind} "
                f"(also at {seen[key]})"
            )
        seen[key] = where.split(": ", 1)[-1]
        for name in ("cd_nominal", "cd_projected"):
            if row[name] <= 0:
                raise InputError(f"{where}, column {name!r}: expected > 0, got {row[name]:g}")
        expected = row["cd_nominal"] / area_ratio
        if not math.isclose(row["cd_projected"], expected, rel_tol=_AREA_RTOL):
            raise InputError(
                f"{where}, column 'cd_projected': expected cd_nominal / {area_ratio:g} "
                f"= {expected:g} (S_p = {area_ratio:g} S_0, the table's metadata), got {row['cd_projected']:g}"
            )
        if not 0 < row["relative_uncertainty"] < 1:
            raise InputError(
                f"{where}, column 'relative_uncertainty': expected a fraction in (0, 1), "
                f"got {row['relative_uncertainty']:g}"
            )
        if not str(row["source"]).strip():
            raise InputError(f"{where}, column 'source': empty; name the source or write 'assumption'")
    order = {name: i for i, name in enumerate(PARACHUTE_TYPES)}
    rows = sorted(rows, key=lambda row: (order[row["parachute_type"]], row["mach"]))  # (type, Mach) unique
    return [{name: row[name] for name in DRAG_TABLE_COLUMNS} for row in rows]


def _as_frame(rows: list[dict], origin: str, area_ratio: float) -> pd.DataFrame:
    """Checked rows as the frame of :func:`load_drag_table`."""
    import pandas as pd

    frame = pd.DataFrame(rows, columns=list(DRAG_TABLE_COLUMNS))
    frame.attrs["origin"] = origin
    frame.attrs[AREA_RATIO_KEY] = area_ratio
    return frame


@dataclass(frozen=True)
class _Checked:
    """A checked drag table as arrays: per parachute type, its Mach numbers and columns."""

    origin: str
    area_ratio: float
    points: Mapping[str, Mapping[str, np.ndarray]]

    @classmethod
    def of(cls, rows: list[dict], origin: str, area_ratio: float) -> _Checked:
        points: dict[str, dict[str, np.ndarray]] = {}
        for kind in dict.fromkeys(row["parachute_type"] for row in rows):
            mine = [row for row in rows if row["parachute_type"] == kind]
            points[kind] = {name: np.array([row[name] for row in mine], dtype=float) for name in _NUMERIC}
        return cls(origin, area_ratio, points)


def _check_frame(table: pd.DataFrame) -> _Checked:
    """Validate a table passed as a DataFrame (same rules as a file, S_p / S_0 from its
    ``attrs``)."""
    origin = str(table.attrs.get("origin", "drag table (DataFrame)"))
    area_ratio = table.attrs.get(AREA_RATIO_KEY)
    if area_ratio is None:
        raise InputError(f"{origin}: attrs[{AREA_RATIO_KEY!r}] missing: a drag table must state S_p / S_0 "
                         "of cd_projected (load it with load_drag_table)")
    missing = [name for name in DRAG_TABLE_COLUMNS if name not in table.columns]
    if missing:
        raise InputError(f"{origin}: missing column {missing[0]!r}; expected {', '.join(DRAG_TABLE_COLUMNS)}")
    rows = []
    for i, record in enumerate(table[list(DRAG_TABLE_COLUMNS)].to_dict("records"), start=1):
        record = dict(record)
        for name in _NUMERIC:
            value = float(record[name])
            if not math.isfinite(value):
                raise InputError(f"{origin}: data row {i}, column {name!r}: expected a finite number")
            record[name] = value
        record["_where"] = f"{origin}: data row {i}"
        rows.append(record)
    if not rows:
        raise InputError(f"{origin}: no data rows")
    return _Checked.of(_validated(rows, float(area_ratio)), origin, float(area_ratio))


_default_cache: dict[tuple, _Checked] = {}


def _default_table() -> _Checked:
    # Keyed by size and mtime so that an edited table is read again.
    stat = DEFAULT_DRAG_TABLE.stat()
    key = (str(DEFAULT_DRAG_TABLE), stat.st_size, stat.st_mtime_ns)
    checked = _default_cache.get(key)
    if checked is None:  # threads that meet here each read the same table: no lock needed
        rows, ratio = _read_checked(DEFAULT_DRAG_TABLE)
        checked = _Checked.of(rows, str(DEFAULT_DRAG_TABLE), ratio)
        _default_cache.clear()
        _default_cache[key] = checked
    return checked


def _frame(table: pd.DataFrame | None) -> _Checked:
    return _default_table() if table is None else _check_frame(table)


def area_ratio(table: pd.DataFrame | None = None) -> float:
    """S_p / S_0 on which the table's ``cd_projected`` is based [-] (the shipped table's
    metadata by default)."""
    return _frame(table).area_ratio


def _points(parachute_type: str, column: str, checked: _Checked) -> tuple[np.ndarray, np.ndarray]:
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
    xp, _ = _points(parachute_type, "cd_projected", _frame(table))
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
    xp, fp = _points(parachute_type, "cd_projected", _frame(table))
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
    checked = _frame(table)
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
    return _on_case_area(np.asarray(table_c_d, dtype=float), _frame(table).area_ratio, rp_over_d0)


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
    return _nominal(np.asarray(table_c_d, dtype=float), _frame(table).area_ratio)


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
    xp, fp = _points(parachute_type, "relative_uncertainty", _frame(table))
    return _interpolate(mach, xp, fp)
