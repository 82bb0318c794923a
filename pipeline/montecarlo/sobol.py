"""Variance-based sensitivity: first- and total-order Sobol' indices of ln(peak force) and
ln(inflation time), from a Saltelli design [1], [2] run through the model.

The indices decompose the variance of the logarithm of each output. With model form the
load is the model's times a log-Student-t factor, which has no variance (its logarithm
has one for more than 2 degrees of freedom): a variance decomposition of the load itself
would estimate a quantity that does not exist, and its indices would wander with the
seed. On ln(load) the model-form factor is one additive term among the inputs' effects.
Where the factor an output carries has 2 degrees of freedom or fewer, ln of it has no
variance either, and that output gets no indices, with the reason
(:func:`missing_log_variance`); under the reconstruction scheme the inflation time
carries no factor and keeps its indices (:mod:`pipeline.stats.existence`).

Each index comes with its 95 % bootstrap interval (SALib's ``S1_conf``, ``ST_conf``,
half-widths); one whose interval is wider than the index itself (2 conf > |index|) is
marked not settled (``S1_settled``, ``ST_settled``: False): its value is not told apart
from zero, or from twice itself, by this design.

The design lives on the unit hypercube, one dimension per dispersed input, and is mapped
through each input's distribution (its inverse CDF) exactly as the Monte Carlo sample is;
correlations between inputs are left out, since the indices are defined for independent
inputs.

References
----------
.. [1] Saltelli, A., "Making best use of model evaluations to compute sensitivity
       indices", Computer Physics Communications 145, 2002, pp. 280-297.
.. [2] Saltelli, A. et al., "Variance based sensitivity analysis of model output. Design
       and estimator for the total sensitivity index", Computer Physics Communications
       181, 2010, pp. 259-270 (the estimators SALib uses).
.. [3] Herman, J. and Usher, W., "SALib: An open-source Python library for sensitivity
       analysis", Journal of Open Source Software 2(9), 2017.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

from pipeline import io
from pipeline.errors import InputError
from pipeline.experiments import Experiment, load_experiment
from pipeline.experiments.sampling import cases_from_uniforms
from pipeline.model.inputs import DEFAULT_POST_INFLATION, MONTE_CARLO_MODE
from pipeline.montecarlo.evaluate import simulate_cases
from pipeline.montecarlo.simulate import simulation_settings
from pipeline.params import load_params
from pipeline.stats.existence import factor_df, moments_exist

OUTPUTS = (("peak_force_N", "fx_max"), ("inflation_time_s", "t_inflation"))
#: Prefix of an output's name in the Sobol' file: the indices are of its logarithm.
LOG_PREFIX = "ln_"
#: What the indices decompose, in words (the Sobol' file and the report say it).
OUTPUT_TRANSFORM = "ln: the indices decompose the variance of the natural logarithm of each output"


def sobol_indices(
    names: list[str],
    model: Callable[[np.ndarray], dict[str, np.ndarray]],
    n_base: int,
    seed: int,
    num_resamples: int = 200,
) -> dict[str, Any]:
    """First- and total-order Sobol' indices of each output of ``model``.

    Parameters
    ----------
    names : the inputs, one per dimension of the unit hypercube.
    model : maps a design (n, d) of uniforms on [0, 1] to {output name: (n,) values}.
    n_base : base sample size N of the Saltelli design (N (d + 2) model runs); a power
        of two keeps the Sobol' sequence balanced.
    seed : seed of the scrambled design and of the bootstrap intervals.
    num_resamples : bootstrap resamples of the 95 % intervals.

    Returns
    -------
    dict: per output, ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (input -> value; the
    conf entries are 95 % half-widths), ``S1_settled``, ``ST_settled`` (input -> False
    where the interval is wider than the index, 2 conf > |index|, or it is NaN) and
    ``n_runs``, ``n_failed``.
    """
    problem = {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}
    design = sobol_sample.sample(problem, n_base, calc_second_order=False, scramble=True, seed=seed)
    outputs = model(design)
    result: dict[str, Any] = {"inputs": list(names), "n_base": int(n_base), "n_runs": len(design),
                              "seed": int(seed)}
    for name, values in outputs.items():
        values = np.asarray(values, dtype=float)
        failed = int((~np.isfinite(values)).sum())
        entry: dict[str, Any] = {"n_failed": failed}
        if failed:
            # the estimators need every run of the design: no indices rather than biased ones
            entry["note"] = f"{failed} of {len(values)} runs failed; indices not computed"
            for key in ("S1", "S1_conf", "ST", "ST_conf"):
                entry[key] = {n: float("nan") for n in names}
        else:
            si = sobol_analyze.analyze(problem, values, calc_second_order=False,
                                       num_resamples=num_resamples, conf_level=0.95, seed=seed)
            for key in ("S1", "S1_conf", "ST", "ST_conf"):
                entry[key] = {n: float(v) for n, v in zip(names, si[key])}
        for key in ("S1", "ST"):
            entry[f"{key}_settled"] = {n: bool(2.0 * entry[f"{key}_conf"][n] <= abs(entry[key][n])) for n in names}
        result[name] = entry
    return result


def missing_log_variance(record: Mapping[str, Any] | None, kind: str) -> str | None:
    """Why ln of an output has no variance, or None where it has one.

    Parameters
    ----------
    record : the experiment's ``model_form`` record (None or not applied: no factor).
    kind : "force" (the peak force) or "time" (the inflation time).

    Returns
    -------
    str or None: the reason where the output carries a log-Student-t model-form factor
    of df <= 2 (:func:`pipeline.stats.existence.moments_exist`); None otherwise, the
    inflation time under the reconstruction scheme included (no time factor: its
    C_R / C_D leaves it bounded on the inflated cases, :mod:`pipeline.stats.existence`).
    """
    record = record or {}
    if not record.get("applied") or (kind == "time" and record.get("scheme") == "reconstruction"):
        return None
    df = factor_df(record, kind)
    if moments_exist(df, 2, log=True):
        return None
    return (f"no indices: the {'peak force' if kind == 'force' else 'inflation time'} carries a log-Student-t "
            f"model-form factor of {df:g} degrees of freedom, so its logarithm has no variance (it needs df > 2) "
            "and a share of that variance does not exist")


def experiment_sobol(experiment: Experiment, n_base: int, seed: int | None = None,
                     mode: str = MONTE_CARLO_MODE, post_inflation: float = DEFAULT_POST_INFLATION) -> dict[str, Any]:
    """Sobol' indices of ln(peak force [N]) and ln(inflation time [s]) over an experiment's
    dispersed inputs (of ln f_x0 and ln t_i* for a dimensionless experiment; outputs named
    ``ln_<column>``), the model run in ``mode`` (that of the Monte Carlo by default:
    "continued", the whole history's peak)."""
    columns = [experiment.column(path) for path in experiment.dispersed]

    def model(design: np.ndarray) -> dict[str, np.ndarray]:
        cases = cases_from_uniforms(experiment, design, independent=True)
        results = simulate_cases(cases, mode=mode, post_inflation=post_inflation)
        ok = (results["status"] == "inflated").to_numpy()
        out = {}
        for name, fallback in OUTPUTS:
            values = results[name].to_numpy(dtype=float)
            if not np.isfinite(values[ok]).any():
                name, values = fallback, results[fallback].to_numpy(dtype=float)
            with np.errstate(divide="ignore", invalid="ignore"):
                out[LOG_PREFIX + name] = np.where(ok & (values > 0), np.log(values), np.nan)
        return out

    result = sobol_indices(columns, model, n_base, experiment.seed if seed is None else seed)
    for name, kind in (("peak_force_N", "force"), ("inflation_time_s", "time")):
        reason = missing_log_variance(experiment.model_form, kind)
        entry = result.get(LOG_PREFIX + name)
        if reason is not None and entry is not None:
            # the indices would estimate shares of a variance that does not exist
            entry["note"] = reason
            for key in ("S1", "S1_conf", "ST", "ST_conf"):
                entry[key] = {n: float("nan") for n in columns}
            for key in ("S1_settled", "ST_settled"):
                entry[key] = {n: False for n in columns}
    result["output_transform"] = OUTPUT_TRANSFORM
    result["experiment"] = experiment.name
    result["dispersed"] = dict(zip(columns, experiment.dispersed))
    result["correlations_ignored"] = [list(c) for c in experiment.correlations]
    return result


def sobol_to_file(experiment_path: str | os.PathLike, out_path: str | os.PathLike, n_base: int,
                  seed: int | None, *, calibration_path: str | os.PathLike | None,
                  model_form_path: str | os.PathLike | None = None, mode: str = MONTE_CARLO_MODE, post_inflation: float = DEFAULT_POST_INFLATION,
                  log: Callable[[str], None] = print) -> dict[str, Any]:
    """Sobol' indices of an experiment file (:func:`experiment_sobol`), written as JSON.

    Parameters
    ----------
    experiment_path : the experiment's YAML file.
    out_path : the JSON file written.
    n_base : base sample size of the Saltelli design.
    seed : seed of the design; the experiment's when None.
    calibration_path : the calibration JSON for ``c_r_over_c_d: calibration`` (as in
        :func:`pipeline.experiments.load_experiment`).
    model_form_path : the compare stage's model-form evidence (metrics/model_form.json),
        for an experiment with a ``model_form`` section (as in
        :func:`pipeline.experiments.load_experiment`).
    mode, post_inflation : the model's mode and held phase [-], as the Monte Carlo's
        (params.yaml ``simulate``).
    log : where the summary line goes (the three largest total indices of the load).
    """
    # no comparison file: the cases' flags outside the test data do not enter the indices
    experiment = load_experiment(experiment_path, calibration_path=calibration_path, comparison_path=None,
                                 model_form_path=model_form_path)
    if experiment.reefing is not None:
        # The Saltelli design spans the dispersed inputs only: the reefing section's own design
        # (ratios, disreef times, skips) would be held at one draw and its share left out.
        reason = (f"{experiment_path}: reefing: no Sobol' indices for a reefed experiment yet (the Saltelli "
                  "design does not take the reefed stages' dimensions)")
        io.write_json(out_path, {"enabled": False, "reason": reason})
        log(f"sobol: switched off ({reason})")
        return {"enabled": False, "reason": reason}
    result = experiment_sobol(experiment, n_base, seed, mode=mode, post_inflation=post_inflation)
    result["mode"] = mode
    io.write_json(out_path, result)
    force = result.get(LOG_PREFIX + "peak_force_N", result.get(LOG_PREFIX + "fx_max", {}))
    top = sorted(force.get("ST", {}).items(), key=lambda kv: -abs(kv[1]))[:3]
    log(f"sobol: {result['n_runs']} runs; largest total indices of ln(load): "
        + ", ".join(f"{k} {v:.2f}" for k, v in top))
    return result


def sobol_from_params(experiment_path: str | os.PathLike, out_path: str | os.PathLike,
                      params_path: str | os.PathLike, *, calibration_path: str | os.PathLike | None,
                      model_form_path: str | os.PathLike | None = None,
                      log: Callable[[str], None] = print) -> dict[str, Any]:
    """:func:`sobol_to_file` with the settings of params.yaml: ``sobol`` (``n_base``,
    optional ``seed``) and the Monte Carlo's ``simulate.mode`` and ``post_inflation``, so
    that the indices describe the load the Monte Carlo computes.

    ``sobol.enabled: false`` switches the stage off: it runs no design and writes
    ``{"enabled": false, "reason": ...}`` (the report then has no indices), so that a
    ``dvc repro`` spends nothing on the N (d + 2) extra cases."""
    params = load_params(params_path, "sobol", required=("n_base",))
    enabled = params.get("enabled", True)
    if not isinstance(enabled, bool):
        raise InputError(f"{params_path}: sobol.enabled: expected true or false, got {enabled!r}")
    if not enabled:
        reason = f"{params_path}: sobol.enabled is false: no Sobol' indices computed"
        io.write_json(out_path, {"enabled": False, "reason": reason})
        log(f"sobol: switched off ({reason})")
        return {"enabled": False, "reason": reason}
    simulate = simulation_settings(params_path)
    return sobol_to_file(experiment_path, out_path, int(params["n_base"]), params.get("seed"),
                         calibration_path=calibration_path, model_form_path=model_form_path,
                         mode=simulate.mode, post_inflation=simulate.post_inflation, log=log)
