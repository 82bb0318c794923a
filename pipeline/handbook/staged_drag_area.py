"""An empirical staged opening: a prescribed drag-area growth per reefed stage on a
point-mass trajectory, the cross-check of the reefed inflation model.

NASA's CPAS simulations of Orion's reefed mains prescribe the canopy's drag area
against time instead of integrating the canopy's dynamics [1], [2]; the published Orion
chute model (NASA's ``cml`` repository, ``models/fhw/effectors/chute``, after Airborne
Systems' DCLDYN program) gives each of up to three stages the parameters used here: a
steady drag area CDS[i], a fill constant n, a velocity exponent, an opening exponent, an
overinflation factor C_k with a ramp-down time t_k, and a disreef time. Its equations
are not reproduced line by line; the forms below are this module's, stated so that
they can be checked against the published model:

- stage i starts at t_i = max(t_{i-1}, disreef time of stage i-1) (the first at line
  stretch, t = 0) from the drag area CDS_s it has then, and fills in
      t_f = n D0 sqrt((CDS[i] - CDS_s) / CDS_full) / V(t_i)^e
  (e = 1: Knacke's fill time t_f = n D0 / V of an unreefed canopy [3], with the square
  root scaling D0 to the diameter the stage adds, as the published parameter set states
  it; n is then dimensionless, and has the unit s (m/s)^e / m for another e);
- during the fill, CDS(t) = CDS_s + (C_k CDS[i] - CDS_s) ((t - t_i) / t_f)^alpha, alpha
  the opening exponent; then CDS falls linearly from C_k CDS[i] to CDS[i] over t_k, and
  stays there until the stage's disreef time. A stage whose disreef time is not after
  its start is skipped: the next starts at once from the same drag area (a skipped stage
  opens the next one from a smaller drag area at a higher speed).

The forebody and parachute are one point mass m on a flat, non-rotating Earth, with
flight-path angle gamma (positive below the horizontal):

    m dV/dt = m g sin(gamma) - q CDS(t),  V dgamma/dt = g cos(gamma),  dh/dt = -V sin(gamma),

q = rho(h) V^2 / 2. No apparent mass, no canopy dynamics: the canopy's drag is the load
(CPAS's measured quantity), and the risers pull the forebody with (m_f / m) q CDS.
Parameter values given to this module by the shipped docs are assumptions unless a
source is named beside them.

References
----------
.. [1] Ray, E. S., "Reefing Line Tension in CPAS Main Parachute Clusters", 2013,
       NTRS 20130011075.
.. [2] Varela, J. G. and Ray, E. S., "Skipped Stage Modeling and Testing of the CPAS
       Main Parachutes", 2013, NTRS 20130011109.
.. [3] Knacke, T. W., "Parachute Recovery Systems Design Manual", NWC TP 6575, Naval
       Weapons Center, 1991, section 5 (filling time, reefing).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputError

#: Standard gravity [m/s^2].
STANDARD_GRAVITY_M_S2 = 9.80665
# The default density's grid [m] and how far below the start it reaches [m] (an opening
# descends a few km at most; below the grid the density is held at its lowest value).
_DENSITY_GRID_M, _DENSITY_SPAN_M = 10.0, 20_000.0
# Points per piece of the scan for each stage's peak (then refined by a bounded search).
_SCAN_POINTS = 401


@dataclass(frozen=True)
class DragAreaStage:
    """One stage of the prescribed drag-area growth.

    Attributes
    ----------
    drag_area_m2 : CDS[i], the stage's steady drag area [m^2].
    fill_constant : n [-] (with velocity exponent 1; s (m/s)^e / m otherwise).
    opening_exponent : alpha [-] of the growth ((t - t_i) / t_f)^alpha, > 0.
    overinflation : C_k [-], >= 1: the drag area at the end of the fill over CDS[i].
    overinflation_ramp_s : t_k [s], >= 0: the linear fall from C_k CDS[i] to CDS[i].
    disreef_time_s : when the stage's reefing line is cut, from line stretch [s]; inf for
        the last (fully open) stage.
    """

    drag_area_m2: float
    fill_constant: float
    opening_exponent: float
    overinflation: float = 1.0
    overinflation_ramp_s: float = 0.0
    disreef_time_s: float = math.inf


@dataclass(frozen=True)
class StagePeak:
    """One stage's result: ``status`` ("reached": it began before t_end; "skipped": its
    disreef time was not after its start; "not reached": t_end came first), its start ``t_start_s`` [s], ``fill_time_s`` [s], ``velocity_at_start_m_s``,
    the largest drag ``peak_force_N`` [N] at ``time_of_peak_s`` [s] with its dynamic
    pressure ``dynamic_pressure_at_peak_Pa`` [Pa], and the risers' share of it
    ``peak_riser_force_N`` = (m_f / m) ``peak_force_N`` [N]; NaN where not reached."""

    status: str
    t_start_s: float
    fill_time_s: float
    velocity_at_start_m_s: float
    peak_force_N: float
    time_of_peak_s: float
    dynamic_pressure_at_peak_Pa: float
    peak_riser_force_N: float


@dataclass(frozen=True)
class StagedOpening:
    """:func:`staged_opening`'s result: ``stages`` (one :class:`StagePeak` each) and the
    ``history``: ``t_s`` [s], ``velocity_m_s``, ``altitude_m``, ``flight_path_angle_rad``,
    ``drag_area_m2``, ``drag_force_N``, ``stage`` (index)."""

    stages: tuple[StagePeak, ...]
    history: dict[str, np.ndarray]


def fill_time_s(stage: DragAreaStage, start_drag_area_m2: float, full_drag_area_m2: float,
                d0_m: float, velocity_m_s: float, velocity_exponent: float = 1.0) -> float:
    """t_f = n D0 sqrt((CDS[i] - CDS_s) / CDS_full) / V^e [s] (0 for no increase).

    Parameters
    ----------
    stage : the stage; start_drag_area_m2 : CDS_s at its start [m^2];
    full_drag_area_m2 : the fully open canopy's CDS [m^2]; d0_m : D0 [m];
    velocity_m_s : V at the stage's start [m/s]; velocity_exponent : e [-].
    """
    increase = max(stage.drag_area_m2 - start_drag_area_m2, 0.0) / full_drag_area_m2
    return stage.fill_constant * d0_m * math.sqrt(increase) / velocity_m_s**velocity_exponent


def stage_drag_area(t_s: np.ndarray | float, stage: DragAreaStage, t_start_s: float,
                    start_drag_area_m2: float, fill_s: float) -> np.ndarray:
    """CDS(t) [m^2] of a stage that started at ``t_start_s`` from ``start_drag_area_m2``
    with fill time ``fill_s`` (the growth, overinflation and ramp of the module's
    docstring); t before the start gives the start value. A zero fill time jumps to
    C_k CDS[i] at the start."""
    t = np.asarray(t_s, dtype=float) - t_start_s
    peak = stage.overinflation * stage.drag_area_m2
    if fill_s > 0.0:
        grow = start_drag_area_m2 + (peak - start_drag_area_m2) * np.clip(t / fill_s, 0.0, 1.0) ** stage.opening_exponent
    else:
        grow = np.where(t >= 0.0, peak, start_drag_area_m2)
    after = t - fill_s
    if stage.overinflation_ramp_s > 0.0:
        ramp = peak + (stage.drag_area_m2 - peak) * np.clip(after / stage.overinflation_ramp_s, 0.0, 1.0)
    else:
        ramp = np.full_like(t, stage.drag_area_m2)
    return np.where(after > 0.0, ramp, grow)


def _check(stages: Sequence[DragAreaStage], d0_m: float, mass_kg: float, velocity_m_s: float) -> None:
    if not stages:
        raise InputError("stages: expected at least one stage")
    for i, s in enumerate(stages):
        if not (s.drag_area_m2 > 0 and s.fill_constant >= 0 and s.opening_exponent > 0
                and s.overinflation >= 1 and s.overinflation_ramp_s >= 0 and s.disreef_time_s >= 0):
            raise InputError(f"stages[{i}]: expected drag_area_m2 > 0, fill_constant >= 0, "
                             "opening_exponent > 0, overinflation >= 1, overinflation_ramp_s >= 0, "
                             f"disreef_time_s >= 0, got {s}")
        if i and s.drag_area_m2 <= stages[i - 1].drag_area_m2:
            raise InputError(f"stages[{i}].drag_area_m2: {s.drag_area_m2} must exceed the previous stage's")
    if not math.isinf(stages[-1].disreef_time_s):
        raise InputError("stages[-1].disreef_time_s: the last stage is the open canopy (inf)")
    if not (d0_m > 0 and mass_kg > 0 and velocity_m_s > 0):
        raise InputError(f"expected d0_m, mass and velocity_m_s > 0, got {d0_m}, {mass_kg}, {velocity_m_s}")


def staged_opening(stages: Sequence[DragAreaStage], d0_m: float, forebody_mass_kg: float,
                   parachute_mass_kg: float, velocity_m_s: float, altitude_m: float,
                   flight_path_angle_deg: float = 0.0, t_end_s: float = 60.0,
                   velocity_exponent: float = 1.0,
                   density_kg_m3: float | Callable[[float], float] | None = None,
                   gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
                   rtol: float = 1e-10) -> StagedOpening:
    """Integrate a point mass under the staged drag-area growth (scipy's ``solve_ivp``,
    DOP853, piece by piece between the growth's corners) and find each stage's peak load.

    Parameters
    ----------
    stages : the reefed stages then the open canopy (:class:`DragAreaStage`); drag areas
        increasing, the last with ``disreef_time_s`` inf.
    d0_m : D0, the canopy's nominal diameter [m].
    forebody_mass_kg, parachute_mass_kg : m_f, m_p [kg]; m = m_f + m_p (inf: no
        deceleration).
    velocity_m_s : V at line stretch [m/s]; altitude_m : h there [m].
    flight_path_angle_deg : gamma at line stretch [deg], positive below the horizontal.
    t_end_s : the end of the integration [s], from line stretch.
    velocity_exponent : e [-] of the fill time.
    density_kg_m3 : rho [kg/m^3], a constant or a function of altitude [m]; default the
        US 1976 atmosphere (:func:`pipeline.physics.atmosphere.atmosphere`, on a 10 m
        grid from 20 km below the start).
    gravity_m_s2 : g [m/s^2] (0: no gravity).
    rtol : the integrator's relative tolerance.

    Returns
    -------
    StagedOpening
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import minimize_scalar

    mass = forebody_mass_kg + parachute_mass_kg
    _check(stages, d0_m, mass, velocity_m_s)
    rho = _density_function(density_kg_m3, altitude_m)
    inv_mass = 0.0 if math.isinf(mass) else 1.0 / mass
    riser_share = 1.0 if math.isinf(forebody_mass_kg) else forebody_mass_kg * inv_mass
    full = stages[-1].drag_area_m2

    def rhs(_t, y, area):
        v, gam, h = y
        drag = 0.5 * rho(h) * v * v * area(_t)
        return [gravity_m_s2 * math.sin(gam) - drag * inv_mass, gravity_m_s2 * math.cos(gam) / v,
                -v * math.sin(gam)]

    t, y = 0.0, np.array([velocity_m_s, math.radians(flight_path_angle_deg), altitude_m])
    area_now = 0.0
    pieces, results = [], []
    for i, stage in enumerate(stages):
        t_next = min(stage.disreef_time_s, t_end_s)
        if t >= t_end_s or (t_next <= t and i < len(stages) - 1):
            results.append(StagePeak("skipped" if t < t_end_s else "not reached", t, math.nan,
                                     y[0] if t < t_end_s else math.nan, *([math.nan] * 4)))
            continue
        t_f = fill_time_s(stage, area_now, full, d0_m, y[0], velocity_exponent)
        t_start, start_area, v_start = t, area_now, float(y[0])

        def area(tt, stage=stage, t_start=t_start, start_area=start_area, t_f=t_f):
            return float(stage_drag_area(tt, stage, t_start, start_area, t_f))

        corners = [t_start + t_f, t_start + t_f + stage.overinflation_ramp_s]
        edges = sorted({t_start, *(c for c in corners if t_start < c < t_next), t_next})
        mine = []
        for a, b in itertools.pairwise(edges):
            sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=1e-9 * velocity_m_s,
                            dense_output=True, args=(area,))
            mine.append((a, b, sol.sol, area))
            y = sol.y[:, -1]
        pieces.extend((i, *p) for p in mine)
        best = _stage_peak(mine, rho, minimize_scalar) if mine else (math.nan, math.nan, math.nan)
        results.append(StagePeak("reached", t_start, t_f, v_start, best[1], best[0], best[2],
                                 best[1] * riser_share))
        t = t_next
        area_now = area(t)
    return StagedOpening(tuple(results), _history(pieces, rho))


def _density_function(density_kg_m3: float | Callable[[float], float] | None,
                      altitude_m: float) -> Callable[[float], float]:
    if density_kg_m3 is None:
        # US 1976 on a 10 m grid below the start (linear between: relative error ~1e-7
        # at a scale height of 8 km), rather than the table's function at every step
        from pipeline.physics.atmosphere import ALTITUDE_RANGE_M, atmosphere

        low = max(ALTITUDE_RANGE_M[0], altitude_m - _DENSITY_SPAN_M)
        high = min(ALTITUDE_RANGE_M[1], altitude_m + _DENSITY_GRID_M)
        grid = np.linspace(low, high, math.ceil((high - low) / _DENSITY_GRID_M) + 1)
        values = atmosphere(grid)[0]
        return lambda h: float(np.interp(h, grid, values))
    if callable(density_kg_m3):
        return density_kg_m3
    if not density_kg_m3 > 0:
        raise InputError(f"density_kg_m3: expected > 0, got {density_kg_m3}")
    return lambda _h: float(density_kg_m3)


def _drag(t, sol, area, rho):
    v, _, h = sol(t)
    q = 0.5 * rho(h) * v * v
    return q * area(t), q


def _stage_peak(pieces, rho, minimize_scalar) -> tuple[float, float, float]:
    """(time [s], drag [N], q [Pa]) of the largest drag over a stage's pieces."""
    best = (math.nan, -math.inf, math.nan)
    for a, b, sol, area in pieces:
        grid = np.linspace(a, b, _SCAN_POINTS)
        values = [_drag(tt, sol, area, rho)[0] for tt in grid]
        k = int(np.argmax(values))
        t_best, f_best = grid[k], values[k]
        if 0 < k < len(grid) - 1:
            opt = minimize_scalar(lambda tt, sol=sol, area=area: -_drag(tt, sol, area, rho)[0], bounds=(grid[k - 1], grid[k + 1]),
                                  method="bounded", options={"xatol": 1e-10 * max(1.0, b)})
            if -opt.fun > f_best:
                t_best, f_best = float(opt.x), -float(opt.fun)
        if f_best > best[1]:
            best = (t_best, f_best, _drag(t_best, sol, area, rho)[1])
    return best


def _history(pieces, rho) -> dict[str, np.ndarray]:
    rows = []
    for stage, a, b, sol, area in pieces:
        for tt in np.linspace(a, b, 51):
            v, gam, h = sol(tt)
            cds = area(tt)
            rows.append((tt, v, h, gam, cds, 0.5 * rho(h) * v * v * cds, stage))
    names = ("t_s", "velocity_m_s", "altitude_m", "flight_path_angle_rad", "drag_area_m2", "drag_force_N",
             "stage")
    columns = np.array(rows, dtype=float).T if rows else np.empty((len(names), 0))
    return {name: columns[k] for k, name in enumerate(names)}
