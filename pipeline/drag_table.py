"""The drag-coefficient table file: its columns, its metadata and its checks.

Table columns: ``parachute_type``, ``mach`` [-], ``cd_nominal`` (based on S_0) [-],
``cd_projected`` (based on the table's S_p = ratio x S_0, i.e. cd_nominal / ratio) [-],
``relative_uncertainty`` (one standard deviation over the value) [-], ``source``. The
ratio S_p / S_0 of ``cd_projected`` (0.5 for the shipped table, the paper's [1]) is stated
in the table's metadata file beside it, ``<name>.meta.yaml`` (key ``projected_area_ratio``),
and read with the table: never assumed. The shipped table is
``data/coefficients/drag_coefficients.csv`` (its sources: ``data/coefficients/README.md``).

:func:`load_drag_table` reads and checks a file; :func:`checked_table` gives the checked
arrays of a table (the shipped one, read once per edit of the file) that
:mod:`pipeline.coefficients` interpolates.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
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

#: The numeric columns, in file order.
NUMERIC_COLUMNS = ("mach", "cd_nominal", "cd_projected", "relative_uncertainty")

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
        for name in NUMERIC_COLUMNS:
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
class CheckedTable:
    """A checked drag table as arrays: per parachute type, its Mach numbers and columns."""

    origin: str
    area_ratio: float
    points: Mapping[str, Mapping[str, np.ndarray]]

    @classmethod
    def of(cls, rows: list[dict], origin: str, area_ratio: float) -> CheckedTable:
        points: dict[str, dict[str, np.ndarray]] = {}
        for kind in dict.fromkeys(row["parachute_type"] for row in rows):
            mine = [row for row in rows if row["parachute_type"] == kind]
            points[kind] = {name: np.array([row[name] for row in mine], dtype=float) for name in NUMERIC_COLUMNS}
        return cls(origin, area_ratio, points)


def _check_frame(table: pd.DataFrame) -> CheckedTable:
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
        for name in NUMERIC_COLUMNS:
            value = float(record[name])
            if not math.isfinite(value):
                raise InputError(f"{origin}: data row {i}, column {name!r}: expected a finite number")
            record[name] = value
        record["_where"] = f"{origin}: data row {i}"
        rows.append(record)
    if not rows:
        raise InputError(f"{origin}: no data rows")
    return CheckedTable.of(_validated(rows, float(area_ratio)), origin, float(area_ratio))


_default_cache: dict[tuple, CheckedTable] = {}


def _default_table() -> CheckedTable:
    # Keyed by size and mtime so that an edited table is read again.
    stat = DEFAULT_DRAG_TABLE.stat()
    key = (str(DEFAULT_DRAG_TABLE), stat.st_size, stat.st_mtime_ns)
    checked = _default_cache.get(key)
    if checked is None:  # threads that meet here each read the same table: no lock needed
        rows, ratio = _read_checked(DEFAULT_DRAG_TABLE)
        checked = CheckedTable.of(rows, str(DEFAULT_DRAG_TABLE), ratio)
        _default_cache.clear()
        _default_cache[key] = checked
    return checked


def checked_table(table: pd.DataFrame | None = None) -> CheckedTable:
    """The checked arrays of ``table`` (a frame of :func:`load_drag_table`), or of the
    shipped table when None."""
    return _default_table() if table is None else _check_frame(table)
