"""pipeline.physics.reefing: the shipped curve against its source, the interpolation's
shape, every refusal, the reefed radius, the tight-stage rule, the line's radial force
against the paper's steady-state condition and a ring's equilibrium (the experiment's
reefing section: tests/unit/test_experiment_reefing.py)."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import yaml
from scipy.integrate import quad

from pipeline.errors import InputError
from pipeline.geometry import cone_sphere
from pipeline.physics import reefing
from pipeline.physics.reefing import (
    DEFAULT_REEFING_TABLE,
    catch_impulse_N_s,
    drag_area_ratio,
    line_radial_force,
    load_reefing_table,
    reefed_radius,
    reefing_line_tension_N,
    stage_start,
)

# Knacke's curve for flat circular canopies as C. P. Hoult ("Parachute Reefing", 2013)
# digitised it: tau_r = D_r / D_0 -> (C_D S)_r / (C_D S)_0, 1.0 from tau_r 0.62 on.
HOULT = {0.075: 0.028, 0.10: 0.053, 0.15: 0.103, 0.20: 0.163, 0.25: 0.231, 0.30: 0.319,
         0.35: 0.394, 0.40: 0.494, 0.45: 0.613, 0.50: 0.727, 0.55: 0.842, 0.60: 0.956,
         0.62: 1.0}


def test_the_shipped_flat_circular_curve_is_hoults_digitisation():
    table = load_reefing_table()
    curve = table.curves["flat_circular"]
    np.testing.assert_array_equal(curve.tau_r, list(HOULT))
    np.testing.assert_array_equal(curve.drag_area_ratio, list(HOULT.values()))
    assert "Hoult" in curve.source and "Knacke" in curve.source
    assert curve.unreefed_from_tau_r == 0.62
    # the interpolant passes through every point of the source
    np.testing.assert_allclose(drag_area_ratio("flat_circular", list(HOULT)), list(HOULT.values()),
                               rtol=1e-14)


def test_every_project_type_is_cited_or_refused_with_its_reason():
    from pipeline.coefficients import PARACHUTE_TYPES

    table = load_reefing_table()
    assert set(PARACHUTE_TYPES) <= set(table.curves) | set(table.missing)
    for name in table.missing:
        with pytest.raises(InputError, match=rf"type '{name}': no reefing-ratio curve .*drag-area ratio"):
            drag_area_ratio(name, 0.2, table)


def test_the_interpolation_is_monotone_and_stays_between_its_neighbours():
    tau = np.linspace(0.075, 0.62, 2001)
    ratio = drag_area_ratio("flat_circular", tau)
    assert np.all(np.diff(ratio) > 0)
    points = np.array(list(HOULT))
    values = np.array(list(HOULT.values()))
    k = np.clip(np.searchsorted(points, tau, side="right") - 1, 0, len(points) - 2)
    assert np.all(ratio >= values[k] - 1e-15) and np.all(ratio <= values[k + 1] + 1e-15)
    # beyond the source's 0.62 the line no longer reefs the canopy
    np.testing.assert_array_equal(drag_area_ratio("flat_circular", [0.62, 0.7, 1.0]), 1.0)


@pytest.mark.parametrize("tau", [0.05, 0.0, -0.1, 1.01, math.nan])
def test_a_reefing_ratio_outside_the_curve_is_refused_in_one_line(tau):
    with pytest.raises(InputError) as err:
        drag_area_ratio("flat_circular", [0.2, tau])
    message = str(err.value)
    assert "\n" not in message and "reefing_ratio.csv" in message and "outside the curve's range" in message


def test_an_unknown_type_is_refused():
    with pytest.raises(InputError, match="unknown type 'cross'"):
        drag_area_ratio("cross", 0.2)


def _copy_table(tmp_path, edit_csv=None, edit_meta=None):
    csv_path = tmp_path / "reefing_ratio.csv"
    meta_path = tmp_path / "reefing_ratio.meta.yaml"
    shutil.copy(DEFAULT_REEFING_TABLE, csv_path)
    shutil.copy(reefing.metadata_path(DEFAULT_REEFING_TABLE), meta_path)
    if edit_csv:
        csv_path.write_text(edit_csv(csv_path.read_text()))
    if edit_meta:
        meta = yaml.safe_load(meta_path.read_text())
        edit_meta(meta)
        meta_path.write_text(yaml.safe_dump(meta))
    return csv_path


@pytest.mark.parametrize("edit_csv, edit_meta, expected", [
    (lambda s: s.replace("0.40,0.494", "0.40,0.300"), None, "must both strictly increase"),
    (lambda s: s.replace("0.40,0.494", "0.40,abc"), None, "row 9: drag_area_ratio: expected a number"),
    (lambda s: s.replace("0.40,0.494", "0.40,1.2"), None, r"expected a number in \(0, 1\]"),
    (lambda s: s + "cross,0.2,0.2,somebody\n", None, "type 'cross' is not listed"),
    (lambda s: s.replace("type,tau_r", "kind,tau_r"), None, "expected the columns"),
    (None, lambda m: m["types"]["ringsail"].update(status="cited", source="x"), "'ringsail' is marked cited"),
    (None, lambda m: m["types"]["flat_circular"].update(status="missing", reason="x"), "has rows but is marked missing"),
    (None, lambda m: m["types"]["hemisflo"].update(reason=""), r"types.hemisflo.reason: missing"),
    (None, lambda m: m["types"]["flat_circular"].update(unreefed_from_tau_r=0.5), "must be the curve's last"),
    (None, lambda m: m["types"]["flat_circular"].update(status="guessed"), "expected 'cited' or 'missing'"),
])
def test_a_bad_table_is_refused_naming_the_file(tmp_path, edit_csv, edit_meta, expected):
    path = _copy_table(tmp_path, edit_csv, edit_meta)
    with pytest.raises(InputError, match=expected) as err:
        load_reefing_table(path)
    assert str(tmp_path) in str(err.value) and "\n" not in str(err.value)


def test_a_table_without_its_metadata_is_refused(tmp_path):
    path = tmp_path / "mine.csv"
    shutil.copy(DEFAULT_REEFING_TABLE, path)
    with pytest.raises(InputError, match="mine.meta.yaml: metadata of mine.csv not found"):
        load_reefing_table(path)


def test_the_reefed_radius_gives_the_stage_its_drag_area():
    # the model's drag area at r_c is C_D pi R_p^2 r_c^2 (Eq. 3): at r_r it is the stage's
    c_d, rp = 1.1, 3.0
    for ratio, kappa in ((0.05, 1.0), (0.3, 1.0), (0.3, 1.2), (1.0, 1.0)):
        r_r = float(reefed_radius(ratio, kappa))
        assert kappa * c_d * math.pi * (r_r * rp) ** 2 == pytest.approx(ratio * c_d * math.pi * rp**2, rel=1e-14)
    assert float(reefed_radius(0.05)) == pytest.approx(0.2236, abs=1e-4)  # a tight first stage
    assert float(reefed_radius(1.0)) == 1.0


@pytest.mark.parametrize("ratio, kappa", [(0.0, 1.0), (-0.1, 1.0), (1.1, 1.0), (0.9, 0.8), (0.5, 0.0),
                                          (math.nan, 1.0)])
def test_a_reefed_radius_beyond_the_canopy_is_refused(ratio, kappa):
    with pytest.raises(InputError):
        reefed_radius(ratio, kappa)


def test_a_stage_at_or_below_the_bag_strip_radius_starts_held():
    assert stage_start(0.2236, 0.25) == (0.2236, True)
    assert stage_start(0.25, 0.25) == (0.25, True)
    assert stage_start(0.4, 0.25) == (0.25, False)
    with pytest.raises(InputError):
        stage_start(0.0, 0.25)


def test_the_line_is_unloaded_at_the_papers_steady_state_condition():
    # the paper: a steady canopy needs C_R = C_D / (2 cos theta), the outward radial force
    # just balancing the lines' inward pull (k_t = inf, steady: f_x = C_D r^2 u^2). There the
    # line takes nothing; above it the line is in tension, below it slack.
    x0 = 1.5 / 0.35
    for r in (0.3, 0.6, 1.0):
        theta = float(cone_sphere(r, x0)["theta_rad"])
        c_d, u = 1.1, 0.8
        f_x = c_d * r**2 * u**2
        balance = c_d / (2 * math.cos(theta))
        assert float(line_radial_force(r, u, f_x, balance, x0)) == pytest.approx(0.0, abs=1e-14)
        assert float(line_radial_force(r, u, f_x, 1.1 * balance, x0)) > 0.0
        assert float(line_radial_force(r, u, f_x, 0.9 * balance, x0)) < 0.0


def test_no_cone_sphere_no_line_force():
    assert math.isnan(float(line_radial_force(1.0, 1.0, 1.0, 1.0, 1.0)))


def test_the_hoop_tension_balances_a_half_ring():
    # a ring of radius R under the radial load F_R spread evenly (p = F_R / (2 pi R) per
    # metre): cut across a diameter, the loads on the half ring sum to 2 T
    f_r, q0, sp, radius = 0.12, 2450.0, 180.0, 4.0
    total = f_r * q0 * sp  # [N]
    p = total / (2 * math.pi * radius)
    resultant, _ = quad(lambda phi: p * radius * math.sin(phi), 0.0, math.pi)
    assert float(reefing_line_tension_N(f_r, q0, sp)) == pytest.approx(resultant / 2.0, rel=1e-12)


def test_the_catch_impulse_is_the_radial_momentum_stopped():
    # k_c r^2 + B_r r^3 over (4/3) rho pi R_p^3 is the canopy's and air's radial mass [kg];
    # stopped from dR/dt = w V0 it gives up m w V0 [N s]
    rho, rp, v0, r, w, k_c, b_r = 1.0, 5.0, 60.0, 0.5, 0.08, 0.2, 1.0
    mass_kg = (k_c * r**2 + b_r * r**3) * 4 / 3 * rho * math.pi * rp**3
    assert catch_impulse_N_s(r, w, k_c, b_r, rho, rp, v0) == pytest.approx(mass_kg * w * v0, rel=1e-14)
    assert catch_impulse_N_s(r, -w, k_c, b_r, rho, rp, v0) == 0.0
