"""Analytic limits, invariants and the paper's statements about Eqs. 7-10."""

import math

import numpy as np
import pytest

from pipeline.model import STATUS_NAMES, inflate
from pipeline.model import kernel as k

PAPER = dict(c_d=1.1, c_r=0.77 * 1.1)


def _params(**kw):
    from pipeline.model.api import parameter_matrix

    base = dict(k_t=math.inf, k_p=1.0, k_c=0.5, c_d=1.1, c_r=0.847, b_x=0.5, b_r=1.0,
                froude=100.0, x0=1.5 / 0.35, r0=0.25, gamma0=0.0, dxdt0=1.0, drdt0=0.0,
                rtol=1e-8, atol=1e-10, t_max=1e4, max_steps=1e5, collapse_fraction=0.5,
                stall_velocity_ratio=1e-3)
    base.update(kw)
    return parameter_matrix(base, 1)[0]


def _geometry(r, x0):
    a = x0 - math.pi * r / 2
    f2 = math.sqrt(a * a - r * r)
    f1 = math.pi * a + 2 * r
    return a, f1, f2


@pytest.mark.parametrize("k_t", [0.8, 3.0, 40.0, math.inf])
@pytest.mark.parametrize("state", [(0.0, 1.0, 0.25, 0.0, 0.0), (3.0, 0.7, 0.6, 0.05, 0.2),
                                   (9.0, 0.4, 0.95, 0.12, -0.25)])
def test_accelerations_satisfy_eqs_2_3_7_9(k_t, state):
    kp, kc, cd, cr, bx, br, fr, x0 = 0.6, 0.3, 1.05, 0.85, 0.4, 1.3, 7.0, 1.5 / 0.35
    p = _params(k_t=k_t, k_p=kp, k_c=kc, c_d=cd, c_r=cr, b_x=bx, b_r=br, froude=fr, x0=x0)
    mu_t = 0.0 if math.isinf(k_t) else 1 / k_t
    y = np.array(state, dtype=float)
    d = np.empty(5)
    fx, ok = k.rhs(y, p, mu_t, 1 / fr**2, d)
    assert ok
    _, uf, r, w, gam = y
    acc_f, acc_r = d[1], d[3]
    a, f1, f2 = _geometry(r, x0)
    sin_t, tan_t = r / a, r / f2
    uc = uf + f1 / (2 * f2) * w
    acc_c = acc_f + f1 / (2 * f2) * acc_r + 0.25 * (f1**2 / f2**3 - (math.pi**2 - 4) / f2) * w**2
    g = math.sin(gam) / fr**2
    # Eq. 2 made dimensionless (divided by the forebody's mass ratio where it is finite)
    if math.isinf(k_t):
        assert acc_f == pytest.approx(g, abs=1e-15)
    else:
        assert 3 / 8 * fx == pytest.approx((k_t - kc * r**2) * (g - acc_f), rel=1e-12, abs=1e-14)
    # Eq. 3 made dimensionless
    eq3_lhs = (kc * r**2 + bx * r**3) * acc_c
    eq3_rhs = (kc * r**2 * g + 3 / 8 * fx - 3 / 8 * cd * r**2 * uc**2
               + 2 * kc * r * w * (uf - uc) - 3 * bx * r**2 * w * uc)
    assert eq3_lhs == pytest.approx(eq3_rhs, rel=1e-11, abs=1e-13)
    # Eq. 9
    eq9_lhs = (kc * r**2 + br * r**3) * acc_r
    eq9_rhs = (3 / 4 * cr * r**2 * uc**2 * sin_t - (2 * kc * r + 3 * br * r**2) * w**2
               - 3 / 8 * fx * tan_t)
    assert eq9_lhs == pytest.approx(eq9_rhs, rel=1e-11, abs=1e-13)
    # Eq. 7 = Eq. 2 + Eq. 3 (finite k_t)
    if not math.isinf(k_t):
        eq7_lhs = (k_t - kc * r**2) * acc_f
        eq7_rhs = (k_t * g - 3 / 8 * cd * r**2 * uc**2 - (kc * r**2 + bx * r**3) * acc_c
                   - 3 * bx * r**2 * w * uc + 2 * kc * r * w * (uf - uc))
        assert eq7_lhs == pytest.approx(eq7_rhs, rel=1e-11, abs=1e-13)
    # Eq. 10
    expected_gdot = k_t * math.cos(gam) / (fr**2 * (k_t + bx * r**3) * uf) if not math.isinf(k_t) \
        else math.cos(gam) / (fr**2 * uf)
    assert d[4] == pytest.approx(expected_gdot, rel=1e-12)


def test_steady_full_canopy_is_in_equilibrium_when_cr_is_cd_over_2cos_theta():
    x0, cd = 1.5 / 0.35, 1.1
    for r in (0.3, 0.7, 1.0):
        a, _, f2 = _geometry(r, x0)
        cos_t = f2 / a
        p = _params(c_d=cd, c_r=cd / (2 * cos_t), froude=math.inf)
        d = np.empty(5)
        fx, ok = k.rhs(np.array([0.0, 1.0, r, 0.0, 0.0]), p, 0.0, 0.0, d)
        assert ok
        assert d[3] == pytest.approx(0.0, abs=1e-14)
        assert fx == pytest.approx(cd * r**2, rel=1e-13)  # drag carried by the lines


def test_canopy_at_equilibrium_radius_stays_there():
    r0, x0, cd = 0.9, 1.5 / 0.35, 1.1
    a, _, f2 = _geometry(r0, x0)
    res = inflate(math.inf, 2.0, c_d=cd, c_r=cd * a / (2 * f2), froude=math.inf, r0=r0, t_max=50.0)
    assert res.status == "not_inflated_by_t_max"
    assert res.r_c_end == pytest.approx(r0, abs=1e-9)
    # The threshold C_D / (2 cos theta) grows with r_c: 2 % above r0's value is still
    # below full inflation's (cos theta 0.950 -> 0.930), so the canopy settles in between.
    partial = inflate(math.inf, 2.0, c_d=cd, c_r=1.02 * cd * a / (2 * f2), froude=math.inf,
                      r0=r0, t_max=2000.0)
    assert partial.status == "not_inflated_by_t_max"
    assert r0 < partial.r_c_end < 1.0
    # 2 % above full inflation's value, it opens
    a1, _, f21 = _geometry(1.0, x0)
    assert inflate(math.inf, 2.0, c_d=cd, c_r=1.02 * cd * a1 / (2 * f21), froude=math.inf,
                   r0=r0).status == "inflated"


@pytest.mark.parametrize("k_p", [0.05, 1.0, 50.0])
@pytest.mark.parametrize("r0", [0.1, 0.25, 0.5])
@pytest.mark.parametrize("ratio", [0.3, 0.49])
def test_cr_below_half_cd_never_inflates(k_p, r0, ratio):
    res = inflate(math.inf, k_p, c_d=1.1, c_r=ratio * 1.1, r0=r0, froude=math.inf)
    assert math.isnan(res.t_inflation)
    if res.status == "slack_lines":
        # a light canopy collapsing fast: its line force reaches zero on the way down,
        # where the taut-line constraint (Eq. 6) stops holding
        assert k_p < 2.0 and ratio < 0.4
        assert res.r_c_end < r0 and abs(res.fx_end) < 1e-9
        return
    assert res.status == "collapsed"
    assert res.r_c_end == pytest.approx(0.5 * r0, rel=1e-6)


@pytest.mark.parametrize("k_p", [0.1, 10.0, 200.0])
def test_infinite_k_t_is_the_limit_of_growing_k_t(k_p):
    # the finite-k_t solution differs from the limit at first order in 1/k_t: each
    # hundredfold k_t must shrink the difference about a hundredfold, down to round-off
    exact = inflate(math.inf, k_p, **PAPER)
    t_err, f_err = [], []
    for k_t in (1e2 * k_p, 1e4 * k_p, 1e6 * k_p):
        res = inflate(k_t, k_p, **PAPER)
        t_err.append(abs(res.t_inflation / exact.t_inflation - 1))
        f_err.append(abs(res.fx_max / exact.fx_max - 1))
    for errs in (t_err, f_err):
        assert errs[1] < max(errs[0] / 30, 1e-8)
        assert errs[2] < max(errs[1] / 30, 1e-8)
    assert t_err[0] > 1e-4  # finite mass is not the limit itself


def test_infinite_froude_is_the_limit_of_growing_froude():
    exact = inflate(20.0, 2.0, froude=math.inf, gamma0=0.3, **PAPER)
    assert exact.gamma_end_rad == 0.3  # no gravity: a straight path
    previous = math.inf
    for fr in (10.0, 100.0, 1000.0, 1e5):
        res = inflate(20.0, 2.0, froude=fr, gamma0=0.3, **PAPER)
        err = abs(res.t_inflation - exact.t_inflation)
        assert err < previous
        previous = err
    assert previous < 1e-6 * exact.t_inflation


def test_deceleration_lowers_peak_force_paper_fig6():
    # Small k_t: the system slows during inflation, so f_x0 is lower (the paper, Fig. 6)
    forces = [inflate(k_t, 0.1, **PAPER).fx_max for k_t in (0.5, 2.0, 10.0, 100.0, math.inf)]
    assert all(a < b for a, b in zip(forces, forces[1:]))


def test_more_parachute_inertia_inflates_more_slowly_paper_fig4():
    times = [inflate(math.inf, k_p, **PAPER).t_inflation for k_p in (0.1, 1, 10, 100, 500)]
    assert all(a < b for a, b in zip(times, times[1:]))


# Table 1's disk-gap-band inflation times at k_t -> inf (the paper's Fig. 4): k_p and t_i*.
# Row 1's printed "394" is read 39.4 (a lost decimal point; see data/raw/table1_repairs.csv).
DGB_FIG4 = [(20, 39.4), (16, 38.0), (40, 57.0), (6.5, 25.5), (56, 88.0), (17, 40.0),
            (24, 52.0), (0.14, 10.0)]


def test_fig4_curve_passes_close_to_the_dgb_points():
    """The paper: 'Close agreement between data and prediction was obtained' (Fig. 4).

    With the paper's parameters and the subsonic DGB C_D on S_p (1.1): the median point
    within 7 %, six of the eight within 10 %, every one within a factor 1.3. The 1.3
    admits the M 3.31 flight (k_p 56, t_i* 88), above the trend of all the others, which
    the paper attributes to data scatter in high-speed tests; the points' own scatter (the
    two DGB rows at k_p 16 and 20 differ by 4 % in t_i* for 25 % in k_p) is about 5 %.
    """
    ratios = np.array([inflate(math.inf, k_p, **PAPER).t_inflation / t for k_p, t in DGB_FIG4])
    log_err = np.abs(np.log(ratios))
    assert np.all(log_err < math.log(1.3)), ratios
    assert np.sum(log_err < math.log(1.10)) >= 6, ratios
    assert np.median(log_err) < math.log(1.07), ratios


def test_status_for_invalid_inputs():
    assert inflate(math.inf, 1.0, r0=0.0).status == "invalid_input"
    assert inflate(math.inf, 1.0, r0=1.0).status == "invalid_input"
    assert inflate(math.inf, -1.0).status == "invalid_input"
    assert inflate(0.4, 1.0).status == "invalid_input"  # k_t below k_p
    assert inflate(math.nan, 1.0).status == "invalid_input"
    assert inflate(10.0, 1.0, k_c=2.0).status == "invalid_input"
    assert inflate(10.0, 1.0, x0=2.5).status == "geometry_impossible"  # x0 < 1 + pi/2
    for name in ("invalid_input", "geometry_impossible"):
        assert name in STATUS_NAMES.values()
    res = inflate(math.inf, 1.0, r0=1.5)
    assert math.isnan(res.fx_max) and math.isnan(res.t_inflation) and res.n_steps == 0


def test_step_limit_and_t_max_end_with_a_status():
    assert inflate(math.inf, 1.0, max_steps=3).status == "step_limit"
    res = inflate(math.inf, 1.0, t_max=2.0)
    assert res.status == "not_inflated_by_t_max" and res.t_end == pytest.approx(2.0)
    assert math.isfinite(res.fx_max)


def test_peak_is_located_inside_a_step():
    # f_x peaks well before full inflation when the system decelerates; the peak found
    # on the dense output must beat any sampled value of the history
    res = inflate(0.62, 0.09, **PAPER, mode="paper", history=2001)
    assert 0.0 < res.t_fx_max < res.t_inflation
    assert res.fx_max >= res.history["f_x"].max() - 1e-12
    assert res.fx_max - res.history["f_x"].max() < 1e-5 * res.fx_max
    assert res.history["r_c"].iloc[-1] == pytest.approx(1.0, abs=1e-12)
    assert res.history["t"].iloc[-1] == res.t_inflation
