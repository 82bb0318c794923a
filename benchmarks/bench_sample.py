"""The sample stage on --n cases: wall time and peak memory of the process, and its parts.

Usage:  python benchmarks/bench_sample.py [--n 1000000] [--experiment experiments/default.yaml]
        [--out /tmp/bench_sample] [--repeats 3]

Runs ``python -m pipeline sample`` as its own process (under /usr/bin/time -v when
present) --repeats times, each after removing the previous output as ``dvc repro`` does
(renaming a file over an existing one of 250 MB costs an extra flush on ext4), and prints
the best wall time and the peak resident memory. Then times the same work part by part in
a fresh process: the start of the interpreter, the imports, reading the experiment, the
uniform design, the sampling (inverse CDFs and copula), the transforms (atmosphere,
conditions, the model's inputs, the flags), the conversion to Arrow and the Parquet
write, one after another on one thread so that the parts add up (the stage itself
computes blocks on threads and writes each while the next ones are computed). Timings from
different machines or runs are not comparable: compare within one run.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_montecarlo import ROOT, run  # noqa: E402  (a stage as a process under /usr/bin/time -v)

CALIBRATION = "metrics/calibration.json"
COMPARISON = "metrics/comparison.json"


def stage_run(experiment: str, out: Path, n: int) -> tuple[float, float | None]:
    """One ``python -m pipeline sample`` process, after removing its output; returns
    (wall [s], peak RSS [MB]) and prints them."""
    shutil.rmtree(out, ignore_errors=True)
    return run("sample", ["sample", "--experiment", experiment, "--out", str(out), "--n", str(n),
                          "--calibration", CALIBRATION, "--comparison", COMPARISON])


def interpreter_start() -> float:
    """Wall time [s] of ``python -c pass``: the part of every process that is not the stage's."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    return time.perf_counter() - start


def parts(experiment: str, out: Path, n: int) -> dict[str, float]:
    """Seconds of each part of the stage's work, timed one after another in this process
    (call it in a fresh one: the imports are timed here)."""
    clock = time.perf_counter
    start = clock()
    import pyarrow.parquet as pq

    from pipeline import io
    from pipeline.experiments.loading import load_experiment
    from pipeline.experiments.sampling import (
        case_units,
        complete_columns,
        sampled_columns,
        uniform_blocks,
    )
    from pipeline.experiments.validation import check_case_count

    spent = {"imports": clock() - start}
    start = clock()
    experiment_ = load_experiment(ROOT / experiment, calibration_path=ROOT / CALIBRATION,
                                  comparison_path=ROOT / COMPARISON).with_sampling(n=n)
    experiment_ = check_case_count(experiment_, "--n")
    spent["experiment"] = clock() - start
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
            writer = pq.ParquetWriter(out / "cases.parquet", schema, use_dictionary=io.dictionary_columns(schema))
        writer.write_table(table, row_group_size=len(u))
        spent["write"] += clock() - start
        first += len(u)
    start = clock()
    writer.close()
    spent["write"] += clock() - start
    return spent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--experiment", default="experiments/default.yaml")
    parser.add_argument("--out", default="/tmp/bench_sample")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--parts", action="store_true", help=argparse.SUPPRESS)  # the child process
    args = parser.parse_args()
    out = Path(args.out)
    if args.parts:
        for name, seconds in parts(args.experiment, out / "parts", args.n).items():
            print(f"{name} {seconds:.6f}")
        return

    runs = [stage_run(args.experiment, out / "stage", args.n) for _ in range(max(1, args.repeats))]
    wall, peak = min(runs, key=lambda r: r[0])
    print(f"sample of {args.n} cases of {args.experiment}: best of {len(runs)} runs")
    print(f"  process      {wall:6.2f} s wall   peak {peak or float('nan'):5.0f} MB   "
          f"(all: {', '.join(f'{w:.2f}' for w, _ in runs)} s)")
    child = subprocess.run([sys.executable, __file__, "--parts", "--n", str(args.n), "--experiment",
                            args.experiment, "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    if child.returncode:
        sys.stderr.write(child.stdout + child.stderr)
        raise SystemExit("the timing by part failed")
    spent = {"start": interpreter_start()}
    spent.update((name, float(value)) for name, value in (line.split() for line in child.stdout.splitlines()))
    print("  by part, one after another on one thread (a fresh process):")
    for name, seconds in spent.items():
        print(f"    {name:11s} {seconds:6.3f} s")
    print(f"    {'sum':11s} {sum(spent.values()):6.3f} s")
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
