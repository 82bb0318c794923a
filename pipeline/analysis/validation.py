"""Validation of the model against held-out tests: each test's measured peak load and
inflation time against the predictions of its own type at that test's conditions, under
both model-form schemes.

For every row of the ingested test data whose ``role`` is ``validate`` (the ``testdata``
section of params.yaml; tests in engineering units, from one or several files of
``data/raw/tests/``, of any parachute type), with its measured peak force in newtons, its
inflation time in seconds, or both:

- the nominal prediction: the model at the test's own groups (k_t, k_p of the ingest
  stage, k_c = m_c / m_p k_p with the base experiment's m_c / m_p), C_D(Mach) of the type
  on the test's projected area pi R_p^2
  (:func:`pipeline.coefficients.projected_area_drag_coefficient`) times the base
  experiment's ``c_d_factor`` if it is a constant (else 1: the table), C_R = (C_R / C_D)
  C_D with the **test's own type's** C_R / C_D (``model_form.json``
  ``types.<type>.c_r_over_c_d``), the paper's B_x, B_r, r0 unless the base experiment gives
  a constant, Fr = V0 / sqrt(g R_p), x0 = (L_s + R_0) / R_p with L_s = D_0, gamma0 = 0; in
  newtons, f_x q0 S_p of the test;
- for each scheme (``reconstruction`` and ``residual_factor``), the Monte Carlo at the
  test's conditions: an experiment whose parachute, forebody and deployment are the test's
  constants, whose ``coefficients``, ``numerics``, sampling method and coefficient
  correlations are the base experiment's (params.yaml ``validation.base_experiment``) and
  whose ``model_form`` is the scheme with the **test's own type** (never the base
  experiment's type), validated, sampled and run by the same code as any experiment
  (:func:`pipeline.experiments.validation.validate_experiment`,
  :func:`pipeline.experiments.build_cases`,
  :func:`pipeline.montecarlo.evaluate.simulate_cases`); its P50 and P99.865 of
  ``peak_force_N`` and of ``inflation_time_s`` (and the time's P0.135), over the inflated
  cases (:func:`pipeline.stats.summarize`). Every test uses the same seed: the same
  uniforms (common random numbers), so that differences between tests are the
  conditions'.

The model's mode and held phase are the Monte Carlo's own (params.yaml ``simulate.mode``
and ``simulate.post_inflation``, read from there). A test of a type without evidence enough
for a design load (absent from ``model_form.json``, or ``design_load_available: false``)
gets ``no prediction: insufficient evidence`` with the reason, and is counted.

A test on another planet (a density given, no altitude) cannot be written as a dimensional
experiment, whose density is the US 1976 one at an altitude (times ``density_factor``)
and whose Mach number follows from that altitude's speed of sound; nor as a dimensionless
one, which takes no ``model_form`` and has no newtons. Its experiment therefore holds the
given density as the sea-level density times ``density_factor`` = rho / rho_1976(0) and
the given speed (so that the masses' ratios, q0 and Fr are the test's), and the
Mach-dependent columns of its cases are then set from the test's own Mach number
(:func:`at_given_mach`); the columns of the stand-in atmosphere (altitude, sound speed,
temperature, pressure) are NaN in its cases.

The metrics: ``n`` (tests), ``mean_log_ratio`` and ``std_log_ratio`` of ln(nominal /
measured) of the force (std null for n < 2) with ``n_failures`` and ``nominal_failures``:
a test with a measurement whose nominal case ran and did not inflate is a failure of the
model, counted and named, never dropped (the same of the time in ``time_log_ratio``); and
per scheme and quantity (force, time) the coverage (measured below the predicted P99.865:
count and fraction of the tests predicted; a test whose Monte Carlo gives no finite
P99.865 counts as not covered and is listed in ``failed``) and the width (P99.865 over
measured: median, min, max, of the finite ones), the tests that exceed their P99.865, the
tests with no prediction, and the settings. No validate row gives n = 0.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.analysis.calibration import read_table
from pipeline.analysis.validation_outputs import (
    NOT_RUN,
    PREDICTED,
    QUANTITIES,
    VALIDATION_UNITS,
    validation_figure,
    validation_metrics,
    validation_table,
)
from pipeline.coefficients import drag_coefficient, projected_area_drag_coefficient
from pipeline.errors import InputError
from pipeline.experiments import build_cases
from pipeline.experiments.distributions import Distribution
from pipeline.experiments.domain import flag_outside_data
from pipeline.experiments.loading import read_yaml
from pipeline.experiments.model_form import SCHEMES, read_model_form
from pipeline.experiments.schema import Experiment
from pipeline.experiments.validation import validate_experiment
from pipeline.model.inputs import PAPER_B_R, PAPER_B_X, PAPER_R0
from pipeline.montecarlo.evaluate import simulate_cases
from pipeline.montecarlo.simulate import SimulationSettings, simulation_settings
from pipeline.params import load_params, settings_from_params
from pipeline.physics.atmosphere import atmosphere
from pipeline.physics.conditions import case_drag_coefficient, froude_number, line_ratio
from pipeline.stats import split_by_status, summarize

#: The percentiles of the Monte Carlo at each test [%].
PERCENTILES = (0.135, 50.0, 99.865)
#: The status whose results enter the percentiles.
OK_STATUS = "inflated"
#: Nominal coefficients where the base experiment disperses them: the paper's, and the table's C_D.
NOMINAL_COEFFICIENTS: dict[str, float] = {
    "coefficients.c_d_factor": 1.0,
    "coefficients.b_x": PAPER_B_X,
    "coefficients.b_r": PAPER_B_R,
    "coefficients.r0": PAPER_R0,
}
#: Sections of the base experiment that the test's experiment takes over.
BASE_SECTIONS = ("coefficients", "numerics")
#: The stand-in altitude [m] of a test with a given density: sea level, the density scaled.
GIVEN_DENSITY_ALTITUDE_M = 0.0
@dataclasses.dataclass(frozen=True)
class ValidationSettings:
    """The ``validation`` section of params.yaml.

    Attributes
    ----------
    base_experiment : name of the experiment (``experiments/NAME.yaml``) whose coefficients
        and numerics the Monte Carlo at each test takes.
    n : cases of the Monte Carlo at each test and scheme.
    seed : its seed (the same for every test).

    No defaults: params.yaml is their one home (a missing key is refused).
    """

    base_experiment: str
    n: int
    seed: int

    @classmethod
    def from_params(cls, params: Mapping[str, Any], origin: str = "params") -> ValidationSettings:
        """Settings from the section; a bad key or value raises InputError naming it."""
        settings = settings_from_params(cls, dict(params), "validation", origin)
        if not settings.base_experiment.strip():
            raise InputError(f"{origin}: validation.base_experiment: expected an experiment name")
        if settings.n < 2:
            raise InputError(f"{origin}: validation.n: expected an integer >= 2, got {settings.n}")
        if settings.seed < 0:
            raise InputError(f"{origin}: validation.seed: expected an integer >= 0, got {settings.seed}")
        return settings


def _measured(record: Mapping[str, Any], column: str) -> float:
    value = record.get(column, math.nan)
    return float(value) if isinstance(value, (int, float)) and value is not None and value > 0 else math.nan


def validation_tests(table: pd.DataFrame, origin: str = "table") -> pd.DataFrame:
    """The rows of the ingested table whose role is ``validate``, checked.

    Raises
    ------
    InputError
        One line naming ``origin``, the row and the field: a validate row with neither a
        measured ``peak_force_N`` nor an ``inflation_time_s`` (a dimensionless row),
        without a Mach number (C_D(Mach) needs one), or with an infinite forebody mass (a
        wind-tunnel test).
    """
    # role, units_basis and air_data hold the ingest stage's words (pipeline.testdata.columns)
    if "role" not in table.columns:
        return table.iloc[0:0]
    rows = table[table["role"].astype(str) == "validate"].reset_index(drop=True)
    if "inflation_time_s" not in rows.columns:
        rows["inflation_time_s"] = math.nan
    for record in rows.to_dict("records"):
        where = f"{origin}: source {record['source']!r} row {int(record['row'])}"
        measured = [_measured(record, column) for column, _, _ in QUANTITIES.values()]
        if record.get("units_basis") != "engineering" or not any(math.isfinite(v) for v in measured):
            raise InputError(f"{where}: peak_force_N: missing; a validation test needs its measured peak load in "
                             "newtons or its inflation time in seconds (a file in engineering units, "
                             "data/raw/tests/README.md)")
        if not math.isfinite(record["mach"]):
            raise InputError(f"{where}: mach: missing; the prediction needs the Mach number at deployment for "
                             "C_D(Mach) (give mach with density_kg_m3)")
        if not math.isfinite(record["forebody_mass_kg"]):
            raise InputError(f"{where}: forebody_mass_kg: inf (a wind-tunnel test); the validation predicts "
                             "flight and drop tests, with a finite forebody mass")
    return rows


#: A held-out test repeats a calibrating one (no independent evidence) when a calibrating row
#: of its type lies within this relative diameter and this Mach number of it.
REPEAT_D0_RELATIVE = 0.02
REPEAT_MACH = 0.05


def repeated_calibrating_rows(tests: pd.DataFrame, table: pd.DataFrame) -> list[str]:
    """For each held-out test, the calibrating rows it repeats ("table1 row 1"; "" for an
    independent test): same parachute type, D0 within :data:`REPEAT_D0_RELATIVE` and Mach
    within :data:`REPEAT_MACH`. A repeat is predicted and shown, but it is not counted as
    independent evidence (``n_independent`` of the validate stage's metrics)."""
    calibrating = table[table["role"].astype(str) == "calibrate"] if "role" in table.columns else table.iloc[0:0]
    out = []
    for test in tests.to_dict("records"):
        same = calibrating[(calibrating["parachute_type"] == test["parachute_type"])
                           & ((calibrating["d0_m"] / test["d0_m"] - 1.0).abs() < REPEAT_D0_RELATIVE)
                           & ((calibrating["mach"] - test["mach"]).abs() < REPEAT_MACH)]
        out.append(", ".join(f"{s} row {int(r)}" for s, r in zip(same["source"], same["row"])))
    return out


def read_base(experiments_dir: str | os.PathLike, name: str, origin: str = "params") -> tuple[Path, dict]:
    """The base experiment's file and its parsed content.

    Raises
    ------
    InputError
        No ``experiments_dir/NAME.yaml`` (naming ``validation.base_experiment``), or a
        dimensionless base (whose coefficients are not those of a deployment).
    """
    path = Path(experiments_dir) / f"{name}.yaml"
    if not path.is_file():
        raise InputError(f"{origin}: validation.base_experiment: unknown experiment {name!r} (no {path})")
    raw = read_yaml(path)
    if not isinstance(raw, Mapping):
        raise InputError(f"{path}: expected a mapping of fields at the top level")
    if "dimensionless" in raw:
        raise InputError(f"{origin}: validation.base_experiment: {path} is dimensionless; expected an experiment "
                         "in engineering units (its coefficients section)")
    return path, dict(raw)


def deployment_at(test: Mapping[str, Any]) -> dict[str, float]:
    """The ``deployment`` section of a test's experiment: its altitude, Mach number and
    density factor (US 1976), or, for a given density, the stand-in sea level with
    ``density_factor`` = rho / rho_1976(0) and the given speed (see the module notes)."""
    if test["air_data"] == "given_density":
        rho_sea_level = float(atmosphere(GIVEN_DENSITY_ALTITUDE_M)[0])
        return {"altitude_m": GIVEN_DENSITY_ALTITUDE_M, "velocity_m_s": float(test["velocity_m_s"]),
                "density_factor": float(test["density_kg_m3"]) / rho_sea_level, "trajectory_angle_deg": 0.0}
    return {"altitude_m": float(test["altitude_m"]), "mach": float(test["mach"]),
            "density_factor": float(test["density_factor"]), "trajectory_angle_deg": 0.0}


def experiment_at(test: Mapping[str, Any], base_path: Path, base: Mapping[str, Any],
                  settings: ValidationSettings, scheme: str, paths: Mapping[str, str | os.PathLike]) -> Experiment:
    """The experiment at one test's conditions: the base's coefficients and numerics, the
    model form of ``scheme`` with the **test's own type**.

    Parameters
    ----------
    test : one row of :func:`validation_tests`.
    base_path, base : the base experiment's file and content (:func:`read_base`).
    settings : n and seed of the sampling.
    scheme : one of :data:`pipeline.experiments.model_form.SCHEMES`.
    paths : ``calibration``, ``comparison`` and ``model_form``: the files the experiment
        is resolved against (:func:`pipeline.experiments.validation.validate_experiment`).
    """
    label = f"{test['source']} row {int(test['row'])}"
    kind = str(test["parachute_type"])
    model_form = {key: value for key, value in (base.get("model_form") or {}).items()
                  if key in ("credit_favourable_bias",) and scheme == "residual_factor"}
    raw: dict[str, Any] = {
        "name": f"validation {label} ({scheme})",
        "description": f"{base_path} at the conditions of test {label}, model form {scheme} of {kind}",
        "parachute": {"type": kind, "d0_m": float(test["d0_m"]),
                      "mass_kg": float(test["parachute_mass_kg"]), "rp_over_d0": float(test["rp_over_d0"])},
        "forebody": {"mass_kg": float(test["forebody_mass_kg"])},
        "deployment": deployment_at(test),
        **{key: base[key] for key in BASE_SECTIONS if base.get(key) is not None},
        "model_form": {**model_form, "scheme": scheme, "parachute_type": kind},
        "sampling": {"method": (base.get("sampling") or {}).get("method", "sobol"),
                     "n": settings.n, "seed": settings.seed},
    }
    pairs = [c for c in base.get("correlations") or []
             if isinstance(c, list) and len(c) == 3 and all(str(p).startswith("coefficients.") for p in c[:2])]
    if pairs:
        raw["correlations"] = pairs
    return validate_experiment(raw, f"{base_path} at {label}", paths["calibration"], paths["comparison"],
                               paths["model_form"])


def at_given_mach(cases: pd.DataFrame, test: Mapping[str, Any]) -> pd.DataFrame:
    """Cases of a test with a given density at the test's own Mach number: C_D(Mach) on
    pi R_p^2, C_R = (C_R / C_D) C_D, the given density; the stand-in atmosphere's columns
    NaN (see the module notes)."""
    out = cases.copy()
    n = len(out)
    mach = np.full(n, float(test["mach"]))
    out["mach"] = mach
    out["density_kg_m3"] = float(test["density_kg_m3"])
    for column in ("altitude_m", "density_factor", "sound_speed_m_s", "temperature_K", "pressure_Pa"):
        if column in out:
            out[column] = np.nan
    out["c_d_table"] = np.asarray(drag_coefficient(str(test["parachute_type"]), mach), dtype=float)
    out["c_d"] = case_drag_coefficient(out["parachute_type"], mach, out["rp_over_d0"].to_numpy(float),
                                       out["c_d_factor"].to_numpy(float))
    out["c_r"] = out["c_r_over_c_d"].to_numpy(float) * out["c_d"].to_numpy(float)
    return out


def cases_at(experiment: Experiment, test: Mapping[str, Any]) -> pd.DataFrame:
    """The Monte Carlo cases at a test's conditions (:func:`build_cases`; a given density
    through :func:`at_given_mach`, its flags outside the test data set again)."""
    cases = build_cases(experiment)
    if test["air_data"] == "given_density":
        cases = flag_outside_data(at_given_mach(cases, test), experiment.data_domain)
    return cases


def nominal_coefficients(experiment: Experiment) -> dict[str, float]:
    """The nominal c_d_factor, c_r_over_c_d, b_x, b_r, r0 of an experiment of the residual
    factor scheme [-]: a constant as given; a dispersed one at
    :data:`NOMINAL_COEFFICIENTS`; C_R / C_D the calibrated value where it came from a fit
    (the type's own), else the median of a dispersion given in the file."""
    out = {}
    for path, default in NOMINAL_COEFFICIENTS.items():
        value = experiment.inputs[path]
        out[path.split(".")[1]] = default if isinstance(value, Distribution) else float(value)
    ratio = experiment.inputs["coefficients.c_r_over_c_d"]
    if experiment.calibration.get("value") is not None:
        out["c_r_over_c_d"] = float(experiment.calibration["value"])
    else:
        out["c_r_over_c_d"] = ratio.median() if isinstance(ratio, Distribution) else float(ratio)
    return out


def nominal_case(test: Mapping[str, Any], experiment: Experiment) -> pd.DataFrame:
    """The one nominal case of a test: its ingested groups and the nominal coefficients
    (:func:`nominal_coefficients`), with the columns the dimensional results need."""
    coefficients = nominal_coefficients(experiment)
    kind, rp_over_d0, d0 = str(test["parachute_type"]), float(test["rp_over_d0"]), float(test["d0_m"])
    rp = float(test["rp_m"])
    c_d = float(projected_area_drag_coefficient(kind, float(test["mach"]), rp_over_d0)) * coefficients["c_d_factor"]
    line_length = float(experiment.inputs["parachute.line_length_m"])
    k_p = float(test["k_p"])
    row = {
        "case_id": 0, "k_t": float(test["k_t"]), "k_p": k_p,
        "k_c": float(experiment.inputs["parachute.canopy_mass_fraction"]) * k_p,
        "c_d": c_d, "c_r": coefficients["c_r_over_c_d"] * c_d,
        "b_x": coefficients["b_x"], "b_r": coefficients["b_r"],
        "froude": float(froude_number(float(test["velocity_m_s"]), rp)),
        "x0": float(line_ratio(line_length, d0, rp)), "r0": coefficients["r0"], "gamma0": 0.0,
        **{key: float(value) for key, value in experiment.numerics.items()},
        "rp_m": rp, "sp_m2": float(test["sp_m2"]), "velocity_m_s": float(test["velocity_m_s"]),
        "dynamic_pressure_Pa": float(test["dynamic_pressure_Pa"]),
    }
    return pd.DataFrame([row])


def predict_nominal(test: Mapping[str, Any], experiment: Experiment, run: SimulationSettings) -> dict[str, Any]:
    """The nominal prediction of one test [N, s]; NaN where the model does not inflate."""
    nominal = simulate_cases(nominal_case(test, experiment), mode=run.mode, post_inflation=run.post_inflation)
    status = str(nominal["status"].iloc[0])
    ok = status == OK_STATUS
    return {"nominal_N": float(nominal["peak_force_N"].iloc[0]) if ok else math.nan,
            "nominal_time_s": float(nominal["inflation_time_s"].iloc[0]) if ok else math.nan,
            "nominal_status": status}


def predict_monte_carlo(test: Mapping[str, Any], experiment: Experiment, run: SimulationSettings) -> dict[str, Any]:
    """The P50 and P99.865 of one test's Monte Carlo [N] and the P0.135, P50 and P99.865
    of its inflation time [s], over the inflated cases."""
    results = simulate_cases(cases_at(experiment, test), mode=run.mode, post_inflation=run.post_inflation)
    status = results["status"].to_numpy()
    out: dict[str, Any] = {"n_cases": int(len(results)), "prediction": PREDICTED,
                           "model_form_key": str(((experiment.model_form.get("factors") or {}).get("force") or {})
                                                 .get("key", ""))}
    for name, suffix in (("peak_force_N", "N"), ("inflation_time_s", "time_s")):
        values, counts = split_by_status(results[name].to_numpy(float), status, OK_STATUS)
        summary = summarize(values, PERCENTILES, n_failed=len(results) - values.size, tolerance=())
        out[f"p50_{suffix}"] = float(summary["p50"])
        out[f"p99_865_{suffix}"] = float(summary["p99_865"])
        if suffix == "time_s":
            out["p0_135_time_s"] = float(summary["p0_135"])
        out["n_inflated"], out["status_counts"] = int(values.size), counts
    return out


def no_prediction(reason: str) -> dict[str, Any]:
    """The prediction columns of a test that has none, and why."""
    return {"prediction": f"no prediction: insufficient evidence ({reason})", "n_cases": 0, "n_inflated": 0,
            "model_form_key": "", **{key: math.nan for key in ("p50_N", "p99_865_N", "p0_135_time_s", "p50_time_s",
                                                                "p99_865_time_s")}}


def evidence_reason(document: Mapping[str, Any], path: str | os.PathLike, kind: str) -> str | None:
    """Why a type has no prediction (absent from model_form.json, or no design load); None
    when it has one."""
    evidence = (document.get("types") or {}).get(kind)
    if not isinstance(evidence, Mapping):
        return f"no test evidence for {kind} in {path}"
    if evidence.get("design_load_available") is not True:
        return str(evidence.get("reason") or f"insufficient test evidence for {kind}")
    return None


def predict_test(test: Mapping[str, Any], base_path: Path, base: Mapping[str, Any], settings: ValidationSettings,
                 paths: Mapping[str, str | os.PathLike], document: Mapping[str, Any], run: SimulationSettings
                 ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """One test's rows, one per scheme (its nominal prediction on each), and the model
    forms used (scheme -> the experiment record's ``model_form``)."""
    kind = str(test["parachute_type"])
    reason = evidence_reason(document, paths["model_form"], kind)
    nominal = {"nominal_N": math.nan, "nominal_time_s": math.nan, "nominal_status": f"{NOT_RUN}: {reason}"}
    experiments: dict[str, Experiment] = {}
    if kind in (document.get("types") or {}):
        # the residual factor's experiment holds the type's own C_R / C_D and the base's coefficients
        experiments["residual_factor"] = experiment_at(test, base_path, base, settings, "residual_factor", paths)
        nominal = predict_nominal(test, experiments["residual_factor"], run)
    rows, forms = [], {}
    for scheme in SCHEMES:
        if reason is not None:
            rows.append({"scheme": scheme, **nominal, **no_prediction(reason)})
            continue
        experiment = experiments.get(scheme) or experiment_at(test, base_path, base, settings, scheme, paths)
        forms[scheme] = dict(experiment.model_form)
        rows.append({"scheme": scheme, **nominal, **predict_monte_carlo(test, experiment, run)})
    return rows, forms


def run_validation(
    table_path: str | os.PathLike,
    calibration_path: str | os.PathLike,
    comparison_path: str | os.PathLike,
    model_form_path: str | os.PathLike,
    params_path: str | os.PathLike,
    experiments_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    metrics_path: str | os.PathLike,
) -> str:
    """The validate stage: ``OUT/validation.parquet``, ``OUT/validation.png`` and the
    metrics JSON, written after everything is computed (nothing when an input is refused).

    Parameters
    ----------
    table_path : the ingested test data (Parquet of the ingest stage).
    calibration_path : ``metrics/calibration.json`` (a base experiment's given
        ``c_r_over_c_d: calibration`` is otherwise resolved to the type's own fit).
    comparison_path : ``metrics/comparison.json`` (the calibrating tests' ranges).
    model_form_path : ``metrics/model_form.json`` (each type's evidence and schemes).
    params_path : params.yaml: ``validation`` (:class:`ValidationSettings`) and
        ``simulate`` (the model's mode and held phase: the Monte Carlo's own,
        :func:`pipeline.montecarlo.simulate.simulation_settings`).
    experiments_dir : the folder of the experiment files (the base experiment's).
    out_dir : the output folder.
    metrics_path : the metrics JSON.

    Returns
    -------
    str: a one-line summary.
    """
    origin = str(params_path)
    settings = ValidationSettings.from_params(load_params(params_path, "validation"), origin)
    run = simulation_settings(params_path)
    base_path, base = read_base(experiments_dir, settings.base_experiment, origin)
    document = read_model_form(model_form_path, "the validate stage: each test's model form")
    ingested = read_table(table_path)
    tests = validation_tests(ingested, str(table_path))
    tests["repeats_calibrating"] = repeated_calibrating_rows(tests, ingested)
    paths = {"calibration": calibration_path, "comparison": comparison_path, "model_form": model_form_path}
    predictions, forms = [], {}
    for test in tests.to_dict("records"):
        rows, used = predict_test(test, base_path, base, settings, paths, document, run)
        predictions.append(rows)
        for scheme, record in used.items():
            forms.setdefault(str(test["parachute_type"]), {}).setdefault(scheme, record)
    table = validation_table(tests, predictions)
    record = {
        **dataclasses.asdict(settings), "base_experiment_file": str(base_path), "mode": run.mode,
        "post_inflation": run.post_inflation, "model_run_from": f"{params_path}: simulate",
        "schemes": list(SCHEMES), "percentiles": list(PERCENTILES), "calibration": str(calibration_path),
        "comparison": str(comparison_path), "model_form_file": str(model_form_path),
        "model_form": forms,
    }
    metrics = validation_metrics(table, record)
    figure = validation_figure(table)
    from pipeline.analysis.figures import save_png

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    io.write_parquet(out / "validation.parquet", table, units=VALIDATION_UNITS,
                     metadata={"settings": record, "log_ratio": metrics["log_ratio"]})
    save_png(figure, out / "validation.png")
    io.write_json(metrics_path, metrics)
    if not metrics["n"]:
        return f"validate: no test has the role validate; n = 0 -> {out}, {metrics_path}"
    cover = "; ".join(
        f"{scheme}: {m['force']['coverage']['n_below_p99_865']}/{m['force']['n']} forces and "
        f"{m['time']['coverage']['n_below_p99_865']}/{m['time']['n']} times below P99.865"
        for scheme, m in metrics["schemes"].items())
    return (f"validate: {metrics['n']} tests, {metrics['n_independent']} independent of the calibration ({metrics['n_no_prediction']} without a prediction: insufficient "
            f"evidence); {cover} ({settings.n} cases each, base {settings.base_experiment}) -> {out}, {metrics_path}")
