"""The command line: ``tippe-bif run STUDY.yaml`` and ``tippe-bif validate STUDY.yaml``.

Exit status: 0 success; 2 bad input (study file, parameters, unusable output folder); 1 the
computation failed or needs physics this version lacks; 130 interrupted.  Errors are one line on
stderr, without a traceback unless ``--debug`` is given.  Progress (one line per model/lambda task)
goes to stderr when stderr is a terminal; ``--quiet`` silences everything but errors.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence

from tippe_bif import __version__

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    parser = argparse.ArgumentParser(
        prog="tippe-bif",
        description="Averaged dynamics and bifurcation diagrams of the tippe top, driven by a YAML study file.",
        epilog="Study file format: docs/study-format.md.  Exit status: 0 ok, 2 bad input, 1 computation failed.",
    )
    parser.add_argument("--version", action="version", version=f"tippe-bif {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    run = sub.add_parser(
        "run",
        parents=[common],
        help="run a study and write results/<name>/",
        description="Run a study; results go to <folder>/<name>/, replaced atomically at the end.",
    )
    run.add_argument("study", metavar="STUDY.yaml", help="the study file")
    run.add_argument(
        "--out", metavar="DIR", help="output root folder (overrides output.folder; results in DIR/<name>/)"
    )
    run.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    val = sub.add_parser(
        "validate",
        parents=[common],
        help="check a study file without computing",
        description="Check a study file; print a summary of what it would compute.",
    )
    val.add_argument("study", metavar="STUDY.yaml", help="the study file")
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _summary(study) -> str:
    parts = [f"{len(study.models)} model{'s' if len(study.models) != 1 else ''} ({', '.join(study.models)})"]
    if study.lambdas:
        parts.append(f"lambdas {', '.join(f'{x:g}' for x in study.lambdas)}")
    if study.lambda_range:
        lr = study.lambda_range
        parts.append(f"lambda_range [{lr.min:g}, {lr.max:g}] ({len(lr.values())} points)")
    outputs = ", ".join(study.enabled_outputs()) or "nothing"
    return f"study '{study.name}': {'; '.join(parts)}; computes {outputs}"


class _Progress:
    def __init__(self, stream):
        self.stream = stream

    def __call__(self, ev) -> None:
        if ev.phase == "start":
            self.stream.write(f"[{ev.index:>{len(str(ev.total))}}/{ev.total}] {ev.label} ...\n")
        else:
            self.stream.write(f"[{ev.index:>{len(str(ev.total))}}/{ev.total}] {ev.label} done in {ev.seconds:.2f} s\n")
        self.stream.flush()


def _cmd_validate(args) -> int:
    from tippe_bif.study import load_study

    study = load_study(args.study)
    print(f"{args.study}: ok; {_summary(study)}")
    return EXIT_OK


def _cmd_run(args) -> int:
    from tippe_bif.study import load_study, run_study

    study = load_study(args.study)
    progress = None
    if not args.quiet and sys.stderr.isatty():
        progress = _Progress(sys.stderr)
    result = run_study(study, out_dir=args.out, progress=progress, study_file=args.study)
    if not args.quiet:
        print(
            f"tippe-bif: wrote {os.fspath(result.out_dir)} ({len(result.timings)} tasks, "
            f"{len(result.files)} files) in {result.seconds:.1f} s"
        )
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from tippe_bif.interrupt import install as install_interrupt_handler

    install_interrupt_handler()  # Ctrl-C stops even where a library swallows KeyboardInterrupt
    from tippe_bif.model.parameters import ParameterError
    from tippe_bif.study import PhysicsUnavailable, StudyError, TaskError

    debug = getattr(args, "debug", False)
    handler = {"run": _cmd_run, "validate": _cmd_validate}[args.command]
    try:
        return handler(args)
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print("tippe-bif: interrupted; existing results were left unchanged", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - every error becomes one line and an exit status
        if debug:
            traceback.print_exc()
        original = exc.original if isinstance(exc, TaskError) else exc
        if isinstance(original, StudyError):
            print(_one_line(original), file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(original, ParameterError):
            where = f"{args.study}: " + (f"{exc.label}: " if isinstance(exc, TaskError) else "")
            print(_one_line(where + str(original)), file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(exc, PhysicsUnavailable):
            print(_one_line(f"tippe-bif: cannot run {args.study}: {exc}"), file=sys.stderr)
            return EXIT_FAILED
        if isinstance(exc, TaskError):
            hint = "" if debug else " (run with --debug for the traceback)"
            print(
                _one_line(f"tippe-bif: {args.study}: task failed: {exc}{hint}; existing results were left unchanged"),
                file=sys.stderr,
            )
            return EXIT_FAILED
        hint = "" if debug else " (run with --debug for the traceback)"
        print(_one_line(f"tippe-bif: internal error: {type(exc).__name__}: {exc}{hint}"), file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
