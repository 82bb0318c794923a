"""pipeline.handbook.staged_drag_area against analytic limits: an instantaneous opening at
infinite mass carries q C_D S, the power-law growth at constant speed, the drag law's
deceleration, the terminal velocity, Knacke's fill time, and the skipped stage."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.handbook.staged_drag_area import (
    DragAreaStage,
    fill_time_s,
    stage_drag_area,
    staged_opening,
)

RHO = 0.9  # [kg/m^3], constant: the limits below are exact only there


def _open(stages, mass=(math.inf, 0.0), **kw):
    kw.setdefault("density_kg_m3", RHO)
    kw.setdefault("gravity_m_s2", 0.0)
    return staged_opening(stages, 20.0, mass[0], mass[1], 60.0, 3000.0, **kw)


@pytest.mark.parametrize("c_k", [1.0, 1.3])
def test_an_instantaneous_opening_at_infinite_mass_carries_q_cds(c_k):
    cds = 300.0
    got = _open([DragAreaStage(cds, 0.0, 1.0, overinflation=c_k, overinflation_ramp_s=0.0)], t_end_s=5.0)
    q0 = 0.5 * RHO * 60.0**2
    (stage,) = got.stages
    assert stage.fill_time_s == 0.0 and stage.time_of_peak_s == 0.0
    assert stage.peak_force_N == pytest.approx(q0 * c_k * cds, rel=1e-12)
    # overinflation dropped at once: the rest of the history is q0 CDS
    later = got.history["t_s"] > 0.0
    np.testing.assert_allclose(got.history["drag_force_N"][later], q0 * cds, rtol=1e-12)
    np.testing.assert_allclose(got.history["velocity_m_s"], 60.0, rtol=1e-14)


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0])
def test_the_growth_at_constant_speed_is_the_power_law(alpha):
    cds, n, c_k, t_k = 200.0, 8.0, 1.2, 0.4
    got = _open([DragAreaStage(cds, n, alpha, c_k, t_k)], t_end_s=6.0)
    t_f = n * 20.0 / 60.0  # Knacke's t_f = n D0 / V for an unreefed canopy from zero
    (stage,) = got.stages
    assert stage.fill_time_s == pytest.approx(t_f, rel=1e-14)
    q0 = 0.5 * RHO * 60.0**2
    t = got.history["t_s"]
    expected = np.where(t <= t_f, c_k * cds * np.clip(t / t_f, 0, 1) ** alpha,
                        np.where(t <= t_f + t_k, c_k * cds + (cds - c_k * cds) * (t - t_f) / t_k, cds))
    np.testing.assert_allclose(got.history["drag_area_m2"], expected, rtol=1e-12, atol=1e-12)
    assert stage.peak_force_N == pytest.approx(q0 * c_k * cds, rel=1e-9)
    assert stage.time_of_peak_s == pytest.approx(t_f, rel=1e-6)


@pytest.mark.parametrize("mass", [200.0, 2000.0])
def test_a_finite_mass_decelerates_as_the_drag_law(mass):
    # no gravity, constant CDS from t = 0: m dV/dt = -rho CDS V^2 / 2, V = V0 / (1 + rho CDS V0 t / (2 m))
    cds = 50.0
    got = _open([DragAreaStage(cds, 0.0, 1.0)], mass=(mass, 0.0), t_end_s=10.0)
    t = got.history["t_s"]
    exact = 60.0 / (1.0 + RHO * cds * 60.0 * t / (2.0 * mass))
    np.testing.assert_allclose(got.history["velocity_m_s"], exact, rtol=1e-8)
    # the largest drag is the first, the risers take the forebody's share of it
    assert got.stages[0].time_of_peak_s == 0.0


def test_the_risers_take_the_forebodys_share():
    got = _open([DragAreaStage(50.0, 0.0, 1.0)], mass=(300.0, 100.0), t_end_s=2.0)
    stage = got.stages[0]
    assert stage.peak_riser_force_N == pytest.approx(0.75 * stage.peak_force_N, rel=1e-14)


def test_a_falling_body_reaches_the_terminal_velocity():
    # gravity and a constant CDS: V -> sqrt(2 m g / (rho CDS)) as the path turns vertical
    m, cds, g = 500.0, 40.0, 9.80665
    got = _open([DragAreaStage(cds, 0.0, 1.0)], mass=(m, 0.0), gravity_m_s2=g, t_end_s=200.0)
    assert got.history["velocity_m_s"][-1] == pytest.approx(math.sqrt(2 * m * g / (RHO * cds)), rel=1e-6)
    assert got.history["flight_path_angle_rad"][-1] == pytest.approx(math.pi / 2, abs=1e-4)


def test_the_drag_area_is_monotone_within_each_stage_without_overinflation():
    stages = [DragAreaStage(30.0, 10.0, 2.0, disreef_time_s=4.0), DragAreaStage(120.0, 7.0, 1.0, disreef_time_s=9.0),
              DragAreaStage(400.0, 5.0, 0.7)]
    got = _open(stages, mass=(1500.0, 50.0), gravity_m_s2=9.80665, t_end_s=20.0,
                flight_path_angle_deg=30.0)
    for k in range(3):
        area = got.history["drag_area_m2"][got.history["stage"] == k]
        assert np.all(np.diff(area) >= -1e-12)
        assert area[-1] == pytest.approx(stages[k].drag_area_m2, rel=1e-12)
    assert [s.status for s in got.stages] == ["reached"] * 3
    assert [s.t_start_s for s in got.stages] == [0.0, 4.0, 9.0]
    # each later stage fills from the previous stage's drag area
    s2 = got.stages[1]
    assert s2.fill_time_s == pytest.approx(7.0 * 20.0 * math.sqrt(90.0 / 400.0) / s2.velocity_at_start_m_s,
                                           rel=1e-12)


def test_the_overinflated_stage_rises_to_c_k_then_falls_to_its_drag_area():
    stage = DragAreaStage(100.0, 5.0, 1.5, overinflation=1.25, overinflation_ramp_s=0.5)
    t_f = 0.8
    t = np.linspace(0.0, 3.0, 3001)
    area = stage_drag_area(t, stage, 0.0, 20.0, t_f)
    rising = t <= t_f
    assert np.all(np.diff(area[rising]) >= 0) and np.all(np.diff(area[~rising]) <= 0)
    assert area.max() == pytest.approx(125.0, rel=1e-12) and area[0] == 20.0 and area[-1] == 100.0


def test_a_skipped_stage_opens_the_next_from_less_drag_area_at_more_speed():
    nominal = [DragAreaStage(30.0, 10.0, 2.0, disreef_time_s=4.0), DragAreaStage(120.0, 7.0, 1.0, disreef_time_s=9.0),
               DragAreaStage(400.0, 5.0, 1.0)]
    skipped = [DragAreaStage(30.0, 10.0, 2.0, disreef_time_s=0.0), *nominal[1:]]
    kw = dict(mass=(1500.0, 50.0), gravity_m_s2=9.80665, t_end_s=20.0, flight_path_angle_deg=30.0)
    a, b = _open(nominal, **kw), _open(skipped, **kw)
    assert b.stages[0].status == "skipped" and b.stages[1].t_start_s == 0.0
    assert b.stages[1].fill_time_s == pytest.approx(7.0 * 20.0 * math.sqrt(120.0 / 400.0) / 60.0, rel=1e-12)
    assert b.stages[1].peak_force_N > a.stages[1].peak_force_N
    assert b.stages[1].velocity_at_start_m_s > a.stages[1].velocity_at_start_m_s


def test_a_stage_after_the_end_is_not_reached():
    got = _open([DragAreaStage(30.0, 1.0, 1.0, disreef_time_s=5.0), DragAreaStage(100.0, 1.0, 1.0)],
                mass=(500.0, 0.0), t_end_s=3.0)
    assert [s.status for s in got.stages] == ["reached", "not reached"]
    assert math.isnan(got.stages[1].peak_force_N)


def test_fill_time_of_no_increase_is_zero():
    assert fill_time_s(DragAreaStage(50.0, 8.0, 1.0), 60.0, 400.0, 20.0, 50.0) == 0.0


@pytest.mark.parametrize("stages", [
    [],
    [DragAreaStage(30.0, 1.0, 1.0, disreef_time_s=5.0)],
    [DragAreaStage(300.0, 1.0, 1.0, disreef_time_s=5.0), DragAreaStage(100.0, 1.0, 1.0)],
    [DragAreaStage(100.0, 1.0, 1.0, overinflation=0.9)],
    [DragAreaStage(100.0, 1.0, 0.0)],
    [DragAreaStage(-1.0, 1.0, 1.0)],
])
def test_bad_stages_are_refused(stages):
    with pytest.raises(InputError):
        _open(stages)


def test_the_default_atmosphere_is_us1976():
    from pipeline.physics.atmosphere import atmosphere

    got = staged_opening([DragAreaStage(100.0, 0.0, 1.0)], 20.0, math.inf, 0.0, 60.0, 3000.0,
                         gravity_m_s2=0.0, t_end_s=1.0)
    rho = float(atmosphere(3000.0)[0])
    assert got.stages[0].peak_force_N == pytest.approx(0.5 * rho * 3600.0 * 100.0, rel=1e-9)


@pytest.mark.parametrize("gamma0_deg", [0.0, 30.0])
def test_a_massless_held_canopy_of_the_inflation_model_is_the_point_mass_of_its_drag_area(gamma0_deg):
    # two models written apart: the inflation model's tight stage held at r_r for ever
    # (tests/reference_reefed.py, dimensionless) with no canopy mass and no apparent mass
    # is a point mass m = k_t (4/3) rho pi R_p^3 under the drag area C_D pi R_p^2 r_r^2;
    # in seconds and newtons (t = t* R_p / V0, F = f_x q0 S_p, Fr = V0 / sqrt(g R_p)) it
    # must be this module's opening of that constant drag area
    from tests.reference_reefed import at, solve_staged_reference

    rho, rp, v0, g, c_d, ratio, mass = RHO, 7.0, 60.0, 9.80665, 1.4, 0.04, 900.0
    r_r = math.sqrt(ratio)
    unit = 4.0 / 3.0 * rho * math.pi * rp**3
    case = {"k_t": mass / unit, "k_p": 0.0, "k_c": 0.0, "c_d": c_d, "c_r": c_d, "b_x": 0.0,
            "froude": v0 / math.sqrt(g * rp), "gamma0": math.radians(gamma0_deg)}
    t_end_s = 20.0
    staged = solve_staged_reference(case, [(r_r, math.inf)], t_max=t_end_s * v0 / rp, peaks=False)
    cds = c_d * math.pi * rp**2 * ratio
    got = staged_opening([DragAreaStage(cds, 0.0, 1.0)], 2.0 * rp, mass, 0.0, v0, 3000.0,
                         gamma0_deg, t_end_s=t_end_s, density_kg_m3=rho, gravity_m_s2=g)
    q0_sp = 0.5 * rho * v0**2 * math.pi * rp**2
    for k in range(0, len(got.history["t_s"]), 7):
        t_s = got.history["t_s"][k]
        y, f_x, kind = at(staged, t_s * v0 / rp)
        assert kind == "hold"
        assert y[1] * v0 == pytest.approx(got.history["velocity_m_s"][k], rel=1e-7)
        assert y[4] == pytest.approx(got.history["flight_path_angle_rad"][k], rel=1e-7, abs=1e-10)
        assert f_x * q0_sp == pytest.approx(got.history["drag_force_N"][k], rel=1e-7)


@pytest.mark.parametrize("j, mass", [(1.0, 300.0), (2.0, 300.0), (0.5, 3000.0), (1.0, 40.0), (1.0, 1e5)])
def test_an_unreefed_fill_of_a_finite_mass_gives_pflanzs_force_reduction(j, mass):
    # Pflanz's integration (Knacke, NWC TP 6575, section 5): no gravity, CDS (t / t_f)^j,
    # m dV/dt = -rho V^2 CDS(t) / 2 gives V0 / V = 1 + tau^(j+1) / (A (j+1)), tau = t / t_f,
    # A = 2 m / (rho CDS V0 t_f); the force over q0 CDS peaks at
    # X_1 = tau*^j ((j+2) / (2j+2))^2 with tau*^(j+1) = j A (j+1) / (j+2), if tau* < 1
    cds, n, d0, v0 = 150.0, 6.0, 20.0, 60.0
    got = staged_opening([DragAreaStage(cds, n, j)], d0, mass, 0.0, v0, 3000.0, density_kg_m3=RHO,
                         gravity_m_s2=0.0, t_end_s=30.0)
    t_f = n * d0 / v0
    a = 2.0 * mass / (RHO * cds * v0 * t_f)
    tau_star = (j * a * (j + 1) / (j + 2)) ** (1.0 / (j + 1))
    x1 = (tau_star**j * ((j + 2) / (2 * j + 2)) ** 2 if tau_star < 1
          else (1.0 + 1.0 / (a * (j + 1))) ** -2)
    stage = got.stages[0]
    assert stage.peak_force_N / (0.5 * RHO * v0**2 * cds) == pytest.approx(x1, rel=1e-8)
    assert stage.time_of_peak_s == pytest.approx(min(tau_star, 1.0) * t_f, rel=1e-5)
