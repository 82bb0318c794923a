"""The kernel's results as named columns: its status codes named, its result rows as one
array per column (:data:`pipeline.model.inputs.RESULT_COLUMNS`).

A status column can be held as :class:`pipeline.model.labels.Labels` (codes into a few
names), so that a table of a million cases is written without a Python string per case.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from pipeline.model import kernel as _k
from pipeline.model.inputs import COUNT_COLUMNS, RESULT_COLUMNS, STATUS_MEANINGS
from pipeline.model.labels import Labels
from pipeline.model.validity import invalid_input_reasons, opening_limit

if TYPE_CHECKING:  # pandas takes 0.2 s to import: only the functions returning a DataFrame do
    import pandas as pd

__all__ = ["CONTINUED_COLUMN", "CONTINUED_LABELS", "CONTINUED_STATUS_NAMES", "NOT_CONTINUED",
           "STATUS_LABELS", "STATUS_NAMES", "Labels", "as_text", "continued_status_labels",
           "continued_status_names", "result_columns", "result_label_columns", "results_frame", "status_labels", "status_reasons"]

#: Status of a case, by the kernel's code (meanings in :data:`pipeline.model.inputs.STATUS_MEANINGS`).
STATUS_NAMES: dict[int, str] = {
    _k.ST_INFLATED: "inflated",
    _k.ST_COLLAPSED: "collapsed",
    _k.ST_STALLED: "stalled",
    _k.ST_NOT_INFLATED_BY_T_MAX: "not_inflated_by_t_max",
    _k.ST_INVALID_INPUT: "invalid_input",
    _k.ST_GEOMETRY_IMPOSSIBLE: "geometry_impossible",
    _k.ST_STEP_SIZE_UNDERFLOW: "step_size_underflow",
    _k.ST_STEP_LIMIT: "step_limit",
    _k.ST_NON_FINITE: "non_finite_state",
    _k.ST_SLACK_LINES: "slack_lines",
    _k.ST_HELD_PHASE_FAILED: "held_phase_failed",
}

#: End of the continued mode's held phase, by the kernel's code (meanings in
#: :data:`pipeline.model.inputs.CONTINUED_STATUS_MEANINGS`); NaN (no held phase) is "not_continued".
CONTINUED_STATUS_NAMES: dict[int, str] = {
    _k.ST_END_REACHED: "end_reached",
    _k.ST_STALLED: "stalled",
    _k.ST_SLACK_LINES: "slack_lines",
    _k.ST_NOT_INFLATED_BY_T_MAX: "t_max",
    _k.ST_STEP_LIMIT: "step_limit",
    _k.ST_STEP_SIZE_UNDERFLOW: "step_size_underflow",
    _k.ST_NON_FINITE: "non_finite_state",
}
NOT_CONTINUED = "not_continued"

#: The names of the kernel's status codes, by code (the codes run 0, 1, ...: a gap would
#: fail here, at import).
STATUS_LABELS = tuple(STATUS_NAMES[code] for code in range(len(STATUS_NAMES)))
#: The names of the held phase's ends, "not_continued" last.
CONTINUED_LABELS = (*CONTINUED_STATUS_NAMES.values(), NOT_CONTINUED)


def status_labels(status: np.ndarray) -> Labels:
    """The status names (:data:`STATUS_NAMES`) of the kernel's status codes."""
    return Labels(np.asarray(status, dtype=np.int64), STATUS_LABELS)


def continued_status_labels(codes: np.ndarray) -> Labels:
    """Names of the held phase's ends (:data:`CONTINUED_STATUS_NAMES`) from the kernel's
    codes; NaN gives "not_continued"."""
    codes = np.asarray(codes, dtype=float)
    index = np.full(codes.shape, len(CONTINUED_LABELS) - 1, dtype=np.int64)
    for i, code in enumerate(CONTINUED_STATUS_NAMES):
        index[codes == code] = i
    return Labels(index, CONTINUED_LABELS)


def continued_status_names(codes: np.ndarray) -> np.ndarray:
    """Names of the held phase's ends (:data:`CONTINUED_STATUS_NAMES`) from the kernel's
    codes; NaN gives "not_continued"."""
    return continued_status_labels(codes).text()


CONTINUED_COLUMN = list(RESULT_COLUMNS).index("continued_status")


def result_columns(out: np.ndarray, status: np.ndarray) -> dict[str, np.ndarray]:
    """The kernel's results (n, N_OUT) and status codes (n,) as named columns: ``status``
    and the columns of :data:`RESULT_COLUMNS` (counts as int64, the statuses as text)."""
    return as_text(result_label_columns(out, status))


def as_text(columns: Mapping[str, np.ndarray | Labels]) -> dict[str, np.ndarray]:
    """``columns`` with every :class:`Labels` column as text (an object array of str)."""
    return {name: values.text() if isinstance(values, Labels) else values
            for name, values in columns.items()}


def result_label_columns(out: np.ndarray, status: np.ndarray) -> dict[str, np.ndarray | Labels]:
    """:func:`result_columns` with the statuses as :class:`Labels`."""
    by_column = _by_column(np.asarray(out, dtype=float))
    columns = {"status": status_labels(status), **dict(zip(RESULT_COLUMNS, by_column, strict=True))}
    for name in COUNT_COLUMNS:
        columns[name] = columns[name].astype(np.int64)
    columns["continued_status"] = continued_status_labels(by_column[CONTINUED_COLUMN])
    return columns


def _by_column(rows: np.ndarray, block: int = 1024) -> np.ndarray:
    """A (n, m) array as its transpose, C-contiguous: copied a block of rows at a time,
    which the cache holds (a transposed copy of the whole strides through all of it)."""
    columns = np.empty((rows.shape[1], rows.shape[0]), dtype=rows.dtype)
    for lo in range(0, rows.shape[0], block):
        columns[:, lo:lo + block] = rows[lo:lo + block].T
    return columns


def results_frame(out: np.ndarray, status: np.ndarray, params: np.ndarray, index: pd.Index) -> pd.DataFrame:
    """The batch's results as a DataFrame (:func:`result_columns`), with the column
    ``status_reason`` (:func:`status_reasons`): "" for an inflated case, otherwise which
    input and which bound lie behind its status."""
    import pandas as pd

    frame = pd.DataFrame(result_columns(out, status), index=index)
    frame["status_reason"] = status_reasons(params, status, out)
    return frame


def status_reasons(params: np.ndarray, status: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Why each case ended as it did: "" for an inflated case, otherwise the input and
    the bound behind its status (column ``status_reason`` of the results).

    Parameters
    ----------
    params : the kernel's parameter matrix (n, N_PARAMS).
    status : the kernel's status codes (n,).
    out : the kernel's results (n, N_OUT).

    Returns
    -------
    numpy.ndarray of str (object), shape (n,):

    - ``invalid_input``: :func:`pipeline.model.validity.invalid_input_reasons`;
    - ``collapsed``: C_R / C_D against the opening limit
      (:func:`pipeline.model.validity.opening_limit`): below it the canopy cannot stay
      open; above it the collapse came in the opening's transient;
    - ``geometry_impossible``: x0 against 1 + pi/2, where the cone-sphere of Eq. 6 exists
      at full inflation;
    - ``held_phase_failed``: how the held phase ended;
    - the other statuses: their meaning (:data:`pipeline.model.inputs.STATUS_MEANINGS`).
    """
    p = np.atleast_2d(np.asarray(params, dtype=float))
    status = np.asarray(status)
    reasons = np.full(status.shape[0], "", dtype=object)
    for row in np.flatnonzero(status != _k.ST_INFLATED):
        code = int(status[row])
        if code == _k.ST_INVALID_INPUT:
            reasons[row] = invalid_input_reasons(p[row:row + 1])[0]
        elif code == _k.ST_COLLAPSED:
            ratio = p[row, _k.P_C_R] / p[row, _k.P_C_D] if p[row, _k.P_C_D] > 0 else math.inf
            limit = float(opening_limit(p[row, _k.P_X0]))
            where = f"the opening limit {limit:.3g} (1 / (2 cos theta) at x0 {p[row, _k.P_X0]:.3g})"
            reasons[row] = (f"c_r_over_c_d {ratio:.3g} below {where}" if ratio < limit else
                            f"c_r_over_c_d {ratio:.3g} above {where}: a collapse in the opening's transient")
        elif code == _k.ST_GEOMETRY_IMPOSSIBLE:
            reasons[row] = (f"x0 {p[row, _k.P_X0]:.4g}: the cone-sphere of Eq. 6 exists to full inflation only if "
                            f"x0 > 1 + pi/2 = {1 + 0.5 * math.pi:.4g}")
        elif code == _k.ST_HELD_PHASE_FAILED:
            ended = continued_status_names(out[row:row + 1, CONTINUED_COLUMN])[0]
            reasons[row] = f"the held phase ended by {ended}"
        else:
            reasons[row] = STATUS_MEANINGS[STATUS_NAMES[code]]
    return reasons
