"""Model-form uncertainty as an input of every case: the ``model_form`` section.

The model's misfit to the test data (``metrics/comparison.json``, the compare stage's
residuals r = ln(model / test) of the parachute type, under the C_D rule the experiment
applies) is carried into every case as two multiplicative factors, one on the peak force
and one on the inflation time. With r_1 .. r_n the type's residuals (mean rbar, standard
deviation s), the residual of one new opening is predicted by

    r_new = rbar + s sqrt(1 + 1/n) T,     T ~ Student-t with n - 1 degrees of freedom,

the prediction interval of one future observation from a normal sample [1]: sqrt(1 + 1/n)
and the Student-t carry the uncertainty of rbar and s estimated from few rows. The test
value is the model's times exp(-r), so each case's factor is

    ln F = -b + s sqrt(1 + 1/n) T

(:data:`pipeline.experiments.distributions` kind ``log_student_t``, median exp(-b),
``sigma_log`` s sqrt(1 + 1/n), ``df`` n - 1), drawn from the case's own uniform: the
factors are two dimensions of the sampling design like every other dispersed input, so
determinism, block independence and resume hold.

The bias b: with ``credit_favourable_bias: true`` b = rbar. By default (false) a bias is
applied only where it makes the prediction more severe: for the force b = min(rbar, 0) (a
model that under-predicts, rbar < 0, raises the load by exp(-rbar); one that
over-predicts is not credited with a lower load), for the time b = max(rbar, 0) (a model
that over-predicts the time, rbar > 0, gets a shorter, harsher opening; a longer one is
not credited). The spread s sqrt(1 + 1/n) always applies.

Fields of the section (``experiments/README.md``):

- ``parachute_type``: whose residuals (default: the experiment's ``parachute.type``);
- ``k_t_regime``: ``auto`` (default), ``all``, ``low_k_t`` or ``high_k_t``. The residuals
  of ``low_k_t`` (k_t < compare's ``k_t_split``) and ``high_k_t`` (k_t >= it, k_t = inf
  included) are in comparison.json's ``k_t_regimes``. ``auto`` splits only where both
  regimes of the type have at least ``min_rows`` residuals (default 5) and then takes the
  regime of the experiment's nominal case (every input at its median); otherwise it takes
  every row of the type (``all``);
- ``credit_favourable_bias``: false (default) or true;
- ``source``: the comparison file named in the record (the file read is the sample
  stage's ``--comparison``, default ``metrics/comparison.json``);
- ``min_rows``: integer >= 2 (default 5).

A dimensionless experiment takes no ``model_form`` (its load is f_x0, not a force).

References
----------
.. [1] Hahn, G. J. and Meeker, W. Q., "Statistical Intervals: A Guide for Practitioners",
       Wiley, 1991, Ch. 4 (prediction interval to contain one future observation from a
       normal distribution: rbar +- t_{n-1} s sqrt(1 + 1/n)).
.. [2] Oberkampf, W. L. and Roy, C. J., "Verification and Validation in Scientific
       Computing", Cambridge University Press, 2010, Ch. 13 (model-form uncertainty from
       validation residuals).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy import special

from pipeline.errors import InputError
from pipeline.experiments.calibration import experiment_c_d_rule
from pipeline.experiments.distributions import Distribution, parse_distribution
from pipeline.experiments.fields import field_error, field_spec, parse_integer
from pipeline.experiments.schema import Experiment
from pipeline.io import read_json_object
from pipeline.physics.conditions import dimensionless_columns

#: Where the compare stage writes its residuals.
DEFAULT_COMPARISON_PATH = os.path.join("metrics", "comparison.json")
#: Keys of the ``model_form`` section.
MODEL_FORM_KEYS: tuple[str, ...] = ("parachute_type", "k_t_regime", "credit_favourable_bias", "source", "min_rows")
K_T_REGIME_CHOICES: tuple[str, ...] = ("auto", "all", "low_k_t", "high_k_t")
DEFAULT_MIN_ROWS = 5
#: factor -> (quantity of comparison.json, dotted input path, favourable direction of ln F:
#: -1 a lower value flatters the design, +1 a higher one).
FACTORS: dict[str, tuple[str, str, int]] = {
    "force": ("fx_max", "model_form.force_factor", -1),
    "time": ("t_inflation", "model_form.time_factor", +1),
}
#: The compare stage's C_D choice of each calibration C_D rule.
COMPARISON_CHOICE = {"mach_table": "mach_c_d", "subsonic": "subsonic_c_d"}


@dataclasses.dataclass(frozen=True)
class ModelFormSettings:
    """The parsed ``model_form`` section (see the module notes)."""

    parachute_type: str
    k_t_regime: str = "auto"
    credit_favourable_bias: bool = False
    source: str = DEFAULT_COMPARISON_PATH
    min_rows: int = DEFAULT_MIN_ROWS


def parse_model_form_section(raw: Any, source: str, parachute_type: str | None, kind: str) -> ModelFormSettings | None:
    """Check the ``model_form`` section of an experiment file; None when it is absent.

    Raises
    ------
    InputError
        Unknown key, a value of the wrong kind, or a section in a dimensionless experiment.
    """
    if raw is None:
        return None
    if kind != "dimensional":
        raise field_error(source, "model_form", "applies to a dimensional experiment (its peak_force_N and "
                                                "inflation_time_s); a dimensionless one takes none")
    if not isinstance(raw, Mapping):
        raise field_error(source, "model_form", f"expected a mapping of fields, got {raw!r}")
    for key in raw:
        if key not in MODEL_FORM_KEYS:
            raise field_error(source, f"model_form.{key}", f"unknown field (expected one of: {', '.join(MODEL_FORM_KEYS)})")
    kind_of = raw.get("parachute_type", parachute_type)
    if not isinstance(kind_of, str) or not kind_of:
        raise field_error(source, "model_form.parachute_type", f"expected a parachute type, got {kind_of!r}")
    regime = raw.get("k_t_regime", "auto")
    if regime not in K_T_REGIME_CHOICES:
        raise field_error(source, "model_form.k_t_regime",
                          f"expected one of {', '.join(K_T_REGIME_CHOICES)}, got {regime!r}")
    credit = raw.get("credit_favourable_bias", False)
    if not isinstance(credit, bool):
        raise field_error(source, "model_form.credit_favourable_bias", f"expected true or false, got {credit!r}")
    origin = raw.get("source", DEFAULT_COMPARISON_PATH)
    if not isinstance(origin, str) or not origin:
        raise field_error(source, "model_form.source", f"expected a file name, got {origin!r}")
    min_rows = parse_integer(raw.get("min_rows", DEFAULT_MIN_ROWS), source, "model_form.min_rows", minimum=2)
    return ModelFormSettings(kind_of, regime, credit, origin, min_rows)


def read_comparison(path: str | os.PathLike, needed_by: str) -> dict[str, Any]:
    """comparison.json as a dict; a missing file is refused naming what needs it."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: not found (written by the compare stage; needed for {needed_by})")
    return read_json_object(p)


def _statistics(comparison: Mapping, path: Path, keys: tuple[str, ...]) -> dict[str, Any]:
    node: Any = comparison
    for depth, key in enumerate(keys):
        if not isinstance(node, Mapping) or key not in node:
            raise InputError(f"{path}: {'.'.join(keys[:depth + 1])}: missing (no residuals of this parachute type, "
                             "C_D rule and k_t regime; run the compare stage with test data of the type)")
        node = node[key]
    return dict(node)


def nominal_k_t(experiment: Experiment) -> float:
    """k_t [-] of the experiment's nominal case: every input at its median."""
    row: dict[str, Any] = {"case_id": np.zeros(1, dtype=np.int64),
                           "parachute_type": np.array([experiment.parachute_type], dtype=object)}
    for p, value in experiment.inputs.items():
        if p.startswith("model_form."):
            continue
        row[field_spec(p).column] = np.array([value.median() if isinstance(value, Distribution) else float(value)])
    row.setdefault("line_length_m", row.get("d0_m"))
    return float(dimensionless_columns(row, source=experiment.source)["k_t"][0])


def _regime(settings: ModelFormSettings, comparison: Mapping, base: str, experiment: Experiment) -> tuple[str, str]:
    """(regime used, why) for one quantity's residuals."""
    if settings.k_t_regime != "auto":
        return settings.k_t_regime, "given"
    regimes = ((comparison.get("k_t_regimes") or {}).get(base) or {}).get(settings.parachute_type) or {}
    counts = {r: int((regimes.get(r) or {}).get("n") or 0) for r in ("low_k_t", "high_k_t")}
    if min(counts.values()) < settings.min_rows:
        return "all", (f"auto: every row of the type (low_k_t {counts['low_k_t']}, high_k_t {counts['high_k_t']} "
                       f"residuals; a split needs {settings.min_rows} in each)")
    split = float(comparison["k_t_regimes"]["k_t_split"])
    k_t = nominal_k_t(experiment)
    regime = "high_k_t" if k_t >= split else "low_k_t"
    return regime, f"auto: nominal k_t {k_t:.4g} against the split {split:g}"


def factor_record(name: str, settings: ModelFormSettings, comparison: Mapping, path: Path,
                  choice: str, experiment: Experiment) -> tuple[Distribution, dict[str, Any]]:
    """The distribution of one factor and its record (residual used, bias, spread)."""
    quantity, input_path, favourable = FACTORS[name]
    base = f"{quantity}_{choice}"
    regime, why = _regime(settings, comparison, base, experiment)
    keys = (base, settings.parachute_type) if regime == "all" else ("k_t_regimes", base, settings.parachute_type, regime)
    residual = _statistics(comparison, path, keys)
    key = ".".join(keys)
    n = int(residual.get("n") or 0)
    mean, sd = residual.get("mean_log_ratio"), residual.get("std_log_ratio")
    if n < 2 or mean is None or sd is None or not (math.isfinite(mean) and math.isfinite(sd) and sd > 0):
        raise InputError(f"{path}: {key}: {n} residual(s) without a positive standard deviation; a predictive "
                         "distribution needs at least 2 distinct residuals")
    # ln F = -b + s sqrt(1 + 1/n) T: b is the residual mean, or only its severe part.
    severe = mean if favourable * -mean < 0 else 0.0
    bias = float(mean) if settings.credit_favourable_bias else float(severe)
    sigma_log = float(sd) * math.sqrt(1.0 + 1.0 / n)
    dist = parse_distribution({"dist": "log_student_t", "median": math.exp(-bias), "sigma_log": sigma_log,
                               "df": float(n - 1)}, f"{path}: {key}")
    record = {
        "key": key, "k_t_regime": regime, "k_t_regime_reason": why, "n": n,
        "mean_log_ratio": float(mean), "std_log_ratio": float(sd), "bias_log": bias,
        "favourable_bias_credited": bool(settings.credit_favourable_bias and bias != severe),
        "bias_not_credited_log": float(mean) - bias, "sigma_log": sigma_log, "df": n - 1,
        "column": field_spec(input_path).column, "distribution": dist.to_dict(),
    }
    return dist, record


def resolve_model_form(experiment: Experiment, settings: ModelFormSettings | None,
                       comparison_path: str | os.PathLike | None) -> Experiment:
    """Add the model-form factors as inputs (``model_form.force_factor``,
    ``model_form.time_factor``, after every other input) and their record.

    Returns
    -------
    Experiment
        With ``model_form`` = {``applied``: False, ``reason``} when the section is absent,
        else the record: ``source``, ``c_d_rule``, ``comparison_choice``, ``parachute_type``,
        ``credit_favourable_bias``, ``method`` and ``factors.force`` / ``factors.time``
        (:func:`factor_record`).

    Raises
    ------
    InputError
        The comparison file is missing, or has no residuals of the type, rule and regime
        (one line naming the file and the key).
    """
    if settings is None:
        return dataclasses.replace(experiment, model_form={
            "applied": False, "reason": "the experiment has no model_form section: the loads are the model's alone"})
    if comparison_path is None:
        raise field_error(experiment.source, "model_form", "needs the comparison file (--comparison)")
    path = Path(comparison_path)
    comparison = read_comparison(path, f"{experiment.source}: model_form")
    rule = experiment_c_d_rule(experiment)
    choice = COMPARISON_CHOICE[rule]
    inputs = dict(experiment.inputs)
    factors = {}
    for name, (_, input_path, _) in FACTORS.items():
        inputs[input_path], factors[name] = factor_record(name, settings, comparison, path, choice, experiment)
    record = {
        "applied": True, "source": settings.source, "read_from": str(path), "c_d_rule": rule,
        "comparison_choice": choice, "parachute_type": settings.parachute_type,
        "credit_favourable_bias": settings.credit_favourable_bias, "min_rows": settings.min_rows,
        "method": ("ln F = -b + s sqrt(1 + 1/n) T, T ~ Student-t(n - 1): the predictive distribution of a new "
                   "residual ln(model / test) (Hahn and Meeker, Statistical Intervals, Ch. 4); b the residual "
                   "mean" + ("" if settings.credit_favourable_bias else
                             ", applied only where it makes the prediction more severe (favourable bias not credited)")
                   + "; peak_force_N = model x force factor, inflation_time_s = model x time factor"),
        "factors": factors,
    }
    return dataclasses.replace(experiment, inputs=inputs, model_form=record)


def factor_columns() -> dict[str, str]:
    """Dotted input path -> case column of each model-form factor."""
    return {path: field_spec(path).column for _, path, _ in FACTORS.values()}


def predictive_log_interval(residuals: np.ndarray, coverage: float) -> tuple[float, float]:
    """The two-sided prediction interval [-] of one new residual from a normal sample:
    rbar -+ t_{n-1, (1 + coverage)/2} s sqrt(1 + 1/n), the interval the factor's
    distribution puts around a new residual (with every bias credited) [1]."""
    r = np.asarray(residuals, dtype=float)
    n = r.size
    t = float(special.stdtrit(n - 1, 0.5 * (1.0 + coverage)))  # scipy.stats.t.ppf's own function
    half = t * float(r.std(ddof=1)) * math.sqrt(1.0 + 1.0 / n)
    return float(r.mean()) - half, float(r.mean()) + half
