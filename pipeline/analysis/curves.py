"""The paper's parametric curves [1]: Fig. 4/5 (t_i* against k_p at k_t -> inf) and
Fig. 6 (f_x0 against k_t).

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.model import (
    DGB_SUBSONIC_C_D,
    PAPER_B_R,
    PAPER_B_X,
    PAPER_C_R_OVER_C_D,
    PAPER_FROUDE,
    PAPER_R0,
    PAPER_X0,
    RESULT_COLUMNS,
    inflate_batch,
)
from pipeline.params import load_params

#: Units of the curves' input columns: every one is a dimensionless group of the model [1].
CURVE_INPUT_UNITS: dict[str, str] = {name: "1" for name in
                                     ("k_t", "k_p", "k_c", "c_d", "c_r", "b_x", "b_r", "froude", "x0", "r0")}
#: Units of every column of a curve table: inputs, ``status`` (text) and the model's results.
CURVE_UNITS: dict[str, str] = {**CURVE_INPUT_UNITS, "status": "", **RESULT_COLUMNS}


def inflation_time_curve(
    k_p: np.ndarray,
    c_d: float = DGB_SUBSONIC_C_D,
    c_r_over_c_d: float = PAPER_C_R_OVER_C_D,
    b_x: float = PAPER_B_X,
    b_r: float = PAPER_B_R,
    froude: float = PAPER_FROUDE,
    x0: float = PAPER_X0,
    r0: float = PAPER_R0,
    k_t: float = np.inf,
) -> pd.DataFrame:
    """t_i* and f_x0 against the parachute mass ratio, the paper's Fig. 4 [1].

    Parameters
    ----------
    k_p : parachute mass ratios [-].
    c_d : drag coefficient on S_p [-].
    c_r_over_c_d : C_R / C_D [-].
    b_x, b_r : apparent-mass coefficients [-].
    froude : Froude number [-].
    x0 : (L_s + R_0) / R_p [-].
    r0 : initial r_c [-].
    k_t : total system mass ratio [-]; the paper's Fig. 4 is at k_t -> inf.

    Returns
    -------
    DataFrame: the inputs (``k_p``, ``k_t``, ``c_d``, ``c_r``, ...) and the model's
    results (``status``, ``t_inflation``, ``fx_max``, ...), one row per k_p.
    """
    k_p = np.asarray(k_p, dtype=float)
    cases = pd.DataFrame({
        "k_t": np.full(k_p.shape, k_t), "k_p": k_p, "k_c": 0.5 * k_p,
        "c_d": c_d, "c_r": c_r_over_c_d * c_d, "b_x": b_x, "b_r": b_r, "froude": froude,
        "x0": x0, "r0": r0,
    })
    return pd.concat([cases, inflate_batch(cases, mode="paper")], axis=1)


def peak_force_curve(
    k_t: np.ndarray,
    k_p_over_k_t: float,
    c_d: float = DGB_SUBSONIC_C_D,
    c_r_over_c_d: float = PAPER_C_R_OVER_C_D,
    **kwargs,
) -> pd.DataFrame:
    """f_x0 against the total system mass ratio, the paper's Fig. 6 [1].

    Parameters
    ----------
    k_t : total system mass ratios [-].
    k_p_over_k_t : parachute share of the system's mass ratio, k_p / k_t [-].
    c_d : drag coefficient on S_p [-] (the paper varied it with Mach number).
    c_r_over_c_d : C_R / C_D [-].
    kwargs : other inputs of the model (b_x, b_r, froude, x0, r0).
    """
    k_t = np.asarray(k_t, dtype=float)
    k_p = k_p_over_k_t * k_t
    cases = pd.DataFrame({"k_t": k_t, "k_p": k_p, "k_c": 0.5 * k_p, "c_d": c_d,
                          "c_r": c_r_over_c_d * c_d, **kwargs})
    return pd.concat([cases, inflate_batch(cases, mode="paper")], axis=1)


def run_curves(params_path: str | os.PathLike, out_path: str | os.PathLike) -> str:
    """The curves stage: the Fig. 4 curve of the ``curves`` section of params.yaml
    (``k_p_min``, ``k_p_max``, ``n_points``; optionally ``c_d``, ``c_r_over_c_d``, ``b_x``,
    ``b_r``, ``froude``, ``x0``, ``r0``) written to Parquet with the unit of every column
    (:data:`CURVE_UNITS`).

    Returns
    -------
    str: a one-line summary.
    """
    p = load_params(params_path, "curves", required=("k_p_min", "k_p_max", "n_points"))
    k_p = np.geomspace(float(p["k_p_min"]), float(p["k_p_max"]), int(p["n_points"]))
    options = {key: float(p[key]) for key in ("c_d", "c_r_over_c_d", "b_x", "b_r", "froude", "x0", "r0")
               if key in p}
    curve = inflation_time_curve(k_p, **options)
    io.write_parquet(out_path, curve, units=CURVE_UNITS, metadata={"figure": "Fig. 4", "params": p})
    n_ok = int((curve["status"] == "inflated").sum())
    return f"curves: {len(curve)} points, {n_ok} inflated -> {out_path}"
