"""The test evidence of each parachute type and the predictive distributions built on it:
the contents of ``metrics/model_form.json`` (written by the compare stage).

Two uncertainty schemes share the same evidence, pooling and refusals:

- ``residual_factor``: the residuals r = ln(model / test) of each type, each test
  predicted with C_R / C_D fitted without it (own type, C_D(Mach); the compare stage's
  choice ``own_type_loo``), make a factor on the model's force (and time) with
  ln F = -b + s_p sqrt(1 + 1/n_T) T_df;
- ``reconstruction`` (the field's practice [5]): each test is reproduced by its own
  coefficients, C_R / C_D from its t_i* (a root of the model's t_i*(C_R / C_D) at the
  test's k_t, k_p and C_D(Mach), scipy.optimize.brentq) and a force factor, measured f_x0
  over the model's f_x0 at that C_R / C_D; per type the joint distribution of
  (ln C_R / C_D, ln force factor) is a predictive bivariate Student-t.

Pooling (one-way model, fixed type effects, common within-type variance [3], [4]): the
type's bias (its mean) is estimated from its own rows, and the scatter about each type's
own mean is pooled over every type, s_p^2 = sum_T sum_i (x_Ti - xbar_T)^2 / sum_T (n_T - 1),
with df = sum_T (n_T - 1) degrees of freedom. A new test of type T is then predicted by
xbar_T + s_p sqrt(1 + 1/n_T) T_df, the prediction interval of one future observation with
a pooled variance [1] (Ch. 4): sqrt(1 + 1/n_T) carries the uncertainty of the type's own
mean, the Student-t that of s_p. The common-variance assumption is checked by Bartlett's
test and by Levene's (Brown-Forsythe, median-centred, robust to non-normality) test over
the types with at least two values (scipy.stats, the reference implementations).

Rules (each stated in the file):

- Failures. A row with a measurement that the model does not predict (no finite
  prediction: it did not inflate or could not be run; or, in the reconstruction, no
  C_R / C_D in the search range reproduces its t_i*, or the model at the reconstructed
  C_R / C_D does not inflate) is a failure of the model: it is listed under the type's
  ``failures`` and the type gets no design load (``design_load_available`` false). Rule
  chosen: refuse, not "take it at its worst", because a failure has no finite residual,
  so any worst value put in its place would be a number invented by the analyst, and a
  model that cannot reproduce a test of the type has no stated accuracy for that type. A
  row with no measurement of a quantity is not evidence for it, and is not a failure.
- Minimum evidence. A type with fewer than ``min_force_tests`` (default 3) finite force
  tests gets no design load, reason "insufficient test evidence for TYPE: ...". Why 3:
  the pooled scatter is borrowed from the other types, and whether the type's own scatter
  agrees with it can be checked only with some degrees of freedom of its own (n_T - 1 >= 2);
  with 2 tests the type's bias rests on two openings and its own scatter on one degree of
  freedom, and a single outlying test cannot even be seen as one. ``price_of_evidence``
  shows what each further test buys.
- Heterogeneity. Pooling rests on a common within-type variance. Where Bartlett's or
  Levene's test rejects it (p < 0.05), a type with at least 3 values predicts with its own
  scatter on its own n_T - 1 degrees of freedom (``scatter_basis``; its own sample's
  prediction interval needs no pooling); a type with fewer keeps the pooled scatter, as it
  has no usable scatter of its own.
- Favourable bias. A bias is applied only where it makes the prediction more severe: for
  the force, a model that under-predicts raises the load, one that over-predicts is not
  credited with a lower one (residual scheme b = min(rbar, 0); reconstruction: the
  location of ln force factor is max(mean, 0)); for the time, b = max(rbar, 0). The raw
  means are given beside (``mean_log_ratio``, ``location_credited``) for an experiment
  that asks to credit them.
- Opening limit. The canopy stays open only above C_R / C_D = 1 / (2 cos theta) (0.538);
  a Student-t on ln C_R / C_D puts some mass below it (``p_below_opening_limit``: draws that
  cannot open, though every test did). ``excess`` gives the same reconstruction on
  ln(C_R / C_D - the limit), which never falls below it, at the price of a longer upper
  tail where a type's C_R / C_D tests are few or scattered.
- Tests with one quantity (reconstruction). Time only: the reconstructed C_R / C_D enters
  the C_R / C_D marginal (variance, and the type's location) only. Force only: C_R / C_D is
  taken at the type's location, and the force factor from it enters the force-factor
  marginal; it does not enter the correlation (its C_R / C_D deviation is zero by
  construction). Both: the pair enters both marginals and the correlation.

References
----------
.. [1] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
   Wiley, 1991, Ch. 4 (prediction interval for one future observation).
.. [2] Oberkampf, W. L. and Roy, C. J., "Verification and Validation in Scientific
   Computing", Cambridge University Press, 2010, Ch. 13 (model-form uncertainty from
   validation residuals).
.. [3] Searle, S. R., Casella, G. and McCulloch, C. E., "Variance Components", Wiley,
   1992, Ch. 3 (the one-way classification; the within-group mean square and its
   degrees of freedom).
.. [4] Kotz, S. and Nadarajah, S., "Multivariate t Distributions and Their
   Applications", Cambridge University Press, 2004 (x = mu + L z / sqrt(w), w ~ chi2(df)/df).
.. [5] Romero, L. M. and Ray, E. S., "Application of Statistically Derived CPAS Parachute
   Parameters", AIAA Aerodynamic Decelerator Systems Technology Conference, 2013 (the paper
   number AIAA 2013-1273 is an assumption, not checked): NASA's CPAS program reconstructs
   each test on its own, fits distributions to the reconstructed parameters and disperses
   those in its Monte Carlo.
.. [6] Bartlett, M. S., "Properties of sufficiency and statistical tests", Proc. R. Soc.
   London A 160, 1937; Brown, M. B. and Forsythe, A. B., "Robust tests for the equality
   of variances", J. Am. Stat. Assoc. 69, 1974.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from pipeline.analysis import comparison as cmp
from pipeline.analysis.reconstruction import opening_limit, reconstruct_tests
from pipeline.contracts.calibration import Calibration
from pipeline.contracts.type_fits import BY_TYPE_C_D_RULE
from pipeline.model.inputs import DEFAULT_MODE

#: One-sided probability of the design load's percentile, P99.865 (the 3-sigma point).
P99865 = 0.99865
#: The variables of the reconstruction's joint distribution, in their order.
RECONSTRUCTION_VARIABLES: tuple[str, str] = ("ln_c_r_over_c_d", "ln_force_factor")
#: The residual choice of the compare stage whose residuals make the residual_factor scheme.
LOO_CHOICE = "own_type_loo"
IN_SAMPLE_CHOICE = "own_type"
#: quantity of the compare stage -> (name in model_form.json, favourable sign of ln F: -1 a
#: lower value flatters the design, +1 a higher one).
RESIDUAL_QUANTITIES: dict[str, tuple[str, int]] = {"fx_max": ("force", -1), "t_inflation": ("time", +1)}
#: How the scatter is pooled (the file's ``pooling.method``).
POOLING_METHOD = (
    "one-way random-effects (fixed type effects, common within-type variance): each type's bias is its own "
    "mean, the scatter about the types' own means is pooled over all types, s_p^2 = sum_T sum_i (x - xbar_T)^2 / "
    "sum_T (n_T - 1), df = sum_T (n_T - 1) (Searle, Casella and McCulloch 1992, Ch. 3); a new test of type T: "
    "xbar_T + s_p sqrt(1 + 1/n_T) T_df (Hahn and Meeker 1991, Ch. 4). Residuals are leave-one-out (C_R/C_D of the "
    "own type fitted without the test). df and homogeneity here: the force residuals; by_quantity for the rest.")


def severe_bias(mean_log_ratio: float, favourable: int) -> float:
    """The part of a residual mean that makes the prediction more severe [-]: the force
    (favourable -1) keeps b = min(rbar, 0), the time (favourable +1) b = max(rbar, 0)."""
    return float(mean_log_ratio) if favourable * -mean_log_ratio < 0 else 0.0


#: A homogeneity test below this p-value rejects the common within-type variance.
HOMOGENEITY_LEVEL = 0.05
#: The fewest values of a type for its own scatter to stand beside the pooled one (2 df).
OWN_SCATTER_MIN_VALUES = 3


@dataclass(frozen=True)
class PooledScatter:
    """Scatter about each group's own mean, pooled over the groups (one-way model [3]).

    Attributes
    ----------
    std : s_p = (sum_T sum_i (x_Ti - xbar_T)^2 / df)^(1/2) [-]; NaN for df = 0.
    df : sum_T (n_T - 1).
    means : group -> its own mean; counts : group -> n_T; stds : group -> its own
        standard deviation (n_T - 1; NaN for one value).
    heterogeneous : Bartlett's or Levene's test (:func:`homogeneity`) rejects a common
        variance at :data:`HOMOGENEITY_LEVEL`.
    """

    std: float
    df: int
    means: dict[str, float]
    counts: dict[str, int]
    stds: dict[str, float]
    heterogeneous: bool

    def for_type(self, kind: str) -> tuple[float, int, str]:
        """(scatter [-], df, basis) to predict a new value of ``kind`` with: the pooled s_p
        on the pooled df, unless a common variance is rejected; then a type with at least
        :data:`OWN_SCATTER_MIN_VALUES` values takes its own scatter on its own n_T - 1 df
        (the prediction interval of its own sample, which needs no pooling [1]), and one
        with fewer keeps the pooled scatter (it has none of its own to use)."""
        n = self.counts.get(kind, 0)
        if self.heterogeneous and n >= OWN_SCATTER_MIN_VALUES:
            return self.stds[kind], n - 1, "own (a common variance is rejected)"
        return self.std, self.df, "pooled"


def pooled_scatter(values: np.ndarray, groups: np.ndarray) -> PooledScatter:
    """:class:`PooledScatter` of the finite ``values`` by ``groups`` (non-finite ones are not
    values: a caller counts its failures apart)."""
    values = np.asarray(values, dtype=float)
    groups = np.asarray(groups).astype(str)
    ok = np.isfinite(values)
    means, counts, stds, ss, df = {}, {}, {}, 0.0, 0
    for g in dict.fromkeys(groups[ok]):
        v = values[ok & (groups == g)]
        means[g], counts[g] = float(v.mean()), int(v.size)
        stds[g] = float(v.std(ddof=1)) if v.size > 1 else math.nan
        ss += float(np.sum((v - v.mean()) ** 2))
        df += v.size - 1
    tests = homogeneity(values, groups)
    rejected = any(t["p_value"] is not None and t["p_value"] < HOMOGENEITY_LEVEL for t in tests.values())
    return PooledScatter(math.sqrt(ss / df) if df else math.nan, int(df), means, counts, stds, rejected)


def homogeneity(values: np.ndarray, groups: np.ndarray) -> dict[str, Any]:
    """Tests of a common variance over the groups with at least two finite values:
    Bartlett's (normal theory) and Levene's, median-centred (Brown-Forsythe) [6], by
    scipy.stats. Each ``{"test", "statistic", "p_value", "n_groups"}``; statistic and p
    null with fewer than two such groups or no spread."""
    values = np.asarray(values, dtype=float)
    groups = np.asarray(groups).astype(str)
    ok = np.isfinite(values)
    samples = [values[ok & (groups == g)] for g in dict.fromkeys(groups[ok])]
    samples = [v for v in samples if v.size >= 2]
    out = {}
    for name, test in (("Bartlett", stats.bartlett), ("Levene", lambda *s: stats.levene(*s, center="median"))):
        result: dict[str, Any] = {"test": name, "statistic": None, "p_value": None, "n_groups": len(samples)}
        if len(samples) >= 2 and all(np.ptp(v) > 0 for v in samples):
            statistic, p = test(*samples)
            result.update(statistic=float(statistic), p_value=float(p))
        out[name] = result
    return out


def predictive_quantile(location: float, std: float, n: int, df: float, probability: float = P99865) -> float:
    """The ``probability`` quantile of a new value, location + std sqrt(1 + 1/n) t_df [1]."""
    return float(location + std * math.sqrt(1.0 + 1.0 / n) * stats.t.ppf(probability, df))


# ---------------------------------------------------------------------------------------
# the file


def _residual_block(predictions: pd.DataFrame, quantity: str, kind: str, choice: str) -> dict[str, Any]:
    mine = predictions["parachute_type"].to_numpy(str) == kind
    values = predictions[f"log_ratio_{quantity}_{choice}"].to_numpy(float)[mine]
    return cmp.log_ratio_statistics(values, int(cmp.failed(predictions, quantity, choice)[mine].sum()))


def _residual_scheme(pooled: PooledScatter, kind: str, favourable: int) -> dict[str, Any]:
    n = pooled.counts.get(kind, 0)
    if n == 0 or not pooled.df:
        return {"n": n, "bias_log": None, "mean_log_ratio": None, "sigma_log": None, "df": None,
                "reason": f"no finite residual of {kind}" if n == 0 else "no pooled scatter (df 0)"}
    mean = pooled.means[kind]
    std, df, basis = pooled.for_type(kind)
    return {"n": n, "bias_log": severe_bias(mean, favourable), "mean_log_ratio": mean,
            "sigma_log": std * math.sqrt(1.0 + 1.0 / n), "df": df, "scatter_basis": basis, "reason": None}


def _failure_records(predictions: pd.DataFrame, reconstruction: pd.DataFrame) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for f in cmp.failures(predictions, LOO_CHOICE):
        out.setdefault(f["parachute_type"], []).append(
            {"source": f["source"], "row": f["row"], "quantity": f["quantity"], "scheme": "residual_factor",
             "reason": f["reason"]})
    for _, r in reconstruction[reconstruction["failure_reason"].notna()].iterrows():
        out.setdefault(r["parachute_type"], []).append(
            {"source": r["source"], "row": int(r["row"]), "quantity": r["failure_quantity"],
             "scheme": "reconstruction", "reason": r["failure_reason"]})
    return out


def _joint(reconstruction: pd.DataFrame, min_time_tests: int, shift: float = 0.0) -> dict[str, Any]:
    """Pooled within-type statistics of the reconstructed (ln(C_R / C_D - ``shift``), ln force
    factor); ``shift`` 0 for ln C_R / C_D, the opening limit for the excess over it."""
    types = reconstruction["parachute_type"].to_numpy(str)
    with np.errstate(invalid="ignore", divide="ignore"):
        ln_c = np.log(reconstruction["c_r_over_c_d"].to_numpy(float) - shift)
    ln_f = np.log(reconstruction["force_factor"].to_numpy(float))
    rule = reconstruction["rule"].to_numpy(str)
    ok = reconstruction["failure_reason"].isna().to_numpy()
    timed = ok & (rule != "force only: C_R/C_D at the type's value")
    both = ok & (rule == "both") & np.isfinite(ln_f)
    c = pooled_scatter(np.where(timed, ln_c, np.nan), types)
    f = pooled_scatter(np.where(ok, ln_f, np.nan), types)
    # the correlation from the tests that give both, about their own type means
    cross, ss_c, ss_f = 0.0, 0.0, 0.0
    for t in dict.fromkeys(types[both]):
        m = both & (types == t)
        dc, df_ = ln_c[m] - ln_c[m].mean(), ln_f[m] - ln_f[m].mean()
        cross, ss_c, ss_f = cross + float(dc @ df_), ss_c + float(dc @ dc), ss_f + float(df_ @ df_)
    corr = cross / math.sqrt(ss_c * ss_f) if ss_c > 0 and ss_f > 0 else 0.0
    if not (np.isfinite(c.std) and np.isfinite(f.std)):
        corr = 0.0
    # between-type scatter of the own C_R / C_D locations, for the types that borrow one
    own_means = [c.means[t] for t in c.means if c.counts[t] >= min_time_tests]
    between = float(np.var(own_means, ddof=1)) if len(own_means) >= 2 else math.nan
    return {"c": c, "f": f, "corr": corr, "n_both": {t: int((both & (types == t)).sum()) for t in dict.fromkeys(types)},
            "between_var": between, "n_own_types": len(own_means),
            "borrowed_location": float(np.mean(own_means)) if own_means else math.nan,
            "homogeneity_c": homogeneity(np.where(timed, ln_c, np.nan), types),
            "homogeneity_f": homogeneity(np.where(ok, ln_f, np.nan), types)}


def _reconstruction_scheme(kind: str, joint: Mapping[str, Any], calibration: Calibration,
                           per_test: list[dict[str, Any]], min_time_tests: int) -> dict[str, Any]:
    c, f = joint["c"], joint["f"]
    n_c, n_f, n_b = c.counts.get(kind, 0), f.counts.get(kind, 0), joint["n_both"].get(kind, 0)
    own_c = n_c >= min_time_tests
    m1 = c.means[kind] if own_c else joint["borrowed_location"]
    m2_raw = f.means.get(kind, math.nan)
    m2 = max(m2_raw, 0.0) if math.isfinite(m2_raw) else math.nan
    # A type without enough times of its own borrows its C_R / C_D location from the types
    # that have them: the variance of a new type's location, tau^2 (1 + 1/k), is added.
    (sc, dfc, basis_c), (sf, dff, basis_f) = c.for_type(kind), f.for_type(kind)
    # One df for the pair: the force factor's (it sets the load), its marginal exact; the
    # ln C_R / C_D scale is matched to its own Student-t at P99.865 (wider in the body).
    df = dff
    match = (stats.t.ppf(P99865, dfc) / stats.t.ppf(P99865, df)) ** 2 if dfc and df else math.nan
    s11 = sc**2 * match * (1.0 + 1.0 / n_c) if own_c else \
        sc**2 * match + joint["between_var"] * (1.0 + 1.0 / max(joint["n_own_types"], 1))
    s22 = sf**2 * (1.0 + 1.0 / n_f) if n_f else math.nan
    # cov(new - mean estimates): the within-type covariance, plus n_both/(n_c n_f) of it from
    # the overlap of the two means' tests (own locations only)
    s12 = joint["corr"] * sc * sf * (1.0 + (n_b / (n_c * n_f) if own_c else 0.0)) if n_f else 0.0
    limit = opening_limit(calibration.x0)
    below = float(stats.t.cdf((math.log(limit) - m1) / math.sqrt(s11), df)) if s11 > 0 and df else math.nan
    held = {"c_d_factor": 1.0, "b_x": calibration.b_x, "b_r": calibration.b_r, "r0": calibration.r0,
            "rp_over_d0": calibration.rp_over_d0, "froude": calibration.froude, "x0": calibration.x0,
            "k_c_over_k_p": calibration.k_c_over_k_p}
    return {
        "variables": list(RECONSTRUCTION_VARIABLES),
        "location": [m1, m2], "location_credited": [m1, m2_raw],
        "scale": [[s11, s12], [s12, s22]], "df": df,
        "n": {"ln_c_r_over_c_d": n_c, "ln_force_factor": n_f, "both": n_b},
        "scatter_basis": {"ln_c_r_over_c_d": basis_c, "ln_force_factor": basis_f},
        "c_r_over_c_d_location_basis": "own tests" if own_c else
        f"pooled over types (fewer than {min_time_tests} reconstructed times of {kind}; the between-type "
        "variance of the types' own locations added to the scale)",
        # the distribution's mass below the opening limit: draws there cannot open, though
        # every test of the type did (no test is reconstructed there)
        "c_r_over_c_d_opening_limit": limit, "p_below_opening_limit": below,
        "held": held, "c_d_rule": BY_TYPE_C_D_RULE, "mode": DEFAULT_MODE,
        "per_test": per_test,
        "method": (
            "Each test reconstructed on its own: C_R/C_D the root (brentq) of the model's t_i* at the test's k_t, "
            "k_p and C_D(Mach) (held inputs as given), the force factor measured f_x0 / model f_x0 at that C_R/C_D; "
            "time-only tests enter the C_R/C_D marginal only, force-only tests take C_R/C_D at the type's location "
            "and enter the force-factor marginal only. Location: the type's own means (ln C_R/C_D pooled over types "
            "where the type has too few times); the ln force factor location is max(mean, 0): a model that "
            "over-predicts the force is not credited (location_credited gives the raw means). Scale: the within-type "
            "covariance pooled over all types (variances from every test that gives the variable, the correlation "
            "from the tests that give both), times (1 + 1/n_T) per variable (off-diagonal 1 + n_both/(n_c n_f)); "
            "where Bartlett's or Levene's test rejects a common variance (p < 0.05), a type with 3 or more values "
            "takes its own scatter on n_T - 1 df (scatter_basis). df = the force factor's (its marginal is its exact "
            "predictive Student-t); the ln C_R/C_D scale is multiplied by (t_{df_c}(P99.865) / t_df(P99.865))^2, "
            "so that its marginal meets its own Student-t at the design percentile (wider in the body). For a type "
            "whose ln C_R/C_D location is borrowed, the k - 1 df of the between-type variance are not carried (an "
            "approximation). A new test's coefficients: "
            "x = location + L z / sqrt(w), z ~ N(0, I), w ~ chi2(df)/df, L = cholesky(scale)."),
    }


def _excess_variant(scheme: Mapping[str, Any], limit: float) -> dict[str, Any]:
    """The same reconstruction on ln(C_R / C_D - the opening limit): a draw can never fall
    below the limit, which every test of the type exceeded (it opened)."""
    keys = ("location", "location_credited", "scale", "df", "scatter_basis", "c_r_over_c_d_location_basis")
    return {"variables": ["ln_c_r_over_c_d_excess", "ln_force_factor"], **{k: scheme[k] for k in keys},
            "c_r_over_c_d_opening_limit": limit, "p_below_opening_limit": 0.0,
            "transform": "C_R/C_D = c_r_over_c_d_opening_limit + exp(x[0]); force factor = exp(x[1])"}


def _price_of_evidence(kind: str, residual_force: Mapping[str, Any], recon: Mapping[str, Any],
                       pooled_force: PooledScatter, joint: Mapping[str, Any], max_tests: int) -> list[dict[str, Any]]:
    """Predictive P99.865 force factors against the number of force tests of the type, at
    today's scatter (:meth:`PooledScatter.for_type`) and the type's location; each added
    test adds one df."""
    out = []
    f = joint["f"]
    sf, dff, _ = f.for_type(kind)
    sr, dfr, _ = pooled_force.for_type(kind)
    n_now_f, n_now_r = f.counts.get(kind, 0), pooled_force.counts.get(kind, 0)
    m2 = recon["location"][1]
    for n in range(2, max_tests + 1):
        entry: dict[str, Any] = {"n_tests": n, "force_factor_p99865": None, "df": None,
                                 "residual_factor_p99865": None, "residual_factor_df": None}
        if math.isfinite(m2) and math.isfinite(sf):
            df = max(dff + (n - n_now_f), 1)
            entry.update(force_factor_p99865=math.exp(predictive_quantile(m2, sf, n, df)), df=df)
        if residual_force.get("bias_log") is not None:
            df = max(dfr + (n - n_now_r), 1)
            entry.update(residual_factor_p99865=math.exp(predictive_quantile(-residual_force["bias_log"], sr, n, df)),
                         residual_factor_df=df)
        out.append(entry)
    return out


def _pooling_block(predictions: pd.DataFrame, pooled: Mapping[str, PooledScatter],
                   joint: Mapping[str, Any]) -> dict[str, Any]:
    """The file's ``pooling``: the method, the force residuals' pooled scatter, df and
    homogeneity tests, and the same for every pooled quantity (``by_quantity``)."""
    types = predictions["parachute_type"].to_numpy(str)
    force_homogeneity = homogeneity(predictions[f"log_ratio_fx_max_{LOO_CHOICE}"].to_numpy(float), types)
    pooling_of = {
        "force_residual": (pooled["fx_max"], force_homogeneity),
        "time_residual": (pooled["t_inflation"],
                          homogeneity(predictions[f"log_ratio_t_inflation_{LOO_CHOICE}"].to_numpy(float), types)),
        "ln_c_r_over_c_d": (joint["c"], joint["homogeneity_c"]),
        "ln_force_factor": (joint["f"], joint["homogeneity_f"]),
    }
    return {
        "method": POOLING_METHOD,
        "df": pooled["fx_max"].df,
        "std": pooled["fx_max"].std,
        "types": list(pooled["fx_max"].counts),
        "homogeneity": force_homogeneity["Bartlett"],
        "homogeneity_levene": force_homogeneity["Levene"],
        "by_quantity": {name: {"std": p.std, "df": p.df, "n": p.counts, "means": p.means, "own_std": p.stds,
                               "homogeneity_rejected": p.heterogeneous,
                               "homogeneity": h["Bartlett"], "homogeneity_levene": h["Levene"]}
                        for name, (p, h) in pooling_of.items()},
    }


def model_form_evidence(predictions: pd.DataFrame, calibration: Calibration,
                        settings: cmp.CompareSettings) -> dict[str, Any]:
    """The contents of ``metrics/model_form.json`` (its schema: docs/model_form.md).

    Parameters
    ----------
    predictions : the compare stage's predictions of the calibrating rows (with the
        ``own_type`` and ``own_type_loo`` choices).
    calibration : the calibration (``by_type``, model inputs).
    settings : the compare settings (``min_force_tests``, ``reconstruction_bounds``,
        ``price_of_evidence_max_tests``).
    """
    s = settings
    types_all = predictions["parachute_type"].to_numpy(str)
    kinds = list(dict.fromkeys(types_all))
    pooled = {q: pooled_scatter(predictions[f"log_ratio_{q}_{LOO_CHOICE}"].to_numpy(float), types_all)
              for q in RESIDUAL_QUANTITIES}
    reconstruction, _ = reconstruct_tests(predictions, calibration, s.reconstruction_bounds,
                                          calibration.min_time_tests)
    joint = _joint(reconstruction, calibration.min_time_tests)
    limit = opening_limit(calibration.x0)
    excess = _joint(reconstruction, calibration.min_time_tests, limit)
    failures = _failure_records(predictions, reconstruction)
    out_types: dict[str, Any] = {}
    for kind in kinds:
        mine = types_all == kind
        fit = calibration.type_fit(kind)
        residuals = {name: {"n": int(pooled[q].counts.get(kind, 0)),
                            "loo": _residual_block(predictions, q, kind, LOO_CHOICE),
                            "in_sample": _residual_block(predictions, q, kind, IN_SAMPLE_CHOICE)}
                     for q, (name, _) in RESIDUAL_QUANTITIES.items()}
        residual_scheme = {name: _residual_scheme(pooled[q], kind, sign) for q, (name, sign) in RESIDUAL_QUANTITIES.items()}
        per_test = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                     for k, v in r.items() if k in ("source", "row", "c_r_over_c_d", "force_factor", "rule",
                                                    "failure_reason")}
                    for r in reconstruction[reconstruction["parachute_type"] == kind].to_dict("records")]
        recon = _reconstruction_scheme(kind, joint, calibration, per_test, calibration.min_time_tests)
        recon["excess"] = _excess_variant(_reconstruction_scheme(kind, excess, calibration, per_test,
                                                                 calibration.min_time_tests), limit)
        n_force = residuals["force"]["n"]
        mine_failures = failures.get(kind, [])
        if n_force < s.min_force_tests:
            reason = (f"insufficient test evidence for {kind}: {n_force} finite force test(s), "
                      f"at least {s.min_force_tests} needed")
        elif mine_failures:
            listed = "; ".join(f"{f['source']} row {f['row']} {f['quantity']} ({f['scheme']}: {f['reason']})"
                               for f in mine_failures)
            reason = f"the model fails on {len(mine_failures)} test(s) of {kind}: {listed}"
        else:
            reason = None
        out_types[kind] = {
            "n_tests": int(mine.sum()),
            "n_force": n_force, "n_time": residuals["time"]["n"],
            "failures": mine_failures,
            "c_r_over_c_d": {"value": fit.c_r_over_c_d, "basis": fit.basis, "n": fit.n,
                             "ci95": list(fit.c_r_over_c_d_ci95), "c_d_rule": fit.c_d_rule,
                             "pooled_from": list(fit.pooled_from)},
            "design_load_available": reason is None,
            "reason": reason,
            "residuals": residuals,
            "schemes": {"residual_factor": residual_scheme, "reconstruction": recon},
            "price_of_evidence": _price_of_evidence(kind, residual_scheme["force"], recon, pooled["fx_max"],
                                                    joint, s.price_of_evidence_max_tests),
        }
    return {
        "c_d_rule": BY_TYPE_C_D_RULE,
        "mode": DEFAULT_MODE,
        "min_force_tests": s.min_force_tests,
        "min_time_tests": calibration.min_time_tests,
        "pooling": _pooling_block(predictions, pooled, joint),
        "failure_rule": ("a test with a measurement the model does not predict (no finite prediction, or no "
                         "reconstruction) is listed under its type's failures and the type gets no design load: a "
                         "failure has no finite residual, and any worst value put in its place would be invented"),
        "types": out_types,
    }
