"""The command line: ``tippe-bif run|render|validate STUDY.yaml``.

``run`` computes the study's data products and draws its figures (``--workers N``: N local processes, 1 =
in-process, default all cores; ``--scheduler ADDRESS``: an existing Dask cluster); ``render`` redraws the
figures from the stored products without computing (after a change of formats, dpi or figure code);
``validate`` checks the file.

Exit status: 0 success; 2 bad input (study file, parameters, unusable output folder, nothing stored to
render); 1 the computation failed or needs physics this version lacks; 130 interrupted.  Errors are one line
on stderr, without a traceback unless ``--debug`` is given.  Progress goes to stderr: one line per task with
its time (also written to run.log in the results folder), a progress bar with ETA while the work units run
on a terminal (plain lines every 10 % otherwise); the notes of the run (e.g. a law without equilibria) are
printed at the end.  ``--quiet`` silences everything but errors (run.log is still written).  ``-v`` logs the
library's INFO messages on stderr (work units scheduled, fast paths that fell back), ``-vv`` DEBUG as well (every
rejected continuation step, step-size change and stop reason).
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
    common.add_argument(
        "--verbose",
        "-v",
        action="count",
        default=0,
        help="log the library's progress on stderr (-v: INFO, -vv: DEBUG, e.g. every continuation step rejected)",
    )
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
    run.add_argument(
        "--workers",
        "-j",
        type=_positive_int,
        metavar="N",
        help="local processes for the work units (1 = in-process; default: the study's execution.workers, else all cores)",
    )
    run.add_argument(
        "--scheduler", metavar="ADDRESS", help="run the work units on an existing Dask cluster (e.g. tcp://host:8786)"
    )
    ren = sub.add_parser(
        "render",
        parents=[common],
        help="redraw the figures of a run from its stored products",
        description="Redraw <folder>/<name>/figures from the stored data products, with the study's output "
        "formats and dpi; nothing is recomputed.",
    )
    ren.add_argument("study", metavar="STUDY.yaml", help="the study file of the stored run")
    ren.add_argument("--out", metavar="DIR", help="output root folder of the run (as given to run --out)")
    ren.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    ren.add_argument(
        "--html",
        action="store_true",
        help="also write the interactive explorer <folder>/<name>/index.html (as output.formats: [..., html])",
    )
    val = sub.add_parser(
        "validate",
        parents=[common],
        help="check a study file without computing",
        description="Check a study file; print a summary of what it would compute.",
    )
    val.add_argument("study", metavar="STUDY.yaml", help="the study file")
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1; got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1; got {text!r}")
    return value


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
    """Task lines and a work-unit progress bar on stderr (a bar on a terminal, plain lines every 10 % otherwise)."""

    BAR = 28

    def __init__(self, stream):
        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.bar_shown = False
        self.tenth = -1

    def _end_bar(self) -> None:
        if self.bar_shown:
            self.stream.write("\n")
            self.bar_shown = False

    def __call__(self, ev) -> None:
        if ev.phase == "units":
            self._units(ev)
        elif ev.phase == "done":
            self._end_bar()
            width = len(str(ev.total))
            self.stream.write(f"[{ev.index:>{width}}/{ev.total}] {ev.label} done in {ev.seconds:.2f} s\n")
        elif ev.phase == "render" and ev.index == ev.total:
            self._end_bar()
            self.stream.write(f"drew {ev.total} figure{'s' if ev.total != 1 else ''}\n")
        self.stream.flush()

    def _units(self, ev) -> None:
        eta = "" if ev.eta is None else f"  ETA {_duration(ev.eta)}"
        if self.tty:
            filled = int(self.BAR * ev.index / max(ev.total, 1))
            bar = "#" * filled + "-" * (self.BAR - filled)
            label = ev.task if len(ev.task) <= 40 else ev.task[:39] + "…"
            self.stream.write(
                f"\r\x1b[Kwork units [{bar}] {ev.index}/{ev.total}  {_duration(ev.seconds)}{eta}  {label}"
            )
            self.bar_shown = True
            if ev.index == ev.total:
                self._end_bar()
            return
        tenth = int(10 * ev.index / max(ev.total, 1))
        if tenth != self.tenth:
            self.tenth = tenth
            self.stream.write(f"work units {ev.index}/{ev.total} ({_duration(ev.seconds)}{eta.replace('  ', ', ')})\n")


def _duration(seconds: float) -> str:
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(int(round(seconds)), 60)
    return f"{minutes} min {sec:02d} s" if minutes < 60 else f"{minutes // 60} h {minutes % 60:02d} min"


def _cmd_validate(args) -> int:
    from tippe_bif.study import load_study

    study = load_study(args.study)
    print(f"{args.study}: ok; {_summary(study)}")
    return EXIT_OK


def _print_notes(notes) -> None:
    """The run's notes, each text once with the tasks it came from (they repeat over models and lambdas)."""
    where: dict[str, list[str]] = {}
    for note in notes:
        label, sep, text = note.partition("): ")
        if sep:
            where.setdefault(text, []).append(label + ")")
        else:
            where.setdefault(note, [])
    if where:
        print(f"notes ({len(where)}):")
        for text, labels in where.items():
            origin = f" [{'; '.join(labels)}]" if labels else ""
            print(f"  - {text}{origin}")


def _cmd_run(args) -> int:
    from dataclasses import replace

    from tippe_bif.study import load_study, run_study
    from tippe_bif.study.runner import study_execution

    study = load_study(args.study)
    settings = study_execution(study)
    if args.workers is not None or args.scheduler is not None:
        settings = replace(  # (the study's retries stay)
            settings,
            workers=args.workers if args.workers is not None else settings.workers,
            scheduler=args.scheduler if args.scheduler is not None else (None if args.workers else settings.scheduler),
        )
    progress = None if args.quiet else _Progress(sys.stderr)
    result = run_study(study, out_dir=args.out, progress=progress, study_file=args.study, execution=settings)
    if not args.quiet:
        stored = f", {result.units_stored} from an interrupted run's cache" if result.units_stored else ""
        print(
            f"tippe-bif: wrote {os.fspath(result.out_dir)} ({len(result.timings)} tasks, "
            f"{len(result.files)} files) in {result.seconds:.1f} s"
            + (f"; work units on {result.executor}{stored}" if result.executor else "")
        )
        _print_notes(result.notes)
    return EXIT_OK


def _cmd_render(args) -> int:
    from tippe_bif.study import load_study, render_study

    study = load_study(args.study)
    result = render_study(study, out_dir=args.out, html=args.html, study_file=args.study)
    if not args.quiet:
        figures = [f for f in result.files if f.startswith("figures/")]
        print(f"tippe-bif: redrew {len(figures)} figure files in {os.fspath(result.out_dir)} in {result.seconds:.1f} s")
        if len(figures) < len(result.files):
            print(f"tippe-bif: wrote {os.fspath(result.out_dir / 'index.html')} (open it in a browser; works offline)")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
        return _main(args)
    except KeyboardInterrupt:  # during the imports, before _main's own handling
        print("tippe-bif: interrupted; existing results were left unchanged", file=sys.stderr)
        return EXIT_INTERRUPTED


class _SilentWhileInterrupted:
    """stderr that drops what is written between a Ctrl-C and the moment it is acted on: CasADi's integrators
    print their internals there ("rhs failed: KeyboardInterrupt", "the right-hand side routine failed") when
    the interrupt lands inside them; the user should see only the one-line "interrupted" message."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        from tippe_bif.interrupt import interrupt_pending

        return len(text) if interrupt_pending() else self._stream.write(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _main(args) -> int:
    stderr = sys.stderr
    sys.stderr = _SilentWhileInterrupted(stderr)
    try:
        return _run_command(args)
    finally:
        sys.stderr = stderr


def _run_command(args) -> int:
    from tippe_bif.interrupt import install as install_interrupt_handler

    install_interrupt_handler()  # Ctrl-C stops even where a library swallows KeyboardInterrupt
    from tippe_bif.logs import configure_cli_logging

    configure_cli_logging(getattr(args, "verbose", 0))
    from tippe_bif.model.parameters import ParameterError
    from tippe_bif.study import StudyError, TaskError

    debug = getattr(args, "debug", False)
    handler = {"run": _cmd_run, "render": _cmd_render, "validate": _cmd_validate}[args.command]
    try:
        return handler(args)
    except KeyboardInterrupt:
        from tippe_bif.interrupt import clear

        clear()  # acted on: stderr (`_SilentWhileInterrupted`) speaks again
        if debug:
            traceback.print_exc()
        print("tippe-bif: interrupted; existing results were left unchanged", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - every error becomes one line and an exit status
        if debug:
            traceback.print_exc()
        original = exc.original if isinstance(exc, TaskError) else exc
        if isinstance(original, StudyError):
            print(_one_line(str(original)), file=sys.stderr)
            return EXIT_BAD_INPUT
        if isinstance(original, ParameterError):
            where = f"{args.study}: " + (f"{exc.label}: " if isinstance(exc, TaskError) else "")
            print(_one_line(where + str(original)), file=sys.stderr)
            return EXIT_BAD_INPUT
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
