"""Every refusal of an experiment file, with a one-line message naming file and field."""

from __future__ import annotations

import copy
import json
import math

import pytest
import yaml
from scipy import stats

from pipeline.errors import InputError
from pipeline.experiments import Distribution, load_experiment, validate_experiment
from pipeline.experiments.validation import check_case_count
from pipeline.model import PAPER_C_R_OVER_C_D
from tests.fixtures_calibration import calibration_contract
from tests.fixtures_model_form import MODEL_FORM_FIXTURE
from tests.fixtures_params import ROOT

COMPARISON = ROOT / "metrics" / "comparison.json"

BASE = {
    "name": "base",
    "parachute": {"type": "disk_gap_band", "d0_m": 12.19, "mass_kg": 14.1},
    "forebody": {"mass_kg": 104.1},
    "deployment": {
        "altitude_m": {"dist": "truncated_normal", "mean": 42700.0, "std": 1000.0, "low": 39700.0, "high": 45700.0},
        "mach": 1.91,
    },
    "coefficients": {
        "c_r_over_c_d": 0.77,
        "b_x": {"dist": "uniform", "low": 0.25, "high": 1.0},
        "b_r": {"dist": "uniform", "low": 0.5, "high": 2.0},
    },
    "sampling": {"method": "sobol", "n": 64, "seed": 1},
}


def _write(tmp_path, data, name="exp.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def _load(tmp_path, data, calibration=None):
    # the test data's ranges of the shipped compare stage: a file given, as the stages give it
    return load_experiment(_write(tmp_path, data), calibration_path=calibration or tmp_path / "none.json",
                           comparison_path=COMPARISON)


def _with(path: str, value):
    data = copy.deepcopy(BASE)
    node = data
    *head, last = path.split(".")
    for part in head:
        node = node.setdefault(part, {})
    if value is _DELETE:
        del node[last]
    else:
        node[last] = value
    return data


_DELETE = object()


def test_base_is_valid(tmp_path):
    exp = _load(tmp_path, BASE)
    assert exp.kind == "dimensional"
    assert exp.dispersed == ["deployment.altitude_m", "coefficients.b_x", "coefficients.b_r"]
    # Defaults filled in: the paper's values.
    assert exp.inputs["parachute.line_length_m"] == 12.19  # L_s = D_0
    assert exp.inputs["parachute.rp_over_d0"] == 0.35
    assert exp.inputs["parachute.canopy_mass_fraction"] == 0.5
    assert exp.inputs["coefficients.r0"] == 0.25
    assert exp.numerics == {"rtol": 1e-8, "atol": 1e-10, "t_max": 1e4}


REFUSALS = [
    # (path, value, field named in the message, words in the message)
    ("parachute.diamter_m", 12.0, "parachute.diamter_m", "unknown field"),
    ("sampler", {"n": 3}, "sampler", "unknown field"),
    ("deployment.altitude_m", {"dist": "gaussian", "mean": 1.0, "std": 1.0}, "deployment.altitude_m.dist",
     "unknown distribution"),
    ("deployment.altitude_m", {"dist": "uniform", "low": 1.0, "hi": 2.0}, "deployment.altitude_m.hi",
     "unknown field"),
    ("deployment.altitude_m", {"dist": "uniform", "low": 1.0}, "deployment.altitude_m.high", "missing required"),
    ("parachute.d0_m", _DELETE, "parachute.d0_m", "missing required field"),
    ("parachute.type", _DELETE, "parachute.type", "missing required field"),
    ("name", _DELETE, "name", "missing required field"),
    ("parachute.mass_kg", -1.0, "parachute.mass_kg", "must be > 0"),
    ("forebody.mass_kg", -5.0, "forebody.mass_kg", "must be >= 0"),
    ("parachute.d0_m", -12.19, "parachute.d0_m", "must be > 0"),
    ("parachute.d0_m", "twelve", "parachute.d0_m", "expected a number"),
    ("coefficients.b_x", {"dist": "uniform", "low": 1.0, "high": 0.5}, "coefficients.b_x.low", "not below"),
    ("coefficients.b_x", {"dist": "truncated_normal", "mean": 0.5, "std": 0.2, "low": 0.9, "high": 0.4},
     "coefficients.b_x.low", "not below"),
    ("coefficients.b_x", {"dist": "triangular", "low": 0.2, "mode": 1.5, "high": 1.0}, "coefficients.b_x.mode",
     "outside"),
    ("deployment.mach", {"dist": "normal", "mean": 1.9, "std": 0.0}, "deployment.mach.std", "std must be > 0"),
    ("deployment.mach", {"dist": "truncated_normal", "mean": 1.9, "std": -0.1, "low": 1.0},
     "deployment.mach.std", "std must be > 0"),
    ("coefficients.r0", 1.2, "coefficients.r0", "in (0, 1)"),
    ("coefficients.r0", 0.0, "coefficients.r0", "in (0, 1)"),
    ("coefficients.r0", {"dist": "uniform", "low": 0.1, "high": 1.2}, "coefficients.r0", "outside the valid range"),
    ("parachute.type", "cross", "parachute.type", "unknown parachute type"),
    ("deployment.velocity_m_s", 600.0, "deployment.mach", "not both"),
    ("deployment.mach", _DELETE, "deployment.mach", "exactly one of deployment.mach and deployment.velocity_m_s"),
    ("deployment.density_factor", {"dist": "discrete", "values": [0.9, 1.0, 1.1], "weights": [0.3, 0.3, 0.3]},
     "deployment.density_factor.weights", "sum to 0.9"),
    ("deployment.density_factor", {"dist": "discrete", "values": [0.9, 1.1], "weights": [0.5]},
     "deployment.density_factor.weights", "1 weights for 2 values"),
    ("sampling.n", 0, "sampling.n", "integer >= 1"),
    ("sampling.n", 2.5, "sampling.n", "expected an integer"),
    ("sampling.seed", -1, "sampling.seed", "integer >= 0"),
    ("sampling.method", "quasi_random", "sampling.method", "unknown sampling method"),
    # A support that leaves the valid range is refused unless truncated.
    ("parachute.mass_kg", {"dist": "normal", "mean": 14.1, "std": 1.0}, "parachute.mass_kg",
     "outside the valid range"),
    ("deployment.altitude_m", {"dist": "normal", "mean": 42700.0, "std": 1000.0}, "deployment.altitude_m",
     "outside the valid range"),
    ("deployment.altitude_m", 90000.0, "deployment.altitude_m", "in [-5000, 86000]"),
    ("parachute.rp_over_d0", {"dist": "discrete", "values": [0.3, 0.6]}, "parachute.rp_over_d0",
     "outside the valid range"),
    ("numerics.rtol", {"dist": "uniform", "low": 1e-9, "high": 1e-8}, "numerics.rtol", "cannot be dispersed"),
    ("coefficients.c_r_over_c_d", "from_table", "coefficients.c_r_over_c_d", "expected a number"),
    ("dimensionless", {"k_t": 100.0, "k_p": 1.0, "c_d": 1.1}, "parachute", "dimensionless"),
]


@pytest.mark.parametrize("path, value, named, words", REFUSALS, ids=[f"{r[0]}:{r[3]}" for r in REFUSALS])
def test_refusals(tmp_path, path, value, named, words):
    with pytest.raises(InputError) as info:
        _load(tmp_path, _with(path, value))
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(tmp_path / "exp.yaml") + ": ")
    assert named in message
    assert words in message


CORRELATION_REFUSALS = [
    ([["deployment.altitude_m", "coefficients.b_x", 0.9], ["deployment.altitude_m", "coefficients.b_r", 0.9],
      ["coefficients.b_x", "coefficients.b_r", -0.9]], "correlations", "not positive definite"),
    ([["deployment.altitude_m", "coefficients.b_x", 1.0]], "correlations", "not positive definite"),
    ([["deployment.altitude_m", "deployment.mach", 0.5]], "correlations[0]: deployment.mach", "not dispersed"),
    ([["deployment.altitude", "coefficients.b_x", 0.5]], "correlations[0]: deployment.altitude", "unknown field"),
    ([["coefficients.b_x", "coefficients.b_x", 0.5]], "correlations[0]", "itself"),
    ([["coefficients.b_x", "coefficients.b_r", 1.5]], "correlations[0]", "[-1, 1]"),
    ([["coefficients.b_x", "coefficients.b_r", 0.2], ["coefficients.b_r", "coefficients.b_x", 0.3]],
     "correlations[1]", "given twice"),
    ([["coefficients.b_x", "coefficients.b_r"]], "correlations[0]", "expected [name_a, name_b, rho]"),
]


@pytest.mark.parametrize("correlations, named, words", CORRELATION_REFUSALS)
def test_correlation_refusals(tmp_path, correlations, named, words):
    data = copy.deepcopy(BASE)
    data["correlations"] = correlations
    with pytest.raises(InputError) as info:
        _load(tmp_path, data)
    message = str(info.value)
    assert message.startswith(str(tmp_path / "exp.yaml") + ": ")
    assert named in message and words in message


def test_truncated_and_positive_kinds_are_accepted(tmp_path):
    data = _with("parachute.mass_kg", {"dist": "truncated_normal", "mean": 14.1, "std": 1.0, "low": 0.0,
                                          "high": 30.0})  # a mass needs both ends: pipeline/physics/limits.py
    data["deployment"]["density_factor"] = {"dist": "lognormal", "median": 1.0, "sigma_log": 0.05}
    data["coefficients"]["r0"] = {"dist": "uniform", "low": 0.0, "high": 0.5}  # touches the open bound 0
    exp = _load(tmp_path, data)
    assert isinstance(exp.inputs["parachute.mass_kg"], Distribution)


def test_yaml_problems(tmp_path):
    with pytest.raises(InputError, match=r"exp\.yaml: not valid YAML: .*\(line \d+, column \d+\)"):
        _load(tmp_path, "name: x\nparachute: [1, 2\n")
    with pytest.raises(InputError, match="duplicate key 'mass_kg'"):
        _load(tmp_path, "name: x\nforebody:\n  mass_kg: 1\n  mass_kg: 2\n")
    with pytest.raises(InputError, match="empty"):
        _load(tmp_path, "")
    # 1e-8 (no decimal point) is a number, not YAML 1.1 text.
    text = yaml.safe_dump(BASE) + "numerics:\n  rtol: 1e-9\n  t_max: 2e3\n"
    exp = _load(tmp_path, text)
    assert exp.numerics["rtol"] == 1e-9 and exp.numerics["t_max"] == 2000.0


def test_dimensionless_rules(tmp_path):
    base = {"name": "d", "dimensionless": {"k_t": ".inf", "k_p": 1.0, "c_d": 1.1, "c_r_over_c_d": 0.77}}
    text = "name: d\ndimensionless:\n  k_t: .inf\n  k_p: 1.0\n  c_d: 1.1\n  c_r_over_c_d: 0.77\n"
    exp = _load(tmp_path, text)
    assert exp.inputs["dimensionless.k_t"] == math.inf
    assert exp.inputs["dimensionless.froude"] == 100.0  # the paper's Fr
    assert exp.inputs["dimensionless.x0"] == pytest.approx(1.5 / 0.35)
    assert exp.to_dict()["dimensionless"]["k_t"] == "inf"
    cases = [
        ({"mach": 0.1}, "dimensionless.c_d", "not both"),
        ({"c_d": _DELETE}, "dimensionless.c_d", "exactly one of c_d and mach"),
        ({"c_d": _DELETE, "mach": 0.1}, "dimensionless.parachute_type", "missing required field"),
        ({"c_d_factor": 1.1}, "dimensionless.c_d_factor", "C_D table only"),
        ({"c_r": 0.8}, "dimensionless.c_r", "not both"),
        ({"k_c": 0.5, "canopy_mass_fraction": 0.5}, "dimensionless.k_c", "not both"),
        ({"x0": 2.0}, "dimensionless.x0", "> 2.5708"),
        ({"k_t": {"dist": "normal", "mean": 100.0, "std": 10.0}}, "dimensionless.k_t", "outside the valid range"),
        ({"gamma0": 2.0}, "dimensionless.gamma0", "in [-1.5708, 1.5708]"),
        ({"k_p": "inf"}, "dimensionless.k_p", "expected a number"),
    ]
    for changes, named, words in cases:
        data = copy.deepcopy(base)
        data["dimensionless"]["k_t"] = 1000.0
        for key, value in changes.items():
            if value is _DELETE:
                del data["dimensionless"][key]
            else:
                data["dimensionless"][key] = value
        with pytest.raises(InputError) as info:
            _load(tmp_path, data)
        assert named in str(info.value) and words in str(info.value), (changes, str(info.value))


def test_with_sampling_checks_overrides(tmp_path):
    exp = _load(tmp_path, BASE)
    assert exp.with_sampling(n=10, seed=3).n == 10
    with pytest.raises(InputError, match=r"exp\.yaml: sampling\.n \(--n\): must be an integer >= 1"):
        exp.with_sampling(n=0)
    with pytest.raises(InputError, match=r"sampling\.seed \(--seed\)"):
        exp.with_sampling(seed=-2)


# --------------------------------------------------------------------------- calibration


def test_calibration_file_disperses_the_lsq_value(tmp_path):
    # A dimensional experiment applies C_D(Mach) of the table: the fit under that rule.
    data = _with("coefficients.c_r_over_c_d", "calibration")
    calibration = tmp_path / "calibration.json"
    calibration.write_text(json.dumps(calibration_contract(
        c_r_over_c_d=0.8, c_r_over_c_d_ci95=[0.7, 0.9], c_r_over_c_d_lsq=0.75, c_r_over_c_d_lsq_ci95=[0.72, 0.8],
        mach_table={"c_r_over_c_d": 0.82, "c_r_over_c_d_ci95": [0.78, 0.86]})))
    exp = _load(tmp_path, data, calibration)
    dist = exp.inputs["coefficients.c_r_over_c_d"]
    assert isinstance(dist, Distribution)
    # A normal whose 95 % interval is the calibration's.
    std = (0.86 - 0.78) / (2 * stats.norm.ppf(0.975))
    assert dist.params["mean"] == 0.82 and dist.params["std"] == pytest.approx(std)
    assert dist.ppf([0.025])[0] == pytest.approx(0.78, abs=1e-9)
    assert exp.calibration["found"] is True and exp.calibration["value"] == 0.82
    assert exp.calibration["c_d_rule"] == "mach_table" and exp.calibration["key"] == "fits.mach_table.c_r_over_c_d"
    assert "coefficients.c_r_over_c_d" in exp.dispersed


def test_a_dimensionless_given_c_d_takes_the_subsonic_fit(tmp_path):
    # One C_D for every case is the subsonic rule; C_D from the table at a Mach number is
    # the Mach rule.
    calibration = tmp_path / "calibration.json"
    calibration.write_text(json.dumps(calibration_contract(
        c_r_over_c_d_lsq=0.75, c_r_over_c_d_lsq_ci95=[0.72, 0.8],
        mach_table={"c_r_over_c_d": 0.82, "c_r_over_c_d_ci95": [0.78, 0.86]})))
    given = validate_experiment({"name": "d", "dimensionless": {"k_t": 100.0, "k_p": 1.0, "c_d": 1.1}},
                                "d.yaml", calibration)
    assert given.calibration["c_d_rule"] == "subsonic" and given.calibration["value"] == 0.75
    table = validate_experiment({"name": "d", "dimensionless": {
        "k_t": 100.0, "k_p": 1.0, "parachute_type": "disk_gap_band", "mach": 1.5}}, "d.yaml", calibration)
    assert table.calibration["c_d_rule"] == "mach_table" and table.calibration["value"] == 0.82


def test_a_calibration_without_the_experiments_rule_is_refused(tmp_path):
    data = _with("coefficients.c_r_over_c_d", "calibration")
    bad = tmp_path / "calibration.json"
    contract = calibration_contract()
    del contract["fits"]["mach_table"]
    bad.write_text(json.dumps(contract))
    with pytest.raises(InputError) as info:
        _load(tmp_path, data, bad)
    message = str(info.value)
    assert str(bad) in message and "fits.mach_table" in message and "\n" not in message
    # A fit that claims another rule than its key: refused on reading.
    contract = calibration_contract(mach_table={"c_d_rule": "subsonic"})
    bad.write_text(json.dumps(contract))
    with pytest.raises(InputError, match=r"calibration\.json: fits\.mach_table\.c_d_rule: .*claims the rule 'subsonic'"):
        _load(tmp_path, data, bad)


def test_a_missing_calibration_is_refused_naming_the_file_and_its_stage(tmp_path):
    data = _with("coefficients.c_r_over_c_d", _DELETE)  # the default is 'calibration'
    with pytest.raises(InputError, match=r"none\.json: not found \(written by the calibrate stage; needed for "
                                         r".*coefficients\.c_r_over_c_d: calibration"):
        _load(tmp_path, data)
    with pytest.raises(InputError, match=r"no file given \(the one written by the calibrate stage"):
        load_experiment(_write(tmp_path, data), calibration_path=None)


def test_the_papers_ratio_is_taken_by_name_with_its_c_d_rule(tmp_path, caplog):
    data = _with("coefficients.c_r_over_c_d", "paper")
    data["correlations"] = [["coefficients.c_r_over_c_d", "coefficients.b_x", 0.3]]
    with pytest.raises(InputError, match=r"correlations\[0\]: coefficients\.c_r_over_c_d.*is not dispersed"):
        _load(tmp_path, data)
    del data["correlations"]
    with caplog.at_level("WARNING", logger="pipeline.experiments"):
        exp = _load(tmp_path, data)  # no calibration file needed
    assert exp.inputs["coefficients.c_r_over_c_d"] == PAPER_C_R_OVER_C_D == 0.77
    assert exp.calibration["source"] == "paper" and exp.calibration["c_d_rule"] == "subsonic"
    # the experiment applies C_D(Mach): the paper's ratio belongs to the subsonic C_D, said in a note
    assert any("fitted under the subsonic C_D" in note and "mach_table" in note for note in exp.notes)
    assert "fitted under the subsonic C_D" in caplog.text


def test_a_calibration_of_another_type_is_refused(tmp_path):
    data = _with("coefficients.c_r_over_c_d", "calibration")
    data["parachute"]["type"] = "ringsail"
    other = tmp_path / "calibration.json"
    other.write_text(json.dumps(calibration_contract()))
    with pytest.raises(InputError, match=r"calibration\.json: parachute_type: fits disk_gap_band, not the "
                                         r"experiment's ringsail"):
        _load(tmp_path, data, other)


def test_calibration_file_problems(tmp_path):
    data = _with("coefficients.c_r_over_c_d", "calibration")
    bad = tmp_path / "calibration.json"
    contract = calibration_contract()
    del contract["fits"]["subsonic"]["c_r_over_c_d"]
    bad.write_text(json.dumps(contract))
    with pytest.raises(InputError, match=r"calibration\.json: fits\.subsonic\.c_r_over_c_d: missing required field"):
        _load(tmp_path, data, bad)
    bad.write_text(json.dumps(calibration_contract(c_r_over_c_d_lsq=-1)))
    with pytest.raises(InputError, match="expected a positive number"):
        _load(tmp_path, data, bad)
    bad.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        _load(tmp_path, data, bad)
    # No interval (NaN written as null), or one upside down: refused, never sampled as a constant.
    for interval in (None, [0.95, 0.85]):
        bad.write_text(json.dumps(calibration_contract(c_r_over_c_d_lsq=0.9, c_r_over_c_d_lsq_ci95=interval)))
        with pytest.raises(InputError, match=r"calibration\.json: fits\.subsonic\.c_r_over_c_d_ci95: "
                                             r"expected \[lower, upper\]"):
            _load(tmp_path, data, bad)
        bad.write_text(json.dumps(calibration_contract(mach_table={"c_r_over_c_d_ci95": interval})))
        with pytest.raises(InputError, match=r"calibration\.json: fits\.mach_table\.c_r_over_c_d_ci95: "
                                             r"expected \[lower, upper\]"):
            _load(tmp_path, data, bad)
    # An interval of zero width: the value, not dispersed, and a note.
    bad.write_text(json.dumps(calibration_contract(
        c_r_over_c_d_lsq=0.9, c_r_over_c_d_lsq_ci95=[0.9, 0.9],
        mach_table={"c_r_over_c_d": 0.9, "c_r_over_c_d_ci95": [0.9, 0.9]})))
    exp = _load(tmp_path, data, bad)
    assert exp.inputs["coefficients.c_r_over_c_d"] == 0.9
    assert exp.notes


def test_shipped_experiments_are_valid(tmp_path):
    from pathlib import Path

    calibration = tmp_path / "calibration.json"
    calibration.write_text(json.dumps(calibration_contract()))

    root = Path(__file__).resolve().parents[2] / "experiments"
    files = sorted(root.glob("*.yaml"))
    assert {f.name for f in files} >= {"default.yaml", "dgb_dimensionless_sweep.yaml"}
    for path in files:
        exp = load_experiment(path, calibration_path=calibration,
                              model_form_path=MODEL_FORM_FIXTURE)
        assert exp.n >= 1
        # Each ships enough cases for its design load: the largest of n cases bounds the
        # 99.865 % quantile with 90 % confidence (Wilks: 1 - 0.99865**n >= 0.9).
        assert stats.binom.sf(0, exp.n, 1 - 0.99865) >= 0.90, path.name
        assert check_case_count(exp) == exp  # no warning note: n is a power of two for Sobol'


def test_every_shipped_experiment_is_listed_in_the_readme():
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "experiments"
    text = (root / "README.md").read_text()
    shipped = text[text.index("Shipped:"):]
    shipped = shipped[:shipped.index("\n\n", shipped.index("- "))]
    listed = set(re.findall(r"^- `([\w.-]+\.yaml)`", shipped, re.MULTILINE))
    assert listed == {p.name for p in root.glob("*.yaml")}


def test_every_missing_required_field_is_named_at_once(tmp_path):
    # The README's dispersion fragment alone: five required fields missing.
    fragment = {"deployment": {"altitude_m": BASE["deployment"]["altitude_m"]},
                "coefficients": {"b_r": {"dist": "uniform", "low": 0.5, "high": 2.0}}}
    with pytest.raises(InputError) as info:
        _load(tmp_path, fragment)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(tmp_path / "exp.yaml") + ": ")
    named = message.split(":")[-1].split(", ")
    assert [n.strip() for n in named] == ["name", "parachute.type", "parachute.d0_m", "parachute.mass_kg",
                                         "forebody.mass_kg", "deployment.mach or deployment.velocity_m_s"]
    assert "missing required fields (6)" in message
    dimensionless = {"dimensionless": {"k_p": 1.0}}
    with pytest.raises(InputError, match=r"missing required fields \(3\): name, dimensionless\.k_t, "
                                         r"dimensionless\.c_d or dimensionless\.mach$"):
        _load(tmp_path, dimensionless)


def _binomial_minimum_n(p: float, confidence: float) -> int:
    """Smallest n whose largest value is a (p, confidence) upper tolerance limit, by search."""
    n = 1
    while stats.binom.sf(0, n, 1 - p) < confidence:
        n += 1
    return n


def test_a_quick_study_below_the_design_loads_minimum_is_sampled_with_a_note(tmp_path):
    needed = _binomial_minimum_n(0.99865, 0.90)
    exp = _load(tmp_path, _with("sampling.n", needed))
    data = _with("sampling.n", needed)
    data["sampling"]["method"] = "monte_carlo"
    assert check_case_count(_load(tmp_path, data)).notes == ()
    for n in (1, 200, needed - 1):
        checked = check_case_count(exp.with_sampling(n=n), "sampling.n (--n)")
        assert checked.n == n
        assert any(f"{n} cases are a quick study" in note and f"at least {needed} " in note
                   and "no design load" in note for note in checked.notes)
    with pytest.raises(InputError, match="sampling.n.*>= 1, got 0"):
        check_case_count(exp.with_sampling(n=0), "sampling.n (--n)")


def test_sobol_n_not_a_power_of_two_is_warned_and_noted(tmp_path, caplog):
    exp = _load(tmp_path, _with("sampling.n", 3000))
    with caplog.at_level("WARNING", logger="pipeline.experiments"):
        checked = check_case_count(exp)
    assert any("exp.yaml" in r.getMessage() and "sampling.n" in r.getMessage() and "power of two" in r.getMessage()
               for r in caplog.records)
    assert any("power of two" in note for note in checked.to_dict()["notes"])
    for method, n in (("sobol", 4096), ("monte_carlo", 3000), ("latin_hypercube", 3000)):
        data = _with("sampling.n", n)
        data["sampling"]["method"] = method
        assert check_case_count(_load(tmp_path, data)).notes == ()


def test_readme_example_is_valid(tmp_path):
    import re
    from pathlib import Path

    readme = Path(__file__).resolve().parents[2] / "experiments" / "README.md"
    block = next(b for b in re.findall(r"```yaml\n(.*?)```", readme.read_text(), re.S) if b.startswith("name:"))
    exp = load_experiment(_write(tmp_path, block), calibration_path=None, model_form_path=MODEL_FORM_FIXTURE)
    assert exp.name == "ringsail_low_density"
    assert exp.model_form["scheme"] == "residual_factor" and exp.calibration["source"] == "model_form"
    assert len(exp.correlations) == 1
    assert exp.inputs["deployment.velocity_m_s"].kind == "triangular"
