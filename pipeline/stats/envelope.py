"""Load envelopes: summary statistics, tolerance limits and percentile confidence intervals.

All functions take the finite results of independent cases (e.g. the peak opening load
of each Monte Carlo case, in newtons) and return numbers in the unit of the input.

Percentile definition
---------------------
Point estimates of percentiles use numpy's default ``method="linear"`` (Hyndman and Fan
type 7 [3]): the value at rank h = (n - 1) q + 1, interpolated linearly between the order
statistics either side. It is the default of numpy, pandas and R, so anyone can reproduce
a reported number with one call; it is continuous in the data; and for the several
thousand cases an envelope uses, the difference from the other definitions (types 4-9)
is a fraction of the sampling error. Tolerance limits and confidence intervals, by
contrast, are never interpolated: they are order statistics or parametric formulas
whose coverage is known.

Failed cases
------------
A case that did not give a load (the canopy did not inflate, the integrator gave up)
has no value to put in a distribution. ``split_by_status`` separates the successful
cases' values from the others and counts each status; the statistics here then describe
the *conditional* distribution of the load given a successful case, and ``summarize``
reports ``n_failed`` and ``failure_fraction`` beside them so that the conditioning is
visible. If instead every failure is to be treated as an exceedance (a load above any
limit, the conservative reading), the unconditional p-quantile is the conditional
quantile at level p / (1 - f) for a failure fraction f, which does not exist when
f >= 1 - p; its distribution-free upper tolerance limit is
``tolerance_upper_limit(ok_values, p, confidence, n_exceed=n_failed)``: the failures
take the top ranks of the full sample, and the limit is NaN if its rank falls on one.

References
----------
.. [1] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991, Sec. 4.6 (normal tolerance factors) and Ch. 5 (distribution-free
       intervals for quantiles).
.. [2] Owen, D. B., "Factors for one-sided tolerance limits and for variables sampling
       plans", Sandia Corporation Monograph SCR-607, 1963; Natrella, M. G.,
       "Experimental Statistics", NBS Handbook 91, 1963, Table A-7.
.. [3] Hyndman, R. J. and Fan, Y., "Sample quantiles in statistical packages",
       The American Statistician 50(4), 1996, pp. 361-365.
.. [4] Efron, B. and Tibshirani, R. J., "An Introduction to the Bootstrap", Chapman &
       Hall, 1993, Ch. 13 (percentile interval).
.. [5] Wilks, S. S., "Determination of sample sizes for setting tolerance limits",
       Annals of Mathematical Statistics 12(1), 1941, pp. 91-96.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from pipeline.errors import InputError
from pipeline.stats.existence import moments_exist
from pipeline.stats.keys import cases_required_key, percentile_key, tolerance_key
from pipeline.stats.order_statistics import (
    Sample,
    as_values,
    cases_required,
    finite_values,
    tolerance_upper_limit,
)
from pipeline.stats.status import split_by_status, status_counts, values_with_status

__all__ = [
    "DEFAULT_PERCENTILES",
    "Sample",
    "DEFAULT_TOLERANCE",
    "MAX_N_BOOTSTRAP",
    "bootstrap_percentile_ci",
    "convergence",
    "lognormal_upper_tolerance_limit",
    "normal_tolerance_factor",
    "normal_upper_tolerance_limit",
    "percentile_ci_order_statistics",
    "split_by_status",
    "status_counts",
    "summarize",
    "values_with_status",
]

DEFAULT_PERCENTILES: tuple[float, ...] = (50.0, 90.0, 95.0, 99.0, 99.865)
#: (content, confidence) pairs of the one-sided upper tolerance limits in ``summarize``.
#: 99.865 % is the one-sided 3-sigma point of a normal distribution.
DEFAULT_TOLERANCE: tuple[tuple[float, float], ...] = ((0.99, 0.90), (0.99, 0.95), (0.99865, 0.90))
#: Above this many cases ``bootstrap_percentile_ci`` returns the order-statistic interval.
MAX_N_BOOTSTRAP = 50_000
# Bootstrap resamples are drawn in blocks of at most this many values (int64 indices plus
# float64 values: 64 MiB), whatever n and n_boot are.
_BLOCK_ELEMENTS = 1 << 22


@functools.lru_cache(maxsize=256)
def normal_tolerance_factor(n: int, p: float, confidence: float) -> float:
    """Exact one-sided normal tolerance factor k: mean + k s bounds the p-quantile.

    Parameters
    ----------
    n : int
        Sample size (at least 2) [-].
    p : float
        Content, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].

    Returns
    -------
    float
        k = t'_{confidence}(n - 1, z_p sqrt(n)) / sqrt(n), with t' the quantile of the
        noncentral t distribution and z_p the standard normal p-quantile [1, Sec. 4.6],
        [2]; NaN for n < 2. Remembered (a function of its arguments alone).
    """
    n = int(n)
    if n < 2:
        return math.nan
    z_p = stats.norm.ppf(p)
    return float(stats.nct.ppf(confidence, n - 1, z_p * math.sqrt(n)) / math.sqrt(n))


def normal_upper_tolerance_limit(values: np.ndarray | Sample, p: float, confidence: float) -> float:
    """One-sided upper tolerance limit assuming a normal distribution: mean + k s.

    Parameters
    ----------
    values : array_like or Sample
        Finite results of independent cases [any unit].
    p : float
        Content, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].

    Returns
    -------
    float
        mean + k s with s the sample standard deviation (ddof = 1) and k from
        ``normal_tolerance_factor`` [same unit]; NaN for fewer than 2 cases.
    """
    x = values if isinstance(values, Sample) else Sample(values)
    if x.size < 2:
        return math.nan
    return _normal_limit(x.mean, x.std, x.size, p, confidence)


def _normal_limit(mean: float, std: float, n: int, p: float, confidence: float) -> float:
    return float(mean + normal_tolerance_factor(n, p, confidence) * std)


def lognormal_upper_tolerance_limit(values: np.ndarray | Sample, p: float, confidence: float) -> float:
    """One-sided upper tolerance limit assuming a lognormal distribution.

    The normal limit of ln(values), transformed back: exp(m + k s) with m, s the mean and
    standard deviation (ddof = 1) of the logarithms. Quantiles are invariant under the
    monotone transform, so the coverage statement carries over exactly [1].

    Parameters
    ----------
    values : array_like or Sample
        Finite, positive results of independent cases [any unit].
    p : float
        Content, in (0, 1) [-].
    confidence : float
        Confidence level, in (0, 1) [-].

    Returns
    -------
    float
        The limit [same unit]; NaN for fewer than 2 cases or when any value is <= 0
        (the lognormal model does not apply).
    """
    x = values if isinstance(values, Sample) else Sample(values)
    if x.size < 2 or not x.positive:
        return math.nan
    return float(np.exp(_normal_limit(x.log_mean, x.log_std, x.size, p, confidence)))


def summarize(
    values: np.ndarray | Sample,
    percentiles: Sequence[float] = DEFAULT_PERCENTILES,
    n_failed: int = 0,
    tolerance: Sequence[tuple[float, float]] = DEFAULT_TOLERANCE,
    factor_df: float = math.inf,
) -> dict[str, float | int]:
    """Summary of a load distribution: moments, percentiles and upper tolerance limits.

    Parameters
    ----------
    values : array_like or Sample
        Finite results of the successful cases [any unit, e.g. N].
    percentiles : sequence of float, default (50, 90, 95, 99, 99.865)
        Percentiles to estimate [%]; numpy's linear definition (Hyndman-Fan type 7, see
        the module notes).
    n_failed : int, default 0
        Number of failed cases left out of ``values`` (see ``split_by_status``) [-].
    tolerance : sequence of (float, float), default ((0.99, 0.90), (0.99, 0.95), (0.99865, 0.90))
        (content, confidence) pairs of the one-sided upper tolerance limits [-].
    factor_df : float, default inf
        Degrees of freedom of a log-Student-t factor the values carry [-]
        (:mod:`pipeline.stats.existence`). For a finite df the statistics whose population
        value does not exist are not computed: ``mean``, ``std`` and the normal limits
        never, the lognormal limits (moments of ln) unless df > 2.

    Returns
    -------
    dict
        Keys, with values in the unit of ``values`` unless stated:

        - ``n`` (successful cases), ``n_failed``, ``failure_fraction`` = n_failed /
          (n + n_failed) [-];
        - ``mean``, ``std`` (ddof = 1), ``min``, ``max``;
        - ``p50``, ``p90``, ... one per percentile (99.865 gives ``p99_865``);
        - for each (p, confidence), e.g. (0.99, 0.90): ``tl_99_90``, the distribution-free
          limit by order statistics [5] (NaN when there are too few cases),
          ``n_required_99_90``, the number of cases that limit needs with the maximum
          (always present, so that summaries tabulate with the same columns) [-],
          ``tl_99_90_normal`` (mean + k s, exact noncentral-t factor [1], [2]) and
          ``tl_99_90_lognormal`` (the same on ln values; NaN unless all values > 0).

        Statistics that need more cases than there are (e.g. ``std`` of one case) are NaN.
    """
    x = values if isinstance(values, Sample) else Sample(values)
    n = x.size
    n_failed = int(n_failed)
    if n_failed < 0:
        raise InputError(f"n_failed: expected an integer >= 0, got {n_failed!r}")
    moments, log_moments = moments_exist(factor_df, 2), moments_exist(factor_df, 2, log=True)
    total = n + n_failed
    out: dict[str, float | int] = {
        "n": n,
        "n_failed": n_failed,
        "failure_fraction": n_failed / total if total else math.nan,
    }
    if moments:
        out.update(mean=x.mean, std=x.std)
    out.update(min=float(x.sorted[0]) if n else math.nan, max=float(x.sorted[-1]) if n else math.nan)
    qs = [float(q) for q in percentiles]
    # the order statistics are those of the values: the sorted copy gives the same numbers
    est = np.percentile(x.sorted, qs) if n else np.full(len(qs), math.nan)
    for q, v in zip(qs, np.atleast_1d(est)):
        out[percentile_key(q)] = float(v)
    for p, conf in tolerance:
        key = tolerance_key(100 * p, 100 * conf)
        out[key] = tolerance_upper_limit(x, p, conf) if n else math.nan
        out[cases_required_key(100 * p, 100 * conf)] = cases_required(p, conf)
        if moments:
            out[tolerance_key(100 * p, 100 * conf, "normal")] = normal_upper_tolerance_limit(x, p, conf)
        if log_moments:
            out[tolerance_key(100 * p, 100 * conf, "lognormal")] = lognormal_upper_tolerance_limit(x, p, conf)
    return out


def _binom_cdf(k: int, n: int, q: float) -> float:
    return float(stats.binom.cdf(k, n, q)) if k >= 0 else 0.0


def percentile_ci_order_statistics(
    values: np.ndarray, q: float, confidence: float = 0.95
) -> tuple[float, float]:
    """Distribution-free confidence interval of a percentile from two order statistics.

    The number B of cases below the true q-quantile is Binom(n, q/100), so
    P(X_(l) <= x_q < X_(u)) = P(l <= B <= u - 1) exactly for a continuous distribution
    [1, Sec. 5.2]. With alpha = 1 - confidence, l is the largest rank with
    P(B <= l - 1) <= alpha/2 and u the smallest with P(B <= u - 1) >= 1 - alpha/2 (equal
    tails), so the coverage is at least ``confidence`` (above it by the discreteness of B).

    Parameters
    ----------
    values : array_like or Sample
        Finite results of independent cases [any unit].
    q : float
        Percentile, in (0, 100) [%].
    confidence : float, default 0.95
        Confidence level of the two-sided interval, in (0, 1) [-].

    Returns
    -------
    (float, float)
        (X_(l), X_(u)) [same unit]. A side that needs a rank outside 1..n (too few cases
        for an extreme percentile) is NaN.

    Notes
    -----
    Costs one partial sort, so it is the interval of choice for large samples; it is
    what ``bootstrap_percentile_ci`` returns above ``MAX_N_BOOTSTRAP`` cases and what
    ``convergence`` uses by default.
    """
    x = values if isinstance(values, Sample) else finite_values(values)
    n = x.size
    if not (0.0 < q < 100.0):
        raise InputError(f"q: expected a percentile strictly between 0 and 100, got {q!r}")
    if not (0.0 < confidence < 1.0):
        raise InputError(f"confidence: expected a level in (0, 1), got {confidence!r}")
    if n == 0:
        return math.nan, math.nan
    lo_rank, hi_rank = _ci_ranks(int(n), float(q), float(confidence))
    if isinstance(x, Sample):
        part = x.sorted
    else:
        ranks = [r for r in (lo_rank, hi_rank) if 1 <= r <= n]
        part = np.partition(x, [r - 1 for r in ranks]) if ranks else x
    lo = float(part[lo_rank - 1]) if 1 <= lo_rank <= n else math.nan
    hi = float(part[hi_rank - 1]) if 1 <= hi_rank <= n else math.nan
    return lo, hi


@functools.lru_cache(maxsize=1024)
def _ci_ranks(n: int, q: float, confidence: float) -> tuple[int, int]:
    """(l, u) of :func:`percentile_ci_order_statistics` (1-based ranks, possibly outside
    1..n): a function of n, q and the confidence alone, remembered."""
    qf = q / 100.0
    a2 = 0.5 * (1.0 - confidence)
    # binom.ppf gives first guesses; the exact cdf decides (ppf can be off by one).
    lo_rank = int(stats.binom.ppf(a2, n, qf))
    while lo_rank > 0 and _binom_cdf(lo_rank - 1, n, qf) > a2:
        lo_rank -= 1
    while _binom_cdf(lo_rank, n, qf) <= a2:
        lo_rank += 1
    hi_rank = int(stats.binom.ppf(1.0 - a2, n, qf)) + 1
    while hi_rank > 1 and _binom_cdf(hi_rank - 2, n, qf) >= 1.0 - a2:
        hi_rank -= 1
    while _binom_cdf(hi_rank - 1, n, qf) < 1.0 - a2:
        hi_rank += 1
    return lo_rank, hi_rank


def bootstrap_percentile_ci(
    values: np.ndarray | Sample,
    q: float,
    confidence: float = 0.95,
    n_boot: int = 1000,
    seed: int = 0,
    method: str = "percentile",
    max_n_bootstrap: int = MAX_N_BOOTSTRAP,
) -> tuple[float, float]:
    """Bootstrap confidence interval of a percentile (order statistics for large samples).

    Parameters
    ----------
    values : array_like or Sample
        Finite results of independent cases [any unit].
    q : float
        Percentile, in (0, 100) [%]; each resample's estimate uses numpy's linear
        definition, like the point estimate.
    confidence : float, default 0.95
        Confidence level of the two-sided interval, in (0, 1) [-].
    n_boot : int, default 1000
        Number of bootstrap resamples [-].
    seed : int, default 0
        Seed of numpy's default generator (PCG64); the result is a deterministic function
        of the inputs.
    method : {"percentile", "basic", "order_statistics"}, default "percentile"
        "percentile": the alpha/2 and 1 - alpha/2 quantiles of the bootstrap estimates
        [4, Ch. 13]; "basic": those reflected about the estimate (2 theta - upper,
        2 theta - lower); "order_statistics": ``percentile_ci_order_statistics``.
    max_n_bootstrap : int, default 50 000
        Above this many cases the order-statistic interval is returned whatever
        ``method`` says: it is exact, distribution-free and costs one partial sort, while
        the bootstrap costs n_boot * n draws and adds nothing at that size.

    Returns
    -------
    (float, float)
        (lower, upper) [same unit]; NaN for an empty sample.

    Notes
    -----
    Resamples are drawn in blocks of at most 2**22 values, so memory stays bounded
    (about 64 MiB) for any n and n_boot. For small samples and extreme percentiles the
    bootstrap undercovers (a resample can never exceed the sample maximum); the
    order-statistic interval says so by returning NaN instead.
    """
    sample = values if isinstance(values, Sample) else None
    x = as_values(values)
    n = x.size
    if method not in ("percentile", "basic", "order_statistics"):
        raise InputError(
            f"method: expected 'percentile', 'basic' or 'order_statistics', got {method!r}"
        )
    if not (0.0 < q < 100.0):
        raise InputError(f"q: expected a percentile strictly between 0 and 100, got {q!r}")
    if not (0.0 < confidence < 1.0):
        raise InputError(f"confidence: expected a level in (0, 1), got {confidence!r}")
    if n == 0:
        return math.nan, math.nan
    if method == "order_statistics" or n > max_n_bootstrap:
        return percentile_ci_order_statistics(sample if sample is not None else x, q, confidence)
    n_boot = int(n_boot)
    if n_boot < 2:
        raise InputError(f"n_boot: expected at least 2 resamples, got {n_boot!r}")
    rng = np.random.default_rng(seed)
    block = max(1, _BLOCK_ELEMENTS // n)
    estimates = np.empty(n_boot)
    for start in range(0, n_boot, block):
        stop = min(start + block, n_boot)
        idx = rng.integers(0, n, size=(stop - start, n))
        estimates[start:stop] = np.percentile(x[idx], q, axis=1)
    a2 = 0.5 * (1.0 - confidence)
    lo, hi = np.quantile(estimates, [a2, 1.0 - a2])
    if method == "basic":
        theta = float(np.percentile(x, q))
        lo, hi = 2.0 * theta - hi, 2.0 * theta - lo
    return float(lo), float(hi)


def convergence(
    values: np.ndarray,
    q: float,
    n_points: int = 20,
    confidence: float = 0.95,
    ci_method: str = "order_statistics",
    n_min: int = 100,
) -> pd.DataFrame:
    """Percentile estimate and its confidence interval against the number of cases.

    Parameters
    ----------
    values : array_like
        Finite results of independent cases, in the order they were run [any unit];
        each row uses the first N of them.
    q : float
        Percentile, in (0, 100) [%].
    n_points : int, default 20
        Number of sample sizes, log-spaced from ``n_min`` to len(values) (duplicates after
        rounding removed) [-].
    confidence : float, default 0.95
        Confidence level of the interval [-].
    ci_method : {"order_statistics", "percentile", "basic"}, default "order_statistics"
        Interval of ``percentile_ci_order_statistics`` (exact, cheap) or a bootstrap
        interval (``bootstrap_percentile_ci`` with seed 0).
    n_min : int, default 100
        Smallest sample size; smaller samples start at len(values) [-].

    Returns
    -------
    pandas.DataFrame
        Columns ``n_cases`` [-], ``estimate``, ``ci_lo``, ``ci_hi``, ``ci_width`` [same
        unit as values], one row per sample size, increasing.
    """
    x = finite_values(values)
    n = x.size
    if n == 0:
        return pd.DataFrame({c: [] for c in ("n_cases", "estimate", "ci_lo", "ci_hi", "ci_width")})
    start = min(int(n_min), n)
    sizes = np.unique(np.rint(np.geomspace(start, n, max(int(n_points), 1))).astype(np.int64))
    sizes[-1] = n
    rows = []
    for m in sizes:
        prefix = x[:m]
        if ci_method == "order_statistics":
            lo, hi = percentile_ci_order_statistics(prefix, q, confidence)
        else:
            lo, hi = bootstrap_percentile_ci(prefix, q, confidence, method=ci_method)
        rows.append((int(m), float(np.percentile(prefix, q)), lo, hi, hi - lo))
    return pd.DataFrame(rows, columns=["n_cases", "estimate", "ci_lo", "ci_hi", "ci_width"])
