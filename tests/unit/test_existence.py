"""Statistics that exist: a load with a log-Student-t factor has no mean or variance; its
logarithm has a mean for df > 1 and a variance for df > 2 (moments of Student's t exist
below the degrees of freedom); the test of a parametric limit's upper tail."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.montecarlo.envelope import QUANTITIES, envelope_metrics
from pipeline.stats.existence import factor_df, upper_tail_test


def _factored(n: int, df: float, seed: int = 1) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    model = rng.lognormal(11.0, 0.1, n)
    factor = np.exp(0.3 * rng.standard_t(df, n))
    frame = pd.DataFrame({"case_id": np.arange(n), "status": "inflated"})
    for name in QUANTITIES:
        frame[name] = model
    for name in ("peak_force_N", "inflation_time_s", "opening_load_factor", "payload_load_factor"):
        frame[name] = model * factor
    frame["model_form_factor"] = factor
    frame["model_form_time_factor"] = factor
    return frame


def _record(df: float | None) -> dict:
    force = {"key": "fx_max_mach_c_d.disk_gap_band"} | ({} if df is None else {"df": df})
    return {"applied": True, "scheme": "residual_factor", "factors": {"force": force, "time": dict(force)}}


@pytest.mark.parametrize("df, has_mean_ln, has_std_ln", [(9.0, True, True), (2.0, True, False),
                                                          (1.0, False, False), (None, False, False)])
def test_a_factored_load_keeps_only_the_statistics_that_exist(df, has_mean_ln, has_std_ln):
    metrics = envelope_metrics(_factored(4096, 9.0), model_form=_record(df))
    for name in ("peak_force_N", "inflation_time_s", "opening_load_factor", "payload_load_factor"):
        s = metrics[name]
        assert "mean" not in s and "std" not in s, name
        assert not any(k.endswith("_normal") for k in s), name
        assert any(k.endswith("_lognormal") for k in s) == has_std_ln, name  # lognormal limits need df > 2
        assert (s["mean_ln"] is not None) == has_mean_ln and (s["std_ln"] is not None) == has_std_ln
        assert "no mean" in s["moments_omitted"]
        assert s["factor_df"] == (df or 1.0)  # a missing df: no moment at all
    # the model's own load keeps every statistic, and the test of each parametric tail
    own = metrics["peak_force_model_N"]
    assert {"mean", "std", "tl_99_865_90_normal", "tl_99_865_90_lognormal"} <= set(own)
    assert own["tail_test_lognormal"]["supported"] is True  # it is lognormal


def test_mean_and_std_of_ln_are_the_sample_ones():
    results = _factored(4096, 9.0)
    s = envelope_metrics(results, model_form=_record(9.0))["peak_force_N"]
    logs = np.log(results["peak_force_N"].to_numpy())
    assert s["mean_ln"] == pytest.approx(logs.mean(), rel=1e-12)
    assert s["std_ln"] == pytest.approx(logs.std(ddof=1), rel=1e-12)


def test_the_df_is_read_generically_and_a_missing_one_is_conservative():
    assert factor_df(None) == math.inf and factor_df({"applied": False, "df": 3}) == math.inf
    assert factor_df(_record(9.0), "force") == 9.0
    reconstruction = {"applied": True, "scheme": "reconstruction",
                      "predictive": {"variables": ["ln_c_r_over_c_d", "ln_force_factor"], "df": 4}}
    assert factor_df(reconstruction, "force") == 4.0
    assert factor_df({"applied": True}, "force") == 1.0


def test_the_tail_test_rejects_a_heavy_tail_and_keeps_a_true_one():
    rng = np.random.default_rng(3)
    lognormal = np.exp(rng.normal(0.0, 0.3, 20_000))
    heavy = np.exp(0.3 * rng.standard_t(3, 20_000))
    assert upper_tail_test(lognormal, "lognormal")["supported"] is True
    rejected = upper_tail_test(heavy, "lognormal")
    assert rejected["supported"] is False and rejected["p_value"] < 0.05
    # with more than expected above the fitted 99.865 % point: a heavy tail
    level = rejected["levels"]["99.865"]
    assert level["observed"] > level["expected"]
    # too few cases to expect 5 above the 99 % point: untested, nothing offered
    assert upper_tail_test(lognormal[:400], "lognormal")["supported"] is None


def test_a_quantity_whose_factor_is_one_throughout_keeps_its_moments():
    # the reconstruction scheme has no time factor: the time's scatter is in C_R / C_D
    results = _factored(2048, 9.0)
    results["inflation_time_s"] = results["peak_force_model_N"]
    results["model_form_time_factor"] = 1.0
    record = {"applied": True, "scheme": "reconstruction", "df": 19.0,
              "factors": {"force": {"key": "types.disk_gap_band.schemes.reconstruction", "df": 19.0}}}
    metrics = envelope_metrics(results, model_form=record)
    assert "mean" in metrics["inflation_time_s"] and "moments_omitted" not in metrics["inflation_time_s"]
    assert "mean" not in metrics["peak_force_N"] and metrics["peak_force_N"]["factor_df"] == 19.0
    assert metrics["uncertainty_scheme"] == "reconstruction"


# --- Student's t: the moment of order r exists only for r < df (Johnson, Kotz and
# Balakrishnan, Continuous Univariate Distributions, Vol. 2, Ch. 28), where
# E|T|^r = df^(r/2) Gamma((r+1)/2) Gamma((df-r)/2) / (sqrt(pi) Gamma(df/2)).
def _abs_moment_closed_form(df: float, r: float) -> float:
    return math.exp(0.5 * r * math.log(df) + math.lgamma((r + 1) / 2) + math.lgamma((df - r) / 2)
                    - 0.5 * math.log(math.pi) - math.lgamma(df / 2))


def _tail_mass(df: float, r: float, low: float) -> float:
    """int_low^(2 low) |t|^r f(t) dt: tends to 0 as low grows exactly when E|T|^r exists."""
    from scipy import integrate, stats

    return integrate.quad(lambda t: t**r * stats.t.pdf(t, df), low, 2 * low, limit=200)[0]


@pytest.mark.parametrize("df", [0.8, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0, 19.0])
@pytest.mark.parametrize("r", [1.0, 2.0, 3.0])
def test_moments_of_ln_exist_below_the_degrees_of_freedom(df, r):
    from scipy import integrate, stats

    from pipeline.stats.existence import moments_exist

    exists = moments_exist(df, r, log=True)
    assert exists == (r < df)
    # the tail of the integral: vanishing where the moment exists, not where it does not
    ratio = _tail_mass(df, r, 1e6) / _tail_mass(df, r, 1e2)
    assert (ratio < 0.5) == exists
    if exists:
        numeric = 2 * integrate.quad(lambda t: t**r * stats.t.pdf(t, df), 0, np.inf, limit=400)[0]
        assert numeric == pytest.approx(_abs_moment_closed_form(df, r), rel=1e-5)


@pytest.mark.parametrize("df", [1.0, 5.0, 19.0, 100.0])
def test_a_factor_exp_of_a_student_t_has_no_mean_for_any_df(df):
    # E[exp(s T)]: the integrand exp(s t) f(t) grows without bound in t for every finite df
    from scipy import stats

    from pipeline.stats.existence import moments_exist

    assert not moments_exist(df, 1) and not moments_exist(df, 2)
    assert moments_exist(math.inf, 2) and moments_exist(math.inf, 2, log=True)
    t = np.array([1e2, 1e3, 1e4])
    with np.errstate(over="ignore"):
        log_integrand = 0.3 * t + stats.t.logpdf(t, df)
    assert np.all(np.diff(log_integrand) > 0)


def test_a_factored_load_of_huge_values_warns_of_nothing():
    # the std of a factored load does not exist: it is not computed, so values whose
    # square overflows give no warning (the overflow of numpy's var was the symptom)
    import warnings

    frame = _factored(4096, 1.5, seed=3)
    frame["peak_force_N"] *= 1e160
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        metrics = envelope_metrics(frame, model_form=_record(1.5))
    force = metrics["peak_force_N"]
    assert "std" not in force and "mean" not in force
    assert force["mean_ln"] == pytest.approx(np.log(frame["peak_force_N"].to_numpy()).mean(), rel=1e-12)
    assert force["std_ln"] is None  # df 1.5: ln of it has no variance
    assert metrics["moments_existence"]["peak_force_N"].startswith("the load carries")
    assert metrics["moments_existence"]["peak_force_model_N"].startswith("no model-form factor")


def test_sobol_gives_no_indices_where_ln_of_the_output_has_no_variance():
    from pipeline.montecarlo.sobol import missing_log_variance

    residual = {"applied": True, "scheme": "residual_factor",
                "factors": {"force": {"df": 2.0}, "time": {"df": 9.0}}}
    assert "no variance" in missing_log_variance(residual, "force")
    assert missing_log_variance(residual, "time") is None
    reconstruction = {"applied": True, "scheme": "reconstruction", "df": 1.5}
    assert "1.5 degrees of freedom" in missing_log_variance(reconstruction, "force")
    # no time factor under the reconstruction: ln t_i is bounded on the inflated cases
    assert missing_log_variance(reconstruction, "time") is None
    assert missing_log_variance({"applied": False}, "force") is None
