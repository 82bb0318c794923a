"""The ``compare`` stage through the command line, and what the paper states about its
Figs. 4, 5 and 6, checked on the outputs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from tests.fixtures_params import params_text
from tests.figures import assert_drawn

RAW = Path(__file__).resolve().parents[2] / "data" / "raw"

PARAMS = params_text(calibration={"n_bootstrap": 200, "b_r_trade": [1.0]}, compare={})

FILES = (
    "predictions.parquet",
    "fig4_dgb_inflation_time.png",
    "fig5_all_types_inflation_time.png",
    "fig6_peak_force.png",
    "fig4_curve.csv",
    "fig6_curve.csv",
)


def compare_args(root: Path, calibration: Path, out: Path, metrics: Path, table: Path | None = None) -> list[str]:
    return [
        "compare", "--table", str(table or root / "table1.parquet"), "--calibration", str(calibration),
        "--params", str(root / "params.yaml"), "--out", str(out), "--metrics", str(metrics),
        "--model-form", str(Path(metrics).with_name("model_form.json")),
    ]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("compare")
    (root / "params.yaml").write_text(PARAMS)
    assert main(["ingest", "--raw", str(RAW), "--out", str(root / "table1.parquet")]) == 0
    assert main(["calibrate", "--table", str(root / "table1.parquet"), "--params", str(root / "params.yaml"),
                 "--out", str(root / "calibration.json")]) == 0
    assert main(compare_args(root, root / "calibration.json", root / "compare", root / "comparison.json")) == 0
    return root


@pytest.fixture(scope="module")
def predictions(run_dir) -> pd.DataFrame:
    return pd.read_parquet(run_dir / "compare" / "predictions.parquet")


@pytest.fixture(scope="module")
def metrics(run_dir) -> dict:
    return json.loads((run_dir / "comparison.json").read_text())


def test_outputs_exist(run_dir):
    for name in FILES:
        assert (run_dir / "compare" / name).is_file(), name
    for name in FILES:
        if name.endswith(".png"):
            assert_drawn(run_dir / "compare" / name)


def test_every_table_row_is_kept_with_a_status(run_dir, predictions):
    table = pd.read_parquet(run_dir / "table1.parquet")
    # Every calibrating row (the validation rows are the validation stage's), none dropped.
    assert set(table["role"]) <= {"calibrate", "validate"}
    table = table[table["role"] == "calibrate"].reset_index(drop=True)
    assert list(predictions["row"]) == list(table["row"])
    assert predictions["status"].notna().all()
    np.testing.assert_array_equal(predictions["t_inflation_measured"], table["t_inflation"])
    np.testing.assert_array_equal(predictions["fx_max_measured"], table["fx_max"])
    # The extended-skirt rows have no k_p: predicted under a stated assumption.
    skirt = predictions[predictions["parachute_type"] == "extended_skirt"]
    assert (skirt["status"] == "predicted_with_assumptions").all()
    assert skirt["assumptions"].str.contains("k_p").all()
    for choice in ("subsonic_c_d", "mach_c_d"):
        assert (predictions[f"model_status_{choice}"] == "inflated").all()
        ratio = np.log(predictions[f"t_inflation_{choice}"] / predictions["t_inflation_measured"])
        np.testing.assert_allclose(predictions[f"log_ratio_t_inflation_{choice}"], ratio, equal_nan=True)


def test_metrics_structure(metrics, predictions):
    for q in ("t_inflation", "fx_max"):
        for choice in ("subsonic_c_d", "mach_c_d"):
            block = metrics[f"{q}_{choice}"]
            assert block["all"]["n"] == int(np.isfinite(predictions[f"log_ratio_{q}_{choice}"]).sum())
            assert set(block["disk_gap_band"]) == {"n", "mean_log_ratio", "std_log_ratio", "n_failures"}
    for key in ("t_inflation", "fx_max"):
        assert math.isfinite(metrics["symmetric_band_factor"][key]) and metrics["symmetric_band_factor"][key] > 1


def test_symmetric_band_factor_follows_its_definition(metrics, predictions):
    dgb = predictions[predictions["parachute_type"] == "disk_gap_band"]
    r = dgb["log_ratio_t_inflation_subsonic_c_d"].dropna().to_numpy()
    expected = math.exp(abs(r.mean()) + 2.0 * r.std(ddof=1))
    assert metrics["symmetric_band_factor"]["t_inflation"] == pytest.approx(expected, rel=1e-12)


def test_fig4_curve_is_close_to_the_dgb_points(run_dir, predictions, metrics):
    """The paper: "Close agreement between data and prediction was obtained" (Fig. 4).

    Tolerance, from Table 1 itself: rows 9 and 10 are repeats of one test condition
    (9.14 m DGB, k_t 0.62, k_p 0.09) with f_x0 0.096 and 0.076, a repeat scatter of
    |log(0.096 / 0.076)| / 2^(1/2) = 0.165 per test. A curve "close" to the data should
    leave residuals no larger than the data's own repeat scatter: RMS log ratio at most
    that, and no point beyond twice it. Checked for the calibrated ratio and for the
    paper's 0.77.
    """
    table = pd.read_parquet(run_dir / "table1.parquet")
    repeat = table.set_index("row").loc[[9, 10], "fx_max"].to_numpy()
    scatter = abs(math.log(repeat[0] / repeat[1])) / math.sqrt(2.0)
    dgb = predictions[predictions["parachute_type"] == "disk_gap_band"]
    r = dgb["log_ratio_t_inflation_subsonic_c_d"].dropna().to_numpy()
    assert r.size == 8
    assert math.sqrt(np.mean(r**2)) <= scatter
    assert np.max(np.abs(r)) <= 2.0 * scatter
    calibration = json.loads((run_dir / "calibration.json").read_text())
    paper = np.array([p["log_residual_paper"] for p in calibration["points"]])
    assert math.sqrt(np.mean(paper**2)) <= scatter
    assert np.max(np.abs(paper)) <= 2.0 * scatter


def test_fig5_other_types_mostly_above_the_dgb_curve(run_dir, predictions, metrics):
    """The paper: "Most of the data points in Fig. 5 fall above the curve predicted for
    the disk-gap-band parachutes". Checked against the Fig. 4 curve file, interpolated
    log-log at each point's k_p."""
    curve = pd.read_csv(run_dir / "compare" / "fig4_curve.csv")
    other = predictions[(predictions["parachute_type"] != "disk_gap_band")
                        & predictions["t_inflation_measured"].notna()]
    at_k_p = np.exp(np.interp(np.log(other["k_p"]), np.log(curve["k_p"]), np.log(curve["t_inflation_calibrated"])))
    above = int((other["t_inflation_measured"].to_numpy() > at_k_p).sum())
    assert above > len(other) / 2
    assert (metrics["fig5_points_above_dgb_curve"], metrics["fig5_points_other_types"]) == (above, len(other))
    # The other types' times are, on average, longer than the model's for them.
    assert metrics["t_inflation_subsonic_c_d"]["other_types"]["mean_log_ratio"] < 0


def test_fig6_force_rises_with_system_mass_ratio(run_dir):
    """The paper: "For small mass ratios, the system decelerates significantly during
    inflation, and the lower velocity results in a lower maximum force" (Fig. 6). Each
    curve rises over the range where the system decelerates (k_t up to 45, the lightest
    DGB flight) and the heavy-system force is several times the light-system one."""
    curves = pd.read_csv(run_dir / "compare" / "fig6_curve.csv")
    columns = [c for c in curves.columns if c.startswith("fx_max_")]
    assert len(columns) == 4
    low = curves[curves["k_t"] <= 45.0]
    for column in columns:
        assert np.all(np.diff(low[column].to_numpy()) > 0), column
        f = curves[column].to_numpy()
        k_t = curves["k_t"].to_numpy()
        assert np.interp(1e4, k_t, f) > 3.0 * np.interp(1.0, k_t, f)
    # A larger C_D (lower Mach number) gives a larger force at every k_t.
    subsonic, mach3 = curves["fx_max_m0"].to_numpy(), curves["fx_max_m3"].to_numpy()
    assert np.all(subsonic > mach3)


def test_mach_correction_improves_supersonic_dgb_forces(predictions):
    # The paper: "The effect of Mach number on inflation force is also predicted by the
    # inflation model"; with C_D(Mach) the supersonic DGB forces fit better than with the
    # subsonic C_D.
    rows = predictions[(predictions["parachute_type"] == "disk_gap_band") & (predictions["mach"] > 1.0)]
    rows = rows[rows["fx_max_measured"].notna()]
    assert len(rows) == 7
    rms = {c: math.sqrt(np.mean(rows[f"log_ratio_fx_max_{c}"] ** 2)) for c in ("subsonic_c_d", "mach_c_d")}
    assert rms["mach_c_d"] < rms["subsonic_c_d"]


def test_malformed_calibration_exits_2_and_writes_nothing(run_dir, tmp_path, capsys):
    out, metrics = tmp_path / "compare", tmp_path / "comparison.json"
    bad = tmp_path / "calibration.json"
    bad.write_text("{\"c_r_over_c_d\": 0.8")
    assert main(compare_args(run_dir, bad, out, metrics)) == 2
    assert "calibration.json" in capsys.readouterr().err
    assert not out.exists() and not metrics.exists()
    contract = json.loads((run_dir / "calibration.json").read_text())
    del contract["fits"]["subsonic"]["c_r_over_c_d"]
    bad.write_text(json.dumps(contract))
    assert main(compare_args(run_dir, bad, out, metrics)) == 2
    assert "fits.subsonic.c_r_over_c_d" in capsys.readouterr().err
    assert not out.exists() and not metrics.exists()


def test_bad_table_path_exits_2_and_writes_nothing(run_dir, tmp_path, capsys):
    out, metrics = tmp_path / "compare", tmp_path / "comparison.json"
    code = main(compare_args(run_dir, run_dir / "calibration.json", out, metrics, table=tmp_path / "none.parquet"))
    assert code == 2
    assert "none.parquet" in capsys.readouterr().err
    assert not out.exists() and not metrics.exists()


def test_data_domain_holds_each_types_ranges_by_role(run_dir, metrics):
    table = pd.read_parquet(run_dir / "table1.parquet")
    domain = metrics["data_domain"]
    assert domain["inputs"] == ["k_t", "k_p", "mach"]
    for kind, rows in table.groupby("parachute_type"):
        for role in ("calibrate", "validate", "covered"):
            mine = rows if role == "covered" else rows[rows["role"] == role]
            block = domain["types"][kind][role]
            assert block["n_rows"] == len(mine)
            k_t = mine["k_t"].to_numpy(float)
            assert block["k_t"]["includes_inf"] == bool(np.isposinf(k_t).any())
            finite = k_t[np.isfinite(k_t)]
            if finite.size:
                assert (block["k_t"]["min"], block["k_t"]["max"]) == (finite.min(), finite.max())
            mach = mine["mach"].dropna()
            if len(mach):
                assert (block["mach"]["min"], block["mach"]["max"]) == (mach.min(), mach.max())


def test_residuals_by_k_t_regime_split_the_types_rows(metrics, predictions):
    split = metrics["k_t_regimes"]["k_t_split"]
    dgb = predictions[predictions["parachute_type"] == "disk_gap_band"]
    r = dgb["log_ratio_fx_max_mach_c_d"].to_numpy(float)
    high = dgb["k_t"].to_numpy(float) >= split
    block = metrics["k_t_regimes"]["fx_max_mach_c_d"]["disk_gap_band"]
    for regime, mask in (("high_k_t", high), ("low_k_t", ~high)):
        values = r[mask & np.isfinite(r)]
        assert block[regime]["n"] == values.size
        assert block[regime]["mean_log_ratio"] == pytest.approx(values.mean(), rel=1e-12)
    assert block["high_k_t"]["n"] + block["low_k_t"]["n"] == metrics["fx_max_mach_c_d"]["disk_gap_band"]["n"]


@pytest.fixture(scope="module")
def model_form(run_dir) -> dict:
    return json.loads((run_dir / "model_form.json").read_text())


def test_each_type_is_predicted_with_its_own_fit_and_out_of_sample(run_dir, metrics, model_form):
    calibration = json.loads((run_dir / "calibration.json").read_text())
    # the disk-gap-band's own fit is the calibration's C_D(Mach) fit on the same rows
    assert calibration["by_type"]["disk_gap_band"]["c_r_over_c_d"] == pytest.approx(
        calibration["fits"]["mach_table"]["c_r_over_c_d"], rel=1e-9)
    ringsail = model_form["types"]["ringsail"]
    assert ringsail["c_r_over_c_d"]["basis"] == "own rows"
    assert ringsail["c_r_over_c_d"]["value"] < 0.9 * calibration["by_type"]["disk_gap_band"]["c_r_over_c_d"]
    # leave one out: the time residuals scatter more than in sample (each test's own pull gone)
    time = model_form["types"]["disk_gap_band"]["residuals"]["time"]
    assert time["loo"]["std_log_ratio"] > time["in_sample"]["std_log_ratio"]
    assert metrics["failures"]["n"] == sum(len(t["failures"]) for t in model_form["types"].values()) == 0


def test_the_reconstruction_of_the_anchor_test_is_the_paper_style_fit(run_dir, model_form):
    # row 8 (k_t = inf, Mach 0.04): its reconstructed C_R / C_D is the single-point root of
    # the calibrate stage (a different code path: pipeline.stats.fitting.fit_single_point)
    calibration = json.loads((run_dir / "calibration.json").read_text())
    per_test = {t["row"]: t for t in model_form["types"]["disk_gap_band"]["schemes"]["reconstruction"]["per_test"]}
    assert per_test[8]["rule"] == "time only"
    assert per_test[8]["c_r_over_c_d"] == pytest.approx(calibration["c_r_over_c_d"], rel=1e-6)


def test_too_few_force_tests_refuse_the_design_load_with_the_reason(model_form):
    for kind, block in model_form["types"].items():
        if block["n_force"] < model_form["min_force_tests"]:
            assert block["design_load_available"] is False
            assert block["reason"].startswith(f"insufficient test evidence for {kind}: ")
    assert model_form["types"]["hemisflo"]["design_load_available"] is False  # two force tests in Table 1


def test_the_excess_variant_is_the_reconstruction_on_the_excess_over_the_opening_limit(model_form):
    rec = model_form["types"]["disk_gap_band"]["schemes"]["reconstruction"]
    excess = rec["excess"]
    limit = excess["c_r_over_c_d_opening_limit"]
    timed = [t["c_r_over_c_d"] for t in rec["per_test"] if t["rule"] in ("both", "time only")]
    assert excess["location"][0] == pytest.approx(np.mean(np.log(np.array(timed) - limit)), rel=1e-12)
    assert rec["location"][0] == pytest.approx(np.mean(np.log(timed)), rel=1e-12)
    assert excess["location"][1] == rec["location"][1] and excess["p_below_opening_limit"] == 0.0
