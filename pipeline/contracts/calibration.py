"""``metrics/calibration.json``: the C_R / C_D fit that the calibrate stage hands on.

C_R / C_D is fitted under a rule for C_D (:data:`C_D_RULES`), and a fitted ratio belongs
to its rule: C_R = (C_R / C_D) C_D holds only with the C_D it was fitted with. ``fits``
holds one least-squares fit per rule, each stating its ``c_d_rule`` and carrying its own
profile and bootstrap intervals: ``fits.subsonic`` (the paper's inflation-time fit) and
``fits.mach_table`` (the Monte Carlo's rule) are the least-squares fits, written once. The
top-level paper-style single point (``c_r_over_c_d``), the B_r trade and the points are
those of the rule ``c_d_rule``. A user of a ratio takes the fit of the rule it applies
(:meth:`Calibration.fit`).

The calibrate stage writes it (:meth:`Calibration.to_json`); the compare stage, the
sampling of ``c_r_over_c_d: calibration`` and the report read it
(:meth:`Calibration.from_json`). Reading is strict: a missing file, text that is not
JSON, a missing key, a number that is not finite where one is required, an interval that
is not two finite numbers with lower <= upper, or a ratio that is not positive raises
:class:`pipeline.errors.InputError` naming the file and the key (dotted for nested keys:
``anchor.k_t``, ``points[3].mach``). Writing applies the same checks first, so that no
later stage is handed a file it would refuse.

JSON has no infinity and no NaN: :func:`pipeline.io.write_json` writes both as null.
Where the file may hold one (``froude`` and ``k_t`` infinite: no gravity, a wind tunnel;
a single-point fit of the B_r trade that has no root, a paper residual where the paper's
ratio does not open the canopy: NaN) null reads back as that value; anywhere else null is
refused.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pipeline import io
from pipeline.contracts import type_fits
from pipeline.contracts.reader import Interval, FieldReader
from pipeline.errors import InputError, require_upstream

#: The C_D rules a fit can be made under: ``subsonic``, the type's subsonic C_D at every
#: point (the paper's inflation-time fit); ``mach_table``, C_D(Mach) of each point from the
#: drag table (the Monte Carlo's rule). Both on the model's projected area pi R_p^2.
C_D_RULES: tuple[str, ...] = ("subsonic", "mach_table")


def _plain(value: Any) -> Any:
    """JSON data of a contract value: a dataclass as a mapping in its field order, an
    :class:`Interval` as ``[lower, upper]``, tuples as lists."""
    if isinstance(value, Interval):
        return value.to_list()
    if hasattr(value, "__dataclass_fields__"):
        return {name: _plain(getattr(value, name)) for name in value.__dataclass_fields__}
    if isinstance(value, Mapping):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


@dataclass(frozen=True)
class BootstrapSummary:
    """The pairs bootstrap of the least-squares C_R / C_D: replicates, seed, median and
    standard deviation of the replicates [-]."""

    n: int
    seed: int
    median: float
    std: float

    @classmethod
    def read(cls, r: FieldReader) -> BootstrapSummary:
        return cls(r.integer("n"), r.integer("seed"), r.number("median", positive=True), r.number("std"))


@dataclass(frozen=True)
class RuleFit:
    """The least-squares C_R / C_D on log t_i* under one C_D rule, with its intervals.

    Attributes
    ----------
    c_d_rule : one of :data:`C_D_RULES`.
    c_r_over_c_d : the fit [-], and its intervals [-]: ``_ci95`` profile likelihood (the
        calibration's ``profile_method``), ``_lr_ci95`` likelihood ratio, ``_bootstrap_ci95``
        pairs-bootstrap percentile (see :class:`BootstrapSummary`).
    log_residual_std : scatter of log t_i* about the fit [-]; at_bound : fit on a search bound.
    c_d : the C_D of each fitted point under the rule, in the order of ``rows`` [-].
    """

    c_d_rule: str
    c_r_over_c_d: float
    c_r_over_c_d_ci95: Interval
    c_r_over_c_d_lr_ci95: Interval
    c_r_over_c_d_bootstrap_ci95: Interval
    bootstrap: BootstrapSummary
    log_residual_std: float
    at_bound: bool
    c_d: tuple[float, ...]

    @classmethod
    def read(cls, r: FieldReader) -> RuleFit:
        rule = r.text("c_d_rule")
        if rule not in C_D_RULES:
            raise r.fail("c_d_rule", f"unknown C_D rule {rule!r}; known: {', '.join(C_D_RULES)}")
        return cls(
            rule, r.number("c_r_over_c_d", positive=True), r.interval("c_r_over_c_d_ci95", positive=True),
            r.interval("c_r_over_c_d_lr_ci95", positive=True), r.interval("c_r_over_c_d_bootstrap_ci95", positive=True),
            BootstrapSummary.read(r.child("bootstrap")), r.number("log_residual_std"), r.flag("at_bound"),
            r.numbers("c_d", positive=True),
        )

    def to_dict(self) -> dict[str, Any]:
        """The fit's mapping, as the file holds it."""
        return _plain(self)

def _test_row(r: FieldReader) -> tuple[str, int, float, bool, float]:
    """``source``, ``row``, ``k_t`` (null: inf), ``wind_tunnel``, ``k_p`` of a fitted test row."""
    return (r.text("source"), r.integer("row"), r.number("k_t", positive=True, null=math.inf), r.flag("wind_tunnel"),
            r.number("k_p", positive=True))


@dataclass(frozen=True)
class AnchorPoint:
    """The point of the paper-style single-point fit.

    Attributes
    ----------
    source, row : where it is in the test-data table.
    k_t : total system mass ratio [-]; ``inf`` for a wind tunnel.
    wind_tunnel : True when k_t is infinite.
    k_p : parachute mass ratio [-].
    t_inflation : measured t_i* [-].
    log_sigma, dof : the scatter of log t_i* taken for the point, and its degrees of freedom.
    """

    source: str
    row: int
    k_t: float
    wind_tunnel: bool
    k_p: float
    t_inflation: float
    log_sigma: float
    dof: int

    @classmethod
    def read(cls, r: FieldReader) -> AnchorPoint:
        return cls(*_test_row(r), r.number("t_inflation", positive=True), r.number("log_sigma"), r.integer("dof"))


@dataclass(frozen=True)
class BrTradeEntry:
    """The least-squares and single-point C_R / C_D at one fixed B_r [-] (the single-point
    value NaN where it has no root in the search range)."""

    b_r: float
    c_r_over_c_d: float
    log_residual_std: float
    c_r_over_c_d_single_point: float

    @classmethod
    def read(cls, r: FieldReader) -> BrTradeEntry:
        return cls(
            r.number("b_r", positive=True), r.number("c_r_over_c_d", positive=True), r.number("log_residual_std"),
            r.number("c_r_over_c_d_single_point", positive=True, null=math.nan),
        )


@dataclass(frozen=True)
class CalibrationPoint:
    """One fitted point: its conditions, measured and fitted t_i*, and log residuals [-].

    ``k_t`` is ``inf`` for a wind tunnel, ``mach`` NaN where the table has none, and
    ``log_residual_paper`` NaN where the paper's C_R / C_D does not open the canopy.
    """

    source: str
    row: int
    k_t: float
    wind_tunnel: bool
    k_p: float
    mach: float
    t_inflation: float
    t_inflation_model_lsq: float
    log_residual_lsq: float
    log_residual_paper: float

    @classmethod
    def read(cls, r: FieldReader) -> CalibrationPoint:
        return cls(
            *_test_row(r), r.number("mach", null=math.nan), r.number("t_inflation", positive=True),
            r.number("t_inflation_model_lsq", positive=True), r.number("log_residual_lsq"),
            r.number("log_residual_paper", null=math.nan),
        )


@dataclass(frozen=True)
class Calibration:
    """The calibration of C_R / C_D, as ``metrics/calibration.json`` holds it.

    Attributes
    ----------
    c_r_over_c_d, c_r_over_c_d_ci95 : the paper-style fit at the anchor point, and its
        interval from the least-squares scatter [-].
    n_points : number of points fitted.
    c_d_rule : the C_D rule of the fits above, of ``b_r_trade`` and of ``points`` (one of
        :data:`C_D_RULES`; the calibrate stage's is ``subsonic``).
    c_d_subsonic : the subsonic drag coefficient of the fit, on the model's projected area
        pi R_p^2 with R_p = ``rp_over_d0`` D_0 [-].
    rp_over_d0 : R_p / D_0 of the test data's dimensionless groups (the paper's 0.35) [-].
    drag_table_area_ratio : S_p / S_0 of the drag table's C_D (its metadata) [-].
    b_x, b_r, k_c_over_k_p, froude, x0, r0 : the model's other inputs in the fit [-]
        (froude ``inf``: no gravity).
    parachute_type : the type fitted.
    level : confidence level of the intervals.
    profile_method : ``"f"`` or ``"lr"``.
    anchor : see :class:`AnchorPoint`.
    paper_c_r_over_c_d, log_residual_std_paper : the paper's ratio and the scatter about
        it (NaN where it does not open every canopy) [-].
    fits : C_D rule -> :class:`RuleFit`, the least-squares fit under each rule, with its
        intervals and scatter (``c_d_rule``'s among them: :attr:`lsq`).
    b_r_trade : see :class:`BrTradeEntry`.
    rows : the table rows fitted; points : see :class:`CalibrationPoint`.
    by_type : parachute type -> :class:`~pipeline.contracts.type_fits.TypeFit`, C_R / C_D of
        each type of the calibrating rows under C_D(Mach) (the Monte Carlo's rule); the
        top-level fits above are of ``parachute_type`` alone.
    min_time_tests : the fewest own rows with a time for which a type is fitted on its own
        rows (else pooled); 0 where the file has no ``by_type``.
    """

    c_r_over_c_d: float
    c_r_over_c_d_ci95: Interval
    n_points: int
    c_d_rule: str
    c_d_subsonic: float
    rp_over_d0: float
    drag_table_area_ratio: float
    b_x: float
    b_r: float
    k_c_over_k_p: float
    froude: float
    x0: float
    r0: float
    parachute_type: str
    level: float
    profile_method: str
    anchor: AnchorPoint
    paper_c_r_over_c_d: float
    log_residual_std_paper: float
    fits: Mapping[str, RuleFit]
    b_r_trade: tuple[BrTradeEntry, ...]
    rows: tuple[int, ...]
    points: tuple[CalibrationPoint, ...]
    by_type: Mapping[str, type_fits.TypeFit] = field(default_factory=dict)
    min_time_tests: int = 3

    @classmethod
    def from_dict(cls, data: Any, origin: str = "calibration") -> Calibration:
        """The calibration from parsed JSON, every key checked (see the module notes).

        Raises
        ------
        InputError
            Naming ``origin`` and the first key that is missing or malformed.
        """
        r = FieldReader(data, origin)
        calibration = cls(
            c_r_over_c_d=r.number("c_r_over_c_d", positive=True),
            c_r_over_c_d_ci95=r.interval("c_r_over_c_d_ci95", positive=True),
            n_points=r.integer("n_points"),
            c_d_rule=r.text("c_d_rule"),
            c_d_subsonic=r.number("c_d_subsonic", positive=True),
            rp_over_d0=r.number("rp_over_d0", positive=True),
            drag_table_area_ratio=r.number("drag_table_area_ratio", positive=True),
            b_x=r.number("b_x"),
            b_r=r.number("b_r", positive=True),
            k_c_over_k_p=r.number("k_c_over_k_p"),
            froude=r.number("froude", positive=True, null=math.inf),
            x0=r.number("x0", positive=True),
            r0=r.number("r0", positive=True),
            parachute_type=r.text("parachute_type"),
            level=r.number("level", positive=True),
            profile_method=r.text("profile_method"),
            anchor=AnchorPoint.read(r.child("anchor")),
            paper_c_r_over_c_d=r.number("paper_c_r_over_c_d", positive=True),
            log_residual_std_paper=r.number("log_residual_std_paper", null=math.nan),
            fits={rule: RuleFit.read(fit) for rule, fit in r.mapping("fits").items()},
            b_r_trade=tuple(BrTradeEntry.read(entry) for entry in r.children("b_r_trade")),
            rows=r.integers("rows"),
            points=tuple(CalibrationPoint.read(point) for point in r.children("points")),
            # by_type is refused where it is used (:meth:`type_fit`), so that a calibration
            # written before the per-type fits still serves the stages that need none
            by_type={kind: type_fits.TypeFit.read(fit) for kind, fit in r.mapping("by_type").items()}
            if "by_type" in r.data else {},
            min_time_tests=r.integer("min_time_tests") if "by_type" in r.data else 0,
        )
        if calibration.anchor.wind_tunnel != math.isinf(calibration.anchor.k_t):
            raise r.fail("anchor.wind_tunnel", "must be true exactly when anchor.k_t is infinite (null)")
        calibration._check_fits(r)
        return calibration

    def _check_fits(self, r: FieldReader) -> None:
        """Each fit is of the rule its key names, with one C_D per row; the top-level rule
        has its fit."""
        if self.c_d_rule not in C_D_RULES:
            raise r.fail("c_d_rule", f"unknown C_D rule {self.c_d_rule!r}; known: {', '.join(C_D_RULES)}")
        for rule, fit in self.fits.items():
            if rule not in C_D_RULES:
                raise r.fail(f"fits.{rule}", f"unknown C_D rule; known: {', '.join(C_D_RULES)}")
            if fit.c_d_rule != rule:
                raise r.fail(f"fits.{rule}.c_d_rule", f"the fit under key {rule!r} claims the rule {fit.c_d_rule!r}")
            if len(fit.c_d) != len(self.rows):
                raise r.fail(f"fits.{rule}.c_d", f"expected one C_D per row ({len(self.rows)}), got {len(fit.c_d)}")
        if self.c_d_rule not in self.fits:
            raise r.fail(f"fits.{self.c_d_rule}", f"missing: the fit of c_d_rule {self.c_d_rule!r}")

    @property
    def lsq(self) -> RuleFit:
        """The least-squares fit of the top-level rule ``c_d_rule`` (``fits.<c_d_rule>``;
        the calibrate stage's is ``subsonic``): the fit the single point, the B_r trade and
        the points go with."""
        return self.fits[self.c_d_rule]

    def type_fit(self, parachute_type: str, origin: str = "calibration") -> type_fits.TypeFit:
        """The per-type fit of ``parachute_type`` (:data:`~pipeline.contracts.type_fits.BY_TYPE_C_D_RULE`).

        Raises
        ------
        InputError
            One line naming ``origin`` and ``by_type.<type>``: the calibration has none
            (the type has no calibrating row, or the file predates the per-type fits;
            never the disk-gap-band fit in its place).
        """
        if not self.by_type:
            raise InputError(f"{origin}: by_type: missing: no per-type C_R / C_D fits; rerun the calibrate stage")
        fit = self.by_type.get(parachute_type)
        if fit is None:
            raise InputError(f"{origin}: by_type.{parachute_type}: missing: no C_R / C_D of this type "
                             f"(has: {', '.join(self.by_type) or 'none'}); run the calibrate stage with its rows")
        return fit

    def fit(self, rule: str, origin: str = "calibration") -> RuleFit:
        """The least-squares fit made under the C_D rule ``rule``.

        Raises
        ------
        InputError
            One line naming ``origin`` and the key ``fits.<rule>``: the calibration has no
            fit of that rule, or its fit there claims another rule.
        """
        fit = self.fits.get(rule)
        if fit is None:
            raise InputError(f"{origin}: fits.{rule}: missing: no C_R / C_D fit under the C_D rule {rule!r} "
                             f"(has: {', '.join(self.fits) or 'none'})")
        if fit.c_d_rule != rule:
            raise InputError(f"{origin}: fits.{rule}.c_d_rule: the fit claims the rule {fit.c_d_rule!r}, "
                             f"not {rule!r}")
        return fit

    @classmethod
    def from_json(cls, path: str | os.PathLike) -> Calibration:
        """Read and check ``metrics/calibration.json``.

        Raises
        ------
        InputError
            The file is missing or not JSON, or a key is missing or malformed; the
            message names the file and the key.
        """
        path = require_upstream(path, "calibrate")
        try:
            data = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from None
        return cls.from_dict(data, str(path))

    def to_dict(self) -> dict[str, Any]:
        """The file's mapping, in its key order (intervals as ``[lower, upper]``; infinite
        and NaN values as they are, which :func:`pipeline.io.write_json` writes as null)."""
        return _plain(self)

    def to_json(self, path: str | os.PathLike) -> None:
        """Check the calibration as :meth:`from_json` would, then write it atomically.

        Raises
        ------
        InputError
            A value the readers would refuse (e.g. a fit that did not converge to a
            finite number); nothing is written.
        """
        Calibration.from_dict(self.to_dict(), f"calibration for {path} (not written)")
        io.write_json(path, self.to_dict())

    def model_inputs(self) -> dict[str, float]:
        """The model inputs the fit held fixed, as keyword arguments of
        :func:`pipeline.model.inflate`: ``b_x``, ``b_r``, ``froude``, ``x0``, ``r0`` [-]
        (with k_c = ``k_c_over_k_p`` k_p and C_R = C_R / C_D x C_D per case)."""
        return {"b_x": self.b_x, "b_r": self.b_r, "froude": self.froude, "x0": self.x0, "r0": self.r0}

