"""Running a study: loop over models x lambda, dispatch one task per `compute` item, write results.

Task interface
--------------
A task is a function ``task(study, model, lam) -> TaskOutput`` registered under the name of a
`compute` item, together with its *scope*, which decides what the runner passes:

=================  ==============================  ===============================================
scope              called                          model / lam received
=================  ==============================  ===============================================
``model_lambda``   once per model and per lambda   a model name / a value of ``study.lambdas``
``model``          once per model                  a model name / None (the task uses lambda_range)
``lambda``         once per lambda                 None (the task loops over study.models) / lambda
=================  ==============================  ===============================================

`TaskOutput.tables` maps a table name to tidy rows (a list of flat dicts, one per point); the
runner prepends the ``model`` and ``lam`` columns it passed (unless the rows already carry them)
and concatenates the rows of all calls into ``<table>.csv``.  `TaskOutput.figures` maps a figure
file stem (a slug, unique in the run) to a zero-argument callable returning a matplotlib Figure;
the runner saves it as ``figures/<stem>.<fmt>`` for every format in ``study.output.formats``.
A task may also return a ``(rows, figures)`` pair; the rows then form the table named after the task.

The physics (``tippe_bif.averaged_rates``, ``equilibrium_branches``, ``nutation_boundaries``,
``lambda_continuation``) is imported lazily inside the task functions, so the runner, the CLI and
the study files work, and are tested, without it (tests inject a registry of fake tasks).

Output layout and atomicity
---------------------------
Results go to ``<root>/<study.name>/`` where root is ``out_dir`` or ``study.output.folder``.
The root is checked for writability before anything is computed.  The whole run is written into a
hidden temporary sibling ``<root>/.<name>.partial-XXXX/``; only when every task has succeeded and
every file is written is it swapped in: the old ``<name>/`` is renamed to ``.<name>.old-XXXX``,
the new folder renamed to ``<name>/``, and the old one deleted.  A failing (or interrupted) run
deletes its temporary folder and leaves ``<name>/`` exactly as it was.  Only a hard kill during
the two renames (microseconds) can leave the previous results under ``.<name>.old-XXXX``; a hard
kill during computation leaves a stale ``.<name>.partial-XXXX`` that can be deleted.

Files: ``<table>.csv`` (deterministic: identical runs give byte-identical CSVs),
``figures/*.png|pdf`` and ``run.json`` (the normalised study, versions, timings).
"""
from __future__ import annotations

import hashlib
import inspect
import os
import re
import shutil
import sys
import time
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, Optional, Sequence

from tippe_bif.study.io import (
    _fsync_dir,
    prepare_output_root,
    save_figure_atomic,
    write_csv_atomic,
    write_run_record,
)
from tippe_bif.study.loader import OutputFolderError
from tippe_bif.study.schema import COMPUTE_ITEMS, Study

Scope = Literal["model_lambda", "model", "lambda"]
_STEM = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.=-]*$")


class PhysicsUnavailable(RuntimeError):
    """A task needs a physics function that the package does not provide (yet)."""


class TaskError(RuntimeError):
    """A task raised; the message names the task, model and lambda.  `original` is the exception."""

    def __init__(self, label: str, original: BaseException):
        super().__init__(f"{label}: {type(original).__name__}: {original}")
        self.label = label
        self.original = original


@dataclass
class TaskOutput:
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: dict[str, Callable[[], Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskSpec:
    fn: Callable[[Study, Optional[str], Optional[float]], Any]
    scope: Scope = "model_lambda"
    requires: tuple[str, ...] = ()   # names of tippe_bif functions the task calls (checked before computing)


@dataclass(frozen=True)
class ProgressEvent:
    index: int           # 1-based
    total: int
    task: str
    model: Optional[str]
    lam: Optional[float]
    phase: Literal["start", "done"]
    seconds: float = 0.0

    @property
    def label(self) -> str:
        return task_label(self.task, self.model, self.lam)


@dataclass
class RunResult:
    out_dir: Path
    files: list[str]
    tables: dict[str, int]
    timings: list[dict[str, Any]]
    seconds: float


def task_label(task: str, model: Optional[str], lam: Optional[float]) -> str:
    parts = [p for p in (model, None if lam is None else f"lam={lam:g}") if p]
    return f"{task} ({', '.join(parts)})" if parts else task


# ---------------------------------------------------------------------------------------------
# the loop


def plan_tasks(study: Study, tasks: Mapping[str, TaskSpec | Callable]) -> list[tuple[str, TaskSpec, Optional[str], Optional[float]]]:
    """The ordered list of (name, spec, model, lam) calls for the enabled compute items."""
    specs = {}
    for name in study.enabled_outputs():
        if name not in tasks:
            raise KeyError(f"no task registered for compute item {name!r}")
        spec = tasks[name]
        specs[name] = spec if isinstance(spec, TaskSpec) else TaskSpec(spec)
    plan = []
    lambdas = study.lambdas or []
    for model in study.models:
        for lam in lambdas:
            plan += [(n, s, model, lam) for n, s in specs.items() if s.scope == "model_lambda"]
        plan += [(n, s, model, None) for n, s in specs.items() if s.scope == "model"]
    for lam in lambdas:
        plan += [(n, s, None, lam) for n, s in specs.items() if s.scope == "lambda"]
    return plan


def _coerce(name: str, result: Any) -> TaskOutput:
    if isinstance(result, TaskOutput):
        return result
    if isinstance(result, tuple) and len(result) == 2:
        rows, figures = result
        return TaskOutput(tables={name: list(rows)}, figures=dict(figures or {}))
    raise TypeError(f"task {name!r} returned {type(result).__name__}; expected TaskOutput or (rows, figures)")


def _prefixed(rows: Sequence[Mapping[str, Any]], model: Optional[str], lam: Optional[float]) -> list[dict]:
    out = []
    for row in rows:
        head: dict[str, Any] = {}
        if model is not None and "model" not in row:
            head["model"] = model
        if lam is not None and "lam" not in row:
            head["lam"] = lam
        head.update(row)
        out.append(head)
    return out


def _union_columns(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    cols: list[str] = []
    seen = set()
    for row in rows:
        for k in row:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    front = [c for c in ("model", "lam") if c in seen]
    return front + [c for c in cols if c not in front]


def _swap_in(tmp: Path, final: Path) -> None:
    old = None
    if final.exists() or final.is_symlink():
        old = final.parent / f".{final.name}.old-{uuid.uuid4().hex[:8]}"
        os.rename(final, old)
    try:
        os.rename(tmp, final)
    except BaseException:
        if old is not None:
            os.rename(old, final)
        raise
    _fsync_dir(final.parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_output(study: Study, out_dir: str | os.PathLike | None = None) -> Path:
    """Check (and create) the output root; return the final results folder <root>/<name>."""
    root = prepare_output_root(out_dir if out_dir is not None else study.output.folder)
    final = root / study.name
    if (final.exists() or final.is_symlink()) and not final.is_dir():
        raise OutputFolderError(f"{final}: exists and is not a folder; refusing to replace it")
    return final


def run_study(
    study: Study,
    out_dir: str | os.PathLike | None = None,
    progress: Callable[[ProgressEvent], None] | None = None,
    *,
    tasks: Mapping[str, TaskSpec | Callable] | None = None,
    study_file: str | os.PathLike | None = None,
) -> RunResult:
    """Run every enabled compute item of the study and write <root>/<name>/ atomically.

    out_dir overrides study.output.folder (the *root*; results go to out_dir/<name>).  tasks
    replaces the default registry `TASKS` (tests inject fakes).  Raises OutputFolderError before
    computing if the root is unusable, TaskError if a task fails (previous results untouched).
    """
    registry = TASKS if tasks is None else tasks
    plan = plan_tasks(study, registry)
    final = check_output(study, out_dir)
    check_physics(plan)
    started = datetime.now(timezone.utc)
    t_run = time.perf_counter()
    tmp = final.parent / f".{study.name}.partial-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        tables: dict[str, list[dict]] = {}
        figure_files: list[str] = []
        timings: list[dict[str, Any]] = []
        total = len(plan)
        for i, (name, spec, model, lam) in enumerate(plan, start=1):
            if progress:
                progress(ProgressEvent(i, total, name, model, lam, "start"))
            t0 = time.perf_counter()
            try:
                out = _coerce(name, spec.fn(study, model, lam))
                for table, rows in out.tables.items():
                    tables.setdefault(table, []).extend(_prefixed(rows, model, lam))
                for stem, make in out.figures.items():
                    figure_files += _save_figure(tmp, stem, make, study, figure_files)
            except (KeyboardInterrupt, PhysicsUnavailable, OutputFolderError):
                raise
            except Exception as exc:
                raise TaskError(task_label(name, model, lam), exc) from exc
            dt = time.perf_counter() - t0
            timings.append({"task": name, "model": model, "lam": lam, "seconds": round(dt, 6)})
            if progress:
                progress(ProgressEvent(i, total, name, model, lam, "done", dt))
        files = []
        for table in sorted(tables):
            if not _STEM.match(table):
                raise ValueError(f"table name {table!r} is not a safe file name")
            rows = tables[table]
            write_csv_atomic(tmp / f"{table}.csv", rows, _union_columns(rows))
            files.append(f"{table}.csv")
        files += figure_files
        seconds = time.perf_counter() - t_run
        extra = {
            "started_at": started.isoformat(timespec="seconds"),
            "total_seconds": round(seconds, 6),
            "files": files + ["run.json"],
            "tables": {t: len(r) for t, r in sorted(tables.items())},
        }
        if study_file is not None:
            extra["study_file"] = os.fspath(study_file)
            try:
                extra["study_sha256"] = hashlib.sha256(Path(study_file).read_bytes()).hexdigest()
            except OSError:
                pass
        write_run_record(tmp / "run.json", study=study.normalised(), timings=timings, extra=extra)
        files.append("run.json")
        _swap_in(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return RunResult(final, files, {t: len(r) for t, r in tables.items()}, timings, seconds)


def _save_figure(tmp: Path, stem: str, make: Callable[[], Any], study: Study, existing: list[str]) -> list[str]:
    if not _STEM.match(stem):
        raise ValueError(f"figure name {stem!r} is not a safe file name")
    if any(f.startswith(f"figures/{stem}.") for f in existing):
        raise ValueError(f"figure name {stem!r} is used twice")
    folder = tmp / "figures"
    folder.mkdir(exist_ok=True)
    fig = make()
    written = []
    try:
        for fmt in study.output.formats:
            save_figure_atomic(fig, folder / f"{stem}.{fmt}", dpi=study.output.dpi, fmt=fmt)
            written.append(f"figures/{stem}.{fmt}")
    finally:
        plt = sys.modules.get("matplotlib.pyplot")  # only figures made by pyplot need closing
        if plt is not None:
            plt.close(fig)
    return written


# ---------------------------------------------------------------------------------------------
# the real tasks (physics imported lazily)


def check_physics(plan) -> None:
    """PhysicsUnavailable, before anything is computed, if a planned task needs a missing function."""
    import tippe_bif

    missing = sorted({r for _, spec, _, _ in plan for r in spec.requires if getattr(tippe_bif, r, None) is None})
    if missing:
        names = ", ".join(f"tippe_bif.{m}" for m in missing)
        raise PhysicsUnavailable(f"this version of the package does not provide {names}, needed by the study")


def _physics(name: str) -> Callable:
    import tippe_bif

    fn = getattr(tippe_bif, name, None)
    if fn is None:
        raise PhysicsUnavailable(f"tippe_bif.{name} is not available in this version of the package")
    return fn


def _call(fn: Callable, *args, optional: Mapping[str, Any] | None = None, **kwargs):
    """Call fn(*args, **kwargs), adding the `optional` keywords that fn's signature names."""
    if optional:
        try:
            params = inspect.signature(fn).parameters
        except (TypeError, ValueError):
            params = {}
        kwargs.update({k: v for k, v in optional.items() if k in params})
    return fn(*args, **kwargs)


def _top_kwargs(study: Study, lam: float | None = None) -> dict[str, float]:
    out = {"alpha": study.top.alpha, "mu": study.top.mu, "rho": study.top.rho}
    if lam is not None:
        study.top_parameters(lam)  # validates the full parameter set once more
        out = {"lam": lam, **out}
    return out


def _continuation_options(study: Study) -> dict[str, Any]:
    n = study.numerics
    return {"ds": n.ds, "ds_min": n.ds_min, "ds_max": n.ds_max, "max_points": n.max_points,
            "grid": tuple(n.grid), "eps": study.top.eps}


def _stem(kind: str, model: Optional[str], lam: Optional[float]) -> str:
    parts = [kind] + ([model] if model else []) + ([f"lam{lam:g}"] if lam is not None else [])
    return "_".join(parts)


def _branch_rows(branches, coords: Sequence[str], extra: Mapping[str, Any] | None = None):
    """Tidy rows of a list of branch objects: points, special points, and one summary row per branch."""
    import numpy as np

    extra = dict(extra or {})
    points, specials, summary = [], [], []
    for b_idx, br in enumerate(branches):
        arrays = [np.asarray(getattr(br, c), dtype=float) for c in coords]
        stable = np.asarray(getattr(br, "stable"), dtype=bool)
        for k in range(len(arrays[0])):
            row = {**extra, "branch": b_idx, "point": k}
            row.update({c: float(a[k]) for c, a in zip(coords, arrays)})
            row["stable"] = bool(stable[k]) if k < len(stable) else None
            points.append(row)
        for sp in getattr(br, "special_points", ()) or ():
            row = {**extra, "branch": b_idx, "label": str(getattr(sp, "label", ""))}
            for c in coords:
                row[c] = float(getattr(sp, c)) if getattr(sp, c, None) is not None else None
            tv = getattr(sp, "test_value", None)
            if tv is not None:
                row["test_value"] = float(tv)
            specials.append(row)
        reasons = getattr(br, "stop_reasons", ()) or ()
        if isinstance(reasons, str):
            reasons = [reasons]
        summary.append({**extra, "branch": b_idx, "points": len(arrays[0]), "stop_reasons": ";".join(map(str, reasons))})
    return points, specials, summary


def _branch_figure(title: str, series, xlabel: str, ylabel: str, window=None):
    """series: list of (label, branches, xattr, yattr, color)."""
    def make():
        import numpy as np
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.0, 4.5))
        ax = fig.add_subplot()
        for label, branches, xa, ya, color in series:
            first = True
            for br in branches:
                x = np.asarray(getattr(br, xa), dtype=float)
                y = np.asarray(getattr(br, ya), dtype=float)
                st = np.asarray(br.stable, dtype=bool)
                ax.plot(np.where(st, x, np.nan), np.where(st, y, np.nan), "-", color=color,
                        label=label if first else None)
                ax.plot(np.where(~st, x, np.nan), np.where(~st, y, np.nan), "--", color=color)
                first = False
                for sp in getattr(br, "special_points", ()) or ():
                    ax.plot(getattr(sp, xa), getattr(sp, ya), "o", color=color, ms=4)
                    ax.annotate(str(sp.label), (getattr(sp, xa), getattr(sp, ya)), fontsize=7)
        if window is not None:
            ax.set_xlim(window.W_min, window.W_max)
            ax.set_ylim(window.theta_min, window.theta_max)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        if any(lbl for lbl, *_ in series):
            ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    return make


_COLORS = {"viscous": "tab:blue", "dry": "tab:red", "contensou": "tab:green"}


def task_phase_portraits(study: Study, model: str, lam: float) -> TaskOutput:
    """The averaged (W, theta) field on the numerics.grid sampling of the window."""
    import numpy as np

    averaged_rates = _physics("averaged_rates")
    w = study.window
    nW, nth = study.numerics.grid
    Ws = np.linspace(w.W_min, w.W_max, nW)
    ths = np.linspace(w.theta_min, w.theta_max, nth)
    WW, TT = np.meshgrid(Ws, ths)
    r = averaged_rates(model, WW, TT, **_top_kwargs(study, lam), amplitude=study.numerics.amplitude)
    rate_W, rate_th = np.asarray(r["W"], float), np.asarray(r["theta"], float)
    c, U = np.asarray(r["c"], float), np.asarray(r["U"], float)
    rows = [
        {"W": float(WW.flat[k]), "theta": float(TT.flat[k]), "rate_W": float(rate_W.flat[k]),
         "rate_theta": float(rate_th.flat[k]), "c": float(c.flat[k]), "U": float(U.flat[k])}
        for k in range(WW.size)
    ]

    def make():
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.0, 4.5))
        ax = fig.add_subplot()
        ax.streamplot(Ws, ths, np.ma.masked_invalid(rate_W), np.ma.masked_invalid(rate_th), density=1.2,
                      linewidth=0.6, color="0.3")
        if np.isfinite(U).any() and np.nanmin(U) < 0 < np.nanmax(U):
            ax.contour(Ws, ths, U, levels=[0.0], colors="tab:orange", linewidths=1.0)
            ax.plot([], [], color="tab:orange", label="U = 0 (rolling)")
            ax.legend(fontsize=8, loc="upper right")
        ax.set_xlabel("W")
        ax.set_ylabel("theta")
        ax.set_title(f"{model}, lambda = {lam:g} (amplitude: {study.numerics.amplitude})")
        fig.tight_layout()
        return fig

    return TaskOutput({"phase_portraits": rows}, {_stem("phase_portrait", model, lam): make})


def _curves_task(kind: str, fn_name: str):
    def task(study: Study, model: str, lam: float) -> TaskOutput:
        fn = _physics(fn_name)
        branches = _call(fn, model, **_top_kwargs(study, lam), window=study.window.as_tuple(),
                         optional=_continuation_options(study))
        points, specials, summary = _branch_rows(branches, ("W", "theta"))
        fig = _branch_figure(f"{kind.replace('_', ' ')}: {model}, lambda = {lam:g}",
                             [(None, branches, "W", "theta", _COLORS.get(model, "k"))], "W", "theta", study.window)
        return TaskOutput({kind: points, f"{kind}_special_points": specials, f"{kind}_branches": summary},
                          {_stem(kind, model, lam): fig})

    task.__name__ = f"task_{kind}"
    task.__doc__ = f"{fn_name} in the (W, theta) window at one lambda."
    return task


task_equilibria = _curves_task("equilibria", "equilibrium_branches")
task_nutation_boundaries = _curves_task("nutation_boundaries", "nutation_boundaries")


def task_lambda_continuation(study: Study, model: str, lam: None = None) -> TaskOutput:
    """The rolling family continued in lambda over lambda_range, at each Jellett constant L."""
    fn = _physics("lambda_continuation")
    lr = study.lambda_range
    tables: dict[str, list] = {"lambda_continuation": [], "lambda_continuation_special_points": [],
                               "lambda_continuation_branches": []}
    series = []
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for i, L in enumerate(study.lambda_continuation.jellett_L):
        branches = _call(fn, model, L=L, lam_range=(lr.min, lr.max), **_top_kwargs(study),
                         optional=_continuation_options(study))
        points, specials, summary = _branch_rows(branches, ("lam", "W", "theta"), {"L": L})
        tables["lambda_continuation"] += points
        tables["lambda_continuation_special_points"] += specials
        tables["lambda_continuation_branches"] += summary
        series.append((f"L = {L:g}", branches, "lam", "theta", colors[i % len(colors)]))
    fig = _branch_figure(f"lambda-continuation: {model}", series, "lambda", "theta")
    return TaskOutput(tables, {_stem("lambda_continuation", model, None): fig})


def task_stability_chart(study: Study, model: str, lam: None = None) -> TaskOutput:
    """Equilibria and their stability at each lambda of lambda_range: a (lambda, theta) chart."""
    import numpy as np

    fn = _physics("equilibrium_branches")
    rows = []
    for lam_k in study.range_lambdas():
        branches = _call(fn, model, **_top_kwargs(study, lam_k), window=study.window.as_tuple(),
                         optional=_continuation_options(study))
        points, _, _ = _branch_rows(branches, ("W", "theta"), {"lam": lam_k})
        rows += points

    def make():
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.0, 4.5))
        ax = fig.add_subplot()
        lam_a = np.array([r["lam"] for r in rows], float)
        th_a = np.array([r["theta"] for r in rows], float)
        st_a = np.array([bool(r["stable"]) for r in rows], bool)
        ax.scatter(lam_a[st_a], th_a[st_a], s=3, c="tab:blue", label="stable")
        ax.scatter(lam_a[~st_a], th_a[~st_a], s=3, c="tab:red", label="unstable")
        ax.set_xlabel("lambda")
        ax.set_ylabel("theta")
        ax.set_title(f"stability chart: {model}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    return TaskOutput({"stability_chart": rows}, {_stem("stability_chart", model, None): make})


def task_comparison(study: Study, model: None, lam: float) -> TaskOutput:
    """The equilibrium branches of all models of the study at one lambda, overlaid."""
    fn = _physics("equilibrium_branches")
    rows, series = [], []
    for m in study.models:
        branches = _call(fn, m, **_top_kwargs(study, lam), window=study.window.as_tuple(),
                         optional=_continuation_options(study))
        points, _, _ = _branch_rows(branches, ("W", "theta"), {"model": m})
        rows += points
        series.append((m, branches, "W", "theta", _COLORS.get(m, "k")))
    fig = _branch_figure(f"comparison of friction models, lambda = {lam:g}", series, "W", "theta", study.window)
    return TaskOutput({"comparison": rows}, {_stem("comparison", None, lam): fig})


def task_validation(study: Study, model: str, lam: float) -> TaskOutput:
    """Full simulations against the averaged prediction.

    Needs ``tippe_bif.validate_averaging(model, *, lam, alpha, mu, rho, eps, window)`` returning a
    list of flat row dicts (an interface proposed to the physics layer; not part of it yet).
    """
    fn = _physics("validate_averaging")
    rows = _call(fn, model, **_top_kwargs(study, lam), eps=study.top.eps, window=study.window.as_tuple(),
                 optional={"amplitude": study.numerics.amplitude})
    return TaskOutput({"validation": [dict(r) for r in rows]}, {})


TASKS: dict[str, TaskSpec] = {
    "phase_portraits": TaskSpec(task_phase_portraits, "model_lambda", ("averaged_rates",)),
    "equilibria": TaskSpec(task_equilibria, "model_lambda", ("equilibrium_branches",)),
    "nutation_boundaries": TaskSpec(task_nutation_boundaries, "model_lambda", ("nutation_boundaries",)),
    "lambda_continuation": TaskSpec(task_lambda_continuation, "model", ("lambda_continuation",)),
    "stability_chart": TaskSpec(task_stability_chart, "model", ("equilibrium_branches",)),
    "comparison": TaskSpec(task_comparison, "lambda", ("equilibrium_branches",)),
    "validation": TaskSpec(task_validation, "model_lambda", ("validate_averaging",)),
}
assert set(TASKS) == set(COMPUTE_ITEMS)
