"""Rank correlations against analytic results for jointly normal and monotone models."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.errors import InputError
from pipeline.stats.sensitivity import partial_rank_correlation, spearman


def _linear_case(n=20000, seed=0, noise=0.0):
    rng = np.random.default_rng(seed)
    x = pd.DataFrame({"x1": rng.normal(size=n), "x2": rng.normal(size=n), "x3": rng.normal(size=n)})
    y = x["x1"] + 0.5 * x["x2"] + 0.0 * x["x3"] + noise * rng.normal(size=n)
    return x, y.to_numpy()


def test_spearman_jointly_normal_benchmark():
    x, y = _linear_case()
    rho = spearman(x, y)
    # Pearson correlations of y = x1 + 0.5 x2 with its inputs: 1/sqrt(1.25), 0.5/sqrt(1.25), 0;
    # for jointly normal variables Spearman = (6/pi) asin(rho/2).
    for col, pearson in [("x1", 1 / math.sqrt(1.25)), ("x2", 0.5 / math.sqrt(1.25)), ("x3", 0.0)]:
        expected = 6 / math.pi * math.asin(pearson / 2)
        assert rho[col] == pytest.approx(expected, abs=0.01), col
    # independent implementation
    for col in x.columns:
        assert rho[col] == pytest.approx(stats.spearmanr(x[col], y).statistic, abs=1e-12)


def test_spearman_monotone_nonlinear_is_one():
    rng = np.random.default_rng(1)
    x = pd.DataFrame({"x1": rng.normal(size=500), "x2": rng.normal(size=500)})
    rho = spearman(x, np.exp(x["x1"].to_numpy()))
    assert rho["x1"] == pytest.approx(1.0, abs=1e-12)
    assert abs(rho["x2"]) < 0.15


def _prcc_by_residuals(x: pd.DataFrame, y: np.ndarray) -> dict:
    # Straight from the definition: regress ranks on the other ranks (with intercept) by
    # least squares on the full data, correlate residuals.
    r = {c: stats.rankdata(x[c]) for c in x.columns}
    ry = stats.rankdata(y)
    out = {}
    for c in x.columns:
        a = np.column_stack([np.ones(len(y))] + [r[o] for o in x.columns if o != c])
        res_x = r[c] - a @ np.linalg.lstsq(a, r[c], rcond=None)[0]
        res_y = ry - a @ np.linalg.lstsq(a, ry, rcond=None)[0]
        out[c] = np.corrcoef(res_x, res_y)[0, 1]
    return out


@pytest.mark.parametrize("noise", [0.0, 0.7])
def test_prcc_benchmark_and_definition(noise):
    x, y = _linear_case(n=5000, seed=2, noise=noise)
    prcc = partial_rank_correlation(x, y)
    ref = _prcc_by_residuals(x, y)
    for c in x.columns:
        assert prcc[c] == pytest.approx(ref[c], abs=1e-9), c
    assert prcc["x1"] > prcc["x2"] > abs(prcc["x3"])
    # x3 has no effect: its PRCC is zero within sampling error (~ 1/sqrt(n))
    assert abs(prcc["x3"]) < 4 / math.sqrt(len(y))
    if noise == 0.7:
        # for jointly normal variables the partial Pearson correlation is 1/sqrt(1 + s^2)
        # for x1 and 0.5/sqrt(0.25 + s^2) for x2; rank versions are close to the
        # asin transform of these
        for c, r in [("x1", 1 / math.sqrt(1 + noise**2)), ("x2", 0.5 / math.sqrt(0.25 + noise**2))]:
            assert prcc[c] == pytest.approx(6 / math.pi * math.asin(r / 2), abs=0.03), c


def test_prcc_separates_correlated_inputs():
    # x2 is correlated with x1 but has no effect: Spearman sees it, PRCC does not.
    rng = np.random.default_rng(3)
    n = 5000
    x1 = rng.normal(size=n)
    x2 = 0.8 * x1 + 0.6 * rng.normal(size=n)
    y = x1 + 0.3 * rng.normal(size=n)
    x = pd.DataFrame({"x1": x1, "x2": x2})
    assert spearman(x, y)["x2"] > 0.6
    assert abs(partial_rank_correlation(x, y)["x2"]) < 4 / math.sqrt(n)


def test_constant_column_is_nan_with_note():
    x, y = _linear_case(n=1000)
    x["fixed"] = 3.0
    for f in (spearman, partial_rank_correlation):
        s = f(x, y)
        assert list(s.index) == ["x1", "x2", "x3", "fixed"]
        assert math.isnan(s["fixed"]) and np.isfinite(s[["x1", "x2", "x3"]]).all()
        assert any("fixed" in note for note in s.attrs["notes"])
    # dropping the constant column does not change the others
    ref = partial_rank_correlation(x[["x1", "x2", "x3"]], y)
    pd.testing.assert_series_equal(partial_rank_correlation(x, y)[["x1", "x2", "x3"]], ref, check_names=False)


def test_collinear_input_is_nan():
    rng = np.random.default_rng(4)
    x = pd.DataFrame({"a": rng.normal(size=300)})
    x["b"] = 2.0 * x["a"]  # same ranks
    x["c"] = rng.normal(size=300)
    s = partial_rank_correlation(x, x["a"].to_numpy() + x["c"].to_numpy())
    assert math.isnan(s["a"]) and math.isnan(s["b"]) and np.isfinite(s["c"])


def test_input_errors():
    x = pd.DataFrame({"a": [1.0, 2.0, np.nan]})
    with pytest.raises(InputError):
        spearman(x, np.array([1.0, 2.0, 3.0]))
    with pytest.raises(InputError):
        spearman(pd.DataFrame({"a": [1.0, 2.0]}), np.array([1.0, 2.0, 3.0]))


def test_average_ranks_are_scipys_with_ties():
    from pipeline.stats.sensitivity import average_ranks

    rng = np.random.default_rng(7)
    for x in (rng.normal(size=1001), rng.integers(0, 20, size=5000).astype(float),
              np.array([3.0, 1.0, 3.0, 3.0, -0.0, 0.0]), np.array([]), np.array([2.5])):
        assert np.array_equal(average_ranks(x), stats.rankdata(x, method="average"))


def test_ranking_once_gives_each_function_its_own_numbers():
    from pipeline.stats.sensitivity import rank_correlations

    x, y = _linear_case(n=3000, seed=8, noise=0.5)
    both = rank_correlations(x, {"a": y, "b": -np.exp(y)})
    for name, out in (("a", y), ("b", -np.exp(y))):
        pd.testing.assert_series_equal(both[name][0], spearman(x, out))
        pd.testing.assert_series_equal(both[name][1], partial_rank_correlation(x, out))
    # a decreasing transform of the output flips every coefficient's sign
    np.testing.assert_allclose(both["b"][0], -both["a"][0], atol=1e-12)
