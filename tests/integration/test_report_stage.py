"""Stage ``report``: report.md names envelope.json's numbers, its figures exist, and a
missing input stops it with nothing written."""

from __future__ import annotations

import json
import math
import re

import pandas as pd
import pytest
from scipy import stats

from pipeline import cli
from pipeline.outputs.summary import format_sig
from tests.fixtures_envelope import write_envelope_fixture
from tests.figures import assert_drawn

PNG = b"\x89PNG\r\n\x1a\n"
COLUMNS = {"peak force [N]": "peak_force_N", "f_x0 [-]": "fx_max",
           "inflation time [s]": "inflation_time_s", "t_i* [-]": "t_inflation"}


def _sig4(value) -> float:
    """The value rounded to 4 significant figures (the report's precision)."""
    return float(f"{float(value):.3e}")


def _cell_matches(cell: str, value) -> bool:
    cell = cell.strip()
    if isinstance(value, dict) and "supported" in value:  # an upper-tail test: p-value and verdict
        verdict = {True: "not rejected", False: "rejected", None: "untested: too few cases"}[value["supported"]]
        if value["p_value"] is None:
            return cell == verdict
        p, _, said = cell.partition(", ")
        return said == verdict and float(p) == float(f"{value['p_value']:.1e}")
    if isinstance(value, list):
        m = re.fullmatch(r"\[(.+), (.+)\]", cell)
        return bool(m) and all(_cell_matches(c, v) for c, v in zip(m.groups(), value))
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return cell.startswith("n/a")
    if isinstance(value, int):
        return cell == str(value)
    return float(cell) == _sig4(value)


@pytest.fixture(autouse=True)
def only_report(monkeypatch):
    # The CLI imports every stage module; test this stage on its own.
    monkeypatch.setattr(cli, "STAGES", [("report", "pipeline.stages.report")])


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("rep")
    # 2 failures of 4000: the design load, every failure counted as an exceedance, exists
    return write_envelope_fixture(root / "outputs" / "demo", n=4000, name="demo", sobol=True,
                                  testdata_root=root, n_failed=2), root


def _run(out, *extra) -> int:
    return cli.main(["report", "--out", str(out), *extra])


@pytest.fixture(scope="module")
def report(folder):
    info, root = folder
    import pipeline.cli as c

    saved = c.STAGES
    c.STAGES = [("report", "pipeline.stages.report")]
    try:
        assert _run(info["dir"], "--metrics", str(root / "metrics")) == 0
    finally:
        c.STAGES = saved
    return info, (info["dir"] / "report.md").read_text()


def _section(text: str, title: str) -> str:
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 3)
    return text[start:end if end > 0 else None]


def test_design_load_is_envelope_json(report):
    info, text = report
    env = json.loads((info["dir"] / "envelope.json").read_text())
    first = _section(text, "Design load")
    m = re.search(r"\*\*Design load: ([-0-9.e+]+) N\*\*", first)
    assert m, first[:300]
    assert float(m.group(1)) == _sig4(env["design_load_N"])
    # The basis, N and the failures are stated up front.
    assert env["design_load_statistic"] in first
    assert f"N = {env['peak_force_N']['n']}" in first
    assert f"{env['peak_force_N']['n_failed']} failed" in first
    # The design load comes before everything else.
    assert text.index("## Design load") < text.index("## Inputs")


def test_the_first_page_is_the_answer(report):
    info, text = report
    env = json.loads((info["dir"] / "envelope.json").read_text())
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    assert headings[0] == "The answer on one page"
    page = _section(text, "The answer on one page")
    assert f"**Design load {format_sig(env['design_load_N'])} N" in page
    assert "figures/peak_force_distribution.png" in page
    for item in ("**Evidence**", "**Cases outside the test data**", "**Handbook cross-check**"):
        assert item in page


def test_every_envelope_number_matches(report):
    info, text = report
    env = json.loads((info["dir"] / "envelope.json").read_text())
    table = [line for line in _section(text, "Load envelope").splitlines() if line.startswith("|")]
    header = [c.strip() for c in table[0].strip("|").split("|")]
    quantities = [COLUMNS[h] for h in header[2:]]
    seen = set()
    for line in table[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        key = cells[1].strip("`")
        seen.add(key)
        for q, cell in zip(quantities, cells[2:]):
            assert _cell_matches(cell, env[q][key]), (key, q, cell, env[q][key])
            m = re.fullmatch(r"n/a \(needs (\d+)\)", cell)
            if m:  # a limit that needs more cases says how many
                assert int(m.group(1)) == env[q][f"n_required_{key[3:]}"]
    # Every statistic of envelope.json is in the table.
    for q in quantities:
        assert set(env[q]) == seen, set(env[q]) ^ seen


def test_failures_by_status(report):
    info, text = report
    env = json.loads((info["dir"] / "envelope.json").read_text())
    section = _section(text, "Failed cases")
    for status, count in env["status_counts"].items():
        assert re.search(rf"\| `{status}` \| {count} \|", section), status
    assert "given" in section  # how the failures enter the statistics


def test_figures_exist_and_are_png(report):
    info, text = report
    names = re.findall(r"!\[[^\]]*\]\(figures/([^)]+)\)", text)
    assert {"peak_force_distribution.png", "force_envelope.png", "sensitivity.png", "sobol.png",
            "convergence.png", "fig4_dgb_inflation_time.png", "fig5_all_types_inflation_time.png",
            "fig6_peak_force.png"} <= set(names)
    for name in names:
        if not name.startswith("fig"):  # the comparison figures are the fixture's stand-ins
            assert_drawn(info["dir"] / "figures" / name)


def test_optional_sections(report):
    info, text = report
    calibration = json.loads((info["dir"].parent.parent / "metrics" / "calibration.json").read_text())
    section = _section(text, "The model against the paper's Table 1")
    # the disk-gap-band's fit under both C_D rules, and the paper's figures; no flattened dump
    assert f"| calibrated | `c_r_over_c_d` | {format_sig(calibration['c_r_over_c_d'])} |" in section
    assert re.search(r"`[a-z_]+` = [-0-9.]+[;,]", text) is None  # no key = value runs
    assert "fig4_dgb_inflation_time.png" in section
    assert "model_form_factor" not in text and "k_t_regimes" not in text and "data_domain" not in text
    assert "Sobol'" in _section(text, "Sensitivity")
    sens = _section(text, "Sensitivity")
    for name in ("altitude_m", "c_d_factor", "b_x"):
        assert f"`{name}`" in sens
    inputs = _section(text, "Inputs and their dispersions")
    for path in ("deployment.altitude_m", "coefficients.c_d_factor", "parachute.mass_kg"):
        assert f"`{path}`" in inputs
    assert "`forebody.mass_kg`" in inputs  # a constant


def test_without_optional_inputs(tmp_path):
    info = write_envelope_fixture(tmp_path / "outputs" / "small", n=300, name="small")
    assert _run(info["dir"], "--metrics", str(tmp_path / "no_metrics")) == 0
    text = (info["dir"] / "report.md").read_text()
    assert "Table 1" not in text and "Sobol'" not in text
    env = json.loads((info["dir"] / "envelope.json").read_text())
    # 300 cases are too few for the 99.865 %/90 % limit: no design load, and no stand-in.
    needed = next(n for n in range(1, 10_000) if stats.binom.sf(0, n, 1 - 0.99865) >= 0.90)
    assert env["peak_force_N"]["n"] < needed
    assert env["design_load_N"] is None and env["design_load_statistic"] == "tl_99_865_90_failures_as_exceedances"
    assert str(needed) in env["design_load_reason"] and str(env["peak_force_N"]["n"]) in env["design_load_reason"]
    first = _section(text, "Design load")
    assert "**Design load:" not in first
    assert "WARNING: no design load" in first.splitlines()[2]  # the section's first line
    assert env["design_load_reason"] in first and "design_load_N: null" in first
    assert "n/a (needs 1705)" in _section(text, "Load envelope")
    # A second run replaces the figures as a whole and leaves no temporaries.
    (info["dir"] / "figures" / "stale.png").write_bytes(PNG)
    assert _run(info["dir"], "--metrics", str(tmp_path / "no_metrics")) == 0
    assert not (info["dir"] / "figures" / "stale.png").exists()
    assert not [p for p in info["dir"].iterdir() if p.name.startswith(".")]


def test_missing_input_writes_nothing(tmp_path, capsys):
    info = write_envelope_fixture(tmp_path / "outputs" / "broken", n=300, name="broken")
    for part in (info["dir"] / "results").iterdir():
        part.unlink()
    (info["dir"] / "results").rmdir()
    before = sorted(p.name for p in info["dir"].iterdir())
    assert _run(info["dir"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "results" in err and "missing" in err
    assert sorted(p.name for p in info["dir"].iterdir()) == before  # no report, no temporaries


def test_sobol_indices_say_they_ignore_the_correlations(report):
    info, text = report
    sens = _section(text, "Sensitivity")
    sobol_part = sens[sens.index("Sobol' indices"):]
    experiment = json.loads((info["dir"] / "experiment.json").read_text())
    assert experiment["correlations"]
    assert "independently" in sobol_part and "ignore" in sobol_part
    for a, b, _ in experiment["correlations"]:
        assert f"`{a}` with `{b}`" in sobol_part
    assert re.search(r"\*Sobol' indices, inputs sampled independently: the correlations between inputs are "
                     r"ignored\.\*", sobol_part)


def test_convergence_shows_the_estimate_at_every_doubling(report):
    info, text = report
    c = pd.read_csv(info["dir"] / "convergence.csv")
    table = [line for line in _section(text, "Convergence of P99.865").splitlines() if line.startswith("|")]
    header = [h.strip() for h in table[0].strip("|").split("|")]
    assert header[0] == "N"
    quantities = [COLUMNS[h] for h in header[1:]]
    sizes = []
    for line in table[2:]:
        cells = [x.strip() for x in line.strip().strip("|").split("|")]
        n = int(cells[0])
        sizes.append(n)
        for q, cell in zip(quantities, cells[1:]):
            row = c[(c["quantity"] == q) & (c["n_cases"] == n)].iloc[0]
            m = re.fullmatch(r"(\S+) \[(\S+), (\S+)\]", cell)
            assert m, cell
            assert _cell_matches(m.group(1), float(row["estimate"]))
            assert _cell_matches(m.group(2), float(row["ci_lo"]))
            hi = None if pd.isna(row["ci_hi"]) else float(row["ci_hi"])
            assert _cell_matches(m.group(3), hi)
    assert len(sizes) >= 4
    assert sizes[0] == c["n_cases"].min() and sizes[-1] == c["n_cases"].max()
    assert all(b >= 2 * a for a, b in zip(sizes[:-2], sizes[1:-1]))  # about every doubling


def test_results_of_other_cases_are_refused(tmp_path, capsys):
    """Cases resampled after the simulation (a new seed): the results beside them are stale."""
    info = write_envelope_fixture(tmp_path / "outputs" / "stale", n=300, name="stale")
    cases = pd.read_parquet(info["dir"] / "cases.parquet")
    cases.loc[0, "altitude_m"] += 1.0
    cases.to_parquet(info["dir"] / "cases.parquet", index=False)
    before = sorted(p.name for p in info["dir"].iterdir())
    assert _run(info["dir"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "computed from other cases" in err and "rerun simulate" in err
    assert sorted(p.name for p in info["dir"].iterdir()) == before


def test_unknown_status_model_form_and_flagged_cases_are_reported(tmp_path):
    info = write_envelope_fixture(tmp_path / "outputs" / "flag", n=4000, name="flag", n_failed=2)
    path = info["dir"] / "envelope.json"
    env = json.loads(path.read_text())
    env["status_counts"]["slack_lines"] = 7  # a status this version has no words for
    load = env["design_load_N"]
    env["design_load_model_only_N"] = load / 2.0
    env["design_load_model_only_quantity"] = "peak_force_model_N"
    env["model_form"] = {"applied": True, "scheme": "residual_factor", "credit_favourable_bias": False,
                         "time_factor_key": "t_key",
                         "force_factor": {"key": "types.disk_gap_band.schemes.residual_factor.force", "n": 10,
                                          "bias_log": 0.0, "sigma_log": 0.304, "df": 19,
                                          "distribution": {"dist": "log_student_t", "median": 1.0,
                                                           "sigma_log": 0.304, "df": 19}}}
    env["fraction_outside_data_range"] = 0.25
    env["outside_data_range_at_design_load"] = {"n_cases": 3, "n_flagged": 2, "flagged_case_ids": [4, 9],
                                                "flagged_inputs": {"k_p": 2}, "warning": True}
    path.write_text(json.dumps(env))
    assert _run(info["dir"]) == 0
    text = (info["dir"] / "report.md").read_text()
    failed = _section(text, "Failed cases")
    assert re.search(r"^\| `slack_lines` \| 7 \|", failed, re.M)
    head = _section(text, "Design load")
    first = re.search(r"\*\*Design load: ([0-9.]+) N\*\*", head)
    assert first and float(first.group(1)) == _sig4(load)
    only = re.search(r"\*\*Design load of the model alone: ([0-9.]+) N", head)
    assert only and float(only.group(1)) == _sig4(load / 2.0)
    assert "types.disk_gap_band.schemes.residual_factor.force" in head and "not credited" in head
    assert "residual-factor scheme" in head and "Student-t of 19" in head
    assert "WARNING: 2 of the 3 cases at or above the design load lie outside" in head


def test_the_report_says_which_mode_the_monte_carlo_ran(report):
    """The fixture's plan, like the simulate stage's, names the model's mode."""
    info, text = report
    manifest = json.loads((info["dir"] / "results" / "_manifest.json").read_text())
    assert manifest["plan"]["settings"]["mode"] == "continued"
    assert "continued mode" in text and "paper's mode" in text


def test_the_envelope_section_says_which_band_is_which(report, tmp_path):
    """Without factored bands the report says they would equal the model's; with them it
    names both kinds and the factored bands' relative accuracy, and a percentile above
    their binned range."""
    import numpy as np

    from pipeline import io
    from pipeline.outputs.folder import BAND_UNITS, FACTORED_BANDS_ABSENT, band_unit_columns

    _, text = report
    section = _section(text, "Force-history envelope")
    assert "model alone" in section and FACTORED_BANDS_ABSENT in section
    info = write_envelope_fixture(tmp_path / "outputs" / "demo", n=2000, name="demo")
    path = info["dir"] / "envelope.parquet"
    bands = pd.read_parquet(path)
    factored = bands[bands["quantity"] == "force_N"].copy()
    factored["quantity"] = "force_factored_N"
    factored["relative_accuracy"] = 0.004
    factored["overflow"] = np.where(factored.index % 2 == 0, 3, 0)
    factored["underflow"] = 0
    io.write_parquet(path, pd.concat([bands, factored], ignore_index=True), units=BAND_UNITS,
                     unit_columns=band_unit_columns())
    assert _run(info["dir"]) == 0
    section = _section((info["dir"] / "report.md").read_text(), "Force-history envelope")
    assert "with model form, against the design load" in section and FACTORED_BANDS_ABSENT not in section
    assert "the force (with model form, against the design load) over time: within 0.40 % of the value" in section
    assert "force_factored_N over" not in section and "over time_s" not in section  # words, not keys
    assert "up to 3 cases above" in section
