"""Calibration of C_R / C_D: the fitting functions against textbook results, and the fit
of the inflation model on synthetic data made by the model with known C_R / C_D.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from pipeline.analysis.calibration import CalibrationSettings
from pipeline.analysis.inflation_time import InflationConditions, InflationTimeModel
from pipeline.contracts.calibration import Calibration
from pipeline.errors import InputError
from pipeline.model import inflate
from pipeline.stats.fitting import (
    bootstrap_fits,
    fit_single_point,
    least_squares,
    profile_interval,
    single_point_interval,
)
from tests.fixtures_calibration import calibration_contract
from tests.fixtures_params import shipped

#: The search range of C_R / C_D, from its one home (params.yaml calibration.bounds).
BOUNDS = tuple(shipped("calibration")["bounds"])

# The disk-gap-band inflation-time points of the paper's Table 1 (rows 1-8): k_t as
# printed (the wind-tunnel rows 6-8 are k_t = inf) and k_p.
K_T = np.array([180.0, 134.0, 328.0, 45.0, 492.0, math.inf, math.inf, math.inf])
K_P = np.array([20.0, 16.0, 40.0, 6.5, 56.0, 17.0, 24.0, 0.14])
C_D = 1.1


def linear_model(x: np.ndarray):
    """g_i(a) = a x_i: regression through the origin, whose intervals are textbook."""
    return lambda a: np.atleast_1d(a)[:, None] * x[None, :]


@pytest.fixture(scope="module")
def dgb_model() -> InflationTimeModel:
    return InflationTimeModel(InflationConditions(K_T, K_P, C_D))


def test_least_squares_and_profile_match_regression_through_origin():
    # y = a x + e: a_hat = sum(xy)/sum(x^2); the F-based profile interval of a linear
    # model is the exact t interval a_hat +- t(n-1) s / sqrt(sum x^2), and the LR one has
    # the half-width sqrt(RSS_min (exp(chi2/n) - 1) / sum x^2).
    rng = np.random.default_rng(3)
    x = np.linspace(0.5, 2.0, 9)
    y = 0.9 * x + rng.normal(0.0, 0.05, x.size)
    model = linear_model(x)
    fit = least_squares(model, y, bounds=(0.1, 3.0))
    a_hat = np.sum(x * y) / np.sum(x**2)
    rss = np.sum((y - a_hat * x) ** 2)
    s = math.sqrt(rss / (x.size - 1))
    assert fit.estimate == pytest.approx(a_hat, abs=1e-8)
    assert fit.residual_std == pytest.approx(s, rel=1e-8)
    assert np.allclose(fit.residuals, a_hat * x - y, atol=1e-7)
    lo, hi = profile_interval(model, y, fit, 0.95, "f", bounds=(0.1, 3.0))
    half = stats.t.ppf(0.975, x.size - 1) * s / math.sqrt(np.sum(x**2))
    assert lo == pytest.approx(a_hat - half, abs=1e-7)
    assert hi == pytest.approx(a_hat + half, abs=1e-7)
    lo, hi = profile_interval(model, y, fit, 0.95, "lr", bounds=(0.1, 3.0))
    half_lr = math.sqrt(rss * (math.exp(stats.chi2.ppf(0.95, 1) / x.size) - 1.0) / np.sum(x**2))
    assert (lo, hi) == pytest.approx((a_hat - half_lr, a_hat + half_lr), abs=1e-7)


def test_profile_interval_stops_at_the_search_bound():
    x = np.array([1.0, 1.0, 1.0])
    y = np.array([0.5, 1.5, 1.0])
    model = linear_model(x)
    fit = least_squares(model, y, bounds=(0.9, 3.0))
    lo, hi = profile_interval(model, y, fit, 0.95, "f", bounds=(0.9, 3.0))
    assert lo == 0.9 and 1.0 < hi < 3.0


def test_bootstrap_replicates_equal_weighted_closed_form():
    # For g = a x each replicate's least squares is sum(c x y) / sum(c x^2), c the draw
    # counts of numpy's default_rng(seed).integers(0, n, (n_boot, n)).
    rng = np.random.default_rng(5)
    x = np.linspace(0.6, 1.8, 7)
    y = 1.2 * x + rng.normal(0.0, 0.1, x.size)
    n_boot, seed = 300, 11
    replicates = bootstrap_fits(linear_model(x), y, n_boot, seed, bounds=(0.5, 2.5), n_grid=3001)
    draws = np.random.default_rng(seed).integers(0, x.size, size=(n_boot, x.size))
    counts = np.stack([np.bincount(d, minlength=x.size) for d in draws])
    expected = (counts @ (x * y)) / (counts @ (x**2))
    assert np.allclose(replicates, expected, atol=2e-6)
    again = bootstrap_fits(linear_model(x), y, n_boot, seed, bounds=(0.5, 2.5), n_grid=3001)
    assert np.array_equal(replicates, again)


def test_single_point_interval_of_a_linear_model():
    # g = a x0 = y0 +- q sigma gives a = (y0 -+ q sigma) / x0 (the larger time, the
    # smaller ratio for a decreasing model: here x0 < 0 makes g decreasing like t_i*).
    x0, y0, sigma, dof = -2.0, -1.6, 0.1, 7
    model = linear_model(np.array([x0]))
    assert fit_single_point(model, y0, bounds=(0.1, 3.0)) == pytest.approx(0.8, abs=1e-9)
    lo, hi = single_point_interval(model, y0, sigma, dof, 0.95, bounds=(0.1, 3.0))
    q = stats.t.ppf(0.975, dof)
    assert lo == pytest.approx((y0 + q * sigma) / x0, abs=1e-9)
    assert hi == pytest.approx((y0 - q * sigma) / x0, abs=1e-9)


def test_single_point_fit_reproduces_the_target_time():
    # The paper's fit: the ratio at which t_i* at k_p = 0.14, k_t = inf is 10 (Table 1,
    # row 8); checked by running the model once more at the root.
    model = InflationTimeModel(InflationConditions([math.inf], [0.14], C_D))
    ratio = fit_single_point(model, math.log(10.0), BOUNDS)
    result = inflate(math.inf, 0.14, c_d=C_D, c_r=ratio * C_D)
    assert result.inflated
    assert result.t_inflation == pytest.approx(10.0, rel=1e-8)
    # A larger radial force opens the canopy faster.
    assert inflate(math.inf, 0.14, c_d=C_D, c_r=1.05 * ratio * C_D).t_inflation < 10.0


def test_least_squares_recovers_noise_free_coefficient(dgb_model):
    y = dgb_model(np.array([0.8]))[0]
    fit = least_squares(dgb_model, y, BOUNDS)
    assert fit.estimate == pytest.approx(0.8, abs=1e-6)
    assert fit.residual_std < 1e-6
    assert not fit.at_bound


@pytest.mark.slow
def test_calibration_recovers_truth_and_profile_interval_covers_at_stated_rate(dgb_model):
    """200 synthetic data sets at the Table 1 DGB conditions, true C_R / C_D = 0.8,
    lognormal noise sigma = 0.08 (fixed seed).

    - coverage of the 95 % F-based profile interval within the binomial 3-sigma band
      0.95 +- 3 (0.95 0.05 / 200)^(1/2) = [0.904, 0.996];
    - the estimator's bias (nonlinear model: not zero) small against its own spread,
      under a quarter of the standard deviation of the estimates;
    - the mean of s^2 within 3 standard errors of sigma^2 (for normal errors
      (n - 1) s^2 / sigma^2 is about chi^2(n - 1), so var(s^2) = 2 sigma^4 / (n - 1)).
    """
    truth, sigma, n_sets = 0.8, 0.08, 200
    g = dgb_model(np.array([truth]))[0]
    rng = np.random.default_rng(20240611)
    estimates, s2, covered = [], [], 0
    for _ in range(n_sets):
        y = g + rng.normal(0.0, sigma, g.size)
        fit = least_squares(dgb_model, y, BOUNDS)
        lo, hi = profile_interval(dgb_model, y, fit, 0.95, "f", bounds=BOUNDS)
        covered += lo <= truth <= hi
        estimates.append(fit.estimate)
        s2.append(fit.residual_std**2)
    band = 3.0 * math.sqrt(0.95 * 0.05 / n_sets)
    assert 0.95 - band <= covered / n_sets <= 0.95 + band
    estimates = np.array(estimates)
    assert abs(estimates.mean() - truth) < 0.25 * estimates.std(ddof=1)
    n = g.size
    se = sigma**2 * math.sqrt(2.0 / (n - 1) / n_sets)
    assert abs(np.mean(s2) - sigma**2) < 3.0 * se


def test_model_cache_returns_the_same_values(dgb_model):
    grid = np.linspace(0.7, 0.9, 5)
    first = dgb_model(grid).copy()
    assert np.array_equal(dgb_model(grid), first)
    direct = [inflate(K_T[1], K_P[1], c_d=C_D, c_r=a * C_D).t_inflation for a in grid]
    assert np.allclose(np.exp(first[:, 1]), direct, rtol=1e-12)


def test_settings_refuse_unknown_keys_and_bad_values():
    shipped_ = shipped("calibration")
    with pytest.raises(InputError, match="calibration.b_rr"):
        CalibrationSettings.from_params({**shipped_, "b_rr": 1.0}, "p.yaml")
    with pytest.raises(InputError, match="calibration.bounds"):
        CalibrationSettings.from_params({**shipped_, "bounds": [2.0, 1.0]}, "p.yaml")
    with pytest.raises(InputError, match="calibration.anchor_row"):
        CalibrationSettings.from_params({**shipped_, "anchor_row": 8.5}, "p.yaml")
    # params.yaml is the settings' one home: a key left out is refused, not defaulted
    with pytest.raises(InputError, match="p.yaml: calibration.bounds: required parameter missing"):
        CalibrationSettings.from_params({k: v for k, v in shipped_.items() if k != "bounds"}, "p.yaml")
    settings = CalibrationSettings.from_params({**shipped_, "b_r_trade": [1, 2], "c_d": None}, "p.yaml")
    assert settings.b_r_trade == (1.0, 2.0) and settings.c_d is None


def test_calibration_from_json_refuses_malformed_files(tmp_path):
    path = tmp_path / "calibration.json"
    path.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        Calibration.from_json(path)
    good = calibration_contract()
    path.write_text(json.dumps(good))
    assert Calibration.from_json(path).lsq.c_r_over_c_d == 0.75
    for key, value in (("c_r_over_c_d", None), ("c_r_over_c_d_ci95", [0.8, 0.7]), ("b_r", "one")):
        path.write_text(json.dumps({**good, key: value}))
        with pytest.raises(InputError, match=key):
            Calibration.from_json(path)
    with pytest.raises(InputError, match="not found"):
        Calibration.from_json(tmp_path / "missing.json")


# --------------------------------------------------------------------------- C_D rules


@pytest.mark.parametrize("rp_over_d0", [0.30, 0.35, 0.40])
def test_the_calibration_and_the_sample_use_one_c_d(rp_over_d0):
    # The Mach rule of the calibration and a sampled dimensional case at the same Mach
    # number and R_p / D_0 (c_d_factor 1) give the same C_D, on pi R_p^2.
    import pandas as pd

    from pipeline.analysis.calibration import c_d_under_rule
    from pipeline.physics import dimensionless_inputs

    mach = np.array([0.04, 0.35, 1.56, 1.91, 2.72, 3.31])
    fitted = c_d_under_rule("mach_table", "disk_gap_band", mach, rp_over_d0)
    cases = pd.DataFrame({
        "case_id": range(mach.size), "parachute_type": "disk_gap_band", "d0_m": 12.19, "parachute_mass_kg": 14.1,
        "canopy_mass_fraction": 0.5, "line_length_m": 12.19, "rp_over_d0": rp_over_d0, "forebody_mass_kg": 104.1,
        "altitude_m": 30000.0, "mach": mach, "trajectory_angle_deg": 0.0, "density_factor": 1.0, "c_d_factor": 1.0,
        "c_r_over_c_d": 0.8, "b_x": 0.5, "b_r": 1.0, "r0": 0.25,
    })
    sampled = dimensionless_inputs(cases)["c_d"].to_numpy()
    np.testing.assert_array_equal(fitted, sampled)
    # Both on the case's projected area: the table's value (on 0.5 S_0) x 0.5 / (4 (R_p/D_0)^2).
    from pipeline.coefficients import drag_coefficient

    np.testing.assert_allclose(fitted, drag_coefficient("disk_gap_band", mach) * 0.5 / (4 * rp_over_d0**2),
                               rtol=1e-12)
    subsonic = c_d_under_rule("subsonic", "disk_gap_band", mach, rp_over_d0)
    # The subsonic rule: the table's C_D0 = 0.55 (AGARD-AG-319's midpoint) at every point.
    np.testing.assert_allclose(subsonic, 0.55 / (4 * rp_over_d0**2), rtol=1e-12)
