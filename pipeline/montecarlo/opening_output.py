"""The ``case`` command's output: one opening (:func:`pipeline.montecarlo.opening.opening_load`)
as text, its history as CSV and as a figure."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from pipeline import io
from pipeline.model.inputs import MONTE_CARLO_MODE
from pipeline.montecarlo.opening import COEFFICIENTS, OpeningLoad, opening_load

__all__ = ["HISTORY_SHOWN", "case_command", "opening_text", "write_history_plot"]

#: Columns of the history printed by the command (all of them go to --history-csv).
HISTORY_SHOWN = ["time_s", "force_N", "r_c", "velocity_m_s", "phase"]
#: Rows of the history printed (evenly spaced).
HISTORY_ROWS = 11


def case_command(options: Mapping[str, Any]) -> str:
    """The ``case`` command: the opening of the command line's options (argparse's
    names: ``type``, ``d0_m``, ..., the coefficients of
    :data:`pipeline.montecarlo.opening.COEFFICIENTS`, ``evidence``, ``mode``,
    ``history_csv``, ``plot``), its files written, its text returned."""
    given = {name: options[name] for name in COEFFICIENTS if options.get(name) is not None}
    result = opening_load(
        parachute_type=options["type"], d0_m=options["d0_m"], parachute_mass_kg=options["parachute_mass_kg"],
        payload_mass_kg=options["payload_mass_kg"], altitude_m=options["altitude_m"],
        velocity_m_s=options.get("velocity_m_s"), mach=options.get("mach"),
        trajectory_angle_deg=options.get("trajectory_angle_deg") or 0.0,
        density_factor=options.get("density_factor") or 1.0, line_length_m=options.get("line_length_m"),
        coefficients=given or None, evidence=options.get("evidence"),
        mode=options.get("mode") or MONTE_CARLO_MODE)
    lines = [opening_text(result, options)]
    if options.get("history_csv"):
        with io.atomic_path(options["history_csv"]) as tmp:
            result.history.to_csv(tmp, index=False)
        lines.append(f"history: {len(result.history)} points -> {options['history_csv']}")
    if options.get("plot"):
        write_history_plot(result, options["plot"], f"{options['type']} D0 {options['d0_m']:g} m")
        lines.append(f"figure -> {options['plot']}")
    return "\n".join(lines)


def _si(value: float, unit: str) -> str:
    """A force in its SI unit (to the unit), with the kilo-prefixed value beside it where it
    is large: the number an engineer compares is in newtons."""
    if value != value:  # NaN
        return "n/a"
    return f"{value:.0f} {unit} ({value / 1e3:.4g} k{unit})" if abs(value) >= 1e4 else f"{value:.4g} {unit}"


def opening_text(result: OpeningLoad, options: Mapping[str, Any]) -> str:
    """One opening as the ``case`` command prints it."""
    c = result.coefficients
    speed = f"V0 {result.velocity_m_s:.4g} m/s (M {result.mach:.3g})"
    lines = [
        f"case: {options['type']}, D0 {options['d0_m']:g} m, parachute {options['parachute_mass_kg']:g} kg, "
        f"payload {options['payload_mass_kg']:g} kg, altitude {options['altitude_m']:g} m, {speed}, "
        f"q0 {result.dynamic_pressure_Pa:.4g} Pa; mode {result.mode}",
        f"coefficients: C_R/C_D {c['c_r_over_c_d']:.4g}, B_x {c['b_x']:g}, B_r {c['b_r']:g}, r0 {c['r0']:g}, "
        f"c_d_factor {c['c_d_factor']:g}, R_p/D_0 {c['rp_over_d0']:g}, m_c/m_p {c['canopy_mass_fraction']:g} "
        f"({result.coefficients_source})",
        f"status             {result.status}" + (f" ({result.status_reason})" if result.status_reason else ""),
        f"peak force         {_si(result.peak_force_N, 'N')} at {result.time_of_peak_s:.4g} s",
        f"payload load       {result.payload_load_factor:.4g} g",
        f"inflation time     {result.inflation_time_s:.4g} s",
        f"C_x                {result.opening_load_factor:.4g}  (peak / (q0 C_D0 S_0))",
        f"fill constant n    {result.fill_constant:.4g}  (t_i V0 / D0)",
        f"steady drag        {_si(result.steady_drag_N, 'N')}  (C_D q0 S_p)",
        f"history ({HISTORY_ROWS} of {len(result.history)} points; all of them with --history-csv FILE):",
    ]
    history = result.history
    step = max(1, (len(history) - 1) // (HISTORY_ROWS - 1))
    shown = history[HISTORY_SHOWN].iloc[::step]
    formats = {name: (lambda v: f"{v:.0f}") if name == "force_N" else (lambda v: f"{v:.4g}") for name in HISTORY_SHOWN}
    lines.append(shown.to_string(index=False, formatters=formats))
    lines.append(f"note: {result.statement}")
    return "\n".join(lines)


def write_history_plot(result: OpeningLoad, path: str | os.PathLike, title: str) -> None:
    """The force [N] and the canopy's radius ratio r_c [-] against time [s], the peak and
    full inflation marked; written atomically (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    history = result.history
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7.0, 5.5), constrained_layout=True)
    top.plot(history["time_s"], history["force_N"] / 1e3, color="tab:blue")
    top.axhline(result.steady_drag_N / 1e3, color="grey", ls=":", label="steady drag at q0, C_D q0 S_p")
    top.plot([result.time_of_peak_s], [result.peak_force_N / 1e3], "o", color="tab:red",
             label=f"peak {result.peak_force_N / 1e3:.4g} kN ({result.payload_load_factor:.3g} g)")
    top.set_ylabel("line force [kN]")
    top.legend(loc="best", fontsize=8)
    top.set_title(f"{title}: one opening, the model's own load ({result.mode} mode)", fontsize=10)
    bottom.plot(history["time_s"], history["r_c"], color="tab:green")
    bottom.axvline(result.inflation_time_s, color="grey", ls="--",
                   label=f"full inflation {result.inflation_time_s:.3g} s")
    bottom.set_ylabel("r_c = R_c / R_p [-]")
    bottom.set_xlabel("time from the start of inflation [s]")
    bottom.legend(loc="best", fontsize=8)
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
