"""The kernel's parameter row of a case: the slot of each input and setting, and the
matrix of a batch (:func:`parameter_matrix`)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pipeline.model import inputs
from pipeline.model import kernel as _k
from pipeline.model.inputs import MODES

__all__ = ["MODE_CODES", "PARAMETER_BLOCK", "PARAMETER_SLOTS", "mode_code", "parameter_matrix"]

#: The kernel's code of each mode of :data:`MODES`.
MODE_CODES: dict[str, int] = {"paper": _k.MODE_PAPER, "continued": _k.MODE_CONTINUED}

#: Slot of each input and per-case setting in the kernel's parameter row.
PARAMETER_SLOTS: dict[str, int] = {
    "k_t": _k.P_K_T,
    "k_p": _k.P_K_P,
    "k_c": _k.P_K_C,
    "c_d": _k.P_C_D,
    "c_r": _k.P_C_R,
    "b_x": _k.P_B_X,
    "b_r": _k.P_B_R,
    "froude": _k.P_FROUDE,
    "x0": _k.P_X0,
    "r0": _k.P_R0,
    "gamma0": _k.P_GAMMA0,
    "dxdt0": _k.P_DXDT0,
    "drdt0": _k.P_DRDT0,
    "rtol": _k.P_RTOL,
    "atol": _k.P_ATOL,
    "t_max": _k.P_T_MAX,
    "max_steps": _k.P_MAX_STEPS,
    **{f"reef_radius_{i}": _k.P_REEF_RADIUS + i - 1 for i in range(1, _k.REEFED_STAGES + 1)},
    **{f"disreef_t_star_{i}": _k.P_DISREEF + i - 1 for i in range(1, _k.REEFED_STAGES + 1)},
}
#: Rows of the parameter matrix filled at a time (:func:`parameter_matrix`).
PARAMETER_BLOCK = 2048


def mode_code(mode: str) -> int:
    """The kernel's code of a mode of :data:`MODES`; ValueError for another name."""
    if mode not in MODE_CODES:
        raise ValueError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    return MODE_CODES[mode]


def parameter_matrix(values: Mapping[str, float | str | np.ndarray], n_cases: int) -> np.ndarray:
    """The kernel's parameter matrix (n_cases, N_PARAMS) from every input and numerics
    setting (numbers, or arrays of n_cases values). The mode (by name), post_inflation
    and the reefed stages' inputs (:data:`pipeline.model.inputs.REEFING_INPUT_DEFAULTS`:
    no stage) take their defaults where absent."""
    defaults = inputs.REEFING_INPUT_DEFAULTS
    slots = [(slot, values[name] if name in values or name not in defaults else defaults[name])
             for name, slot in PARAMETER_SLOTS.items()] + [
        (_k.P_R_COLLAPSE, values["collapse_fraction"] * values["r0"]),
        (_k.P_U_STALL, values["stall_velocity_ratio"]),
        (_k.P_MODE, mode_code(values.get("mode", inputs.DEFAULT_MODE))),
        (_k.P_POST_INFLATION, values.get("post_inflation", inputs.DEFAULT_POST_INFLATION))]
    p = np.empty((n_cases, _k.N_PARAMS))
    # Filled a block of rows at a time, which the cache holds: a column at a time would
    # stride through the whole matrix once per parameter.
    for lo in range(0, n_cases, PARAMETER_BLOCK):
        hi = min(lo + PARAMETER_BLOCK, n_cases)
        for slot, value in slots:
            p[lo:hi, slot] = value[lo:hi] if np.ndim(value) else value
    return p
