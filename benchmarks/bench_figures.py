"""Benchmark: drawing the paper study's figures (PNG + PDF) from its stored products, and the start-up.

Contender: `tippe_bif.study.render.draw_figure` as `run` and `render` call it: the phase portraits, the overlays and
the comparison grid have fixed layouts (`tippe_bif.plots._layout`: margins from measured texts, no layout engine,
ticks and axis labels pinned), and PNGs are encoded from Agg's pixels (RGB, zlib level 3).
Baseline, in the same process and on the same figures: a constrained layout (found for the first format and kept
for the second, as draw_figure did before) and matplotlib's own PNG writer (RGBA, level 6).  The baseline still
profits from the pinned ticks and labels, so it is a little cheaper than the code before the fixed layouts
(commit 0111baf), which drew the 17 figures in 4.8-5.5 s of CPU here against 3.0-3.6 s now.
Serially, so that the numbers do not depend on the number of free cores (`run` and `render` also draw the
figures on several processes); CPU seconds of this process, best of interleaved rounds, per figure.
A further line: the PDFs with the hatched fills and the Jellett flow lines rasterised (the usual advice): measured
slower and larger here, so not used.  Also printed: the import time of the command line
(``python -c "import tippe_bif.cli"``), which does not load CasADi.

Needs results/paper/ (``tippe-bif run studies/paper.yaml``).
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUN = REPO / "results" / "paper"
FORMATS, DPI = ("png", "pdf"), 150


def baseline(entry) -> dict:
    """One figure under a constrained layout, saved by matplotlib alone."""
    from tippe_bif.plots import ProductFolder, renderer
    from tippe_bif.study.products import RENDER_MODULES

    fig = renderer(entry["renderer"], RENDER_MODULES)(ProductFolder(RUN), **entry["args"])
    fig.set_layout_engine("constrained")
    out = {}
    for k, fmt in enumerate(FORMATS):
        buf = io.BytesIO()
        metadata = {"pdf": {"CreationDate": None, "ModDate": None}, "png": {"Software": None}}[fmt]
        fig.savefig(buf, format=fmt, dpi=DPI, metadata=metadata)
        out[fmt] = buf.getvalue()
        if k == 0:
            fig.set_layout_engine("none")
    return out


def contender(entry) -> dict:
    from tippe_bif.study.render import draw_figure

    return draw_figure(str(RUN), entry["renderer"], entry["args"], list(FORMATS), DPI)


def kind(stem: str) -> str:
    return "grid" if stem == "comparison_grid" else ("overlay" if stem.startswith("comparison") else "portrait")


def per_figure_cpu(entries, rounds: int = 3) -> tuple[dict, dict, dict]:
    """Smallest CPU time of each figure for baseline and contender over interleaved rounds, and the file sizes."""
    best = {"baseline": {}, "now": {}}
    sizes = {"baseline": {f: 0 for f in FORMATS}, "now": {f: 0 for f in FORMATS}}
    for r in range(rounds):
        for e in entries:
            for name, fn in (("baseline", baseline), ("now", contender)):
                t0 = time.process_time()
                files = fn(e)
                dt = time.process_time() - t0
                best[name][e["stem"]] = min(best[name].get(e["stem"], float("inf")), dt)
                if r == 0:
                    for f in FORMATS:
                        sizes[name][f] += len(files[f])
    return best["baseline"], best["now"], sizes


def rasterised(entries) -> tuple[float, int, int]:
    """PDF only: vector as drawn, then with fills and line collections rasterised; CPU s and total bytes of each."""
    from matplotlib.collections import Collection

    from tippe_bif.plots import ProductFolder, renderer
    from tippe_bif.study.products import RENDER_MODULES
    from tippe_bif.study.render import figure_bytes

    products = ProductFolder(RUN)
    seconds, sizes = [0.0, 0.0], [0, 0]
    for e in entries:
        for k in (0, 1):
            fig = renderer(e["renderer"], RENDER_MODULES)(products, **e["args"])
            if k:
                for artist in fig.findobj(Collection):
                    artist.set_rasterized(True)
            t0 = time.process_time()
            sizes[k] += len(figure_bytes(fig, "pdf", DPI))
            seconds[k] += time.process_time() - t0
    return seconds[1] / seconds[0], sizes[0], sizes[1]


def import_seconds(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    runs = [
        float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout) for _ in range(3)
    ]
    return min(runs)


def main() -> None:
    entries = json.loads((RUN / "products" / "figures.json").read_text())
    contender(entries[0])  # warm-up: imports, fonts
    baseline(entries[0])
    old, new, sizes = per_figure_cpu(entries)
    for k in ("portrait", "overlay", "grid"):
        stems = [e["stem"] for e in entries if kind(e["stem"]) == k]
        if stems:
            o, n = sum(old[s] for s in stems) / len(stems), sum(new[s] for s in stems) / len(stems)
            print(f"{k:8s} x{len(stems):2d}: baseline {o:5.3f} s | now {n:5.3f} s per figure ({1 - n / o:4.0%} less)")
    o, n = sum(old.values()), sum(new.values())
    print(
        f"{len(entries)} figures x (png, pdf): baseline {o:5.2f} s CPU | now {n:5.2f} s CPU | "
        f"ratio {o / n:4.2f}x ({1 - n / o:.0%} less)"
    )
    print(
        "bytes, baseline -> now: "
        + ", ".join(f"{f} {sizes['baseline'][f] / 1e6:.2f} -> {sizes['now'][f] / 1e6:.2f} MB" for f in FORMATS)
    )
    slower, vector, raster = rasterised(entries)
    print(f"PDFs with rasterised fills and flow lines: {slower:4.2f}x the CPU time, {raster / vector:4.2f}x the bytes")
    cli, casadi = import_seconds("tippe_bif.cli"), import_seconds("casadi")
    print(f"import tippe_bif.cli: {cli:5.2f} s (import casadi alone: {casadi:5.2f} s; the CLI does not need it)")


if __name__ == "__main__":
    main()
