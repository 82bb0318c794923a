"""The model curves of the paper's Figs. 4-6 [1] and the counts of test points about them
(the compare stage's figures).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from pipeline.coefficients import projected_area_drag_coefficient
from pipeline.errors import InputError
from pipeline.model import inflate_batch
from pipeline.model.inputs import PAPER_RP_OVER_D0


def inflation_time_curves(
    k_p: np.ndarray,
    ratios: Mapping[str, float],
    c_d: float,
    k_c_over_k_p: float = 0.5,
    **model_inputs: float,
) -> pd.DataFrame:
    """The Fig. 4 curve, t_i* against k_p at k_t = inf, for several C_R / C_D.

    Parameters
    ----------
    k_p : parachute mass ratios [-].
    ratios : label -> C_R / C_D [-]; each gives a column ``t_inflation_<label>``.
    c_d : drag coefficient on S_p [-].
    k_c_over_k_p : k_c / k_p [-].
    model_inputs : b_x, b_r, froude, x0, r0 [-].

    Returns
    -------
    DataFrame: ``k_p`` and one t_i* column per label (NaN where the canopy did not open).
    """
    k_p = np.asarray(k_p, dtype=float)
    out = pd.DataFrame({"k_p": k_p})
    for label, ratio in ratios.items():
        cases = pd.DataFrame({
            "k_t": np.full(k_p.shape, np.inf), "k_p": k_p, "k_c": k_c_over_k_p * k_p,
            "c_d": c_d, "c_r": ratio * c_d, **model_inputs,
        })
        res = inflate_batch(cases, mode="paper")
        out[f"t_inflation_{label}"] = np.where(res["status"] == "inflated", res["t_inflation"], np.nan)
    return out


def mach_label(mach: float) -> str:
    """Column label of a Mach number: 1.5 -> ``m1_5``."""
    return "m" + f"{mach:g}".replace(".", "_")


def peak_force_curves(
    k_t: np.ndarray,
    k_p_over_k_t: float,
    machs: Sequence[float],
    c_r_over_c_d: float,
    parachute_type: str = "disk_gap_band",
    rp_over_d0: float = PAPER_RP_OVER_D0,
    k_c_over_k_p: float = 0.5,
    **model_inputs: float,
) -> pd.DataFrame:
    """The Fig. 6 curves, f_x0 against k_t, with C_D varied with Mach number.

    Parameters
    ----------
    k_t : total system mass ratios [-] (finite).
    k_p_over_k_t : k_p / k_t along the curves [-] (altitude changes both alike).
    machs : Mach numbers [-]; C_D of the ``parachute_type`` table on pi (``rp_over_d0`` D_0)^2.
    c_r_over_c_d : C_R / C_D [-], of a fit under C_D(Mach).
    parachute_type : type of the drag table.
    rp_over_d0 : R_p / D_0 [-].
    k_c_over_k_p : k_c / k_p [-].
    model_inputs : b_x, b_r, froude, x0, r0 [-].

    Returns
    -------
    DataFrame: ``k_t``, ``k_p``, and ``fx_max_<mach label>`` per Mach number (see
    :func:`mach_label`).
    """
    k_t = np.asarray(k_t, dtype=float)
    k_p = k_p_over_k_t * k_t
    out = pd.DataFrame({"k_t": k_t, "k_p": k_p})
    for mach in machs:
        c_d = float(projected_area_drag_coefficient(parachute_type, mach, rp_over_d0))
        cases = pd.DataFrame({
            "k_t": k_t, "k_p": k_p, "k_c": k_c_over_k_p * k_p, "c_d": c_d,
            "c_r": c_r_over_c_d * c_d, **model_inputs,
        })
        res = inflate_batch(cases, mode="paper")
        out[f"fx_max_{mach_label(mach)}"] = np.where(res["status"] == "inflated", res["fx_max"], np.nan)
    return out


def typical_k_p_over_k_t(table: pd.DataFrame, parachute_type: str = "disk_gap_band") -> float:
    """Median k_p / k_t over the rows of a type with finite k_t and a k_p [-]."""
    rows = table[table["parachute_type"].astype(str) == parachute_type]
    k_t = rows["k_t"].to_numpy(float)
    k_p = rows["k_p"].to_numpy(float)
    ok = np.isfinite(k_t) & np.isfinite(k_p) & (k_t > 0)
    if not ok.any():
        raise InputError(f"test-data table: no {parachute_type} row with finite k_t and k_p for the Fig. 6 k_p / k_t")
    return float(np.median(k_p[ok] / k_t[ok]))


def above_curve_fraction(
    table: pd.DataFrame,
    curve_c_r_over_c_d: float,
    c_d: float,
    exclude_type: str = "disk_gap_band",
    k_c_over_k_p: float = 0.5,
    **model_inputs: float,
) -> tuple[int, int]:
    """How many t_i* points of the other types lie above the Fig. 4 curve (Fig. 5).

    The curve is the model at k_t = inf with ``c_d`` (the DGB's subsonic C_D), evaluated
    at each point's k_p.

    Returns
    -------
    (points above, points compared).
    """
    rows = table[(table["parachute_type"].astype(str) != exclude_type)]
    rows = rows[np.isfinite(rows["t_inflation"].to_numpy(float)) & np.isfinite(rows["k_p"].to_numpy(float))]
    if rows.empty:
        return (0, 0)
    curve = inflation_time_curves(rows["k_p"].to_numpy(float), {"curve": curve_c_r_over_c_d}, c_d,
                                  k_c_over_k_p, **model_inputs)
    above = rows["t_inflation"].to_numpy(float) > curve["t_inflation_curve"].to_numpy(float)
    return (int(above.sum()), int(len(rows)))


def bracket_fraction(
    points: pd.DataFrame,
    curves: pd.DataFrame,
    columns: Sequence[str],
) -> tuple[int, int]:
    """How many finite-k_t f_x0 points lie between the lowest and highest curve (Fig. 6).

    The curves are interpolated linearly in log k_t; points outside the curves' k_t range
    are not counted.

    Returns
    -------
    (points bracketed, points compared).
    """
    k_t = points["k_t"].to_numpy(float)
    f = points["fx_max"].to_numpy(float)
    x = np.log(curves["k_t"].to_numpy(float))
    ok = np.isfinite(k_t) & np.isfinite(f) & (k_t >= np.exp(x[0])) & (k_t <= np.exp(x[-1]))
    values = np.array([np.interp(np.log(k_t[ok]), x, curves[c].to_numpy(float)) for c in columns])
    inside = (f[ok] >= values.min(axis=0)) & (f[ok] <= values.max(axis=0))
    return (int(inside.sum()), int(ok.sum()))
