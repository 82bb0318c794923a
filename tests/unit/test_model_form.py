"""Model form of the cases from the per-type evidence (model_form.json): the reconstruction's
joint draws against their stated multivariate Student-t, the held coefficients, the
residual-factor scheme, the refusals, the coverage of the production path, and the
factors applied to the real simulation's results."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pipeline.errors import InputError
from pipeline.experiments.distributions import parse_distribution
from pipeline.experiments.model_form import (
    ModelFormSettings,
    factor_record,
    reconstructed_columns,
    reconstruction_distribution,
)
from pipeline.experiments.sampling import build_cases, case_tables, uniform_blocks
from pipeline.experiments.validation import validate_experiment
from pipeline.montecarlo.evaluate import simulate_cases
from pipeline.physics.model_form import apply_model_form
from pipeline.stats import percentile_ci_order_statistics

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "model_form.json"
Z = stats.norm.ppf(0.99865)


def _design(n: int, d: int, seed: int) -> np.ndarray:
    return np.concatenate(list(uniform_blocks("monte_carlo", n, d, seed)))


def _raw(kind: str = "disk_gap_band", **model_form) -> dict:
    return {"name": "mf", "parachute": {"type": kind, "d0_m": 12.19, "mass_kg": 14.1,
                                        "rp_over_d0": {"dist": "uniform", "low": 0.33, "high": 0.37}},
            "forebody": {"mass_kg": 104.1}, "deployment": {"altitude_m": 42700.0, "mach": 1.91},
            "coefficients": {"c_r_over_c_d": "calibration", "b_x": {"dist": "uniform", "low": 0.25, "high": 1.0},
                             "b_r": {"dist": "uniform", "low": 0.5, "high": 2.0}},
            "correlations": [["coefficients.b_x", "coefficients.b_r", 0.3]],
            "sampling": {"method": "monte_carlo", "n": 4096, "seed": 7}, "model_form": model_form}


def _experiment(raw: dict, path: Path = FIXTURE, calibration=None):
    return validate_experiment(raw, "mf.yaml", calibration, None, path)


def _fixture() -> dict:
    return json.loads(FIXTURE.read_text())


def test_p99_865_of_model_times_factor_is_analytic():
    # ln(model) ~ N(mu1, s1), ln(F) ~ N(mu2, s2): ln(model F) ~ N(mu1 + mu2, sqrt(s1^2 + s2^2)).
    mu1, s1, mu2, s2 = math.log(60e3), 0.12, 0.05, 0.30
    exact = math.exp(mu1 + mu2 + Z * math.hypot(s1, s2))
    model = parse_distribution({"dist": "lognormal", "median": math.exp(mu1), "sigma_log": s1}, "m")
    factor = parse_distribution({"dist": "lognormal", "median": math.exp(mu2), "sigma_log": s2}, "f")
    u = _design(200_000, 2, 11)
    load = apply_model_form(
        pd.DataFrame({"peak_force_N": model.ppf(u[:, 0]), "inflation_time_s": np.ones(len(u))}),
        pd.DataFrame({"model_form_force_factor": factor.ppf(u[:, 1])}))
    lo, hi = percentile_ci_order_statistics(load["peak_force_N"].to_numpy(), 99.865, 0.95)
    assert lo <= exact <= hi
    lo_m, hi_m = percentile_ci_order_statistics(load["peak_force_model_N"].to_numpy(), 99.865, 0.95)
    assert lo_m <= math.exp(mu1 + Z * s1) <= hi_m


def test_reconstruction_draws_follow_the_stated_multivariate_student_t():
    experiment = _experiment(_raw())
    cases = build_cases(experiment, n=40_000)
    block = _fixture()["types"]["disk_gap_band"]["schemes"]["reconstruction"]
    m, s, df = np.asarray(block["location"]), np.asarray(block["scale"]), block["df"]
    x = np.column_stack([np.log(cases["c_r_over_c_d"]), np.log(cases["model_form_force_factor"])])
    # every linear combination a.x of a multivariate t is t_df(a.m, sqrt(a S a)) (scipy's t, not the code's)
    for a in ([1.0, 0.0], [0.0, 1.0], [1.0, -2.0]):
        a = np.asarray(a)
        law = stats.t(df, loc=a @ m, scale=math.sqrt(a @ s @ a))
        assert stats.kstest(x @ a, law.cdf).pvalue > 1e-3
    # and the pair is correlated as the scale says (df > 2: the covariance is df / (df - 2) S)
    rho = s[0, 1] / math.sqrt(s[0, 0] * s[1, 1])
    assert np.corrcoef(x.T)[0, 1] == pytest.approx(rho, abs=0.03)
    # the force factor goes where the force factor goes; the time has none; c_r = (C_R/C_D) C_D
    assert (cases["model_form_time_factor"] == 1.0).all()
    assert np.allclose(cases["c_r"], cases["c_r_over_c_d"] * cases["c_d"])


def test_reconstruction_holds_the_coefficients_and_says_so():
    experiment = _experiment(_raw())
    settings = _fixture()["types"]["disk_gap_band"]["schemes"]["reconstruction"]["held"]
    held = {k: settings[k] for k in ("c_d_factor", "b_x", "b_r", "r0", "rp_over_d0")}
    cases = build_cases(experiment, n=256)
    for column, name in (("b_x", "b_x"), ("b_r", "b_r"), ("r0", "r0"), ("c_d_factor", "c_d_factor"),
                         ("rp_over_d0", "rp_over_d0")):
        assert (cases[column] == held[name]).all(), column
    record = experiment.model_form
    assert record["applied"] and record["scheme"] == "reconstruction" and record["design_load_available"]
    assert record["design_load_reason"] is None and record["df"] == 19 and record["held"] == held
    assert record["reconstruction_settings"] == settings
    assert set(record["held_inputs_replaced"]) == {"coefficients.b_x", "coefficients.b_r", "parachute.rp_over_d0"}
    assert any("not used" in note and "coefficients.b_x" in note for note in experiment.notes)
    # the correlation of two held inputs is dropped, with a note
    assert experiment.correlations == () and any("correlations dropped" in n for n in experiment.notes)
    # no calibration is read: C_R / C_D is drawn
    assert experiment.calibration["used"] is False
    assert experiment.to_dict()["coefficients"]["c_r_over_c_d"] == {"drawn_from": "model_form reconstruction"}


def test_reconstruction_draws_do_not_depend_on_n_nor_threads():
    experiment = _experiment(_raw()).with_sampling(n=70_000)
    first = build_cases(experiment.with_sampling(n=1000))
    whole = build_cases(experiment)
    columns = ["c_r_over_c_d", "model_form_force_factor", "model_form_chi2_weight"]
    pd.testing.assert_frame_equal(whole[columns].iloc[:1000], first[columns])
    one = pd.concat([t.to_pandas() for t in case_tables(experiment, threads=1)], ignore_index=True)
    two = pd.concat([t.to_pandas() for t in case_tables(experiment, threads=2)], ignore_index=True)
    pd.testing.assert_frame_equal(one[columns], two[columns])


def test_chi2_weight_is_chi2_over_df():
    cases = build_cases(_experiment(_raw()), n=20_000)
    law = stats.chi2(19, scale=1 / 19)  # w = chi2(df) / df
    assert stats.kstest(cases["model_form_chi2_weight"], law.cdf).pvalue > 1e-3


def test_residual_factor_takes_the_files_factors_and_the_types_own_ratio():
    experiment = _experiment(_raw(scheme="residual_factor"))
    block = _fixture()["types"]["disk_gap_band"]
    force = block["schemes"]["residual_factor"]["force"]
    dist = experiment.inputs["model_form.force_factor"]
    assert dist.kind == "log_student_t" and dist.params["df"] == force["df"]
    assert dist.median() == pytest.approx(math.exp(-force["bias_log"]), rel=1e-12)
    assert dist.params["sigma_log"] == force["sigma_log"]
    # C_R / C_D: the type's own fit, a normal whose 95 % interval is the file's
    ratio = experiment.inputs["coefficients.c_r_over_c_d"]
    lo, hi = block["c_r_over_c_d"]["ci95"]
    assert ratio.kind == "truncated_normal" and ratio.params["mu"] == block["c_r_over_c_d"]["value"]
    assert ratio.params["sigma"] * 2 * stats.norm.ppf(0.975) == pytest.approx(hi - lo, rel=1e-12)
    assert experiment.calibration["source"] == "model_form"
    # the coefficient dispersions stay the experiment's, and so does their correlation
    assert experiment.inputs["coefficients.b_x"].kind == "uniform" and len(experiment.correlations) == 1
    record = experiment.model_form
    assert record["scheme"] == "residual_factor" and record["applied"] and record["df"] == force["df"]


@pytest.mark.parametrize("mean, credit, median", [
    (+0.3, False, 1.0),            # the file's bias (over-prediction not credited)
    (+0.3, True, math.exp(-0.3)),  # credited: the out-of-sample mean
    (-0.2, True, math.exp(0.2)),
])
def test_credit_favourable_bias_takes_the_out_of_sample_mean(mean, credit, median):
    evidence = {"residuals": {"force": {"loo": {"mean_log_ratio": mean, "std_log_ratio": 0.2}}},
                "schemes": {"residual_factor": {"force": {"bias_log": min(mean, 0.0), "sigma_log": 0.2, "df": 9}}}}
    settings = ModelFormSettings("disk_gap_band", "residual_factor", credit)
    dist, record = factor_record("force", settings, evidence, "mf.json")
    assert dist.median() == pytest.approx(median, rel=1e-12) and record["favourable_bias_credited"] is credit


def test_a_type_without_enough_evidence_gets_no_factor(tmp_path):
    raw = _raw("hemisflo")
    for scheme in ("reconstruction", "residual_factor"):
        raw["model_form"] = {"scheme": scheme}
        experiment = _experiment(raw)
        cases = build_cases(experiment, n=64)
        assert (cases["model_form_force_factor"] == 1.0).all() and (cases["model_form_time_factor"] == 1.0).all()
        record = experiment.model_form
        assert record["applied"] is False and record["design_load_available"] is False
        assert record["design_load_reason"].startswith("insufficient test evidence for hemisflo")
        # the model alone, at the type's own C_R / C_D (pooled in the fixture) and the experiment's dispersions
        assert experiment.inputs["coefficients.c_r_over_c_d"].params["mu"] == 0.80
        assert experiment.inputs["coefficients.b_x"].kind == "uniform"


def test_a_type_without_time_tests_gets_no_time_factor_under_the_residual_factor():
    experiment = _experiment(_raw("extended_skirt", scheme="residual_factor"))
    assert experiment.inputs["model_form.time_factor"] == 1.0
    assert "no finite residual of extended_skirt" in experiment.model_form["factors"]["time"]["reason"]
    assert experiment.inputs["model_form.force_factor"].kind == "log_student_t"


def test_refusals_name_the_file_and_what_is_missing(tmp_path):
    document = _fixture()
    del document["types"]["ringsail"]
    (tmp_path / "absent_type.json").write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"no test evidence for ringsail in .*absent_type\.json"):
        _experiment(_raw("ringsail"), tmp_path / "absent_type.json")
    with pytest.raises(InputError, match=r"absent\.json: not found \(written by the compare stage"):
        _experiment(_raw(), tmp_path / "absent.json")
    with pytest.raises(InputError, match=r"mf\.yaml: model_form\.scheme: expected one of reconstruction, "):
        _experiment(_raw(scheme="bayesian"))
    with pytest.raises(InputError, match=r"mf\.yaml: model_form\.k_t_regime: unknown field"):
        _experiment(_raw(k_t_regime="all"))
    with pytest.raises(InputError, match=r"model_form\.credit_favourable_bias: applies to the residual_factor"):
        _experiment(_raw(credit_favourable_bias=True))
    broken = _fixture()
    broken["types"]["disk_gap_band"]["schemes"]["reconstruction"]["scale"] = [[0.01, 0.02], [0.02, 0.01]]
    (tmp_path / "broken.json").write_text(json.dumps(broken))
    with pytest.raises(InputError, match=r"broken\.json: types\.disk_gap_band\.schemes\.reconstruction\.scale: "
                                         r"the scale matrix is not positive definite"):
        _experiment(_raw(), tmp_path / "broken.json")
    other = _fixture()
    other["types"]["disk_gap_band"]["c_r_over_c_d"]["c_d_rule"] = "subsonic"
    (tmp_path / "other_rule.json").write_text(json.dumps(other))
    with pytest.raises(InputError, match=r"c_r_over_c_d\.c_d_rule: 'subsonic', but the experiment applies"):
        _experiment(_raw(scheme="residual_factor"), tmp_path / "other_rule.json")


def _coverage_misses(n_tests: int, trials: int, seed: int, law: str = "production") -> int:
    """Synthetic residual sets of n tests from N(mu, sd): each makes its type's evidence
    (the textbook predictive summary: bias the mean, scale s sqrt(1 + 1/n), df n - 1), the
    factor is built by the production function, and a new test is a miss when its
    test / model ratio exp(-r_new) lies above the factor's P99.865."""
    rng = np.random.default_rng(seed)
    mu, sd = 0.2, 0.3
    settings = ModelFormSettings("disk_gap_band", "residual_factor")
    misses = 0
    for _ in range(trials):
        r = rng.normal(mu, sd, n_tests)
        scale = float(r.std(ddof=1)) * math.sqrt(1 + 1 / n_tests)
        evidence = {"schemes": {"residual_factor": {"force": {
            "bias_log": float(r.mean()), "sigma_log": scale, "df": n_tests - 1, "n": n_tests}}}}
        dist, _ = factor_record("force", settings, evidence, "synthetic.json")
        if law == "lognormal":  # a wrong law: the same median and scale, no Student-t
            dist = parse_distribution({"dist": "lognormal", "median": dist.median(), "sigma_log": scale}, "wrong")
        p99865 = float(dist.ppf(np.array([0.99865]))[0])
        misses += math.exp(-rng.normal(mu, sd)) > p99865
    return misses


@pytest.mark.slow
@pytest.mark.parametrize("n_tests", [3, 10])
def test_the_production_factor_covers_a_new_test_at_99_865_percent(n_tests):
    trials = 20_000
    misses = _coverage_misses(n_tests, trials, seed=n_tests)
    # two-sided binomial acceptance region at 1e-4 around the 0.135 % the P99.865 leaves out
    lo, hi = stats.binom.interval(1 - 1e-4, trials, 0.00135)
    assert lo <= misses <= hi, (misses, lo, hi)
    if n_tests == 3:  # the same check refuses a factor without the Student-t's few-test tail
        assert _coverage_misses(n_tests, 4_000, seed=99, law="lognormal") > stats.binom.ppf(1 - 1e-4, 4_000, 0.00135)


def _reconstruction_misses(n_tests: int, trials: int, seed: int) -> int:
    """Synthetic reconstructions of n tests, (ln C_R/C_D, ln force factor) from a known
    bivariate normal: each makes its type's evidence (location the means, scale the sample
    covariance times (1 + 1/n), df n - 1), read by the production parser, and the force
    factor's P99.865 is the production transform (:func:`reconstructed_columns`, as
    sample draws it) at the scores that give the marginal's quantile: z = t (L_21, L_22) /
    sqrt(S_22), w = 1, t scipy's Student-t quantile. A new test is a miss above it."""
    rng = np.random.default_rng(seed)
    mean, cov = np.array([math.log(0.8), 0.1]), np.array([[0.01, -0.009], [-0.009, 0.09]])
    t = stats.t.ppf(0.99865, n_tests - 1)
    draws = rng.standard_normal((trials, n_tests + 1, 2)) @ np.linalg.cholesky(cov).T + mean  # n tests, 1 new
    misses = 0
    for trial in draws:
        x = trial[:n_tests]
        evidence = {"schemes": {"reconstruction": {
            "variables": ["ln_c_r_over_c_d", "ln_force_factor"], "location": x.mean(axis=0).tolist(),
            "scale": (np.cov(x.T, ddof=1) * (1 + 1 / n_tests)).tolist(), "df": n_tests - 1,
            "held": {"c_d_factor": 1.0, "b_x": 0.5, "b_r": 1.0, "r0": 0.25, "rp_over_d0": 0.35}}}}
        dist, _, _ = reconstruction_distribution(evidence, "synthetic.json", "disk_gap_band")
        lower = dist.cholesky
        z = t * lower[1] / math.sqrt(dist.scale[1][1])
        record = {"applied": True, "scheme": "reconstruction", "distribution": dist.to_dict()}
        columns = reconstructed_columns(record, {"model_form_c_r_score": z[:1], "model_form_force_score": z[1:],
                                                 "model_form_chi2_weight": np.ones(1)})
        misses += math.exp(trial[n_tests, 1]) > columns["model_form_force_factor"][0]
    return misses


@pytest.mark.slow
@pytest.mark.parametrize("n_tests", [4, 10])
def test_the_reconstructed_force_factor_covers_a_new_test_at_99_865_percent(n_tests):
    trials = 12_000
    misses = _reconstruction_misses(n_tests, trials, seed=100 + n_tests)
    lo, hi = stats.binom.interval(1 - 1e-4, trials, 0.00135)
    assert lo <= misses <= hi, (misses, lo, hi)


def test_apply_model_form_on_the_real_simulation():
    cases = pd.DataFrame({
        "case_id": [0, 1], "k_t": [134.0, np.inf], "k_p": [16.0, 16.0], "k_c": [8.0, 8.0],
        "c_d": [0.6, 0.6], "c_r": [0.48, 0.48], "rp_m": [4.27, 4.27], "velocity_m_s": [570.0, 570.0],
        "dynamic_pressure_Pa": [440.0, 440.0], "sp_m2": [57.2, 57.2],
        "model_form_force_factor": [1.5, 0.8], "model_form_time_factor": [0.9, 1.1],
    })
    base = simulate_cases(cases.drop(columns=["model_form_force_factor", "model_form_time_factor"]))
    out = simulate_cases(cases)  # applies the factors
    again = apply_model_form(out, cases)  # once: a second application does not compound
    assert np.allclose(again["peak_force_N"], out["peak_force_N"])
    assert np.allclose(out["peak_force_model_N"], base["peak_force_N"])
    assert np.allclose(out["peak_force_N"], base["peak_force_N"] * [1.5, 0.8])
    assert np.allclose(out["inflation_time_s"], base["inflation_time_s"] * [0.9, 1.1])
    assert np.allclose(out["model_form_factor"], [1.5, 0.8])
    # without the factor columns the loads are the model's
    assert np.allclose(apply_model_form(base, cases[["case_id"]])["peak_force_N"], base["peak_force_N"])

