"""US Standard Atmosphere 1976 at the deployment altitude, vectorised.

The standard's layer equations [1] below 86 km, evaluated on whole arrays with numpy: the
geopotential height H = r0 Z / (r0 + Z) of a geometric altitude Z, the layer b whose base
H_b lies below H (a boundary belongs to the layer under it), the temperature T = T_b +
L_b (H - H_b), the pressure

    P = P_b exp(-g0 M0 (H - H_b) / (R* T_b))        (isothermal layer, L_b = 0),
    P = P_b (T_b / T)^(g0 M0 / (R* L_b))           (otherwise),

the density rho = P M0 / (R* T) and the speed of sound a = (gamma R* T / M0)^(1/2). The
constants, base pressures and the order of every operation are those of
``fluids.atmosphere.ATMOSPHERE_1976`` [2], the scalar implementation that this module
replaces for speed (about 1.6 us a call, well under 0.1 us a value here); exp and
the power are the C library's, as there (through pyarrow.compute, whose kernels call it in
compiled loops), so the two agree to the last bit (tested over
the whole range, and to 1e-10 relative at the least).

References
----------
.. [1] U.S. Standard Atmosphere, 1976, NOAA-S/T 76-1562, NOAA, NASA and USAF, 1976.
.. [2] Bell, C. et al., fluids: fluid dynamics component of Chemical Engineering Design
       Library (ChEDL), https://github.com/CalebBell/fluids.
"""

from __future__ import annotations

import numpy as np
import pyarrow.compute as pc

from pipeline import io

#: Geometric altitudes over which the standard is used [m]: from its lowest tabulated
#: altitude to 86 km, where its homogeneous-mixture layers end.
ALTITUDE_RANGE_M = (-5000.0, 86000.0)

#: Layer bases: geopotential height H_b [m], temperature gradient L_b [K/m], base
#: temperature T_b [K] and base pressure P_b [Pa] (the values of [2]).
LAYER_BASE_H_M = np.array([0.0, 11e3, 20e3, 32e3, 47e3, 51e3, 71e3, 84852.0])
LAYER_GRADIENT_K_M = np.array([-6.5e-3, 0.0, 1e-3, 2.8e-3, 0.0, -2.8e-3, -2e-3, 0.0])
LAYER_BASE_T_K = np.array([288.15, 216.65, 216.65, 228.65, 270.65, 270.65, 214.65, 186.946])
LAYER_BASE_P_PA = np.array([101325.0, 22632.06397346291, 5474.8886696777745, 868.0186847552279,
                            110.90630555496608, 66.93887311868738, 3.956420428040732,
                            0.3733835899762159])
#: Effective Earth radius r0 [m], standard gravity g0 [m/s^2], molar mass M0 [kg/kmol],
#: gas constant R* [J/(kmol K)].
EARTH_RADIUS_M = 6356766.0
G0 = 9.80665
MOLAR_MASS = 28.9644
GAS_CONSTANT = 8314.32
#: M0 / R* [kg K/J] and gamma R* / M0 [J/(kg K)] as [2] writes them.
DENSITY_FACTOR = 0.00348367635597379
SOUND_FACTOR = 401.87430086589046


def _libm_exp(values: np.ndarray) -> np.ndarray:
    """exp of every value with the C library's rounding, as [2] gets it (``math.exp``),
    where numpy's vectorised ``exp`` may differ in the last bit: Arrow's kernel calls the
    C library's ``exp`` in a compiled loop, without the GIL."""
    return io.column_values(pc.exp(io.arrow_array(values)))


def _libm_pow(values: np.ndarray, exponent: float) -> np.ndarray:
    """values ** exponent with the C library's rounding (``math.pow``), as :func:`_libm_exp`."""
    return io.column_values(pc.power(io.arrow_array(values), io.arrow_array(np.array([exponent]))[0]))


def atmosphere(altitude_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Density, speed of sound, temperature and pressure of the US 1976 atmosphere.

    Parameters
    ----------
    altitude_m : array_like of float
        Geometric altitude above mean sea level [m], within :data:`ALTITUDE_RANGE_M`.

    Returns
    -------
    density_kg_m3 : ndarray
        Air density [kg/m^3].
    sound_speed_m_s : ndarray
        Speed of sound [m/s].
    temperature_K : ndarray
        Kinetic temperature [K].
    pressure_Pa : ndarray
        Static pressure [Pa].

    All shaped like ``altitude_m``.

    Raises
    ------
    ValueError
        An altitude that is not finite or lies outside :data:`ALTITUDE_RANGE_M`.
    """
    z = np.asarray(altitude_m, dtype=float)
    flat = z.ravel()
    # min and max are NaN if any value is: one reduction each rather than four masks
    if flat.size and not (flat.min() >= ALTITUDE_RANGE_M[0] and flat.max() <= ALTITUDE_RANGE_M[1]):
        outside = ~np.isfinite(flat) | (flat < ALTITUDE_RANGE_M[0]) | (flat > ALTITUDE_RANGE_M[1])
        raise ValueError(
            f"altitude {flat[outside][0]:g} m is outside the US 1976 range used here "
            f"[{ALTITUDE_RANGE_M[0]:g}, {ALTITUDE_RANGE_M[1]:g}] m"
        )
    height = EARTH_RADIUS_M * flat / (EARTH_RADIUS_M + flat)
    temperature = np.empty_like(height)
    pressure = np.empty_like(height)
    for b, rows in _layer_rows(height):
        above = height[rows] - LAYER_BASE_H_M[b]
        temperature[rows] = LAYER_BASE_T_K[b] + LAYER_GRADIENT_K_M[b] * above
        if LAYER_GRADIENT_K_M[b] == 0.0:
            decay = -G0 * MOLAR_MASS * above / (GAS_CONSTANT * LAYER_BASE_T_K[b])
            pressure[rows] = LAYER_BASE_P_PA[b] * _libm_exp(decay)
        else:
            exponent = G0 * MOLAR_MASS / (GAS_CONSTANT * LAYER_GRADIENT_K_M[b])
            pressure[rows] = LAYER_BASE_P_PA[b] * _libm_pow(LAYER_BASE_T_K[b] / temperature[rows], exponent)
    density = pressure * DENSITY_FACTOR / temperature
    sound = np.sqrt(SOUND_FACTOR * temperature)
    shape = z.shape
    return (density.reshape(shape), sound.reshape(shape), temperature.reshape(shape),
            pressure.reshape(shape))


def _layer_rows(height: np.ndarray) -> list[tuple[int, slice | np.ndarray]]:
    """(layer, its rows) for each layer that holds a height: the layer b whose base lies
    below the height (a base belongs to the layer under it; below the lowest base, the
    lowest layer). One slice of every row when all heights lie in one layer, as a case
    block's nearly always do: no masks to build."""
    if height.size == 0:
        return []
    lowest, highest = np.searchsorted(LAYER_BASE_H_M, [height.min(), height.max()], side="left") - 1
    lowest, highest = max(int(lowest), 0), max(int(highest), 0)
    if lowest == highest:
        return [(lowest, slice(None))]
    layer = np.clip(np.searchsorted(LAYER_BASE_H_M, height, side="left") - 1, 0, LAYER_BASE_H_M.size - 1)
    return [(b, layer == b) for b in np.flatnonzero(np.bincount(layer, minlength=LAYER_BASE_H_M.size)).tolist()]
