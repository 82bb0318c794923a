"""The sample stage on --n cases: wall time and peak memory of the process, and its parts.

Usage:  python benchmarks/bench_sample.py [--n 1000000] [--experiment experiments/default.yaml]
        [--out /tmp/bench_sample] [--repeats 3]

Runs ``python -m pipeline sample`` as its own process (under /usr/bin/time -v when
present) --repeats times, each after removing the previous output as ``dvc repro`` does
(renaming a file over an existing one of 250 MB costs an extra flush on ext4), and prints
the best wall time and the peak resident memory (the files of earlier runs written back
first, untimed, before every timed run). Then, in a fresh process each: the start
of the interpreter (``python -c pass``); the third-party libraries that the stage cannot
do without (numpy, scipy.stats for its quasi-random designs, pyarrow.parquet, yaml): the
floor of its imports; the stage's own imports (its command line and library); and the
stage's work after them, ``run_sample`` as the stage runs it (blocks on threads, the file
written on another), best of --repeats. Last, the same work part by part in one fresh
process: reading the experiment, the uniform design, the sampling (inverse CDFs and
copula), the transforms (atmosphere, conditions, the model's inputs, the flags), the
conversion to Arrow and the Parquet write, one after another on one thread so that the
parts add up. Timings from different machines or runs are not comparable: compare within
one run.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_montecarlo import ROOT, run  # noqa: E402  (a stage as a process under /usr/bin/time -v)

CALIBRATION = "metrics/calibration.json"
COMPARISON = "metrics/comparison.json"
MODEL_FORM = "metrics/model_form.json"
#: What the stage imports that no change of its own can remove.
FLOOR_IMPORTS = "import numpy, pyarrow.parquet, yaml; from scipy.stats import qmc"
#: What the stage's run imports on first use (for the default experiment's Sobol' design).
FIRST_USE_IMPORTS = ("scipy.stats", "pyarrow.compute")


def settled() -> None:
    """Write back the files of earlier runs first: a run that writes while hundreds of MB
    are dirty waits for the disk, and its time would be the previous run's."""
    os.sync()


def stage_run(experiment: str, out: Path, n: int) -> tuple[float, float | None]:
    """One ``python -m pipeline sample`` process, after removing its output; returns
    (wall [s], peak RSS [MB]) and prints them."""
    shutil.rmtree(out, ignore_errors=True)
    settled()
    return run("sample", ["sample", "--experiment", experiment, "--out", str(out), "--n", str(n),
                          "--calibration", CALIBRATION, "--comparison", COMPARISON])


def process_seconds(code: str, repeats: int) -> float:
    """Best wall time [s] of ``python -c CODE`` in the repository, over ``repeats`` runs."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
        best = min(best, time.perf_counter() - start)
    return best


def stage_imports() -> float:
    """Seconds of the stage's imports in this (fresh) process: its command line, the
    library its ``run`` loads, and what that loads on first use (:data:`FIRST_USE_IMPORTS`)."""
    import importlib

    start = time.perf_counter()
    from pipeline.cli import build_parser

    build_parser(only="sample")
    from pipeline.stages import CALIBRATION_METRICS  # noqa: F401  (what the stage's run imports)
    from pipeline.experiments.sampling import run_sample  # noqa: F401

    for name in FIRST_USE_IMPORTS:
        importlib.import_module(name)
    return time.perf_counter() - start


def work(experiment: str, out: Path, n: int, repeats: int) -> float:
    """Best seconds of the stage's work after its imports: ``run_sample`` as the stage calls it."""
    from pipeline.experiments.sampling import run_sample

    best = float("inf")
    loaded = set(sys.modules)
    for _ in range(repeats):
        shutil.rmtree(out, ignore_errors=True)
        settled()
        start = time.perf_counter()
        run_sample(ROOT / experiment, out, ROOT / CALIBRATION, n=n, comparison_path=ROOT / COMPARISON,
                   model_form_path=ROOT / MODEL_FORM)
        best = min(best, time.perf_counter() - start)
    shutil.rmtree(out, ignore_errors=True)
    later = sorted(m for m in set(sys.modules) - loaded if "." not in m)
    if later:  # then the imports above missed some, and the work holds them
        print(f"the work imported {', '.join(later)}", file=sys.stderr)
    return best


def parts(experiment: str, out: Path, n: int) -> dict[str, float]:
    """Seconds of each part of the stage's work, timed one after another on one thread in
    this process (after :func:`stage_imports`)."""
    from pipeline import io
    from pipeline.experiments.loading import load_experiment
    from pipeline.experiments.sampling import case_units, complete_columns, sampled_columns, uniform_blocks
    from pipeline.experiments.validation import check_case_count

    clock = time.perf_counter
    settled()
    start = clock()
    experiment_ = load_experiment(ROOT / experiment, calibration_path=ROOT / CALIBRATION,
                                  comparison_path=ROOT / COMPARISON, model_form_path=ROOT / MODEL_FORM
                                  ).with_sampling(n=n)
    experiment_ = check_case_count(experiment_, "--n")
    spent = {"experiment": clock() - start}
    for name in ("uniforms", "sampling", "transforms", "arrow", "write"):
        spent[name] = 0.0
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    writer = None
    first = 0
    blocks = uniform_blocks(experiment_.method, experiment_.n, len(experiment_.dispersed), experiment_.seed)
    while True:
        start = clock()
        u = next(blocks, None)
        spent["uniforms"] += clock() - start
        if u is None:
            break
        start = clock()
        columns = sampled_columns(experiment_, u, first)
        spent["sampling"] += clock() - start
        start = clock()
        columns = complete_columns(experiment_, columns)
        spent["transforms"] += clock() - start
        start = clock()
        table = io.arrow_table(columns)
        spent["arrow"] += clock() - start
        start = clock()
        if writer is None:
            schema = io.schema_with_units(table.schema, case_units(table.column_names))
            writer = io.ParquetBlockWriter(out / "cases.parquet", schema, dictionary=io.one_value_columns(table))
        writer.write(table, row_group_size=len(u))
        writer.flush()
        spent["write"] += clock() - start
        first += len(u)
    start = clock()
    writer.close()
    spent["write"] += clock() - start
    shutil.rmtree(out, ignore_errors=True)
    return spent


def child(args: argparse.Namespace) -> None:
    """The timings of a fresh process, one ``name seconds`` a line."""
    out = Path(args.out)
    timings = {"imports": stage_imports()}
    if args.child == "work":
        timings["work"] = work(args.experiment, out / "work", args.n, args.repeats)
    else:
        timings.update(parts(args.experiment, out / "parts", args.n))
    for name, seconds in timings.items():
        print(f"{name} {seconds:.6f}")


def timed_child(args: argparse.Namespace, kind: str) -> dict[str, float]:
    proc = subprocess.run([sys.executable, __file__, "--child", kind, "--n", str(args.n), "--experiment",
                           args.experiment, "--out", args.out, "--repeats", str(args.repeats)],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"the timing of the {kind} failed")
    sys.stderr.writelines(line for line in proc.stderr.splitlines(keepends=True) if "imported" in line)
    return {name: float(value) for name, value in (line.split() for line in proc.stdout.splitlines())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--experiment", default="experiments/default.yaml")
    parser.add_argument("--out", default="/tmp/bench_sample")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--child", choices=("work", "parts"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return

    out = Path(args.out)
    repeats = max(1, args.repeats)
    runs = [stage_run(args.experiment, out / "stage", args.n) for _ in range(repeats)]
    wall, peak = min(runs, key=lambda r: r[0])
    start = process_seconds("pass", repeats)
    floor = process_seconds(FLOOR_IMPORTS, repeats) - start
    timed = timed_child(args, "work")
    by_part = timed_child(args, "parts")
    print(f"sample of {args.n} cases of {args.experiment}: best of {len(runs)} runs")
    print(f"  process      {wall:6.3f} s wall   peak {peak or float('nan'):5.0f} MB   "
          f"(all: {', '.join(f'{w:.2f}' for w, _ in runs)} s)")
    print(f"    start      {start:6.3f} s   (python -c pass)")
    print(f"    imports    {timed['imports']:6.3f} s   (the stage's; of which numpy, scipy.stats, "
          f"pyarrow.parquet, yaml alone: {floor:.3f} s)")
    print(f"    work       {timed['work']:6.3f} s   (run_sample after the imports: threads, the write overlapped)")
    print("  the work by part, one after another on one thread (a fresh process):")
    for name, seconds in by_part.items():
        if name != "imports":
            print(f"    {name:11s} {seconds:6.3f} s")
    print(f"    {'sum':11s} {sum(s for n, s in by_part.items() if n != 'imports'):6.3f} s")
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
