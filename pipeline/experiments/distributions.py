"""Dispersions of the experiment inputs: parsing, support, and inverse CDFs.

Each dispersion is written in an experiment file as a mapping with a ``dist`` key
(``{dist: normal, mean: 42700, std: 500}``) and turned into a :class:`Distribution`,
whose :meth:`Distribution.ppf` maps uniform numbers in (0, 1) to values. Sampling
(:mod:`pipeline.experiments.sampling`) draws the uniform numbers; every kind here is a
monotone inverse CDF, so a Gaussian copula on the uniforms carries over to the values as
a rank correlation.

Kinds and their parameters (all in the unit of the field they disperse):

=================  ==============================================  ======================
kind               parameters                                       support
=================  ==============================================  ======================
normal             mean, std (> 0)                                  (-inf, inf)
truncated_normal   mu, sigma (> 0): the parent normal's location    [low, high]
                   and scale, not the mean and standard deviation
                   of the truncated one; low (default -inf), high
                   (default inf): the bounds
uniform            low, high                                        [low, high]
log_uniform        low (> 0), high: ln X uniform                    [low, high]
triangular         low, mode, high                                  [low, high]
lognormal          median (> 0), sigma_log (> 0): ln X normal with  (0, inf)
                   mean ln(median) and standard deviation sigma_log
log_student_t      median (> 0), sigma_log (> 0), df (> 0): ln X =   (0, inf)
                   ln(median) + sigma_log T, T Student-t with df
                   degrees of freedom (no finite mean: its tail is
                   heavier than any exponential)
gamma              shape (> 0), scale (> 0): density proportional   (0, inf)
                   to x^(shape - 1) exp(-x / scale); chi2(df) / df
                   is shape df / 2, scale 2 / df
discrete           values, weights (default equal; sum to 1)        the values
=================  ==============================================  ======================

Any dispersion may carry ``reference: "..."``, the source of its numbers (or
"assumption: ..."): data, not a comment, so that it survives ``dvc exp run -S`` (which
rewrites the file without its comments) and is written into the experiment record and
the report. A truncated normal whose truncation moves its mean by more than
:data:`TRUNCATION_MEAN_SHIFT_SIGMA` sigma is said so by the sample stage
(:meth:`Distribution.truncation_mean_shift`). The old spelling ``mean``/``std`` of a
truncated normal is refused, naming ``mu``/``sigma``: its mean is not ``mu`` once it is
truncated asymmetrically.

References
----------
.. [1] Virtanen, P. et al., "SciPy 1.0: fundamental algorithms for scientific computing
       in Python", Nature Methods 17, 2020, pp. 261-272 (scipy.stats distributions).
.. [2] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991, Ch. 4 (the prediction interval of one future observation from a
       normal sample: mean +- t s sqrt(1 + 1/n)), the use of ``log_student_t`` for a model-form
       factor (:mod:`pipeline.experiments.model_form`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import special

from pipeline.errors import InputError
from pipeline.experiments.student_t import STUDENT_T_TABLE_MIN_DF, U_MAX, U_MIN, student_t_quantile


#: Parameters of each kind: (required, optional with defaults).
KINDS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "normal": (("mean", "std"), {}),
    "truncated_normal": (("mu", "sigma"), {"low": -math.inf, "high": math.inf}),
    "uniform": (("low", "high"), {}),
    "log_uniform": (("low", "high"), {}),
    "triangular": (("low", "mode", "high"), {}),
    "lognormal": (("median", "sigma_log"), {}),
    "log_student_t": (("median", "sigma_log", "df"), {}),
    "gamma": (("shape", "scale"), {}),
    "discrete": (("values",), {"weights": None}),
}

#: The key of a dispersion's source (any kind).
REFERENCE = "reference"
#: A truncation that moves the mean by more than this many sigma is said so [-].
TRUNCATION_MEAN_SHIFT_SIGMA = 0.1
#: The old spelling of a truncated normal's parameters, refused with the new one.
OLD_TRUNCATED_NORMAL_KEYS = {"mean": "mu", "std": "sigma"}

#: Tolerance on the sum of discrete weights.
WEIGHT_SUM_TOLERANCE = 1e-6


def _fail(where: str, message: str) -> InputError:
    return InputError(f"{where}: {message}")


def real_parameter(value: Any, where: str, name: str, allow_inf: bool = False) -> float:
    """A parameter as a float; refuses text, booleans, NaN and (unless allowed) inf."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        if allow_inf and isinstance(value, str) and value.strip().lower() in (
            "inf", "+inf", "infinity", "-inf", "-infinity"
        ):
            return float(value.strip().lower().replace("infinity", "inf"))
        raise _fail(f"{where}.{name}", f"expected a number, got {value!r}")
    try:
        out = float(value)
    except OverflowError:  # an integer beyond any float
        raise _fail(f"{where}.{name}", f"expected a finite number, got an integer of {len(str(value))} digits") from None
    if math.isnan(out) or (math.isinf(out) and not allow_inf):
        raise _fail(f"{where}.{name}", f"expected a finite number, got {value!r}")
    return out


@dataclass(frozen=True)
class Distribution:
    """A dispersion of one input: kind, normalised parameters, and its inverse CDF.

    Build one with :func:`parse_distribution`. ``params`` holds every parameter of the
    kind, defaults filled in (discrete values sorted ascending, weights normalised).
    """

    kind: str
    params: Mapping[str, Any]
    #: The source of the numbers (``reference:`` in the file), or None.
    reference: str | None = field(default=None, compare=False)
    # Made on first use and kept: scipy's frozen distribution (cdf and moments).
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def _frozen(self) -> Any:
        """The scipy.stats frozen distribution of this kind (of ln X for log_student_t;
        None for discrete); scipy.stats is imported only when one is needed."""
        if "frozen" not in self._cache:
            self._cache["frozen"] = _scipy_frozen(self.kind, self.params)
        return self._cache["frozen"]

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF.

        Parameters
        ----------
        u : array of float
            Probabilities in [0, 1]; clipped to [U_MIN, U_MAX] first [-].

        Returns
        -------
        values : array of float
            Quantiles, in the unit of the dispersed field.
        """
        u = np.clip(np.asarray(u, dtype=float), U_MIN, U_MAX)
        if u.ndim == 0:  # the branches below work in place, on arrays
            return self.ppf(u.reshape(1))[0]
        p = self.params
        if self.kind == "discrete":
            values = np.asarray(p["values"], dtype=float)
            cumulative = np.cumsum(p["weights"])
            cumulative[-1] = 1.0
            index = np.searchsorted(cumulative, u, side="right")
            return values[np.minimum(index, len(values) - 1)]
        # scipy.stats' quantile formulas in its order of operations (its bits) without its
        # per-call argument handling; the truncated normal and the Student-t by faster
        # routes that agree with scipy.stats to 1e-12 (both tested).
        if self.kind == "normal":
            return special.ndtri(u) * p["std"] + p["mean"]
        if self.kind == "truncated_normal":
            x = truncated_normal_ppf(u, (p["low"] - p["mu"]) / p["sigma"], (p["high"] - p["mu"]) / p["sigma"])
            return x * p["sigma"] + p["mu"]
        if self.kind == "uniform":
            return u * (p["high"] - p["low"]) + p["low"]
        if self.kind == "log_uniform":
            low, high = np.log(p["low"]), np.log(p["high"])
            return np.exp(low + u * (high - low))
        if self.kind == "triangular":
            scale = p["high"] - p["low"]
            c = (p["mode"] - p["low"]) / scale
            return select(u < c, np.sqrt(c * u), 1 - np.sqrt((1 - c) * (1 - u))) * scale + p["low"]
        if self.kind == "lognormal":
            return np.exp(p["sigma_log"] * special.ndtri(u)) * p["median"]
        if self.kind == "log_student_t":
            x = self._student_t_ppf(u) * p["sigma_log"] + math.log(p["median"])
            return np.exp(x, out=x)
        if self.kind == "gamma":  # the regularised incomplete gamma's inverse: scipy.stats.gamma.ppf's own
            return special.gammaincinv(p["shape"], u) * p["scale"]
        raise ValueError(f"unknown distribution kind {self.kind!r}")

    def _student_t_ppf(self, u: np.ndarray) -> np.ndarray:
        df = self.params["df"]
        if df < STUDENT_T_TABLE_MIN_DF:
            return special.stdtrit(df, u)
        return student_t_quantile(df)(u)

    def cdf(self, x: np.ndarray) -> np.ndarray:
        """Cumulative distribution function [-] at ``x`` (unit of the field)."""
        x = np.asarray(x, dtype=float)
        if self.kind == "discrete":
            values = np.asarray(self.params["values"], dtype=float)
            cumulative = np.concatenate([[0.0], np.cumsum(self.params["weights"])])
            return cumulative[np.searchsorted(values, x, side="right")]
        if self.kind == "log_student_t":
            with np.errstate(divide="ignore"):
                return np.where(x > 0, np.asarray(self._frozen.cdf(np.log(np.maximum(x, 0.0))), dtype=float), 0.0)
        return np.asarray(self._frozen.cdf(x), dtype=float)

    def mean(self) -> float:
        """Mean, in the unit of the field."""
        if self.kind == "discrete":
            return float(np.dot(self.params["values"], self.params["weights"]))
        if self.kind == "log_student_t":
            return math.inf  # E[exp(s T)] diverges for every Student-t
        return float(self._frozen.mean())

    def std(self) -> float:
        """Standard deviation, in the unit of the field."""
        if self.kind == "discrete":
            values = np.asarray(self.params["values"], dtype=float)
            weights = np.asarray(self.params["weights"], dtype=float)
            mean = float(np.dot(values, weights))
            return float(np.sqrt(np.dot(weights, (values - mean) ** 2)))
        if self.kind == "log_student_t":
            return math.inf
        return float(self._frozen.std())

    def truncation_mean_shift(self) -> float:
        """(mean - mu) / sigma of a truncated normal [-]: how far its truncation moves its
        mean from the parent's mu, in parent sigmas; 0 for every other kind."""
        if self.kind != "truncated_normal":
            return 0.0
        return (self.mean() - self.params["mu"]) / self.params["sigma"]

    def median(self) -> float:
        """Median, in the unit of the field."""
        return float(self.ppf(np.array([0.5]))[0])

    def support(self) -> tuple[float, float]:
        """Smallest and largest value the dispersion can take (closure of the support)."""
        p = self.params
        if self.kind == "normal":
            return -math.inf, math.inf
        if self.kind in ("lognormal", "log_student_t", "gamma"):
            return 0.0, math.inf
        if self.kind == "discrete":
            return float(min(p["values"])), float(max(p["values"]))
        return float(p["low"]), float(p["high"])

    @property
    def is_continuous(self) -> bool:
        """True for every kind but ``discrete``.

        A continuous kind puts zero probability on the ends of its support, and
        :meth:`ppf` never returns them (the uniforms are clipped away from 0 and 1), so an
        end may touch an open bound of a field (a uniform from 0 for a positive field).
        """
        return self.kind != "discrete"

    def to_dict(self) -> dict[str, Any]:
        """The normalised mapping, as it would be written in an experiment file."""
        out: dict[str, Any] = {"dist": self.kind}
        for key, value in self.params.items():
            out[key] = list(value) if isinstance(value, (tuple, list, np.ndarray)) else value
        if self.reference is not None:
            out[REFERENCE] = self.reference
        return out


def normal_mass(a: float, b: float) -> float:
    """Probability [-] of the standard normal in [a, b], from the nearer tail, so that an
    interval far in the upper tail keeps its digits."""
    if a > 0:
        return float(special.ndtr(-a) - special.ndtr(-b))
    return float(special.ndtr(b) - special.ndtr(a))


def truncated_normal_ppf(u: np.ndarray, a: float, b: float) -> np.ndarray:
    """Inverse CDF of the standard normal truncated to [a, b], at probabilities ``u`` in
    (0, 1) [-].

    Where x <= 0 (Phi(a) + u m <= 1/2) x = Phi^-1(Phi(a) + u m), above
    x = -Phi^-1(Phi(-b) + (1 - u) m), m the mass in [a, b]: each branch sums
    probabilities below 1/2, whose tails keep their digits (1 - u is exact for u >= 1/2),
    so that one Phi^-1 a value suffices, where scipy's ``truncnorm`` works in log space;
    the two agree to 1e-12 relative (tested), the sums here being the more accurate near
    the far end of a one-sided truncation.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim == 0:
        return truncated_normal_ppf(u.reshape(1), a, b)[0]
    below_a = float(special.ndtr(a))
    above_b = float(special.ndtr(-b))
    mass = normal_mass(a, b)
    # select(lower, below_a + u m, above_b + (1 - u) m), then z select(lower, 1, -1), in place
    chosen = (u <= (0.5 - below_a) / mass).astype(float)
    other = 1.0 - chosen
    z = special.ndtri((u * mass + below_a) * chosen + ((1.0 - u) * mass + above_b) * other)
    z *= chosen - other
    return np.clip(z, a, b, out=z)


def select(condition: np.ndarray, a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """``a`` where ``condition`` holds, else ``b``, for finite a and b: ``np.where``'s
    values (up to the sign of a zero), by arithmetic, which does not slow down by a
    factor of ten, as ``np.where``'s branch per element does, on a random condition."""
    chosen = condition.astype(float)
    return a * chosen + b * (1.0 - chosen)


def _scipy_frozen(kind: str, p: Mapping[str, Any]):
    from scipy import stats

    if kind == "normal":
        return stats.norm(loc=p["mean"], scale=p["std"])
    if kind == "truncated_normal":
        a = (p["low"] - p["mu"]) / p["sigma"]
        b = (p["high"] - p["mu"]) / p["sigma"]
        return stats.truncnorm(a, b, loc=p["mu"], scale=p["sigma"])
    if kind == "uniform":
        return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
    if kind == "log_uniform":
        return stats.loguniform(p["low"], p["high"])
    if kind == "triangular":
        scale = p["high"] - p["low"]
        return stats.triang((p["mode"] - p["low"]) / scale, loc=p["low"], scale=scale)
    if kind == "lognormal":
        return stats.lognorm(p["sigma_log"], scale=p["median"])
    if kind == "log_student_t":  # the distribution of ln X; ppf and cdf transform
        return stats.t(p["df"], loc=math.log(p["median"]), scale=p["sigma_log"])
    if kind == "gamma":
        return stats.gamma(p["shape"], scale=p["scale"])
    return None  # discrete: handled directly


def parse_distribution(spec: Mapping[str, Any], where: str, allow_inf_values: bool = False) -> Distribution:
    """Check a dispersion mapping and build its :class:`Distribution`.

    Parameters
    ----------
    spec : mapping
        The mapping from the experiment file, with a ``dist`` key.
    where : str
        ``"<file>: <dotted field>"``, the prefix of every error message.
    allow_inf_values : bool
        Whether discrete values may be infinite (fields such as ``k_t`` that allow inf).

    Returns
    -------
    Distribution

    Raises
    ------
    InputError
        Unknown kind, unknown or missing parameter, std <= 0, lower bound not below the
        upper, mode outside [low, high], non-positive median or sigma_log, discrete weights
        negative or not summing to 1.
    """
    kind = spec.get("dist")
    if not isinstance(kind, str) or kind not in KINDS:
        raise _fail(
            f"{where}.dist",
            f"unknown distribution {kind!r} (expected one of: {', '.join(KINDS)})",
        )
    required, optional = KINDS[kind]
    if kind == "truncated_normal" and any(k in spec for k in OLD_TRUNCATED_NORMAL_KEYS):
        old = [k for k in OLD_TRUNCATED_NORMAL_KEYS if k in spec]
        raise _fail(f"{where}.{old[0]}", "a truncated_normal is written with mu and sigma (the parent normal's "
                                         "location and scale) and low, high (the bounds); rename "
                                         + ", ".join(f"{k} to {OLD_TRUNCATED_NORMAL_KEYS[k]}" for k in old))
    reference = _reference(spec, where)
    for key in spec:
        if key not in ("dist", REFERENCE) and key not in required and key not in optional:
            allowed = ", ".join([*required, *optional])
            raise _fail(f"{where}.{key}", f"unknown field for a {kind} distribution (expected: {allowed})")
    for key in required:
        if key not in spec:
            raise _fail(f"{where}.{key}", f"missing required field of a {kind} distribution")

    if kind == "discrete":
        return dataclasses.replace(_parse_discrete(spec, where, allow_inf_values), reference=reference)

    p: dict[str, float] = {}
    for key in required:
        p[key] = real_parameter(spec[key], where, key)
    for key, default in optional.items():
        p[key] = real_parameter(spec[key], where, key, allow_inf=True) if key in spec else default

    for scale in ("std", "sigma"):
        if scale in p and p[scale] <= 0:
            raise _fail(f"{where}.{scale}", f"{scale} must be > 0, got {p[scale]:g}")
    if "low" in p and not p["low"] < p["high"]:
        raise _fail(f"{where}.low", f"lower bound {p['low']:g} is not below the upper bound {p['high']:g}")
    if kind == "truncated_normal":
        if p["low"] == math.inf or p["high"] == -math.inf:
            raise _fail(f"{where}.low", "truncation bounds must leave a non-empty interval")
        a, b = (p["low"] - p["mu"]) / p["sigma"], (p["high"] - p["mu"]) / p["sigma"]
        if normal_mass(a, b) <= 1e-12:
            raise _fail(
                where,
                f"[low, high] holds no probability of the normal (mu {p['mu']:g}, sigma {p['sigma']:g})",
            )
    if kind == "log_uniform" and p["low"] <= 0:
        raise _fail(f"{where}.low", f"a log_uniform lower bound must be > 0, got {p['low']:g}")
    if kind == "triangular" and not p["low"] <= p["mode"] <= p["high"]:
        raise _fail(f"{where}.mode", f"mode {p['mode']:g} is outside [low, high] = [{p['low']:g}, {p['high']:g}]")
    if kind == "gamma":
        for key in ("shape", "scale"):
            if p[key] <= 0:
                raise _fail(f"{where}.{key}", f"{key} must be > 0, got {p[key]:g}")
    if kind == "log_student_t" and p["df"] <= 0:
        raise _fail(f"{where}.df", f"df must be > 0, got {p['df']:g}")
    if kind in ("lognormal", "log_student_t"):
        if p["median"] <= 0:
            raise _fail(f"{where}.median", f"median must be > 0, got {p['median']:g}")
        if p["sigma_log"] <= 0:
            raise _fail(f"{where}.sigma_log", f"sigma_log must be > 0, got {p['sigma_log']:g}")
    ordered = {key: p[key] for key in (*required, *optional)}
    return Distribution(kind, ordered, reference=reference)


def _reference(spec: Mapping[str, Any], where: str) -> str | None:
    """The dispersion's ``reference``: a non-empty text, or None when absent."""
    if REFERENCE not in spec:
        return None
    value = spec[REFERENCE]
    if not isinstance(value, str) or not value.strip():
        raise _fail(f"{where}.{REFERENCE}", f"expected the source of the numbers as text (or \"assumption: ...\"), "
                                            f"got {value!r}")
    return value.strip()


def _parse_discrete(spec: Mapping[str, Any], where: str, allow_inf: bool) -> Distribution:
    values = spec["values"]
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or len(values) == 0:
        raise _fail(f"{where}.values", "expected a non-empty list of numbers")
    vals = [real_parameter(v, where, f"values[{i}]", allow_inf=allow_inf) for i, v in enumerate(values)]
    weights = spec.get("weights")
    if weights is None:
        w = [1.0 / len(vals)] * len(vals)
    else:
        if isinstance(weights, (str, bytes)) or not isinstance(weights, Sequence):
            raise _fail(f"{where}.weights", "expected a list of numbers")
        if len(weights) != len(vals):
            raise _fail(f"{where}.weights", f"{len(weights)} weights for {len(vals)} values")
        w = [real_parameter(x, where, f"weights[{i}]") for i, x in enumerate(weights)]
        if any(x < 0 for x in w):
            raise _fail(f"{where}.weights", "weights must be >= 0")
        total = math.fsum(w)
        if abs(total - 1.0) > WEIGHT_SUM_TOLERANCE:
            raise _fail(f"{where}.weights", f"weights sum to {total:.9g}, not 1")
        w = [x / total for x in w]
    if len(set(vals)) != len(vals):
        raise _fail(f"{where}.values", "values must be distinct")
    order = sorted(range(len(vals)), key=vals.__getitem__)
    return Distribution(
        "discrete",
        {"values": tuple(vals[i] for i in order), "weights": tuple(w[i] for i in order)},
    )

