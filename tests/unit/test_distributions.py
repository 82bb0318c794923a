"""Dispersions and sampling designs against scipy, analytic results and their definitions."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from scipy.stats import qmc

from pipeline.experiments import (
    BLOCK_SIZE,
    parse_distribution,
    sample,
    sample_blocks,
    uniform_blocks,
    uniforms,
    validate_experiment,
)
from pipeline.experiments.distributions import U_MIN

N = 4000


def _draw(spec: dict, n: int = N, seed: int = 7) -> np.ndarray:
    dist = parse_distribution(spec, "test.yaml: x")
    return dist.ppf(np.random.default_rng(seed).random(n))


@pytest.mark.parametrize(
    "spec, reference",
    [
        ({"dist": "normal", "mean": 3.0, "std": 2.0}, stats.norm(3.0, 2.0)),
        (
            {"dist": "truncated_normal", "mean": 1.0, "std": 0.5, "low": 0.4, "high": 2.5},
            stats.truncnorm((0.4 - 1.0) / 0.5, (2.5 - 1.0) / 0.5, loc=1.0, scale=0.5),
        ),
        ({"dist": "uniform", "low": -2.0, "high": 5.0}, stats.uniform(-2.0, 7.0)),
        ({"dist": "triangular", "low": 1.0, "mode": 1.5, "high": 4.0}, stats.triang(0.5 / 3.0, loc=1.0, scale=3.0)),
        ({"dist": "lognormal", "median": 2.0, "sigma_log": 0.3}, stats.lognorm(0.3, scale=2.0)),
        ({"dist": "log_uniform", "low": 0.05, "high": 500.0}, stats.loguniform(0.05, 500.0)),
    ],
    ids=["normal", "truncated_normal", "uniform", "triangular", "lognormal", "log_uniform"],
)
def test_continuous_kinds_match_scipy(spec, reference):
    x = _draw(spec)
    assert stats.kstest(x, reference.cdf).pvalue > 1e-3
    assert abs(x.mean() - reference.mean()) < 5 * reference.std() / math.sqrt(N)
    assert x.std() == pytest.approx(reference.std(), rel=0.06)


def test_moments_from_definitions():
    # Means and spreads written from the definitions, not from scipy.
    tri = parse_distribution({"dist": "triangular", "low": 1.0, "mode": 2.0, "high": 6.0}, "t: x")
    assert tri.mean() == pytest.approx((1 + 2 + 6) / 3)
    logn = _draw({"dist": "lognormal", "median": 2.0, "sigma_log": 0.3}, n=20000)
    assert np.log(logn).mean() == pytest.approx(math.log(2.0), abs=0.01)
    assert np.log(logn).std() == pytest.approx(0.3, rel=0.03)
    logu = _draw({"dist": "log_uniform", "low": 0.05, "high": 500.0}, n=20000)
    # ln X uniform on [ln 0.05, ln 500]: a quarter of the points below 10^(-1.3 + 4/4).
    assert np.mean(logu < 0.5) == pytest.approx(0.25, abs=0.01)
    trunc = _draw({"dist": "truncated_normal", "mean": 0.0, "std": 1.0, "low": 0.0}, n=20000)
    # Half-normal: mean sqrt(2/pi).
    assert trunc.min() >= 0.0
    assert trunc.mean() == pytest.approx(math.sqrt(2 / math.pi), abs=0.02)


def test_discrete_frequencies():
    spec = {"dist": "discrete", "values": [30.0, 10.0, 20.0], "weights": [0.5, 0.2, 0.3]}
    x = _draw(spec, n=20000)
    counts = np.array([(x == v).sum() for v in (10.0, 20.0, 30.0)])
    assert counts.sum() == x.size
    chi2 = stats.chisquare(counts, f_exp=x.size * np.array([0.2, 0.3, 0.5]))
    assert chi2.pvalue > 1e-3
    # The quantile function is monotone (values sorted), so a copula acts on ranks.
    dist = parse_distribution(spec, "t: x")
    assert list(dist.ppf(np.array([0.1, 0.3, 0.6, 0.99]))) == [10.0, 20.0, 30.0, 30.0]
    equal = parse_distribution({"dist": "discrete", "values": [1.0, 2.0]}, "t: x")
    assert equal.params["weights"] == (0.5, 0.5)


def test_ppf_is_finite_at_the_ends():
    dist = parse_distribution({"dist": "normal", "mean": 0.0, "std": 1.0}, "t: x")
    values = dist.ppf(np.array([0.0, 1.0]))
    assert np.all(np.isfinite(values))
    assert values[0] == pytest.approx(stats.norm.ppf(U_MIN))


# --------------------------------------------------------------------------- designs


def _experiment(dimensionless: dict, method: str = "sobol", n: int = 1000, seed: int = 3, correlations=None):
    raw = {
        "name": "t",
        "dimensionless": {"k_t": 1000.0, "k_p": 10.0, "c_d": 1.1, "c_r": 0.85, **dimensionless},
        "sampling": {"method": method, "n": n, "seed": seed},
    }
    if correlations:
        raw["correlations"] = correlations
    return validate_experiment(raw, "test.yaml", calibration_path=None)


def test_latin_hypercube_stratification():
    n = 128
    u = uniforms("latin_hypercube", n, 4, seed=11)
    for column in u.T:
        # Each of the n equal strata holds exactly one point.
        assert sorted(np.floor(column * n).astype(int)) == list(range(n))
    # Through an experiment: a uniform(0, 1) input keeps the property.
    exp = _experiment({"r0": {"dist": "uniform", "low": 0.0, "high": 1.0},
                       "b_x": {"dist": "uniform", "low": 0.0, "high": 2.0}}, "latin_hypercube", n)
    cases = sample(exp)
    assert sorted(np.floor(cases["r0"].to_numpy() * n).astype(int)) == list(range(n))
    assert sorted(np.floor(cases["b_x"].to_numpy() / 2.0 * n).astype(int)) == list(range(n))


@pytest.mark.filterwarnings("ignore:The balance properties")
def test_sobol_blocks_equal_the_sequence_drawn_at_once():
    n, d, seed = BLOCK_SIZE + 1000, 3, 5
    blocks = list(uniform_blocks("sobol", n, d, seed))
    assert [len(b) for b in blocks] == [BLOCK_SIZE, 1000]
    whole = qmc.Sobol(d, scramble=True, rng=seed).random(n)
    np.testing.assert_array_equal(np.concatenate(blocks), whole)


@pytest.mark.parametrize("method", ["sobol", "monte_carlo"])
def test_block_independence_and_determinism(method):
    exp = _experiment({
        "k_p": {"dist": "lognormal", "median": 10.0, "sigma_log": 0.5},
        "b_r": {"dist": "triangular", "low": 0.5, "mode": 1.0, "high": 2.0},
        "r0": {"dist": "truncated_normal", "mean": 0.25, "std": 0.03, "low": 0.15, "high": 0.35},
    }, method, seed=42)
    small = sample(exp, n=70000)
    large = sample(exp, n=100000)
    pd.testing.assert_frame_equal(small, large.iloc[:70000])
    again = sample(exp, n=70000)
    pd.testing.assert_frame_equal(small, again)
    blocks = list(sample_blocks(exp, n=100000))
    assert [len(b) for b in blocks] == [BLOCK_SIZE, 100000 - BLOCK_SIZE]
    pd.testing.assert_frame_equal(pd.concat(blocks, ignore_index=True), large)
    assert list(large["case_id"]) == list(range(100000))
    other = sample(exp, n=1000, seed=43)
    assert not np.allclose(other["k_p"].to_numpy(), small["k_p"].to_numpy()[:1000])


@pytest.mark.parametrize("method, rho", [("monte_carlo", 0.6), ("sobol", -0.7), ("latin_hypercube", 0.3)])
def test_copula_rank_correlation(method, rho):
    exp = _experiment(
        {"k_p": {"dist": "lognormal", "median": 10.0, "sigma_log": 1.0},
         "b_r": {"dist": "uniform", "low": 0.5, "high": 2.0},
         "b_x": {"dist": "triangular", "low": 0.2, "mode": 0.3, "high": 1.0}},
        method, n=20000, seed=9,
        correlations=[["dimensionless.k_p", "dimensionless.b_r", rho]],
    )
    cases = sample(exp)
    expected = 6 / math.pi * math.asin(rho / 2)  # Spearman's rho of a Gaussian copula
    assert stats.spearmanr(cases["k_p"], cases["b_r"]).statistic == pytest.approx(expected, abs=0.02)
    # An input outside the correlation stays independent.
    assert abs(stats.spearmanr(cases["k_p"], cases["b_x"]).statistic) < 0.03
    # The marginals are unchanged by the copula.
    assert stats.kstest(cases["b_r"], stats.uniform(0.5, 1.5).cdf).pvalue > 1e-3


def test_dimension_order_is_the_schema_order():
    a = _experiment({"b_x": {"dist": "uniform", "low": 0.2, "high": 1.0},
                     "b_r": {"dist": "uniform", "low": 0.5, "high": 2.0}})
    b = _experiment({"b_r": {"dist": "uniform", "low": 0.5, "high": 2.0},
                     "b_x": {"dist": "uniform", "low": 0.2, "high": 1.0}})
    pd.testing.assert_frame_equal(sample(a, n=64), sample(b, n=64))


def test_constants_only():
    cases = sample(_experiment({}), n=10)
    assert len(cases) == 10
    assert (cases["k_p"] == 10.0).all()


def test_log_student_t_inverse_cdf_is_scipys_t():
    from pipeline.errors import InputError
    from pipeline.experiments.distributions import parse_distribution as parse
    d = parse({"dist": "log_student_t", "median": 1.3, "sigma_log": 0.3, "df": 9}, "x")
    u = np.array([1e-4, 0.1, 0.5, 0.9, 0.99865])
    expected = 1.3 * np.exp(0.3 * stats.t.ppf(u, 9))
    assert np.allclose(d.ppf(u), expected, rtol=1e-12)
    assert np.allclose(d.cdf(expected), u, rtol=1e-10)
    assert d.support() == (0.0, math.inf) and d.median() == pytest.approx(1.3)
    assert d.mean() == math.inf  # no Student-t has a finite exponential moment
    for bad, field in (({"df": 0}, "df"), ({"median": -1.0}, "median"), ({"sigma_log": 0.0}, "sigma_log")):
        spec = {"dist": "log_student_t", "median": 1.0, "sigma_log": 0.3, "df": 5, **bad}
        with pytest.raises(InputError, match=rf"x\.{field}"):
            parse(spec, "x")


def test_gamma_inverse_cdf_is_scipys_gamma_and_chi2_over_df():
    from pipeline.errors import InputError
    from pipeline.experiments.distributions import parse_distribution as parse
    df = 7.0
    d = parse({"dist": "gamma", "shape": df / 2, "scale": 2 / df}, "x")
    u = np.array([1e-6, 0.1, 0.5, 0.9, 0.99865])
    assert np.allclose(d.ppf(u), stats.chi2.ppf(u, df) / df, rtol=1e-10)  # chi2(df) / df
    assert np.allclose(d.cdf(d.ppf(u)), u, rtol=1e-10)
    assert d.mean() == pytest.approx(1.0) and d.std() == pytest.approx(math.sqrt(2 / df))
    assert d.support() == (0.0, math.inf)
    for bad in ("shape", "scale"):
        with pytest.raises(InputError, match=rf"x\.{bad}: {bad} must be > 0"):
            parse({"dist": "gamma", "shape": 1.0, "scale": 1.0, bad: 0.0}, "x")


def test_multivariate_student_t_is_refused_unless_it_is_one():
    from pipeline.errors import InputError
    from pipeline.experiments.multivariate import parse_multivariate_student_t as parse
    ok = parse([0.0, 1.0], [[1.0, 0.5], [0.5, 2.0]], 5, "x")
    assert np.allclose(ok.cholesky @ ok.cholesky.T, [[1.0, 0.5], [0.5, 2.0]])
    for args, match in (
        (([0.0], [[1.0, 0.0], [0.0, 1.0]], 5), r"x\.scale: expected a 1 x 1 matrix"),
        (([0.0, 0.0], [[1.0, 0.2], [0.3, 1.0]], 5), "not symmetric"),
        (([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]], 5), "not positive definite"),
        (([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]], 0), r"x\.df: df must be > 0"),
        (("ab", [[1.0]], 5), r"x\.location: expected a list of numbers"),
    ):
        with pytest.raises(InputError, match=match):
            parse(*args, "x")


def test_fast_inverse_cdfs_give_scipys_bits():
    # the kinds whose inverse CDF is scipy.stats' formula written out (without its call
    # overhead): their numbers must stay those of the frozen scipy distributions
    from pipeline.experiments.distributions import U_MAX, U_MIN, parse_distribution

    rng = np.random.default_rng(5)
    u = np.concatenate([rng.random(20000), [0.0, U_MIN, 0.5, U_MAX, 1.0]])
    specs = [
        {"dist": "normal", "mean": 42700.0, "std": 1000.0},
        {"dist": "uniform", "low": 0.4, "high": 0.6},
        {"dist": "log_uniform", "low": 0.05, "high": 500.0},
        {"dist": "triangular", "low": 0.2, "mode": 0.25, "high": 0.3},
        {"dist": "triangular", "low": 1.0, "mode": 1.0, "high": 4.0},
        {"dist": "lognormal", "median": 2.0, "sigma_log": 0.3},
    ]
    for spec in specs:
        d = parse_distribution(spec, "test")
        reference = d._frozen.ppf(np.clip(u, U_MIN, U_MAX))
        np.testing.assert_array_equal(d.ppf(u), reference, err_msg=str(spec))


def test_truncated_normal_and_log_student_t_agree_with_scipy():
    # these two take faster routes than scipy.stats (one Phi^-1 per value; a table of the
    # Student-t quantile): equal to scipy.stats to 1e-12 over the whole range
    from pipeline.experiments.distributions import U_MAX, U_MIN, parse_distribution

    rng = np.random.default_rng(5)
    tails = np.exp(rng.uniform(math.log(1e-12), math.log(0.5), 20000))
    u = np.concatenate([rng.random(20000), tails, 1.0 - tails, [1e-12, 0.5, 1 - 1e-12, 0.0, U_MIN, U_MAX, 1.0]])
    specs = [
        {"dist": "truncated_normal", "mean": 14.1, "std": 0.42, "low": 12.8, "high": 15.4},
        {"dist": "truncated_normal", "mean": 0.0, "std": 1.0, "low": 0.5, "high": 3.0},
        {"dist": "truncated_normal", "mean": 0.0, "std": 1.0, "low": -3.0, "high": -0.2},
        {"dist": "truncated_normal", "mean": 1.0, "std": 0.2, "high": 1.1},
        {"dist": "truncated_normal", "mean": 1.0, "std": 0.2, "low": 1.0},
        {"dist": "truncated_normal", "mean": 0.8, "std": 0.02, "low": 0.0},
        {"dist": "log_student_t", "median": 1.05, "sigma_log": 0.12, "df": 9.0},
        {"dist": "log_student_t", "median": 0.9, "sigma_log": 0.05, "df": 4.0},
        {"dist": "log_student_t", "median": 1.2, "sigma_log": 0.3, "df": 7.0},
        {"dist": "log_student_t", "median": 1.0, "sigma_log": 0.3, "df": 0.5},
    ]
    for spec in specs:
        d = parse_distribution(spec, "test")
        reference = d._frozen.ppf(np.clip(u, U_MIN, U_MAX))
        with np.errstate(over="ignore"):  # df = 0.5 reaches exp(1e24) in its tails
            if d.kind == "log_student_t":
                reference = np.exp(reference)
            np.testing.assert_allclose(d.ppf(u), reference, rtol=1e-12, atol=0.0, err_msg=str(spec))


@pytest.mark.parametrize("df", [1.0, 1.5, 2.0, 3.0, 4.0, 7.0, 9.0, 30.0, 1e3, 1e6, 1e10])
def test_student_t_quantile_table_is_scipys_quantile(df):
    # t itself, relative to max(1, |t|): from the median (t = 0) out to p = 2**-53,
    # where t reaches 3e15 for df = 1
    from scipy import special

    from pipeline.experiments.student_t import U_MAX, U_MIN, StudentTQuantile

    rng = np.random.default_rng(8)
    tails = np.exp(rng.uniform(math.log(U_MIN), math.log(0.5), 50000))
    u = np.concatenate([rng.random(50000), tails, 1.0 - tails, 0.5 + rng.uniform(-1e-6, 1e-6, 1000),
                        [U_MIN, 0.5, U_MAX]])
    if df == 4.0:
        # stdtrit's closed form for df = 4 cancels near the median (it gives 0 within 1e-8
        # of it): the same closed form in extended precision instead, away from the median
        # where even that cancels
        u = u[np.abs(u - 0.5) > 1e-3]
        p = u.astype(np.longdouble)
        alpha = 4 * p * (1 - p)
        q = np.cos(np.arccos(np.sqrt(alpha)) / 3) / np.sqrt(alpha)
        reference = (np.sign(p - 0.5) * 2 * np.sqrt(q - 1)).astype(float)
        tolerance = 1e-11  # the table's knots are stdtrit's
    else:
        reference = special.stdtrit(df, u)
        tolerance = 1e-13
    got = StudentTQuantile(df)(u)
    assert np.all(np.abs(got - reference) <= tolerance * np.maximum(1.0, np.abs(reference))), df
    assert StudentTQuantile(df)(np.array([0.5]))[0] == 0.0
    assert np.all(np.diff(StudentTQuantile(df)(np.linspace(U_MIN, U_MAX, 100001))) >= 0)


@pytest.mark.parametrize("a", [1, 2, 5, 19, 20, 21, 50, 500, 5000, 50000, 500000])
def test_log_gamma_half_ratio_is_the_product_formula(a):
    # Gamma(a + 1/2) / Gamma(a) = (sqrt(pi) / 2) prod_{k=1}^{a-1} (1 + 1/(2k)) for integer a,
    # summed exactly in logs (math.fsum)
    from pipeline.experiments.student_t import log_gamma_half_ratio

    exact = math.fsum([math.log(math.sqrt(math.pi) / 2), *(math.log1p(0.5 / k) for k in range(1, a))])
    assert log_gamma_half_ratio(float(a)) == pytest.approx(exact, rel=0, abs=1e-14)
    assert log_gamma_half_ratio(0.5) == pytest.approx(-0.5 * math.log(math.pi), rel=1e-15)


def test_student_t_quantile_table_refuses_df_below_one():
    from pipeline.experiments.student_t import StudentTQuantile

    with pytest.raises(ValueError, match="df"):
        StudentTQuantile(0.5)


def test_inverse_cdfs_do_not_depend_on_the_array_they_are_computed_in():
    # a value's bits are its own, whatever the length of the block around it and its
    # place in it: what keeps the cases the same whatever the block or chunk size
    specs = [
        {"dist": "normal", "mean": 3.0, "std": 2.0},
        {"dist": "truncated_normal", "mean": 14.1, "std": 0.42, "low": 12.8, "high": 15.4},
        {"dist": "truncated_normal", "mean": 0.8, "std": 0.02, "low": 0.0},
        {"dist": "uniform", "low": -2.0, "high": 5.0},
        {"dist": "log_uniform", "low": 0.05, "high": 500.0},
        {"dist": "triangular", "low": 1.0, "mode": 1.5, "high": 4.0},
        {"dist": "lognormal", "median": 2.0, "sigma_log": 0.3},
        {"dist": "log_student_t", "median": 1.05, "sigma_log": 0.12, "df": 9.0},
        {"dist": "discrete", "values": [30.0, 10.0, 20.0], "weights": [0.5, 0.2, 0.3]},
    ]
    u = np.random.default_rng(4).random(1037)
    for spec in specs:
        d = parse_distribution(spec, "t")
        whole = d.ppf(u)
        pieces = np.concatenate([d.ppf(u[:5]), d.ppf(u[5:518]), d.ppf(u[518:1030]), d.ppf(u[1030:])])
        one_by_one = np.array([d.ppf(u[i:i + 1])[0] for i in range(0, u.size, 7)])
        np.testing.assert_array_equal(whole, pieces, err_msg=str(spec))
        np.testing.assert_array_equal(whole[::7], one_by_one, err_msg=str(spec))
        np.testing.assert_array_equal(whole[::3], d.ppf(u[::3]), err_msg=str(spec))  # strided input


def test_truncated_normal_keeps_the_far_tail_of_a_one_sided_truncation():
    # Above the median of a normal truncated below, P(X > x) = (1 - u) P(X > low) / ...:
    # the quantile is the normal's inverse survival function of (1 - u) times the mass.
    from pipeline.experiments.distributions import truncated_normal_ppf

    u = 1.0 - np.exp(np.linspace(math.log(1e-15), math.log(0.4), 2000))
    tail = 1.0 - u  # exactly
    for a in (-20.0, -2.0, 0.0, 3.0):
        expected = stats.norm.isf(tail * stats.norm.sf(a))
        np.testing.assert_allclose(truncated_normal_ppf(u, a, math.inf), expected, rtol=1e-13)
        # and the lower tail of one truncated above, by symmetry
        np.testing.assert_allclose(truncated_normal_ppf(tail, -math.inf, -a), -expected, rtol=1e-13)
    # every value inside [a, b], the ends included
    u = np.concatenate([np.random.default_rng(3).random(10000), [2.0**-53, 0.5, 1 - 2.0**-53]])
    for a, b in ((-3.0, 3.0), (0.0, 1e-3), (5.0, 7.0), (-7.0, -5.0), (-1.0, math.inf)):
        x = truncated_normal_ppf(u, a, b)
        assert np.all((x >= a) & (x <= b))


def test_copula_gives_scipy_stats_bits():
    from scipy import stats

    from pipeline.experiments.sampling import copula

    u = np.random.default_rng(6).random((5000, 3))
    corr = np.array([[1.0, 0.5, 0.2], [0.5, 1.0, -0.3], [0.2, -0.3, 1.0]])
    lower = np.linalg.cholesky(corr)
    reference = stats.norm.cdf(stats.norm.ppf(np.clip(u, 2.0**-53, 1 - 2.0**-53)) @ lower.T)
    np.testing.assert_array_equal(copula(u, corr), reference)


def test_the_default_chunk_is_one_row_group_of_the_cases_file():
    """simulate's chunk (params.yaml, its one home) is one row group of the cases file as
    the sample stage writes it (a block of the design): a chunk then reads one group, from
    a memory map, without a copy."""
    from tests.fixtures_params import shipped

    assert shipped("simulate")["chunk_size"] == BLOCK_SIZE
