"""Benchmark: the paper study from a fresh process, figures included, against a grid-contour baseline.

tippe_bif: `tippe-bif run studies/paper.yaml` in a new Python process (imports, 36 work units -- phase portraits,
equilibria and the comparison for 3 laws x 4 lambda, each curve traced by continuation to ~1e-12 -- and 34 figures,
PNG and PDF at 150 dpi), into a fresh temporary folder so that no unit comes from a cache.

Baseline (issue 10): 12 panels contoured on an 800 x 800 grid of the seed's numpy closed form, also in a new
process: for each (law, lambda) the growth rate of the nutation and Jellett's L are evaluated on the grid
(`numpy_closed_form` of bench_averaged_vs_numpy; the seed has no closed form for Contensou friction, so its panels
reuse the viscous one: the cost, not the picture, is compared), the sign of the rate filled and the level curves
of L drawn, and the 12-panel figure saved as PNG and PDF at 150 dpi.  Its curves are only as accurate as the grid
(~1e-4 here, see bench_curves.py).  Goal of issue 10: ratio <= 2.5.

Both run as subprocesses, best of interleaved runs; the machine's load moves both.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
STUDY = HERE.parent / "studies" / "paper.yaml"

BASELINE = r"""
import sys
sys.path.insert(0, {here!r})
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from bench_averaged_vs_numpy import numpy_closed_form

n = 800
W, T = np.meshgrid(np.linspace(-5, 5, n), np.linspace(0.05, 3.0916, n))
fig, axes = plt.subplots(4, 3, figsize=(12, 14), sharex=True, sharey=True)
with np.errstate(all="ignore"):
    for col, law in enumerate(("viscous", "dry", "contensou")):
        for row, lam in enumerate((0.6, 0.9, 1.1, 1.5)):
            rates = numpy_closed_form("dry" if law == "dry" else "viscous", W, T, lam=lam)
            u = W * np.cos(T) - 1 / W
            L = (W - np.cos(T) / W) - 0.2 * u
            ax = axes[row, col]
            ax.contourf(W, T, np.sign(rates["c"]), levels=[-2, 0, 2], colors=["white", "0.85"])
            ax.contour(W, T, L, levels=np.linspace(-4, 4, 17), colors="0.5", linewidths=0.5)
            ax.contour(W, T, rates["c"], levels=[0], colors="purple")
            ax.set_title(f"{{law}}, lam = {{lam}}")
for ext in ("png", "pdf"):
    fig.savefig({out!r} + "." + ext, dpi=150)
"""


def run_study(folder: Path) -> float:
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "tippe_bif", "run", str(STUDY), "--out", str(folder), "--workers", "1", "-q"]
    subprocess.run(cmd, check=True)
    seconds = time.perf_counter() - t0
    record = json.loads((folder / "paper" / "run.json").read_text())
    assert record["execution"]["units_from_cache"] == 0, "a unit came from a cache"
    return seconds


def run_baseline(folder: Path) -> float:
    script = BASELINE.format(here=str(HERE), out=str(folder / "baseline"))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", script], check=True)
    return time.perf_counter() - t0


def main(repeats: int = 2) -> None:
    best = {"study": float("inf"), "baseline": float("inf")}
    for k in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            best["study"] = min(best["study"], run_study(Path(tmp, f"study{k}")))
            best["baseline"] = min(best["baseline"], run_baseline(Path(tmp)))
    print(f"paper study (fresh process, --workers 1, 34 figures): {best['study']:.2f} s")
    print(f"baseline (fresh process, 12 panels on an 800^2 numpy grid, PNG + PDF): {best['baseline']:.2f} s")
    print(f"ratio study / baseline = {best['study'] / best['baseline']:.2f}  (goal <= 2.5)")


if __name__ == "__main__":
    main()
