"""Statistics that exist: a load with a log-Student-t factor, and the test a parametric
limit rests on.

With model form, a case's load is the model's times a factor F whose logarithm is
Student-t with df degrees of freedom (or multivariate t). Then F, and the load, have no
mean and no variance for any finite df: E[F] = E[exp(ln F)] diverges for every t. Their
logarithm has: ln(load) = ln(model) + ln F, with ln(model) bounded, has a mean for df > 1
and a variance for df > 2 [1, Sec. 28.2]. So for a factored load:

- ``mean``, ``std`` and the normal tolerance limits of the load are left out, with the
  reason (:data:`NO_MOMENTS_REASON`);
- ``mean_ln`` (df > 1) and ``std_ln`` (df > 2) of ln(load) [ln of the load's unit] are
  given, and the lognormal limits (the normal limits of ln(load)) only for df > 2;
- a df that is missing is taken as 1: no moment at all (the conservative reading).

Which quantities carry such a factor (the envelope's ``FACTORED``): the load and the load
factors under both schemes; the inflation time only under the residual-factor scheme
(its time factor T). Under the reconstruction scheme the inflation time carries none, and
its C_R / C_D, though log-Student-t in its law, leaves every moment of it in place. A case
inflates only between two ratios: below the lower one (0.5035 at the default experiment's
nominal point, under the opening limit 0.538: the canopy's momentum carries it open a
little below the ratio at which it could stay open) it never reaches full inflation
(collapsed, or not inflated by t_max), above the upper one (between 100 and 200 there) the
system stalls first under the force of a faster opening; both are failures, counted as
such. On that range t_i* is bounded: it falls as C_R / C_D rises and tends to a finite
value at the lower end (580.6 there; it does not diverge), and on every inflated case it
is below the integration's t_max besides. A bounded variable has every moment, and so has
its logarithm. The same holds for the model's own force (``peak_force_model_N``), which
grows about as (C_R / C_D)^2 towards the stall but is bounded below it. The df then
decides only how often a case fails at either end, not which moments exist;
:data:`MOMENTS_EXIST_REASON` says so in envelope.json's ``moments_existence``.

A parametric limit is never given without the test of the tail it rests on:
:func:`upper_tail_test` counts the cases above the fitted model's 99 % and 99.865 %
quantiles and compares each count with its Binomial(n, 1 - p) law by the exact binomial
test [2, Sec. 3.1] (``scipy.stats.binomtest``), Bonferroni-combined over the two levels.
With the fitted parameters of several thousand cases the law is exact to well inside the
test's own resolution. Where fewer than :data:`MIN_EXPECTED_EXCEEDANCES` cases are
expected above a level, that level is not tested; with no level left the tail is
untested and the limit is not offered as an alternative.

References
----------
.. [1] Johnson, N. L., Kotz, S. and Balakrishnan, N., "Continuous Univariate
       Distributions", Vol. 2, 2nd ed., Wiley, 1995, Ch. 28 (Student's t: moments of
       order r exist for r < df).
.. [2] Conover, W. J., "Practical Nonparametric Statistics", 3rd ed., Wiley, 1999,
       Sec. 3.1 (the binomial test).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import stats

from pipeline.stats.keys import PARAMETRIC_MODELS, parse_key
from pipeline.stats.order_statistics import Sample

__all__ = [
    "MIN_EXPECTED_EXCEEDANCES",
    "NO_MOMENTS_REASON",
    "TAIL_LEVELS",
    "TAIL_SIGNIFICANCE",
    "TAIL_TEST",
    "MOMENTS_EXIST_REASON",
    "factor_df",
    "existing_statistics",
    "moments_exist",
    "upper_tail_test",
]

#: The tail levels tested (contents p) [-].
TAIL_LEVELS = (0.99, 0.99865)
#: A level is tested only where at least this many cases are expected above it [-]
#: (the usual rule for a count test to have any power).
MIN_EXPECTED_EXCEEDANCES = 5.0
#: The tail is rejected below this Bonferroni-combined p-value [-].
TAIL_SIGNIFICANCE = 0.05
#: The test, in words (the report cites it).
TAIL_TEST = ("exact binomial test of the number of cases above the fitted model's 99 % and 99.865 % "
             "quantiles (Conover, Practical Nonparametric Statistics, 3rd ed., 1999, Sec. 3.1), "
             "Bonferroni over the two levels")
#: Why a factored load has no mean, variance or normal limit.
NO_MOMENTS_REASON = ("the load carries a log-Student-t model-form factor F: F and the load have no mean and "
                     "no variance for any finite degrees of freedom; statistics are given on ln(load) where "
                     "they exist (mean for df > 1, variance and lognormal limits for df > 2)")
#: Why a quantity without a model-form factor keeps its moments (see the module notes).
MOMENTS_EXIST_REASON = ("no model-form factor: a function of the case's inputs, bounded on the cases that "
                        "inflate (under the reconstruction scheme C_R / C_D, log-Student-t in its law, lies on "
                        "every inflated case between the ratio below which the canopy never opens fully and the "
                        "one above which the system stalls, where t_i* and the model's force are bounded); "
                        "every moment exists")
#: Keys a factored load's summary never carries.
_MOMENT_KEYS = ("mean", "std")


def moments_exist(df: float, order: float = 2.0, log: bool = False) -> bool:
    """Whether the moment of order ``order`` of a quantity with a log-Student-t factor
    exists.

    Parameters
    ----------
    df : degrees of freedom of the factor's ln [-]; ``inf`` for a quantity without one.
    order : the moment's order r > 0 [-] (1 the mean, 2 the variance).
    log : the moment of ln(quantity) (True) or of the quantity (False).

    Returns
    -------
    bool: of ln(quantity), r < df (a Student-t has its moments of order r < df only
    [1, Ch. 28]; ln of the model's part is bounded); of the quantity itself, df = inf
    (E[exp(s T)] diverges for every s > 0 and finite df).
    """
    if math.isinf(df):
        return True
    return bool(log and order < df)


def factor_df(record: Mapping[str, Any] | None, kind: str = "force") -> float:
    """Degrees of freedom of a model-form factor, from the experiment record's ``model_form``.

    Read generically: ``factors.<kind>.df`` (the residual-factor scheme), else a ``df``
    of the section itself, else the smallest ``df`` found anywhere inside it (the
    reconstruction scheme's multivariate t).

    Parameters
    ----------
    record : experiment.json's ``model_form`` (None: no model form).
    kind : "force" or "time".

    Returns
    -------
    float: df [-]; ``inf`` when no factor is applied; 1.0 when a factor is applied but no
    df is recorded (no moment exists: the conservative reading).
    """
    record = record or {}
    if not record.get("applied"):
        return math.inf
    factor = (record.get("factors") or {}).get(kind)
    if isinstance(factor, Mapping) and _number(factor.get("df")) is not None:
        return float(factor["df"])
    if _number(record.get("df")) is not None:
        return float(record["df"])
    found = [v for v in _all_df(record) if v is not None]
    return min(found) if found else 1.0


def _number(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 else None


def _all_df(tree: Any) -> list[float | None]:
    if isinstance(tree, Mapping):
        out = [_number(tree.get("df"))]
        for value in tree.values():
            out += _all_df(value)
        return out
    if isinstance(tree, (list, tuple)):
        return [v for item in tree for v in _all_df(item)]
    return []


def upper_tail_test(values: np.ndarray | Sample, model: str) -> dict[str, Any]:
    """Does the fitted normal (or lognormal) model hold in the upper tail of the sample?

    Parameters
    ----------
    values : finite results of independent cases [any unit]; positive for "lognormal".
    model : "normal" or "lognormal" (the normal model of ln(values)).

    Returns
    -------
    dict: ``p_value`` (Bonferroni-combined exact binomial p-value over the tested levels
    of :data:`TAIL_LEVELS`; None when untested), ``supported`` (True: not rejected at
    :data:`TAIL_SIGNIFICANCE`; False: rejected; None: untested), and per tested level
    ``observed`` and ``expected`` counts above the fitted quantile.
    """
    if model not in PARAMETRIC_MODELS:
        raise ValueError(f"model: expected one of {', '.join(PARAMETRIC_MODELS)}, got {model!r}")
    sample = values if isinstance(values, Sample) else Sample(values)
    if model == "lognormal":
        x, mean, std = (sample.logs, sample.log_mean, sample.log_std) if sample.positive else (np.empty(0), 0.0, 0.0)
    else:
        x, mean, std = sample.values, sample.mean, sample.std
    n = int(x.size)
    levels = [p for p in TAIL_LEVELS if n * (1.0 - p) >= MIN_EXPECTED_EXCEEDANCES] if n > 2 else []
    if not levels:
        return {"p_value": None, "supported": None, "levels": {}}
    out: dict[str, Any] = {"levels": {}}
    p_values = []
    for p in levels:
        observed = int(np.count_nonzero(x > mean + stats.norm.ppf(p) * std))
        p_values.append(float(stats.binomtest(observed, n, 1.0 - p).pvalue))
        out["levels"][f"{100 * p:g}"] = {"observed": observed, "expected": n * (1.0 - p)}
    combined = min(1.0, len(p_values) * min(p_values))
    out.update(p_value=combined, supported=bool(combined >= TAIL_SIGNIFICANCE))
    return out


def existing_statistics(summary: Mapping[str, Any], values: np.ndarray | Sample, df: float) -> dict[str, Any]:
    """A quantity's summary with only the statistics whose population values exist.

    Parameters
    ----------
    summary : :func:`pipeline.stats.summarize` of the quantity (and its intervals).
    values : the finite values it summarises [unit of the quantity].
    df : degrees of freedom of the log-Student-t factor the quantity carries [-]; ``inf``
        for a quantity without one (the model's own loads).

    Returns
    -------
    dict: for ``df = inf`` the summary with ``tail_test_normal`` and
    ``tail_test_lognormal`` (:func:`upper_tail_test`) beside its parametric limits; for a
    finite df the summary without ``mean``, ``std`` and the normal limits, the lognormal
    limits only for df > 2 (with their tail test), ``mean_ln`` (df > 1) and ``std_ln``
    (df > 2) of ln(values), ``factor_df`` and ``moments_omitted`` (the reason).
    """
    x = values if isinstance(values, Sample) else Sample(values)
    out = dict(summary)
    if math.isinf(df):
        for model in PARAMETRIC_MODELS:
            out[f"tail_test_{model}"] = upper_tail_test(x, model)
        return out
    for key in list(out):
        parsed = parse_key(key)
        if key in _MOMENT_KEYS or (parsed is not None and parsed.kind == "tolerance" and (
                parsed.variant == "normal" or (parsed.variant == "lognormal" and not moments_exist(df, 2, log=True)))):
            del out[key]
    out["factor_df"] = float(df)
    out["moments_omitted"] = NO_MOMENTS_REASON
    out["mean_ln"] = x.log_mean if moments_exist(df, 1, log=True) and x.positive else None
    out["std_ln"] = x.log_std if moments_exist(df, 2, log=True) and x.positive and x.size > 1 else None
    if moments_exist(df, 2, log=True):
        out["tail_test_lognormal"] = upper_tail_test(x, "lognormal")
    return out
