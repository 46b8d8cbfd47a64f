"""How result objects show themselves in a notebook: ``_repr_html_``, ``.plot(ax=None)`` and ``.to_frame()``.

The result types of the API inherit these mixins (or are these list/tuple types); this module imports nothing of
the package when it is imported, so the physics layers can use it without importing the edges.  What is drawn
comes from the figure functions of `tippe_bif.plots` (imported when called: the same styles as the studies'
figures); ``.to_frame()`` builds a pandas DataFrame (pandas: the optional extra ``frame``) with the columns and
units of the study's CSV of the same result (rows from the same row functions), less the columns an API call
has no value for (``eps`` of the curve tables: the averaged curves are per unit ε).

* `CurveList`: what ``equilibrium_branches``, ``nutation_boundaries``, ``organising_curves`` and
  ``lambda_continuation`` return (a list of ``CurveBranch``); table as ``equilibria.csv`` /
  ``lambda_continuation.csv``.
* `ChartDisplay`: the mixin of ``StabilityChart``, what ``stability_chart`` returns (it still unpacks as
  ``(loci, points)``); table as ``stability_chart.csv``.
* `CurveDisplay`, `LocusDisplay`: one ``CurveBranch`` or ``Locus`` shows itself as a list or chart of one.
* `RowDisplay`: a frozen dataclass result with ``as_row()`` (``Outcome``): one-row table as ``outcome_map.csv``.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

CURVE_COLUMNS = ("model", "lam", "L", "alpha", "mu", "rho", "eps", "amplitude", "kind", "branch", "point", "W",
                 "theta", "stable", "label")  # fmt: skip
CHART_COLUMNS = ("model", "lam", "locus", "locus_id", "note", "point", "alpha", "mu", "rho", "amplitude", "L",
                 "W", "theta", "stop_reason")  # fmt: skip


def pandas():
    """The pandas module, or an ImportError saying how to install it."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("to_frame() needs pandas: pip install 'tippe_bif[frame]' (or pip install pandas)") from None
    return pd


def figure_html(fig: Any, dpi: int = 90) -> str:
    """A Figure as an inline PNG <img> (for _repr_html_)."""
    from tippe_bif.plots._files import figure_bytes

    data = base64.b64encode(figure_bytes(fig, "png", dpi)).decode("ascii")
    return f"<img src='data:image/png;base64,{data}' alt='figure'/>"


def _table_html(rows: Sequence[Sequence[Any]], header: Sequence[str] | None = None) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header) if header else ""
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(v))}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table>{'<tr>' + head + '</tr>' if head else ''}{body}</table>"


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.6g}"
    return "" if v is None else str(v)


def _new_axes(ax, figsize=(6.4, 4.6)):
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def _ordered(frame: Any, order: Sequence[str]) -> Any:
    cols = [c for c in order if c in frame.columns] + [c for c in frame.columns if c not in order]
    return frame[cols]


class CurveList(list):
    """A list of traced curves (``CurveBranch``) that draws itself and turns into a table."""

    def _base(self, br: Any) -> dict[str, Any]:
        params = dict(getattr(br, "params", {}) or {})
        base: dict[str, Any] = {"model": getattr(br, "model", "")}
        for key in ("lam", "L", "alpha", "mu", "rho", "amplitude"):
            if key in params and not (key == "lam" and getattr(br, "lam", None) is not None):
                base[key] = params[key]
        return base

    def rows(self) -> list[dict[str, Any]]:
        """The tidy rows of every point, as the study's curve tables (``equilibria.csv``, ...)."""
        from tippe_bif.study.products._common import curve_rows

        out: list[dict[str, Any]] = []
        counters: dict = {}
        for br in self:
            coords = ("lam", "W", "theta") if getattr(br, "lam", None) is not None else ("W", "theta")
            points, _specials, _ends, _notes = curve_rows([br], self._base(br), coords, counters)
            out += points
        return out

    def to_frame(self) -> Any:
        """A pandas DataFrame, one row per traced point (columns and units as the study's CSV)."""
        pd = pandas()
        return _ordered(pd.DataFrame(self.rows()), CURVE_COLUMNS)

    def plot(self, ax=None) -> Any:
        """Draw the curves (solid stable, dashed unstable, special points labelled): Θ against λ for a
        λ-family, else in the (W, Θ) plane; on `ax` or a new Figure, which is returned."""
        from tippe_bif.plots import LAMBDA_LABEL, THETA_LABEL, W_LABEL
        from tippe_bif.plots._common import _draw_branches, _draw_special_points, _model_color

        fig, ax = _new_axes(ax)
        family = any(getattr(br, "lam", None) is not None for br in self)
        x = "lam" if family else "W"
        models: dict[str, list] = {}
        for br in self:
            models.setdefault(str(getattr(br, "model", "")), []).append(br)
        for k, (model, branches) in enumerate(models.items()):
            colour = "black" if len(models) == 1 and not family else _model_color(model, k)
            _draw_branches(ax, branches, x, "theta", color=colour)
            ax.autoscale_view()
            _draw_special_points(ax, branches, x, "theta", color=colour, skip=("EP",))
        ax.set_xlabel(LAMBDA_LABEL if family else W_LABEL)
        ax.set_ylabel(THETA_LABEL)
        kinds = sorted({str(getattr(br, "kind", "")) for br in self})
        ax.set_title(f"{', '.join(kinds) or 'no curves'} ({', '.join(models) or '-'})", fontsize=10)
        return fig

    def _repr_html_(self) -> str:
        rows = []
        for br in self:
            stable = [bool(s) for s in getattr(br, "stable", [])]
            labels = [sp.label for sp in getattr(br, "special_points", []) if sp.label != "EP"]
            rows.append(
                [
                    getattr(br, "kind", ""),
                    getattr(br, "model", ""),
                    len(stable),
                    f"{sum(stable)} of {len(stable)}",
                    ", ".join(labels),
                    " / ".join(getattr(br, "stop_reasons", []) or []),
                ]
            )
        table = _table_html(rows, ["kind", "model", "points", "stable", "special points", "stop reasons"])
        return f"<div><p>{len(self)} traced curve(s)</p>{table}{figure_html(self.plot()) if len(self) else ''}</div>"


class ChartDisplay:
    """For the result of ``stability_chart`` (`tippe_bif.analysis.curves.StabilityChart`, which has ``law``,
    ``loci``, ``points`` and ``params``): a table as ``stability_chart.csv``, a drawing and an HTML summary."""

    law: str
    loci: list
    points: list
    params: Mapping[str, Any]

    def rows(self) -> list[dict[str, Any]]:
        """One row per locus point, as ``stability_chart.csv`` (the same row function)."""
        import numpy as np

        from tippe_bif.study.products._common import locus_rows

        docs = [
            {
                "label": str(lc.label),
                "note": getattr(lc, "note", ""),
                "stop_reasons": list(getattr(lc, "stop_reasons", []) or []),
                **{a: np.asarray(getattr(lc, a), dtype=float) for a in ("lam", "L", "W", "theta")},
            }
            for lc in self.loci
        ]
        top = {k: self.params[k] for k in ("alpha", "mu", "rho", "amplitude") if k in self.params}
        return locus_rows(docs, self.law, top)[0]

    def to_frame(self) -> Any:
        return _ordered(pandas().DataFrame(self.rows()), CHART_COLUMNS)

    def plot(self, ax=None) -> Any:
        """The (λ, L) chart (as the study's stability_chart figure): loci and codimension-2 points."""
        from tippe_bif.plots.stability_chart import stability_chart

        top = {k: self.params[k] for k in ("alpha", "mu", "rho") if k in self.params}
        lam_range = self.params.get("lam_range")
        return stability_chart(self.loci, points=self.points, lam_range=lam_range, title=self.law, ax=ax, **top)

    def _repr_html_(self) -> str:
        rows = [[lo.label, len(lo.lam), getattr(lo, "note", "")] for lo in self.loci]
        pts = ", ".join(f"{p.label} (λ = {float(p.lam):.5g}, L = {float(p.L):.5g})" for p in self.points)
        return (
            f"<div><p>stability chart of {html.escape(self.law)}: {len(self.loci)} loci; "
            f"codimension-2 points: {html.escape(pts) or 'none'}</p>"
            f"{_table_html(rows, ['locus', 'points', 'note'])}{figure_html(self.plot()) if self.loci else ''}</div>"
        )


class RowDisplay:
    """For a frozen dataclass result with ``as_row()``: an HTML table of its fields and a one-row DataFrame."""

    def as_row(self) -> dict[str, Any]:  # pragma: no cover - provided by the dataclass
        raise NotImplementedError

    def to_frame(self) -> Any:
        return pandas().DataFrame([self.as_row()])

    def _repr_html_(self) -> str:
        row = self.as_row()
        return f"<div><p>{type(self).__name__}</p>{_table_html(list(row.items()), ['field', 'value'])}</div>"


class CurveDisplay:
    """One traced curve (``CurveBranch``): displayed, drawn and tabulated as a `CurveList` of one."""

    def to_frame(self) -> Any:
        return CurveList([self]).to_frame()

    def plot(self, ax=None) -> Any:
        return CurveList([self]).plot(ax)

    def _repr_html_(self) -> str:
        return CurveList([self])._repr_html_()


@dataclass(frozen=True)
class _ChartOfOne(ChartDisplay):
    """A chart holding one locus and no points (what a single `Locus` shows itself as)."""

    law: str
    loci: list
    points: list
    params: Mapping[str, Any]


class LocusDisplay:
    """One locus of the (λ, L) chart (``Locus``): displayed, drawn and tabulated as a chart of one."""

    def _chart(self) -> _ChartOfOne:
        return _ChartOfOne("", [self], [], {})

    def to_frame(self) -> Any:
        return self._chart().to_frame()

    def plot(self, ax=None) -> Any:
        return self._chart().plot(ax)

    def _repr_html_(self) -> str:
        return self._chart()._repr_html_()
