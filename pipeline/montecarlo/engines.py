"""Where the chunks run: in this process on numba's threads, or on dask.distributed; the
one unit of work they run, :func:`run_chunk`; and the progress a person sees.

Every case is integrated on its own (the kernel gives the same numbers for any thread
count or grouping of cases), so the parts are the same whatever the engine.
"""

from __future__ import annotations

import os
import socket
import sys
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.montecarlo.bands import (
    BandGrids,
    band_part,
    new_chunk_counts,
    simulate_columns_with_bands,
)
from pipeline.montecarlo.histories import ChunkSummary, summarise_chunk
from pipeline.montecarlo.store import read_case_columns, write_chunk

#: A chunk's task: (cases path, output folder, index, start, stop, band grid settings,
#: the highest-load candidates it reports).
ChunkTask = tuple[str, str, int, int, int, dict[str, Any], int]
#: Cases of a chunk computed between two progress reports (any size gives the same
#: numbers: the band counts are integers).
PROGRESS_BLOCK = 8192


def check_visible(cases_path: str, out_dir: str) -> None:
    """Refuse paths this process cannot see (a dask worker on another machine or folder)."""
    if not Path(cases_path).is_file() or not Path(out_dir).is_dir():
        raise InputError(
            f"{cases_path}: not visible from the process running the chunk "
            f"(host {socket.gethostname()}, folder {os.getcwd()}): dask workers need the "
            "output folder at the same absolute path (a shared file system)")


def run_chunk(cases_path: str, out_dir: str, index: int, start: int, stop: int,
              grids: dict[str, Any], n_highest: int = 0, numba_threads: int | None = None,
              on_cases: Callable[[int], None] | None = None) -> ChunkSummary:
    """Compute chunk ``index`` (cases [start, stop)) and write its parts atomically.

    Everything it needs is read from ``cases_path`` (absolute), so that a remote worker
    receives an index range, not arrays. ``numba_threads`` sets the worker's thread count
    (dask runs one single-threaded worker per core). The cases run in blocks of
    :data:`PROGRESS_BLOCK`, ``on_cases(n)`` called after each. Returns what the end of
    the run needs of the chunk (:class:`pipeline.montecarlo.histories.ChunkSummary`, with
    its ``n_highest`` highest-load cases), so that it does not read the parts again.
    """
    check_visible(cases_path, out_dir)
    if numba_threads:
        import numba

        numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
    cases = read_case_columns(cases_path, np.arange(start, stop))
    grid_settings = BandGrids(**grids)
    counts = new_chunk_counts(grid_settings)
    results = simulate_columns_with_bands(cases, grid_settings, counts, PROGRESS_BLOCK, on_cases)
    write_chunk(out_dir, index, results, band_part(grid_settings, counts, stop - start))
    status = results["status"]
    return summarise_chunk(start, status.counts(), status.equals("inflated"),
                           results["peak_force_N"], results["fx_max"], n_highest)


class Progress:
    """On a terminal, a tqdm bar counting cases (cases per second, time left); otherwise
    plain log lines about every 10 % of the chunks."""

    def __init__(self, n_cases: int, cases_done: int, n_chunks: int, chunks_done: int,
                 label: str) -> None:
        self.total, self.count, self.label = n_chunks, chunks_done, label
        self.bar = None
        self.next_log = 0.0
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=n_cases, initial=cases_done, desc=label, unit=" cases",
                            mininterval=0.5, smoothing=0.05)

    def cases(self, n: int) -> None:
        """``n`` more cases done."""
        if self.bar is not None:
            self.bar.update(n)

    def chunk(self, cases: int) -> None:
        """One more chunk done, of ``cases`` cases."""
        self.count += 1
        if self.bar is None and (self.count / max(self.total, 1) >= self.next_log
                                 or self.count == self.total):
            print(f"{self.label}: {self.count}/{self.total} chunks ({cases} cases in the last)",
                  flush=True)
            self.next_log = self.count / max(self.total, 1) + 0.1

    def close(self) -> None:
        """End the bar (leaves it on the terminal)."""
        if self.bar is not None:
            self.bar.close()


def run_local(tasks: list[ChunkTask], progress: Progress) -> dict[int, ChunkSummary]:
    """Run the chunks in this process: as many at a time as numba has threads, each on
    one thread (a chunk's reading, tables and writing then overlap another's kernel, and
    no kernel waits for an unevenly loaded thread), or one after another on all threads
    where numba's threading layer cannot serve several callers at once (workqueue).
    Returns the chunks' summaries by index.

    The parts are the same either way (each chunk is computed on its own). On Ctrl-C the
    chunks not started are dropped and the running ones finish before the interrupt goes
    on, so that every chunk counted as kept is whole.
    """
    import numba

    threads = numba.get_num_threads()
    summaries = {}
    if threads < 2 or len(tasks) < 2 or _threading_layer() not in ("omp", "tbb"):
        for args in tasks:
            summaries[args[2]] = run_chunk(*args, on_cases=progress.cases)
            progress.chunk(args[4] - args[3])
        return summaries
    with ThreadPoolExecutor(max_workers=threads) as pool:
        futures = {pool.submit(run_chunk, *args, numba_threads=1): args for args in tasks}
        try:
            for future in as_completed(futures):
                args = futures[future]
                summaries[args[2]] = future.result()
                progress.cases(args[4] - args[3])
                progress.chunk(args[4] - args[3])
        except BaseException:
            for future in futures:
                future.cancel()
            raise  # leaving the pool waits for the chunks already running
    return summaries


def _threading_layer() -> str:
    """numba's threading layer ("omp", "tbb" or "workqueue"); "" before its first use."""
    import numba

    try:
        return numba.threading_layer()
    except ValueError:
        return ""


def run_dask(tasks: list[ChunkTask], progress: Progress, scheduler: str | None = None,
             n_workers: int | None = None) -> dict[int, ChunkSummary]:
    """Run the chunks on dask.distributed: a LocalCluster, or the scheduler at an address;
    progress is reported per finished chunk. Returns the chunks' summaries by index.

    Workers need the package installed and the output folder on a shared file system at
    the same absolute path; they receive (paths, index range, grid settings), never arrays.
    """
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=":0")
        client = Client(cluster)
    summaries = {}
    try:
        futures = {client.submit(run_chunk, *args, numba_threads=1, pure=False,
                                 key=f"chunk-{args[2]:05d}"): args for args in tasks}
        for future in as_completed(futures):
            args = futures[future]
            summaries[args[2]] = future.result()
            progress.cases(args[4] - args[3])
            progress.chunk(args[4] - args[3])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return summaries
