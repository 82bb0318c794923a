"""The fields of an experiment file: dotted path, column, unit, default and valid range,
and the checks of one value against its field.

Every numeric input of ``experiments/*.yaml`` (reference: ``experiments/README.md``) is a
:class:`FieldSpec` of one of three tables: :data:`DIMENSIONAL_FIELDS` (engineering units,
sections ``parachute``, ``forebody``, ``deployment``, ``coefficients``),
:data:`DIMENSIONLESS_FIELDS` (the model's groups directly, section ``dimensionless``) and
:data:`NUMERICS_FIELDS`. The defaults are the paper's parametric-study values [1].

A dispersion must stay inside its field's valid range (:func:`check_support`): a
distribution whose support leaves it is refused, not clipped. The ends of a continuous
support may touch an open bound, as they have zero probability and are never drawn.
Inside the valid range, a value or a support beyond the field's physical range
(:mod:`pipeline.physics.limits`: faster than escape speed, ...) is refused the same
way, and an unusual one is warned of.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] U.S. Standard Atmosphere, 1976, NOAA-S/T 76-1562 (tables from -5 km to 1000 km;
       this project uses it up to 86 km, where its homogeneous-mixture layers end).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.experiments.distributions import Distribution, parse_distribution
from pipeline.physics.limits import check_physical, check_physical_support
from pipeline.model.inputs import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    DEFAULT_T_MAX,
    PAPER_B_R,
    PAPER_B_X,
    PAPER_CANOPY_MASS_FRACTION,
    PAPER_FROUDE,
    PAPER_R0,
    PAPER_RP_OVER_D0,
    PAPER_X0,
)

SAMPLING_METHODS = ("monte_carlo", "latin_hypercube", "sobol")

#: The word that stands for "from the calibration" in ``c_r_over_c_d``.
CALIBRATION = "calibration"
#: The word that stands for the paper's C_R / C_D (0.77, fitted under the subsonic C_D).
PAPER = "paper"

#: 2^11: a power of two (Sobol' balance) above the 1705 cases the design load needs.
DEFAULT_N = 2048
DEFAULT_SEED = 0
DEFAULT_METHOD = "sobol"

#: Default of a field that must be given.
REQUIRED = object()
#: Default of an optional field with no default (part of an either-or group).
ABSENT = object()


@dataclass(frozen=True)
class FieldSpec:
    """One numeric input: dotted path, column in ``cases.parquet``, unit, default, range.

    ``default`` is a value, ``REQUIRED`` or ``ABSENT`` (optional, filled in by a rule).
    The valid range is [low, high], each end open when ``low_open``/``high_open``.
    """

    path: str
    column: str
    unit: str
    default: Any
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    allow_inf: bool = False
    dispersible: bool = True
    doc: str = ""

    def range_text(self) -> str:
        lo, hi = self.low, self.high
        if hi == math.inf and not self.allow_inf:
            return f"> {lo:g}" if self.low_open else f">= {lo:g}"
        if hi == math.inf and self.allow_inf:
            return (f"> {lo:g}" if self.low_open else f">= {lo:g}") + " (inf allowed)"
        left = "(" if self.low_open else "["
        right = ")" if self.high_open else "]"
        return f"in {left}{lo:g}, {hi:g}{right}"

    def contains(self, value: float) -> bool:
        if math.isinf(value) and value > 0:
            return self.allow_inf and self.high == math.inf
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below


_INF = math.inf
_HALF_PI = math.pi / 2

DIMENSIONAL_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("parachute.d0_m", "d0_m", "m", REQUIRED, 0, _INF, low_open=True,
              doc="constructed (nominal) diameter D_0"),
    FieldSpec("parachute.mass_kg", "parachute_mass_kg", "kg", REQUIRED, 0, _INF, low_open=True,
              doc="parachute mass m_p (canopy, lines, riser)"),
    FieldSpec("parachute.canopy_mass_fraction", "canopy_mass_fraction", "1", PAPER_CANOPY_MASS_FRACTION, 0, 1,
              doc="m_c / m_p; [1] assumed 1/2"),
    FieldSpec("parachute.line_length_m", "line_length_m", "m", ABSENT, 0, _INF, low_open=True,
              doc="suspension-line length L_s; default D_0 as in [1]"),
    FieldSpec("parachute.rp_over_d0", "rp_over_d0", "1", PAPER_RP_OVER_D0, 0, 0.5, low_open=True,
              doc="R_p / D_0, projected radius at full inflation over constructed diameter"),
    FieldSpec("forebody.mass_kg", "forebody_mass_kg", "kg", REQUIRED, 0, _INF,
              doc="forebody (payload) mass m_f"),
    FieldSpec("deployment.altitude_m", "altitude_m", "m", REQUIRED, -5000.0, 86000.0,
              doc="geometric altitude at the start of inflation [2]"),
    FieldSpec("deployment.mach", "mach", "1", ABSENT, 0, _INF, low_open=True,
              doc="Mach number at the start of inflation"),
    FieldSpec("deployment.velocity_m_s", "velocity_m_s", "m/s", ABSENT, 0, _INF, low_open=True,
              doc="true airspeed V_0 at the start of inflation"),
    FieldSpec("deployment.trajectory_angle_deg", "trajectory_angle_deg", "deg", 0.0, -90, 90,
              doc="flight-path angle gamma_0, positive below the horizontal"),
    FieldSpec("deployment.density_factor", "density_factor", "1", 1.0, 0, _INF, low_open=True,
              doc="multiplies the US 1976 density"),
    FieldSpec("coefficients.c_d_factor", "c_d_factor", "1", 1.0, 0, _INF, low_open=True,
              doc="multiplies the type's C_D(Mach) table"),
    FieldSpec("coefficients.c_r_over_c_d", "c_r_over_c_d", "1", CALIBRATION, 0, _INF, low_open=True,
              doc="C_R / C_D, or 'calibration', or 'paper'"),
    FieldSpec("coefficients.b_x", "b_x", "1", PAPER_B_X, 0, _INF, doc="axial apparent-mass coefficient"),
    FieldSpec("coefficients.b_r", "b_r", "1", PAPER_B_R, 0, _INF, low_open=True,
              doc="radial apparent-mass coefficient"),
    FieldSpec("coefficients.r0", "r0", "1", PAPER_R0, 0, 1, low_open=True, high_open=True,
              doc="initial r_c = R_c / R_p"),
)

DIMENSIONLESS_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("dimensionless.k_t", "k_t", "1", REQUIRED, 0, _INF, low_open=True, allow_inf=True,
              doc="total system mass ratio; .inf for a wind tunnel"),
    FieldSpec("dimensionless.k_p", "k_p", "1", REQUIRED, 0, _INF, doc="parachute mass ratio"),
    FieldSpec("dimensionless.k_c", "k_c", "1", ABSENT, 0, _INF, doc="canopy mass ratio"),
    FieldSpec("dimensionless.canopy_mass_fraction", "canopy_mass_fraction", "1", ABSENT, 0, 1,
              doc="k_c / k_p when k_c is not given; default 1/2 [1]"),
    FieldSpec("dimensionless.c_d", "c_d", "1", ABSENT, 0, _INF, low_open=True,
              doc="drag coefficient on S_p"),
    FieldSpec("dimensionless.mach", "mach", "1", ABSENT, 0, _INF, low_open=True,
              doc="Mach number for the C_D table (instead of c_d)"),
    FieldSpec("dimensionless.c_d_factor", "c_d_factor", "1", ABSENT, 0, _INF, low_open=True,
              doc="multiplies the C_D table; with mach only"),
    FieldSpec("dimensionless.c_r", "c_r", "1", ABSENT, 0, _INF, low_open=True,
              doc="radial force coefficient"),
    FieldSpec("dimensionless.c_r_over_c_d", "c_r_over_c_d", "1", ABSENT, 0, _INF, low_open=True,
              doc="C_R / C_D when c_r is not given, or 'calibration' (the default)"),
    FieldSpec("dimensionless.b_x", "b_x", "1", PAPER_B_X, 0, _INF),
    FieldSpec("dimensionless.b_r", "b_r", "1", PAPER_B_R, 0, _INF, low_open=True),
    FieldSpec("dimensionless.froude", "froude", "1", PAPER_FROUDE, 0, _INF, low_open=True, allow_inf=True,
              doc="V_0 / sqrt(g R_p); .inf for no gravity; [1] used 100"),
    FieldSpec("dimensionless.x0", "x0", "1", PAPER_X0, 1 + _HALF_PI, _INF, low_open=True,
              doc="(L_s + R_0) / R_p; the cone-sphere exists at r_c = 1 only if x0 > 1 + pi/2"),
    FieldSpec("dimensionless.r0", "r0", "1", PAPER_R0, 0, 1, low_open=True, high_open=True),
    FieldSpec("dimensionless.gamma0", "gamma0", "rad", 0.0, -_HALF_PI, _HALF_PI,
              doc="initial trajectory angle, positive below the horizontal"),
)

NUMERICS_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("numerics.rtol", "rtol", "1", DEFAULT_RTOL, 0, 1, low_open=True, high_open=True, dispersible=False),
    FieldSpec("numerics.atol", "atol", "1", DEFAULT_ATOL, 0, _INF, low_open=True, dispersible=False),
    FieldSpec("numerics.t_max", "t_max", "1", DEFAULT_T_MAX, 0, _INF, low_open=True, dispersible=False,
              doc="end of integration in t* = t V_0 / R_p"),
)

#: The model-form factors (section ``model_form``, :mod:`pipeline.experiments.model_form`):
#: never written in a file, always resolved from the test-data residuals.
MODEL_FORM_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("model_form.force_factor", "model_form_force_factor", "1", ABSENT, 0, _INF, low_open=True,
              doc="multiplies the model's peak force: ln F from the residuals' predictive distribution"),
    FieldSpec("model_form.time_factor", "model_form_time_factor", "1", ABSENT, 0, _INF, low_open=True,
              doc="multiplies the model's inflation time: ln F from the residuals' predictive distribution"),
    # the reconstruction scheme's three dimensions of the design: (ln C_R/C_D, ln force factor) =
    # location + L z / sqrt(w)
    FieldSpec("model_form.c_r_score", "model_form_c_r_score", "1", ABSENT,
              doc="normal score z_1 of the reconstructed (ln C_R/C_D, ln force factor)"),
    FieldSpec("model_form.force_score", "model_form_force_score", "1", ABSENT,
              doc="normal score z_2 of the reconstructed (ln C_R/C_D, ln force factor)"),
    FieldSpec("model_form.chi2_weight", "model_form_chi2_weight", "1", ABSENT, 0, _INF, low_open=True,
              doc="w = chi2(df) / df of the reconstruction's multivariate Student-t"),
)

SECTIONS = {
    "dimensional": ("parachute", "forebody", "deployment", "coefficients"),
    "dimensionless": ("dimensionless",),
}
TOP_LEVEL = ("name", "description", *SECTIONS["dimensional"], "dimensionless",
              "model_form", "reefing", "numerics", "sampling", "correlations")
SAMPLING_KEYS = ("method", "n", "seed")
FIELDS = {f.path: f for f in (*DIMENSIONAL_FIELDS, *DIMENSIONLESS_FIELDS, *NUMERICS_FIELDS, *MODEL_FORM_FIELDS)}


def field_spec(path: str) -> FieldSpec:
    """The :class:`FieldSpec` of a dotted path (``"deployment.altitude_m"``)."""
    return FIELDS[path]



def field_error(source: str, path: str, message: str) -> InputError:
    return InputError(f"{source}: {path}: {message}" if path else f"{source}: {message}")


def parse_number(value: Any, spec: FieldSpec, source: str) -> float:
    if isinstance(value, str) and spec.allow_inf and value.strip().lower() in ("inf", "+inf", "infinity"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise field_error(source, spec.path, f"expected a number{' or a distribution' if spec.dispersible else ''}, "
                                             f"got {value!r}")
    try:
        out = float(value)
    except OverflowError:  # an integer beyond any float
        raise field_error(source, spec.path, f"must be {spec.range_text()}, got an integer of "
                                             f"{len(str(value))} digits") from None
    if math.isnan(out):
        raise field_error(source, spec.path, "expected a number, got NaN")
    if not spec.contains(out):
        raise field_error(source, spec.path, f"must be {spec.range_text()}, got {out:g}")
    check_physical(spec.column, out, f"{source}: {spec.path}", spec.unit)
    return out


def parse_integer(value: Any, source: str, path: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer)) or (
        isinstance(value, float) and (not math.isfinite(value) or value != int(value))
    ):
        raise field_error(source, path, f"expected an integer, got {value!r}")
    out = int(value)
    if out < minimum:
        raise field_error(source, path, f"must be an integer >= {minimum}, got {out}")
    if out >= 2**63:
        raise field_error(source, path, f"must be below 2**63, got {out}")
    return out


def check_support(dist: Distribution, spec: FieldSpec, source: str) -> None:
    lo, hi = dist.support()
    low_ok = lo > spec.low or (lo == spec.low and (not spec.low_open or dist.is_continuous))
    if hi == math.inf:
        high_ok = spec.high == math.inf and (spec.allow_inf or dist.kind != "discrete")
    else:
        high_ok = hi < spec.high or (hi == spec.high and (not spec.high_open or dist.is_continuous))
    if low_ok and high_ok:
        check_physical_support(spec.column, lo, hi, f"{source}: {spec.path}")
        return
    side = f"down to {lo:g}" if not low_ok else f"up to {hi:g}"
    raise field_error(
        source, spec.path,
        f"a {dist.kind} distribution here can take values {side}, outside the valid range "
        f"({spec.range_text()}); truncate it (truncated_normal with low/high) or use a bounded "
        "or positive kind",
    )


def parse_value(raw: Any, spec: FieldSpec, source: str) -> float | Distribution | str:
    if isinstance(raw, Mapping):
        if not spec.dispersible:
            raise field_error(source, spec.path, "cannot be dispersed: give a number")
        if "dist" not in raw:
            raise field_error(source, f"{spec.path}.dist", "missing required field of a distribution "
                                                           "(a mapping here is a dispersion)")
        dist = parse_distribution(raw, f"{source}: {spec.path}", allow_inf_values=spec.allow_inf)
        check_support(dist, spec, source)
        return dist
    if spec.path.endswith("c_r_over_c_d") and raw in (CALIBRATION, PAPER):
        return raw
    if raw is None:
        raise field_error(source, spec.path, "expected a number or a distribution, got nothing")
    return parse_number(raw, spec, source)
