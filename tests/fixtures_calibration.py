"""A complete, valid ``metrics/calibration.json`` mapping for tests that need one without
running the calibrate stage (the numbers are plausible, not a fit)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def rule_fit(rule: str, c_r_over_c_d: Any, ci95: Any, n_rows: int = 2, **overrides: Any) -> dict[str, Any]:
    """One entry of ``fits``: a least-squares fit under the C_D rule ``rule``."""
    fit = {
        "c_d_rule": rule,
        "c_r_over_c_d": c_r_over_c_d,
        "c_r_over_c_d_ci95": ci95,
        "c_r_over_c_d_lr_ci95": ci95,
        "c_r_over_c_d_bootstrap_ci95": ci95,
        "bootstrap": {"n": 200, "seed": 1, "median": 0.75, "std": 0.016},
        "log_residual_std": 0.1,
        "at_bound": False,
        "c_d": [0.96, 1.12] if rule == "mach_table" else [1.12] * n_rows,
    }
    fit.update(overrides)
    return fit


def type_fit(kind: str, c_r_over_c_d: float, **overrides: Any) -> dict[str, Any]:
    """One entry of ``by_type``: a type's C_R / C_D from its own rows (C_D(Mach))."""
    fit = {"parachute_type": kind, "c_d_rule": "mach_table", "basis": "own rows", "c_r_over_c_d": c_r_over_c_d,
           "c_r_over_c_d_ci95": [0.9 * c_r_over_c_d, 1.1 * c_r_over_c_d], "n": 3, "log_residual_std": 0.1,
           "at_bound": False, "pooled_from": [], "leave_one_out": []}
    fit.update(overrides)
    return fit


def calibration_contract(mach_table: Mapping[str, Any] | None = None, c_r_over_c_d_lsq: float = 0.75,
                         c_r_over_c_d_lsq_ci95: Any = (0.72, 0.8), **overrides: Any) -> dict[str, Any]:
    """Every key of :class:`pipeline.contracts.calibration.Calibration`, as JSON data;
    ``overrides`` replace top-level keys. Unless ``fits`` is among them, ``fits`` holds
    the ``subsonic`` fit ``c_r_over_c_d_lsq`` in ``c_r_over_c_d_lsq_ci95`` and a
    ``mach_table`` fit (C_R / C_D 0.8 in [0.76, 0.85]) with the keys of ``mach_table``
    replaced."""
    point = {
        "source": "table1", "row": 8, "k_t": None, "wind_tunnel": True, "k_p": 0.14, "mach": 0.04,
        "t_inflation": 10.0, "t_inflation_model_lsq": 11.0, "log_residual_lsq": 0.095, "log_residual_paper": 0.07,
    }
    data = {
        "c_r_over_c_d": 0.8,
        "c_r_over_c_d_ci95": [0.7, 0.9],
        "n_points": 2,
        "c_d_rule": "subsonic",
        "c_d_subsonic": 1.1,
        "rp_over_d0": 0.35,
        "drag_table_area_ratio": 0.5,
        "b_x": 0.5,
        "b_r": 1.0,
        "k_c_over_k_p": 0.5,
        "froude": 100.0,
        "x0": 1.5 / 0.35,
        "r0": 0.25,
        "parachute_type": "disk_gap_band",
        "level": 0.95,
        "profile_method": "f",
        "anchor": {"source": "table1", "row": 8, "k_t": None, "wind_tunnel": True, "k_p": 0.14,
                   "t_inflation": 10.0, "log_sigma": 0.1, "dof": 1},
        "paper_c_r_over_c_d": 0.77,
        "log_residual_std_paper": 0.11,
        "b_r_trade": [{"b_r": 1.0, "c_r_over_c_d": 0.75, "log_residual_std": 0.1, "c_r_over_c_d_single_point": None}],
        "rows": [2, 8],
        "points": [{**point, "row": 2, "k_t": 134.0, "wind_tunnel": False, "k_p": 16.0, "mach": 1.91,
                    "t_inflation": 38.0, "t_inflation_model_lsq": 38.7}, point],
    }
    data["by_type"] = {kind: type_fit(kind, 0.8 if kind == "disk_gap_band" else 0.7)
                       for kind in ("disk_gap_band", "ringsail", "hemisflo", "hyperflo", "parasonic", "extended_skirt")}
    data["min_time_tests"] = 3
    data.update(overrides)
    if "fits" not in overrides:
        data["fits"] = {
            "subsonic": rule_fit("subsonic", c_r_over_c_d_lsq,
                                 None if c_r_over_c_d_lsq_ci95 is None else list(c_r_over_c_d_lsq_ci95)),
            "mach_table": {**rule_fit("mach_table", 0.8, [0.76, 0.85]), **dict(mach_table or {})},
        }
    return data
