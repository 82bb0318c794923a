"""What more tests would buy: the design load expected against the number of tests of the
parachute type, at today's estimates.

The force factor of a type with n tests has the predictive law (``docs/model_form.md``)

    ln F = m + s sqrt(1 + 1/n) T_nu,    nu = nu_0 + (n - n_0),

m the type's location (the favourable-bias rule applied), s the scatter of the residuals
about each type's own mean pooled over the types, n_0 and nu_0 today's number of force
tests of the type and degrees of freedom: each further test of the type adds one to both
[1]. At today's m and s, more tests narrow the factor only through sqrt(1 + 1/n) and the
Student-t's tail; the scatter itself is the model's and stays.

The design load at n tests is the design-load statistic
(:func:`pipeline.stats.design_load.design_load_value`: failures counted as exceedances) of
the cases' model-only peaks times a factor drawn from that law. The model-only peaks are
held as they are (their conditions, and under the reconstruction scheme their C_R / C_D
draws, which more tests would narrow as well: so the curve is conservative). The factors
come from one stream of uniforms shared by every n (common random numbers), so that the
curve shows the effect of n and not the draw; at today's n it reproduces the run's own
design load within its Monte Carlo error, not to the bit.

References
----------
.. [1] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991, Ch. 4 (prediction interval of one future observation, with the
       pooled variance's degrees of freedom).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import special

from pipeline.stats.design_load import DESIGN_LOAD_CONFIDENCE, DESIGN_LOAD_CONTENT, design_load_value
from pipeline.stats.order_statistics import tolerance_upper_index

#: Numbers of tests of the type at which the design load is evaluated [-].
TEST_COUNTS: tuple[int, ...] = (2, 3, 5, 10, 20, 30, 100)


def force_factor_law(record: Mapping[str, Any]) -> tuple[float, float, float, int] | None:
    """Today's law of ln(force factor) from an experiment's model-form record.

    Parameters
    ----------
    record : mapping
        ``experiment.json``'s ``model_form`` (scheme ``reconstruction`` or
        ``residual_factor``, applied).

    Returns
    -------
    (m, s, nu_0, n_0) or None
        Location m [-], the scatter s without the sqrt(1 + 1/n_0) of today's n_0 tests [-],
        the degrees of freedom nu_0 [-] and n_0 [-]; None where the record applies no
        factor or does not say its number of force tests.
    """
    if not record.get("applied"):
        return None
    force = (record.get("factors") or {}).get("force") or {}
    n0 = force.get("n")
    if not isinstance(n0, int) or n0 < 1:
        return None
    if record.get("scheme") == "reconstruction":
        law = record["distribution"]
        m, scale, nu = float(law["location"][1]), float(law["scale"][1][1]), float(law["df"])
        s = math.sqrt(scale / (1.0 + 1.0 / n0))
    else:
        m, nu = -float(force["bias_log"]), float(force["df"])
        s = float(force["sigma_log"]) / math.sqrt(1.0 + 1.0 / n0)
    return m, s, nu, n0


#: Uniforms at which the factor law is evaluated to bracket each case's factor: a uniform
#: grid, dense towards 1 where the upper tail lies (1 - 2^-k), and 1.
_U_GRID = np.unique(np.concatenate([np.linspace(0.0, 1.0, 4097), 1.0 - np.exp2(-np.arange(12.0, 53.0, 0.5))]))
#: Relative margin on the bracket's ends: scipy's Student-t quantile is found by a root
#: finder, so its monotonicity in u is trusted to this, and one grid cell more each side.
_BRACKET_MARGIN = 1e-6


def factored_loads_at_the_top(peaks: np.ndarray, u: np.ndarray, cell: np.ndarray, m: float, scale: float,
                              nu: float, n_failed: int) -> np.ndarray:
    """Loads peaks x exp(m + scale T_nu^-1(u)) exact where they can reach the design
    load's rank, a lower bound below it elsewhere: the design-load statistic of the result
    is that of the exact loads, to the bit, at the cost of the Student-t quantile of a few
    cases instead of all.

    The factor is increasing in u; on the grid cell of each u it lies between the law at
    the cell's ends (one cell more each side, and a relative margin). The r-th largest of
    the lower bounds (r the design load's rank from the top) is at most the r-th largest
    load; a case whose upper bound is below it is below that load and does not set it, so
    its load is left at its lower bound; the others are computed exactly.

    Parameters
    ----------
    peaks : the inflated cases' model-only peak forces [N].
    u : their uniforms (in [0, 1)); cell : each u's cell of ``_U_GRID``.
    m, scale, nu : the law of ln(factor): location, scale and degrees of freedom [-].
    n_failed : the failed cases, counted as exceedances [-].

    Returns
    -------
    numpy.ndarray: one load per inflated case [N].
    """
    with np.errstate(over="ignore"):  # an end beyond the float range is inf: a bracket that admits its cases
        law = np.exp(m + scale * special.stdtrit(nu, _U_GRID))  # scipy.stats.t.ppf's own function
    law[0], law[-1] = 0.0, math.inf  # the factor's ends at u = 0 and 1 (stdtrit gives inf at both)
    last = _U_GRID.size - 1
    lower = peaks * law[np.maximum(cell - 1, 0)] * (1.0 - _BRACKET_MARGIN)
    k = tolerance_upper_index(peaks.size + n_failed, DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE)
    if k is None or k > peaks.size:
        return lower  # no design load: its reason does not depend on the loads
    threshold = np.partition(lower, k - 1)[k - 1]
    with np.errstate(invalid="ignore"):  # a peak of 0 times an infinite end
        upper = peaks * law[np.minimum(cell + 2, last)] * (1.0 + _BRACKET_MARGIN)
    exact = ~(upper < threshold)
    loads = lower.copy()
    loads[exact] = peaks[exact] * np.exp(m + scale * special.stdtrit(nu, u[exact]))
    return loads


def design_load_by_test_count(peak_force_model_N: np.ndarray, inflated: np.ndarray, record: Mapping[str, Any],
                              test_counts: Sequence[int] = TEST_COUNTS, seed: int = 0) -> list[dict[str, Any]]:
    """The design load expected at each number of tests of the type (module notes).

    Parameters
    ----------
    peak_force_model_N : numpy.ndarray
        Each case's model-only peak force [N]; any value where the case failed.
    inflated : numpy.ndarray of bool
        Whether each case inflated (the others count as exceedances).
    record : mapping
        The experiment's model-form record (:func:`force_factor_law`).
    test_counts : sequence of int
        Numbers of tests n >= 2 [-]; today's n_0 is added.
    seed : int
        Seed of the factors' uniforms [-].

    Returns
    -------
    list of dict
        Per n, ascending: ``n_tests``, ``today`` (n = n_0), ``df``, ``force_factor_p99865``
        (the factor law's 99.865 % quantile [-]), ``design_load_N`` [N] (None where the
        statistic does not exist) and ``reason``; empty where the record applies no factor.
    """
    law = force_factor_law(record)
    if law is None:
        return []
    m, s, nu0, n0 = law
    ok = np.asarray(inflated, dtype=bool)
    peaks = np.asarray(peak_force_model_N, dtype=float)[ok]
    u = np.random.default_rng(seed).random(peaks.size)
    cell = np.searchsorted(_U_GRID, u, side="right") - 1  # _U_GRID[cell] <= u < _U_GRID[cell + 1]
    rows = []
    for n in sorted({int(k) for k in test_counts if int(k) >= 2} | {n0}):
        nu = nu0 + (n - n0)
        scale = s * math.sqrt(1.0 + 1.0 / n)
        loads = factored_loads_at_the_top(peaks, u, cell, m, scale, nu, int((~ok).sum()))
        value, reason = design_load_value(loads, int((~ok).sum()))
        rows.append({"n_tests": n, "today": n == n0, "df": nu,
                     "force_factor_p99865": math.exp(m + scale * float(special.stdtrit(nu, DESIGN_LOAD_CONTENT))),
                     "design_load_N": value, "reason": reason})
    return rows
