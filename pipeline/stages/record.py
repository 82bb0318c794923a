"""Stage ``record``: a Rerun recording of an output folder's load envelope (DIR/<name>.rrd)."""

from __future__ import annotations

import argparse


HELP = "a Rerun recording of the load envelope, histories and canopy shape (DIR/<name>.rrd)"
DESCRIPTION = HELP + """

Reads, from --out DIR: experiment.json, envelope.json, envelope.parquet and
histories.parquet (the first missing one stops the stage with exit code 2, nothing
written). Writes DIR/<name>.rrd (name: --name, default the experiment's name), atomically:
the force-history percentile bands over t*, time [s] and t / t_i; the sampled and
highest-load force and r_c histories; the highest-load case's cone-sphere canopy animated
along its history; a Markdown summary (design load, envelope); a default blueprint.
Open it with `rerun DIR/<name>.rrd`. The file differs from run to run (Rerun row ids carry
the time): nothing may depend on it. Then DIR/recording.json: the recording described by
its inputs (their SHA-256, the entities logged), the same at every run. DVC caches both,
so that a checkout brings the recording of the outputs beside it.
The results' plan must match DIR/cases.parquet (else: rerun simulate).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="output folder DIR")
    parser.add_argument("--verify", action="store_true",
                        help="hash every part of DIR/results/ and DIR/bands/ and DIR/histories.parquet "
                             "against its record first (size, footer, rows and case ids: always)")
    parser.add_argument("--name", default=None, help="file name without .rrd [the experiment's name]")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a stage's library only to run it.
    from pipeline.contracts.plan import check_results_match_cases
    from pipeline.recording import write_recording

    if args.verify:
        check_results_match_cases(args.out, verify=True)
    path = write_recording(args.out, name=args.name)
    print(f"record: {path}")
    return 0
