"""Knacke's handbook estimate: X_1 against an independent integration of Pflanz's opening,
its limits, and the mass-ratio form of the ballistic parameter."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from pipeline.errors import InputError
from pipeline.handbook.knacke import (
    HANDBOOK_TYPES,
    ballistic_parameter,
    force_reduction_factor,
    handbook_opening_force,
    knacke_estimate,
    mass_ratio,
)


def _pflanz_peak(rho, cds, mass, v0, t_fill, j):
    """Largest force over q0 C_D S of m dv/dt = -1/2 rho v^2 C_D S (t / t_f)^j, by solve_ivp."""
    sol = solve_ivp(lambda t, v: [-0.5 * rho * v[0] ** 2 * cds * (t / t_fill) ** j / mass],
                    (0.0, t_fill), [v0], rtol=1e-11, atol=1e-12, dense_output=True)
    def ratio(tau):
        return tau ** j * (sol.sol(tau * t_fill)[0] / v0) ** 2

    tau = np.linspace(0.0, 1.0, 2001)
    k = int(np.argmax(ratio(tau)))
    best = minimize_scalar(lambda x: -ratio(x), bounds=(tau[max(k - 1, 0)], tau[min(k + 1, 2000)]),
                           method="bounded", options={"xatol": 1e-10})
    return float(max(-best.fun, ratio(tau[k])))


@pytest.mark.parametrize("j", [0.5, 1.0, 2.0, 6.0])
@pytest.mark.parametrize("mass_kg", [2.0, 20.0, 200.0, 5000.0])
def test_x1_matches_a_numerical_integration_of_the_opening(j, mass_kg):
    rho, cds, v0, t_fill = 1.0, 50.0, 60.0, 0.5
    a = 2 * mass_kg / (rho * cds * v0 * t_fill)
    assert force_reduction_factor(a, j) == pytest.approx(_pflanz_peak(rho, cds, mass_kg, v0, t_fill, j), rel=1e-6)


def test_x1_limits():
    # Infinite mass: the speed does not fall, the force at full open is the steady drag.
    assert force_reduction_factor(1e9) == pytest.approx(1.0, rel=1e-8)
    # Linear growth, small A: the closed form (9/16) sqrt(2 A / 3).
    assert force_reduction_factor(0.01, 1.0) == pytest.approx(9 / 16 * math.sqrt(2 * 0.01 / 3), rel=1e-12)
    x = force_reduction_factor(np.logspace(-3, 3, 50))
    assert np.all(np.diff(x) > 0) and np.all((x > 0) & (x <= 1))


def test_ballistic_parameter_from_the_mass_ratio_by_hand():
    # A = 2 m / (rho C_D S n D_0) computed directly against the mass-ratio form.
    rho, c_d0, d0, mass, n = 0.9, 0.55, 10.0, 600.0, 8.0
    cds = c_d0 * math.pi * d0 ** 2 / 4
    r_m = mass_ratio(rho, cds, mass)
    assert r_m == pytest.approx(rho * cds ** 1.5 / mass)
    assert ballistic_parameter(r_m, c_d0, n) == pytest.approx(2 * mass / (rho * cds * n * d0), rel=1e-12)


def test_estimate_of_a_case_is_c_x_x1_q_cds():
    c_d0 = 0.5
    cases = {"d0_m": np.array([10.0]), "density_kg_m3": np.array([1.0]), "dynamic_pressure_Pa": np.array([2000.0]),
             "parachute_mass_kg": np.array([10.0]), "forebody_mass_kg": np.array([590.0])}
    out = knacke_estimate("ringsail", cases, c_d0)
    t = HANDBOOK_TYPES["ringsail"]
    cds = c_d0 * math.pi * 25.0
    a = 2 * 600.0 / (1.0 * cds * t.fill_constant * 10.0)
    assert out["x_1"][0] == pytest.approx(float(force_reduction_factor(a)))
    assert out["force_N"][0] == pytest.approx(t.c_x * out["x_1"][0] * 2000.0 * cds)
    assert handbook_opening_force(1.0, 1.0, 1.0, 1.0) == 1.0
    assert "assumption" in out["basis"]


def test_refusals():
    with pytest.raises(InputError, match="no handbook numbers for parachute type 'cross'"):
        knacke_estimate("cross", {}, 0.5)
    with pytest.raises(InputError, match="no d0_m"):
        knacke_estimate("ringsail", {}, 0.5)
    with pytest.raises(InputError, match="must be positive"):
        force_reduction_factor([-1.0])
