"""The kernel's reefed stages (docs/reefing.md) against things it did not produce: the
independent scipy solution of the staged equations (tests/reference_reefed.py), the
unreefed kernel in the limits where a stage changes nothing (a radius of 1, a release at
t* = 0), the steady reefed drag C_D r_r^2, the radial equation's constraint force
written here and in pipeline.physics.reefing, and each case alone against the batch's
lanes."""

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.model import api, inflate, inflate_batch, inflate_batch_history
from pipeline.model import kernel as k
from pipeline.model.inputs import (
    HISTORY_COLUMNS,
    REEFED_RESULT_COLUMNS,
    REEFED_STAGE_STATUS_LABELS,
    RESULT_COLUMNS,
    STAGE_LABELS,
)
from pipeline.physics.reefing import line_radial_force, reefed_radius
from tests.reference_reefed import at, hold_accelerations, solve_staged_reference

COLUMN = {name: j for j, name in enumerate(HISTORY_COLUMNS)}
X0 = 1.5 / 0.35
# Tight tolerances, so that the kernel and the reference (rtol 1e-12) agree to 1e-6.
TIGHT = dict(rtol=1e-10, atol=1e-12)
CASES = [
    dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85),
    dict(k_t=3.0, k_p=1.0, c_d=1.0, c_r=0.8, b_x=0.3, froude=10.0, gamma0=0.2),
    dict(k_t=math.inf, k_p=5.0, c_d=1.2, c_r=1.0),
]
IDS = ["finite", "gravity", "infinite"]
ENDS = ("t_inflation", "fx_max", "t_fx_max", "fx_peak", "t_fx_peak", "t_end", "x_f_end",
        "velocity_ratio_end", "gamma_end_rad", "fx_end")


def _reefing(stages):
    """inflate's arguments of (r_r, t_disreef*) stages."""
    args = {}
    for i, (r_r, t_d) in enumerate(stages, start=1):
        args[f"reef_radius_{i}"] = r_r
        args[f"disreef_t_star_{i}"] = t_d
    return args


def _held(result):
    history = result.history
    return history[history["phase"] == k.PHASE_REEFED]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_a_stage_of_radius_one_is_the_unreefed_opening(case):
    # a drag-area ratio of 1 (r_r = 1): the stage is the full opening, whatever its release
    unreefed = inflate(**case)
    r_r = float(reefed_radius(1.0))
    late = inflate(**case, **_reefing([(r_r, 3.0 * unreefed.t_inflation)]))
    assert late.status == unreefed.status == "inflated"
    assert late.continued_status == unreefed.continued_status == "end_reached"
    for name in ENDS:
        assert getattr(late, name) == pytest.approx(getattr(unreefed, name), rel=1e-6), name
    assert late.stages["full_fx_peak"] == pytest.approx(unreefed.fx_peak, rel=1e-6)
    assert late.stages["reefed_1_status"] == "reached"
    assert late.stages["reefed_1_t_reached"] == late.t_inflation
    assert late.stages["full_t_start"] == 0.0 and late.stages["peak_stage"] == "full"
    # released before r_c = 1: the opening goes on unchanged (its held phase is the full
    # stage's, from the release)
    early = inflate(**case, **_reefing([(r_r, 0.5 * unreefed.t_inflation)]))
    for name, rel in (("t_inflation", 1e-6), ("fx_max", 1e-6), ("t_fx_max", 1e-4)):
        assert getattr(early, name) == pytest.approx(getattr(unreefed, name), rel=rel), name
    assert early.stages["reefed_1_status"] == "released_before_reached"
    assert early.stages["full_t_start"] == 0.5 * unreefed.t_inflation


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_releases_at_zero_are_the_unreefed_opening(case):
    unreefed = inflate(**case, history=40)
    got = inflate(**case, **_reefing([(0.4, 0.0), (0.7, 0.0)]), history=40)
    assert [got.stages[f"reefed_{i}_status"] for i in (1, 2, 3)] == ["skipped", "skipped", "none"]
    assert got.stages["reefed_1_t_start"] == 0.0 and got.stages["reefed_2_t_disreef"] == 0.0
    for name in ENDS + ("n_steps", "n_rhs"):
        assert getattr(got, name) == getattr(unreefed, name), name
    assert got.history.equals(unreefed.history)


@pytest.mark.parametrize("ratio", [0.05, 0.2, 0.5])
def test_held_with_infinite_mass_the_force_is_the_steady_reefed_drag(ratio):
    # k_t = inf, Fr = inf, never released: held at r_r the lines carry C_D r_r^2
    c_d = 1.1
    r_r = float(reefed_radius(ratio))
    got = inflate(k_t=math.inf, k_p=2.0, c_d=c_d, c_r=0.85 * c_d, froude=math.inf, t_max=200.0,
                  **_reefing([(r_r, math.inf)]), history=np.linspace(0.0, 200.0, 81))
    assert got.status == "not_inflated_by_t_max"
    assert got.stages["reefed_1_status"] == "not_reached"
    held = _held(got)
    assert len(held) > 40
    np.testing.assert_array_equal(held["r_c"], r_r)
    np.testing.assert_array_equal(held["drc_dt"], 0.0)
    np.testing.assert_allclose(held["f_x"], c_d * ratio, rtol=1e-12)
    assert (held["stage"] == 1).all()
    # tight (0.05: r_r = 0.224 below r0 = 0.25): held from t* = 0
    tight = r_r <= 0.25
    assert (got.stages["reefed_1_t_reached"] == 0.0) == tight
    assert (got.history["phase"].iloc[0] == k.PHASE_REEFED) == tight


def test_held_with_gravity_the_force_is_the_steady_reefed_drag_of_the_state():
    # k_t = inf, Fr finite: f_x = C_D r_r^2 u^2 + (8/3) B_x r_r^3 sin(gamma) / Fr^2
    c_d, b_x, fr, r_r = 1.0, 0.5, 20.0, 0.5
    got = inflate(k_t=math.inf, k_p=1.0, c_d=c_d, c_r=0.9, b_x=b_x, froude=fr, gamma0=0.3,
                  t_max=60.0, **_reefing([(r_r, math.inf)]), history=np.linspace(30.0, 60.0, 7))
    held = _held(got)
    assert len(held) == 7
    expected = (c_d * r_r**2 * held["dxf_dt"] ** 2
                + 8 / 3 * b_x * r_r**3 * np.sin(held["gamma_rad"]) / fr**2)
    np.testing.assert_allclose(held["f_x"], expected, rtol=1e-12)


@pytest.mark.parametrize("case", [
    dict(k_t=8.0, k_p=0.5, c_d=1.1, c_r=0.9, froude=15.0, gamma0=0.4),
    dict(k_t=60.0, k_p=0.5, c_d=1.1, c_r=0.9, froude=2.0, gamma0=1.2),  # speeding up held
], ids=["decelerating", "steep"])
def test_the_line_force_is_the_radial_equations_constraint_force(case):
    # the kernel's line force at its peak, from the state there, by the reference's own
    # radial equation (tests/reference_reefed.hold_accelerations) and by the library
    r_r, release = 0.45, 25.0
    first = inflate(**case, **_reefing([(r_r, release)]))
    s = first.stages
    assert s["reefed_1_status"] == "reached"
    t_peak = s["reefed_1_t_line_force_peak"]
    assert s["reefed_1_t_reached"] <= t_peak <= release
    got = inflate(**case, **_reefing([(r_r, release)]), history=np.array([t_peak]))
    row = got.history.iloc[0]
    y = row[["x_f", "dxf_dt", "r_c", "drc_dt", "gamma_rad"]].to_numpy(dtype=float, copy=True)
    if t_peak == s["reefed_1_t_reached"]:  # the catch: the opening's state, projected
        assert row["phase"] == k.PHASE_OPENING and row["r_c"] == pytest.approx(r_r, rel=1e-12)
        y[2], y[3] = r_r, 0.0
    else:
        assert row["phase"] == k.PHASE_REEFED and row["r_c"] == r_r and row["drc_dt"] == 0.0
    c = dict(case, k_c=0.25, b_x=0.5, b_r=1.0, x0=X0)
    _, fx_ref, _, f_r_ref = hold_accelerations(y, c, r_r)
    if row["phase"] == k.PHASE_REEFED:
        assert row["f_x"] == pytest.approx(fx_ref, rel=1e-12)
    peak = s["reefed_1_line_force_peak"]
    assert peak > 0.0
    assert peak == pytest.approx(f_r_ref, rel=1e-9)
    assert peak == pytest.approx(float(line_radial_force(r_r, y[1], fx_ref, 0.9, X0)), rel=1e-9)
    # the largest of the hold: not below the line's force anywhere in it
    hold = inflate(**case, **_reefing([(r_r, release)]),
                   history=np.linspace(s["reefed_1_t_reached"], release, 200)[1:-1])
    held = _held(hold)
    assert len(held) == 198
    f_r = line_radial_force(r_r, held["dxf_dt"], held["f_x"], 0.9, X0)
    assert np.all(f_r <= peak * (1.0 + 1e-6))
    # decelerating, the line's load falls from the catch on; speeding up, it rises to the release
    expected = s["reefed_1_t_reached"] if case["froude"] > 2.0 else release
    assert t_peak == pytest.approx(expected, rel=1e-12)


def test_the_kernels_line_force_is_the_librarys():
    rng = np.random.default_rng(7)
    for _ in range(50):
        r, u, fx, cr, x0 = (float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.1, 1.0)),
                            float(rng.uniform(0.0, 2.0)), float(rng.uniform(0.5, 1.2)),
                            float(rng.uniform(3.0, 5.0)))
        assert k.line_radial_force(r, u, fx, cr, x0) == pytest.approx(
            float(line_radial_force(r, u, fx, cr, x0)), rel=1e-14, abs=1e-15)


def _reference_status(entry):
    """The kernel's status name of a reference stage: the reference says "reached" for a
    stage that the line held and "not reached" otherwise, whether released or not."""
    released = not math.isnan(entry["t_release"])
    if entry["status"] == "skipped":
        return "skipped"
    if entry["status"] == "reached":
        return "reached" if released else "not_reached"
    return "released_before_reached" if released else "not_reached"


STAGED = {
    "two_stages": (dict(k_t=10.0, k_p=0.5, c_d=1.1, c_r=0.85, froude=10.0, gamma0=0.3),
                   [(0.45, 15.0), (0.7, 30.0)]),
    "tight_first": (dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85), [(0.22, 10.0), (0.6, 25.0)]),
    "skipped_first": (dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85), [(0.4, 0.0), (0.6, 20.0)]),
    "skipped_middle": (dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85),
                       [(0.4, 15.0), (0.55, 15.0), (0.7, 30.0)]),
    "early_release": (dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85), [(0.6, 3.0)]),
    "never_released": (dict(k_t=5.0, k_p=0.5, c_d=1.1, c_r=0.85), [(0.5, math.inf)]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(STAGED))
def test_the_kernel_agrees_with_the_staged_reference_stage_by_stage(name):
    case, stages = STAGED[name]
    t_max = 300.0
    ref = solve_staged_reference(case, stages, t_max=t_max)
    got = inflate(**case, **_reefing(stages), t_max=t_max, **TIGHT)
    s = got.stages
    for i, entry in enumerate(ref["stages"][:-1], start=1):
        prefix = f"reefed_{i}_"
        assert s[prefix + "status"] == _reference_status(entry), (i, entry["status"])
        for mine, theirs in (("t_start", "t_start"), ("t_reached", "t_reached"),
                             ("t_disreef", "t_release"), ("velocity_ratio_at_disreef", "velocity_at_release"),
                             ("fx_peak", "fx_peak"), ("line_force_peak", "line_peak")):
            if math.isnan(entry[theirs]) or entry["status"] == "skipped" and theirs.startswith(("fx", "line")):
                assert math.isnan(s[prefix + mine]), (i, mine)
            else:
                assert s[prefix + mine] == pytest.approx(entry[theirs], rel=1e-6, abs=1e-9), (i, mine)
        if entry["status"] != "skipped":
            assert s[prefix + "t_fx_peak"] == pytest.approx(entry["t_fx_peak"], rel=1e-4, abs=1e-6), i
        if entry["status"] == "reached":
            assert s[prefix + "t_line_force_peak"] == pytest.approx(entry["t_line_peak"], rel=1e-4, abs=1e-6)
    for i in range(len(stages) + 1, 4):
        assert s[f"reefed_{i}_status"] == "none"
    full = ref["stages"][-1]
    if ref["status"] == "not inflated by t_max":
        assert got.status == "not_inflated_by_t_max" and math.isnan(got.t_inflation)
        assert math.isnan(s["full_t_start"])
    else:
        assert ref["status"] == "end reached"
        assert got.status == "inflated" and got.continued_status == "end_reached"
        assert got.t_inflation == pytest.approx(ref["t_full"], rel=1e-7)
        assert s["full_t_start"] == pytest.approx(full["t_start"], rel=1e-9, abs=1e-12)
        assert s["full_fx_peak"] == pytest.approx(full["fx_peak"], rel=1e-6)
        np.testing.assert_allclose([got.x_f_end, got.velocity_ratio_end, got.gamma_end_rad],
                                   ref["y_end"][[0, 1, 4]], rtol=1e-6, atol=1e-9)
    assert got.t_end == pytest.approx(ref["t_end"], rel=1e-7)
    # the whole history's peak and the stage that set it
    peaks = [(e["fx_peak"], STAGE_LABELS[i]) for i, e in enumerate(ref["stages"][:-1], start=1)
             if not math.isnan(e["fx_peak"])] + [(full["fx_peak"], "full")]
    peaks = [p for p in peaks if not math.isnan(p[0])]
    best = max(peaks, key=lambda p: p[0])
    assert got.fx_peak == pytest.approx(best[0], rel=1e-6)
    assert s["peak_stage"] == best[1]


def test_the_stage_statuses():
    case = dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85)
    got = inflate(**case, **_reefing([(0.4, 10.0), (0.5, 10.0), (0.6, 11.0)]), t_max=300.0)
    assert [got.stages[f"reefed_{i}_status"] for i in (1, 2, 3)] == [
        "reached", "skipped", "released_before_reached"]
    # a stage whose release comes after t_max, and the one after it that never starts
    cut = inflate(**case, **_reefing([(0.4, 10.0), (0.6, 400.0), (0.8, 500.0)]), t_max=300.0)
    assert cut.status == "not_inflated_by_t_max"
    assert [cut.stages[f"reefed_{i}_status"] for i in (1, 2, 3)] == ["reached", "not_reached",
                                                                      "not_reached"]
    assert math.isnan(cut.stages["reefed_3_t_start"]) and math.isnan(cut.stages["full_t_start"])
    assert cut.stages["reefed_2_t_reached"] < 300.0 and math.isnan(cut.stages["reefed_2_t_disreef"])
    assert set(REEFED_STAGE_STATUS_LABELS) >= {got.stages[f"reefed_{i}_status"] for i in (1, 2, 3)}


def test_the_histories_give_the_phase_and_the_stage():
    case = dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85)
    got = inflate(**case, **_reefing([(0.45, 15.0), (0.7, 30.0)]), history=np.linspace(0, 60, 601))
    h = got.history
    s = got.stages
    t = h["t"]
    # a grid point at a switch is the phase's that ends there
    assert ((h["stage"] == 1) == (t <= 15.0)).all()
    assert ((h["stage"] == 2) == ((t > 15.0) & (t <= 30.0))).all()
    assert ((h["stage"] == 0) == (t > 30.0)).all()
    held_1 = (t > s["reefed_1_t_reached"]) & (t <= 15.0)
    held_2 = (t > s["reefed_2_t_reached"]) & (t <= 30.0)
    assert ((h["phase"] == k.PHASE_REEFED) == (held_1 | held_2)).all()
    assert ((h["phase"] == k.PHASE_HELD) == (t > got.t_inflation)).all()
    np.testing.assert_array_equal(h.loc[held_1, "r_c"], 0.45)
    # released from r_r at rest: just after the release the canopy moves out from r_r
    after = h[(t >= 15.0) & (t < 15.5)]
    assert (after["r_c"] >= 0.45).all() and (after["drc_dt"].iloc[0] >= 0.0)
    unreefed = inflate(**case, history=10)
    assert (unreefed.history["stage"] == 0).all()


def test_bad_reefing_inputs_are_invalid_with_their_reason():
    case = dict(k_t=20.0, k_p=0.5)
    bad = {
        "reef_radius_2 must exceed reef_radius_1": [(0.6, 10.0), (0.5, 20.0)],
        "reef_radius_1 must be at most 1": [(1.2, 10.0)],
        "reef_radius_1 must exceed collapse_fraction r0": [(0.1, 10.0)],
        "disreef_t_star_1 must not be NaN": [(0.4, math.nan)],
    }
    for reason, stages in bad.items():
        got = inflate(**case, **_reefing(stages))
        assert got.status == "invalid_input", reason
        assert got.status_reason.startswith(reason), got.status_reason
    gap = inflate(**case, reef_radius_2=0.5, disreef_t_star_2=10.0)
    assert gap.status == "invalid_input" and "without reef_radius_1" in gap.status_reason
    # a release time of a stage that is not given is not read
    fine = inflate(**case, disreef_t_star_1=math.nan)
    assert fine.status == "inflated"


def _reefed_cases(n, seed):
    rng = np.random.default_rng(seed)
    k_p = 10 ** rng.uniform(-1.0, 1.0, n)
    c_d = rng.uniform(0.9, 1.3, n)
    frame = pd.DataFrame({
        "k_p": k_p, "k_t": np.where(rng.random(n) < 0.2, np.inf, k_p * 10 ** rng.uniform(0.3, 1.5, n)),
        "c_d": c_d, "c_r": c_d * rng.uniform(0.7, 0.95, n), "b_x": rng.uniform(0.2, 1.0, n),
        "froude": np.where(rng.random(n) < 0.3, np.inf, 10 ** rng.uniform(0.7, 2.0, n)),
        "gamma0": rng.uniform(-0.3, 1.0, n), "t_max": np.where(rng.random(n) < 0.2, 20.0, 400.0),
    })
    n_stages = rng.integers(0, 4, n)
    start = np.zeros(n)
    radius = rng.uniform(0.2, 0.35, n)
    for i in range(1, 4):
        given = n_stages >= i
        release = np.where(rng.random(n) < 0.15, start, start + rng.uniform(0.5, 40.0, n))
        frame[f"reef_radius_{i}"] = np.where(given, radius, np.nan)
        frame[f"disreef_t_star_{i}"] = np.where(given, release, np.nan)
        start = np.where(given, np.maximum(release, start), start)
        radius = radius + rng.uniform(0.1, 0.25, n)
    return frame


def test_a_reefed_case_in_a_batch_has_the_bits_of_the_case_alone():
    # the batch's lanes (a held reefed canopy takes its steps on the scalar side, the rest
    # in the lanes' ordinary steps) against each case through inflate, every step scalar
    cases = _reefed_cases(300, seed=3)
    batch = inflate_batch(cases)
    numbers = [n for n in (*RESULT_COLUMNS, *REEFED_RESULT_COLUMNS)
               if n not in ("continued_status", "peak_stage") and not n.endswith("_status")]
    for i, row in enumerate(cases.to_dict("records")):
        alone = inflate(**row)
        got = batch.iloc[i]
        assert got["status"] == alone.status and got["peak_stage"] == alone.stages["peak_stage"], i
        for name in numbers:
            mine = alone.stages[name] if name in REEFED_RESULT_COLUMNS else getattr(alone, name)
            assert got[name] == mine or (math.isnan(got[name]) and math.isnan(mine)), (i, name)
        for stage in (1, 2, 3):
            assert got[f"reefed_{stage}_status"] == alone.stages[f"reefed_{stage}_status"], i
    seen = set()
    for stage in (1, 2, 3):
        seen |= set(batch[f"reefed_{stage}_status"])
    assert seen == set(REEFED_STAGE_STATUS_LABELS)


def test_the_results_carry_the_reefed_columns_only_for_reefed_batches():
    cases = _reefed_cases(40, seed=4)
    plain = cases.drop(columns=[c for c in cases if c.startswith(("reef_", "disreef_"))])
    unreefed = inflate_batch(plain)
    assert list(unreefed.columns) == ["status", *RESULT_COLUMNS, "status_reason"]
    reefed = inflate_batch(cases)
    assert list(reefed.columns) == ["status", *RESULT_COLUMNS, *REEFED_RESULT_COLUMNS, "status_reason"]
    assert set(reefed["peak_stage"]) <= set(STAGE_LABELS)
    for name in RESULT_COLUMNS:  # a stage changes nothing of a case without one
        mine = reefed.loc[cases["reef_radius_1"].isna(), name]
        np.testing.assert_array_equal(mine, unreefed.loc[mine.index, name])
    asked = api.results_frame(*api.run_kernel(api.batch_parameters(plain)),
                              api.batch_parameters(plain), plain.index, reefed=True)
    assert (asked["reefed_1_status"] == "none").all() and (asked["peak_stage"] == "full").all()
    _, hist = inflate_batch_history(cases.iloc[:8], np.linspace(0.0, 50.0, 11))
    assert hist.shape[2] == len(HISTORY_COLUMNS)


def test_the_kernels_reefed_layout_is_the_tables():
    from pipeline.model import inputs

    assert k.REEFED_STAGES == inputs.REEFED_STAGES_MAX
    names = list(REEFED_RESULT_COLUMNS)
    fields = ("STATUS", "T_START", "T_REACHED", "T_DISREEF", "FX_PEAK", "T_FX_PEAK",
              "VELOCITY_AT_DISREEF", "LINE_PEAK", "T_LINE_PEAK")
    for i in range(1, k.REEFED_STAGES + 1):
        for field, unit_name in zip(fields, inputs.REEFED_STAGE_RESULT_UNITS, strict=True):
            slot = k.O_REEFED + (i - 1) * k.N_REEFED_OUT + getattr(k, f"R_{field}")
            assert names.index(f"reefed_{i}_{unit_name}") == slot - k.O_REEFED
    for name, slot in (("full_t_start", k.O_FULL_T_START), ("full_fx_peak", k.O_FULL_FX_PEAK),
                       ("full_t_fx_peak", k.O_FULL_T_FX_PEAK), ("peak_stage", k.O_PEAK_STAGE)):
        assert names.index(name) == slot - k.O_REEFED
    codes = (k.REEF_NONE, k.REEF_REACHED, k.REEF_RELEASED_BEFORE_REACHED, k.REEF_SKIPPED,
             k.REEF_NOT_REACHED)
    assert [REEFED_STAGE_STATUS_LABELS[c] for c in codes] == [
        "none", "reached", "released_before_reached", "skipped", "not_reached"]
    for name in inputs.REEFING_INPUTS:
        i = int(name[-1])
        slot = (k.P_REEF_RADIUS if name.startswith("reef_radius") else k.P_DISREEF) + i - 1
        assert api.PARAMETER_SLOTS[name] == slot


def test_a_slack_reefing_line_shows_as_its_peak_and_the_canopy_stays_held():
    # C_R below C_D / (2 cos theta): Eq. 9 would pull the held canopy in (the reference
    # lets it shrink); the kernel keeps it at r_r and reports the line's force, below zero
    r_r = 0.2
    got = inflate(k_t=math.inf, k_p=1.0, c_d=1.1, c_r=0.45, froude=math.inf, r0=0.2,
                  collapse_fraction=0.5, t_max=5.0, **_reefing([(r_r, 50.0)]),
                  history=np.linspace(0.0, 5.0, 11))
    expected = float(line_radial_force(r_r, 1.0, 1.1 * r_r**2, 0.45, X0))
    assert expected < 0.0
    assert got.stages["reefed_1_line_force_peak"] == pytest.approx(expected, rel=1e-12)
    assert (got.history["r_c"] == r_r).all() and (got.history["phase"] == k.PHASE_REEFED).all()


def test_the_paper_mode_stops_at_full_inflation_after_the_same_stages():
    # the stages before r_c = 1 do not depend on the mode; the paper mode has no held phase
    case = dict(k_t=20.0, k_p=0.5, c_d=1.1, c_r=0.85, **_reefing([(0.22, 10.0), (0.6, 25.0)]))
    paper, continued = inflate(**case, mode="paper"), inflate(**case)
    assert paper.status == continued.status == "inflated"
    assert paper.continued_status == "not_continued" and paper.t_end == paper.t_inflation
    for name in ("t_inflation", "fx_max", "t_fx_max"):
        assert getattr(paper, name) == getattr(continued, name), name
    for name in REEFED_RESULT_COLUMNS:
        if name.startswith("reefed_"):
            a, b = paper.stages[name], continued.stages[name]
            assert a == b or (a != a and b != b), name
    assert paper.fx_peak == paper.fx_max == max(paper.stages["reefed_1_fx_peak"],
                                                paper.stages["reefed_2_fx_peak"],
                                                paper.stages["full_fx_peak"])


# The per-stage t / t_i bands: a grid that misses u = 1 exactly, where the force jumps
# (the radial motion stops at r_r) and either side would be the stage's.
STAGE_GRID = np.linspace(0.0, 2.0, 28)


def _stage_band_values(case, stages, t_max):
    """The kernel's t / t_i band values of one case: the whole case's, then each reefed
    stage's and the full stage's (a row each)."""
    p = api.batch_parameters(pd.DataFrame([{**case, **_reefing(stages)}]), t_max=t_max, **TIGHT)[0]
    segments = len(stages) + 2
    values = np.empty(segments * STAGE_GRID.size)
    out, no_axis = np.empty(k.N_OUT), np.empty(0)
    k.integrate_on_grids(p, no_axis, out, np.empty((0, k.N_HIST)), k.new_work(),
                         k.CaseBands((no_axis, no_axis, no_axis, STAGE_GRID), np.ones(k.N_CASE_SCALES),
                                     (no_axis, no_axis, no_axis, values),
                                     np.empty((8192, k.STEP_ROWS, k.N_STATE))))
    return values.reshape(segments, STAGE_GRID.size)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["two_stages", "tight_first", "skipped_first", "early_release",
                                  "skipped_middle"])
def test_the_per_stage_bands_are_each_stages_force_over_its_own_inflation_time(name):
    # stage k's row holds f_x at t* = t_start + u (t_reached - t_start) of the reference's
    # stage, up to its release (the full stage's: to the end), NaN after it and for a stage
    # that did not inflate from its start to its radius (skipped, tight, released before)
    case, stages = STAGED[name]
    t_max = 300.0
    ref = solve_staged_reference(case, stages, t_max=t_max)
    rows = _stage_band_values(case, stages, t_max)
    whole = ref["t_full"]
    expected_whole = [at(ref, u * whole)[1] if u * whole <= ref["t_end"] else math.nan for u in STAGE_GRID]
    np.testing.assert_allclose(rows[0], expected_whole, rtol=1e-6, atol=1e-7)
    inflating = 0
    for row, entry in zip(rows[1:], ref["stages"], strict=True):
        t_i = entry["t_reached"] - entry["t_start"]
        if not t_i > 0.0:  # NaN (not reached) or 0 (tight)
            assert np.isnan(row).all(), entry
            continue
        inflating += 1
        end = min(entry["t_release"] if not math.isnan(entry["t_release"]) else math.inf, ref["t_end"])
        times = entry["t_start"] + STAGE_GRID * t_i
        expected = [at(ref, t)[1] if t <= end else math.nan for t in times]
        np.testing.assert_allclose(row, expected, rtol=1e-6, atol=1e-7, err_msg=str(entry))
        assert np.isfinite(row[STAGE_GRID <= 1.0]).all()  # the stage's opening is on [0, 1]
    assert inflating >= 1


def test_an_unreefed_case_has_no_stage_bands():
    # with segments for stages the case does not have, they stay NaN; the whole case's row
    # is the one an unreefed band pass computes
    case = CASES[0]
    plain = _stage_band_values(case, [], 300.0)
    assert plain.shape == (2, STAGE_GRID.size)
    whole_only = np.empty(STAGE_GRID.size)
    p = api.batch_parameters(pd.DataFrame([case]), t_max=300.0, **TIGHT)[0]
    no_axis = np.empty(0)
    k.integrate_on_grids(p, no_axis, np.empty(k.N_OUT), np.empty((0, k.N_HIST)), k.new_work(),
                         k.CaseBands((no_axis, no_axis, no_axis, STAGE_GRID), np.ones(k.N_CASE_SCALES),
                                     (no_axis, no_axis, no_axis, whole_only),
                                     np.empty((8192, k.STEP_ROWS, k.N_STATE))))
    assert plain[0].tobytes() == whole_only.tobytes()
    # one segment beyond the whole case's is the full stage's, from t* = 0: the same values
    np.testing.assert_array_equal(plain[1], whole_only)
