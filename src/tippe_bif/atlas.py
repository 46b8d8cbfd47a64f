"""The outcome atlas: what the full top does over a parameter plane, against the averaged theory (issue 12).

INTERIM EDGE MODULE.  The project's one execution layer (issue 10, `tippe_bif.execution`) had not landed when this
was written; this module carries a minimal stand-in (`run_cells`: serial / local processes / an existing Dask
cluster, every finished cell stored atomically, a restarted run computes only the missing cells) with the same
contract, so that wiring the map through the real layer replaces `run_cells` and nothing else.  The physics is in
`tippe_bif.analysis.outcome` (`outcome_cell`, a pure function of JSON-like inputs, one per map cell).

Usage:  python -m tippe_bif.atlas studies/inversion_atlas.yaml [--workers N] [--scheduler ADDRESS] [--out DIR]

Study file (keys beyond these are errors)::

    name: inversion_atlas
    models: [viscous, dry, contensou]
    top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
    outcome_map:
      x: {name: lam, min: 0.6, max: 1.5, n: 10}     # axes: any two of lam, spin, tilt, eps, alpha
      y: {name: spin, min: 1.0, max: 10.0, n: 8}
      tilt: 0.05
      t_max: null                                   # null: 60/eps
      dry_deltas: [1.0e-6]                          # the dry law is mapped at each slip regularisation
    execution: {workers: 2, scheduler: null}

Writes <out>/<name>/outcome_map.csv (one row per model, delta and cell, columns `MAP_COLUMNS`), run.json (the study
as run, agreement fractions, timings), figures/outcome_map_<model>.png; cells are cached in <out>/<name>/.cells/.
"""

from __future__ import annotations

import argparse
import csv
import functools
import hashlib
import io
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from tippe_bif.analysis.outcome import FINALS, MAP_AXES, MAP_COLUMNS, map_cells, outcome_cell

AXIS_RANGES = {"lam": (0.0, 2.0), "spin": (0.0, 1e3), "tilt": (0.0, 3.14159), "eps": (0.0, 10.0), "alpha": (0.0, 1.0)}


ModelName = Literal["viscous", "dry", "contensou"]
ALL_MODELS: tuple[ModelName, ...] = ("viscous", "dry", "contensou")


def _all_models() -> list[ModelName]:
    return list(ALL_MODELS)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class Axis(_Strict):
    name: Literal["lam", "spin", "tilt", "eps", "alpha"]
    min: float
    max: float
    n: int = Field(ge=1, le=1000)

    @model_validator(mode="after")
    def _range(self):
        lo, hi = AXIS_RANGES[self.name]
        if not (lo < self.min <= self.max <= hi):
            raise ValueError(f"{self.name}: need {lo:g} < min <= max <= {hi:g}; got min={self.min}, max={self.max}")
        return self


class MapSpec(_Strict):
    x: Axis
    y: Axis
    tilt: float = Field(default=0.05, gt=0.0, lt=3.14159)
    t_max: float | None = Field(default=None, gt=0.0)
    dry_deltas: list[float] = Field(default_factory=lambda: [1e-6], min_length=1)

    @field_validator("dry_deltas")
    @classmethod
    def _deltas(cls, v):
        if any(not (0 < d < 1) for d in v):
            raise ValueError(f"each delta must be in (0, 1); got {v}")
        return v

    @model_validator(mode="after")
    def _axes(self):
        if self.x.name == self.y.name:
            raise ValueError(f"x and y must be different axes of {MAP_AXES}; both are {self.x.name!r}")
        return self


class TopSpec(_Strict):
    alpha: float = Field(default=0.2, gt=0.0, lt=1.0)
    mu: float = Field(default=2.25, gt=0.0)
    rho: float = Field(default=0.07, ge=0.0, lt=1.0)
    eps: float = Field(default=0.05, gt=0.0)


class Execution(_Strict):
    workers: int | None = Field(default=None, ge=1)
    scheduler: str | None = None


class AtlasStudy(_Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    models: list[ModelName] = Field(default_factory=_all_models)
    top: TopSpec = Field(default_factory=TopSpec)
    outcome_map: MapSpec
    execution: Execution = Field(default_factory=Execution)


def load_study(path: str | os.PathLike) -> AtlasStudy:
    import yaml

    with open(path) as fh:
        raw = yaml.safe_load(fh)
    return AtlasStudy.model_validate(raw)


def cells_of(study: AtlasStudy) -> list[dict[str, Any]]:
    """Every cell's kwargs for `outcome_cell`, in the CSV's order: model (dry once per delta), then y, then x."""
    m = study.outcome_map
    fixed = study.top.model_dump() | {"tilt": m.tilt, "t_max": m.t_max, "lam": 1.0, "spin": None}
    out: list[dict[str, Any]] = []
    for model in study.models:
        for delta in m.dry_deltas if model == "dry" else [None]:
            for kw in map_cells([model], m.x.model_dump(), m.y.model_dump(), fixed):
                out.append(kw | {"delta": delta})
    return out


# ----------------------------------------------------------------------------------------------------------
# Minimal execution (stand-in for the project's execution layer; same contract)
# ----------------------------------------------------------------------------------------------------------
@functools.cache
def code_version() -> str:
    """A hash of every source file of the package: a stored cell of other code is never reused."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode() + path.read_bytes())
    return digest.hexdigest()[:16]


def cell_key(kwargs: dict[str, Any]) -> str:
    text = json.dumps({"fn": "outcome_cell", "code": code_version(), "kw": kwargs}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _store_atomically(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _compute(kwargs: dict[str, Any]) -> dict[str, Any]:
    return outcome_cell(**kwargs)


def run_cells(
    cells: Sequence[dict[str, Any]],
    cache_dir: Path,
    *,
    workers: int | None = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> tuple[list[dict[str, Any]], int]:
    """Rows of every cell in the order of `cells`, and how many were computed now (the rest came from the cache)."""
    keys = [cell_key(c) for c in cells]
    results: dict[str, dict[str, Any]] = {}
    for k in keys:
        p = cache_dir / f"{k}.json"
        if p.exists():
            results[k] = json.loads(p.read_text())
    pending = [(k, c) for k, c in zip(keys, cells) if k not in results]
    pending = list({k: (k, c) for k, c in pending}.values())
    start, total, done = time.monotonic(), len(set(keys)), len(results)

    def finished(k, row):
        nonlocal done
        _store_atomically(cache_dir / f"{k}.json", row)
        results[k] = row
        done += 1
        if progress:
            el = time.monotonic() - start
            computed = done - (total - len(pending))
            progress(done, total, el / computed * (total - done) if computed else float("nan"))

    if scheduler:
        from dask.distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = {client.submit(_compute, c, pure=False): k for k, c in pending}
            for fut in as_completed(futures):
                finished(futures[fut], fut.result())
    elif (workers or os.cpu_count() or 1) > 1 and len(pending) > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures import as_completed as done_first

        ctx = mp.get_context("forkserver" if sys.platform.startswith("linux") else "spawn")
        pool = ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=ctx)
        try:
            futs = {pool.submit(_compute, c): k for k, c in pending}
            for fut in done_first(futs):
                finished(futs[fut], fut.result())
        except BaseException:
            # Ctrl-C or a failing cell: drop what is pending and stop the workers; stored cells stay in the cache
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    else:
        for k, c in pending:
            finished(k, _compute(c))
    return [results[k] for k in keys], len(pending)


# ----------------------------------------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------------------------------------
def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(MAP_COLUMNS)
    for r in rows:
        w.writerow([_fmt(r[c]) for c in MAP_COLUMNS])
    return buf.getvalue()


def map_label(row: dict[str, Any]) -> str:
    return row["model"] if row["model"] != "dry" else f"dry, delta={row['delta']:g}"


def agreement(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for label in dict.fromkeys(map_label(r) for r in rows):
        sel = [r for r in rows if map_label(r) == label]
        out[label] = {
            "cells": len(sel),
            "sliding_theory": sum(r["agrees"] for r in sel) / len(sel),
            "with_sticking": sum(r["agrees_with_sticking"] for r in sel) / len(sel),
            "settled": sum(r["settled"] for r in sel) / len(sel),
            **{f"final_{f}": sum(r["final"] == f for r in sel) / len(sel) for f in FINALS},
        }
    return out


def theory_lines(study: AtlasStudy) -> dict[str, Any]:
    """The averaged theory's lines in the map's plane (closed forms; drawn only on a (lam, spin) map).

    upright_threshold: n0(lam) = (1 - alpha)/sqrt(1 - lam + lam alpha); inverted_threshold: the launch spin whose
    Jellett constant L = lam n (cos tilt - alpha) leaves inverted spinning at n' = L/(lam (1 + alpha)) above its
    threshold (1 + alpha)/sqrt(lam (1 + alpha) - 1); window: lam = 1/(1 + alpha), 1/(1 - alpha).
    """
    import numpy as np

    from tippe_bif.analysis.vertical import rolling_family_vertical_spins

    m, alpha = study.outcome_map, study.top.alpha
    names = {m.x.name, m.y.name}
    if names != {"lam", "spin"}:
        return {}
    lam_axis = m.x if m.x.name == "lam" else m.y
    lams = np.linspace(lam_axis.min, lam_axis.max, 400)
    up, inv = [], []
    for lam in lams:
        th = rolling_family_vertical_spins(float(lam), alpha)
        up.append(th["upright"][0] if th["upright"] else np.nan)
        inv.append(
            th["inverted"][0] * lam * (1 + alpha) / (lam * (np.cos(m.tilt) - alpha)) if th["inverted"] else np.nan
        )

    def line(y):
        y = np.asarray(y)
        ok = np.isfinite(y)
        pts = (lams[ok].tolist(), y[ok].tolist())
        return {"x": pts[0], "y": pts[1]} if m.x.name == "lam" else {"x": pts[1], "y": pts[0]}

    window = [w for w in (1 / (1 + alpha), 1 / (1 - alpha)) if lam_axis.min <= w <= lam_axis.max]
    return {
        "upright_threshold": line(up),
        "inverted_threshold": line(inv),
        "window": window if m.x.name == "lam" else [],
    }


def run_study(
    path: str | os.PathLike,
    *,
    out: str | os.PathLike = "results",
    workers: int | None = None,
    scheduler: str | None = None,
    figures: bool = True,
    quiet: bool = False,
) -> Path:
    study = load_study(path)
    workers = workers if workers is not None else study.execution.workers
    scheduler = scheduler or study.execution.scheduler
    folder = Path(out) / study.name
    cells = cells_of(study)
    t0 = time.monotonic()

    def bar(done, total, eta):
        if not quiet:
            print(f"\routcome_map: {done}/{total} cells, ETA {eta:5.0f} s", end="", file=sys.stderr, flush=True)

    rows, computed = run_cells(cells, folder / ".cells", workers=workers, scheduler=scheduler, progress=bar)
    if not quiet:
        print(file=sys.stderr)
    elapsed = time.monotonic() - t0
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "outcome_map.csv").write_text(csv_text(rows))
    agree = agreement(rows)
    record = {
        "study": study.model_dump(),
        "cells": len(rows),
        "computed_now": computed,
        "agreement": agree,
        "seconds": round(elapsed, 1),
    }
    (folder / "run.json").write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    if figures:
        from tippe_bif.plots_outcome import outcome_map_figure

        (folder / "figures").mkdir(exist_ok=True)
        lines = theory_lines(study)
        (folder / "theory_lines.json").write_text(json.dumps(lines, indent=1, sort_keys=True) + "\n")
        for label in agree:
            sel = [r for r in rows if map_label(r) == label]
            slug = label.replace(", delta=", "_delta").replace(" ", "")
            outcome_map_figure(
                sel, study.outcome_map.model_dump(), label, lines, folder / "figures" / f"outcome_map_{slug}.png"
            )
    if not quiet:
        for label, a in agree.items():
            print(
                f"{label}: sliding theory agrees in {a['sliding_theory']:.0%} of {a['cells']} cells, "
                f"with the sticking criterion {a['with_sticking']:.0%}",
                file=sys.stderr,
            )
    return folder


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tippe_bif.atlas", description=__doc__.splitlines()[0])
    ap.add_argument("study")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--out", default="results")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        run_study(a.study, out=a.out, workers=a.workers, scheduler=a.scheduler, quiet=a.quiet)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        print(f"{a.study}: {where}: {err['msg']}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as exc:
        print(f"{a.study}: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\n{a.study}: interrupted; finished cells are kept, run again to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
