"""The report's first page: the design load as N, g and C_x, the model alone, the
evidence, the cases outside the data, and Knacke's estimate computed here by hand."""

import json
import math

import numpy as np
import pytest

from pipeline.coefficients import area_ratio
from pipeline.handbook.knacke import HANDBOOK_TYPES
from pipeline.outputs.folder import load_output_folder
from pipeline.outputs.summary import format_sig
from pipeline.report.answer import ANSWER_TITLE, answer_section, handbook_comparison
from tests.fixtures_envelope import write_envelope_fixture


@pytest.fixture(scope="module")
def fixture_dir(tmp_path_factory):
    return write_envelope_fixture(tmp_path_factory.mktemp("answer") / "demo", n=2500, name="demo", seed=3,
                                  n_failed=0)


def _page(d, c_d_table=None):
    folder = load_output_folder(d, optional=("cases.parquet",))
    if c_d_table is not None:  # C_D on the projected area, which the handbook needs
        folder.cases = folder.cases.assign(c_d_table=c_d_table)
    return "\n".join(answer_section(folder, {"distribution": "peak_force_distribution.png"}))


def test_first_page_states_the_design_load_the_model_alone_and_the_figure(fixture_dir):
    env = fixture_dir["envelope"]
    text = _page(fixture_dir["dir"])
    assert text.startswith(ANSWER_TITLE)
    load = env["design_load_N"]
    assert f"**Design load {format_sig(load)} N ({format_sig(load / 1e3)} kN)**" in text
    statistic = env["design_load_statistic"]
    row = next(line for line in text.splitlines() if line.startswith("| model alone"))
    # The fixture's results have no model-only force: the row says so rather than borrow one.
    assert format_sig((env.get("peak_force_model_N") or {}).get(statistic)) in row
    assert "figures/peak_force_distribution.png" in text
    assert "**Cases outside the test data**" in text and "**Evidence**" in text


def test_handbook_row_is_knacke_by_hand(fixture_dir):
    cases = fixture_dir["cases"]
    t = HANDBOOK_TYPES["disk_gap_band"]
    c_d0 = 0.9 * area_ratio()
    cds = c_d0 * math.pi * cases["d0_m"] ** 2 / 4
    mass = cases["parachute_mass_kg"] + cases["forebody_mass_kg"]
    a = 2 * mass / (cases["density_kg_m3"] * cds * t.fill_constant * cases["d0_m"])
    # j = 1: the peak lies inside the fill for A < 3/2, else at its end.
    x_1 = np.where(a < 1.5, 9 / 16 * np.sqrt(2 * a / 3), (1 + 1 / (2 * a)) ** -2)
    force = t.c_x * x_1 * cases["dynamic_pressure_Pa"] * cds
    text = _page(fixture_dir["dir"], c_d_table=0.9)
    row = next(line for line in text.splitlines() if line.startswith("| Knacke's handbook estimate"))
    assert format_sig(np.percentile(force, 99.865)) in row
    folder = load_output_folder(fixture_dir["dir"], optional=("cases.parquet",))
    by_quantity = handbook_comparison("disk_gap_band", folder.cases.assign(c_d_table=0.9))["p99_865"]
    assert by_quantity["payload_load_factor"] == pytest.approx(
        np.percentile(force / (cases["forebody_mass_kg"] * 9.80665), 99.865), rel=1e-12)
    assert by_quantity["opening_load_factor"] == pytest.approx(np.percentile(t.c_x * x_1, 99.865), rel=1e-12)
    assert "cross-check, not the answer" in text and "assumptions" in text


def test_without_handbook_inputs_it_says_why(fixture_dir, tmp_path):
    info = write_envelope_fixture(tmp_path / "plain", n=400, name="plain", seed=1)
    text = _page(info["dir"])
    assert "**Handbook cross-check**: none (" in text


def test_no_design_load_comes_first(fixture_dir, tmp_path):
    info = write_envelope_fixture(tmp_path / "few", n=400, name="few", seed=1)
    env = json.loads((info["dir"] / "envelope.json").read_text())
    env["design_load_N"] = None
    env["design_load_reason"] = "quick look: 400 cases, fewer than the 1705 the limit needs"
    (info["dir"] / "envelope.json").write_text(json.dumps(env))
    lines = _page(info["dir"]).splitlines()
    assert lines[2].startswith("> **No design load: quick look: 400 cases")


def test_without_a_design_load_its_row_holds_no_number(fixture_dir, tmp_path):
    """No statistic of the cases stands in for a design load that does not exist: the row
    says none in every column, while the model alone keeps its number."""
    info = write_envelope_fixture(tmp_path / "none", n=2500, name="none", seed=3, n_failed=0)
    env = json.loads((info["dir"] / "envelope.json").read_text())
    statistic = env["design_load_statistic"]
    env["design_load_N"] = None
    env["design_load_reason"] = "no evidence carries to this opening"
    (info["dir"] / "envelope.json").write_text(json.dumps(env))
    lines = _page(info["dir"]).splitlines()
    row = next(line for line in lines if line.startswith("| design load:"))
    assert row.count("none (above)") == row.count("|") - 2
    assert format_sig(env["peak_force_N"][statistic]) not in row


def test_without_a_design_load_its_convergence_and_load_factor_are_not_called_one(fixture_dir, tmp_path):
    from pipeline.outputs.summary import convergence_statement, plausibility_statement

    info = write_envelope_fixture(tmp_path / "nodl", n=2500, name="nodl", seed=3, n_failed=0)
    env = json.loads((info["dir"] / "envelope.json").read_text())
    env["plausibility"] = {"design_opening_load_factor": 1.2, "design_opening_load_factor_model": 1.1,
                           "design_payload_load_factor": 5.0, "design_payload_load_factor_model": 4.8,
                           "c_x_plausible_max": 5.0, "implausible": False}
    assert convergence_statement(env, " N").startswith("Design load from the first N/4")
    assert plausibility_statement(env).startswith("At the design load's statistic")
    env["design_load_N"] = None
    for text in (convergence_statement(env, " N"), plausibility_statement(env)):
        assert text and "design load's" not in text and not text.startswith("Design load")
        assert "the design load" not in text  # nor in the convergence note it quotes
        assert "no design load" in text or "not a design load" in text
