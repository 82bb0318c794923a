"""Comparison of the inflation model [1] with the test data of Table 1 (the paper's
Figs. 4, 5 and 6).

The model is run at every test condition (k_t and k_p as given, k_c = k_p / 2) with the
calibrated C_R / C_D and the drag coefficient taken two ways:

- ``subsonic_c_d``: the subsonic C_D of the parachute type, at every Mach number: the
  paper's approach for the inflation times of Figs. 4-5 ("the inflation times predicted
  with subsonic force coefficients are in close agreement with data taken over a wide
  Mach number range" [1]);
- ``mach_c_d``: C_D(Mach) of the type from the drag table (:mod:`pipeline.coefficients`),
  the paper's "Mach number correction" of the forces in Fig. 6 [1].

C_R = (C_R / C_D) C_D in both, with the ratio fitted under that C_D rule (:data:`CHOICE_RULES`;
``mach_c_d`` is the Monte Carlo's). C_D is on pi R_p^2 with the calibration's R_p / D_0
(:func:`pipeline.coefficients.projected_area_drag_coefficient`).

Assumptions where Table 1 lacks an input (each recorded per row in ``assumptions``):

- No k_p (the three extended-skirt rows, typical averages of French [2]): k_p is taken as
  ``missing_k_p``, by default 0.09, the k_p of Table 1's low-altitude drops of canopies of
  the same size (rows 9-10: 9.14 m disk-gap-band, k_p = 0.09; the extended-skirt canopies
  are 9.4-10.7 m and were tested near sea level too). A fixed k_p rather than a fixed
  k_p / k_t, because a sea-level k_p depends on the canopy, not on the payload: a ratio
  would give the k_t = 4.6 row a parachute of about 110 kg. At these small k_t the force
  depends on k_p only weakly. With ``missing_k_p`` None the rows are not predicted
  (status ``no_k_p``) and keep their measured values.
- No Mach number (the same rows): subsonic (``missing_mach``, default 0), since the
  extended skirt is a subsonic parachute and the drag table holds only subsonic values
  for it.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] French, K. E., "Model Law for Parachute Opening Shock", AIAA Journal, Vol. 2,
   No. 12, 1964, pp. 2226-2228.
.. [3] Oberkampf, W. L. and Roy, C. J., "Verification and Validation in Scientific
   Computing", Cambridge University Press, 2010, Ch. 13 (model-form uncertainty from
   validation residuals).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pipeline.analysis.calibration import c_d_under_rule
from pipeline.coefficients import PARACHUTE_TYPES
from pipeline.contracts.calibration import Calibration
from pipeline.errors import InputError
from pipeline.params import settings_from_params
from pipeline.model import inflate_batch

#: The two drag-coefficient choices, by suffix, and the calibration's C_D rule of each.
C_D_CHOICES: tuple[str, ...] = ("subsonic_c_d", "mach_c_d")
CHOICE_RULES: dict[str, str] = {"subsonic_c_d": "subsonic", "mach_c_d": "mach_table"}
QUANTITIES: tuple[str, ...] = ("t_inflation", "fx_max")
#: The per-type C_R / C_D choices (C_D(Mach), each type's own fit, ``calibration.by_type``):
#: in sample, and leave one out (each row predicted with the fit without it).
OWN_TYPE_CHOICES: tuple[str, ...] = ("own_type", "own_type_loo")
ALL_CHOICES: tuple[str, ...] = C_D_CHOICES + OWN_TYPE_CHOICES

#: Columns of the predictions table, with units ("1": dimensionless).
PREDICTION_UNITS: dict[str, str] = {
    "row": "1",
    "d0_m": "m", "altitude_m": "m", "mach": "1", "mach_used": "1", "k_t": "1", "k_p": "1",
    "k_p_used": "1", "k_c": "1", "c_r_over_c_d": "1", **{f"c_r_over_c_d_{c}": "1" for c in ALL_CHOICES},
    "c_d_subsonic_c_d": "1", "c_d_mach_c_d": "1",
    "t_inflation_measured": "1", "fx_max_measured": "1",
    **{f"{q}_{c}": "1" for q in QUANTITIES for c in ALL_CHOICES},
    **{f"log_ratio_{q}_{c}": "1" for q in QUANTITIES for c in ALL_CHOICES},
}


@dataclass(frozen=True)
class CompareSettings:
    """Settings of the comparison (the ``compare`` section of params.yaml).

    Attributes
    ----------
    missing_k_p : k_p for rows without one [-]; None to leave them unpredicted.
    missing_mach : Mach number for rows without one [-]; None to leave their
        ``mach_c_d`` prediction out.
    subsonic_mach : Mach number of the subsonic C_D of each type [-].
    k_sigma : the multiple of the residual standard deviation in the symmetric band factor.
    k_t_split : k_t dividing the low- and high-k_t force factors [-].
    basis_type : parachute type whose residuals set the symmetric band factor.
    k_p_min, k_p_max, n_k_p : the Fig. 4/5 curve's k_p range and size [-].
    k_t_min, k_t_max, n_k_t : the Fig. 6 curves' k_t range and size [-].
    fig6_machs : Mach numbers of the Fig. 6 curves [-] (C_D from the ``fig6_type`` table).
    fig6_type : parachute type of the Fig. 6 curves' C_D.
    fig6_k_p_over_k_t : k_p / k_t of the Fig. 6 curves [-]; None for the median over the
        rows of ``fig6_type`` with finite k_t and a k_p.
    min_force_tests : the fewest finite force tests of a type for a design load
        (:mod:`pipeline.analysis.evidence`, which says why 3).
    reconstruction_bounds : search range of a test's reconstructed C_R / C_D [-]; the
        canopy stays open only above C_R / C_D ~ 0.538 (Eq. 9 at steady state).
    price_of_evidence_max_tests : the largest number of tests of ``price_of_evidence``.

    No defaults: params.yaml is the one home of every value (a missing key is refused).
    """

    missing_k_p: float | None
    missing_mach: float | None
    subsonic_mach: float
    k_sigma: float
    k_t_split: float
    basis_type: str
    k_p_min: float
    k_p_max: float
    n_k_p: int
    k_t_min: float
    k_t_max: float
    n_k_t: int
    fig6_machs: tuple[float, ...]
    fig6_type: str
    fig6_k_p_over_k_t: float | None
    min_force_tests: int
    reconstruction_bounds: tuple[float, float]
    price_of_evidence_max_tests: int

    @classmethod
    def from_params(cls, params: Mapping[str, Any], origin: str = "params") -> CompareSettings:
        """Settings from a params mapping; unknown keys and bad values raise InputError."""
        settings = settings_from_params(cls, dict(params), "compare", origin)
        for key in ("n_k_p", "n_k_t"):
            if getattr(settings, key) < 2:
                raise InputError(f"{origin}: compare.{key}: expected an integer >= 2")
        for key in ("basis_type", "fig6_type"):
            if getattr(settings, key) not in PARACHUTE_TYPES:
                raise InputError(f"{origin}: compare.{key}: unknown parachute type {getattr(settings, key)!r}")
        for key in ("k_p_min", "k_p_max", "k_t_min", "k_t_max", "k_sigma", "k_t_split"):
            if not getattr(settings, key) > 0:
                raise InputError(f"{origin}: compare.{key}: expected > 0")
        if settings.min_force_tests < 2:
            raise InputError(f"{origin}: compare.min_force_tests: expected an integer >= 2")
        lo, hi = settings.reconstruction_bounds
        if not 0 < lo < hi:
            raise InputError(f"{origin}: compare.reconstruction_bounds: expected 0 < lower < upper, "
                             f"got {settings.reconstruction_bounds}")
        if settings.price_of_evidence_max_tests < 2:
            raise InputError(f"{origin}: compare.price_of_evidence_max_tests: expected an integer >= 2")
        if settings.missing_k_p is not None and not settings.missing_k_p > 0:
            raise InputError(f"{origin}: compare.missing_k_p: expected > 0 or null")
        return settings


def _c_d(parachute_type: str, mach: float, calibration: Calibration, settings: CompareSettings) -> float:
    """C_D of a row at ``mach`` on the calibration's projected area (the calibrated type
    with its own subsonic C_D)."""
    rule = "subsonic" if mach == settings.subsonic_mach else "mach_table"
    own = calibration.c_d_subsonic if parachute_type == calibration.parachute_type else None
    return float(c_d_under_rule(rule, parachute_type, np.array([mach]), calibration.rp_over_d0,
                                settings.subsonic_mach, own)[0])


def _assumed_inputs(rows: pd.DataFrame, settings: CompareSettings) -> tuple[np.ndarray, np.ndarray, list[list[str]]]:
    """k_p and Mach number of each row, the settings' values where the table has none,
    and the assumptions made, row by row."""
    k_p_used = rows["k_p"].to_numpy(float).copy()
    mach_used = rows["mach"].to_numpy(float).copy()
    notes: list[list[str]] = [[] for _ in range(len(rows))]
    for i in range(len(rows)):
        if not np.isfinite(k_p_used[i]) and settings.missing_k_p is not None:
            k_p_used[i] = settings.missing_k_p
            notes[i].append(f"k_p = {settings.missing_k_p:g} assumed (no k_p in the table)")
        if not np.isfinite(mach_used[i]) and settings.missing_mach is not None:
            mach_used[i] = settings.missing_mach
            notes[i].append(f"Mach {settings.missing_mach:g} assumed (no Mach number in the table)")
    return k_p_used, mach_used, notes


def run_model_rows(cases: pd.DataFrame, runnable: np.ndarray) -> pd.DataFrame:
    """The model's status, t_i* and f_x0 (NaN unless inflated) for the runnable cases;
    ``not_run`` for the others."""
    result = pd.DataFrame({"status": ["not_run"] * len(cases), "t_inflation": np.nan, "fx_max": np.nan})
    if runnable.any():
        ran = inflate_batch(cases[runnable].reset_index(drop=True))
        idx = np.flatnonzero(runnable)
        result.loc[idx, "status"] = ran["status"].to_numpy()
        inflated = ran["status"].to_numpy() == "inflated"
        result.loc[idx, "t_inflation"] = np.where(inflated, ran["t_inflation"].to_numpy(float), np.nan)
        result.loc[idx, "fx_max"] = np.where(inflated, ran["fx_max"].to_numpy(float), np.nan)
    return result


def predict_table(
    table: pd.DataFrame,
    calibration: Calibration,
    settings: CompareSettings,
) -> pd.DataFrame:
    """The model at every row of the test-data table, with both C_D choices.

    Parameters
    ----------
    table : the ingested test data (columns of :data:`pipeline.testdata.OUTPUT_COLUMNS`).
    calibration : the calibration (the fit of each choice's C_D rule, ``c_d_subsonic``,
        ``rp_over_d0``, ``k_c_over_k_p`` and
        :meth:`~pipeline.contracts.calibration.Calibration.model_inputs` are used).
    settings : see :class:`CompareSettings`.

    Returns
    -------
    DataFrame, one row per table row in table order (none dropped): the identifying and
    measured columns, ``k_p_used``, ``mach_used``, ``k_c``, ``c_r_over_c_d`` (subsonic fit),
    ``c_r_over_c_d_<choice>``, ``c_d_<choice>``, ``status`` (``predicted``,
    ``predicted_with_assumptions``, ``no_k_p``, ``model_failed``), ``assumptions``, ``model_status_<choice>``,
    ``t_inflation_<choice>`` and ``fx_max_<choice>`` (the model's t_i* and f_x0) and
    ``log_ratio_<q>_<choice>`` = log(predicted / measured) (NaN without a measurement or
    without a prediction: :func:`failed` tells the two apart). The choices are those of
    :data:`ALL_CHOICES`: the calibrated type's fit under each C_D rule applied to every row
    (the paper's figures), and each row's own type's fit (``calibration.by_type``, C_D(Mach))
    in sample (``own_type``) and without the row (``own_type_loo``), with
    ``c_r_over_c_d_basis_own_type`` saying whether the type's value is its own or pooled.
    """
    needed = ("row", "source", "parachute_type", "mach", "k_t", "k_p", "t_inflation", "fx_max")
    missing = [name for name in needed if name not in table.columns]
    if missing:
        raise InputError(f"test-data table: missing column {missing[0]!r}")
    ratio = {choice: calibration.fit(rule).c_r_over_c_d for choice, rule in CHOICE_RULES.items()}
    k_c_over_k_p = calibration.k_c_over_k_p
    model_inputs = calibration.model_inputs()

    out = pd.DataFrame({
        "source": table["source"].astype(str).to_numpy(),
        "row": table["row"].to_numpy(),
        "parachute_type": table["parachute_type"].astype(str).to_numpy(),
    })
    for name in ("d0_m", "altitude_m", "reference", "typical_average"):
        if name in table.columns:
            out[name] = table[name].to_numpy()
    out["mach"] = table["mach"].to_numpy(float)
    out["k_t"] = table["k_t"].to_numpy(float)
    out["k_p"] = table["k_p"].to_numpy(float)
    out["t_inflation_measured"] = table["t_inflation"].to_numpy(float)
    out["fx_max_measured"] = table["fx_max"].to_numpy(float)

    n = len(out)
    k_p_used, mach_used, notes = _assumed_inputs(out, settings)
    types = out["parachute_type"].to_numpy()
    c_d = {
        "subsonic_c_d": np.array([_c_d(t, settings.subsonic_mach, calibration, settings) for t in types]),
        "mach_c_d": np.array([
            _c_d(t, m, calibration, settings) if np.isfinite(m) else math.nan for t, m in zip(types, mach_used)
        ]),
    }
    # Each type's own C_R / C_D (C_D(Mach), the Monte Carlo's rule): in sample, and fitted
    # without the row itself (leave one out).
    own = [calibration.type_fit(t) for t in types]
    ratio["own_type"] = np.array([fit.c_r_over_c_d for fit in own])
    ratio["own_type_loo"] = np.array([fit.leave_one_out_value(src, int(row))
                                      for fit, src, row in zip(own, out["source"], out["row"])])
    c_d["own_type"] = c_d["own_type_loo"] = c_d["mach_c_d"]
    out["k_p_used"] = k_p_used
    out["mach_used"] = mach_used
    out["k_c"] = k_c_over_k_p * k_p_used
    out["c_r_over_c_d"] = calibration.lsq.c_r_over_c_d
    for choice in ALL_CHOICES:
        out[f"c_r_over_c_d_{choice}"] = ratio[choice]
    out["c_r_over_c_d_basis_own_type"] = [fit.basis for fit in own]

    k_t = out["k_t"].to_numpy(float)
    frames = []
    for choice in ALL_CHOICES:
        cases = model_cases(k_t, k_p_used, c_d[choice], ratio[choice], k_c_over_k_p, model_inputs)
        runnable = np.isfinite(k_p_used) & np.isfinite(c_d[choice]) & ~np.isnan(k_t) & np.isfinite(cases["c_r"])
        frames.append((choice, run_model_rows(cases, runnable)))
        if choice in C_D_CHOICES:
            out[f"c_d_{choice}"] = c_d[choice]

    status = []
    for i in range(n):
        if not np.isfinite(k_p_used[i]):
            status.append("no_k_p")
        elif any(result["status"].iat[i] not in ("inflated", "not_run") for _, result in frames):
            status.append("model_failed")
        elif notes[i]:
            status.append("predicted_with_assumptions")
        else:
            status.append("predicted")
    out["status"] = status
    out["assumptions"] = ["; ".join(note) for note in notes]
    for choice, result in frames:
        out[f"model_status_{choice}"] = result["status"].to_numpy()
    for choice, result in frames:
        for q in QUANTITIES:
            out[f"{q}_{choice}"] = result[q].to_numpy(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        for q in QUANTITIES:
            for choice in ALL_CHOICES:
                out[f"log_ratio_{q}_{choice}"] = np.log(out[f"{q}_{choice}"] / out[f"{q}_measured"])
    return out


def model_cases(k_t: np.ndarray, k_p: np.ndarray, c_d: np.ndarray, c_r_over_c_d: np.ndarray | float,
                k_c_over_k_p: float, model_inputs: Mapping[str, float]) -> pd.DataFrame:
    """The model's cases at test conditions: k_c = (k_c / k_p) k_p, C_R = (C_R / C_D) C_D,
    the other inputs (b_x, b_r, froude, x0, r0) as given [-]; paper mode (the default)."""
    c_d = np.broadcast_to(np.asarray(c_d, dtype=float), np.shape(k_p))
    return pd.DataFrame({
        "k_t": k_t, "k_p": k_p, "k_c": k_c_over_k_p * np.asarray(k_p, dtype=float),
        "c_d": c_d, "c_r": np.asarray(c_r_over_c_d, dtype=float) * c_d, **model_inputs,
    })


def measured(predictions: pd.DataFrame, quantity: str) -> np.ndarray:
    """True where a row has a measurement of ``quantity`` (finite and positive)."""
    values = predictions[f"{quantity}_measured"].to_numpy(float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(values) & (values > 0)


def failed(predictions: pd.DataFrame, quantity: str, choice: str) -> np.ndarray:
    """True where a row has a measurement of ``quantity`` that the model does not predict
    under ``choice`` (no finite prediction: not run, or the canopy did not inflate): a
    failure of the model, never a row without evidence."""
    return measured(predictions, quantity) & ~np.isfinite(predictions[f"{quantity}_{choice}"].to_numpy(float))


def failure_reason(status: str, assumptions: str = "") -> str:
    """Why the model gave no prediction, from its status."""
    if status == "not_run":
        return "the model was not run (an input it needs is missing: k_p, Mach number or the type's C_R / C_D)"
    return f"the model did not inflate (status {status})" + (f"; {assumptions}" if assumptions else "")


def failures(predictions: pd.DataFrame, choice: str) -> list[dict[str, Any]]:
    """Every row with a measurement the model does not predict under ``choice``, by
    quantity: ``source``, ``row``, ``parachute_type``, ``quantity``, ``choice``, ``reason``."""
    out = []
    for q in QUANTITIES:
        for i in np.flatnonzero(failed(predictions, q, choice)):
            row = predictions.iloc[i]
            out.append({"source": str(row["source"]), "row": int(row["row"]), "parachute_type": str(row["parachute_type"]),
                        "quantity": q, "choice": choice,
                        "reason": failure_reason(str(row[f"model_status_{choice}"]), str(row.get("assumptions", "")))})
    return out


def log_ratio_statistics(values: np.ndarray, n_failures: int = 0) -> dict[str, float]:
    """Count, mean and standard deviation (n - 1) of the finite values [-], and the count
    of the failures beside them.

    Parameters
    ----------
    values : log(predicted / measured) [-]; a non-finite value is a row without this
        evidence (no measurement) unless it is counted in ``n_failures``.
    n_failures : rows with a measurement that the model did not predict (:func:`failed`):
        they have no finite ratio but are evidence against the model, so they are
        counted, never dropped.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return {
        "n": int(v.size),
        "mean_log_ratio": float(np.mean(v)) if v.size else math.nan,
        "std_log_ratio": float(np.std(v, ddof=1)) if v.size > 1 else math.nan,
        "n_failures": int(n_failures),
    }


def residual_statistics(predictions: pd.DataFrame, basis_type: str = "disk_gap_band") -> dict[str, Any]:
    """Statistics of log(predicted / measured) per parachute type, for the other types
    pooled (``other_types``) and for all rows (``all``), with the failures counted.

    Returns
    -------
    dict keyed ``<quantity>_<choice>`` (e.g. ``t_inflation_subsonic_c_d``; the choices of
    :data:`ALL_CHOICES`), each a dict of type -> :func:`log_ratio_statistics` (types with
    at least one value or failure only).
    """
    out: dict[str, Any] = {}
    types = predictions["parachute_type"].to_numpy()
    for q in QUANTITIES:
        for choice in ALL_CHOICES:
            values = predictions[f"log_ratio_{q}_{choice}"].to_numpy(float)
            failing = failed(predictions, q, choice)
            block: dict[str, Any] = {}
            for kind in PARACHUTE_TYPES:
                mine = types == kind
                stats = log_ratio_statistics(values[mine], int(failing[mine].sum()))
                if stats["n"] or stats["n_failures"]:
                    block[kind] = stats
            other = types != basis_type
            block["other_types"] = log_ratio_statistics(values[other], int(failing[other].sum()))
            block["all"] = log_ratio_statistics(values, int(failing.sum()))
            out[f"{q}_{choice}"] = block
    return out


def symmetric_band_factor(log_ratios: np.ndarray, k_sigma: float = 2.0, n_failures: int = 0) -> float:
    """The symmetric band factor F = exp(|mean| + k_sigma std) of the residuals.

    With residuals r = log(predicted / measured) ~ N(mu, sigma^2), the band
    [prediction / F, prediction F] holds the measurement with probability at least
    P(|z| <= k_sigma) (0.954 for k_sigma = 2) whatever the sign of the bias mu: each
    tail beyond |mu| + k sigma is at most that of a centred normal. It is thus a
    symmetric, bias-including factor in the spirit of a validation uncertainty [3], to
    multiply and divide a prediction by. The sample mean and standard deviation (n - 1)
    of a few points are themselves uncertain (the standard deviation of 8-10 points by
    about +-25 %), so the factor is an estimate of the model's accuracy, not a bound.

    Parameters
    ----------
    log_ratios : log(predicted / measured) [-]; non-finite values are ignored.
    k_sigma : multiple of the standard deviation [-].
    n_failures : rows the model failed to predict; with any, there is no factor (a
        failure has no finite residual, and the factor of the others would flatter it).

    Returns
    -------
    float: F >= 1 [-]; NaN with fewer than two values or with a failure.
    """
    s = log_ratio_statistics(log_ratios)
    if s["n"] < 2 or n_failures:
        return math.nan
    return float(math.exp(abs(s["mean_log_ratio"]) + k_sigma * s["std_log_ratio"]))


def symmetric_band_factors(
    predictions: pd.DataFrame,
    basis_type: str = "disk_gap_band",
    k_sigma: float = 2.0,
    k_t_split: float = 10.0,
) -> dict[str, float]:
    """:func:`symmetric_band_factor` of the ``basis_type`` rows, for t_i* and f_x0.

    A band of the compare stage (``comparison.json`` ``symmetric_band_factor``): not the
    per-case force factor of the Monte Carlo (the results' ``model_form_factor``, drawn
    from each type's evidence in ``model_form.json``).

    ``t_inflation`` uses the subsonic C_D (the paper's Figs. 4-5) and ``fx_max`` C_D(Mach)
    (Fig. 6, the Monte Carlo's rule), each with the C_R / C_D fitted under that rule; the
    other two combinations are given too. The basis is the disk-gap-band rows, the data the
    model is calibrated and claimed for [1]; the other types inflate more slowly from their
    porosity, which the model does not contain: a bias of applicability, not the model's
    scatter for the type it is calibrated on. The f_x0 factor (C_D(Mach)) is also given for
    k_t >= ``k_t_split`` (``fx_max_high_k_t``: flights and wind tunnels, hardly decelerating
    during inflation) and below it (``fx_max_low_k_t``: low-altitude drops). A factor whose
    rows hold a failure of the model (:func:`failed`) is NaN: there is none.
    """
    basis = predictions[predictions["parachute_type"] == basis_type]
    high = basis["k_t"].to_numpy(float) >= k_t_split
    out: dict[str, float] = {"k_sigma": float(k_sigma)}

    def factor(quantity: str, choice: str, rows: np.ndarray | slice = slice(None)) -> float:
        return symmetric_band_factor(basis[f"log_ratio_{quantity}_{choice}"].to_numpy(float)[rows], k_sigma,
                                 int(failed(basis, quantity, choice)[rows].sum()))

    out["t_inflation"] = factor("t_inflation", "subsonic_c_d")
    out["fx_max"] = factor("fx_max", "mach_c_d")
    out["t_inflation_mach_c_d"] = factor("t_inflation", "mach_c_d")
    out["fx_max_subsonic_c_d"] = factor("fx_max", "subsonic_c_d")
    out["k_t_split"] = float(k_t_split)
    out["fx_max_high_k_t"] = factor("fx_max", "mach_c_d", high)
    out["fx_max_low_k_t"] = factor("fx_max", "mach_c_d", ~high)
    return out
