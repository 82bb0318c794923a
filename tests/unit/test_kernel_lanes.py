"""The kernel's lanes: LANES cases stepped side by side in vector loops.

Checked against things computed another way: a Dormand-Prince step written out here from
the tableau and the scalar model, libm's sin, cos and pow, each case integrated on its
own (every step on the scalar side), the model point by point on the dense output, and
the same cases in another order and other lanes."""

import math

import numba
import numpy as np
import pandas as pd
import pytest
from numba import njit

from pipeline.model import inflate_batch, inflate_batch_bands, inflate_batch_history
from pipeline.model import api
from pipeline.model import kernel as k
from pipeline.model.inputs import HISTORY_COLUMNS

FX = HISTORY_COLUMNS.index("f_x")


def _domain_cases(n: int, seed: int) -> pd.DataFrame:
    """Cases over the model's domain with every ending: inflated, collapsed (small C_R),
    stalled and slack lines (steep, slow, heavy), t_max and the step limit, invalid
    inputs and a geometry that cannot exist."""
    rng = np.random.default_rng(seed)
    k_p = 10 ** rng.uniform(-1.0, 2.5, n)
    c_d = rng.uniform(0.8, 1.4, n)
    frame = pd.DataFrame({
        "k_p": k_p,
        "k_t": np.where(rng.random(n) < 0.25, np.inf, k_p * 10 ** rng.uniform(0.01, 2.0, n)),
        "c_d": c_d,
        "c_r": c_d * rng.uniform(0.45, 1.0, n),
        "b_x": rng.uniform(0.0, 1.5, n),
        "b_r": rng.uniform(0.3, 3.0, n),
        "froude": np.where(rng.random(n) < 0.25, np.inf, 10 ** rng.uniform(0.2, 2.5, n)),
        "gamma0": rng.uniform(-1.5, 1.5, n),
        "r0": rng.uniform(0.1, 0.4, n),
        "t_max": np.where(rng.random(n) < 0.05, 3.0, 500.0),
        "max_steps": np.where(rng.random(n) < 0.05, 7.0, 100_000.0),
    })
    frame.loc[:4, "c_d"] = [-1.0, np.nan, 1.1, 1.1, 1.1]  # invalid
    frame.loc[2:3, "x0"] = 2.0  # no cone-sphere up to full inflation
    frame["x0"] = frame["x0"].fillna(1.5 / 0.35)
    return frame


def _same_bits(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a == b) | (np.isnan(a) & np.isnan(b))


@pytest.mark.parametrize("mode", ["paper", "continued"])
def test_a_case_in_a_batch_has_the_bits_of_the_case_alone(mode):
    cases = _domain_cases(700, seed=21)
    params = np.ascontiguousarray(api.batch_parameters(cases, mode=mode,
                                                       stall_velocity_ratio=0.2))
    out = np.empty((len(cases), k.N_OUT))
    status = np.empty(len(cases), dtype=np.int64)
    k.integrate_batch(params, out, status, 3)
    for i in range(len(cases)):
        alone = np.empty(k.N_OUT)
        code = k.integrate(params[i], np.empty(0), alone, np.empty((0, k.N_HIST)), k.new_work())
        assert code == status[i], i
        assert _same_bits(out[i], alone).all(), (i, np.flatnonzero(~_same_bits(out[i], alone)))
    endings = {api.STATUS_NAMES[c] for c in status}
    assert endings >= {"inflated", "collapsed", "stalled", "slack_lines", "invalid_input",
                       "geometry_impossible", "not_inflated_by_t_max", "step_limit"}


def test_a_case_gives_the_same_bits_in_any_lane_beside_any_cases():
    cases = _domain_cases(500, seed=22)
    order = np.random.default_rng(0).permutation(len(cases))
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        first = inflate_batch(cases, mode="continued")
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        shuffled = inflate_batch(cases.iloc[order], mode="continued")
    finally:
        numba.set_num_threads(before)
    pd.testing.assert_frame_equal(shuffled.loc[first.index], first, check_exact=True)


def _random_lanes(rng: np.random.Generator, held: bool) -> np.ndarray:
    """A lane array of LANES plausible openings (or held canopies), mid-flight."""
    lanes = np.zeros(k.N_LANE_ROWS * k.LANES)

    def row(r, values):
        lanes[r * k.LANES:(r + 1) * k.LANES] = values

    n = k.LANES
    row(k.LN_Y + k.Y_XF, rng.uniform(0.0, 10.0, n))
    row(k.LN_Y + k.Y_UF, rng.uniform(0.5, 1.0, n))
    row(k.LN_Y + k.Y_R, 1.0 if held else rng.uniform(0.25, 0.95, n))
    row(k.LN_Y + k.Y_W, 0.0 if held else rng.uniform(0.0, 0.2, n))
    row(k.LN_Y + k.Y_GAMMA, rng.uniform(-1.2, 1.2, n))  # both sides of pi/4
    row(k.LN_H, rng.uniform(0.01, 0.5, n))
    row(k.LN_HELD, 1.0 if held else 0.0)
    for name, lo, hi in [("KC", 0.05, 2.0), ("CD", 0.9, 1.3), ("CR", 0.7, 1.0), ("BX", 0.2, 1.0),
                         ("BR", 0.5, 2.0), ("MU_T", 0.0, 0.05), ("INV_FR2", 0.0, 0.05)]:
        row(getattr(k, f"LN_{name}"), rng.uniform(lo, hi, n))
    row(k.LN_X0, 1.5 / 0.35)
    for lane in range(n):
        at = lambda r: lanes[r * k.LANES + lane]  # noqa: E731
        mu, inv_mass = k.held_constants(at(k.LN_KC), at(k.LN_BX), at(k.LN_MU_T), 1.0)
        lanes[k.LN_HELD_MU * k.LANES + lane] = mu
        lanes[k.LN_HELD_INV_MASS * k.LANES + lane] = inv_mass
        # C_D r^2 and B_x r^3 of the held radius, as load_lane keeps them (r = 1 here)
        lanes[k.LN_HELD_CD_R2 * k.LANES + lane] = at(k.LN_CD)
        lanes[k.LN_HELD_BX_R3 * k.LANES + lane] = at(k.LN_BX)
    row(k.LN_RTOL, 1e-8)
    row(k.LN_ATOL, 1e-10)
    return lanes


def _params_of_lane(lanes: np.ndarray, lane: int) -> np.ndarray:
    p = np.zeros(k.N_PARAMS)
    get = lambda r: lanes[r * k.LANES + lane]  # noqa: E731
    p[k.P_K_C], p[k.P_C_D], p[k.P_C_R] = get(k.LN_KC), get(k.LN_CD), get(k.LN_CR)
    p[k.P_B_X], p[k.P_B_R], p[k.P_X0] = get(k.LN_BX), get(k.LN_BR), get(k.LN_X0)
    return p


@pytest.mark.parametrize("held", [False, True])
def test_a_lane_step_is_the_textbook_dormand_prince_step_of_the_model(held):
    rng = np.random.default_rng(5 + held)
    lanes = _random_lanes(rng, held)
    model = k.rhs_held if held else k.rhs
    first = np.empty(k.N_STATE)
    for lane in range(k.LANES):  # the first stage, as the scalar side gives it
        y = lanes[k.LN_Y * k.LANES + lane::k.LANES][:k.N_STATE].copy()
        p = _params_of_lane(lanes, lane)
        model(y, p, lanes[k.LN_MU_T * k.LANES + lane], lanes[k.LN_INV_FR2 * k.LANES + lane], first)
        for i in range(k.N_STATE):
            lanes[(k.LN_K + i) * k.LANES + lane] = first[i]
    k.lane_step(lanes)
    for lane in range(k.LANES):
        at = lambda r: lanes[r * k.LANES + lane]  # noqa: E731
        y0 = np.array([at(k.LN_Y + i) for i in range(k.N_STATE)])
        h, mu_t, inv_fr2 = at(k.LN_H), at(k.LN_MU_T), at(k.LN_INV_FR2)
        p = _params_of_lane(lanes, lane)
        stages = np.zeros((7, k.N_STATE))
        fx = 0.0
        for s in range(7):
            point = y0 + h * (k.DP_A[s, :s] @ stages[:s])
            fx, ok = model(point, p, mu_t, inv_fr2, stages[s])
            assert ok
        y_new = y0 + h * (k.DP_B @ stages)
        err = h * (k.DP_E @ stages) / (1e-10 + 1e-8 * np.maximum(np.abs(y0), np.abs(y_new)))
        got_y = np.array([at(k.LN_Y_NEW + i) for i in range(k.N_STATE)])
        np.testing.assert_allclose(got_y, y_new, rtol=1e-14, atol=1e-15)
        assert at(k.LN_FX_NEW) == pytest.approx(fx, rel=1e-12, abs=1e-14)
        # the estimate is a difference of nearly equal sums (the fifth- and fourth-order
        # solutions): round-off of h max|k| over the scale, about 1e-8, bounds its agreement
        assert at(k.LN_ERR) == pytest.approx(math.sqrt(np.mean(err**2)), rel=1e-9, abs=1e-7)
        assert at(k.LN_OK) == 1.0
        # the middle of the step on the dense output [4], and f_x there
        mid = y0 + h * (k.DENSE_P.T @ stages).T @ (0.5 ** np.arange(1, 5))
        fx_mid, _ = model(mid, p, mu_t, inv_fr2, np.empty(k.N_STATE))
        assert at(k.LN_FX_MID) == pytest.approx(fx_mid, rel=1e-12, abs=1e-14)


@njit
def _factor(err):
    return k._step_factor(err)


@njit
def _sin_cos(x):
    return k._sin_cos(x)


def test_the_step_size_factor_is_safety_times_the_fifth_root():
    errs = np.concatenate([np.geomspace(2.0**-18, 2.0**11, 20001), 2.0 ** np.arange(-18, 12)])
    got = np.array([_factor(e) for e in errs])
    # Hairer et al.'s controller for a pair of order 4(5): 0.9 err^(-1/(4 + 1))
    np.testing.assert_allclose(got, 0.9 * errs ** (-1.0 / 5.0), rtol=2e-11)
    # beyond the clamp, the factor of the nearer bound (the controller clips it anyway)
    assert _factor(1e-12) == _factor(2.0**-18) and _factor(1e9) == _factor(2.0**11)
    assert min(k.FACTOR_MAX, _factor(2.0**-18)) == k.FACTOR_MAX
    assert max(k.FACTOR_MIN, _factor(2.0**11)) == k.FACTOR_MIN


def test_sin_and_cos_match_libm_to_three_quarters_of_pi_and_are_nan_beyond():
    xs = np.concatenate([np.linspace(-0.75 * math.pi, 0.75 * math.pi, 40001),
                         [0.0, -0.0, math.pi / 4, -math.pi / 4, math.pi / 2, -math.pi / 2]])
    for x in xs:
        s, c = _sin_cos(x)
        assert abs(s - math.sin(x)) <= 3e-16 and abs(c - math.cos(x)) <= 3e-16, x
    for x in (2.4, -2.4, math.inf, -math.inf, math.nan):
        assert all(math.isnan(v) for v in _sin_cos(x))


@pytest.mark.parametrize("mode", ["paper", "continued"])
def test_band_values_are_the_model_on_the_dense_output_within_a_millionth_of_the_peak(mode):
    cases = _domain_cases(300, seed=23)
    inflated = (inflate_batch(cases, mode=mode)["status"] == "inflated").to_numpy()
    cases = cases[inflated].reset_index(drop=True)
    grid = np.linspace(0.0, 2.0 * inflate_batch(cases, mode="paper")["t_inflation"].max(), 401)
    params = np.ascontiguousarray(api.batch_parameters(cases, mode=mode))
    _, history = inflate_batch_history(cases, grid, mode=mode)
    values = np.empty((len(cases), grid.size))
    worst = 0.0
    for i in range(len(cases)):
        out = np.empty(k.N_OUT)
        no_axis = np.empty(0)
        k.integrate_on_grids(params[i], no_axis, out, np.empty((0, k.N_HIST)), k.new_work(),
                             k.CaseBands((grid, no_axis, no_axis, no_axis), np.ones(k.N_CASE_SCALES),
                                         (values[i], no_axis, no_axis, no_axis),
                                         np.empty((1024, k.STEP_ROWS, k.N_STATE))))
        exact = history[i, :, FX]
        assert (np.isnan(values[i]) == np.isnan(exact)).all()
        # f_x jumps where the canopy is held: a point at t_i* itself may fall either side
        away = np.abs(grid - out[k.O_T_INFLATION]) > 1e-9 * out[k.O_T_INFLATION]
        both = away & np.isfinite(values[i])
        worst = max(worst, np.max(np.abs(values[i][both] - exact[both])) / out[k.O_FX_PEAK])
    assert worst < 1e-6
    # the batch pass counts the same values, bit for bit (fine bins: 1e-4 of the peak)
    edges = np.linspace(0.0, 1.2 * np.nanmax(values), 12001)
    reference = np.zeros((grid.size, edges.size + 2), dtype=np.int64)
    k.histogram_counts(values, edges, reference)
    counts = [np.zeros((1, n, edges.size + 2), dtype=np.int64) for n in (grid.size, 0, 0, 0)]
    inflate_batch_bands(cases, grid, np.empty(0), np.ones(len(cases)), np.empty(0),
                        np.ones(len(cases)), edges, edges, counts, mode=mode)
    np.testing.assert_array_equal(counts[0][0], reference)
