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
from pipeline.model.inputs import (
    COUNT_COLUMNS,
    REEFED_RESULT_COLUMNS,
    REEFED_STAGE_STATUS_LABELS,
    RESULT_COLUMNS,
    STAGE_LABELS,
    STATUS_MEANINGS,
)
from pipeline.model.labels import Labels
from pipeline.model.validity import invalid_input_reasons, opening_limit

if TYPE_CHECKING:  # pandas takes 0.2 s to import: only the functions returning a DataFrame do
    import pandas as pd

__all__ = ["CONTINUED_COLUMN", "CONTINUED_LABELS", "CONTINUED_STATUS_NAMES", "NOT_CONTINUED",
           "NO_PEAK_STAGE", "PEAK_STAGE_LABELS", "STATUS_LABELS", "STATUS_NAMES", "Labels", "as_text",
           "continued_status_labels", "continued_status_names", "has_reefed_stage",
           "reefed_result_columns", "result_columns", "result_label_columns", "results_frame",
           "status_labels", "status_reasons"]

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
#: The kernel's result slots of the reefed stages' statuses (REEF_* codes).
REEFED_STATUS_SLOTS = tuple(_k.O_REEFED + (i - 1) * _k.N_REEFED_OUT + _k.R_STATUS
                            for i in range(1, _k.REEFED_STAGES + 1))
#: peak_stage's names: the stages' (:data:`pipeline.model.inputs.STAGE_LABELS`, by the
#: kernel's stage code), then NO_PEAK_STAGE for a case without a peak (invalid inputs, no
#: step taken).
NO_PEAK_STAGE = "none"
PEAK_STAGE_LABELS = (*STAGE_LABELS, NO_PEAK_STAGE)


def _code_labels(codes: np.ndarray, names: tuple[str, ...], missing: int) -> Labels:
    """Labels of the kernel's integer codes into ``names`` (stored as float), NaN to ``missing``."""
    codes = np.asarray(codes, dtype=float)
    index = np.where(np.isnan(codes), missing, np.nan_to_num(codes)).astype(np.int64)
    return Labels(index, names)


def has_reefed_stage(out: np.ndarray) -> bool:
    """Whether any case of the kernel's results (n, N_OUT) has a reefed stage (a stage
    status other than "none"); False for rows of the unreefed results alone (n,
    len(RESULT_COLUMNS))."""
    out = np.asarray(out, dtype=float)
    if out.ndim != 2 or out.shape[0] == 0 or out.shape[1] < _k.N_OUT:
        return False
    return bool(np.any(out[:, list(REEFED_STATUS_SLOTS)] != _k.REEF_NONE))


def reefed_result_columns(out: np.ndarray) -> dict[str, np.ndarray | Labels]:
    """The reefed stages' results (:data:`pipeline.model.inputs.REEFED_RESULT_COLUMNS`) of the
    kernel's results (n, N_OUT): the stage statuses (labels of
    :data:`pipeline.model.inputs.REEFED_STAGE_STATUS_LABELS`) and peak_stage
    (:data:`PEAK_STAGE_LABELS`) as :class:`Labels`, the rest float64."""
    out = np.asarray(out, dtype=float)
    columns: dict[str, np.ndarray | Labels] = {}
    for j, name in enumerate(REEFED_RESULT_COLUMNS):
        values = np.ascontiguousarray(out[:, _k.O_REEFED + j])
        if name.endswith("_status"):
            columns[name] = _code_labels(values, REEFED_STAGE_STATUS_LABELS, _k.REEF_NONE)
        elif name == "peak_stage":
            columns[name] = _code_labels(values, PEAK_STAGE_LABELS, len(STAGE_LABELS))
        else:
            columns[name] = values
    return columns


def result_columns(out: np.ndarray, status: np.ndarray, reefed: bool | None = None) -> dict[str, np.ndarray]:
    """The kernel's results (n, N_OUT) and status codes (n,) as named columns: ``status``,
    the columns of :data:`RESULT_COLUMNS` (counts as int64, the statuses as text) and,
    with ``reefed`` (None: when any case has a reefed stage, :func:`has_reefed_stage`),
    those of :data:`pipeline.model.inputs.REEFED_RESULT_COLUMNS` after them."""
    return as_text(result_label_columns(out, status, reefed))


def as_text(columns: Mapping[str, np.ndarray | Labels]) -> dict[str, np.ndarray]:
    """``columns`` with every :class:`Labels` column as text (an object array of str)."""
    return {name: values.text() if isinstance(values, Labels) else values
            for name, values in columns.items()}


def result_label_columns(out: np.ndarray, status: np.ndarray,
                         reefed: bool | None = None) -> dict[str, np.ndarray | Labels]:
    """:func:`result_columns` with the statuses as :class:`Labels`. An unreefed batch's
    columns are those of before the reefed stages (the reefed columns only when asked for
    or when a case has a stage)."""
    out = np.asarray(out, dtype=float)
    by_column = _by_column(out[:, :len(RESULT_COLUMNS)])
    columns = {"status": status_labels(status), **dict(zip(RESULT_COLUMNS, by_column, strict=True))}
    for name in COUNT_COLUMNS:
        columns[name] = columns[name].astype(np.int64)
    columns["continued_status"] = continued_status_labels(by_column[CONTINUED_COLUMN])
    if has_reefed_stage(out) if reefed is None else reefed:
        columns.update(reefed_result_columns(out))
    return columns


def _by_column(rows: np.ndarray, block: int = 1024) -> np.ndarray:
    """A (n, m) array as its transpose, C-contiguous: copied a block of rows at a time,
    which the cache holds (a transposed copy of the whole strides through all of it)."""
    columns = np.empty((rows.shape[1], rows.shape[0]), dtype=rows.dtype)
    for lo in range(0, rows.shape[0], block):
        columns[:, lo:lo + block] = rows[lo:lo + block].T
    return columns


def results_frame(out: np.ndarray, status: np.ndarray, params: np.ndarray, index: pd.Index,
                  reefed: bool | None = None) -> pd.DataFrame:
    """The batch's results as a DataFrame (:func:`result_columns`, the reefed stages'
    columns with ``reefed``, None: when any case has a stage), with the column
    ``status_reason`` (:func:`status_reasons`): "" for an inflated case, otherwise which
    input and which bound lie behind its status."""
    import pandas as pd

    frame = pd.DataFrame(result_columns(out, status, reefed), index=index)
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
