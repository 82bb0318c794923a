"""The staged reference of a reefed opening (tests/reference_reefed.py) against the
unreefed reference, analytic limits, the paper's Eq. 7, and the radial equation: so that
the kernel's reefed phase can later be tested against it."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.physics.reefing import line_radial_force, reefed_radius
from tests.reference_model import (
    accelerations,
    case_and_start,
    derivatives,
    held_accelerations,
    line_force,
    solve_continued_reference,
    solve_reference,
)
from tests.reference_reefed import at, hold_accelerations, solve_staged_reference

CASES = [
    dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85),
    dict(k_t=3.0, k_p=1.0, c_d=1.0, c_r=0.8, b_x=0.3, froude=10.0, gamma0=0.2),
    dict(k_t=math.inf, k_p=5.0, c_d=1.2, c_r=1.0),
]


def _compare_with_unreefed(staged, unreefed, case, t_grid):
    """The staged solution against the unreefed reference at every t* of t_grid: the
    opening (Eqs. 7-10 from the paper's start) before t_i*, the held phase after."""
    c, y0 = case_and_start(case)
    opening = solve_ivp(derivatives, (0.0, unreefed["t_inflation"]), y0, method="DOP853", rtol=1e-12,
                        atol=1e-14, dense_output=True, args=(c,))
    for t in t_grid:
        y, fx, _ = at(staged, t)
        if t < unreefed["t_inflation"]:
            y_ref = opening.sol(t)
            fx_ref = line_force(y_ref, c)
        else:
            y_ref = unreefed["sol"](t)
            fx_ref = held_accelerations(y_ref, unreefed["c"])[1]
        np.testing.assert_allclose(y, y_ref, rtol=1e-7, atol=1e-9)
        assert fx == pytest.approx(fx_ref, rel=1e-7, abs=1e-9)


@pytest.mark.parametrize("case", CASES, ids=["finite", "gravity", "infinite"])
def test_a_ratio_of_one_is_the_unreefed_opening(case):
    # a stage whose drag-area ratio is 1 has r_r = 1: the opening reaches full inflation in
    # that stage and is held there as the continued mode holds it, whatever its disreef time
    r_r = float(reefed_radius(1.0))
    assert r_r == 1.0
    unreefed = solve_continued_reference(case, post_inflation=1.0)
    staged = solve_staged_reference(case, [(r_r, 0.5 * unreefed["t_inflation"] * 3.0)], peaks=False)
    assert staged["status"] == "end reached"
    assert staged["t_full"] == pytest.approx(unreefed["t_inflation"], rel=1e-9)
    assert staged["t_end"] == pytest.approx(unreefed["t_end"], rel=1e-9)
    np.testing.assert_allclose(staged["y_end"], unreefed["y_end"], rtol=1e-8, atol=1e-10)
    _compare_with_unreefed(staged, unreefed, case, np.linspace(0.0, unreefed["t_end"], 23))
    assert staged["stages"][0]["status"] == "reached"


@pytest.mark.parametrize("case", CASES, ids=["finite", "gravity", "infinite"])
def test_a_disreef_time_of_zero_is_the_unreefed_opening(case):
    unreefed = solve_continued_reference(case, post_inflation=1.0)
    staged = solve_staged_reference(case, [(0.4, 0.0), (0.7, 0.0)], peaks=False)
    assert [s["status"] for s in staged["stages"]] == ["skipped", "skipped", "reached"]
    assert staged["t_full"] == pytest.approx(unreefed["t_inflation"], rel=1e-9)
    assert staged["t_end"] == pytest.approx(unreefed["t_end"], rel=1e-9)
    np.testing.assert_allclose(staged["y_end"], unreefed["y_end"], rtol=1e-8, atol=1e-10)
    _compare_with_unreefed(staged, unreefed, case, np.linspace(0.0, unreefed["t_end"], 23))


@pytest.mark.parametrize("ratio", [0.05, 0.2, 0.5])
def test_a_held_stage_with_infinite_mass_carries_the_steady_reefed_drag(ratio):
    # k_t = inf, no gravity, never disreefed: held at r_r the lines carry C_D r_r^2, i.e.
    # the full canopy's steady drag C_D times the stage's drag-area ratio
    c_d = 1.1
    r_r = float(reefed_radius(ratio))
    case = dict(k_t=math.inf, k_p=2.0, c_d=c_d, c_r=0.85 * c_d, froude=math.inf)
    staged = solve_staged_reference(case, [(r_r, math.inf)], t_max=200.0, peaks=False)
    assert staged["status"] == "not inflated by t_max"
    holds = [s for s in staged["segments"] if s.kind == "hold"]
    assert len(holds) == 1 and holds[0].t1 == pytest.approx(200.0)
    for t in np.linspace(holds[0].t0, 200.0, 9):
        y, fx, kind = at(staged, t)
        assert kind == "hold" and y[2] == r_r and y[3] == 0.0
        assert fx == pytest.approx(c_d * r_r**2, rel=1e-12)
        assert fx == pytest.approx(c_d * ratio, rel=1e-12)
    # tight (0.05: r_r = 0.224 below r0 = 0.25): held from t* = 0, no inflating phase
    assert (holds[0].t0 == 0.0) == (r_r <= 0.25)


def test_with_gravity_the_held_force_tends_to_the_steady_reefed_drag():
    # k_t = inf and Fr finite: the held canopy's f_x = C_D r_r^2 u^2 + (8/3) B_x r_r^3 g
    # (the apparent mass is accelerated by gravity with the system but feels none itself)
    c_d, b_x, fr, r_r = 1.0, 0.5, 20.0, 0.5
    case = dict(k_t=math.inf, k_p=1.0, c_d=c_d, c_r=0.9, b_x=b_x, froude=fr, gamma0=0.3)
    staged = solve_staged_reference(case, [(r_r, math.inf)], t_max=60.0, peaks=False)
    for t in np.linspace(30.0, 60.0, 5):
        y, fx, _ = at(staged, t)
        assert fx == pytest.approx(c_d * r_r**2 * y[1] ** 2 + 8 / 3 * b_x * r_r**3 * math.sin(y[4]) / fr**2,
                                   rel=1e-10)


def test_the_hold_at_full_inflation_is_the_continued_modes():
    # two writings of the held canopy: at r_c = 1 this module's hold is reference_model's
    rng = np.random.default_rng(3)
    for _ in range(20):
        c = dict(k_t=float(rng.uniform(1, 50)), k_c=float(rng.uniform(0, 0.5)), c_d=1.1, c_r=0.9,
                 b_x=float(rng.uniform(0, 1)), froude=float(rng.uniform(3, 100)), x0=1.5 / 0.35)
        y = [0.0, float(rng.uniform(0.2, 1.0)), 1.0, 0.0, float(rng.uniform(-0.5, 0.5))]
        acc_f, fx, gdot, _ = hold_accelerations(y, c, 1.0)
        assert (acc_f, fx) == pytest.approx(held_accelerations(y, c)[:2], rel=1e-12)
        assert gdot == pytest.approx(held_accelerations(y, c)[2], rel=1e-12)


def test_the_hold_satisfies_eq7():
    # Eq. 7 (the sum of Eqs. 2 and 3, the lines eliminated) at r_c = r_h, dr_c/dt* = 0:
    # (k_t - k_c r^2) A = k_t g - (3/8) C_D r^2 u^2 - (k_c r^2 + B_x r^3) A
    rng = np.random.default_rng(5)
    for _ in range(20):
        r = float(rng.uniform(0.2, 1.0))
        c = dict(k_t=float(rng.uniform(1, 50)), k_c=float(rng.uniform(0, 0.5)), c_d=1.1, c_r=0.9,
                 b_x=float(rng.uniform(0, 1)), froude=float(rng.uniform(3, 100)), x0=1.5 / 0.35)
        u, gam = float(rng.uniform(0.2, 1.0)), float(rng.uniform(-0.5, 0.5))
        acc, _, _, _ = hold_accelerations([0.0, u, r, 0.0, gam], c, r)
        g = math.sin(gam) / c["froude"] ** 2
        lhs = (c["k_t"] - c["k_c"] * r**2) * acc
        rhs = c["k_t"] * g - 0.375 * c["c_d"] * r**2 * u**2 - (c["k_c"] * r**2 + c["b_x"] * r**3) * acc
        assert lhs == pytest.approx(rhs, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("k_t", [5.0, 40.0, math.inf])
def test_the_line_load_is_the_radial_force_that_stops_the_canopy(k_t):
    # the free equations (reference_model.accelerations, Eqs. 7-9) with the line's radial
    # force f_r taken off the radial forcing give d2r_c/dt*2 = 0 and the held f_x: f_r
    # is exactly the constraint's force. Taking it off is C_R' = C_R - f_r / (2 r^2 u^2 sin theta).
    rng = np.random.default_rng(11)
    x0 = 1.5 / 0.35
    for _ in range(10):
        r = float(rng.uniform(0.2, 0.9))
        u, gam = float(rng.uniform(0.3, 1.0)), float(rng.uniform(-0.4, 0.4))
        c = dict(k_t=k_t, k_c=0.3, c_d=1.1, c_r=float(rng.uniform(0.7, 1.2)), b_x=0.5, b_r=1.0,
                 froude=30.0, x0=x0)
        y = [0.0, u, r, 0.0, gam]
        acc_f, fx, _, f_r = hold_accelerations(y, c, r)
        sin_theta = r / (x0 - math.pi * r / 2)
        free = dict(c, c_r=c["c_r"] - f_r / (2 * r**2 * u**2 * sin_theta))
        acc_f_free, acc_r_free, fx_free, _ = accelerations(y, free)
        assert acc_r_free == pytest.approx(0.0, abs=1e-12)
        assert fx_free == pytest.approx(fx, rel=1e-10)
        assert acc_f_free == pytest.approx(acc_f, rel=1e-10, abs=1e-14)
        # the library's formula, which the kernel's phase will use, gives the same load
        assert float(line_radial_force(r, u, fx, c["c_r"], x0)) == pytest.approx(f_r, rel=1e-12)


def test_the_release_goes_on_from_the_reefed_radius_at_rest():
    # after the disreef time the canopy moves under Eqs. 7-10 from (r_r, dr_c/dt* = 0) with
    # the held state's speed: the same as an unreefed opening started there at t* = 0
    case = dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85)
    t_d = 25.0
    staged = solve_staged_reference(case, [(0.5, t_d)], peaks=False)
    y_d, _, kind = at(staged, t_d)
    assert kind == "free" and y_d[2] == 0.5 and y_d[3] == 0.0
    restart = solve_continued_reference(dict(case, r0=0.5, dxdt0=float(y_d[1]), gamma0=float(y_d[4])))
    assert staged["t_full"] - t_d == pytest.approx(restart["t_inflation"], rel=1e-9)
    assert staged["stages"][0]["velocity_at_release"] == pytest.approx(y_d[1], rel=1e-12)
    # the held phase at full inflation lasts post_inflation x the full-open stage's own t_i*
    assert staged["t_end"] - staged["t_full"] == pytest.approx(staged["t_full"] - t_d, rel=1e-12)


def test_the_hold_changes_the_opening():
    # a test of the reference that can fail: held at r_r the canopy draws less than an
    # unreefed one, decelerates less, and the line takes a positive load
    case = dict(k_t=10.0, k_p=0.5, c_d=1.1, c_r=0.85)
    unreefed = solve_continued_reference(case)
    staged = solve_staged_reference(case, [(0.45, 20.0)])
    first = staged["stages"][0]
    assert first["status"] == "reached" and first["t_reached"] < 20.0
    assert first["fx_peak"] < solve_reference(case)["fx_max"]
    assert first["line_peak"] > 0.0
    y_ref = unreefed["sol"](min(20.0, unreefed["t_end"]))
    assert staged["stages"][0]["velocity_at_release"] > y_ref[1]


def test_a_slack_line_lets_the_canopy_move_again():
    # C_R below C_D / (2 cos theta): the held canopy's outward force is below the lines'
    # inward pull, the line is slack from the start and the canopy shrinks under Eq. 9
    case = dict(k_t=math.inf, k_p=1.0, c_d=1.1, c_r=0.45, froude=math.inf, r0=0.2)
    staged = solve_staged_reference(case, [(0.2, 50.0)], t_max=5.0, peaks=False)
    assert staged["segments"][0].kind == "free" and staged["stages"][0]["slack"] >= 1
    assert float(line_radial_force(0.2, 1.0, 1.1 * 0.2**2, 0.45, 1.5 / 0.35)) < 0.0
    y, _, kind = at(staged, 2.0)
    assert kind == "free" and y[2] < 0.2
