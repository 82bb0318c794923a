"""The key grammar of a load-envelope summary (``envelope.json``).

A level in percent is written in a key as its fragment: the level with up to six
significant figures and the decimal point replaced by ``_`` (99 -> ``99``, 99.865 ->
``99_865``). Confidence levels are whole percents, so that every key reads one way.

Keys of one quantity's summary (content p %, confidence c %):

==================================  ================================================
``pP``                              the P-th percentile (``p99_865``)
``pP_ciC``                          its C % confidence interval (``p99_ci95``)
``pP_ciC_bootstrap``                the same by the bootstrap
``tl_P_C``                          upper tolerance limit by order statistics
``tl_P_C_normal``, ``_lognormal``   the same assuming a normal / lognormal distribution
``tl_P_C_failures_as_exceedances``  the order-statistic limit with every failed case
                                    counted as a load above it
``n_required_P_C``                  cases the order-statistic limit needs
``rank_from_top_P_C``               rank of that limit among the values, from the top
                                    (1: the largest)
==================================  ================================================

Top-level keys: one summary per quantity, ``status_counts``, ``n_cases`` and the design
load (``design_load_N`` or ``design_load_fx``, ``design_load_quantity``,
``design_load_statistic``, ``design_load_basis``; ``design_load_reason`` when the value is
null: too few successful cases for its statistic); ``design_load_model_only_N`` (the same
statistic of the model's own peak force, ``design_load_model_only_quantity``) and
``model_form`` (how the model-form factor entered); ``fraction_outside_data_range`` and
``outside_data_range_at_design_load`` (cases outside the test data's input ranges);
``design_load_inflated_only_N`` (the limit over the inflated cases alone),
``uncertainty_scheme``, ``design_load_convergence``, ``plausibility`` and
``moments_existence`` (per quantity, why its moments are given or left out); for a reefed
experiment only, ``stages``, ``peak_stage`` and ``skipped_share_of_highest``
(:mod:`pipeline.montecarlo.stage_envelope`).

A quantity with a model-form factor has no ``mean``, ``std`` or normal limits; it has
``mean_ln``, ``std_ln`` (of ln of the quantity, where they exist), ``factor_df`` and
``moments_omitted`` (:mod:`pipeline.stats.existence`); ``tail_test_normal`` and
``tail_test_lognormal`` test the upper tail a parametric limit rests on.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pipeline.errors import InputError

__all__ = [
    "BOOTSTRAP",
    "CONVERGENCE_KEY",
    "DESIGN_LOAD_INFLATED_ONLY_KEY",
    "PLAUSIBILITY_KEY",
    "PRICE_OF_EVIDENCE_KEY",
    "UNCERTAINTY_SCHEME_KEY",
    "DESIGN_LOAD_BASIS_KEY",
    "DESIGN_LOAD_MODEL_ONLY_KEY",
    "DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY",
    "FRACTION_OUTSIDE_KEY",
    "MODEL_FORM_KEY",
    "MOMENTS_EXISTENCE_KEY",
    "OUTSIDE_AT_DESIGN_LOAD_KEY",
    "DESIGN_LOAD_QUANTITY_KEY",
    "DESIGN_LOAD_REASON_KEY",
    "DESIGN_LOAD_STATISTIC_KEY",
    "DESIGN_LOAD_VALUE_KEYS",
    "FAILURES_AS_EXCEEDANCES",
    "N_CASES_KEY",
    "NOT_APPLICABLE_KEY",
    "PARAMETRIC_MODELS",
    "PEAK_STAGE_KEY",
    "SKIPPED_SHARE_KEY",
    "STAGES_KEY",
    "STATUS_COUNTS_KEY",
    "SummaryKey",
    "cases_required_key",
    "design_load_key",
    "format_level",
    "fragment_level",
    "level_fragment",
    "parse_key",
    "percentile_ci_key",
    "percentile_key",
    "rank_key",
    "tolerance_key",
]

#: Distribution models of the parametric tolerance limits (key suffixes).
PARAMETRIC_MODELS: tuple[str, ...] = ("normal", "lognormal")
#: Suffix of the order-statistic limit that counts failed cases as exceedances.
FAILURES_AS_EXCEEDANCES = "failures_as_exceedances"
#: Suffix of a bootstrap confidence interval.
BOOTSTRAP = "bootstrap"

#: Top-level keys.
STATUS_COUNTS_KEY = "status_counts"
N_CASES_KEY = "n_cases"
DESIGN_LOAD_QUANTITY_KEY = "design_load_quantity"
DESIGN_LOAD_STATISTIC_KEY = "design_load_statistic"
DESIGN_LOAD_BASIS_KEY = "design_load_basis"
#: Why the design-load value is null (absent when there is one).
DESIGN_LOAD_REASON_KEY = "design_load_reason"
#: Load quantity -> the key of its design-load value.
DESIGN_LOAD_VALUE_KEYS: dict[str, str] = {"peak_force_N": "design_load_N", "fx_max": "design_load_fx"}
#: The design load of the model alone (the same statistic of ``peak_force_model_N``), and
#: the record of the model-form factors in the design load.
DESIGN_LOAD_MODEL_ONLY_KEY = "design_load_model_only_N"
DESIGN_LOAD_MODEL_ONLY_QUANTITY_KEY = "design_load_model_only_quantity"
MODEL_FORM_KEY = "model_form"
#: Top-level key: per quantity, why its moments are given or left out (pipeline.stats.existence).
MOMENTS_EXISTENCE_KEY = "moments_existence"
#: Cases outside the test data's input ranges: the fraction of all cases, and those among
#: the cases that set the design load (at or above it).
FRACTION_OUTSIDE_KEY = "fraction_outside_data_range"
OUTSIDE_AT_DESIGN_LOAD_KEY = "outside_data_range_at_design_load"
#: Key of a quantity's summary that does not apply (a dimensionless experiment's newtons).
NOT_APPLICABLE_KEY = "not_applicable"
#: The design load over the inflated cases alone (failures left out, not counted).
DESIGN_LOAD_INFLATED_ONLY_KEY = "design_load_inflated_only_N"
#: Which uncertainty scheme made the load (experiment.json's model_form.scheme; "none").
UNCERTAINTY_SCHEME_KEY = "uncertainty_scheme"
#: The design load at N/4, N/2 and N cases, and whether they agree.
CONVERGENCE_KEY = "design_load_convergence"
#: The design load's opening-load and payload load factors, and the plausibility flag.
PLAUSIBILITY_KEY = "plausibility"
#: A reefed experiment's loads per stage (pipeline.montecarlo.stage_envelope), the stage that
#: set each case's peak, and the cases with a skipped stage among the highest loads.
STAGES_KEY = "stages"
PEAK_STAGE_KEY = "peak_stage"
SKIPPED_SHARE_KEY = "skipped_share_of_highest"
#: The design load expected against the number of tests of the type (pipeline.stats.price_of_evidence).
PRICE_OF_EVIDENCE_KEY = "price_of_evidence"

_LEVEL = r"\d+(?:_\d+)?"
_WHOLE = r"\d+"
_PATTERNS: dict[str, re.Pattern[str]] = {
    "percentile": re.compile(rf"^p({_LEVEL})$"),
    "percentile_ci": re.compile(rf"^p({_LEVEL})_ci({_WHOLE})(?:_({BOOTSTRAP}))?$"),
    "tolerance": re.compile(
        rf"^tl_({_LEVEL})_({_WHOLE})(?:_({'|'.join((*PARAMETRIC_MODELS, FAILURES_AS_EXCEEDANCES))}))?$"),
    "cases_required": re.compile(rf"^n_required_({_LEVEL})_({_WHOLE})$"),
    "rank_from_top": re.compile(rf"^rank_from_top_({_LEVEL})_({_WHOLE})$"),
}


def format_level(level_percent: float) -> str:
    """A level in percent as text, up to six significant figures: 99.865 -> "99.865".

    Parameters
    ----------
    level_percent : float
        Level, in [0, 100] [%].

    Returns
    -------
    str
        ``f"{level:.6g}"`` (99.0 -> "99").
    """
    level = float(level_percent)
    if not 0.0 <= level <= 100.0:
        raise InputError(f"level: expected a percentage in [0, 100], got {level_percent!r}")
    return f"{level:.6g}"


def level_fragment(level_percent: float) -> str:
    """Key fragment of a level in percent: 99 -> "99", 99.865 -> "99_865", 50 -> "50"."""
    return format_level(level_percent).replace(".", "_")


def fragment_level(fragment: str) -> float:
    """Level in percent of a key fragment: "99_865" -> 99.865 (inverse of :func:`level_fragment`)."""
    if not re.fullmatch(_LEVEL, fragment):
        raise InputError(f"level fragment: expected digits with at most one '_', got {fragment!r}")
    return float(fragment.replace("_", "."))


def _whole(confidence_percent: float) -> str:
    c = float(confidence_percent)
    whole = round(c)
    # 100 * 0.9 and the like carry a rounding error far below 1e-9
    if not (0.0 < c < 100.0 and abs(c - whole) <= 1e-9):
        raise InputError(f"confidence: expected a whole percent in (0, 100), got {confidence_percent!r}")
    return str(whole)


def percentile_key(level_percent: float) -> str:
    """Key of a percentile: 99.865 -> "p99_865"."""
    return f"p{level_fragment(level_percent)}"


def percentile_ci_key(level_percent: float, confidence_percent: float = 95.0, method: str | None = None) -> str:
    """Key of a percentile's confidence interval: (99, 95) -> "p99_ci95"; ``method="bootstrap"``
    appends "_bootstrap"."""
    if method not in (None, BOOTSTRAP):
        raise InputError(f"method: expected None or {BOOTSTRAP!r}, got {method!r}")
    key = f"{percentile_key(level_percent)}_ci{_whole(confidence_percent)}"
    return key if method is None else f"{key}_{method}"


def tolerance_key(content_percent: float, confidence_percent: float, variant: str | None = None) -> str:
    """Key of a one-sided upper tolerance limit: (99.865, 90) -> "tl_99_865_90".

    Parameters
    ----------
    content_percent : float
        Content p [%].
    confidence_percent : float
        Confidence, a whole percent [%].
    variant : {None, "normal", "lognormal", "failures_as_exceedances"}
        None: by order statistics; else the suffix of that variant.
    """
    if variant not in (None, *PARAMETRIC_MODELS, FAILURES_AS_EXCEEDANCES):
        raise InputError(f"variant: expected None, {', '.join(PARAMETRIC_MODELS)} or "
                         f"{FAILURES_AS_EXCEEDANCES}, got {variant!r}")
    key = f"tl_{level_fragment(content_percent)}_{_whole(confidence_percent)}"
    return key if variant is None else f"{key}_{variant}"


def cases_required_key(content_percent: float, confidence_percent: float) -> str:
    """Key of the cases an order-statistic limit needs: (99, 90) -> "n_required_99_90"."""
    return f"n_required_{level_fragment(content_percent)}_{_whole(confidence_percent)}"


def rank_key(content_percent: float, confidence_percent: float) -> str:
    """Key of an order-statistic limit's rank from the top: (99, 90) -> "rank_from_top_99_90"."""
    return f"rank_from_top_{level_fragment(content_percent)}_{_whole(confidence_percent)}"


def design_load_key(quantity: str) -> str:
    """Key of the design-load value of a load quantity: "peak_force_N" -> "design_load_N"."""
    try:
        return DESIGN_LOAD_VALUE_KEYS[quantity]
    except KeyError:
        raise InputError(f"design load quantity: expected one of {', '.join(DESIGN_LOAD_VALUE_KEYS)}, "
                         f"got {quantity!r}") from None


@dataclass(frozen=True)
class SummaryKey:
    """A parsed summary key.

    Attributes
    ----------
    kind : {"percentile", "percentile_ci", "tolerance", "cases_required", "rank_from_top"}
    level : float
        Percentile or content [%].
    confidence : float or None
        Confidence [%] (None for a percentile).
    variant : str or None
        "bootstrap" of an interval; "normal", "lognormal" or "failures_as_exceedances"
        of a tolerance limit; else None.
    """

    kind: str
    level: float
    confidence: float | None = None
    variant: str | None = None

    def key(self) -> str:
        """The key text (inverse of :func:`parse_key`)."""
        if self.kind == "percentile":
            return percentile_key(self.level)
        if self.kind == "percentile_ci":
            return percentile_ci_key(self.level, self.confidence, self.variant)
        if self.kind == "tolerance":
            return tolerance_key(self.level, self.confidence, self.variant)
        if self.kind == "cases_required":
            return cases_required_key(self.level, self.confidence)
        return rank_key(self.level, self.confidence)

    @property
    def base(self) -> str:
        """The key of the order-statistic limit (or the interval) without its variant."""
        return SummaryKey(self.kind, self.level, self.confidence).key()


def parse_key(key: str) -> SummaryKey | None:
    """Parse a summary key of the grammar (module notes); None for any other key.

    Examples: "p99_865" -> SummaryKey("percentile", 99.865); "tl_99_865_90_normal" ->
    SummaryKey("tolerance", 99.865, 90.0, "normal"); "mean" -> None.
    """
    for kind, pattern in _PATTERNS.items():
        m = pattern.match(key)
        if m:
            groups = m.groups()
            confidence = float(groups[1]) if len(groups) > 1 else None
            variant = groups[2] if len(groups) > 2 else None
            return SummaryKey(kind, fragment_level(groups[0]), confidence, variant)
    return None
