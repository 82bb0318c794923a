"""The report of a reefed opening: a section per stage, the governing stage on the first
page, the staged drag-area cross-check; an unreefed report has none of them."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from pipeline.outputs.summary import format_sig
from pipeline.report import write_report
from pipeline.handbook.staged_drag_area import DragAreaStage, staged_opening
from pipeline.report.stages import CROSS_CHECK_LABEL, cross_check
from tests.fixtures_envelope import write_envelope_fixture
from tests.fixtures_reefed import REEFING, write_reefed_fixture


@pytest.fixture(scope="module")
def reefed(tmp_path_factory):
    fx = write_reefed_fixture(tmp_path_factory.mktemp("reefed") / "r")
    return fx, write_report(fx["dir"]).read_text()


def _section(text: str, heading: str) -> str:
    start = text.index(heading)
    end = text.find("\n### ", start + len(heading))
    return text[start:end if end > 0 else None]


def test_a_section_per_present_stage_with_its_loads_status_counts_and_line_tension(reefed):
    fx, text = reefed
    stages = fx["envelope"]["stages"]
    assert list(stages) == ["reefed_1", "reefed_2", "full"]
    assert "`reefed_3`" not in text
    for heading, label in (("### Reefed stage 1 (`reefed_1`)", "reefed_1"),
                           ("### Reefed stage 2 (`reefed_2`)", "reefed_2"), ("### Full opening (`full`)", "full")):
        part = _section(text, heading)
        assert f"**Model only: {format_sig(stages[label]['design_load_model_only_N'])} N**" in part
        assert "> **No design load**" in part
        if label != "full":
            assert "reefing-line tension, the model's own [N]" in part and "no test data" in part
            assert "How the stage ended, per case" in part
    # stage 1's constructed statuses: 60 skipped, 40 released before reached, the rest reached
    part = _section(text, "### Reefed stage 1 (`reefed_1`)")
    assert "| `skipped` | 60 |" in part and "| `released_before_reached` | 40 |" in part
    assert "| `reached` | 3900 |" in part


def test_the_skipped_share_and_the_governing_stage_are_stated(reefed):
    fx, text = reefed
    # the 60 skipped cases carry stage 2's highest loads, hence the whole history's: the top 1 % (40)
    assert "40 cases, 40 with a skipped stage, a share of 1.00" in text
    answer = text[:text.index("## Design load")]
    assert "**Stage that governs: the reefed stage 2** (`reefed_2`)" in answer
    assert fx["envelope"]["peak_stage"]["counts"] == {"full": 3940, "reefed_2": 60}


def test_the_cross_check_is_labelled_and_on_the_median_case(reefed):
    fx, text = reefed
    part = _section(text, "### Cross-check: the staged drag-area model")
    assert f"**{CROSS_CHECK_LABEL}**" in part
    check = cross_check(fx["experiment"], fx["cases"])
    nominal = check["nominal"]
    assert nominal["velocity_m_s"] == pytest.approx(float(np.median(fx["cases"]["velocity_m_s"])))
    assert nominal["full_drag_area_m2"] == pytest.approx(float(np.median(fx["cases"]["c_d"] * fx["cases"]["sp_m2"])))
    # stage 1's nominal ratio is the median of its uniform(0.05, 0.07) dispersion
    assert check["stages"]["reefed_1"]["drag_area_ratio"] == pytest.approx(0.06)
    assert [s["status"] for s in check["stages"].values()] == ["reached"] * 3
    for label, c in check["stages"].items():
        assert f"| {format_sig(c['peak_drag_N'])} | {format_sig(c['peak_riser_force_N'])} |" in part
        # the riser force is the forebody's share of the drag
        mass = nominal["forebody_mass_kg"] + nominal["parachute_mass_kg"]
        assert c["peak_riser_force_N"] == pytest.approx(c["peak_drag_N"] * nominal["forebody_mass_kg"] / mass)


def test_no_cross_check_without_its_parameters_or_from_another_time_origin(reefed):
    fx, _ = reefed
    experiment = copy.deepcopy(fx["experiment"])
    experiment["reefing"].pop("cross_check")
    assert "no cross_check" in cross_check(experiment, fx["cases"])["reason"]
    experiment = copy.deepcopy(fx["experiment"])
    experiment["reefing"]["time_origin"] = "stage_start"
    assert "time_origin" in cross_check(experiment, fx["cases"])["reason"]
    experiment = copy.deepcopy(fx["experiment"])
    experiment["reefing"]["cross_check"] = {**REEFING["cross_check"], "fill_constants": [8.0]}
    assert "entries per list" in cross_check(experiment, fx["cases"])["reason"]


def test_the_bands_per_stage_have_their_figure_and_section(reefed):
    fx, text = reefed
    assert "## Force-history envelope per stage" in text
    assert "](figures/stage_force_envelope.png)" in text
    assert (fx["dir"] / "figures" / "stage_force_envelope.png").stat().st_size > 10_000


def test_an_unreefed_report_has_no_stage_sections(tmp_path):
    fx = write_envelope_fixture(tmp_path / "u", n=400, n_failed=0)
    text = write_report(fx["dir"]).read_text()
    assert "## Loads per stage" not in text and "Stage that governs" not in text and "Cross-check: the staged" not in text
    assert "per stage" not in text and not (fx["dir"] / "figures" / "stage_force_envelope.png").exists()


def test_the_cross_check_wires_the_stages_as_docs_reefing_md_does():
    """docs/reefing.md's illustration calls the staged drag-area model by hand on the
    Orion-class ringsail (35.4 m, 3000 + 110 kg, 70 m/s at 3 km, 70 deg, C_D0 0.82, stages
    0.06 and 0.22 released at 10 and 16 s); the report's wiring from experiment.json and
    the cases (the stages' medians, the cross_check lists) gives what that call gives."""
    import math

    import pandas as pd

    d0, cd0 = 35.4, 0.82
    rp = 0.35 * d0
    cases = pd.DataFrame({"d0_m": [d0] * 3, "forebody_mass_kg": 3000.0, "parachute_mass_kg": 110.0,
                          "velocity_m_s": 70.0, "altitude_m": 3000.0, "trajectory_angle_deg": 70.0,
                          "c_d": cd0 / (4 * 0.35**2), "sp_m2": math.pi * rp**2})
    experiment = {"parachute": {"type": "ringsail"}, "reefing": {
        "time_origin": "line_stretch",
        "stages": [{"drag_area_ratio": {"dist": "uniform", "low": 0.05, "high": 0.07},
                    "disreef_time_s": {"dist": "truncated_normal", "mu": 10.0, "sigma": 0.2, "low": 9.4, "high": 10.6},
                    "skip_probability": 0.05},
                   {"drag_area_ratio": 0.22, "disreef_time_s": 16.0, "skip_probability": 0.0}],
        "cross_check": REEFING["cross_check"]}}
    check = cross_check(experiment, cases)["stages"]
    # The same stages wired by hand, as docs/reefing.md's snippet does (its table, 107.6 kN
    # at 0.99 s, 50.5 kN at 11.37 s and 35.6 kN at 17.54 s, is this call's output).
    full = cd0 * math.pi / 4 * d0**2
    by_hand = staged_opening([DragAreaStage(0.06 * full, 8.0, 2.0, 1.1, 0.5, 10.0),
                              DragAreaStage(0.22 * full, 8.0, 1.0, 1.1, 0.5, 16.0),
                              DragAreaStage(full, 8.0, 1.0)], d0, 3000.0, 110.0, 70.0, 3000.0, 70.0,
                             t_end_s=40.0).stages
    for label, stage in zip(("reefed_1", "reefed_2", "full"), by_hand):
        assert check[label]["peak_drag_N"] == pytest.approx(stage.peak_force_N, rel=1e-6)
        assert check[label]["time_of_peak_s"] == pytest.approx(stage.time_of_peak_s, abs=1e-6)
