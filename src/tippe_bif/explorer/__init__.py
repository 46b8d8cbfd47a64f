"""The explorer: one self-contained, interactive web page of a run, drawn from its stored products only.

``tippe-bif render STUDY.yaml --html`` (or ``output: {formats: [..., html]}``) writes ``<run>/index.html``: the
plotting library's JavaScript (plotly.js, as bundled in the PyPI ``plotly`` package) embedded, the data of every
section embedded as JSON, no server and no network needed.  Like the figures, the page is built from the files
under ``products/`` (read through `tippe_bif.stored.ProductFolder`) and the run record ``run.json``; nothing here
calls the physics.

Sections are registered by product kind (the folder name under ``products/``)::

    @section("foo", order=50)
    def foo_section(products: ProductFolder, names: list[str]) -> Section: ...

``names`` are the product names of that kind without suffix (``"foo/viscous_lam0.9"``, JSON and npz alike, sorted).
A `Section` has controls (a select or a slider, each a list of values) and one plotly figure per combination of
control values (its key: the values' strings joined by ``|``), plus an optional table.  A product kind without a
registered section is shown by its static figures (linked, from ``figures/``).  The page's script
(`tippe_bif.explorer.page`) knows nothing of the kinds: it draws whichever view the controls select.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tippe_bif.atomic import write_text_atomic
from tippe_bif.stored import ProductError, ProductFolder

INDEX = "index.html"


@dataclass(frozen=True)
class Control:
    """A selector of a section: ``kind`` "select" or "slider" over ``values`` (shown as ``labels``)."""

    name: str
    label: str
    values: Sequence[Any]
    labels: Sequence[str] | None = None
    kind: str = "select"

    def as_data(self) -> dict[str, Any]:
        labels = list(self.labels) if self.labels is not None else [_key_part(v) for v in self.values]
        return {
            "name": self.name,
            "label": self.label,
            "kind": self.kind,
            "values": [_key_part(v) for v in self.values],
            "labels": labels,
        }


@dataclass(frozen=True)
class Section:
    """One part of the page: a title, a short text, controls, a plotly figure per key, an optional table."""

    title: str
    text: str = ""
    controls: Sequence[Control] = ()
    layout: dict[str, Any] = field(default_factory=dict)
    views: dict[str, dict[str, Any]] = field(default_factory=dict)  # key -> {"data": [traces], "layout": {...}}
    table: dict[str, Any] | None = None  # {"columns": [...], "rows": [[...], ...]}
    images: Sequence[str] = ()  # static figures (relative paths), for kinds without an interactive section

    def __repr__(self) -> str:
        return f"Section({self.title!r}, {len(self.views)} views)"


SectionBuilder = Callable[[ProductFolder, list[str]], "Section | Sequence[Section] | None"]
SECTIONS: dict[str, tuple[int, SectionBuilder]] = {}


def section(kind: str, order: int = 100) -> Callable[[SectionBuilder], SectionBuilder]:
    """Register the page section(s) of product kind `kind` (sections are placed by `order`, then kind)."""

    def register(fn: SectionBuilder) -> SectionBuilder:
        SECTIONS[kind] = (order, fn)
        return fn

    return register


def view_key(*values: Any) -> str:
    """The key of the view selected by these control values (as the page's script builds it)."""
    return "|".join(_key_part(v) for v in values)


def _key_part(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}" if abs(value - float(f"{value:g}")) < 1e-12 * max(1.0, abs(value)) else repr(value)
    return str(value)


def _product_names(products: ProductFolder) -> dict[str, list[str]]:
    out: dict[str, set[str]] = {}
    if not products.root.is_dir():
        return {}
    for kind_dir in sorted(p for p in products.root.iterdir() if p.is_dir()):
        for f in kind_dir.iterdir():
            if f.suffix in (".json", ".npz") and not f.name.startswith("."):
                out.setdefault(kind_dir.name, set()).add(f"{kind_dir.name}/{f.stem}")
    return {k: sorted(v) for k, v in out.items()}


def build_sections(run_folder: str | os.PathLike) -> list[Section]:
    """Every section of the run's page, in page order (registered kinds first, then the others' figures)."""
    from tippe_bif.explorer import sections as _builtin  # noqa: F401  (registers the shipped sections)

    products = ProductFolder(run_folder)
    names = _product_names(products)
    ordered = sorted(names, key=lambda k: (SECTIONS.get(k, (1000, None))[0], k))
    out: list[Section] = []
    for kind in ordered:
        if kind in SECTIONS:
            built = SECTIONS[kind][1](products, names[kind])
            if built is None:
                continue
            out.extend([built] if isinstance(built, Section) else built)
        else:
            out.append(_static_section(products, kind))
    return out


def _static_section(products: ProductFolder, kind: str) -> Section:
    """A kind with no interactive section: its figures of the run, as stored in figures/ (PNG)."""
    try:
        entries = products.json("figures")
    except (ProductError, ValueError):  # a run without a (readable) figure list shows no images
        entries = []
    stems = [e["stem"] for e in entries if str(e.get("renderer", "")).partition(":")[0] == kind]
    images = [f"figures/{s}.png" for s in stems if (products.run_folder / "figures" / f"{s}.png").is_file()]
    return Section(
        title=kind.replace("_", " "),
        text="No interactive view of this product yet: its static figures"
        + (" (figures/*.png)." if images else " are in figures/ (render with png among the formats)."),
        images=images,
    )


def explorer_page(run_folder: str | os.PathLike, record: dict[str, Any] | None = None) -> str:
    """The page of the run in `run_folder` as HTML text (deterministic: the same products give the same page).

    record: the run record (default: the folder's run.json), for the notes and the study shown."""
    from tippe_bif.explorer.page import page_html

    folder = Path(run_folder)
    if record is None:
        record = json.loads((folder / "run.json").read_text(encoding="utf-8"))
    return page_html(record, build_sections(folder))


def write_explorer(run_folder: str | os.PathLike) -> Path:
    """Write ``<run_folder>/index.html`` atomically; returns its path."""
    path = Path(run_folder) / INDEX
    write_text_atomic(path, explorer_page(run_folder))
    return path


__all__ = [
    "INDEX",
    "SECTIONS",
    "Control",
    "Section",
    "build_sections",
    "explorer_page",
    "section",
    "view_key",
    "write_explorer",
]
