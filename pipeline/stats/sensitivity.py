"""Rank-based sensitivity measures of a Monte Carlo output to its sampled inputs.

- Spearman's rank correlation coefficient: the Pearson correlation of the ranks; it
  measures a monotone, not only linear, association [1].
- The partial rank correlation coefficient (PRCC): the correlation of the ranks of one
  input and of the output after the linear effect of the ranks of all other inputs has
  been removed from both by least squares [2], [3]. Unlike the plain rank correlation it
  separates the inputs' own effects when several act at once or are correlated.

Ranks are averages over ties (those of ``scipy.stats.rankdata(method="average")``, the
same numbers, by :func:`average_ranks`; each column is ranked once for every output and
both coefficients, :func:`rank_correlations`). A column
without variation has no defined correlation: it is left out of the computation and its
coefficient is NaN, and the returned Series lists it in ``attrs["notes"]``.

For jointly normal variables Spearman's coefficient follows from Pearson's rho as
(6 / pi) asin(rho / 2) [4]; the tests use that as an analytic benchmark.

References
----------
.. [1] Spearman, C., "The proof and measurement of association between two things",
       American Journal of Psychology 15, 1904, pp. 72-101.
.. [2] Iman, R. L. and Conover, W. J., "Small sample sensitivity analysis techniques for
       computer models, with an application to risk assessment", Communications in
       Statistics - Theory and Methods 9(17), 1980, pp. 1749-1842.
.. [3] Marino, S., Hogue, I. B., Ray, C. J. and Kirschner, D. E., "A methodology for
       performing global uncertainty and sensitivity analysis in systems biology",
       Journal of Theoretical Biology 254(1), 2008, pp. 178-196.
.. [4] Kendall, M. G. and Stuart, A., "The Advanced Theory of Statistics", Vol. 2,
       Griffin, 1961, Sec. 31.19 (the asin relation, due to Pearson, 1907).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from pipeline.errors import InputError

__all__ = ["average_ranks", "partial_rank_correlation", "rank_correlations", "spearman"]

# A residual whose variance is below this fraction of the rank variance is treated as
# zero: the input is (numerically) a linear function of the other inputs' ranks.
_COLLINEAR_RTOL = 1e-10


def average_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks 1..n of the values, ties given the average of their ranks [-].

    The numbers of ``scipy.stats.rankdata(values, method="average")`` (tested): ranks and
    their averages are integers or halves, exact in floating point whichever sort finds
    them; an unstable sort (the order within ties does not matter) is the faster one.
    """
    x = np.asarray(values, dtype=float).ravel()
    n = x.size
    order = np.argsort(x)
    ordered = x[order]
    starts = np.flatnonzero(np.concatenate(([True], ordered[1:] != ordered[:-1])))
    ends = np.append(starts[1:], n)  # one past each run of ties
    mean_rank = 0.5 * (starts + 1 + ends)  # (first + last) / 2, 1-based
    ranks = np.empty(n)
    ranks[order] = np.repeat(mean_rank, ends - starts)
    return ranks


class _RankedInputs:
    """The checked inputs, and the ranks of the varying ones, computed once."""

    def __init__(self, inputs: pd.DataFrame) -> None:
        if not isinstance(inputs, pd.DataFrame):
            raise InputError(f"inputs: expected a pandas DataFrame, got {type(inputs).__name__}")
        columns = [str(c) for c in inputs.columns]
        if len(set(columns)) != len(columns):
            raise InputError(f"inputs: expected unique column names, got {columns}")
        x = inputs.astype(float)
        x.columns = columns
        bad = ~np.isfinite(x.to_numpy())
        if bad.any():
            row, col = map(int, np.argwhere(bad)[0])
            raise InputError(
                f"inputs: non-finite value in column {x.columns[col]!r}, row {row}; expected finite numbers"
            )
        self.columns, self.n = columns, len(x)
        # finite values: one distinct value when the least is the largest
        constant = [c for c in columns if not len(x) or x[c].min() == x[c].max()]
        self.varying = [c for c in columns if c not in constant]
        self.notes = []
        if constant:
            self.notes.append(
                "constant input columns (no variation, coefficient undefined, NaN): "
                + ", ".join(constant)
            )
        # centred once for every output, one contiguous column each: the ranks' sums are
        # exact, so each column's mean is the one a centring of the stacked matrix finds
        self.centred = np.empty((self.n, len(self.varying)), order="F")
        for j, c in enumerate(self.varying):
            ranks = average_ranks(x[c].to_numpy())
            self.centred[:, j] = ranks - ranks.mean()

    def output(self, output: np.ndarray) -> tuple[np.ndarray, list[str], bool]:
        """The output checked, the notes of this pair, and whether it varies."""
        y = np.asarray(output, dtype=float).ravel()
        if y.size != self.n:
            raise InputError(f"output: expected {self.n} values (one per input row), got {y.size}")
        if not np.isfinite(y).all():
            row = int(np.flatnonzero(~np.isfinite(y))[0])
            raise InputError(f"output: non-finite value at row {row}; expected finite numbers")
        varies = bool(y.size) and bool(y.min() != y.max())
        notes = list(self.notes) + ([] if varies else ["constant output (coefficients undefined, all NaN)"])
        return y, notes, varies


def _result(columns, values: dict[str, float], notes: list[str], name: str) -> pd.Series:
    s = pd.Series({str(c): values.get(str(c), np.nan) for c in columns}, name=name, dtype=float)
    s.attrs["notes"] = notes
    return s


def spearman(inputs: pd.DataFrame, output: np.ndarray) -> pd.Series:
    """Spearman rank correlation of the output with each input.

    Parameters
    ----------
    inputs : pandas.DataFrame
        One column per sampled input, one row per case [any units].
    output : array_like
        One output value per case [any unit].

    Returns
    -------
    pandas.Series
        Coefficient per input column, in [-1, 1] [-]; NaN for constant columns (listed in
        ``attrs["notes"]``) and for all columns when the output is constant.
    """
    return rank_correlations(inputs, {"y": output})["y"][0]


def partial_rank_correlation(inputs: pd.DataFrame, output: np.ndarray) -> pd.Series:
    """Partial rank correlation coefficient (PRCC) of the output with each input.

    For input j: rank-transform every varying input and the output, regress the ranks of
    x_j and of y on the ranks of the other inputs (with an intercept) by least squares,
    and correlate the two residuals [2], [3].

    Parameters
    ----------
    inputs : pandas.DataFrame
        One column per sampled input, one row per case [any units].
    output : array_like
        One output value per case [any unit].

    Returns
    -------
    pandas.Series
        Coefficient per input column, in [-1, 1] [-]; NaN for constant columns, for an
        input that is a linear function of the others' ranks (its residual vanishes), and
        for all columns when the output is constant. Notes in ``attrs["notes"]``.

    Notes
    -----
    The regressions are done once on the k x k cross-product matrix of the centred ranks
    rather than on the n x k data for every input: with the centred rank matrix
    Z = [R_x, r_y] and S = Z^T Z, the residual cross-products of x_j and y given the other
    inputs o are the Schur complement S_ab - S_ao S_oo^+ S_ob (a, b in {j, y}), which is
    the same least-squares fit in normal-equation form. Cost O(n k^2) for n cases and
    k inputs, plus the ranking.
    """
    return rank_correlations(inputs, {"y": output})["y"][1]


def rank_correlations(inputs: pd.DataFrame, outputs: Mapping[str, np.ndarray]) -> dict[str, tuple[pd.Series, pd.Series]]:
    """Spearman's coefficient and the PRCC of each output with each input, the inputs
    ranked once for all (:func:`spearman`, :func:`partial_rank_correlation`).

    Parameters
    ----------
    inputs : pandas.DataFrame
        One column per sampled input, one row per case [any units].
    outputs : mapping of str to array_like
        Output name -> one value per case [any unit].

    Returns
    -------
    dict
        Output name -> (Spearman, PRCC), each a Series per input column [-] as the two
        functions return it.
    """
    ranked = _RankedInputs(inputs)
    return {name: _correlations(ranked, output) for name, output in outputs.items()}


def _correlations(ranked: _RankedInputs, output: np.ndarray) -> tuple[pd.Series, pd.Series]:
    y, notes, varies = ranked.output(output)
    rho: dict[str, float] = {}
    prcc: dict[str, float] = {}
    prcc_notes = list(notes)
    if ranked.varying and varies:
        ranks_y = average_ranks(y)
        ry = ranks_y - ranks_y.mean()
        k = len(ranked.varying)
        # the centred ranks of the inputs, then of the output: centring removes the
        # intercept of every regression
        z = np.empty((ranked.n, k + 1))
        z[:, :k] = ranked.centred
        z[:, k] = ry
        ryy = ry @ ry
        for j, c in enumerate(ranked.varying):
            rx = ranked.centred[:, j]
            rho[c] = float(rx @ ry / np.sqrt((rx @ rx) * ryy))
        s = z.T @ z
        iy = k
        collinear = []
        for j, c in enumerate(ranked.varying):
            others = [i for i in range(k) if i != j]
            ab = [j, iy]
            s_ab = s[np.ix_(ab, ab)]
            if others:
                s_oo = s[np.ix_(others, others)]
                s_ob = s[np.ix_(others, ab)]
                s_ab = s_ab - s_ob.T @ np.linalg.lstsq(s_oo, s_ob, rcond=None)[0]
            if s_ab[0, 0] <= _COLLINEAR_RTOL * s[j, j] or s_ab[1, 1] <= _COLLINEAR_RTOL * s[iy, iy]:
                collinear.append(c)
                continue
            prcc[c] = float(np.clip(s_ab[0, 1] / np.sqrt(s_ab[0, 0] * s_ab[1, 1]), -1.0, 1.0))
        if collinear:
            prcc_notes.append(
                "PRCC undefined (NaN) where the input's or the output's ranks are a linear "
                "function of the other inputs' ranks (a residual vanishes): " + ", ".join(collinear)
            )
    return (_result(ranked.columns, rho, notes, "spearman"), _result(ranked.columns, prcc, prcc_notes, "prcc"))
