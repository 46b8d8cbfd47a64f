"""Benchmark: drawing the paper study's figures (PNG + PDF) from its stored products, and the start-up.

Baseline, in the same process: the figures drawn as before the data-product refactor -- a constrained layout
recomputed for every format.  Contender: `tippe_bif.study.render.draw_figure` (the layout found for the first
format kept for the second), serially, so that the numbers do not depend on the number of free cores (`run` and
`render` also draw the figures on several processes).  A third line: the contender with the hatched fills and the
Jellett flow lines rasterised in the PDF (the usual advice): measured slower and larger here, so not used.
Times are CPU seconds of this process (the machine may be shared).
Also printed: the import time of the command line (``python -c "import tippe_bif.cli"``), which no longer loads
CasADi.

Needs results/paper/ (``tippe-bif run studies/paper.yaml``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUN = REPO / "results" / "paper"


def baseline(entries, formats=("png", "pdf"), dpi=150) -> float:
    from tippe_bif.plots import ProductFolder, renderer
    from tippe_bif.study.render import figure_bytes

    products = ProductFolder(RUN)
    t0 = time.process_time()
    for e in entries:
        fig = renderer(e["renderer"])(products, **e["args"])
        for artist in fig.findobj():
            if hasattr(artist, "set_rasterized"):
                artist.set_rasterized(False)
        for fmt in formats:
            fig.set_layout_engine("constrained")
            figure_bytes(fig, fmt, dpi)
    return time.process_time() - t0


def rasterised(entries, dpi=150) -> tuple[float, int, int]:
    """PDF only: vector as drawn, then with fills and line collections rasterised; CPU s and total bytes of each."""
    from matplotlib.collections import Collection

    from tippe_bif.plots import ProductFolder, renderer
    from tippe_bif.study.render import figure_bytes

    products = ProductFolder(RUN)
    seconds, sizes = [0.0, 0.0], [0, 0]
    for e in entries:
        for k in (0, 1):
            fig = renderer(e["renderer"])(products, **e["args"])
            if k:
                for artist in fig.findobj(Collection):
                    artist.set_rasterized(True)
            t0 = time.process_time()
            sizes[k] += len(figure_bytes(fig, "pdf", dpi))
            seconds[k] += time.process_time() - t0
    return seconds[1] / seconds[0], sizes[0], sizes[1]


def contender(entries, formats=("png", "pdf"), dpi=150) -> float:
    from tippe_bif.study.render import draw_figure

    t0 = time.process_time()
    for e in entries:
        draw_figure(str(RUN), e["renderer"], e["args"], list(formats), dpi)
    return time.process_time() - t0


def import_seconds(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    runs = [
        float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout) for _ in range(3)
    ]
    return min(runs)


def main() -> None:
    entries = json.loads((RUN / "products" / "figures.json").read_text())
    contender(entries[:1])  # warm-up: fonts, caches
    old, new = baseline(entries), contender(entries)
    print(
        f"{len(entries)} figures x (png, pdf): baseline {old:6.2f} s CPU | now {new:6.2f} s CPU | ratio {old / new:4.2f}x"
    )
    slower, vector, raster = rasterised(entries)
    print(f"PDFs with rasterised fills and flow lines: {slower:4.2f}x the CPU time, {raster / vector:4.2f}x the bytes")
    cli, casadi = import_seconds("tippe_bif.cli"), import_seconds("casadi")
    print(f"import tippe_bif.cli: {cli:5.2f} s (import casadi alone: {casadi:5.2f} s; the CLI no longer needs it)")


if __name__ == "__main__":
    main()
