"""Where the chunks run: in this process on numba's threads (:class:`SharedChunks`: a
chunk per thread, and the blocks of the last chunks shared), or on dask.distributed (a
chunk per task, :func:`run_chunk`); and the progress a person sees.

Every case is integrated on its own (the kernel gives the same numbers for any thread
count or grouping of cases), so the parts are the same whatever the engine.
"""

from __future__ import annotations

import os
import queue
import socket
import sys
import threading
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.montecarlo.bands import BandGrids, BandPass, band_part, new_chunk_counts
from pipeline.montecarlo.histories import ChunkSummary, summarise_chunk
from pipeline.montecarlo.store import read_case_columns, write_chunk

#: How long [s] a client waits for a dask scheduler at a given address to answer before the
#: run is refused (a wrong address otherwise waits dask's own 30 s and ends in a traceback).
SCHEDULER_TIMEOUT_S = 10.0

#: A chunk's task: (cases path, output folder, index, start, stop, band grid settings,
#: the highest-load candidates it reports).
ChunkTask = tuple[str, str, int, int, int, dict[str, Any], int]
#: Cases of a chunk computed at a time: between two progress reports, and the blocks
#: that threads share (any size gives the same numbers: the band counts are integers).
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
    if numba_threads:
        import numba

        numba.set_num_threads(min(numba_threads, numba.config.NUMBA_NUM_THREADS))
    band_pass = start_chunk(cases_path, out_dir, start, stop, grids)
    counts = new_chunk_counts(band_pass.grids)
    for lo in range(0, band_pass.n_cases, PROGRESS_BLOCK):
        hi = min(lo + PROGRESS_BLOCK, band_pass.n_cases)
        band_pass.run(lo, hi, counts)
        if on_cases is not None:
            on_cases(hi - lo)
    return finish_chunk(out_dir, index, start, band_pass, [counts], n_highest)


def start_chunk(cases_path: str, out_dir: str, start: int, stop: int,
                grids: dict[str, Any]) -> BandPass:
    """The band pass of the cases [start, stop) (read from ``cases_path``) on the band
    grids of these settings, ready to run; refuses paths this process cannot see."""
    check_visible(cases_path, out_dir)
    return BandPass(read_case_columns(cases_path, np.arange(start, stop)), BandGrids(**grids))


def finish_chunk(out_dir: str, index: int, start: int, band_pass: BandPass,
                 counts: list[list[np.ndarray]], n_highest: int) -> ChunkSummary:
    """Write chunk ``index`` once every block of its band pass has run, its band counts
    those of each thread that ran some (:func:`new_chunk_counts`, summed: integer sums do
    not depend on who ran what); returns its summary."""
    merged = counts[0] if len(counts) == 1 else \
        [np.concatenate(blocks) for blocks in zip(*counts, strict=True)]
    results = band_pass.results()
    write_chunk(out_dir, index, results, band_part(band_pass.grids, merged, band_pass.n_cases))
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
    """Run the chunks in this process: on as many threads as numba has, each starting a
    chunk of its own while any is left (a chunk's reading, tables and writing then overlap
    another's kernel) and then taking blocks of the chunks still running, so that no
    thread waits for the last one (:class:`SharedChunks`); or one after another on all
    threads where numba's threading layer cannot serve several callers at once
    (workqueue). Returns the chunks' summaries by index.

    The parts are the same either way (each case is computed on its own; the band counts
    are integers). On Ctrl-C the chunks not started are dropped and the running ones
    finish before the interrupt goes on, so that every chunk counted as kept is whole.
    """
    import numba

    threads = numba.get_num_threads()
    summaries = {}
    if threads < 2 or not tasks or _threading_layer() not in ("omp", "tbb"):
        for args in tasks:
            summaries[args[2]] = run_chunk(*args, on_cases=progress.cases)
            progress.chunk(args[4] - args[3])
        return summaries
    shared = SharedChunks(tasks)
    workers = [threading.Thread(target=shared.work, name=f"chunks-{i}") for i in range(threads)]
    for worker in workers:
        worker.start()
    try:
        for _ in tasks:
            task, result = shared.finished.get()
            if isinstance(result, BaseException):
                raise result
            summaries[task[2]] = result
            progress.cases(task[4] - task[3])
            progress.chunk(task[4] - task[3])
    finally:
        shared.stop()  # on an error or Ctrl-C: no new chunk; the running ones finish
        for worker in workers:
            worker.join()
    return summaries


class SharedChunks:
    """The chunks of the local engine on several threads. A thread runs the blocks
    (:data:`PROGRESS_BLOCK` cases) of a chunk of its own, then starts the next chunk
    while any is left, else takes the next block of a chunk still running (waiting while
    one is being read), adding its band values to counts of its own for that chunk;
    whoever runs a chunk's last block writes it (:func:`finish_chunk`) and puts (task,
    summary), or (task, the exception), on ``finished``."""

    def __init__(self, tasks: list[ChunkTask]) -> None:
        self.pending = deque(tasks)
        self.running: list[_RunningChunk] = []
        self.starting = 0  # chunks being read, whose blocks are not yet to be had
        self.finished: queue.SimpleQueue = queue.SimpleQueue()
        self.changed = threading.Condition()

    def stop(self) -> None:
        """Start no further chunk (the running ones are finished)."""
        with self.changed:
            self.pending.clear()
            self.changed.notify_all()

    def work(self) -> None:
        """One thread's share, numba on one thread, until no chunk is left to start or help."""
        import numba

        numba.set_num_threads(1)
        while True:
            task, chunk, block = self._next()
            if task is None and chunk is None:
                return
            try:
                if task is not None:
                    chunk = self._start(task)
                    block = 0
                self._run_block(chunk, block)
            except BaseException as exc:  # to the caller's thread, which raises it
                self.stop()
                with self.changed:
                    if chunk in self.running:
                        self.running.remove(chunk)
                self.finished.put((task or chunk.task, exc))
                return

    def _next(self) -> tuple[ChunkTask | None, _RunningChunk | None, int]:
        # The thread's own chunk first, then a new one, then another thread's: one chunk
        # per thread while chunks are left, its counts its own.
        me = threading.get_ident()
        with self.changed:
            while True:
                open_chunks = [c for c in self.running if c.claimed < c.n_blocks]
                chunk = next((c for c in open_chunks if c.owner == me), None)
                if chunk is None and self.pending:
                    self.starting += 1
                    return self.pending.popleft(), None, 0
                chunk = chunk or next(iter(open_chunks), None)
                if chunk is not None:
                    return None, chunk, chunk.claim()
                if not self.starting:
                    return None, None, 0
                self.changed.wait()

    def _start(self, task: ChunkTask) -> _RunningChunk:
        cases_path, out_dir, _, start, stop, grids, _ = task
        try:
            chunk = _RunningChunk(task, start_chunk(cases_path, out_dir, start, stop, grids))
            with self.changed:
                chunk.claim()  # block 0, this thread's
                self.running.append(chunk)
        finally:
            with self.changed:
                self.starting -= 1
                self.changed.notify_all()
        return chunk

    def _run_block(self, chunk: _RunningChunk, block: int) -> None:
        me = threading.get_ident()
        counts = chunk.counts.get(me)
        if counts is None:
            counts = new_chunk_counts(chunk.band_pass.grids)
            with self.changed:
                chunk.counts[me] = counts
        lo = block * PROGRESS_BLOCK
        chunk.band_pass.run(lo, min(lo + PROGRESS_BLOCK, chunk.band_pass.n_cases), counts)
        with self.changed:
            chunk.done += 1
            last = chunk.done == chunk.n_blocks
            if last:
                self.running.remove(chunk)
        if last:
            _, out_dir, index, start, _, _, n_highest = chunk.task
            summary = finish_chunk(out_dir, index, start, chunk.band_pass,
                                   list(chunk.counts.values()), n_highest)
            self.finished.put((chunk.task, summary))


class _RunningChunk:
    """A chunk of :class:`SharedChunks` under way: its band pass, the thread that started
    it, its blocks claimed and done, and the band counts of each thread that ran some."""

    def __init__(self, task: ChunkTask, band_pass: BandPass) -> None:
        self.task, self.band_pass = task, band_pass
        self.owner = threading.get_ident()  # the thread that started it
        self.n_blocks = max(1, -(-band_pass.n_cases // PROGRESS_BLOCK))
        self.claimed = self.done = 0
        self.counts: dict[int, list[np.ndarray]] = {}

    def claim(self) -> int:
        """The next block to run (the caller holds the lock)."""
        self.claimed += 1
        return self.claimed - 1


def _threading_layer() -> str:
    """numba's threading layer ("omp", "tbb" or "workqueue"); "" before its first use."""
    import numba

    try:
        return numba.threading_layer()
    except ValueError:
        return ""


def connect_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S):
    """A dask client of the scheduler at ``address``; one line (InputError) naming the
    address when it does not answer within ``timeout_s`` [s]."""
    from dask.distributed import Client

    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(f"--scheduler {address}: no dask scheduler answered within {timeout_s:g} s "
                         f"({type(err).__name__}); start one (dask scheduler) or correct the address") from None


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
        client = connect_scheduler(scheduler)
    else:
        cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=":0")
        client = Client(cluster)
    summaries = {}
    futures: dict = {}
    try:
        futures = {client.submit(run_chunk, *args, numba_threads=1, pure=False,
                                 key=f"chunk-{args[2]:05d}"): args for args in tasks}
        for future in as_completed(futures):
            args = futures[future]
            summaries[args[2]] = future.result()
            progress.cases(args[4] - args[3])
            progress.chunk(args[4] - args[3])
    finally:
        # On Ctrl-C or an error, no queued chunk starts; running ones finish or, on a
        # LocalCluster, end with its workers (their writes are atomic: nothing half-written)
        client.cancel(list(futures))
        client.close()
        if cluster is not None:
            cluster.close()
    return summaries
