"""The design load: which statistic it is, how many cases it needs, how it converges and
whether it is physically plausible.

The design load of an experiment is one statistic, always the same: the one-sided upper
tolerance limit by order statistics with content 99.865 % (the one-sided 3-sigma point of
a normal distribution) at 90 % confidence, over every case run, each failed case counted
as a load above the limit (``tl_99_865_90_failures_as_exceedances`` in the key grammar of
:mod:`pipeline.stats.keys`). That is the conservative reading: a case that did not give a
load may hide a high one, and nothing shows it did not. The same limit over the inflated
cases alone (``tl_99_865_90``, ``design_load_inflated_only_N``) is given beside it.

It exists only from ``cases_required(DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE)`` cases
on (:func:`pipeline.stats.order_statistics.cases_required`: the largest of n values
bounds the 99.865 % quantile with 90 % confidence once 1 - 0.99865**n >= 0.9), and only
while the failures do not take its rank themselves (more than the 0.135 % of cases the
limit allows above it, at 90 % confidence). Otherwise there is no design load: null, with
the reason; no other statistic stands in under its name.

Convergence (:func:`design_load_convergence`): the limit from the first N/4, N/2 and N
cases. Where N/4 or N/2 differs from N by more than :data:`CONVERGENCE_TOLERANCE`, the
run is too short for its tail; an order statistic's spread falls about as 1/sqrt(N), so
about N (spread / tolerance)^2 cases would do.

Reefed openings (docs/reefing.md): the model-form evidence was fitted on unreefed tests,
each an opening from bag strip (r0) at line-stretch speed to full inflation. It carries to
none of a reefed opening's stages (:data:`REEFED_STAGE_EVIDENCE`,
:data:`FULL_STAGE_EVIDENCE`), so a reefed experiment has no design load, overall or per
stage (:data:`REEFED_NO_DESIGN_LOAD_REASON`): its loads are the model's own, under the same
statistic (``design_load_model_only_N``, and per stage in envelope.json's ``stages``).

Plausibility (:data:`C_X_PLAUSIBLE_MAX`): Knacke's manual gives opening-load factors C_x
up to about 1.8-2 for infinite-mass openings (the highest; finite-mass openings are
lower) [1, Ch. 5]. A design load is a 99.865 %/90 % bound that includes the model's
scatter against tests: with that scatter near 0.3 in ln (the disk-gap-band residuals of
the test data), 3 sigma is a factor exp(0.9) = 2.5 on the typical opening. A design C_x
above 2 x 2.5 = 5 is therefore above anything the published openings and their scatter
support, and the headline flags it.

References
----------
.. [1] Knacke, T. W., "Parachute Recovery Systems Design Manual", NWC TP 6575, Naval
       Weapons Center, China Lake, 1992 (Para Publishing, 1992), Ch. 5.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from pipeline.stats.keys import FAILURES_AS_EXCEEDANCES, tolerance_key
from pipeline.stats.order_statistics import cases_required, tolerance_upper_index, tolerance_upper_limit

__all__ = [
    "DESIGN_LOAD_BASIS",
    "DESIGN_LOAD_CONFIDENCE",
    "DESIGN_LOAD_CONTENT",
    "DESIGN_LOAD_STATISTIC",
    "DESIGN_LOAD_INFLATED_ONLY_STATISTIC",
    "FULL_STAGE_EVIDENCE",
    "REEFED_NO_DESIGN_LOAD_REASON",
    "REEFED_STAGE_EVIDENCE",
    "CONVERGENCE_TOLERANCE",
    "C_X_PLAUSIBLE_MAX",
    "design_load_cases_required",
    "design_load_convergence",
    "design_load_value",
]

#: Content of the design-load tolerance limit [-].
DESIGN_LOAD_CONTENT = 0.99865
#: Confidence of the design-load tolerance limit [-].
DESIGN_LOAD_CONFIDENCE = 0.90
#: The order-statistic limit of the design load over the inflated cases: ``tl_99_865_90``.
DESIGN_LOAD_INFLATED_ONLY_STATISTIC = tolerance_key(100 * DESIGN_LOAD_CONTENT, 100 * DESIGN_LOAD_CONFIDENCE)
#: The summary key of the design load: ``tl_99_865_90_failures_as_exceedances``.
DESIGN_LOAD_STATISTIC = tolerance_key(100 * DESIGN_LOAD_CONTENT, 100 * DESIGN_LOAD_CONFIDENCE,
                                      FAILURES_AS_EXCEEDANCES)
#: The design load's basis in words.
DESIGN_LOAD_BASIS = ("one-sided upper tolerance limit by order statistics over every case run, each failed case "
                     "counted as a load above it (the conservative reading): at least 99.865 % (3 sigma) of "
                     "openings below it, with 90 % confidence")
#: Why the model-form evidence does not carry to a reefed stage's peak.
REEFED_STAGE_EVIDENCE = ("no design load for a reefed stage: the model-form evidence (the type's residuals or "
                         "reconstructions) was fitted on unreefed openings, and no reefed test is in the test data, so "
                         "the model's error for a canopy held by a reefing line is not known (the reefed model is not "
                         "validated: docs/reefing.md); the stage's loads are the model's own")
#: Why it does not carry to the full stage after the last disreef either.
FULL_STAGE_EVIDENCE = ("no design load for the full stage after disreef: it is the unreefed model, but started from a "
                       "reefed state (r_c = r_r at rest, at the speed the reefed stages left) where every test of the "
                       "evidence starts from bag strip (r0) at line-stretch speed; no disreefed opening is in the test "
                       "data, and the residuals cannot say how the model's error changes with that start, so the "
                       "evidence does not carry; the stage's loads are the model's own")
#: Why a reefed experiment has no overall design load.
REEFED_NO_DESIGN_LOAD_REASON = ("a reefed opening: the model-form evidence, fitted on unreefed openings, carries to "
                                "none of its stages (envelope.json's stages); the loads are the model's own "
                                "(design_load_model_only_N, and per stage)")
#: Largest relative difference of the design load at N/4 and N/2 cases from that at N [-].
CONVERGENCE_TOLERANCE = 0.05
#: A design load whose opening-load factor C_x exceeds this is flagged implausible [-]
#: (module notes).
C_X_PLAUSIBLE_MAX = 5.0


def design_load_cases_required() -> int:
    """Smallest number of successful cases for which the design load exists.

    Returns
    -------
    int
        ``cases_required(DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE)`` [-]: the smallest n
        with 1 - 0.99865**n >= 0.90.
    """
    return cases_required(DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE)


def design_load_value(inflated_values: np.ndarray, n_failed: int) -> tuple[float | None, str | None]:
    """The design load of a sample, or why there is none.

    Parameters
    ----------
    inflated_values : the load of each inflated case [any unit], finite.
    n_failed : the cases that did not give a load, counted as exceedances [-].

    Returns
    -------
    (value [unit of the values], None), or (None, the reason): too few cases, or the
    failures alone take the limit's rank.
    """
    x = np.asarray(inflated_values, dtype=float)
    total = int(x.size) + int(n_failed)
    needed = design_load_cases_required()
    if total < needed:
        return None, (f"too few cases for the design load ({DESIGN_LOAD_STATISTIC}): {total} run "
                      f"({x.size} inflated), and the 99.865 %/90 % order-statistic limit needs at least {needed}")
    value = tolerance_upper_limit(x, DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE, n_exceed=int(n_failed))
    if math.isfinite(value):
        return float(value), None
    k = tolerance_upper_index(total, DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE)
    rank = total - int(k) + 1 if k is not None else total
    return None, (f"the failures alone exceed the 0.135 % of cases the design load allows above it: {n_failed} of "
                  f"{total} cases failed ({100.0 * n_failed / total:.3g} %), and counted as exceedances (the "
                  f"conservative reading) they take the limit's rank (rank {rank} from the top of {total} cases)")


def design_load_convergence(inflated: np.ndarray, values: np.ndarray) -> dict[str, Any]:
    """The design load from the first N/4, N/2 and N cases, and whether they agree.

    Parameters
    ----------
    inflated : bool per case, in case order: the case gave a load.
    values : the load of each case [any unit] (read where ``inflated``).

    Returns
    -------
    dict: ``n_cases`` (N/4, N/2, N), ``design_load`` (one value or None each),
    ``relative_spread`` (the largest |DL(m) / DL(N) - 1| over the sizes with a value; None
    without two), ``tolerance`` (:data:`CONVERGENCE_TOLERANCE`), ``converged`` (True,
    False, or None when it cannot be checked), ``cases_suggested`` (where not converged
    or not checkable: about how many cases would do, a power of two) and ``note``.
    """
    ok = np.asarray(inflated, dtype=bool)
    x = np.asarray(values, dtype=float)
    n = int(ok.size)
    sizes = [n // 4, n // 2, n]
    loads = []
    for m in sizes:
        loads.append(design_load_value(x[:m][ok[:m]], int(m - ok[:m].sum()))[0] if m else None)
    out: dict[str, Any] = {"n_cases": sizes, "design_load": loads, "tolerance": CONVERGENCE_TOLERANCE}
    full = loads[-1]
    spreads = [abs(v / full - 1.0) for v in loads[:-1] if v is not None] if full else []
    needed = design_load_cases_required()
    if not spreads:
        out.update(relative_spread=None, converged=None,
                   cases_suggested=_power_of_two(4 * needed),
                   note=(f"not checkable: N/2 = {n // 2} cases give no design load (it needs {needed}); "
                         f"about {_power_of_two(4 * needed)} cases allow the check at N/4"))
        return out
    spread = max(spreads)
    converged = spread <= CONVERGENCE_TOLERANCE
    out.update(relative_spread=spread, converged=bool(converged))
    if converged:
        out.update(cases_suggested=None,
                   note=f"the limit at N/4, N/2 and N agrees within {100 * CONVERGENCE_TOLERANCE:g} %")
    else:
        suggested = _power_of_two(n * (spread / CONVERGENCE_TOLERANCE) ** 2)
        out.update(cases_suggested=suggested,
                   note=(f"the run is too short for its tail: the limit at N/4 or N/2 differs from that at "
                         f"N by {100 * spread:.3g} % (tolerance {100 * CONVERGENCE_TOLERANCE:g} %); about "
                         f"{suggested} cases would do (the spread of an order statistic falls as 1/sqrt(N))"))
    return out


def _power_of_two(n: float) -> int:
    return 1 << max(int(math.ceil(n)) - 1, 0).bit_length()
