"""Reefed stages of an opening: the drag-area ratio of a reefing ratio, the reefed radius
of the model [1], the rule for a stage tighter than the bag-strip radius, and the
reefing line's tension from the radial constraint force.

A reefing line around the skirt holds the canopy at a fraction of its drag area until a
cutter releases it. The model of [1] has one radial coordinate, r_c = R_c / R_p; a
reefed stage stops it at the reefed radius r_r, as the continued mode's held phase stops
it at r_c = 1 (the kernel's held-canopy equations), and the radial equation (Eq. 9) then
gives the line's constraint force instead of the radial acceleration. The paper itself
says that its single radial degree of freedom restricts it to unreefed parachutes [1]:
this is an extension, and ``docs/reefing.md`` states what it assumes.

The reefed radius from a drag-area ratio
----------------------------------------
The quasi-steady drag of the canopy in Eq. 3 is C_D q_c S_c with S_c = pi R_c^2: the
model's C_D is based on the canopy's own projected area at every radius, and its drag
area at full inflation, C_D pi R_p^2, is the full canopy's C_D0 S_0
(``pipeline.coefficients.projected_area_drag_coefficient``). Let the reefed canopy draw
C_D,r = kappa C_D on its own projected area pi R_r^2. Its drag-area ratio is then

    (C_D S)_r / (C_D S)_0 = kappa C_D pi R_r^2 / (C_D pi R_p^2) = kappa r_r^2,
    r_r = sqrt(((C_D S)_r / (C_D S)_0) / kappa).

kappa = 1 (the default) assumes that the reefed canopy has the full canopy's C_D on its
projected area, the assumption the model already makes of the opening canopy at every
r_c (Eq. 3 with one C_D): the held reefed canopy is then the opening canopy stopped at
r_r, with the same coefficients, and its steady drag C_D r_r^2 (in units of q0 S_p) is
the stage's drag area. A stage with kappa != 1 must also carry C_D,r = kappa C_D in the
kernel while it is reefed, or the drag area would not be the one asked for. r_r is not
the line's own radius D_r / (2 R_p): the line closes the skirt, and the inflated
canopy's largest diameter, the model's r_c, lies above it.

A stage tighter than the bag-strip radius
-----------------------------------------
The model describes only the second phase of an opening, the expansion of the inflated
canopy from r0 (the projected radius at bag strip, 0.25 in [1]); the first phase, the
filling from the skirt until a region near the vent is inflated, is not modelled [1].
A tight first stage can give r_r <= r0 (a drag-area ratio of 0.05 gives r_r = 0.224 at
kappa = 1). The line then stops the canopy during the first phase, before the model's
start: the stage starts held at r_r, dr_c/dt* = 0, with r0 taken as the reefed
bag-strip radius r_r (:func:`stage_start`). Its force at t* = 0 is that of the held
reefed canopy at the initial speed: the drag area is reached before the system has
decelerated, which is the upper limit of a fill of that drag area without
overinflation, and the time the first phase takes is not counted in t*, as for an
unreefed opening. A stage with r_r > r0 inflates from r0 to r_r and is held there.

The reefing line's tension
--------------------------
Held at r_r (r_c constant, dr_c/dt* = d2r_c/dt*2 = 0, so dx_c/dt* = dx_f/dt* = u), the
left-hand side of Eq. 9 vanishes, and so do its (dr_c/dt*)^2 terms; what remains is the
net outward radial force, which the line takes:

    (3/4) C_R r_r^2 u^2 sin(theta) - (3/8) f_x tan(theta)   (Eq. 9's units, (8/3) q0 S_p).

Eq. 9 is Eq. 5 over (4/3) rho pi R_p^3 V0^2 / R_p = (8/3) q0 S_p, so the line's radial
force is, over q0 S_p (:func:`line_radial_force`),

    f_r = F_R / (q0 S_p) = 2 C_R r_r^2 u^2 sin(theta) - f_x tan(theta),

with sin(theta) = r_r / a, tan(theta) = r_r / sqrt(a^2 - r_r^2), a = x0 - pi r_r / 2
(Eq. 6). F_R is the generalised force of the radial coordinate, the sum over the
circumference of the outward radial loads; a ring of tension T under a uniform radial
load takes 2 pi T of it, so the line's hoop tension is (:func:`reefing_line_tension_N`)

    T [N] = F_R / (2 pi) = f_r q0 [Pa] S_p [m^2] / (2 pi),  q0 = rho V0^2 / 2, S_p = pi R_p^2.

That places the line at the model's radius r_r. A line at a smaller radius s r_r that
moves in proportion to r_r would, by virtual work (T 2 pi s dR = F_R dR), take
F_R / (2 pi s): T above is the lower of the two where the line lies inside the
largest diameter. f_r <= 0 means that the line is slack: the canopy would shrink.

Where the canopy reaches r_r with dr_c/dt* > 0, the inelastic line stops it at once (as
the fabric does at r_c = 1 in the continued mode): the line takes an impulse, not a
force, of (k_c r_r^2 + B_r r_r^3) dr_c/dt* in units of (4/3) rho pi R_p^3 V0 [N s]
(:func:`catch_impulse_N_s`), which T does not include.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Knacke, T. W., "Parachute Recovery Systems Design Manual", NWC TP 6575, Naval
       Weapons Center, 1991 (Para Publishing, 1992), section 5 (reefing).
.. [3] Hoult, C. P., "Parachute Reefing", 2013: Knacke's curve for flat circular
       canopies, digitised (the shipped table's values).
.. [4] Ray, E. S., "Reefing Line Tension in CPAS Main Parachute Clusters", 2013,
       NTRS 20130011075.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import InputError

#: The shipped reefing-ratio curves, found from the repository root.
DEFAULT_REEFING_TABLE = (
    Path(__file__).resolve().parents[2] / "data" / "coefficients" / "reefing_ratio.csv"
)

REEFING_TABLE_COLUMNS: tuple[str, ...] = ("type", "tau_r", "drag_area_ratio", "source")

#: Statuses of a type in the table's metadata file.
CITED, MISSING = "cited", "missing"


@dataclass(frozen=True)
class ReefingCurve:
    """One type's reefing curve: tau_r = D_r / D_0 [-] -> (C_D S)_r / (C_D S)_0 [-].

    ``unreefed_from_tau_r`` [-]: the source's reefing ratio from which the line no
    longer reefs the canopy (ratio 1 beyond it), or None (refused beyond the curve).
    """

    type: str
    tau_r: np.ndarray
    drag_area_ratio: np.ndarray
    source: str
    unreefed_from_tau_r: float | None


@dataclass(frozen=True)
class ReefingTable:
    """The cited curves, by type, and the reason each missing type has none."""

    path: str
    curves: dict[str, ReefingCurve]
    missing: dict[str, str]


def metadata_path(path: str | os.PathLike) -> Path:
    """The metadata file of a reefing table: ``<name>.meta.yaml`` beside ``<name>.csv``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.meta.yaml")


def _read_types(path: Path) -> dict[str, dict]:
    import yaml

    meta = metadata_path(path)
    try:
        data = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{meta}: metadata of {path.name} not found; it must list every type "
                         "under `types` with its status (cited or missing)") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{meta}: not valid YAML ({type(exc).__name__})") from None
    types = data.get("types") if isinstance(data, dict) else None
    if not isinstance(types, dict) or not types:
        raise InputError(f"{meta}: types: missing required mapping of type -> status")
    for name, entry in types.items():
        status = entry.get("status") if isinstance(entry, dict) else None
        if status not in (CITED, MISSING):
            raise InputError(f"{meta}: types.{name}.status: expected {CITED!r} or {MISSING!r}, "
                             f"got {status!r}")
        key = "source" if status == CITED else "reason"
        if not str(entry.get(key, "")).strip():
            raise InputError(f"{meta}: types.{name}.{key}: missing (a {status} type states its {key})")
        limit = entry.get("unreefed_from_tau_r")
        if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float))
                                  or not 0 < limit <= 1):
            raise InputError(f"{meta}: types.{name}.unreefed_from_tau_r: expected a number in "
                             f"(0, 1], got {limit!r}")
    return types


def _read_rows(path: Path) -> dict[str, list[tuple[float, float, str]]]:
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            if tuple(reader.fieldnames or ()) != REEFING_TABLE_COLUMNS:
                raise InputError(f"{path}: expected the columns {', '.join(REEFING_TABLE_COLUMNS)}, "
                                 f"got {', '.join(reader.fieldnames or ())}")
            rows: dict[str, list[tuple[float, float, str]]] = {}
            for line, row in enumerate(reader, start=2):
                values = []
                for column in ("tau_r", "drag_area_ratio"):
                    try:
                        value = float(row[column])
                    except (TypeError, ValueError):
                        raise InputError(f"{path}: row {line}: {column}: expected a number, "
                                         f"got {row[column]!r}") from None
                    if not 0.0 < value <= 1.0:
                        raise InputError(f"{path}: row {line}: {column}: expected a number in "
                                         f"(0, 1], got {value!r}")
                    values.append(value)
                if not (row["source"] or "").strip():
                    raise InputError(f"{path}: row {line}: source: missing (every row names its source)")
                rows.setdefault(row["type"], []).append((values[0], values[1], row["source"]))
    except FileNotFoundError:
        raise InputError(f"{path}: reefing-ratio table not found") from None
    return rows


def load_reefing_table(path: str | os.PathLike | None = None) -> ReefingTable:
    """Read and validate a reefing-ratio table and its metadata file.

    Parameters
    ----------
    path : CSV with the columns of :data:`REEFING_TABLE_COLUMNS` (``tau_r`` = D_r / D_0
        [-], ``drag_area_ratio`` = (C_D S)_r / (C_D S)_0 [-], each in (0, 1]); default
        :data:`DEFAULT_REEFING_TABLE`. Its metadata ``<name>.meta.yaml`` lists every type
        under ``types`` as ``cited`` (with ``source``, optional ``unreefed_from_tau_r``)
        or ``missing`` (with ``reason``).

    Returns
    -------
    ReefingTable

    Raises
    ------
    InputError
        A missing file or column, a value outside (0, 1], a row without a source, a type
        not in the metadata, a cited type without rows or a missing one with rows, or a
        curve whose tau_r and ratio do not both strictly increase; the message names the
        file and the row or key.
    """
    path = Path(DEFAULT_REEFING_TABLE if path is None else path)
    types = _read_types(path)
    rows = _read_rows(path)
    meta = metadata_path(path)
    curves, missing = {}, {}
    for name in rows:
        if name not in types:
            raise InputError(f"{path}: type {name!r} is not listed in {meta.name} (types)")
    for name, entry in types.items():
        if entry["status"] == MISSING:
            if name in rows:
                raise InputError(f"{path}: type {name!r} has rows but is marked missing in {meta.name}")
            missing[name] = str(entry["reason"]).strip()
            continue
        if name not in rows:
            raise InputError(f"{path}: type {name!r} is marked cited in {meta.name} but has no rows")
        tau, ratio, _ = (np.array(v) for v in zip(*sorted(rows[name])))
        if len(tau) < 2 or np.any(np.diff(tau) <= 0) or np.any(np.diff(ratio) <= 0):
            raise InputError(f"{path}: type {name!r}: tau_r and drag_area_ratio must both strictly "
                             "increase over at least two rows")
        limit = entry.get("unreefed_from_tau_r")
        if limit is not None and not (math.isclose(limit, tau[-1]) and ratio[-1] == 1.0):
            raise InputError(f"{meta}: types.{name}.unreefed_from_tau_r: {limit} must be the curve's "
                             f"last tau_r ({tau[-1]}) with drag_area_ratio 1")
        curves[name] = ReefingCurve(name, tau.astype(float), ratio.astype(float),
                                    str(entry["source"]).strip(),
                                    None if limit is None else float(limit))
    return ReefingTable(str(path), curves, missing)


def drag_area_ratio(parachute_type: str, tau_r: np.ndarray | float,
                    table: ReefingTable | None = None) -> np.ndarray:
    """The drag-area ratio (C_D S)_r / (C_D S)_0 of a reefing ratio, by the type's curve.

    Interpolated by scipy's PCHIP (a piecewise cubic that keeps the data's monotonicity,
    so a larger line never gives a smaller drag area and there is no overshoot between
    points). At and beyond the source's ``unreefed_from_tau_r`` the ratio is 1.

    Parameters
    ----------
    parachute_type : a type of the table (the shipped table cites ``flat_circular`` [2],
        [3]; its metadata lists the types without a curve).
    tau_r : D_r / D_0 [-], the reefing line's diameter over the nominal diameter.
    table : :func:`load_reefing_table`'s table; default the shipped one.

    Returns
    -------
    numpy.ndarray of (C_D S)_r / (C_D S)_0 [-], the shape of ``tau_r``.

    Raises
    ------
    InputError
        A type without a curve (the message says why and that the stage can give its
        drag-area ratio instead), an unknown type, or a tau_r outside the curve's range.
    """
    from scipy.interpolate import PchipInterpolator

    table = load_reefing_table() if table is None else table
    if parachute_type in table.missing:
        raise InputError(f"{table.path}: type {parachute_type!r}: no reefing-ratio curve "
                         f"({table.missing[parachute_type]}); give the stage's drag-area ratio "
                         "(C_D S)_r / (C_D S)_0 instead of tau_r")
    if parachute_type not in table.curves:
        raise InputError(f"{table.path}: unknown type {parachute_type!r} (expected one of: "
                         f"{', '.join([*table.curves, *table.missing])})")
    curve = table.curves[parachute_type]
    tau = np.asarray(tau_r, dtype=float)
    high = 1.0 if curve.unreefed_from_tau_r is not None else curve.tau_r[-1]
    outside = ~((tau >= curve.tau_r[0]) & (tau <= high))
    if np.any(outside):
        bad = float(tau[outside].flat[0])
        span = (f"[{curve.tau_r[0]:g}, {curve.tau_r[-1]:g}]" if curve.unreefed_from_tau_r is None
                else f"[{curve.tau_r[0]:g}, 1] (ratio 1 from {curve.unreefed_from_tau_r:g} on)")
        raise InputError(f"{table.path}: type {parachute_type!r}: tau_r {bad:g} outside the curve's "
                         f"range {span}")
    inside = np.minimum(tau, curve.tau_r[-1])
    return np.asarray(PchipInterpolator(curve.tau_r, curve.drag_area_ratio)(inside), dtype=float)


def reefed_radius(drag_area_ratio: np.ndarray | float,
                  cd_ratio: np.ndarray | float = 1.0) -> np.ndarray:
    """The reefed radius r_r = R_r / R_p of a stage: sqrt(((C_D S)_r / (C_D S)_0) / kappa).

    Derivation in the module's docstring: the model's drag area at radius r_c is
    C_D pi R_p^2 r_c^2 (Eq. 3 of [1]); a reefed canopy with C_D,r = kappa C_D on its own
    projected area has drag-area ratio kappa r_r^2.

    Parameters
    ----------
    drag_area_ratio : (C_D S)_r / (C_D S)_0 [-], in (0, kappa].
    cd_ratio : kappa = C_D,r / C_D [-], the reefed canopy's drag coefficient on its own
        projected area over the full canopy's; 1 (default) is the model's assumption of
        one C_D at every radius.

    Returns
    -------
    numpy.ndarray of r_r [-], in (0, 1]; 1 is a stage at full inflation (not reefed).

    Raises
    ------
    InputError
        A ratio outside (0, kappa] (a reefed stage above the full canopy's radius), or
        kappa <= 0.
    """
    ratio = np.asarray(drag_area_ratio, dtype=float)
    kappa = np.asarray(cd_ratio, dtype=float)
    if np.any(~(kappa > 0.0)):
        raise InputError(f"cd_ratio: expected C_D,r / C_D > 0, got {float(np.min(kappa)):g}")
    bad = ~((ratio > 0.0) & (ratio <= kappa))
    if np.any(bad):
        value = float(np.broadcast_to(ratio, bad.shape)[bad].flat[0])
        raise InputError(f"drag_area_ratio: {value:g} outside (0, C_D,r / C_D]: a reefed stage "
                         "needs a drag area above 0 and a radius at most the full canopy's")
    return np.sqrt(ratio / kappa)


def stage_start(r_r: float, r0: float) -> tuple[float, bool]:
    """Where a first reefed stage starts: (r_c(0), held from the start).

    r_r > r0: the canopy inflates from the bag-strip radius r0 to r_r, (r0, False).
    r_r <= r0: the line stops the canopy in the filling phase that the model does not
    describe; the stage starts held at r_r with dr_c/dt* = 0, r0 taken as the reefed
    bag-strip radius r_r: (r_r, True). Justified in the module's docstring.

    Parameters
    ----------
    r_r : the stage's reefed radius R_r / R_p [-] (:func:`reefed_radius`).
    r0 : the unreefed canopy's radius at bag strip R_0 / R_p [-] (0.25 in [1]).
    """
    if not (0.0 < r_r <= 1.0 and 0.0 < r0 < 1.0):
        raise InputError(f"stage_start: expected 0 < r_r <= 1 and 0 < r0 < 1, got r_r {r_r!r}, r0 {r0!r}")
    return (r_r, True) if r_r <= r0 else (r0, False)


def line_radial_force(r_r: np.ndarray | float, velocity_ratio: np.ndarray | float,
                      f_x: np.ndarray | float, c_r: np.ndarray | float,
                      x0: np.ndarray | float) -> np.ndarray:
    """The reefing line's radial force over q0 S_p, from the held state: Eq. 9 of [1] at
    r_c = r_r, dr_c/dt* = d2r_c/dt*2 = 0.

    f_r = 2 C_R r_r^2 u^2 sin(theta) - f_x tan(theta), a = x0 - pi r_r / 2,
    sin(theta) = r_r / a, tan(theta) = r_r / sqrt(a^2 - r_r^2).

    Parameters
    ----------
    r_r : the held radius R_r / R_p [-].
    velocity_ratio : u = dx_f/dt* = V / V0 [-] (the canopy moves with the forebody).
    f_x : the line force over q0 S_p [-] of the held state.
    c_r : the radial force coefficient C_R [-].
    x0 : (L_s + R_0) / R_p [-].

    Returns
    -------
    numpy.ndarray of f_r = F_R / (q0 S_p) [-]; <= 0 where the line is slack; NaN where
    the cone-sphere does not exist (a <= r_r).
    """
    r = np.asarray(r_r, dtype=float)
    a = np.asarray(x0, dtype=float) - 0.5 * math.pi * r
    with np.errstate(invalid="ignore", divide="ignore"):
        f2 = np.where(a > r, np.sqrt(np.where(a > r, a * a - r * r, 1.0)), np.nan)
        u = np.asarray(velocity_ratio, dtype=float)
        return 2.0 * np.asarray(c_r) * r * r * u * u * (r / a) - np.asarray(f_x) * (r / f2)


def reefing_line_tension_N(radial_force: np.ndarray | float, dynamic_pressure_Pa: np.ndarray | float,
                           sp_m2: np.ndarray | float) -> np.ndarray:
    """The reefing line's hoop tension T [N] = f_r q0 S_p / (2 pi).

    Parameters
    ----------
    radial_force : f_r = F_R / (q0 S_p) [-] (:func:`line_radial_force`).
    dynamic_pressure_Pa : q0 = rho V0^2 / 2 at deployment [Pa].
    sp_m2 : S_p = pi R_p^2, the model's projected area at full inflation [m^2].

    Returns
    -------
    numpy.ndarray of T [N].
    """
    return (np.asarray(radial_force, dtype=float) * np.asarray(dynamic_pressure_Pa, dtype=float)
            * np.asarray(sp_m2, dtype=float) / (2.0 * math.pi))


def catch_impulse_N_s(r_r: float, radial_velocity: float, k_c: float, b_r: float,
                      density_kg_m3: float, rp_m: float, velocity_m_s: float) -> float:
    """The radial impulse [N s] that the line takes when it stops a canopy reaching r_r
    at dr_c/dt* = w > 0 (inelastic line): (k_c r_r^2 + B_r r_r^3) w (4/3) rho pi R_p^3 V0.
    Its hoop share is this over 2 pi.

    Parameters
    ----------
    r_r : R_r / R_p [-]; radial_velocity : w = dr_c/dt* [-] just before the catch;
    k_c, b_r : the canopy mass ratio and radial apparent mass coefficient [-];
    density_kg_m3 : rho [kg/m^3]; rp_m : R_p [m]; velocity_m_s : V0 [m/s].
    """
    unit = 4.0 / 3.0 * density_kg_m3 * math.pi * rp_m**3 * velocity_m_s
    return (k_c * r_r**2 + b_r * r_r**3) * max(radial_velocity, 0.0) * unit
