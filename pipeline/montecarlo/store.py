"""The files of a simulation: the cases it reads, the parts it writes, its plan and how a
run resumes.

Layout of an output folder DIR::

    DIR/cases.parquet              the cases (stage ``sample``); case_id is the row number
    DIR/results/part-NNNNN.parquet one file per chunk: case_id, status, the model's results
                                   and their dimensional forms
    DIR/results/_plan.json         what the parts were computed from
    DIR/results/_manifest.json     written last: the plan, the parts, the status counts
    DIR/bands/part-NNNNN.npz       per chunk: the force-history histograms
                                   (:mod:`pipeline.montecarlo.bands`)

    DIR/results/_part-NNNNN.json  per chunk, written after its two parts: their records
                                   (size, CRC-32, rows, case ids: :mod:`pipeline.contracts.parts`)

Resumption: a chunk is written bands first, then results, then its record, each by an
atomic rename; a chunk counts as done when its record is there and both parts agree with
it (cheap checks for the parts a complete manifest listed, the full hash for the others,
or for all with ``verify``), so a run killed at any point and started again recomputes
only the unfinished chunks, and a damaged part (a failed copy, a full disk) is computed
again, with one line that says so. ``_plan.json`` records the cases file's
content hash (:mod:`pipeline.contracts.plan`), the chunk plan, the band settings and the
digest of the code that computes the parts (``code``); a different plan, the code's
included, clears the folder first. Nothing in the folder varies from run to run: the
same cases and settings give byte-identical files.
"""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import io
from pipeline.contracts.parts import (
    check_npz_file,
    check_parquet_file,
    npz_record,
    parquet_record,
    read_record,
)
from pipeline.contracts.plan import check_results_match_cases
from pipeline.errors import InputError, require_upstream
from pipeline.model.inputs import (
    MODEL_INPUTS,
    NUMERICS_INPUTS,
    REEFED_RESULT_COLUMNS,
    REEFING_INPUTS,
    RESULT_COLUMNS,
)
from pipeline.model.labels import Labels
from pipeline.physics.dimensional import DIMENSIONAL_INPUTS, DIMENSIONAL_RESULTS, REEFED_DIMENSIONAL_RESULTS
from pipeline.physics.load_factors import LOAD_FACTOR_INPUTS, LOAD_FACTOR_RESULTS
from pipeline.physics.model_form import MODEL_FORM_INPUTS, MODEL_FORM_RESULTS

if TYPE_CHECKING:  # the readers of results into DataFrames import it: simulate does not
    import pandas as pd

#: Columns of a results part, with units.
RESULT_UNITS = {"case_id": "1", "status": "", "status_reason": "", **RESULT_COLUMNS, **DIMENSIONAL_RESULTS, **MODEL_FORM_RESULTS,
                **LOAD_FACTOR_RESULTS}
#: A reefed experiment's stage columns of a results part, with units: the kernel's and their
#: dimensional forms. Written (with their units) only where a part has them, so that an
#: unreefed experiment's parts are what they were.
REEFED_RESULT_UNITS = {**REEFED_RESULT_COLUMNS, **REEFED_DIMENSIONAL_RESULTS}


def result_units(columns: Iterable[str]) -> dict[str, str]:
    """The units of a results part of these columns: :data:`RESULT_UNITS`, and those of
    :data:`REEFED_RESULT_UNITS` that it has."""
    present = set(columns)
    return {**RESULT_UNITS, **{k: v for k, v in REEFED_RESULT_UNITS.items() if k in present}}


# ---------------------------------------------------------------------------------------
# Reading cases
# ---------------------------------------------------------------------------------------
def case_count(cases_path: str | os.PathLike) -> int:
    """Number of rows of the cases file."""
    return pq.ParquetFile(cases_path).metadata.num_rows


def check_cases_file(cases_path: str | os.PathLike) -> int:
    """Number of cases; refuses a damaged file (its footer, case ids: one line saying to
    rerun sample) or one without the columns the simulation needs."""
    path = require_upstream(cases_path, "sample", "the simulation")
    check_parquet_file(path, first_case=0, mend="rerun sample")
    io.parquet_column_names(path, ["case_id", "k_t", "k_p"])
    return case_count(path)


def read_case_columns(cases_path: str | os.PathLike, rows: np.ndarray) -> dict[str, np.ndarray]:
    """The given rows of the cases file (case_id is the row number), in the given order,
    as one array per column: only the columns the model and the dimensional results
    need, from only the row groups that hold them (a range of rows is sliced from them,
    not copied). Missing dimensional columns are NaN; a reefed experiment's stage inputs
    (:data:`pipeline.model.inputs.REEFING_INPUTS`) are read where the file has them."""
    rows = np.asarray(rows, dtype=np.int64)
    # A range of rows (a chunk) is mapped, not read: its row groups are decoded from the
    # page cache without a copy. Scattered rows (the kept histories) are read: a mapping
    # keeps every group it touched resident until it is closed, the whole file for
    # cases spread over it.
    in_range = rows.size > 0 and bool(np.all(np.diff(rows) == 1))
    pf = pq.ParquetFile(cases_path, memory_map=in_range)
    present = set(pf.schema_arrow.names)
    wanted = [c for c in ["case_id", *MODEL_INPUTS, *NUMERICS_INPUTS, *REEFING_INPUTS, *DIMENSIONAL_INPUTS,
                          *MODEL_FORM_INPUTS, *LOAD_FACTOR_INPUTS] if c in present]
    pieces, order, offset = [], [], 0
    for group in range(pf.num_row_groups):
        size = pf.metadata.row_group(group).num_rows
        inside = np.flatnonzero((rows >= offset) & (rows < offset + size))
        if inside.size:
            table = _row_group(cases_path, pf, group, wanted)
            local = rows[inside] - offset
            if in_range:
                pieces.append(table.slice(int(local[0]), int(local.size)))
            else:
                pieces.append(table.take(io.arrow_array(local)))
            order.append(inside)
        offset += size
    if not pieces:
        columns = {c: np.empty(0, dtype=np.int64 if c == "case_id" else float) for c in wanted}
        return _with_dimensions(columns, 0)
    table = pa.concat_tables(pieces)
    columns = {c: io.column_values(table.column(c)) for c in wanted}
    position = np.empty(rows.size, dtype=np.int64)
    position[np.concatenate(order)] = np.arange(rows.size)
    if np.any(position != np.arange(rows.size)):  # ascending rows (a range) keep their order
        columns = {c: values[position] for c, values in columns.items()}
    if not np.array_equal(columns["case_id"], rows):
        raise InputError(f"{cases_path}: case_id is not the row number")
    return _with_dimensions(columns, rows.size)


#: The row group read last, by (file, size, modification time, group, columns): chunks
#: are smaller than a row group and run in order, so each group is decoded once.
_LAST_ROW_GROUP: dict[tuple, pa.Table] = {}


def _row_group(cases_path: str | os.PathLike, pf: pq.ParquetFile, group: int,
               columns: list[str]) -> pa.Table:
    stat = os.stat(cases_path)
    key = (os.path.abspath(cases_path), stat.st_size, stat.st_mtime_ns, group, tuple(columns))
    table = _LAST_ROW_GROUP.get(key)
    if table is None:
        _LAST_ROW_GROUP.clear()  # first: its memory is then reused for the next group
        # One thread: the other cores run the kernel on other chunks meanwhile.
        table = pf.read_row_group(group, columns=columns, use_threads=False)
        _LAST_ROW_GROUP[key] = table
    return table


def _with_dimensions(columns: dict[str, np.ndarray], n_rows: int) -> dict[str, np.ndarray]:
    # A dimensionless experiment has no R_p, V0, q0, S_p: its dimensional results are NaN.
    for name in DIMENSIONAL_INPUTS:
        if name not in columns:
            columns[name] = np.full(n_rows, np.nan)
    return columns


# ---------------------------------------------------------------------------------------
# Writing chunks; the plan and resumption
# ---------------------------------------------------------------------------------------
def plan_chunks(n_cases: int, chunk_size: int) -> list[tuple[int, int, int]]:
    """(index, start, stop) of every chunk."""
    if chunk_size < 1:
        raise InputError(f"chunk size: expected a positive integer, got {chunk_size}")
    return [(i, lo, min(lo + chunk_size, n_cases))
            for i, lo in enumerate(range(0, n_cases, chunk_size))]


def part_name(index: int) -> str:
    """File name of chunk ``index``'s results part."""
    return f"part-{index:05d}.parquet"


def band_part_name(index: int) -> str:
    """File name of chunk ``index``'s bands part."""
    return f"part-{index:05d}.npz"


def chunk_record_name(index: int) -> str:
    """File name (in results/) of chunk ``index``'s record, written after its parts; the
    leading underscore keeps it out of the Parquet dataset of results/."""
    return f"_part-{index:05d}.json"


def write_chunk(out_dir: str | os.PathLike, index: int, results: Mapping[str, np.ndarray],
                band_part: Mapping[str, np.ndarray]) -> None:
    """Write chunk ``index``: its bands part, then its results (one array per column,
    :func:`results_table`), then its record (:func:`chunk_record_name`), each atomically
    (the order that resumption relies on)."""
    out = Path(out_dir)
    bands_path, results_path = out / "bands" / band_part_name(index), out / "results" / part_name(index)
    with io.atomic_path(bands_path) as tmp:
        write_npz(tmp, band_part)
    io.write_parquet(results_path, results_table(results), units=result_units(results))
    io.write_json(out / "results" / chunk_record_name(index),
                  {"index": index, "results": parquet_record(results_path),
                   "bands": npz_record(bands_path)})


def results_table(columns: Mapping[str, np.ndarray | Labels]) -> pa.Table:
    """The Arrow table of results columns, as pandas would convert them: text (object
    arrays, or :class:`pipeline.model.labels.Labels`) as large strings, NaN as null."""
    return pa.Table.from_arrays([_arrow_column(values) for values in columns.values()],
                                names=list(columns))


def _arrow_column(values: np.ndarray | Labels) -> pa.Array:
    if isinstance(values, Labels):  # the names taken by code: no Python string per row
        return io.text_array(values.names, values.codes)
    return io.arrow_array(values, nan_as_null=True)


#: Time stamp of every member of a bands part: the zip format stores one, np.savez the
#: time of writing, which would make identical parts differ.
_NPZ_TIME = (1980, 1, 1, 0, 0, 0)


def write_npz(path: str | os.PathLike, arrays: Mapping[str, np.ndarray]) -> None:
    """Write named arrays as an uncompressed ``.npz`` (read by ``np.load``) whose bytes
    depend on the arrays only."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED, allowZip64=True) as archive:
        for name, value in arrays.items():
            member = zipfile.ZipInfo(f"{name}.npy", date_time=_NPZ_TIME)
            with archive.open(member, "w", force_zip64=True) as handle:
                np.lib.format.write_array(handle, np.asanyarray(value), allow_pickle=False)


def prepare(out: Path, plan: dict[str, Any]) -> dict[int, dict[str, Any]]:
    """Keep finished parts computed from the same plan; clear anything else, the
    temporaries of writes that a kill interrupted included. Removes the manifest, which
    only the end of a run writes.

    Returns the chunk records that a complete manifest of the same plan listed (their
    parts were checked in full when it was written), by chunk index.
    """
    plan_path = out / "results" / "_plan.json"
    existing = None
    if plan_path.exists():
        try:
            existing = json.loads(plan_path.read_text())
        except ValueError:
            existing = None
    listed: dict[int, dict[str, Any]] = {}
    if existing != json.loads(json.dumps(plan)):
        for sub in ("results", "bands"):
            folder = out / sub
            if folder.exists():
                for item in folder.iterdir():
                    if item.is_dir() and not item.is_symlink():
                        shutil.rmtree(item)
                    else:
                        item.unlink(missing_ok=True)
        io.write_json(plan_path, plan)
    else:
        listed = _listed_records(out / "results" / "_manifest.json", plan)
    for sub in ("results", "bands"):
        io.remove_staging_leftovers(out / sub)
    (out / "results" / "_manifest.json").unlink(missing_ok=True)
    return listed


def _listed_records(manifest_path: Path, plan: dict[str, Any]) -> dict[int, dict[str, Any]]:
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(manifest, dict) or manifest.get("complete") is not True or \
            manifest.get("plan") != json.loads(json.dumps(plan)):
        return {}
    return {r["index"]: r for r in manifest.get("records", []) if isinstance(r, dict) and "index" in r}


def done_chunks(out: Path, chunks: list[tuple[int, int, int]] | None = None,
                listed: Mapping[int, Mapping[str, Any]] | None = None, verify: bool = False,
                log: Callable[[str], None] | None = None) -> set[int]:
    """Indices of the chunks whose record is there and whose two parts agree with it.

    Parameters
    ----------
    out : the output folder.
    chunks : the plan's (index, start, stop); None takes each record's own rows (a quick
        count, as after Ctrl-C).
    listed : the records a complete manifest listed (:func:`prepare`): their parts get the
        cheap checks (size, footer, rows, case ids); the others, and all with ``verify``,
        the full hash besides.
    log : where a damaged chunk is said, in one line, before it is computed again (its
        record is removed).
    """
    listed = listed or {}
    if chunks is None:
        return {int(p.stem.split("-")[1]) for p in (out / "results").glob("_part-*.json")}
    done = set()
    for index, start, stop in chunks:
        record_path = out / "results" / chunk_record_name(index)
        record = read_record(record_path)
        if record is None:
            continue
        full = verify or listed.get(index) != record
        try:
            check_parquet_file(out / "results" / part_name(index), record.get("results"), start,
                               stop - start, verify=full, mend="computing it again")
            check_npz_file(out / "bands" / band_part_name(index), record.get("bands") or {},
                           stop - start, verify=full, mend="computing it again")
        except (InputError, AttributeError) as exc:
            if log is not None:
                log(f"simulate: chunk {index}: {exc}")
            record_path.unlink(missing_ok=True)
            continue
        done.add(index)
    return done


def chunk_records(out: Path, chunks: list[tuple[int, int, int]]) -> list[dict[str, Any]]:
    """The records of every chunk, in order, each checked (cheaply) against the plan:
    a part another run rewrote with other settings in the meantime is refused."""
    records = []
    for index, start, stop in chunks:
        record = read_record(out / "results" / chunk_record_name(index))
        if record is None:
            raise InputError(f"{out / 'results' / chunk_record_name(index)}: missing at the end of "
                             "the run: another simulate run is clearing this folder (rerun simulate "
                             "when it has ended)")
        check_parquet_file(out / "results" / part_name(index), record.get("results"), start,
                           stop - start)
        records.append(record)
    return records


def read_plan(out: Path) -> dict[str, Any] | None:
    """The plan in ``results/_plan.json``, or None where it is missing or unreadable."""
    return read_record(out / "results" / "_plan.json")


def write_manifest(out: Path, manifest: dict[str, Any]) -> None:
    """Mark the simulation complete."""
    io.write_json(out / "results" / "_manifest.json", manifest)


# ---------------------------------------------------------------------------------------
# Reading results
# ---------------------------------------------------------------------------------------
def iter_results(results_dir: str | os.PathLike, columns: list[str] | None = None) -> Iterator[pd.DataFrame]:
    """The results parts in case order, one DataFrame per part."""
    for part in sorted(Path(results_dir).glob("part-*.parquet")):
        yield pq.read_table(part, columns=columns).to_pandas()


def result_columns_present(out_dir: str | os.PathLike, wanted: Iterable[str]) -> list[str]:
    """Those of ``wanted`` that the results parts of DIR have, in the order given (from
    the first part's schema; every part has the same)."""
    parts = sorted((Path(out_dir) / "results").glob("part-*.parquet"))
    names = set(pq.ParquetFile(parts[0]).schema_arrow.names) if parts else set()
    return [c for c in wanted if c in names]


def read_results(out_dir: str | os.PathLike, columns: Iterable[str] | None = None) -> pd.DataFrame:
    """All results of a finished simulation; refuses an unfinished one, or one computed
    from other cases than the ``cases.parquet`` beside it
    (:func:`pipeline.contracts.plan.check_results_match_cases`)."""
    import pandas as pd

    out = Path(out_dir)
    check_results_match_cases(out)
    parts = sorted((out / "results").glob("part-*.parquet"))
    if not parts:
        return pd.DataFrame()
    wanted = list(columns) if columns else None
    # one table, converted once: no copy of the parts' frames into a concatenation
    return pa.concat_tables([pq.read_table(p, columns=wanted) for p in parts]).to_pandas()
