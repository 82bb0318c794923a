"""Cases outside the test data: every case flagged where one of its model inputs lies
outside the range that the calibrating test rows of its parachute type cover.

The ranges come from the compare stage (``metrics/comparison.json``, ``data_domain``:
for each type the ``calibrate``, ``validate`` and ``covered`` rows' ranges of k_t, k_p and
Mach number). A case is inside for an input when its value lies in the ``calibrate``
range [min, max]: the evidence its model form is built from. The held-out (``validate``)
tests check the model; they do not widen its tested range. k_t = inf (a wind tunnel) is its own regime: a case with k_t = inf is inside
only if the data hold a k_t = inf row; and a finite k_t above the largest finite tested
value is inside when they do (the limit that k_t tends to). An input the cases do not have
(the Mach number of a dimensionless experiment with a given c_d) is not checked.

The drag table's Mach range of the type (:func:`pipeline.coefficients.mach_range`) is
checked too: beyond it the table's end value of C_D is held (clamped), which no data
support, so a case there is flagged with ``mach_beyond_drag_table``.

Each case gets ``outside_data_range`` (bool) and ``outside_data_inputs`` (text: the inputs
outside, comma-separated; empty inside). Without test rows of the type, or when the caller
gives no comparison file (None: a library use that does not check the cases), every case is
flagged and the text says why: nothing shows it inside the data. A comparison file given
but absent is refused, naming the compare stage (:func:`pipeline.errors.require_upstream`).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeline.coefficients import mach_range
from pipeline.errors import InputError, require_upstream
from pipeline.experiments.schema import Experiment
from pipeline.io import read_json_object

if TYPE_CHECKING:  # pandas is imported by the function on DataFrames, when it runs
    import pandas as pd

logger = logging.getLogger("pipeline.experiments")

#: The columns the flags add to a case, with their units (text: "").
DOMAIN_COLUMNS: dict[str, str] = {"outside_data_range": "1", "outside_data_inputs": ""}
#: The ranges of this block of comparison.json's ``data_domain`` are checked: the
#: calibrating rows' (held-out tests do not widen the tested range).
COVERED = "calibrate"
#: The data_domain entry of the drag table's Mach range, and the input text of a case beyond it.
DRAG_TABLE_KEY = "drag_table_mach"
BEYOND_DRAG_TABLE = "mach_beyond_drag_table"
#: Up to this many inputs checked, the patterns of inputs outside are counted in a table of
#: 2**bits entries (no sort); beyond, they are sorted out.
PATTERN_TABLE_BITS = 12


def resolve_data_domain(experiment: Experiment, comparison_path: str | os.PathLike | None) -> Experiment:
    """Record the test-data ranges the experiment's cases are flagged against.

    Returns
    -------
    Experiment
        With ``data_domain`` = {``found``, ``source``, ``parachute_type``, ``ranges``
        (comparison.json's ``data_domain.types.<type>.calibrate``, or ``all_types`` for an
        experiment without a type), ``n_rows_calibrate``, ``n_rows_validate``,
        ``drag_table_mach`` ({``min``, ``max``} of the type's drag-table rows; absent
        without a type), and ``reason`` when nothing was found}.
    """
    kind = experiment.parachute_type
    record: dict[str, Any] = {"source": None if comparison_path is None else str(comparison_path),
                              "parachute_type": kind, "found": False, "ranges": {}}
    if comparison_path is None:
        domain = None
        record["reason"] = "no test-data ranges: no comparison file given (the cases were not checked)"
    else:
        path = require_upstream(comparison_path, "compare", f"{experiment.source}: the test-data ranges")
        domain = read_json_object(path).get("data_domain")
        if not isinstance(domain, Mapping):
            raise InputError(f"{path}: data_domain: missing (expected the test-data ranges of the compare stage)")
    if domain is not None:
        block = domain.get("all_types") if kind is None else (domain.get("types") or {}).get(kind)
        if not isinstance(block, Mapping) or not isinstance(block.get(COVERED), Mapping) \
                or not block[COVERED].get("n_rows"):
            record["reason"] = f"no test data of the type {kind!r} in {path}"
        else:
            record.update(found=True, ranges={k: v for k, v in block[COVERED].items() if k != "n_rows"},
                          n_rows_calibrate=int((block.get("calibrate") or {}).get("n_rows") or 0),
                          n_rows_validate=int((block.get("validate") or {}).get("n_rows") or 0))
    if kind is not None:
        low, high = mach_range(kind)
        record[DRAG_TABLE_KEY] = {"min": low, "max": high}
    notes = tuple(experiment.notes)
    if "reason" in record:
        note = f"every case is flagged outside the test data: {record['reason']}"
        # a caller that gives no file chose not to check; a type without tests is news
        (logger.info if comparison_path is None else logger.warning)("%s: %s", experiment.source, note)
        notes = (*notes, note)
    return dataclasses.replace(experiment, data_domain=record, notes=notes)


def inside_range(values: np.ndarray, bounds: Mapping[str, Any], name: str) -> np.ndarray:
    """Whether each value lies in a range of ``data_domain`` (see the module notes)."""
    v = np.asarray(values, dtype=float)
    low, high = bounds.get("min"), bounds.get("max")
    if low is None or high is None:
        return np.zeros(v.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        inside = (v >= float(low)) & (v <= float(high))
        if name == "k_t" and bounds.get("includes_inf"):
            inside |= v >= float(low)  # k_t = inf tested: every k_t above the range tends to it
    return inside & ~np.isnan(v)


def flag_outside_data(cases: pd.DataFrame, data_domain: Mapping[str, Any]) -> pd.DataFrame:
    """Add ``outside_data_range`` and ``outside_data_inputs`` to a frame of cases.

    Parameters
    ----------
    cases : complete cases (with the model's inputs, and ``mach`` where there is one).
    data_domain : :attr:`Experiment.data_domain`.

    Returns
    -------
    A copy of ``cases`` with the two columns.
    """
    import pandas as pd

    out = cases.copy()
    flagged, text = outside_data_flags({name: out[name] for name in out.columns}, len(out), data_domain)
    out["outside_data_range"] = flagged
    out["outside_data_inputs"] = pd.Series(text, index=out.index).astype("str")
    return out


def outside_data_flags(cases: Mapping[str, Any], n: int,
                       data_domain: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The flags of :func:`flag_outside_data` for ``n`` cases held as columns.

    Parameters
    ----------
    cases : column name -> array of ``n`` values (the model's inputs, ``mach``).
    n : number of cases.
    data_domain : :attr:`Experiment.data_domain`.

    Returns
    -------
    outside_data_range : bool array
    outside_data_inputs : object array of str (the inputs outside, comma-separated; a
        read-only view of one value when every case has the same).
    """
    if not data_domain.get("found"):
        return np.ones(n, dtype=bool), _repeated(str(data_domain.get("reason") or "no test-data ranges"), n)
    outside: dict[str, np.ndarray] = {}
    for name, bounds in (data_domain.get("ranges") or {}).items():
        if name in cases and isinstance(bounds, Mapping):
            outside[name] = ~inside_range(np.asarray(cases[name], dtype=float), bounds, name)
    table = data_domain.get(DRAG_TABLE_KEY)
    if isinstance(table, Mapping) and "mach" in cases:
        mach = np.asarray(cases["mach"], dtype=float)
        outside[BEYOND_DRAG_TABLE] = np.isfinite(mach) & ~inside_range(mach, table, "mach")
    # Each case's inputs outside as a bit pattern, and one text per pattern present.
    pattern = np.zeros(n, dtype=np.int64)
    for bit, mask in enumerate(outside.values()):
        pattern |= mask.astype(np.int64) << bit
    if len(outside) <= PATTERN_TABLE_BITS:
        counts = np.bincount(pattern, minlength=1)
        present = np.flatnonzero(counts)
        position = np.zeros(counts.size, dtype=np.intp)
        position[present] = np.arange(present.size)
        index = position[pattern]
    else:
        present, index = np.unique(pattern, return_inverse=True)
    texts = [", ".join(name for bit, name in enumerate(outside) if code >> bit & 1) for code in present.tolist()]
    if len(texts) == 1:
        return pattern != 0, _repeated(texts[0], n)
    return pattern != 0, np.array(texts, dtype=object)[index]


def _repeated(text: str, n: int) -> np.ndarray:
    """``text`` on every one of ``n`` rows: a read-only view of one value (stride 0),
    which the Arrow conversion recognises, rather than n pointers to compare."""
    return np.broadcast_to(np.array(text, dtype=object), (n,))
