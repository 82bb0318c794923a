"""The compare stage's outputs: the model against the test data, the residual metrics, the
curves of the paper's Figs. 4-6 and the figures, written together or not at all.

:func:`run_comparison` reads the test-data table, the calibration and the ``compare``
settings, runs :mod:`pipeline.analysis.comparison` and writes:

- into the output folder: ``predictions.parquet`` (every row, measured and predicted t_i*
  and f_x0, status), ``fig4_curve.csv`` and ``fig6_curve.csv`` (the curves, DVC plot
  data), ``fig4_dgb_inflation_time.png``, ``fig5_all_types_inflation_time.png`` and
  ``fig6_peak_force.png``;
- the metrics JSON: the count, mean and standard deviation of log(predicted / measured)
  per type and overall and per type and k_t regime (``k_t_regimes``), the model-form
  factors, the figure checks, and ``data_domain``: the ranges of k_t, k_p and Mach number
  that the calibrating and the validating rows of each type cover (:func:`data_domain`),
  against which the sample stage flags the cases outside the data; ``failures``, every row
  with a measurement the model did not predict (counted in each statistic's
  ``n_failures``); the residuals of each type's own C_R / C_D in sample (``own_type``) and
  leave one out (``own_type_loo``) beside the calibrated type's (``choices`` says which);
- the model-form JSON (``metrics/model_form.json``): each type's evidence and the
  predictive distributions of both uncertainty schemes (:mod:`pipeline.analysis.evidence`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.analysis import comparison as cmp
from pipeline.analysis import evidence, paper_curves
from pipeline.analysis.calibration import calibration_rows, read_table
from pipeline.coefficients import PARACHUTE_TYPES
from pipeline.contracts.calibration import Calibration
from pipeline.model import PAPER_C_R_OVER_C_D
from pipeline.params import load_params


#: The two k_t regimes of the residuals: below the split, and at or above it (k_t = inf too).
K_T_REGIMES: tuple[str, ...] = ("low_k_t", "high_k_t")


def residual_statistics_by_k_t_regime(predictions: pd.DataFrame, k_t_split: float = 10.0) -> dict[str, Any]:
    """:func:`log_ratio_statistics` per parachute type and k_t regime, for every quantity
    and C_D choice: ``low_k_t`` (k_t < ``k_t_split``: drops that decelerate during
    inflation) and ``high_k_t`` (k_t >= ``k_t_split``, wind tunnels' k_t = inf included).

    Returns
    -------
    dict: ``k_t_split`` [-], and ``<quantity>_<choice>`` -> type -> regime -> statistics
    (types with at least one value only).
    """
    out: dict[str, Any] = {"k_t_split": float(k_t_split)}
    types = predictions["parachute_type"].to_numpy()
    high = predictions["k_t"].to_numpy(float) >= k_t_split
    for q in cmp.QUANTITIES:
        for choice in cmp.ALL_CHOICES:
            values = predictions[f"log_ratio_{q}_{choice}"].to_numpy(float)
            failing = cmp.failed(predictions, q, choice)
            block: dict[str, Any] = {}
            for kind in PARACHUTE_TYPES:
                mine = types == kind
                if np.isfinite(values[mine]).any() or failing[mine].any():
                    block[kind] = {}
                    for regime in K_T_REGIMES:
                        rows = mine & (high if regime == "high_k_t" else ~high)
                        block[kind][regime] = cmp.log_ratio_statistics(values[rows], int(failing[rows].sum()))
            out[f"{q}_{choice}"] = block
    return out


#: The model inputs whose test-data ranges ``data_domain`` gives.
DOMAIN_INPUTS: tuple[str, ...] = ("k_t", "k_p", "mach")
#: The roles of test rows (``params.yaml`` testdata section, recorded by ingest).
DOMAIN_ROLES: tuple[str, ...] = ("calibrate", "validate")


def input_range(values: np.ndarray, name: str) -> dict[str, Any]:
    """The range of one input over test rows (non-finite values other than k_t = inf ignored).

    Returns
    -------
    dict: ``min``, ``max`` (None without a finite value); for ``k_t`` also
    ``includes_inf`` (a wind-tunnel row, k_t = inf, its own regime) and ``max`` is the
    largest finite k_t.
    """
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    out: dict[str, Any] = {"min": float(finite.min()) if finite.size else None,
                           "max": float(finite.max()) if finite.size else None}
    if name == "k_t":
        out["includes_inf"] = bool(np.isposinf(v).any())
    return out


def domain_of_rows(rows: pd.DataFrame) -> dict[str, Any]:
    """``n_rows`` and :func:`input_range` of every :data:`DOMAIN_INPUTS` over some test rows."""
    return {"n_rows": int(len(rows)), **{name: input_range(rows[name].to_numpy(float), name)
                                         for name in DOMAIN_INPUTS}}


def data_domain(table: pd.DataFrame) -> dict[str, Any]:
    """The ranges of the model's inputs that the test data cover, by parachute type.

    Parameters
    ----------
    table : the whole ingested test-data table (every role).

    Returns
    -------
    dict: ``inputs`` (:data:`DOMAIN_INPUTS`), and under ``types`` for each type with rows:
    ``calibrate``, ``validate`` and ``covered`` (both roles together), each
    :func:`domain_of_rows`; ``all_types`` the same over every type. Values are the table's
    own (a row without a k_p or a Mach number adds nothing to that input's range).
    """
    roles = table["role"].astype(str).to_numpy() if "role" in table.columns else np.full(len(table), "calibrate")
    known = np.isin(roles, DOMAIN_ROLES)

    def block(mask: np.ndarray) -> dict[str, Any]:
        out = {role: domain_of_rows(table[mask & (roles == role)]) for role in DOMAIN_ROLES}
        out["covered"] = domain_of_rows(table[mask & known])
        return out

    types = table["parachute_type"].astype(str).to_numpy()
    return {"inputs": list(DOMAIN_INPUTS),
            "types": {kind: block(types == kind) for kind in dict.fromkeys(types)},
            "all_types": block(np.ones(len(table), dtype=bool))}


@dataclass(frozen=True)
class ComparisonCurves:
    """The model curves of Figs. 4-6 and the counts of points about them.

    Attributes
    ----------
    inflation_time : Fig. 4/5 curve, t_i* against k_p at k_t = inf, for the paper's, the
        fitted and the interval-end C_R / C_D.
    peak_force : Fig. 6 curves, f_x0 against k_t, one column per Mach number.
    force_columns : the columns of ``peak_force``.
    k_p_over_k_t : k_p / k_t along the Fig. 6 curves [-].
    n_above, n_other : other-type t_i* points above the Fig. 4 curve, of those compared.
    n_bracketed, n_force : finite-k_t f_x0 points between the Fig. 6 curves, of those compared.
    """

    inflation_time: pd.DataFrame
    peak_force: pd.DataFrame
    force_columns: list[str]
    k_p_over_k_t: float
    n_above: int
    n_other: int
    n_bracketed: int
    n_force: int


def comparison_curves(
    table: pd.DataFrame, points: pd.DataFrame, calibration: Calibration, settings: cmp.CompareSettings
) -> ComparisonCurves:
    """The curves of Figs. 4-6 with the calibration, and the points above or between them.

    Parameters
    ----------
    table : the test-data table.
    points : the predictions, with the measured columns named ``t_inflation``, ``fx_max``.
    calibration : the calibration.
    settings : the compare settings.
    """
    ratio = calibration.lsq.c_r_over_c_d
    interval = calibration.lsq.c_r_over_c_d_ci95
    c_d = calibration.c_d_subsonic
    model_inputs = calibration.model_inputs()
    k_c_over_k_p = calibration.k_c_over_k_p
    k_p = np.geomspace(settings.k_p_min, settings.k_p_max, settings.n_k_p)
    ratios = {"paper": PAPER_C_R_OVER_C_D, "calibrated": ratio, "at_ci_lower_ratio": interval.lower,
              "at_ci_upper_ratio": interval.upper}
    curve = paper_curves.inflation_time_curves(k_p, ratios, c_d, k_c_over_k_p, **model_inputs)
    k_p_over_k_t = (
        settings.fig6_k_p_over_k_t
        if settings.fig6_k_p_over_k_t is not None
        else paper_curves.typical_k_p_over_k_t(table, settings.fig6_type)
    )
    k_t = np.geomspace(settings.k_t_min, settings.k_t_max, settings.n_k_t)
    # Fig. 6 varies C_D with Mach number: the C_R / C_D fitted under that rule.
    force = paper_curves.peak_force_curves(k_t, k_p_over_k_t, settings.fig6_machs, calibration.fit("mach_table").c_r_over_c_d,
                                  settings.fig6_type, calibration.rp_over_d0, k_c_over_k_p, **model_inputs)
    force_columns = [f"fx_max_{paper_curves.mach_label(m)}" for m in settings.fig6_machs]
    n_above, n_other = paper_curves.above_curve_fraction(table, ratio, c_d, settings.basis_type, k_c_over_k_p, **model_inputs)
    n_bracketed, n_force = paper_curves.bracket_fraction(points, force, force_columns)
    return ComparisonCurves(curve, force, force_columns, k_p_over_k_t, n_above, n_other, n_bracketed, n_force)


def comparison_figures(
    points: pd.DataFrame, curves: ComparisonCurves, calibration: Calibration, settings: cmp.CompareSettings
) -> dict[str, Any]:
    """Figs. 4, 5 and 6: file name -> :class:`matplotlib.figure.Figure`."""
    # matplotlib is imported only here, so that the command line starts quickly.
    from pipeline.analysis import figures

    ratio = calibration.lsq.c_r_over_c_d
    lo, hi = calibration.lsq.c_r_over_c_d_ci95.lower, calibration.lsq.c_r_over_c_d_ci95.upper
    curve_lines = {
        "t_inflation_paper": (f"model, $C_R/C_D$ = {PAPER_C_R_OVER_C_D:g} (paper)", {"ls": "--", "color": "tab:red"}),
        "t_inflation_calibrated": (f"model, $C_R/C_D$ = {ratio:.3f} (least squares)", {"color": "k"}),
    }
    band = ("t_inflation_at_ci_lower_ratio", "t_inflation_at_ci_upper_ratio",
            f"model over the 95 % profile interval of $C_R/C_D$, [{lo:.3f}, {hi:.3f}]")
    basis = points[points["parachute_type"] == settings.basis_type]
    fig4_limit = 3.0 * float(np.nanmax(basis["k_p"].to_numpy(float))) if len(basis) else settings.k_p_max
    curve = curves.inflation_time
    dgb_curve = curve[curve["k_p"] <= fig4_limit]
    common_note = (f"model: k_t = \u221e, C_D = {calibration.c_d_subsonic:.4g} (subsonic DGB), "
                   f"B_r = {calibration.b_r:g}, k_c = k_p/2")
    fig4 = figures.inflation_time_figure(
        basis, dgb_curve, curve_lines, "Fig. 4: inflation time against parachute mass ratio, disk-gap-band",
        types=[settings.basis_type], band=band, wind_tunnel_filled=True, note=common_note,
    )
    fig5 = figures.inflation_time_figure(
        points, curve, curve_lines, "Fig. 5: inflation time against parachute mass ratio, all types",
        band=band, note=common_note + f"; {curves.n_above} of {curves.n_other} other-type points above the curve",
    )
    fig6 = figures.peak_force_figure(
        points, curves.peak_force, settings.fig6_machs, curves.force_columns,
        "Fig. 6: peak force against system mass ratio and Mach number",
        note=(f"model: k_p/k_t = {curves.k_p_over_k_t:.3f}, $C_R/C_D$ = {calibration.fit('mach_table').c_r_over_c_d:.3f}"
              f" (fitted under C_D(Mach)), C_D({settings.fig6_type} table)\n"
              f"{curves.n_bracketed} of {curves.n_force} finite-k_t points between the curves"),
    )
    return {"fig4_dgb_inflation_time.png": fig4, "fig5_all_types_inflation_time.png": fig5,
            "fig6_peak_force.png": fig6}


def run_comparison(
    table_path: str | os.PathLike,
    calibration_path: str | os.PathLike,
    params_path: str | os.PathLike,
    out_dir: str | os.PathLike,
    metrics_path: str | os.PathLike,
    model_form_path: str | os.PathLike,
) -> str:
    """The compare stage: predictions, metrics, curves and figures (see the module notes),
    and the per-type evidence and predictive distributions (:mod:`pipeline.analysis.evidence`).

    Parameters
    ----------
    table_path : the ingested test-data table (Parquet).
    calibration_path : ``metrics/calibration.json``.
    params_path : params.yaml, whose ``compare`` section gives the settings.
    out_dir : the output folder, replaced as a whole.
    metrics_path : the metrics JSON.
    model_form_path : the per-type evidence JSON (``metrics/model_form.json``).

    Returns
    -------
    str: a one-line summary.

    Raises
    ------
    InputError
        A refused input; nothing is written then.
    """
    settings = cmp.CompareSettings.from_params(load_params(params_path, "compare"), origin=str(params_path))
    # The fitted rows only: held-out validation tests are the validation stage's.
    whole = read_table(table_path)
    table = calibration_rows(whole)
    calibration = Calibration.from_json(calibration_path)

    predictions = cmp.predict_table(table, calibration, settings)
    statistics = cmp.residual_statistics(predictions, settings.basis_type)
    bands = cmp.symmetric_band_factors(predictions, settings.basis_type, settings.k_sigma, settings.k_t_split)
    points = predictions.rename(columns={"t_inflation_measured": "t_inflation", "fx_max_measured": "fx_max"})
    curves = comparison_curves(table, points, calibration, settings)
    # Figures are drawn before anything is written (matplotlib is loaded by now).
    figures = comparison_figures(points, curves, calibration, settings)
    from pipeline.analysis.figures import save_png

    model_form = evidence.model_form_evidence(predictions, calibration, settings)
    failures = [f for choice in cmp.ALL_CHOICES for f in cmp.failures(predictions, choice)]

    metrics = {
        "n_rows": int(len(predictions)),
        "n_predicted": int(predictions["status"].isin(["predicted", "predicted_with_assumptions"]).sum()),
        # the C_R / C_D of each C_D choice: the calibration's fit under that rule
        "c_r_over_c_d_by_choice": {choice: calibration.fit(rule).c_r_over_c_d
                                   for choice, rule in cmp.CHOICE_RULES.items()},
        **statistics,
        "k_t_regimes": residual_statistics_by_k_t_regime(predictions, settings.k_t_split),
        "symmetric_band_factor": bands,
        "fig5_points_above_dgb_curve": curves.n_above,
        "fig5_points_other_types": curves.n_other,
        "fig6_points_bracketed": curves.n_bracketed,
        "fig6_points_finite_k_t": curves.n_force,
        "fig6_k_p_over_k_t": curves.k_p_over_k_t,
        "data_domain": data_domain(whole),
        # every row with a measurement the model did not predict, by choice: counted (n_failures
        # in each statistic above), never dropped
        "failures": {"n": len(failures), "rows": failures},
        "c_r_over_c_d_by_type": {kind: {"value": fit.c_r_over_c_d, "basis": fit.basis, "c_d_rule": fit.c_d_rule}
                                 for kind, fit in calibration.by_type.items()},
        "choices": {
            "subsonic_c_d": "the calibrated type's C_R/C_D (subsonic-C_D fit) at every row, subsonic C_D: the paper's Figs. 4-5",
            "mach_c_d": "the calibrated type's C_R/C_D (C_D(Mach) fit) at every row, C_D(Mach): the paper's Fig. 6",
            "own_type": "each row's own type's C_R/C_D (calibration by_type, C_D(Mach)), in sample",
            "own_type_loo": "each row's own type's C_R/C_D fitted without the row (leave one out), C_D(Mach): "
                            "the residuals of metrics/model_form.json",
        },
    }
    units = {k: v for k, v in cmp.PREDICTION_UNITS.items() if k in predictions.columns}
    contract = calibration.to_dict()
    metadata = {
        "calibration": {**{k: contract[k] for k in ("c_d_rule", "c_d_subsonic", "rp_over_d0", "b_x", "b_r")},
                        **{f"c_r_over_c_d_{rule}_lsq": contract["fits"][rule]["c_r_over_c_d"]
                           for rule in ("subsonic", "mach_table")},
                        "c_r_over_c_d_subsonic_lsq_ci95": contract["fits"]["subsonic"]["c_r_over_c_d_ci95"]},
        "settings": {k: getattr(settings, k) for k in ("missing_k_p", "missing_mach", "subsonic_mach")},
        "log_ratio": "log(predicted / measured), natural logarithm",
    }
    with io.atomic_path(out_dir) as out:
        out.mkdir()
        io.write_parquet(out / "predictions.parquet", predictions, units=units, metadata=metadata)
        curves.inflation_time.to_csv(out / "fig4_curve.csv", index=False)
        curves.peak_force.to_csv(out / "fig6_curve.csv", index=False)
        for name, figure in figures.items():
            save_png(figure, out / name)
    io.write_json(metrics_path, metrics)
    io.write_json(model_form_path, model_form)
    dgb = statistics["t_inflation_subsonic_c_d"].get(settings.basis_type, {})
    return (
        f"compare: {metrics['n_predicted']} of {metrics['n_rows']} rows predicted; "
        f"{settings.basis_type} t_i* log ratio mean {dgb.get('mean_log_ratio', float('nan')):+.3f} "
        f"std {dgb.get('std_log_ratio', float('nan')):.3f}; {settings.basis_type} symmetric band "
        f"exp(|m| + {settings.k_sigma:g} s) t_i* {bands['t_inflation']:.3f}, f_x0 {bands['fx_max']:.3f} "
        f"(not a design load's factor: those are per type, {model_form_path}); {len(failures)} failure(s); "
        f"design load available for {', '.join(k for k, v in model_form['types'].items() if v['design_load_available']) or 'no type'}"
        f" -> {out_dir}, {metrics_path}, {model_form_path}"
    )
