"""The envelope stage against statistics recomputed independently from the results."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.cli import main
from pipeline.model import inflate_batch_history
from tests.fixtures_model_form import MODEL_FORM_FIXTURE
from tests.fixtures_params import params_text

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("envelope")
    params = out / "params.yaml"
    params.write_text(params_text(simulate={"chunk_size": 300, "band_points": 41, "band_points_normalized": 21,
                                            "band_bins": 400, "n_highest": 3, "n_random": 4, "history_points": 21}))
    assert main(["sample", "--experiment", str(ROOT / "experiments/default.yaml"), "--out", str(out),
                 "--n", "2048", "--calibration", str(out / "absent.json"),
                 "--model-form", str(MODEL_FORM_FIXTURE)]) == 0
    assert main(["simulate", "--out", str(out), "--params", str(params)]) == 0
    assert main(["envelope", "--out", str(out)]) == 0
    return out


def test_contract_keys_and_counts(run):
    env = json.loads((run / "envelope.json").read_text())
    force = env["peak_force_N"]
    for key in ("n", "n_failed", "p50", "p99", "p99_865", "tl_99_90"):
        assert key in force
    assert force["n"] + force["n_failed"] == env["n_cases"] == 2048
    assert sum(env["status_counts"].values()) == 2048
    # 2048 >= 1705 cases and none failed: counting failures or not, the same limit
    assert env["design_load_N"] == force["tl_99_865_90_failures_as_exceedances"] == force["tl_99_865_90"]
    assert env["design_load_inflated_only_N"] == force["tl_99_865_90"]
    assert env["design_load_statistic"] == "tl_99_865_90_failures_as_exceedances" and "design_load_reason" not in env
    assert env["uncertainty_scheme"] in ("residual_factor", "reconstruction")
    # the load carries the model-form factor: no mean or variance exists; ln(load) has them (df 9)
    assert "mean" not in force and "std" not in force and "tl_99_865_90_normal" not in force
    assert force["factor_df"] > 2 and force["mean_ln"] is not None and force["std_ln"] is not None
    assert "mean" in env["peak_force_model_N"]  # the model's own load keeps its moments
    for name in ("opening_load_factor", "payload_load_factor", "opening_load_factor_model"):
        assert env[name]["n"] == 2048 and env[name]["p50"] > 0
    assert env["design_load_convergence"]["n_cases"] == [512, 1024, 2048]


def test_percentiles_and_tolerance_limits_recomputed(run):
    env = json.loads((run / "envelope.json").read_text())
    results = pd.read_parquet(run / "results")
    ok = results.loc[results.status == "inflated", "peak_force_N"].to_numpy()
    force = env["peak_force_N"]
    for q in (50, 90, 99, 99.865):
        key = "p" + f"{q:g}".replace(".", "_")
        assert force[key] == pytest.approx(np.percentile(ok, q), rel=1e-12)
    assert force["mean_ln"] == pytest.approx(np.log(ok).mean(), rel=1e-12)
    # Wilks: the k-th smallest bounds content p with confidence P(Binom(n, p) < k)
    srt = np.sort(ok)
    n = ok.size
    for p, conf, key in ((0.99, 0.90, "tl_99_90"), (0.99865, 0.90, "tl_99_865_90")):
        k = next(k for k in range(1, n + 1) if stats.binom.cdf(k - 1, n, p) >= conf)
        assert force[key] == srt[k - 1]
    # The design load is that 99.865 %/90 % order statistic, and nothing else.
    k = next(k for k in range(1, n + 1) if stats.binom.cdf(k - 1, n, 0.99865) >= 0.90)
    assert env["design_load_N"] == srt[k - 1]
    lo, hi = force["p99_ci95"]
    assert lo <= force["p99"] <= hi


def test_bands_are_within_one_bin_of_the_exact_percentiles(run):
    bands = pd.read_parquet(run / "envelope.parquet")
    cases = pd.read_parquet(run / "cases.parquet")
    grid = np.linspace(0.0, 2.0, 21)  # continued mode: t / t_i to 1 + post_inflation
    inputs = cases[["k_t", "k_p", "k_c", "c_d", "c_r", "b_x", "b_r", "froude", "x0", "r0", "gamma0"]]
    _, hist = inflate_batch_history(inputs, grid, normalized=True, mode="continued")
    fx = hist[:, :, 6]
    band = bands[(bands.axis == "t_normalized") & (bands.quantity == "f_x")].reset_index(drop=True)
    assert np.allclose(band["x"], grid)
    width = band["bin_width"].iloc[0]
    for level in ("p5", "p50", "p95"):
        q = float(level[1:])
        exact = np.quantile(fx, q / 100, axis=0, method="inverted_cdf")
        assert np.all(np.abs(band[level].to_numpy() - exact) <= width * (1 + 1e-9)), level
    assert (band["count"] == len(cases)).all()


def test_failures_are_counted_not_hidden(run, tmp_path):
    out = tmp_path / "failing"
    out.mkdir()
    cases = pd.read_parquet(run / "cases.parquet").iloc[:400].copy()
    cases.loc[:19, "c_r"] = 0.3 * cases.loc[:19, "c_d"]  # 20 canopies that collapse
    from pipeline import io

    io.write_parquet(out / "cases.parquet", cases)
    (out / "experiment.json").write_text((run / "experiment.json").read_text())
    assert main(["simulate", "--out", str(out), "--params", str(run / "params.yaml")]) == 0
    assert main(["envelope", "--out", str(out)]) == 0
    env = json.loads((out / "envelope.json").read_text())
    assert env["status_counts"] == {"collapsed": 20, "inflated": 380}
    assert env["peak_force_N"]["n_failed"] == 20 and env["peak_force_N"]["n"] == 380
    assert env["peak_force_N"]["failure_fraction"] == pytest.approx(0.05)
    # 400 cases with 20 counted as exceedances: the 99 %/90 % rank falls on a failure
    assert env["peak_force_N"]["tl_99_90_failures_as_exceedances"] is None  # NaN, written as null
    # 400 cases are too few for the 99.865 %/90 % limit: no design load, and why.
    needed = next(n for n in range(1, 10_000) if stats.binom.sf(0, n, 1 - 0.99865) >= 0.90)
    assert 400 < needed
    assert env["design_load_N"] is None and env["design_load_inflated_only_N"] is None
    reason = env["design_load_reason"]
    assert "400 run (380 inflated)" in reason and f"at least {needed}" in reason
    assert env["peak_force_N"]["tl_99_90"] is not None  # the 99 %/90 % limit exists, and stands in for nothing


def test_bands_carry_their_units(run):
    from pipeline.io import parquet_field_units

    bands = pd.read_parquet(run / "envelope.parquet")
    assert {"axis", "quantity", "x", "count", "p1", "p99_865", "bin_width", "overflow"} <= set(bands.columns)
    for (axis, quantity), frame in bands.groupby(["axis", "quantity"]):
        assert set(frame["x_unit"]) == {"s" if axis == "time_s" else "1"}
        assert set(frame["value_unit"]) == {"N" if quantity in ("force_N", "force_factored_N") else "1"}
    assert {"force_N", "force_factored_N"} <= set(bands["quantity"])  # this run has a model form
    assert {"relative_accuracy", "underflow"} <= set(bands.columns)
    units = parquet_field_units(run / "envelope.parquet")
    assert units["x"] == {"unit_column": "x_unit"}
    assert all(units[c] == {"unit_column": "value_unit"} for c in bands.columns if c.startswith("p"))


def test_unfinished_simulation_is_refused(run, tmp_path, capsys):
    out = tmp_path / "unfinished"
    out.mkdir()
    assert main(["envelope", "--out", str(out)]) == 2
    assert "_manifest.json" in capsys.readouterr().err
    assert not (out / "envelope.json").exists()


def test_design_load_with_and_without_model_form(run):
    import numpy as np
    import pandas as pd

    def wilks(values: np.ndarray) -> float:  # the k-th smallest, P(Binom(n, 0.99865) <= k - 1) >= 0.9
        n = values.size
        k = next(k for k in range(1, n + 1) if stats.binom.cdf(k - 1, n, 0.99865) >= 0.90)
        return float(np.sort(values)[k - 1])

    env = json.loads((run / "envelope.json").read_text())
    results = pd.read_parquet(run / "results")
    cases = pd.read_parquet(run / "cases.parquet")
    ok = results["status"] == "inflated"
    assert np.allclose(results["peak_force_N"], results["peak_force_model_N"] * cases["model_form_force_factor"])
    assert env["model_form"]["applied"] and env["design_load_model_only_quantity"] == "peak_force_model_N"
    assert ok.all()  # no failure to count
    assert env["design_load_N"] == wilks(results["peak_force_N"].to_numpy())
    assert env["design_load_model_only_N"] == wilks(results["peak_force_model_N"].to_numpy())
    assert env["fraction_outside_data_range"] == pytest.approx(cases["outside_data_range"].mean())
    at = env["outside_data_range_at_design_load"]
    top = ok & (results["peak_force_N"] >= env["design_load_N"])
    assert at["n_cases"] == int(top.sum()) and at["n_flagged"] == int((top & cases["outside_data_range"]).sum())
    assert at["warning"] == (at["n_flagged"] > 0)


def test_a_quick_study_of_200_cases_runs_and_gives_no_design_load(run, tmp_path):
    out = tmp_path / "quick"
    assert main(["sample", "--experiment", str(ROOT / "experiments/default.yaml"), "--out", str(out),
                 "--n", "200", "--calibration", str(tmp_path / "absent.json"),
                 "--model-form", str(MODEL_FORM_FIXTURE)]) == 0
    assert main(["simulate", "--out", str(out), "--params", str(run / "params.yaml")]) == 0
    assert main(["envelope", "--out", str(out)]) == 0
    env = json.loads((out / "envelope.json").read_text())
    needed = next(n for n in range(1, 10_000) if stats.binom.sf(0, n, 1 - 0.99865) >= 0.90)
    assert env["n_cases"] == 200 < needed
    assert env["design_load_N"] is None and env["design_load_model_only_N"] is None
    assert "too few cases" in env["design_load_reason"] and f"at least {needed}" in env["design_load_reason"]
    # the statistics that exist are still given
    force = env["peak_force_N"]
    results = pd.read_parquet(out / "results")
    ok = results.loc[results.status == "inflated", "peak_force_N"].to_numpy()
    assert force["p50"] == pytest.approx(np.percentile(ok, 50), rel=1e-12)
    assert main(["report", "--out", str(out)]) == 0
    head = (out / "report.md").read_text().split("## Design load", 1)[1].strip().splitlines()[0]
    assert head.startswith("> **WARNING: no design load: too few cases")
