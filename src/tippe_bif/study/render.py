"""Figures from stored products: the render stage of `run_study` and the whole of ``tippe-bif render``.

The figure list of a run is ``products/figures.json``: ``[{"stem", "renderer", "args"}, ...]`` in the order the
tasks declared them.  `render_figures` draws each with its renderer (`tippe_bif.plots.renderer`) from the files
under ``products/`` and saves ``figures/<stem>.<fmt>`` for every format of ``study.output`` (formats, dpi).
Nothing here calls the physics.

`render_study` redraws the figures of an existing results folder <root>/<name>/ (after a change of formats,
dpi or figure code): it checks that the stored run was computed from the same study (every section but
``output``, ``execution`` and ``description``), renders into a temporary folder and swaps it in for
``figures/``, then updates run.json's file list and output section.  A failure leaves the folder unchanged.

The format ``html`` of ``output.formats`` (or ``render_study(..., html=True)``, ``tippe-bif render --html``) is not
a figure format: it writes the explorer page ``index.html`` of the run (`tippe_bif.explorer`), from the same
stored products.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from tippe_bif.atomic import fsync_dir
from tippe_bif.plots.figure_files import figure_bytes
from tippe_bif.study.io import (
    TIMINGS_FILE,
    split_run_record,
    write_bytes_atomic,
    write_json_atomic,
    write_text_atomic,
)
from tippe_bif.study.loader import OutputFolderError, StudyError
from tippe_bif.study.schema import PAGE_FORMAT, Study

FIGURE_LIST = "products/figures.json"
INDEX = "index.html"  # the explorer page (tippe_bif.explorer.INDEX)
PRESENTATION_SECTIONS = ("output", "execution", "description")


@dataclass(frozen=True)
class RenderResult:
    out_dir: Path
    files: list[str]
    seconds: float


def draw_figure(run_folder: str, renderer: str, args: Mapping[str, Any], formats: Sequence[str], dpi: int) -> dict:
    """WORK UNIT: one figure drawn from the stored products, as {format: file bytes} (written by the caller)."""
    from tippe_bif.plots import ProductFolder
    from tippe_bif.plots import renderer as resolve
    from tippe_bif.study.products import RENDER_MODULES

    fig = resolve(renderer, RENDER_MODULES)(ProductFolder(run_folder), **dict(args))
    out = {}
    try:
        for k, fmt in enumerate(formats):
            out[fmt] = figure_bytes(fig, fmt, dpi)
            if k == 0:
                # the layout found for the first format is kept for the others (a constrained layout costs
                # about as much as drawing): every format of a figure has the same layout.  The engine is
                # dropped, not only switched off: savefig draws a figure with any engine once more, invisibly
                _drop_layout_engine(fig)
    finally:
        _close(fig)
    return out


def _drop_layout_engine(fig: Any) -> None:
    import matplotlib as mpl

    # set_layout_engine(None) falls back to the rcParams' engine: keep those off while dropping it
    with mpl.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)


def render_figures(
    run_folder: Path,
    entries: Sequence[Mapping[str, Any]],
    study: Study,
    figures_dir: Path | None = None,
    on_figure: Callable[[int, int, str], None] | None = None,
    workers: int = 1,
) -> list[str]:
    """Draw every figure of the list from the products of run_folder into figures_dir (default run_folder/figures).

    workers > 1 draws them on local processes (`tippe_bif.execution`); the files are the same.  Returns the
    written files relative to run_folder, as "figures/<stem>.<fmt>", in the order of the list.
    """
    from tippe_bif.execution import ExecutionSettings, Unit, run_units

    folder = figures_dir if figures_dir is not None else run_folder / "figures"
    formats, dpi = figure_formats(study), int(study.output.dpi)
    if not entries or not formats:
        return []
    folder.mkdir(exist_ok=True)
    units = [
        Unit(
            draw_figure,
            {
                "run_folder": os.fspath(run_folder),
                "renderer": e["renderer"],
                "args": dict(e.get("args", {})),
                "formats": formats,
                "dpi": dpi,
            },
            label=str(e["stem"]),
        )
        for e in entries
    ]
    written: list[str] = []

    def save(index: int, files: Mapping[str, bytes]) -> None:
        stem = entries[index]["stem"]
        for fmt in formats:
            write_bytes_atomic(folder / f"{stem}.{fmt}", files[fmt])
            written.append(f"figures/{stem}.{fmt}")

    if workers <= 1 or len(entries) < 4:  # a pool costs about a second: not worth it for a few figures
        for i, unit in enumerate(units):
            save(i, unit.run())
            if on_figure is not None:
                on_figure(i + 1, len(units), unit.label)
        return written

    def progress(p: Any) -> None:
        if on_figure is not None:
            on_figure(p.done, p.total, p.label)

    report = run_units(units, ExecutionSettings(workers=min(workers, len(units))), progress=progress)
    for i, files in enumerate(report.results):
        save(i, files)
    return written


def figure_formats(study: Study) -> list[str]:
    """The figure formats of the study's output (its formats without the explorer page's)."""
    return [f for f in study.output.formats if f != PAGE_FORMAT]


def wants_page(study: Study) -> bool:
    return PAGE_FORMAT in study.output.formats


def _close(fig: Any) -> None:
    import sys

    plt = sys.modules.get("matplotlib.pyplot")  # only figures made by pyplot need closing
    if plt is not None:
        plt.close(fig)


def _computational(study: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in study.items() if k not in PRESENTATION_SECTIONS}


def render_study(
    study: Study,
    out_dir: str | os.PathLike | None = None,
    on_figure: Callable[[int, int, str], None] | None = None,
    workers: int | None = None,
    html: bool = False,
    study_file: str | os.PathLike | None = None,
) -> RenderResult:
    """Redraw the figures of <root>/<study.name>/ from its stored products (see the module docstring); with
    `html` (or ``html`` among the study's formats) write its explorer page index.html too.  study_file: the file
    the study was read from; the record then names it and its hash, as a run does (its output section may have
    changed)."""
    root = Path(out_dir if out_dir is not None else study.output.folder)
    folder = root / study.name
    record_path = folder / "run.json"
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
        entries = json.loads((folder / FIGURE_LIST).read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise StudyError(
            f"{folder}: no stored results to render ({Path(exc.filename).name} missing); run the study first"
        ) from None
    except (OSError, ValueError) as exc:
        raise StudyError(f"{folder}: unreadable run record or figure list: {exc}") from None
    stored, wanted = _computational(record.get("study", {})), _computational(study.normalised())
    if stored != wanted:
        differ = sorted(k for k in set(stored) | set(wanted) if stored.get(k) != wanted.get(k))
        raise StudyError(
            f"{folder}: stored results were computed from a different study (sections differ: {', '.join(differ)}); "
            "run it to recompute"
        )
    if not os.access(folder, os.W_OK):
        raise OutputFolderError(f"{folder}: results folder is not writable")
    t0 = time.perf_counter()
    tmp = folder / f".figures.partial-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        if workers is None:
            from tippe_bif.execution import default_workers

            workers = study.execution.workers or default_workers()
        written = render_figures(folder, entries, study, figures_dir=tmp, on_figure=on_figure, workers=workers)
        old = folder / f".figures.old-{uuid.uuid4().hex[:8]}"
        current = folder / "figures"
        if current.exists():
            os.rename(current, old)
        try:
            os.rename(tmp, current)
        except BaseException:
            if old.exists():
                os.rename(old, current)
            raise
        fsync_dir(folder)
        shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    seconds = time.perf_counter() - t0
    # the same order as a run writes: tables and products, figures, then run.log, timings.json and run.json
    tail = ("run.log", TIMINGS_FILE, "run.json")
    others = [f for f in record.get("files", []) if not f.startswith("figures/") and f not in tail]
    page = html or wants_page(study)
    others = [f for f in others if f != INDEX]
    # the order a run writes its files in (`run_study`): the explorer page last
    record["files"] = others + written + [f for f in tail if f == "run.json" or f in record.get("files", [])]
    if page:
        written.append(INDEX)
        record["files"].append(INDEX)
    record.setdefault("study", {})["output"] = study.normalised()["output"]
    if study_file is not None:
        import hashlib

        record["study_file"] = os.fspath(study_file)
        try:
            record["study_sha256"] = hashlib.sha256(Path(study_file).read_bytes()).hexdigest()
        except OSError:
            pass
    rendered = {
        "at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "seconds": round(seconds, 6),
        "figures": len(entries),
    }
    text = None
    if page:
        from tippe_bif.explorer import explorer_page

        text = explorer_page(folder, record)  # before run.json is written: a failure here leaves the record as it was
    stable, _ = split_run_record(record)  # a record written before the split keeps its timings no longer
    try:
        volatile = json.loads((folder / TIMINGS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):  # absent (e.g. not kept with the results): start one
        volatile = {}
    write_json_atomic(folder / TIMINGS_FILE, volatile | {"rendered": rendered})
    write_json_atomic(record_path, stable)
    if text is not None:
        write_text_atomic(folder / INDEX, text)
    return RenderResult(folder, written, seconds)
