"""The validated experiment: :class:`Experiment`, every default filled in, and its JSON form.

An experiment (``experiments/*.yaml``, field reference in ``experiments/README.md``)
describes a deployment in engineering units (sections ``parachute``, ``forebody``,
``deployment``, ``coefficients``) or the model's dimensionless inputs directly (section
``dimensionless``, for the parametric sweeps of [1]), plus ``numerics``, ``sampling`` and
``correlations``. Every numeric input may be a constant or a dispersion
(:mod:`pipeline.experiments.distributions`). It is read by
:func:`pipeline.experiments.loading.load_experiment`, checked by
:func:`pipeline.experiments.validation.validate_experiment`, and its C_R / C_D resolved
by :func:`pipeline.experiments.calibration.resolve_calibration`.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pipeline.experiments.distributions import Distribution
from pipeline.experiments.fields import field_spec, parse_integer
from pipeline.experiments.reefing import ReefingSpec
from pipeline.model.inputs import PAPER_LINE_LENGTH_OVER_D0

#: The suspension lines of an experiment that gives none: the paper's L_s = D_0 [1], per
#: case (:func:`default_line_length_m`), as the experiment record states it.
LINE_LENGTH_DEFAULT: dict[str, Any] = {"equal_to": "parachute.d0_m", "times": PAPER_LINE_LENGTH_OVER_D0}


def default_line_length_m(d0_m: Any) -> Any:
    """The default suspension-line length L_s [m] of a constructed diameter D_0 [m]: the
    paper's L_s = D_0 [1] (:data:`pipeline.model.inputs.PAPER_LINE_LENGTH_OVER_D0`). The
    one home of the default: the validation of a constant D_0 and the sampling of a
    dispersed one both call it."""
    return PAPER_LINE_LENGTH_OVER_D0 * d0_m


@dataclass(frozen=True)
class Experiment:
    """A validated experiment, every default filled in.

    Attributes
    ----------
    name, description : str
    kind : ``"dimensional"`` (engineering units) or ``"dimensionless"``.
    source : the file it was read from.
    inputs : dotted path -> constant [unit of the field] or :class:`Distribution`, in the
        schema's order (which fixes the order of the sampled dimensions). Only the inputs
        that apply: ``deployment.mach`` or ``deployment.velocity_m_s``; ``line_length_m``
        is absent when it follows a dispersed ``d0_m``.
    parachute_type : one of :data:`PARACHUTE_TYPES`, or None (dimensionless with c_d).
    correlations : (path_a, path_b, rho) of the Gaussian copula.
    method, n, seed : sampling.
    numerics : rtol, atol, t_max.
    calibration : where C_R / C_D came from (see :func:`resolve_calibration`).
    model_form : the model-form factors' record
        (:func:`pipeline.experiments.model_form.resolve_model_form`).
    data_domain : the test data's input ranges the cases are flagged against
        (:func:`pipeline.experiments.domain.resolve_data_domain`).
    notes : things a reader of the results should know (fallbacks, dropped correlations).
    reefing : the reefed stages (:class:`pipeline.experiments.reefing.ReefingSpec`), or
        None for an unreefed opening.
    """

    name: str
    description: str
    kind: str
    source: str
    inputs: Mapping[str, float | Distribution]
    parachute_type: str | None
    correlations: tuple[tuple[str, str, float], ...]
    method: str
    n: int
    seed: int
    numerics: Mapping[str, float]
    calibration: Mapping[str, Any] = field(default_factory=dict)
    model_form: Mapping[str, Any] = field(default_factory=dict)
    data_domain: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    reefing: ReefingSpec | None = None

    @property
    def dispersed(self) -> list[str]:
        """Dotted paths of the dispersed inputs, in sampling-dimension order."""
        return [p for p, v in self.inputs.items() if isinstance(v, Distribution)]

    def column(self, path: str) -> str:
        """Column name in ``cases.parquet`` of a dotted path."""
        return field_spec(path).column

    def with_sampling(self, n: int | None = None, seed: int | None = None) -> "Experiment":
        """The same experiment with ``n`` and/or ``seed`` replaced (None keeps it)."""
        new_n = self.n if n is None else parse_integer(n, self.source, "sampling.n (--n)", minimum=1)
        new_seed = self.seed if seed is None else parse_integer(seed, self.source, "sampling.seed (--seed)", minimum=0)
        return dataclasses.replace(self, n=new_n, seed=new_seed)

    def to_dict(self) -> dict[str, Any]:
        """The resolved experiment as JSON-ready data.

        Nested like the file; every default filled in; dispersions normalised; infinite
        values written as the strings ``"inf"``/``"-inf"`` (JSON has no infinity).
        """
        out: dict[str, Any] = {"name": self.name, "description": self.description, "kind": self.kind,
                               "source": self.source}
        if self.kind == "dimensional":
            _put(out, "parachute.type", self.parachute_type)
        elif self.parachute_type is not None:
            _put(out, "dimensionless.parachute_type", self.parachute_type)
        for path, value in self.inputs.items():
            if not path.startswith("model_form."):  # recorded whole under model_form
                _put(out, path, value.to_dict() if isinstance(value, Distribution) else value)
        if self.kind == "dimensional" and "coefficients.c_r_over_c_d" not in self.inputs:
            _put(out, "coefficients.c_r_over_c_d", {"drawn_from": "model_form reconstruction"})
        if self.kind == "dimensional" and "parachute.line_length_m" not in self.inputs:
            _put(out, "parachute.line_length_m", dict(LINE_LENGTH_DEFAULT))
        if self.kind == "dimensional":  # keep the file's section order
            out = {k: out[k] for k in ("name", "description", "kind", "source", "parachute",
                                       "forebody", "deployment", "coefficients") if k in out}
        for key, value in self.numerics.items():
            _put(out, f"numerics.{key}", value)
        out["sampling"] = {"method": self.method, "n": self.n, "seed": self.seed}
        # the dispersed inputs in one place: dotted path -> distribution and its column
        out["dispersions"] = {path: {**self.inputs[path].to_dict(), "column": self.column(path)}
                              for path in self.dispersed}
        if self.reefing is not None:  # the stages' own dispersions, beside the inputs'
            out["dispersions"].update(self.reefing.dispersions())
        out["correlations"] = [list(c) for c in self.correlations]
        out["calibration"] = dict(self.calibration)
        out["model_form"] = dict(self.model_form)
        out["data_domain"] = dict(self.data_domain)
        out["notes"] = list(self.notes)
        if self.reefing is not None:  # absent, not null, for an unreefed experiment: its record is unchanged
            out["reefing"] = self.reefing.to_dict()
        return _encode_inf(out)

    def to_json(self) -> str:
        """:meth:`to_dict` as compact JSON text."""
        return json.dumps(self.to_dict(), separators=(",", ":"))


def _put(tree: dict, path: str, value: Any) -> None:
    node = tree
    *head, last = path.split(".")
    for part in head:
        node = node.setdefault(part, {})
    node[last] = value


def _encode_inf(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _encode_inf(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode_inf(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value

