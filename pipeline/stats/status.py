"""Failed cases: the values of the successful cases of a column, and the count of every
status (the envelope's statistics describe the distribution given a successful case and
state the failures beside it: :mod:`pipeline.stats.envelope`, Failed cases)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.errors import InputError

__all__ = ["split_by_status", "status_counts", "values_with_status"]


def split_by_status(
    values: np.ndarray, status: np.ndarray, ok: str = "inflated"
) -> tuple[np.ndarray, dict[str, int]]:
    """Separate the values of successful cases and count the cases of every status.

    Parameters
    ----------
    values : array_like
        One result per case [any unit]; entries of failed cases may be NaN.
    status : array_like of str
        Status of each case, same length as ``values``.
    ok : str, default "inflated"
        The status of a case whose value enters the distribution.

    Returns
    -------
    ok_values : numpy.ndarray
        Values of the cases with status ``ok``, in their given order [same unit].
    counts_by_status : dict of str to int
        Number of cases of each status (``ok`` included), most frequent first. The number
        of failed cases is ``sum(counts_by_status.values()) - counts_by_status.get(ok, 0)``.

    Notes
    -----
    Failed cases are excluded from the distribution and counted (see the module notes for
    what that means for an upper bound). Several columns of the same cases are split
    faster by :func:`status_counts` once and :func:`values_with_status` per column.
    """
    s = np.asarray(status).astype(str).ravel()
    x = np.asarray(values, dtype=float).ravel()
    if x.shape != s.shape:
        raise InputError(
            f"status: expected one status per value ({x.size}), got {s.size} entries"
        )
    return values_with_status(x, s == ok, ok), status_counts(s)


def status_counts(status: np.ndarray) -> dict[str, int]:
    """Number of cases of each status, most frequent first (ties by name) [-].

    Parameters
    ----------
    status : array_like of str
        Status of each case.
    """
    # a hash count: no sort of the strings
    series = status if isinstance(status, pd.Series) else pd.Series(np.asarray(status, dtype=object).ravel())
    counts = series.value_counts(sort=False)
    pairs = [(str(k), int(v)) for k, v in counts.items()]
    return dict(sorted(pairs, key=lambda kv: (-kv[1], kv[0])))


def values_with_status(values: np.ndarray, keep: np.ndarray, ok: str = "inflated") -> np.ndarray:
    """The values of the cases whose status is ``ok``, refusing a non-finite one.

    Parameters
    ----------
    values : array_like
        One result per case [any unit].
    keep : numpy.ndarray of bool
        Whether each case has the status ``ok``.
    ok : str
        That status (named in the refusal).

    Returns
    -------
    numpy.ndarray
        ``values[keep]``, in their order [same unit].
    """
    x = np.asarray(values, dtype=float).ravel()
    keep = np.asarray(keep, dtype=bool).ravel()
    if x.shape != keep.shape:
        raise InputError(f"status: expected one status per value ({x.size}), got {keep.size} entries")
    ok_values = x[keep]
    bad = ~np.isfinite(ok_values)
    if bad.any():
        first = int(np.flatnonzero(keep)[np.flatnonzero(bad)[0]])
        raise InputError(
            f"values: case {first} has status {ok!r} but a non-finite value; "
            "expected a finite number for every successful case"
        )
    return ok_values
