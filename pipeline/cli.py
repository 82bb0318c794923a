"""Command line: ``python -m pipeline STAGE ...``, one sub-command per DVC stage, and the
commands ``case`` (one opening in engineering units) and ``quick`` (a quick look).

Each stage module in :mod:`pipeline.stages` defines ``HELP`` (one line), ``DESCRIPTION``
(its inputs and outputs), ``add_arguments(parser)`` and ``run(args) -> int``; the stage
itself is a thin command over library functions.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pipeline.errors import INTERRUPTED_EXIT_CODE, InputError, OutputError

# (sub-command, module); the order is the order of the pipeline.
STAGES: list[tuple[str, str]] = [
    ("ingest", "pipeline.stages.ingest"),
    ("curves", "pipeline.stages.curves"),
    ("calibrate", "pipeline.stages.calibrate"),
    ("compare", "pipeline.stages.compare"),
    ("validate", "pipeline.stages.validate"),
    ("sample", "pipeline.stages.sample"),
    ("simulate", "pipeline.stages.simulate"),
    ("envelope", "pipeline.stages.envelope"),
    ("sobol", "pipeline.stages.sobol"),
    ("record", "pipeline.stages.record"),
    ("report", "pipeline.stages.report"),
    # commands outside dvc.yaml
    ("case", "pipeline.stages.case"),
    ("quick", "pipeline.stages.quick"),
]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The command line; with ``only``, just that stage's sub-command, so that running a
    stage imports that stage's module and nothing of the others (its DVC deps are its
    own import closure)."""
    parser = argparse.ArgumentParser(
        prog="python -m pipeline",
        description=(
            "Parachute opening-load analysis: the dynamic inflation model of J. Aircraft "
            "(1974), its comparison with the paper's Table 1 test data, and Monte Carlo "
            "load envelopes. Each sub-command is one stage of dvc.yaml."
        ),
    )
    sub = parser.add_subparsers(dest="stage", metavar="STAGE", required=True)
    for name, module_name in STAGES:
        if only is not None and name != only:
            continue
        module = importlib.import_module(module_name)
        stage_parser = sub.add_parser(
            name,
            help=module.HELP,
            description=getattr(module, "DESCRIPTION", module.HELP),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(stage_parser)
        stage_parser.set_defaults(run_stage=module.run)
    return parser


def requested_stage(argv: list[str]) -> str | None:
    """The stage named on the command line, if it names a known one."""
    names = {name for name, _ in STAGES}
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first in names else None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=requested_stage(argv))
    args = parser.parse_args(argv)
    try:
        return int(args.run_stage(args) or 0)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"error: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"error: file not found: {exc.filename or exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a read that the system refused (a vanished folder, an I/O error)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Every output is written atomically: an interrupted stage leaves nothing half-written.
        print(f"interrupted: {args.stage} stopped; nothing it had not finished was written", file=sys.stderr)
        return INTERRUPTED_EXIT_CODE
