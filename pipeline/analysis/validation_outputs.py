"""The validate stage's outputs: the table of tests and schemes, the metrics (coverage
and width per scheme and quantity) and the figure, from the predictions of
:mod:`pipeline.analysis.validation`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from pipeline.analysis.comparison import log_ratio_statistics
from pipeline.experiments.model_form import SCHEMES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: quantity -> (measured column of the test, results column of the Monte Carlo, unit suffix)
QUANTITIES: dict[str, tuple[str, str, str]] = {
    "force": ("peak_force_N", "peak_force_N", "N"),
    "time": ("inflation_time_s", "inflation_time_s", "s"),
}
#: The prediction of a test that has one.
PREDICTED = "predicted"
#: The status of a case that gives a prediction.
INFLATED = "inflated"
#: The nominal status of a test that was not run (its type has no evidence): no prediction
#: by rule, counted apart (``no_prediction``), not a failure of the model.
NOT_RUN = "not run"
#: How coverage and width treat a test whose prediction failed (metrics/validation.json).
COVERAGE_RULE = ("over the tests predicted that measured the quantity; the P99.865 of a test is over the "
                 "inflated cases of its Monte Carlo (n_inflated of n_cases in validation.parquet); a test whose "
                 "Monte Carlo gives no finite P99.865 (no case inflated) counts as not covered (in above_p99_865 "
                 "and failed) and has no width")
#: How the nominal ln-ratio statistics treat a test the model fails to predict.
LOG_RATIO_RULE = ("mean and std over the tests with a finite nominal prediction (n_log_ratio); a test with a "
                  "measurement whose nominal case ran and did not inflate is a failure of the model: counted in "
                  "n_failures and named in nominal_failures, never dropped (it has no finite ratio)")

#: Columns of validation.parquet (one row per test and scheme), with units.
VALIDATION_UNITS: dict[str, str] = {
    "source": "", "row": "1", "reference": "", "repeats_calibrating": "", "parachute_type": "", "air_data": "",
    "d0_m": "m", "mach": "1", "density_kg_m3": "kg/m^3", "velocity_m_s": "m/s",
    "dynamic_pressure_Pa": "Pa", "sp_m2": "m^2", "k_t": "1", "k_p": "1",
    "scheme": "", "prediction": "",
    "peak_force_N": "N", "inflation_time_s": "s",
    "nominal_N": "N", "nominal_time_s": "s", "nominal_status": "",
    "p50_N": "N", "p99_865_N": "N", "p0_135_time_s": "s", "p50_time_s": "s", "p99_865_time_s": "s",
    "n_cases": "1", "n_inflated": "1", "model_form_key": "",
    "log_ratio_nominal": "1", "log_ratio_nominal_time": "1",
    "below_p99_865": "1", "time_below_p99_865": "1", "width_force": "1", "width_time": "1",
}


def validation_table(tests: pd.DataFrame, predictions: list[list[dict[str, Any]]]) -> pd.DataFrame:
    """One row per test and scheme: what identifies the test, its conditions, measured and
    predicted loads [N] and times [s], ln(nominal / measured), whether the measured value
    is below the predicted P99.865 (NaN-measured: False), and the width P99.865 / measured."""
    columns = [c for c in VALIDATION_UNITS if c in tests.columns]
    identity = tests[columns].reset_index(drop=True)
    rows = [{**identity.iloc[i].to_dict(), **p} for i, per_test in enumerate(predictions) for p in per_test]
    out = pd.DataFrame(rows, columns=list(dict.fromkeys([*columns, *VALIDATION_UNITS])))
    out["row"] = out["row"].astype("int64")
    for key in ("nominal_N", "nominal_time_s", "p50_N", "p99_865_N", "p0_135_time_s", "p50_time_s",
                "p99_865_time_s", "peak_force_N", "inflation_time_s"):
        out[key] = out[key].astype(float)
    for key in ("n_cases", "n_inflated"):
        out[key] = out[key].astype("int64")
    with np.errstate(divide="ignore", invalid="ignore"):
        for quantity, (measured, _, _) in QUANTITIES.items():
            value = out[measured].to_numpy(float)
            nominal = out["nominal_N" if quantity == "force" else "nominal_time_s"].to_numpy(float)
            upper = out["p99_865_N" if quantity == "force" else "p99_865_time_s"].to_numpy(float)
            out["log_ratio_nominal" if quantity == "force" else "log_ratio_nominal_time"] = np.log(nominal / value)
            out["below_p99_865" if quantity == "force" else "time_below_p99_865"] = value < upper
            out[f"width_{quantity}"] = upper / value
    for key in ("source", "reference", "repeats_calibrating", "parachute_type", "air_data", "scheme", "prediction", "nominal_status",
                "model_form_key"):
        if key in out:
            out[key] = out[key].astype(str)
    return out[[c for c in VALIDATION_UNITS if c in out.columns]]


def nominal_failures(rows: pd.DataFrame, quantity: str) -> list[str]:
    """The tests (one row each) with a measurement of ``quantity`` whose nominal case ran
    and gave no finite prediction: failures of the model, with their status."""
    measured, _, _ = QUANTITIES[quantity]
    nominal = rows["nominal_N" if quantity == "force" else "nominal_time_s"].to_numpy(float)
    status = rows["nominal_status"].astype(str)
    ran = ~status.str.startswith(NOT_RUN).to_numpy(bool)
    failing = np.isfinite(rows[measured].to_numpy(float)) & ran & ~np.isfinite(nominal)
    return [f"{s} row {int(r)}: nominal status {st}" for s, r, st, bad in
            zip(rows["source"], rows["row"], status, failing) if bad]


def _finite(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return values[np.isfinite(values)]


def independent(rows: pd.DataFrame) -> np.ndarray:
    """Which rows are independent evidence: those that repeat no calibrating test (the
    column ``repeats_calibrating`` empty; a table without it: every row)."""
    if "repeats_calibrating" not in rows:
        return np.ones(len(rows), dtype=bool)
    return (rows["repeats_calibrating"].astype(str) == "").to_numpy()


def scheme_metrics(table: pd.DataFrame, scheme: str) -> dict[str, Any]:
    """Coverage and width of one scheme, per quantity, over the tests it predicts that
    measured the quantity (:data:`COVERAGE_RULE`: a failed prediction is not covered);
    the tests with no prediction counted apart. A test that repeats a calibrating one is
    predicted and shown but left out of coverage and width: it is not out of sample."""
    rows = table[table["scheme"] == scheme]
    predicted = rows["prediction"] == PREDICTED
    out: dict[str, Any] = {"n_tests": int(len(rows)), "n_predicted": int(predicted.sum()),
                           "no_prediction": [f"{s} row {int(r)}: {p}" for s, r, p, ok in
                                             zip(rows["source"], rows["row"], rows["prediction"], predicted) if not ok]}
    for quantity, (measured, _, _) in QUANTITIES.items():
        with_value = predicted & np.isfinite(rows[measured].to_numpy(float)) & independent(rows)
        below = rows.loc[with_value, "below_p99_865" if quantity == "force" else "time_below_p99_865"].to_numpy(bool)
        width = _finite(rows.loc[with_value, f"width_{quantity}"].to_numpy(float))
        upper = rows.loc[with_value, "p99_865_N" if quantity == "force" else "p99_865_time_s"].to_numpy(float)
        n = int(with_value.sum())
        out[quantity] = {
            "n": n,
            "failed": [f"{s} row {int(r)}: no finite P99.865 (no case inflated)" for s, r, u in
                       zip(rows.loc[with_value, "source"], rows.loc[with_value, "row"], upper) if not np.isfinite(u)],
            "rule": COVERAGE_RULE,
            "coverage": {"n_below_p99_865": int(below.sum()), "fraction_below_p99_865":
                         float(below.mean()) if n else None,
                         "above_p99_865": [f"{s} row {int(r)}" for s, r, b in
                                           zip(rows.loc[with_value, "source"], rows.loc[with_value, "row"], below)
                                           if not b]},
            "width": {"median": float(np.median(width)) if width.size else None,
                      "min": float(width.min()) if width.size else None,
                      "max": float(width.max()) if width.size else None,
                      "definition": "predicted P99.865 / measured"},
        }
    return out


def validation_metrics(table: pd.DataFrame, settings_record: Mapping[str, Any]) -> dict[str, Any]:
    """``n`` (tests), ``n_independent`` (those that repeat no calibrating test),
    ``mean_log_ratio`` and ``std_log_ratio`` of the force's ln(nominal / measured) (null
    where undefined: no test, or std of fewer than 2), ``n_failures`` and
    ``nominal_failures`` (the tests the model failed to predict, by quantity: counted, never
    dropped, :data:`LOG_RATIO_RULE`), the same of the time (``time_log_ratio``), per scheme its
    coverage and width (:func:`scheme_metrics`), the same per parachute type (``by_type``),
    and the settings. The top-level
    ``fraction_below_p99_865`` is the default scheme's (reconstruction) force coverage."""
    shown = table[table["scheme"] == SCHEMES[0]] if len(table) else table
    n = int(len(shown))
    first = shown[independent(shown)]  # the statistics: out of sample only
    failures = {quantity: nominal_failures(first, quantity) if len(first) else [] for quantity in QUANTITIES}
    statistics = log_ratio_statistics(first["log_ratio_nominal"].to_numpy(float) if len(first) else np.array([]),
                                      len(failures["force"]))
    time_statistics = log_ratio_statistics(first["log_ratio_nominal_time"].to_numpy(float) if len(first)
                                           else np.array([]), len(failures["time"]))
    schemes = {scheme: scheme_metrics(table, scheme) for scheme in SCHEMES}
    default = schemes[SCHEMES[0]]["force"]["coverage"]
    repeats = shown["repeats_calibrating"].astype(str) if "repeats_calibrating" in shown else pd.Series([], dtype=str)
    return {
        "n": n,
        # a held-out test that repeats a calibrating one is shown, not counted as evidence:
        # every statistic below is over the independent tests alone
        "n_independent": int(len(first)),
        "repeats_calibrating": [f"{s} row {int(r)}: {rep}" for s, r, rep in
                                zip(shown["source"], shown["row"], repeats) if rep] if len(repeats) else [],
        "n_log_ratio": statistics["n"],
        "mean_log_ratio": statistics["mean_log_ratio"],
        "std_log_ratio": statistics["std_log_ratio"],
        "n_failures": statistics["n_failures"],
        "nominal_failures": failures,
        "time_log_ratio": time_statistics,
        "log_ratio_rule": LOG_RATIO_RULE,
        "fraction_below_p99_865": default["fraction_below_p99_865"],
        "above_p99_865": default["above_p99_865"],
        "schemes": schemes,
        "n_no_prediction": len(schemes[SCHEMES[0]]["no_prediction"]),
        # each type's own held-out tests: a report of that type reads its own, never another's
        "by_type": {str(kind): {"schemes": {scheme: scheme_metrics(rows, scheme) for scheme in SCHEMES},
                                "no_prediction": scheme_metrics(rows, SCHEMES[0])["no_prediction"]}
                    for kind, rows in (table.groupby("parachute_type", sort=True) if len(table) else ())},
        "log_ratio": "ln(predicted nominal / measured) of peak_force_N, natural logarithm",
        "note": "" if n else "no test has the role validate (params.yaml testdata.validate): nothing to validate",
        "settings": dict(settings_record),
    }


def validation_figure(table: pd.DataFrame) -> Figure:
    """Predicted against measured peak force, log-log: the 1:1 line, each test's nominal
    prediction, and per scheme its Monte Carlo P50 and the P50-P99.865 bar, labelled."""
    from pipeline.analysis.figures import TYPE_COLOR, TYPE_STYLE, new_figure

    fig = new_figure(6.4, 5.6)
    ax = fig.add_subplot()
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("measured peak force [N]")
    ax.set_ylabel("predicted peak force [N]")
    ax.set_title("Validation: each held-out test predicted by its own type's model form", fontsize=10)
    force = table[np.isfinite(table["peak_force_N"].to_numpy(float))] if len(table) else table
    values = force[["peak_force_N", "nominal_N", "p50_N", "p99_865_N"]].to_numpy(float)
    finite = values[np.isfinite(values) & (values > 0)]
    low, high = (finite.min() / 2.0, finite.max() * 2.0) if finite.size else (1e2, 1e6)
    ax.plot([low, high], [low, high], color="0.4", lw=1.0, ls="--", label="1:1 (prediction = test)")
    offsets = {scheme: 1.0 + 0.04 * (i - 0.5) for i, scheme in enumerate(SCHEMES)}
    styles = {SCHEMES[0]: "-", SCHEMES[1]: ":"}
    labelled: set[str] = set()
    for test in force.to_dict("records"):
        kind = str(test["parachute_type"])
        color = TYPE_COLOR.get(kind, "0.2")
        x = test["peak_force_N"] * offsets[test["scheme"]]
        if test["prediction"] == PREDICTED:
            label = f"{test['scheme']}: Monte Carlo P50 to P99.865"
            ax.plot([x, x], [test["p50_N"], test["p99_865_N"]], color=color, lw=2.0, alpha=0.6,
                    ls=styles[test["scheme"]], label=None if label in labelled else label)
            labelled.add(label)
            ax.plot(x, test["p50_N"], ls="none", marker="_", ms=12, mew=2.0, color=color)
        if test["scheme"] == SCHEMES[0] and math.isfinite(test["nominal_N"]):
            ax.plot(test["peak_force_N"], test["nominal_N"], ls="none",
                    marker=TYPE_STYLE.get(kind, {}).get("marker", "D"), ms=6, color=color,
                    label=None if "nominal" in labelled else "nominal prediction")
            labelled.add("nominal")
            ax.annotate(f"{test['source']} {int(test['row'])}", (test["peak_force_N"], test["nominal_N"]),
                        textcoords="offset points", xytext=(5, -9), fontsize=6.5)
    if table.empty:
        ax.text(0.5, 0.5, "no validation tests (params.yaml testdata.validate)", transform=ax.transAxes,
                ha="center", va="center")
    ax.set_xlim(low, high)
    ax.set_ylim(low, high)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7, loc="upper left")
    return fig


