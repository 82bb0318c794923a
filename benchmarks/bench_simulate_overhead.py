"""The simulate stage's time outside its compiled band pass.

Usage:  python benchmarks/bench_simulate_overhead.py --out DIR [--params params.yaml]
        [--threads N] [--engine local|dask] [--chunk-size N] [--repeats 1]
        [--root TREE ...]

DIR must hold a cases.parquet (stage ``sample``); DIR/results and DIR/bands are removed
before each run. Each run is ``python -m pipeline simulate`` in a process of its own
(start-up and imports included) whose ``pipeline.model.kernel.integrate_batch_bands``
records every call. Prints, per run:

- wall: the process's wall time [s]; the band pass's time summed over calls, and the
  time during which at least one call ran (busy); overhead = wall - busy (with one
  thread: wall minus the summed time). Loading the band pass's compiled code is not
  band-pass time (it is start-up, done before the call is timed);
- CPU: the process's CPU time [s], the calling threads' CPU time inside the band pass,
  and the rest (what the stage costs besides its kernel), which other load on a shared
  machine disturbs less than wall time. The band pass's CPU time is its caller's: exact
  when each call runs on one numba thread (``--threads 1``, or the local engine's chunks
  on 2+ threads, one chunk per thread).

``--threads`` sets NUMBA_NUM_THREADS of the run (1: the chunks run one after another in
the main thread). Only the local engine's calls are seen (dask workers are other
processes). Compare figures of one run only: ``--root`` names source trees of the
package (e.g. a checkout of an earlier commit, beside this one), run in turn in every
repeat, so that a change is measured against its base on the same machine at the same
time.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The child: wrap the band pass, run the stage, print the calls' intervals as JSON.
CHILD = """
import json, sys, threading, time
from pipeline.model import kernel
from pipeline.cli import main

calls, lock, compiled = [], threading.Lock(), kernel.integrate_batch_bands

def timed(*args):
    # Loading the compiled code (from numba's cache) is start-up, not the band pass: it
    # is done before the clock starts, for the argument types the call itself would use.
    compiled.compile(tuple(compiled.typeof_pyval(a) for a in args))
    start, cpu = time.perf_counter(), time.thread_time()
    try:
        return compiled(*args)
    finally:
        with lock:
            calls.append((start, time.perf_counter(), time.thread_time() - cpu))

kernel.integrate_batch_bands = timed
code = main(sys.argv[1:])
print("BAND_PASS_CALLS " + json.dumps(calls), file=sys.stderr)
raise SystemExit(code)
"""


def busy_seconds(intervals: list[tuple[float, float]]) -> float:
    """Length [s] of the union of time intervals."""
    total, end = 0.0, float("-inf")
    for lo, hi in sorted(intervals):
        if hi > end:
            total += hi - max(lo, end)
            end = hi
    return total


def run_once(out: Path, params: str, threads: int | None, engine: str,
             chunk_size: int | None, root: Path = ROOT) -> dict[str, float]:
    """One simulate run from scratch of the package in the source tree ``root``; its
    wall, band-pass and overhead times [s]."""
    for sub in ("results", "bands"):
        shutil.rmtree(out / sub, ignore_errors=True)
    env = dict(os.environ, PYTHONPATH=str(root))
    if threads:
        env["NUMBA_NUM_THREADS"] = str(threads)
    cmd = [sys.executable, "-c", CHILD, "simulate", "--out", str(out), "--params", params,
           "--engine", engine]
    if chunk_size:
        cmd += ["--chunk-size", str(chunk_size)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"simulate failed ({proc.returncode})")
    line = next(x for x in proc.stderr.splitlines() if x.startswith("BAND_PASS_CALLS "))
    calls = json.loads(line.split(" ", 1)[1])
    summed = sum(hi - lo for lo, hi, _ in calls)
    busy = busy_seconds([(lo, hi) for lo, hi, _ in calls])
    band_cpu = sum(c for _, _, c in calls)
    return {"wall": wall, "band_pass_sum": summed, "band_pass_busy": busy,
            "overhead": wall - busy, "calls": len(calls), "cpu": cpu, "band_pass_cpu": band_cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--engine", default="local", choices=("local", "dask"))
    parser.add_argument("--chunk-size", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--root", type=Path, action="append", default=None,
                        help="source tree of the package to run (repeatable) [this one]")
    args = parser.parse_args()
    if not (args.out / "cases.parquet").is_file():
        raise SystemExit(f"{args.out}/cases.parquet: not found (run the sample stage first)")
    roots = [root.resolve() for root in (args.root or [ROOT])]
    runs: dict[Path, list[dict[str, float]]] = {root: [] for root in roots}
    for _ in range(args.repeats):
        for root in roots:
            runs[root].append(run_once(args.out.absolute(), args.params, args.threads,
                                       args.engine, args.chunk_size, root))
    for root in roots:
        best = min(runs[root], key=lambda r: r["overhead"])
        print(f"{root}: threads {args.threads or 'default'}, engine {args.engine}, "
              f"{best['calls']} band-pass calls")
        for r in runs[root]:
            print(f"wall {r['wall']:6.2f} s  band pass summed {r['band_pass_sum']:6.2f} s, busy "
                  f"{r['band_pass_busy']:6.2f} s  overhead (wall - busy) {r['overhead']:6.2f} s | "
                  f"CPU {r['cpu']:6.2f} s, band pass's {r['band_pass_cpu']:6.2f} s, other "
                  f"{r['cpu'] - r['band_pass_cpu']:6.2f} s")


if __name__ == "__main__":
    main()
