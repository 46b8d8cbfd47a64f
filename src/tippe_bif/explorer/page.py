"""The explorer's page: HTML, style and script around the sections' data (see `tippe_bif.explorer`).

The page embeds plotly.js from the installed ``plotly`` package (``package_data/plotly.min.js``; the Python side
of that package is not used) and the sections as one JSON document; its small script builds the controls and
draws the selected view of each section with ``Plotly.react``.  Nothing is fetched: the page opens offline.
"""

from __future__ import annotations

import html
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tippe_bif.explorer import Section

PLOTLY_JS = ("plotly", "package_data/plotly.min.js")


class ExplorerUnavailable(RuntimeError):
    """The plotting library's JavaScript is not installed (the ``plotly`` package)."""


def plotly_js() -> str:
    """plotly.min.js as shipped in the PyPI ``plotly`` package."""
    import importlib.util

    spec = importlib.util.find_spec(PLOTLY_JS[0])
    if spec is None or not spec.submodule_search_locations:
        raise ExplorerUnavailable("the html explorer needs the 'plotly' package (pip install plotly)")
    path = Path(next(iter(spec.submodule_search_locations))) / PLOTLY_JS[1]
    if not path.is_file():
        raise ExplorerUnavailable(f"the plotly package has no {PLOTLY_JS[1]} (reinstall plotly)")
    return path.read_text(encoding="utf-8")


STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1100px;padding:0 1em 3em;
color:#222}
h1{font-size:1.5em;margin:.8em 0 .2em}h2{font-size:1.2em;margin:1.6em 0 .3em;border-bottom:1px solid #ccc}
.controls{display:flex;flex-wrap:wrap;gap:1.2em;align-items:center;margin:.4em 0}
.controls label{display:flex;gap:.4em;align-items:center}.controls input[type=range]{width:16em}
.plot{width:100%;min-height:480px}.msg{color:#a33}.txt{color:#444;margin:.2em 0}
table{border-collapse:collapse;font-size:.88em;margin:.5em 0}td,th{border:1px solid #ccc;padding:.15em .5em;
text-align:left;vertical-align:top}pre{background:#f6f6f6;padding:.6em;overflow:auto;font-size:.85em}
img{max-width:100%}nav a{margin-right:1em}
"""

SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("explorer-data").textContent);
  function el(tag, attrs, text) {
    var e = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) { e.setAttribute(k, attrs[k]); });
    if (text !== undefined) e.textContent = text;
    return e;
  }
  function copy(x) { return JSON.parse(JSON.stringify(x)); } // plotly keeps and mutates what it is given
  function table(t) {
    var tab = el("table"), head = el("tr");
    t.columns.forEach(function (c) { head.appendChild(el("th", {}, c)); });
    tab.appendChild(head);
    t.rows.forEach(function (r) {
      var tr = el("tr");
      r.forEach(function (v) { tr.appendChild(el("td", {}, v === null ? "" : String(v))); });
      tab.appendChild(tr);
    });
    return tab;
  }
  var root = document.getElementById("sections"), nav = document.getElementById("nav");
  D.sections.forEach(function (s, si) {
    var box = el("section", {id: "sec" + si, "class": "sec"});
    box.appendChild(el("h2", {}, s.title));
    var link = el("a", {href: "#sec" + si}, s.title);
    nav.appendChild(link);
    if (s.text) box.appendChild(el("p", {"class": "txt"}, s.text));
    var state = s.controls.map(function () { return 0; });
    var ctl = el("div", {"class": "controls"}), msg = el("p", {"class": "msg"});
    var plot = el("div", {"class": "plot", id: "plot" + si});
    function draw() {
      var key = s.controls.map(function (c, ci) { return c.values[state[ci]]; }).join("|");
      var v = s.views[key];
      if (!v) { msg.textContent = "no data for this choice"; Plotly.purge(plot); return; }
      msg.textContent = "";
      var layout = Object.assign(copy(s.layout), copy(v.layout || {}));
      Plotly.react(plot, copy(v.data), layout, {responsive: true, displaylogo: false});
    }
    s.controls.forEach(function (c, ci) {
      var lab = el("label", {}, c.label);
      if (c.kind === "slider") {
        var inp = el("input", {type: "range", min: 0, max: c.values.length - 1, step: 1, value: 0,
                               "data-control": c.name});
        var out = el("output", {}, c.labels[0]);
        inp.addEventListener("input", function () {
          state[ci] = +inp.value; out.textContent = c.labels[state[ci]]; draw();
        });
        lab.appendChild(inp); lab.appendChild(out);
      } else {
        var sel = el("select", {"data-control": c.name});
        c.labels.forEach(function (t, k) { sel.appendChild(el("option", {value: k}, t)); });
        sel.addEventListener("change", function () { state[ci] = +sel.value; draw(); });
        lab.appendChild(sel);
      }
      ctl.appendChild(lab);
    });
    if (Object.keys(s.views).length) {
      box.appendChild(ctl); box.appendChild(msg); box.appendChild(plot);
    }
    (s.images || []).forEach(function (src) { box.appendChild(el("img", {src: src, alt: src})); });
    if (s.table) box.appendChild(table(s.table));
    root.appendChild(box);
    if (Object.keys(s.views).length) draw();
  });
  window.explorerReady = true;
})();
"""


def _json_script(data: Any) -> str:
    # "</" would end the script element early; JSON allows the escaped form
    return json.dumps(data, ensure_ascii=False, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")


def _notes_table(notes: Sequence[str]) -> str:
    if not notes:
        return "<p>The run recorded no notes.</p>"
    rows = "".join(f"<tr><td>{i + 1}</td><td>{html.escape(str(n))}</td></tr>" for i, n in enumerate(notes))
    return f"<table><tr><th>#</th><th>note</th></tr>{rows}</table>"


def page_html(record: Mapping[str, Any], sections: Sequence[Section]) -> str:
    """The whole page: the run record's study, notes and versions, and the sections."""
    import yaml

    study = record.get("study", {}) or {}
    name = str(study.get("name", "study"))
    description = str(study.get("description", "") or "")
    data = {
        "sections": [
            {
                "title": s.title,
                "text": s.text,
                "controls": [c.as_data() for c in s.controls],
                "layout": s.layout,
                "views": s.views,
                "table": s.table,
                "images": list(s.images),
            }
            for s in sections
        ]
    }
    study_text = yaml.safe_dump(study, sort_keys=False, allow_unicode=True, width=110)
    version = html.escape(str(record.get("tippe_bif_version", "")))
    source = html.escape(str(record.get("study_file", "")))
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>tippe_bif: {html.escape(name)}</title><style>{STYLE}</style>"
        f"<script>{plotly_js()}</script></head><body>"
        f"<h1>tippe_bif study “{html.escape(name)}”</h1><p class='txt'>{html.escape(description)}</p>"
        "<p class='txt'>Drawn from the run's stored data products (products/); hover for values, click legend "
        "entries to hide or show curves, drag to zoom (double-click to reset).</p>"
        "<nav id='nav'></nav><div id='sections'></div>"
        f"<h2 id='notes'>Notes of the run</h2>{_notes_table(record.get('notes', []) or [])}"
        f"<h2 id='study'>The study as run</h2><p class='txt'>from {source}, tippe_bif {version}</p>"
        f"<pre>{html.escape(study_text)}</pre>"
        f"<script type='application/json' id='explorer-data'>{_json_script(data)}</script>"
        f"<script>{SCRIPT}</script></body></html>\n"
    )
