"""One deterministic opening in engineering units: :func:`opening_load`.

The case goes through the code the Monte Carlo runs, not a copy of it: its inputs are
checked against the experiment's fields (:mod:`pipeline.experiments.fields`), converted
to the model's groups by :func:`pipeline.physics.conditions.dimensionless_columns` (the
sample stage's conversion) and run by :func:`pipeline.montecarlo.evaluate.simulate_case_columns`
(the simulate stage's), so that the same case sampled and simulated gives the same
model-only load and time.

It is one opening at one set of coefficients: the model's own load, with no model-form
factor. The design load, which carries the scatter of the model against the tests, is
the Monte Carlo's (``dvc repro``); this is the check of one case by hand.

The coefficients come explicitly (``coefficients``: C_R / C_D, B_x, B_r, r0, c_d_factor,
R_p / D_0) or from the compare stage's per-type evidence (``evidence``:
``metrics/model_form.json``), whose central values are the type's reconstruction
[2]: C_R / C_D = exp(location of ln C_R / C_D), the median of its predictive Student-t,
with the coefficients the reconstruction held (c_d_factor, B_x, B_r, r0, R_p / D_0).
Explicit values override the evidence's, key by key.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Romero, L. and Ray, E., "Application of Statistically Derived CPAS Parachute
       Parameters", AIAA Aerodynamic Decelerator Systems Technology Conference, 2013.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeline.errors import InputError
from pipeline.experiments.fields import FIELDS, REQUIRED, parse_number
from pipeline.experiments.model_form import HELD_INPUTS, read_model_form, reconstruction_distribution, type_evidence
from pipeline.model import api as model_api
from pipeline.model.inputs import DEFAULT_POST_INFLATION, MODES, MONTE_CARLO_MODE, NUMERICS_DEFAULTS, check_known
from pipeline.montecarlo.evaluate import model_columns, simulate_case_columns
from pipeline.physics.conditions import dimensionless_columns

if TYPE_CHECKING:  # pandas only where a history is built
    import pandas as pd

__all__ = ["COEFFICIENTS", "OpeningLoad", "opening_load"]

#: The coefficients a case takes, by name, and their experiment field.
COEFFICIENTS: dict[str, str] = {
    "c_r_over_c_d": "coefficients.c_r_over_c_d",
    "b_x": "coefficients.b_x",
    "b_r": "coefficients.b_r",
    "r0": "coefficients.r0",
    "c_d_factor": "coefficients.c_d_factor",
    "rp_over_d0": "parachute.rp_over_d0",
    "canopy_mass_fraction": "parachute.canopy_mass_fraction",
}
#: What the numbers are, said with them.
STATEMENT = ("one deterministic opening: the model's own load at these coefficients, with no model-form "
             "factor; the design load, with the model's scatter against the tests, is the Monte Carlo's "
             "(dvc repro)")
#: Points of the history, uniform in time from 0 to the end of the integration.
HISTORY_POINTS = 201


@dataclass(frozen=True)
class OpeningLoad:
    """One opening in engineering units (:func:`opening_load`).

    Attributes
    ----------
    status : how the opening ended (:data:`pipeline.model.inputs.STATUS_MEANINGS`).
    status_reason : why, for a case that did not inflate; "" otherwise.
    peak_force_N : the largest line force of the history [N] (the continued mode: through
        and after full inflation).
    payload_load_factor : peak_force_N / (m_payload g0) [g].
    time_of_peak_s : when the peak force is reached, from the start of inflation [s].
    inflation_time_s : time from r_c = r0 to full inflation [s].
    opening_load_factor : C_x = peak_force_N / (q0 C_D0 S_0) [-].
    fill_constant : n = t_i V0 / D0 [-].
    steady_drag_N : C_D q0 S_p, the drag of the open canopy at the deployment's dynamic
        pressure [N].
    dynamic_pressure_Pa, velocity_m_s, mach : the deployment's q0 [Pa], V0 [m/s], M [-].
    mode : the model's mode.
    coefficients : the coefficients used, by name.
    coefficients_source : where they came from.
    model_inputs : the model's dimensionless inputs of the case [-].
    history : time_s, force_N, r_c (R_c / R_p), canopy_radius_m, velocity_m_s (the
        forebody's), distance_m, trajectory_angle_deg, phase (0 opening, 1 held open), and
        t_star, f_x; uniform in time.
    statement : what the numbers are.
    """

    status: str
    status_reason: str
    peak_force_N: float
    payload_load_factor: float
    time_of_peak_s: float
    inflation_time_s: float
    opening_load_factor: float
    fill_constant: float
    steady_drag_N: float
    dynamic_pressure_Pa: float
    velocity_m_s: float
    mach: float
    mode: str
    coefficients: dict[str, float]
    coefficients_source: str
    model_inputs: dict[str, float]
    history: pd.DataFrame = field(repr=False)
    statement: str = STATEMENT


def evidence_coefficients(path: str | os.PathLike, parachute_type: str) -> tuple[dict[str, float], str]:
    """The type's central reconstructed coefficients in the compare stage's evidence file
    and where they are in it (see the module notes)."""
    document = read_model_form(path, "the coefficients of the case (--evidence)")
    evidence = type_evidence(document, path, parachute_type)
    dist, held, key = reconstruction_distribution(evidence, path, parachute_type)
    return {"c_r_over_c_d": math.exp(dist.location[0]), **held}, f"{path}: {key} (central values)"


def _coefficients(parachute_type: str, coefficients: Mapping[str, float] | None,
                  evidence: str | os.PathLike | None) -> tuple[dict[str, float], str]:
    if coefficients is None and evidence is None:
        raise InputError("opening_load: no coefficients: give them explicitly (coefficients={'c_r_over_c_d': ..., "
                         "'b_x': ..., ...}; --c-r-over-c-d ...) or the compare stage's evidence file "
                         "(evidence='metrics/model_form.json'; --evidence metrics/model_form.json)")
    given = dict(coefficients or {})
    check_known(given, COEFFICIENTS, "opening_load: coefficient")
    values, source = evidence_coefficients(evidence, parachute_type) if evidence is not None else ({}, "")
    if "c_r_over_c_d" not in values and "c_r_over_c_d" not in given:
        raise InputError("opening_load: coefficients: c_r_over_c_d missing (C_R / C_D has no default: give it, or "
                         "the evidence file that holds the type's)")
    values.update(given)
    if given:
        source = "given" + (f" ({', '.join(given)}), the others from {source}" if source else "")
    for name, path in COEFFICIENTS.items():
        default = FIELDS[path].default
        values.setdefault(name, default)
        values[name] = parse_number(values[name], FIELDS[path], "opening_load")
    return values, source


def opening_load(*, parachute_type: str, d0_m: float, parachute_mass_kg: float, payload_mass_kg: float,
                 altitude_m: float, velocity_m_s: float | None = None, mach: float | None = None,
                 trajectory_angle_deg: float = 0.0, density_factor: float = 1.0,
                 line_length_m: float | None = None, coefficients: Mapping[str, float] | None = None,
                 evidence: str | os.PathLike | None = None, mode: str = MONTE_CARLO_MODE,
                 post_inflation: float = DEFAULT_POST_INFLATION) -> OpeningLoad:
    """One deterministic opening of a parachute in engineering units (the model of [1]).

    Parameters
    ----------
    parachute_type : the C_D(Mach) table's type (``ringsail``, ``disk_gap_band``, ...).
    d0_m : constructed (nominal) diameter D_0 [m].
    parachute_mass_kg : parachute mass m_p [kg].
    payload_mass_kg : payload (forebody) mass m_f [kg].
    altitude_m : geometric altitude at the start of inflation [m] (US 1976 atmosphere).
    velocity_m_s, mach : true airspeed V_0 [m/s] or Mach number [-]; exactly one.
    trajectory_angle_deg : flight-path angle, positive below the horizontal [deg].
    density_factor : multiplies the US 1976 density [-].
    line_length_m : suspension-line length L_s [m]; default D_0 [1].
    coefficients : C_R / C_D (``c_r_over_c_d``), ``b_x``, ``b_r``, ``r0``, ``c_d_factor``,
        ``rp_over_d0``, ``canopy_mass_fraction`` [-]; those not given take the evidence's,
        else the paper's [1] (C_R / C_D has no default).
    evidence : the compare stage's per-type evidence (``metrics/model_form.json``): the
        type's central reconstructed coefficients.
    mode : the model's mode (:data:`pipeline.model.inputs.MODES`), default the Monte
        Carlo's "continued" (the peak through and after full inflation).
    post_inflation : the continued mode's held phase over t_i* [-].

    Returns
    -------
    OpeningLoad

    Raises
    ------
    InputError
        Neither coefficients nor evidence (one line naming both), an unknown coefficient,
        an input outside its field's range, both or neither of velocity and Mach.
    """
    if mode not in MODES:
        raise InputError(f"opening_load: mode: expected one of {', '.join(MODES)}, got {mode!r}")
    if (velocity_m_s is None) == (mach is None):
        raise InputError("opening_load: give exactly one of velocity_m_s and mach")
    values, source = _coefficients(parachute_type, coefficients, evidence)
    case = case_columns(parachute_type, {
        "parachute.d0_m": d0_m, "parachute.mass_kg": parachute_mass_kg, "forebody.mass_kg": payload_mass_kg,
        "deployment.altitude_m": altitude_m, "deployment.velocity_m_s": velocity_m_s, "deployment.mach": mach,
        "deployment.trajectory_angle_deg": trajectory_angle_deg, "deployment.density_factor": density_factor,
        "parachute.line_length_m": d0_m if line_length_m is None else line_length_m}, values)
    results = simulate_case_columns(case, mode, post_inflation)
    history = opening_history(case, mode, post_inflation)
    one = {name: _first(values) for name, values in results.items()}
    q0, v0 = float(case["dynamic_pressure_Pa"][0]), float(case["velocity_m_s"][0])
    return OpeningLoad(
        status=str(one["status"]), status_reason=str(one.get("status_reason", "")),
        peak_force_N=one["peak_force_model_N"], payload_load_factor=one["payload_load_factor_model"],
        time_of_peak_s=one["time_of_peak_s"], inflation_time_s=one["inflation_time_model_s"], opening_load_factor=one["opening_load_factor_model"],
        fill_constant=one["inflation_time_model_s"] * v0 / d0_m,
        steady_drag_N=float(case["c_d"][0]) * q0 * float(case["sp_m2"][0]),
        dynamic_pressure_Pa=q0, velocity_m_s=v0, mach=float(case["mach"][0]), mode=mode,
        coefficients=values, coefficients_source=source,
        model_inputs={name: float(v[0]) for name, v in model_columns(case).items()}, history=history)


def _first(values: np.ndarray) -> Any:
    value = values[0]
    return value if isinstance(value, str) else float(value)


def case_columns(parachute_type: str, inputs: Mapping[str, float | None],
                 coefficients: Mapping[str, float]) -> dict[str, np.ndarray]:
    """The one-row case table that the sample stage would write for these inputs
    (:func:`pipeline.physics.conditions.dimensionless_columns`), each checked against its
    experiment field first; inputs that are None are left out."""
    columns: dict[str, np.ndarray] = {"case_id": np.zeros(1, dtype=np.int64),
                                      "parachute_type": np.array([parachute_type], dtype=object)}
    for path, value in inputs.items():
        if value is not None:
            columns[FIELDS[path].column] = np.array([parse_number(value, FIELDS[path], "opening_load")])
    for name, path in COEFFICIENTS.items():
        columns[FIELDS[path].column] = np.array([float(coefficients[name])])
    for name in ("rtol", "atol", "t_max"):
        columns[name] = np.array([float(NUMERICS_DEFAULTS[name])])
    missing = [p for p, spec in FIELDS.items() if spec.default is REQUIRED and p.startswith(
        ("parachute.", "forebody.", "deployment.")) and spec.column not in columns]
    if missing:
        raise InputError(f"opening_load: missing {', '.join(missing)}")
    return dimensionless_columns(columns, source="opening_load")


def opening_history(case: Mapping[str, np.ndarray], mode: str, post_inflation: float,
                    n_points: int = HISTORY_POINTS) -> pd.DataFrame:
    """The history of a one-row case in engineering units (see :class:`OpeningLoad`):
    time [s] = t* R_p / V0, force [N] = f_x q0 S_p, distance [m] = x_f R_p, velocity
    [m/s] = dx_f/dt* V0 [1]."""
    inputs = {name: float(values[0]) for name, values in model_columns(case).items()}
    frame = model_api.inflate(**inputs, mode=mode, post_inflation=post_inflation, history=n_points).history
    rp, v0 = float(case["rp_m"][0]), float(case["velocity_m_s"][0])
    scale = float(case["dynamic_pressure_Pa"][0]) * float(case["sp_m2"][0])
    import pandas as pd

    return pd.DataFrame({
        "time_s": frame["t"] * rp / v0, "force_N": frame["f_x"] * scale, "r_c": frame["r_c"],
        "canopy_radius_m": frame["r_c"] * rp, "velocity_m_s": frame["dxf_dt"] * v0,
        "distance_m": frame["x_f"] * rp, "trajectory_angle_deg": np.degrees(frame["gamma_rad"]),
        "phase": frame["phase"].astype(int), "t_star": frame["t"], "f_x": frame["f_x"]})
