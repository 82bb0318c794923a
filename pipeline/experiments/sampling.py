"""Sampling an experiment: uniform designs, Gaussian copula, inverse CDFs, case tables.

Uniform numbers in [0, 1) come from one of three designs (``sampling.method``):

- ``monte_carlo``: ``numpy.random.default_rng([seed, block]).random((rows, d))`` for each
  block of :data:`BLOCK_SIZE` rows;
- ``sobol``: scrambled Sobol' points, ``scipy.stats.qmc.Sobol(d, scramble=True, rng=seed)``,
  the block b starting at point b x BLOCK_SIZE (``fast_forward``) [2]. Powers of two
  keep the balance properties of the sequence (scipy warns otherwise; the warning is
  silenced here, the choice of n is the experiment's);
- ``latin_hypercube``: ``scipy.stats.qmc.LatinHypercube(d, rng=seed)`` [3]. A Latin
  hypercube is defined over its whole n, so it is generated whole (n x d floats in
  memory) and then cut into blocks; a different n gives different numbers.

Monte Carlo and Sobol' rows do not depend on how many are asked for: the first 70 000
rows of n = 100 000 are the rows of n = 70 000, and memory stays bounded by one block.

Correlations are applied through a Gaussian copula [4]: normal scores z = Phi^-1(u), then
z L^T with L the Cholesky factor of the correlation matrix, then u = Phi(z). The rank
(Spearman) correlation of two inputs is then (6 / pi) asin(rho / 2) whatever their
marginal distributions. The copula mixes the strata of the correlated columns, so those
columns lose the exact Latin-hypercube or Sobol' stratification; the others keep it.

Dispersed inputs are the design's columns in the schema's order (not the file's), so
reordering keys in a file changes nothing.

A reefed experiment's stages (:mod:`pipeline.experiments.reefing`: dispersed ratios and
disreef times, a uniform per stage that may be skipped) come from a second design of the
same method and a seed of their own, appended to the first's columns
(:func:`design_blocks`): the other inputs take the values they take without the section,
and each row pairs two independent points, a uniform draw of all its inputs.

References
----------
.. [1] "A Simplified Dynamic Model of Parachute Inflation", J. Aircraft, 1974.
.. [2] Owen, A. B., "Scrambling Sobol' and Niederreiter-Xing points", J. Complexity 14,
       1998, pp. 466-489; Joe, S. and Kuo, F. Y., "Constructing Sobol sequences with
       better two-dimensional projections", SIAM J. Sci. Comput. 30, 2008, pp. 2635-2654.
.. [3] McKay, M. D., Beckman, R. J. and Conover, W. J., "A comparison of three methods
       for selecting values of input variables in the analysis of output from a computer
       code", Technometrics 21, 1979, pp. 239-245.
.. [4] Iman, R. L. and Conover, W. J., "A distribution-free approach to inducing rank
       correlation among input variables", Commun. Statist. B11, 1982, pp. 311-334;
       Nelsen, R. B., "An Introduction to Copulas", 2nd ed., Springer, 2006.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import warnings
from collections import deque
from collections.abc import Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
from scipy import special

from pipeline import io
from pipeline.experiments.distributions import TRUNCATION_MEAN_SHIFT_SIGMA, U_MAX, U_MIN, Distribution
from pipeline.experiments.domain import DOMAIN_COLUMNS, outside_data_flags
from pipeline.experiments.fields import FIELDS, field_spec
from pipeline.experiments.loading import load_experiment
from pipeline.experiments.model_form import reconstructed_columns
from pipeline.experiments.reefing import (
    STAGE_COLUMN_UNITS,
    check_room_for_full_opening,
    design_fields,
    kernel_reefing_inputs,
    reefing_columns,
    reefing_seed,
)
from pipeline.experiments.schema import Experiment, default_line_length_m
from pipeline.experiments.validation import check_case_count, correlation_matrix
from pipeline.model.inputs import REEFED_STAGES_MAX, REEFING_INPUT_UNITS
from pipeline.physics.conditions import column_units, dimensionless_columns

if TYPE_CHECKING:  # pandas is imported by the functions that return DataFrames, when they run
    import pandas as pd

logger = logging.getLogger("pipeline.experiments")

#: Rows per block (and per Parquet row group). Part of the definition of the Monte Carlo
#: and Sobol' streams: changing it changes the Monte Carlo numbers.
BLOCK_SIZE = 65_536


def uniform_blocks(method: str, n: int, d: int, seed: int) -> Iterator[np.ndarray]:
    """Uniform design in [0, 1)^d, yielded in blocks of :data:`BLOCK_SIZE` rows.

    Parameters
    ----------
    method : ``"monte_carlo"``, ``"sobol"`` or ``"latin_hypercube"``.
    n : number of rows (>= 1).
    d : number of dimensions (>= 0; 0 yields empty (rows, 0) arrays).
    seed : non-negative integer.

    Yields
    ------
    block : ndarray, shape (rows, d)
        Consecutive rows; all blocks but the last have BLOCK_SIZE rows.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    starts = range(0, n, BLOCK_SIZE)
    if d == 0:
        for start in starts:
            yield np.empty((min(BLOCK_SIZE, n - start), 0))
        return
    if method == "monte_carlo":
        for block, start in enumerate(starts):
            rows = min(BLOCK_SIZE, n - start)
            yield np.random.default_rng([seed, block]).random((rows, d))
    elif method == "sobol":
        engine = _qmc().Sobol(d, scramble=True, rng=seed)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*balance properties of Sobol.*")
            for start in starts:
                yield engine.random(min(BLOCK_SIZE, n - start))
    elif method == "latin_hypercube":
        whole = _qmc().LatinHypercube(d, rng=seed).random(n)
        for start in starts:
            yield whole[start:start + BLOCK_SIZE]
    else:
        raise ValueError(f"unknown sampling method {method!r}")


def _qmc():
    """scipy.stats.qmc, imported by the designs that use it: scipy.stats loads in about
    0.4 s, more than a Monte Carlo design of a million cases takes."""
    from scipy.stats import qmc

    return qmc


def design_dimensions(experiment: Experiment) -> int:
    """Columns of the experiment's design: its dispersed inputs, then the reefing section's
    (:func:`pipeline.experiments.reefing.design_fields`)."""
    return len(experiment.dispersed) + len(design_fields(experiment.reefing))


def design_blocks(experiment: Experiment, n: int | None = None) -> Iterator[np.ndarray]:
    """The experiment's uniform design in blocks (:func:`uniform_blocks`): one column per
    dispersed input, then, for a reefed experiment, the columns of the reefing design
    (same method, seed :func:`pipeline.experiments.reefing.reefing_seed`). An unreefed
    experiment's is :func:`uniform_blocks` itself."""
    n = experiment.n if n is None else n
    main = uniform_blocks(experiment.method, n, len(experiment.dispersed), experiment.seed)
    if experiment.reefing is None:
        yield from main
        return
    reefed = uniform_blocks(experiment.method, n, len(design_fields(experiment.reefing)),
                            reefing_seed(experiment.seed))
    for u, v in zip(main, reefed, strict=True):
        yield np.concatenate([u, v], axis=1)


def uniforms(method: str, n: int, d: int, seed: int) -> np.ndarray:
    """The whole uniform design, shape (n, d); see :func:`uniform_blocks`."""
    return np.concatenate(list(uniform_blocks(method, n, d, seed)), axis=0)


def copula(u: np.ndarray, correlation: np.ndarray) -> np.ndarray:
    """Impose a Gaussian-copula correlation on independent uniforms.

    Parameters
    ----------
    u : ndarray, shape (rows, d)
        Independent uniforms in [0, 1) [-].
    correlation : ndarray, shape (d, d)
        Positive-definite correlation matrix of the normal scores [-].

    Returns
    -------
    ndarray, shape (rows, d)
        Uniforms with that copula [-].
    """
    lower = np.linalg.cholesky(correlation)
    # scipy.special's ndtri and ndtr: the standard normal's ppf and cdf without the
    # per-call argument handling of scipy.stats.norm (the same bits).
    z = special.ndtri(np.clip(u, U_MIN, U_MAX))
    return special.ndtr(z @ lower.T)


def sampled_columns(experiment: Experiment, u: np.ndarray, start: int) -> dict[str, np.ndarray]:
    """Map a block of uniforms to the sampled inputs, as columns of ``cases.parquet``.

    Parameters
    ----------
    experiment : a validated :class:`Experiment`.
    u : ndarray, shape (rows, d): uniforms on [0, 1), one column per dispersed input in
        :attr:`Experiment.dispersed` order, then the reefing design's
        (:func:`design_blocks`) [-].
    start : case_id of the first row.

    Returns
    -------
    dict
        Column name -> array of ``rows`` values (``parachute_type``: an object array of
        one str, read-only), in the order of :func:`sample_blocks`' frames; a reefed
        experiment's stages last (:func:`pipeline.experiments.reefing.reefing_columns`).
    """
    rows = u.shape[0]
    dispersed = experiment.dispersed
    if u.shape[1] != design_dimensions(experiment):
        raise ValueError(f"expected {design_dimensions(experiment)} columns of uniforms, got {u.shape[1]}")
    scores = {path: u[:, j] for j, path in enumerate(dispersed)}
    if experiment.correlations:
        names = sorted({n for a, b, _ in experiment.correlations for n in (a, b)}, key=dispersed.index)
        mixed = copula(u[:, [dispersed.index(name) for name in names]],
                       correlation_matrix(experiment.correlations, names))
        scores.update((name, mixed[:, j]) for j, name in enumerate(names))
    columns: dict[str, np.ndarray] = {"case_id": np.arange(start, start + rows, dtype=np.int64)}
    if experiment.parachute_type is not None:
        # one type for every case: a view of it, not rows copies of a pointer
        columns["parachute_type"] = np.broadcast_to(np.array(experiment.parachute_type, dtype=object), (rows,))
    for path, value in experiment.inputs.items():
        column = field_spec(path).column
        if isinstance(value, Distribution):
            columns[column] = value.ppf(scores[path])
        else:
            columns[column] = np.full(rows, float(value))
        if path == "parachute.d0_m" and "parachute.line_length_m" not in experiment.inputs:
            columns["line_length_m"] = default_line_length_m(columns["d0_m"])  # per case
    # the reconstruction's C_R / C_D and force factor, from the case's own scores and weight
    columns.update(reconstructed_columns(experiment.model_form, columns))
    for key, value in experiment.numerics.items():
        columns[key] = np.full(rows, float(value))
    if experiment.reefing is not None:
        columns.update(reefing_columns(experiment.reefing, u[:, len(dispersed):], experiment.parachute_type))
    return columns


def complete_columns(experiment: Experiment, columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Sampled inputs (:func:`sampled_columns`) to complete cases, as columns: the derived
    quantities and the model's inputs (:func:`pipeline.physics.conditions.dimensionless_columns`),
    then the flags of the cases outside the test data
    (:func:`pipeline.experiments.domain.outside_data_flags`); a reefed experiment's stage
    inputs before them (:mod:`pipeline.experiments.reefing`), or its t_max refused."""
    out = dimensionless_columns(columns, source=experiment.source)
    if experiment.reefing is not None:
        check_room_for_full_opening(experiment.reefing, out, float(experiment.numerics["t_max"]), experiment.source)
        out.update(kernel_reefing_inputs(out, len(experiment.reefing.stages)))
    rows = len(out["case_id"])
    out["outside_data_range"], out["outside_data_inputs"] = outside_data_flags(out, rows, experiment.data_domain)
    return out


def _frame(columns: dict[str, np.ndarray]) -> pd.DataFrame:
    """A block of columns as a DataFrame, text columns as pandas' str."""
    import pandas as pd

    frame = pd.DataFrame(columns)
    for name in ("parachute_type", "outside_data_inputs"):
        if name in frame:
            frame[name] = frame[name].astype("str")
    return frame


def sample_blocks(experiment: Experiment, n: int | None = None, seed: int | None = None) -> Iterator[pd.DataFrame]:
    """The sampled inputs, in blocks of :data:`BLOCK_SIZE` rows (bounded memory).

    Parameters
    ----------
    experiment : a validated :class:`Experiment`.
    n : number of cases; default ``experiment.n``.
    seed : default ``experiment.seed``.

    Yields
    ------
    DataFrame
        ``case_id`` (0..n-1), ``parachute_type`` (when the experiment has one), every
        input in its unit under its column name (``altitude_m``, ``mach``, ...), and
        ``rtol``, ``atol``, ``t_max``.
    """
    for columns in _sampled_blocks(experiment, n, seed):
        yield _frame(columns)


def _sampled_blocks(experiment: Experiment, n: int | None, seed: int | None) -> Iterator[dict[str, np.ndarray]]:
    experiment = experiment.with_sampling(n=n, seed=seed)
    start = 0
    for u in design_blocks(experiment):
        yield sampled_columns(experiment, u, start)
        start += u.shape[0]


def sample(experiment: Experiment, n: int | None = None, seed: int | None = None) -> pd.DataFrame:
    """All sampled inputs as one DataFrame; see :func:`sample_blocks`."""
    import pandas as pd

    return pd.concat(list(sample_blocks(experiment, n, seed)), ignore_index=True)


def case_blocks(experiment: Experiment, n: int | None = None, seed: int | None = None) -> Iterator[pd.DataFrame]:
    """Blocks of complete cases (:func:`complete_columns`): the sampled inputs, the
    derived dimensional quantities, the model's dimensionless inputs
    (:func:`pipeline.physics.conditions.dimensionless_inputs`) and the flags."""
    for columns in _sampled_blocks(experiment, n, seed):
        yield _frame(complete_columns(experiment, columns))


def build_cases(experiment: Experiment, n: int | None = None, seed: int | None = None) -> pd.DataFrame:
    """All complete cases as one DataFrame; see :func:`case_blocks`."""
    import pandas as pd

    return pd.concat(list(case_blocks(experiment, n, seed)), ignore_index=True)


def case_units(columns: list[str]) -> dict[str, str]:
    """Unit of each known column of a case table (``"1"`` for dimensionless): the
    experiment's fields, then what :mod:`pipeline.physics.conditions` computes."""
    units = {spec.column: spec.unit for spec in FIELDS.values()}
    units.update(column_units(columns))
    units.update(DOMAIN_COLUMNS)
    units["case_id"] = "1"
    units.update(REEFING_INPUT_UNITS)
    units.update({name.format(i=i): unit for name, unit in STAGE_COLUMN_UNITS.items()
                  for i in range(1, REEFED_STAGES_MAX + 1)})
    return {c: units[c] for c in columns if c in units}


def write_cases(path: str | os.PathLike, experiment: Experiment, n: int | None = None,
                seed: int | None = None) -> int:
    """Write the complete cases to Parquet, one row group per block, atomically.

    The schema metadata holds ``units`` (column -> unit, JSON; ``""`` for the text columns
    ``parachute_type`` and ``outside_data_inputs``) and ``experiment`` (the resolved
    experiment, JSON), as :func:`pipeline.io.write_parquet` writes them, so
    :func:`pipeline.io.read_parquet_metadata` reads them back; each field also carries
    its ``unit`` (:func:`pipeline.io.schema_with_units`). Blocks are computed on
    threads (:func:`case_tables`) and each is encoded and written while the next ones are
    computed (:class:`pipeline.io.ParquetBlockWriter`).

    Returns
    -------
    int : the number of cases written.
    """
    experiment = experiment.with_sampling(n=n, seed=seed)
    rows = 0
    with io.atomic_path(path) as tmp:
        writer = None
        try:
            for table in case_tables(experiment):
                if writer is None:
                    schema = io.schema_with_units(table.schema, case_units(table.column_names))
                    schema = schema.with_metadata({**schema.metadata, b"experiment": experiment.to_json().encode()})
                    # Uncompressed, constants dictionary-encoded: snappy cost 0.05 s more to write and to read 1M cases, for 2 % less file.
                    writer = io.ParquetBlockWriter(tmp, schema, dictionary=io.one_value_columns(table))
                writer.write(table, row_group_size=BLOCK_SIZE)
                rows += table.num_rows
        finally:
            if writer is not None:
                writer.close()
    return rows


def cases_file_bytes(experiment: Experiment) -> float:
    """An upper estimate of the size of the cases file [bytes]: 8 bytes a cell of every
    column of a first block (uncompressed, as written), and 1 MB of footer and metadata."""
    sample_block = _case_table(experiment, next(design_blocks(experiment, 8)), 0)
    return experiment.n * 8.0 * sample_block.num_columns + 1e6


def case_tables(experiment: Experiment, threads: int | None = None) -> Iterator[pa.Table]:
    """The blocks of :func:`case_blocks` as pyarrow Tables, in order, computed on
    ``threads`` threads (default: one per CPU the process may use).

    The uniforms are drawn here, block after block (a Sobol' engine has a state); each
    block is then a pure function of its uniforms and its first case_id, so the tables do
    not depend on the number of threads (the caches the blocks fill, the drag table and
    the quantile tables, hold the same numbers whichever thread builds them). numpy and
    scipy.special release the GIL in their loops, which is where the time goes. At most
    ``threads`` + 1 blocks are in hand.
    """
    threads = threads or (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    blocks = design_blocks(experiment)
    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="sample") as pool:
        pending: deque[Future] = deque()
        start = 0
        for u in blocks:
            pending.append(pool.submit(_case_table, experiment, u, start))
            start += u.shape[0]
            if len(pending) > threads:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


def _case_table(experiment: Experiment, u: np.ndarray, start: int) -> pa.Table:
    return io.arrow_table(complete_columns(experiment, sampled_columns(experiment, u, start)))


def cases_from_uniforms(experiment: Experiment, u: np.ndarray, independent: bool = False) -> pd.DataFrame:
    """Complete cases (as in ``cases.parquet``) from a design of uniforms on [0, 1)^d,
    one column per dispersed input in :attr:`Experiment.dispersed` order, then the
    reefing design's of a reefed experiment (:func:`design_dimensions` in all).

    ``independent=True`` ignores the experiment's correlations (a variance-based
    sensitivity design, e.g. Saltelli's, assumes independent inputs).
    """
    if independent and experiment.correlations:
        experiment = dataclasses.replace(experiment, correlations=())
    u = np.clip(np.asarray(u, dtype=float), U_MIN, U_MAX)
    return _frame(complete_columns(experiment, sampled_columns(experiment, u, 0)))


def run_sample(
    experiment_path: str | os.PathLike,
    out_dir: str | os.PathLike,
    calibration_path: str | os.PathLike | None,
    n: int | None = None,
    seed: int | None = None,
    comparison_path: str | os.PathLike | None = None,
    model_form_path: str | os.PathLike | None = None,
) -> str:
    """The sample stage: ``DIR/cases.parquet`` (:func:`write_cases`) and ``DIR/experiment.json``
    (the resolved experiment), or neither.

    Parameters
    ----------
    experiment_path : the experiment YAML.
    out_dir : the output folder DIR.
    calibration_path : the calibration JSON for ``c_r_over_c_d: calibration``.
    n, seed : override the experiment's sampling.
    comparison_path : the compare stage's metrics JSON (the test-data ranges).
    model_form_path : the compare stage's per-type evidence (``model_form.json``).

    Returns
    -------
    str: a one-line summary.

    Raises
    ------
    InputError
        The experiment is malformed, or n < 1
        (:func:`pipeline.experiments.validation.check_case_count`); nothing is written.
    """
    experiment = load_experiment(experiment_path, calibration_path=calibration_path, comparison_path=comparison_path,
                                 model_form_path=model_form_path)
    experiment = experiment.with_sampling(n=n, seed=seed)
    experiment = check_case_count(experiment, "sampling.n" if n is None else "sampling.n (--n)")
    experiment = note_truncations(experiment)
    out = Path(out_dir)
    io.check_free_space(out, cases_file_bytes(experiment), f"cases.parquet of {experiment.n} cases")
    created = not out.exists()
    try:
        rows = write_cases(out / "cases.parquet", experiment)
        io.write_json(out / "experiment.json", experiment.to_dict())
    except BaseException:
        # A case outside the model's domain is found while writing: leave no trace.
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise
    calibration = experiment.calibration
    ratio = (f"; c_r_over_c_d {calibration['value']:g} from {calibration['source']}"
             if calibration.get("value") is not None else "")
    stages = "" if experiment.reefing is None else f"; {len(experiment.reefing.stages)} reefed stages"
    return (f"sample: {rows} cases of {experiment.name!r} ({experiment.method}, seed {experiment.seed}, "
            f"{len(experiment.dispersed)} dispersed inputs{ratio}{stages}; {model_form_line(experiment.model_form)}) "
            f"-> {out / 'cases.parquet'}")


def note_truncations(experiment: Experiment) -> Experiment:
    """The experiment with a note, also logged in one line, for each truncated normal
    whose truncation moves its mean by more than :data:`TRUNCATION_MEAN_SHIFT_SIGMA`
    sigma from the parent's mu (which is then not the mean of what is sampled)."""
    notes = list(experiment.notes)
    for path, value in experiment.inputs.items():
        if not isinstance(value, Distribution) or value.kind != "truncated_normal":
            continue
        shift = value.truncation_mean_shift()
        if abs(shift) > TRUNCATION_MEAN_SHIFT_SIGMA:
            p = value.params
            note = (f"{path}: the truncation to [{p['low']:g}, {p['high']:g}] moves the mean to {value.mean():.6g}, "
                    f"{shift:+.2f} sigma from mu {p['mu']:g} (more than {TRUNCATION_MEAN_SHIFT_SIGMA:g} sigma): mu is "
                    "the parent normal's location, not the mean sampled")
            logger.warning("%s: %s", experiment.source, note)
            notes.append(note)
    return dataclasses.replace(experiment, notes=tuple(notes))


def model_form_line(record: Mapping[str, Any]) -> str:
    """The model form of an experiment record in one line (scheme, type, what is held)."""
    if "scheme" not in record:
        return "no model form"
    if not record.get("design_load_available"):
        return f"model form {record['scheme']}: no factor, {record.get('design_load_reason')}"
    if record["scheme"] == "reconstruction":
        held = ", ".join(f"{k} {v:g}" for k, v in record["held"].items())
        replaced = record.get("held_inputs_replaced") or []
        return (f"model form reconstruction of {record['parachute_type']} (df {record['df']:g}); held {held}"
                + (f"; the experiment's dispersions of {', '.join(replaced)} not used (counted once)" if replaced
                   else ""))
    return (f"model form residual_factor of {record['parachute_type']}: "
            + ", ".join(f"{k} from {v['key']}" for k, v in record["factors"].items() if v.get("key")))
