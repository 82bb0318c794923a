"""Distribution-free tolerance limits from order statistics (Wilks' method).

Let X_(1) <= ... <= X_(n) be the order statistics of n independent draws of a continuous
random variable with distribution function F. The coverage F(X_(k)) of the k-th smallest
value is distributed as Beta(k, n - k + 1) whatever F is [1], [2], so

    P( F(X_(k)) >= p ) = P( Binom(n, p) <= k - 1 ) = P( Binom(n, 1 - p) >= n - k + 1 ).

X_(k) is a one-sided upper tolerance limit with content ``p`` at confidence ``gamma`` (it
exceeds the p-quantile of F with probability at least gamma) when that probability is at
least gamma. The smallest such k gives the tightest limit. Counted from the top
(r = n - k + 1; r = 1 is the maximum), the condition is P(Binom(n, 1 - p) >= r) >= gamma,
which for the maximum reduces to Wilks' 1 - p**n >= gamma [1] and for the second largest
to 1 - p**n - n (1 - p) p**(n - 1) >= gamma [2, Sec. 5.3].

The lower limit is the mirror image: X_(n - k + 1) is a lower tolerance limit with the
same content and confidence when X_(k) is an upper one. A two-sided interval
(X_(r), X_(n - s + 1)) has content distributed as Beta(n - r - s + 1, r + s) [2, Sec. 5.3],
so it needs the same number of cases as a one-sided limit at rank ``r + s`` from the top:
``cases_required(p, confidence, rank_from_top=r + s)``.

Nothing here interpolates between order statistics: an interpolated value has no
distribution-free coverage guarantee.

References
----------
.. [1] Wilks, S. S., "Determination of sample sizes for setting tolerance limits",
       Annals of Mathematical Statistics 12(1), 1941, pp. 91-96.
.. [2] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991, Ch. 5 (distribution-free statistical intervals) and Table A.17-A.20.
.. [3] David, H. A. and Nagaraja, H. N., "Order Statistics", 3rd ed., Wiley, 2003,
       Sec. 2.2 (distribution of F(X_(k))).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from pipeline.errors import InputError

__all__ = [
    "Sample",
    "cases_required",
    "confidence_of_rank",
    "tolerance_lower_index",
    "tolerance_lower_limit",
    "tolerance_upper_index",
    "tolerance_upper_limit",
]


def _check_probability(name: str, value: float) -> None:
    if not (0.0 < value < 1.0):
        raise InputError(f"{name}: expected a probability strictly between 0 and 1, got {value!r}")


def confidence_of_rank(n: int, p: float, rank_from_top: int = 1) -> float:
    """Confidence that the ``rank_from_top``-th largest of ``n`` cases bounds the p-quantile.

    Parameters
    ----------
    n : int
        Number of independent cases [-].
    p : float
        Content: the fraction of the population to be bounded, in (0, 1) [-].
    rank_from_top : int, default 1
        Rank of the order statistic counted from the top; 1 is the maximum [-].

    Returns
    -------
    float
        P(F(X_(n - r + 1)) >= p) = P(Binom(n, 1 - p) >= r) [-]; 0 when r > n.

    Notes
    -----
    Evaluated as the binomial survival function in ``1 - p`` so that contents close to 1
    (e.g. 0.99865) keep full relative precision [1].
    """
    _check_probability("p", p)
    n = int(n)
    r = int(rank_from_top)
    if r < 1:
        raise InputError(f"rank_from_top: expected an integer >= 1, got {rank_from_top!r}")
    if r > n:
        return 0.0
    # Imported here: scipy.stats takes 0.45 s to load, which every stage that reads an
    # experiment would pay at start for a function that only some of them call.
    from scipy import stats

    return float(stats.binom.sf(r - 1, n, 1.0 - p))


@functools.lru_cache(maxsize=1024)
def tolerance_upper_index(n: int, p: float, confidence: float) -> int | None:
    """Smallest rank k (1-based, from the bottom) whose X_(k) is an upper tolerance limit.

    Parameters
    ----------
    n : int
        Number of independent cases [-].
    p : float
        Content of the limit, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].

    Returns
    -------
    int or None
        The smallest k with P(Binom(n, p) <= k - 1) >= confidence [1], [2]; None when even
        the maximum (k = n) does not reach the confidence, i.e. when 1 - p**n < confidence.
        A function of its arguments alone: remembered, since an envelope asks for the same
        (n, p, confidence) for every quantity.
    """
    _check_probability("p", p)
    _check_probability("confidence", confidence)
    n = int(n)
    if n < 1 or confidence_of_rank(n, p, 1) < confidence:
        return None
    # P(Binom(n, p) <= k - 1) = P(Binom(n, 1 - p) >= n - k + 1): with r = n - k + 1 the
    # confidence falls as r grows, so the largest admissible r gives the smallest k.
    # binom.ppf gives a first guess; the exact sf decides (ppf can be off by one).
    from scipy import stats  # see confidence_of_rank

    r = int(stats.binom.ppf(1.0 - confidence, n, 1.0 - p))
    r = min(max(r, 1), n)
    while r > 1 and confidence_of_rank(n, p, r) < confidence:
        r -= 1
    while r < n and confidence_of_rank(n, p, r + 1) >= confidence:
        r += 1
    return n - r + 1


def tolerance_lower_index(n: int, p: float, confidence: float) -> int | None:
    """Largest rank k (1-based, from the bottom) whose X_(k) is a lower tolerance limit.

    X_(k) is exceeded by at least the fraction ``p`` of the population with the given
    confidence; by symmetry k = n + 1 - ``tolerance_upper_index(n, p, confidence)`` [2].

    Parameters
    ----------
    n : int
        Number of independent cases [-].
    p : float
        Content of the limit, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].

    Returns
    -------
    int or None
        The rank, or None when there are too few cases.
    """
    k = tolerance_upper_index(n, p, confidence)
    return None if k is None else int(n) + 1 - k


def finite_values(values: np.ndarray, name: str = "values") -> np.ndarray:
    """``values`` as a flat float array, refusing NaN and infinities (failed cases must be
    separated before any statistic is taken, not silently dropped)."""
    x = np.asarray(values, dtype=float).ravel()
    bad = ~np.isfinite(x)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{name}: {int(bad.sum())} non-finite entries (first at index {first}); expected "
            "finite numbers (separate failed cases first, e.g. with split_by_status)"
        )
    return x


class Sample:
    """Finite values with their sorted copy and their moments, each computed once.

    The statistics of one quantity (percentiles, their intervals, tolerance limits, the
    moments of the values and of their logarithms) read the same order statistics and the
    same means many times; with a :class:`Sample` they are read from one sort, and each
    moment is the same expression as on the plain array (the same numbers, bit for bit).

    Parameters
    ----------
    values : array_like
        Finite values [any unit] (refused otherwise, :func:`finite_values`).
    """

    def __init__(self, values: np.ndarray) -> None:
        self.values = finite_values(values)
        self.sorted = np.sort(self.values)
        self.size = int(self.values.size)

    def order_statistic(self, k: int) -> float:
        """X_(k), the k-th smallest value (1-based) [unit of the values]."""
        return float(self.sorted[k - 1])

    @functools.cached_property
    def mean(self) -> float:
        """Mean of the values [unit of the values]; NaN when empty."""
        return float(self.values.mean()) if self.size else math.nan

    @functools.cached_property
    def std(self) -> float:
        """Sample standard deviation (ddof = 1) [unit of the values]; NaN below 2 values."""
        return float(self.values.std(ddof=1)) if self.size > 1 else math.nan

    @functools.cached_property
    def positive(self) -> bool:
        """Whether every value is > 0 (and there is one)."""
        return self.size > 0 and bool(self.sorted[0] > 0.0)

    @functools.cached_property
    def logs(self) -> np.ndarray | None:
        """ln of the values, in their order; None unless all are > 0."""
        return np.log(self.values) if self.positive else None

    @functools.cached_property
    def log_mean(self) -> float:
        """Mean of ln(values) [ln of the unit]; NaN where :attr:`logs` is None."""
        return float(self.logs.mean()) if self.logs is not None else math.nan

    @functools.cached_property
    def log_std(self) -> float:
        """Standard deviation (ddof = 1) of ln(values); NaN below 2 values or without logs."""
        return float(self.logs.std(ddof=1)) if self.logs is not None and self.size > 1 else math.nan


def as_values(values: np.ndarray | Sample) -> np.ndarray:
    """The finite values of an array or of a :class:`Sample` (refusing non-finite ones)."""
    return values.values if isinstance(values, Sample) else finite_values(values)


def order_statistic(values: np.ndarray | Sample, k: int) -> float:
    """X_(k) (1-based) of an array (one partial sort) or of a :class:`Sample` (read)."""
    if isinstance(values, Sample):
        return values.order_statistic(k)
    return float(np.partition(values, k - 1)[k - 1])


def tolerance_upper_limit(
    values: np.ndarray | Sample, p: float, confidence: float, n_exceed: int = 0
) -> float:
    """Distribution-free one-sided upper tolerance limit: an order statistic of ``values``.

    Parameters
    ----------
    values : array_like or Sample
        Finite results of independent cases [any unit; the result has the same].
    p : float
        Content, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].
    n_exceed : int, default 0
        Further cases known only to lie above every value (e.g. failed cases counted as
        exceedances) [-]. They take the top ranks of a sample of ``len(values) + n_exceed``
        cases; the limit exists only if its rank falls on a real value.

    Returns
    -------
    float
        X_(k) with k = ``tolerance_upper_index(n, p, confidence)`` [same unit as values];
        NaN when there are too few cases (see ``cases_required``).
    """
    x = values if isinstance(values, Sample) else finite_values(values)
    n_exceed = int(n_exceed)
    if n_exceed < 0:
        raise InputError(f"n_exceed: expected an integer >= 0, got {n_exceed!r}")
    k = tolerance_upper_index(x.size + n_exceed, p, confidence)
    if k is None or k > x.size:
        return math.nan
    return order_statistic(x, k)


def tolerance_lower_limit(values: np.ndarray, p: float, confidence: float) -> float:
    """Distribution-free one-sided lower tolerance limit (mirror of the upper one).

    Parameters
    ----------
    values : array_like
        Finite results of independent cases [any unit; the result has the same].
    p : float
        Content: the fraction of the population that exceeds the limit, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].

    Returns
    -------
    float
        X_(n + 1 - k) [same unit as values]; NaN when there are too few cases.
    """
    x = finite_values(values)
    k = tolerance_lower_index(x.size, p, confidence)
    if k is None:
        return math.nan
    return float(np.partition(x, k - 1)[k - 1])


@functools.lru_cache(maxsize=256)
def cases_required(p: float, confidence: float, rank_from_top: int = 1) -> int:
    """Smallest number of cases for which the r-th largest is a (p, confidence) upper limit.

    Parameters
    ----------
    p : float
        Content, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].
    rank_from_top : int, default 1
        Rank counted from the top; 1 is the maximum [-].

    Returns
    -------
    int
        The smallest n with P(Binom(n, 1 - p) >= r) >= confidence [1], [2]. For r = 1 this
        is ceil(ln(1 - confidence) / ln p): 59 for 95 %/95 %, 230 for 99 %/90 %,
        299 for 99 %/95 %. A two-sided interval from the r-th smallest to the s-th largest
        needs ``cases_required(p, confidence, r + s)``.
    """
    _check_probability("p", p)
    _check_probability("confidence", confidence)
    r = int(rank_from_top)
    if r < 1:
        raise InputError(f"rank_from_top: expected an integer >= 1, got {rank_from_top!r}")
    # The confidence grows monotonically with n: bracket by doubling, then bisect.
    lo = r - 1  # confidence_of_rank(lo) == 0 < confidence
    hi = max(r, int(math.ceil(math.log1p(-confidence) / math.log(p))))
    while confidence_of_rank(hi, p, r) < confidence:
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if confidence_of_rank(mid, p, r) >= confidence:
            hi = mid
        else:
            lo = mid
    return hi
