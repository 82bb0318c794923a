"""The design load against the number of tests of the type, checked against the order
statistic of a known law (scipy's Student-t quantile at the limit's rank), not the code's
own draw."""

import math

import numpy as np
import pytest
from scipy import stats

from pipeline.stats.design_load import DESIGN_LOAD_CONFIDENCE, DESIGN_LOAD_CONTENT
from pipeline.stats.order_statistics import tolerance_upper_index
from pipeline.stats.price_of_evidence import design_load_by_test_count, force_factor_law

M, S, NU0, N0 = 0.1, 0.3, 19.0, 10


def residual_record(n0: int = N0) -> dict:
    return {"applied": True, "scheme": "residual_factor",
            "factors": {"force": {"n": n0, "bias_log": -M, "sigma_log": S * math.sqrt(1 + 1 / n0), "df": NU0}}}


def reconstruction_record(n0: int = N0) -> dict:
    scale = [[0.01, 0.002], [0.002, S * S * (1 + 1 / n0)]]
    return {"applied": True, "scheme": "reconstruction",
            "distribution": {"location": [-0.2, M], "scale": scale, "df": NU0},
            "factors": {"force": {"n": n0}}}


@pytest.mark.parametrize("record", [residual_record(), reconstruction_record()])
def test_both_schemes_give_the_same_law_of_the_force_factor(record):
    m, s, nu, n0 = force_factor_law(record)
    assert (m, nu, n0) == (pytest.approx(M), NU0, N0) and s == pytest.approx(S)


def test_the_design_load_of_unit_peaks_is_the_factor_laws_quantile_at_the_limits_rank():
    n = 400_000
    rows = design_load_by_test_count(np.ones(n), np.ones(n, bool), residual_record(), test_counts=(3, 30), seed=3)
    k = tolerance_upper_index(n, DESIGN_LOAD_CONTENT, DESIGN_LOAD_CONFIDENCE)
    for row in rows:
        nu = NU0 + row["n_tests"] - N0
        scale = S * math.sqrt(1 + 1 / row["n_tests"])
        expected = math.exp(M + scale * stats.t.ppf(k / (n + 1), nu))
        # the order statistic's spread at this rank: about 2 % in the load
        assert row["design_load_N"] == pytest.approx(expected, rel=0.04)
        assert row["df"] == nu
        assert row["force_factor_p99865"] == pytest.approx(math.exp(M + scale * stats.t.ppf(0.99865, nu)))


def test_more_tests_never_raise_the_design_load_and_todays_count_is_marked():
    rng = np.random.default_rng(0)
    peaks = rng.lognormal(11.0, 0.2, 20_000)
    rows = design_load_by_test_count(peaks, np.ones(peaks.size, bool), reconstruction_record(n0=4))
    loads = [r["design_load_N"] for r in rows]
    assert [r["n_tests"] for r in rows] == sorted(r["n_tests"] for r in rows)
    assert all(a >= b for a, b in zip(loads, loads[1:]))
    assert [r["n_tests"] for r in rows if r["today"]] == [4]


def test_failures_count_as_exceedances_and_too_many_leave_no_design_load():
    n = 20_000
    inflated = np.ones(n, bool)
    inflated[: n // 10] = False  # 10 % failed: far above the 0.135 % the limit allows
    rows = design_load_by_test_count(np.ones(n), inflated, residual_record(), test_counts=(5,))
    assert all(r["design_load_N"] is None and "failures" in r["reason"] for r in rows)


def test_a_record_without_a_factor_gives_nothing():
    assert design_load_by_test_count(np.ones(10), np.ones(10, bool), {"applied": False}) == []


@pytest.mark.parametrize("nu, n_failed, seed", [(19.0, 0, 1), (11.0, 40, 2), (1.5, 0, 3), (2.0, 3000, 4)])
def test_the_bracketed_quantiles_give_the_design_load_of_the_exact_ones_to_the_bit(nu, n_failed, seed):
    # reference: every factor by scipy's Student-t quantile, the design load of them all
    from scipy import special

    from pipeline.stats.design_load import design_load_value
    from pipeline.stats.price_of_evidence import _U_GRID, factored_loads_at_the_top

    rng = np.random.default_rng(seed)
    peaks = rng.lognormal(11.0, 0.2, 60_000)
    u = np.random.default_rng(seed + 100).random(peaks.size)
    exact = peaks * np.exp(M + S * special.stdtrit(nu, u))
    cell = np.searchsorted(_U_GRID, u, side="right") - 1
    loads = factored_loads_at_the_top(peaks, u, cell, M, S, nu, n_failed)
    assert design_load_value(loads, n_failed) == design_load_value(exact, n_failed)
    assert np.all(loads <= exact)  # the others only from below
