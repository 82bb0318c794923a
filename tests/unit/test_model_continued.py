"""The continued mode (the canopy held at full inflation, beyond the paper), the slack-lines
end, and the paper mode's results kept bit for bit."""

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from pipeline.model import (
    CONTINUED_STATUS_MEANINGS,
    STATUS_MEANINGS,
    STATUS_NAMES,
    api,
    inflate,
    inflate_batch,
)
from tests.domain_cases import regression_cases
from tests.reference_model import held_accelerations, solve_continued_reference

def test_paper_mode_new_columns_equal_the_papers():
    got = inflate_batch(regression_cases(150), mode="paper")
    np.testing.assert_array_equal(got["fx_peak"], got["fx_max"])
    np.testing.assert_array_equal(got["t_fx_peak"], got["t_fx_max"])
    assert set(got["continued_status"]) == {"not_continued"}
    inflated = got["status"] == "inflated"
    np.testing.assert_array_equal(got.loc[inflated, "fx_at_inflation"], got.loc[inflated, "fx_end"])
    np.testing.assert_array_equal(got.loc[inflated, "x_f_at_inflation"], got.loc[inflated, "x_f_end"])
    np.testing.assert_array_equal(got.loc[inflated, "velocity_ratio_at_inflation"],
                                  got.loc[inflated, "velocity_ratio_end"])
    assert got.loc[~inflated, "fx_at_inflation"].isna().all()


def test_the_opening_is_the_same_in_both_modes():
    cases = regression_cases(150)
    paper = inflate_batch(cases, mode="paper")
    continued = inflate_batch(cases, mode="continued")
    for name in ("status", "t_inflation", "fx_max", "t_fx_max", "fx_at_inflation",
                 "x_f_at_inflation", "velocity_ratio_at_inflation"):
        pd.testing.assert_series_equal(paper[name], continued[name])
    inflated = continued["status"] == "inflated"
    assert (continued.loc[inflated, "continued_status"] != "not_continued").all()
    assert (continued.loc[~inflated, "continued_status"] == "not_continued").all()
    assert (continued["fx_peak"] >= continued["fx_max"]).all()


def _design(n=32, seed=11):
    u = qmc.Sobol(d=7, scramble=True, seed=seed).random(n)
    cases = []
    for i, row in enumerate(u):
        k_p = 10 ** (-1.0 + 3.0 * row[0])
        k_t = math.inf if row[1] < 0.2 else k_p * 10 ** (0.05 + 2.5 * row[1])
        c_d = 1.0 + 0.2 * row[2]
        cases.append(dict(k_t=k_t, k_p=k_p, c_d=c_d, c_r=c_d * (0.65 + 0.3 * row[3]),
                          b_x=row[4], froude=math.inf if i % 6 == 0 else 3.0 * 10 ** (2 * row[5]),
                          gamma0=-0.4 + 0.8 * row[6]))
    return cases


@pytest.mark.parametrize("case", _design(), ids=[f"case{i}" for i in range(32)])
def test_held_phase_matches_an_independent_dop853_solution(case):
    ref = solve_continued_reference(case, post_inflation=1.0)
    if not ref["inflated"]:
        pytest.skip("does not inflate")
    t_i = ref["t_inflation"]
    grid = np.linspace(0.0, 2.0 * t_i, 81)
    got = inflate(**case, mode="continued", history=grid)
    assert got.status == "inflated"
    assert got.t_inflation == pytest.approx(t_i, rel=1e-6)
    assert got.t_end == pytest.approx(ref["t_end"], rel=1e-6)
    held = got.history[got.history["phase"] == 1.0]
    assert len(held) > 30
    # the kernel's own t_i* sets where its held phase starts: compare where both hold
    held = held[(held["t"] > t_i * (1 + 1e-5)) & (held["t"] <= ref["t_end"])]
    expected = ref["sol"](held["t"].to_numpy())
    scale = np.maximum(np.abs(expected), 1e-3)
    for column, row in (("x_f", 0), ("dxf_dt", 1), ("gamma_rad", 4)):
        err = np.abs(held[column].to_numpy() - expected[row]) / scale[row]
        assert err.max() < 2e-6, column
    fx_ref = np.array([held_accelerations(expected[:, j], ref["c"])[1] for j in range(expected.shape[1])])
    np.testing.assert_allclose(held["f_x"], fx_ref, rtol=2e-6, atol=1e-9)
    np.testing.assert_array_equal(held["r_c"], 1.0)
    np.testing.assert_array_equal(held["drc_dt"], 0.0)
    assert got.x_f_end == pytest.approx(ref["y_end"][0], rel=1e-6)
    assert got.velocity_ratio_end == pytest.approx(ref["y_end"][1], rel=1e-6, abs=1e-9)
    # the whole history's peak: the opening's or the held phase's largest value
    assert got.fx_peak == pytest.approx(max(got.fx_max, ref["fx_held_max"]), rel=1e-6)


def test_infinite_mass_holds_the_steady_drag():
    # k_t = inf, no gravity: the system keeps its speed and the lines carry the full
    # canopy's steady drag, f_x = C_D (dx_f/dt*)^2 = C_D
    for c_d, k_p in ((1.1, 2.0), (0.9, 30.0)):
        got = inflate(math.inf, k_p, c_d=c_d, froude=math.inf, mode="continued", history=301)
        held = got.history[got.history["phase"] == 1.0]
        assert len(held) > 100
        np.testing.assert_allclose(held["f_x"], c_d, rtol=1e-13)
        np.testing.assert_allclose(held["dxf_dt"], 1.0, rtol=1e-13)
        assert got.fx_end == pytest.approx(c_d, rel=1e-13)
        assert got.continued_status == "end_reached"
        assert got.t_end == pytest.approx(2.0 * got.t_inflation, rel=1e-12)


@pytest.mark.parametrize("k_t,k_p,b_x", [(3.0, 1.0, 0.5), (40.0, 10.0, 0.2), (1.2, 0.1, 1.0)])
def test_finite_mass_decelerates_as_the_analytic_drag_law(k_t, k_p, b_x):
    # no gravity: d2x_f/dt*2 = -beta u^2 with beta = (3/8) C_D mu / (1 + mu (k_c + B_x)),
    # mu = 1 / (k_t - k_c), so u = u_i / (1 + beta u_i (t - t_i)) and f_x = C_D u^2 / (1 + mu (k_c + B_x))
    c_d, k_c = 1.1, 0.5 * k_p
    got = inflate(k_t, k_p, b_x=b_x, froude=math.inf, mode="continued", history=401)
    held = got.history[got.history["phase"] == 1.0]
    t = held["t"].to_numpy()
    u = held["dxf_dt"].to_numpy()
    fx = held["f_x"].to_numpy()
    assert np.all(np.diff(u) < 0) and np.all(np.diff(fx) < 0)
    mu = 1.0 / (k_t - k_c)
    beta = 0.375 * c_d * mu / (1.0 + mu * (k_c + b_x))
    u_i = got.velocity_ratio_at_inflation
    u_exact = u_i / (1.0 + beta * u_i * (t - got.t_inflation))
    np.testing.assert_allclose(u, u_exact, rtol=1e-7)
    np.testing.assert_allclose(fx, c_d * u_exact**2 / (1.0 + mu * (k_c + b_x)), rtol=2e-7)
    assert got.fx_end < got.fx_at_inflation


def test_history_phase_and_normalized_grid_past_full_inflation():
    cases = pd.DataFrame({"k_t": [20.0, math.inf], "k_p": [2.0, 5.0]})
    grid = np.linspace(0.0, 2.0, 41)
    results, hist = api.inflate_batch_history(cases, grid, normalized=True, mode="continued")
    for i in range(2):
        t_i = results["t_inflation"].iloc[i]
        finite = np.isfinite(hist[i, :, 0])
        assert finite.all()  # the held phase reaches t* = 2 t_i*
        phase = hist[i, :, 7]
        np.testing.assert_array_equal(phase, np.where(hist[i, :, 0] <= t_i, 0.0, 1.0))
    _, paper = api.inflate_batch_history(cases, grid, normalized=True, mode="paper")
    assert np.isnan(paper[:, grid > 1.0, 0]).all() and (paper[:, grid <= 1.0, 7] == 0).all()


def test_post_inflation_and_mode_are_checked():
    zero = inflate(20.0, 2.0, mode="continued", post_inflation=0.0)
    assert zero.continued_status == "end_reached" and zero.t_end == zero.t_inflation
    assert inflate(20.0, 2.0, mode="continued", post_inflation=-1.0).status == "invalid_input"
    assert inflate(20.0, 2.0, mode="continued", post_inflation=math.nan).status == "invalid_input"
    short = inflate(20.0, 2.0, mode="continued", t_max=25.0)
    assert short.status == "inflated" and short.continued_status == "t_max"
    assert short.t_end == pytest.approx(25.0)
    with pytest.raises(ValueError, match="mode"):
        inflate(20.0, 2.0, mode="extended")
    with pytest.raises(ValueError, match="mode"):
        inflate_batch(pd.DataFrame({"k_t": [20.0], "k_p": [2.0]}), mode="Paper")


def test_every_status_has_a_meaning():
    assert set(STATUS_NAMES.values()) == set(STATUS_MEANINGS)
    assert set(api.CONTINUED_STATUS_NAMES.values()) | {"not_continued"} == set(CONTINUED_STATUS_MEANINGS)


def _steep_low_froude_grid():
    rows = [dict(k_t=k_t, k_p=k_p, froude=fr, gamma0=g) for k_t, k_p, fr, g in itertools.product(
        (2.0, 20.0, math.inf), (0.1, 1.0, 8.0), (1.0, 1.5, 2.0, 3.0), (-1.55, -1.4, -1.2, 1.2, 1.55))]
    return pd.DataFrame(rows)


def test_lines_in_compression_end_the_case_as_slack_lines():
    cases = _steep_low_froude_grid()
    got = inflate_batch(cases)
    slack = got[got["status"] == "slack_lines"]
    assert len(slack) >= 5
    # the climbing trajectories (gamma0 < 0): gravity slows the forebody faster than drag
    # slows the canopy's apparent mass
    assert (cases.loc[slack.index, "gamma0"] < 0).all()
    assert np.abs(slack["fx_end"]).max() < 1e-9
    assert slack["t_inflation"].isna().all() and (slack["r_c_end"] < 1.0).all()
    assert (slack["fx_max"] > 0).all() and (slack["t_end"] > 0).all()
    # the history stops where f_x reaches zero, never below it
    row = cases.loc[slack.index[0]]
    res = inflate(row.k_t, row.k_p, froude=row.froude, gamma0=row.gamma0, history=201)
    assert res.status == "slack_lines"
    assert res.history["f_x"].min() > -1e-9
    assert res.history["t"].iloc[-1] == res.t_end


def test_slack_lines_can_also_end_the_held_phase():
    # climbing at Fr 5-10: gravity slows the held system until C_D u^2 < (8/3) B_x |g|
    cases = pd.DataFrame([dict(k_t=k_t, k_p=k_p, froude=fr, gamma0=g, b_x=b_x)
                          for k_t, k_p, fr, g, b_x in itertools.product(
                              (2.0, 20.0), (0.1, 1.0), (5.0, 10.0), (-1.55, -1.2), (0.5, 1.0))])
    got = inflate_batch(cases, mode="continued", post_inflation=3.0)
    held_slack = got[got["continued_status"] == "slack_lines"]
    assert len(held_slack) >= 5
    assert (held_slack["status"] == "inflated").all()
    later = held_slack["t_end"] > held_slack["t_inflation"]
    assert later.sum() >= 3
    assert np.abs(held_slack.loc[later, "fx_end"]).max() < 1e-9
    # or at once: the held force is already negative at full inflation
    at_once = held_slack[~later]
    assert (at_once["fx_end"] < 0).all() and (at_once["t_end"] == at_once["t_inflation"]).all()
    for i in at_once.index:
        c = cases.loc[i]
        g = math.sin(at_once.at[i, "gamma_end_rad"]) / c.froude**2
        u = at_once.at[i, "velocity_ratio_end"]
        mu = 1.0 / (c.k_t - 0.5 * c.k_p)
        expected = (1.1 * u**2 + 8.0 / 3.0 * c.b_x * g) / (1.0 + mu * (0.5 * c.k_p + c.b_x))
        assert at_once.at[i, "fx_end"] == pytest.approx(expected, rel=1e-12)


def test_a_held_phase_that_fails_makes_the_case_fail():
    # The opening takes n steps in the paper mode; in the continued mode the step limit
    # then falls inside the held phase: the case has no peak over its history.
    opening = inflate(20.0, 2.0, mode="paper")
    assert opening.status == "inflated"
    limit = opening.n_steps + 3
    failed = inflate(20.0, 2.0, mode="continued", max_steps=limit)
    assert failed.status == "held_phase_failed" and not failed.inflated
    assert failed.continued_status == "step_limit"
    assert failed.fx_max == opening.fx_max  # the opening itself is unchanged
    batch = inflate_batch(pd.DataFrame({"k_t": [20.0, 20.0], "k_p": [2.0, 2.0], "max_steps": [limit, 100_000]}),
                          mode="continued")
    assert list(batch["status"]) == ["held_phase_failed", "inflated"]
    assert list(batch["continued_status"]) == ["step_limit", "end_reached"]


def test_every_model_entry_point_names_its_mode_default_the_monte_carlos():
    import inspect

    from pipeline.montecarlo import evaluate

    for function in (inflate, inflate_batch, api.inflate_batch_bands, api.inflate_batch_history,
                     api.batch_parameters, evaluate.simulate_cases, evaluate.simulate_case_columns):
        assert inspect.signature(function).parameters["mode"].default == "continued", function.__name__
    # the default runs the held phase: the history goes past full inflation
    result = inflate(20.0, 2.0)
    assert result.continued_status == "end_reached" and result.t_end > result.t_inflation
