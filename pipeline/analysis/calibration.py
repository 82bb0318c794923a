"""Calibration of the radial-force coefficient ratio C_R / C_D on measured inflation times.

The model of [1] has one coefficient that no handbook gives, the radial force coefficient
C_R of Eq. 5. The paper fixed the ratio C_R / C_D = 0.77 "to fit the low-altitude subsonic
data" of the disk-gap-band (DGB) parachute, the wind-tunnel point of Table 1 at
k_p = 0.14 (row 8), and kept every other coefficient at its parametric-study value
(B_x = 0.5, B_r = 1, Fr = 100, x0 = 1.5 / 0.35, r_c(0) = 0.25, k_c = k_p / 2) [1]. This
module repeats that fit and adds a statistical one, with the estimators of
:mod:`pipeline.stats.fitting`:

- the paper's fit, a root of t_i*(C_R / C_D) = t_i* measured at one point
  (:func:`~pipeline.stats.fitting.fit_single_point`); its interval propagates a stated
  per-point scatter of log t_i*, since one point has no scatter of its own;
- least squares on the log residuals r_i = log(t_i*,model / t_i*,measured) over all
  points, with its profile-likelihood interval (F form by default [2]) and the pairs
  bootstrap beside it (with a handful of points its percentile interval is known to be
  too narrow, so it is a check, not the interval of record [3]).

Residuals are taken on log t_i*: the test scatter in Table 1 grows with the time itself
("small absolute measurement errors could result in large relative errors" [1]), so a
multiplicative (lognormal) error is the natural model, and it makes the fit independent
of the units of time.

The estimators take a *log model*: a callable mapping an array of m values of C_R / C_D
to an (m, n) array of log t_i* at the n points (NaN where the canopy does not open);
:class:`pipeline.analysis.inflation_time.InflationTimeModel` is the inflation model in
that form.

C_D is on the model's projected area pi R_p^2 with R_p = ``rp_over_d0`` D_0 (0.35, the
paper's, the basis of Table 1's dimensionless groups): the drag table's C_D converted by
:func:`pipeline.coefficients.projected_area_drag_coefficient`. C_R / C_D is fitted under
each C_D rule of :data:`pipeline.contracts.calibration.C_D_RULES` (:func:`c_d_under_rule`):
``subsonic`` (the paper's fit of the inflation times) and ``mach_table`` (C_D(Mach), the
rule of the Monte Carlo and of the force comparison), each with its own intervals.
Every other parachute type is calibrated on its own rows, under ``mach_table``
(:mod:`pipeline.analysis.type_calibration`, the contract's ``by_type``).
:func:`calibrate` gives the calibration of record, a
:class:`pipeline.contracts.calibration.Calibration`; :func:`run_calibration` is the
calibrate stage.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Bates, D. M. and Watts, D. G., "Nonlinear Regression Analysis and Its
   Applications", Wiley, 1988, Sec. 6.1 (profile t and the F-based likelihood region).
.. [3] Efron, B. and Tibshirani, R. J., "An Introduction to the Bootstrap", Chapman and
   Hall, 1993, Ch. 9 (bootstrapping pairs) and Ch. 13 (percentile intervals).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.coefficients import PARACHUTE_TYPES, area_ratio, projected_area_drag_coefficient
from pipeline.contracts.calibration import (
    C_D_RULES,
    AnchorPoint,
    BootstrapSummary,
    BrTradeEntry,
    Calibration,
    CalibrationPoint,
    Interval,
    RuleFit,
)
from pipeline.errors import InputError, require_upstream
from pipeline.analysis.inflation_time import InflationConditions, InflationTimeModel
from pipeline.model import PAPER_C_R_OVER_C_D
from pipeline.params import load_params, settings_from_params
from pipeline.stats.fitting import (
    LeastSquaresFit,
    bootstrap_fits,
    fit_single_point,
    least_squares,
    percentile_interval,
    profile_interval,
    profile_threshold,
    single_point_interval,
    weighted_rss,
)


@dataclass(frozen=True)
class CalibrationSettings:
    """Settings of :func:`calibrate` (the ``calibration`` section of params.yaml).

    Attributes
    ----------
    parachute_type : type whose inflation times are fitted; the paper's DGB.
    anchor_source, anchor_row : the point of the paper-style single-point fit, Table 1
        row 8 (the low-altitude subsonic DGB wind-tunnel test, k_p = 0.14).
    c_d : subsonic drag coefficient on the model's projected area [-]; None for the drag
        table's value of the type at ``subsonic_mach``, on pi (``rp_over_d0`` D_0)^2.
    subsonic_mach : Mach number of the subsonic C_D [-].
    rp_over_d0 : R_p / D_0 of the test data's dimensionless groups [-]; the paper's 0.35.
    k_c_over_k_p, b_x, b_r, froude, x0, r0 : the model's other inputs [-].
    bounds : search range of C_R / C_D [-].
    level : confidence level of the intervals.
    profile_method : ``"f"`` or ``"lr"``.
    n_bootstrap, seed : pairs bootstrap.
    b_r_trade : B_r values of the B_r - C_R / C_D trade [-].
    min_time_tests : the fewest rows with a time for which a type's C_R / C_D is fitted on
        its own rows (:func:`type_calibrations`); 3, so that the fit's own scatter has 2
        degrees of freedom (with 2 rows the F(1, 1) profile interval is useless, with 1
        there is no scatter at all).

    No defaults: params.yaml is the one home of every value (a missing key is refused).
    """

    parachute_type: str
    anchor_source: str
    anchor_row: int
    c_d: float | None
    subsonic_mach: float
    rp_over_d0: float
    k_c_over_k_p: float
    b_x: float
    b_r: float
    froude: float
    x0: float
    r0: float
    bounds: tuple[float, float]
    level: float
    profile_method: str
    n_bootstrap: int
    seed: int
    b_r_trade: tuple[float, ...]
    min_time_tests: int

    @classmethod
    def from_params(cls, params: Mapping[str, Any], origin: str = "params") -> CalibrationSettings:
        """Settings from a params mapping; unknown keys and bad values raise InputError."""
        settings = settings_from_params(cls, dict(params), "calibration", origin)
        if settings.parachute_type not in PARACHUTE_TYPES:
            raise InputError(f"{origin}: calibration.parachute_type: unknown type {settings.parachute_type!r}")
        lo, hi = settings.bounds
        if not 0 < lo < hi:
            raise InputError(f"{origin}: calibration.bounds: expected 0 < lower < upper, got {settings.bounds}")
        if not 0 < settings.level < 1:
            raise InputError(f"{origin}: calibration.level: expected a fraction in (0, 1)")
        if settings.profile_method not in ("f", "lr"):
            raise InputError(f"{origin}: calibration.profile_method: expected 'f' or 'lr'")
        if settings.n_bootstrap < 10:
            raise InputError(f"{origin}: calibration.n_bootstrap: expected at least 10")
        if settings.c_d is not None and not settings.c_d > 0:
            raise InputError(f"{origin}: calibration.c_d: expected > 0 or null")
        if settings.min_time_tests < 2:
            raise InputError(f"{origin}: calibration.min_time_tests: expected an integer >= 2")
        if not 0 < settings.rp_over_d0 <= 0.5:
            raise InputError(f"{origin}: calibration.rp_over_d0: expected a number in (0, 0.5]")
        return settings


def c_d_under_rule(
    rule: str,
    parachute_type: str,
    mach: np.ndarray,
    rp_over_d0: float,
    subsonic_mach: float = 0.0,
    c_d: float | None = None,
) -> np.ndarray:
    """C_D of each point under a C_D rule, on the projected area pi (``rp_over_d0`` D_0)^2.

    Parameters
    ----------
    rule : ``"subsonic"`` (the type's C_D at ``subsonic_mach`` at every point) or
        ``"mach_table"`` (C_D at each point's Mach number; ``subsonic_mach`` where it has
        none).
    parachute_type : the type of the drag table.
    mach : Mach number of each point [-] (NaN: none).
    rp_over_d0 : R_p / D_0 [-].
    subsonic_mach : Mach number of the subsonic C_D [-].
    c_d : a subsonic C_D [-] that replaces the table's in ``subsonic`` and at points
        without a Mach number; None for the table's.

    Returns
    -------
    numpy.ndarray: C_D [-], one per point.
    """
    mach = np.atleast_1d(np.asarray(mach, dtype=float))
    subsonic = float(projected_area_drag_coefficient(parachute_type, subsonic_mach, rp_over_d0)) if c_d is None \
        else float(c_d)
    if rule == "subsonic":
        return np.full(mach.shape, subsonic)
    if rule == "mach_table":
        known = np.isfinite(mach)
        table = projected_area_drag_coefficient(parachute_type, np.where(known, mach, subsonic_mach), rp_over_d0)
        return np.where(known, table, subsonic)
    raise ValueError(f"unknown C_D rule {rule!r}; known: {', '.join(C_D_RULES)}")


def _check_table(table: pd.DataFrame, origin: str) -> None:
    needed = ("row", "source", "parachute_type", "mach", "k_t", "k_p", "t_inflation")
    missing = [name for name in needed if name not in table.columns]
    if missing:
        raise InputError(f"{origin}: missing column {missing[0]!r}; expected the columns of the ingest stage")


def calibration_rows(table: pd.DataFrame) -> pd.DataFrame:
    """The rows that may calibrate the model: ``role`` "calibrate" (the ``testdata``
    section of params.yaml, recorded by the ingest stage); every row of a table that has
    no ``role`` column. Rows held out to validate the model never enter a fit."""
    if "role" not in table.columns:
        return table
    return table[table["role"].astype(str) == "calibrate"]


def inflation_time_points(table: pd.DataFrame, parachute_type: str, origin: str = "table") -> pd.DataFrame:
    """The rows of ``parachute_type`` with a measured t_i* and a k_p (k_t as given).

    Returns
    -------
    DataFrame: the rows, in table order.
    """
    _check_table(table, origin)
    kind = table["parachute_type"].astype(str) == parachute_type
    t = table["t_inflation"].to_numpy(float)
    k_p = table["k_p"].to_numpy(float)
    k_t = table["k_t"].to_numpy(float)
    usable = kind.to_numpy() & np.isfinite(t) & (t > 0) & np.isfinite(k_p) & ~np.isnan(k_t)
    return table[usable]




@dataclass(frozen=True)
class CalibrationResult:
    """Result of :func:`calibrate`.

    Attributes
    ----------
    calibration : the contract written to ``metrics/calibration.json``.
    profile : DataFrame over a grid of C_R / C_D: ``c_r_over_c_d``, ``rss`` and
        ``log_residual_std`` = (RSS / (n - 1))^(1/2) of the least-squares fit, and the
        ``threshold_rss`` of the profile interval.
    replicates : the bootstrap replicates of the least-squares C_R / C_D.
    """

    calibration: Calibration
    profile: pd.DataFrame = field(repr=False)
    replicates: np.ndarray = field(repr=False)


def _b_r_trade(
    settings: CalibrationSettings, conditions: InflationConditions, y: np.ndarray, anchor: int
) -> tuple[BrTradeEntry, ...]:
    """Least-squares and single-point C_R / C_D at each B_r of ``settings.b_r_trade``."""
    trade = []
    for b_r in settings.b_r_trade:
        model = InflationTimeModel(replace(conditions, b_r=b_r))
        fit = least_squares(model, y, settings.bounds)
        try:
            single = fit_single_point(InflationTimeModel(model.conditions.subset([anchor])), y[anchor],
                                      settings.bounds)
        except ValueError:
            single = math.nan
        trade.append(BrTradeEntry(b_r, fit.estimate, fit.residual_std, single))
    return tuple(trade)


def _point_records(points: pd.DataFrame, y: np.ndarray, fit: LeastSquaresFit,
                   paper_residuals: np.ndarray) -> tuple[CalibrationPoint, ...]:
    """Each fitted point with its measured and fitted t_i* and its log residuals."""
    return tuple(
        CalibrationPoint(
            source=str(row["source"]), row=int(row["row"]), k_t=float(row["k_t"]),
            wind_tunnel=bool(np.isinf(row["k_t"])), k_p=float(row["k_p"]), mach=float(row["mach"]),
            t_inflation=float(row["t_inflation"]), t_inflation_model_lsq=float(math.exp(y[i] + fit.residuals[i])),
            log_residual_lsq=float(fit.residuals[i]), log_residual_paper=float(paper_residuals[i]),
        )
        for i, (_, row) in enumerate(points.iterrows())
    )


def _profile_frame(model: InflationTimeModel, y: np.ndarray, fit: LeastSquaresFit, profile: tuple[float, float],
                   settings: CalibrationSettings) -> pd.DataFrame:
    """RSS and s over a grid about the profile interval (the figure's left panel)."""
    lo, hi = settings.bounds
    grid = np.linspace(max(lo, profile[0] - 2.0 * (fit.estimate - profile[0])),
                       min(hi, profile[1] + 2.0 * (profile[1] - fit.estimate)), 121)
    grid_rss = weighted_rss(model, y, grid, np.ones_like(y))
    return pd.DataFrame({
        "c_r_over_c_d": grid,
        "rss": grid_rss,
        "log_residual_std": np.sqrt(grid_rss / (fit.n - 1)),
        "threshold_rss": profile_threshold(fit.rss, fit.n, settings.level, settings.profile_method),
    })


def _anchor_index(points: pd.DataFrame, settings: CalibrationSettings, origin: str) -> int:
    """Position in ``points`` of the single-point fit's anchor row."""
    s = settings
    anchor = points[(points["source"].astype(str) == s.anchor_source) & (points["row"] == s.anchor_row)]
    if len(anchor) != 1:
        raise InputError(
            f"{origin}: calibration anchor (source {s.anchor_source!r}, row {s.anchor_row}): "
            f"expected one {s.parachute_type} row with t_inflation and k_p"
        )
    return int(np.flatnonzero(points.index == anchor.index[0])[0])


def calibrate(table: pd.DataFrame, settings: CalibrationSettings, origin: str = "table") -> CalibrationResult:
    """The calibration of record: paper-style and least-squares C_R / C_D with intervals.

    Parameters
    ----------
    table : the ingested test data (columns of :data:`pipeline.testdata.OUTPUT_COLUMNS`);
        only its calibrate-role rows are fitted (:func:`calibration_rows`).
    settings : see :class:`CalibrationSettings`.
    origin : name of the table for messages.

    Returns
    -------
    CalibrationResult, whose ``calibration`` is the contract of ``metrics/calibration.json``
    (:class:`pipeline.contracts.calibration.Calibration`): the paper-style fit at the
    anchor point and its interval (from ``log_residual_std`` with n - 1 degrees of
    freedom), the least-squares fit with its profile and bootstrap intervals (all three
    under the ``subsonic`` C_D rule, the paper's), the model inputs held fixed, the B_r
    trade, each point's residuals, and ``fits``: the least-squares fit under each C_D rule
    (``mach_table`` is the one the Monte Carlo uses), each with its intervals.
    """
    s = settings
    points = inflation_time_points(calibration_rows(table), s.parachute_type, origin)
    if len(points) < 2:
        raise InputError(
            f"{origin}: {len(points)} {s.parachute_type} row(s) with t_inflation and k_p; "
            "the least-squares fit needs at least 2"
        )
    k = _anchor_index(points, s, origin)
    k_t = points["k_t"].to_numpy(float)
    k_p = points["k_p"].to_numpy(float)
    mach = points["mach"].to_numpy(float)
    y = np.log(points["t_inflation"].to_numpy(float))
    c_d = {rule: c_d_under_rule(rule, s.parachute_type, mach, s.rp_over_d0, s.subsonic_mach, s.c_d)
           for rule in C_D_RULES}
    base = InflationConditions(k_t=k_t, k_p=k_p, c_d=c_d["subsonic"], k_c_over_k_p=s.k_c_over_k_p, b_x=s.b_x,
                               b_r=s.b_r, froude=s.froude, x0=s.x0, r0=s.r0)
    model = InflationTimeModel(base)
    fits = {rule: _rule_fit(rule, InflationTimeModel(replace(base, c_d=c_d[rule])), y, s) for rule in C_D_RULES}
    record, fit, profile, replicates = fits["subsonic"]

    anchor_model = InflationTimeModel(base.subset([k]))
    single = fit_single_point(anchor_model, y[k], s.bounds)
    single_ci = single_point_interval(anchor_model, y[k], fit.residual_std, fit.n - 1, s.level, bounds=s.bounds)
    paper_residuals = model(np.array([PAPER_C_R_OVER_C_D]))[0] - y

    calibration = Calibration(
        c_r_over_c_d=single,
        c_r_over_c_d_ci95=Interval(*single_ci),
        n_points=int(fit.n),
        c_d_rule="subsonic",
        c_d_subsonic=float(c_d["subsonic"][0]),
        rp_over_d0=s.rp_over_d0,
        drag_table_area_ratio=area_ratio(),
        b_x=s.b_x, b_r=s.b_r, k_c_over_k_p=s.k_c_over_k_p, froude=s.froude, x0=s.x0, r0=s.r0,
        parachute_type=s.parachute_type,
        level=s.level,
        profile_method=s.profile_method,
        anchor=AnchorPoint(s.anchor_source, s.anchor_row, float(k_t[k]), bool(np.isinf(k_t[k])), float(k_p[k]),
                           float(math.exp(y[k])), fit.residual_std, int(fit.n - 1)),
        paper_c_r_over_c_d=PAPER_C_R_OVER_C_D,
        log_residual_std_paper=float(math.sqrt(np.sum(paper_residuals**2) / (fit.n - 1))),
        fits={rule: value[0] for rule, value in fits.items()},
        b_r_trade=_b_r_trade(s, base, y, k),
        rows=tuple(int(row) for row in points["row"]),
        points=_point_records(points, y, fit, paper_residuals),
        by_type=type_calibration.type_calibrations(table, s, origin),
        min_time_tests=s.min_time_tests,
    )
    return CalibrationResult(calibration, _profile_frame(model, y, fit, profile, s), replicates)


def _rule_fit(rule: str, model: InflationTimeModel, y: np.ndarray,
              settings: CalibrationSettings) -> tuple[RuleFit, LeastSquaresFit, tuple[float, float], np.ndarray]:
    """The least-squares fit under one C_D rule, its profile and bootstrap intervals.

    Returns
    -------
    (the contract's :class:`RuleFit`, the fit, its profile interval, the bootstrap replicates).
    """
    s = settings
    fit = least_squares(model, y, s.bounds)
    profile = profile_interval(model, y, fit, s.level, s.profile_method, bounds=s.bounds)
    replicates = bootstrap_fits(model, y, s.n_bootstrap, s.seed, s.bounds)
    record = RuleFit(
        c_d_rule=rule,
        c_r_over_c_d=fit.estimate,
        c_r_over_c_d_ci95=Interval(*profile),
        c_r_over_c_d_lr_ci95=Interval(*profile_interval(model, y, fit, s.level, "lr", bounds=s.bounds)),
        c_r_over_c_d_bootstrap_ci95=Interval(*percentile_interval(replicates, s.level)),
        bootstrap=BootstrapSummary(s.n_bootstrap, s.seed, float(np.median(replicates)),
                                   float(np.std(replicates, ddof=1))),
        log_residual_std=fit.residual_std,
        at_bound=fit.at_bound,
        c_d=tuple(float(v) for v in model.conditions.c_d),
    )
    return record, fit, profile, replicates


def read_table(path: str | Path) -> pd.DataFrame:
    """Read the ingested test-data table (Parquet written by the ``ingest`` stage).

    Raises
    ------
    InputError
        The file is missing or not a Parquet file, or it lacks a column the analysis needs.
    """
    path = require_upstream(path, "ingest", "the test-data table")
    return io.read_parquet_columns(path, ("row", "source", "parachute_type", "mach", "k_t", "k_p",
                                          "t_inflation", "fx_max"))




def run_calibration(
    table_path: str | os.PathLike,
    params_path: str | os.PathLike,
    out_path: str | os.PathLike,
    figure_path: str | os.PathLike | None = None,
) -> str:
    """The calibrate stage: fit, check and write ``metrics/calibration.json`` (and a figure).

    Parameters
    ----------
    table_path : the ingested test-data table (Parquet).
    params_path : params.yaml, whose ``calibration`` section gives the settings.
    out_path : the calibration JSON to write.
    figure_path : optional PNG of the profile, the residuals and the B_r trade.

    Returns
    -------
    str: a one-line summary of the fit.

    Raises
    ------
    InputError
        A bad table, bad settings, or a fit the later stages would refuse; nothing is
        written then.
    """
    settings = CalibrationSettings.from_params(load_params(params_path, "calibration"), origin=str(params_path))
    result = calibrate(read_table(table_path), settings, origin=str(table_path))
    c = result.calibration
    figure = None
    if figure_path:
        # matplotlib is imported only here, so that the command line starts quickly.
        from pipeline.analysis import figures

        figure = figures.calibration_figure(result.profile, c, result.replicates)
    c.to_json(out_path)
    if figure is not None:
        figures.save_png(figure, figure_path)
    sub, mach = c.fits["subsonic"], c.fits["mach_table"]
    lo, hi = sub.c_r_over_c_d_ci95.lower, sub.c_r_over_c_d_ci95.upper
    return (
        f"calibrate: C_R/C_D = {c.c_r_over_c_d:.4f} (row {settings.anchor_row}), "
        f"least squares {sub.c_r_over_c_d:.4f} [{lo:.4f}, {hi:.4f}] over "
        f"{c.n_points} points, s = {sub.log_residual_std:.4f} (subsonic C_D); "
        f"{mach.c_r_over_c_d:.4f} [{mach.c_r_over_c_d_ci95.lower:.4f}, {mach.c_r_over_c_d_ci95.upper:.4f}], "
        f"s = {mach.log_residual_std:.4f} (C_D(Mach)); by type: "
        + ", ".join(f"{k} {v.c_r_over_c_d:.4f} ({v.basis})" for k, v in c.by_type.items())
        + f" -> {out_path}"
    )


# At the end: the per-type fits use this module's settings and row selection.
from pipeline.analysis import type_calibration  # noqa: E402
