"""The explorer page in a real browser: Debian's headless Chromium driven by Playwright (the system browser; nothing
is downloaded).  It opens the page of a small study run here, offline, with no console errors; moving the λ slider
and switching the law change the plotted data; hovering shows the readout; the screenshot is not blank.

Skipped only where Chromium or Playwright is absent, unless TIPPE_BIF_REQUIRE_BROWSER is set (CI sets it, after
installing Chromium), in which case their absence fails.
"""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from tippe_bif.execution import ExecutionSettings
from tippe_bif.study import load_study_text, run_study

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
STUDY = """\
name: browser
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, contensou]
lambdas: [0.9, 1.1]
compute: [phase_portraits]
numerics: {grid: [25, 21]}
output: {formats: [html], dpi: 40}
"""


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").is_file() else None


@pytest.fixture(scope="module")
def browser():
    required = bool(os.environ.get("TIPPE_BIF_REQUIRE_BROWSER"))
    exe = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if required:
            raise
        pytest.skip("playwright is not installed (pip install playwright; the browser is the system's Chromium)")
    if exe is None:
        if required:
            pytest.fail("TIPPE_BIF_REQUIRE_BROWSER is set but no chromium is installed (apt-get install chromium)")
        pytest.skip("no system Chromium (apt-get install chromium); .ci/run installs it")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def page_path(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("browser")
    run_study(load_study_text(STUDY, "browser.yaml"), out_dir=root, execution=ExecutionSettings(workers=1))
    return root / "browser" / "index.html"


PLOTTED = "JSON.stringify(document.getElementById('plot0').data.map(t => [t.name, t.x, t.y, t.z]))"
TITLE = "document.getElementById('plot0').layout.title.text"


def test_the_page_works_in_chromium(browser, page_path, tmp_path):
    from PIL import Image

    context = browser.new_context(viewport={"width": 1150, "height": 900}, offline=True)
    requests: list[str] = []
    context.on("request", lambda r: requests.append(r.url))
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(page_path.as_uri())
    page.wait_for_function("window.explorerReady === true", timeout=30000)
    assert page.evaluate(TITLE) == "viscous, λ = 0.9"
    before = page.evaluate(PLOTTED)

    slider = page.locator("#sec0 input[type=range]")
    slider.focus()
    page.keyboard.press("ArrowRight")  # as a person moves it: the next λ of the study
    assert page.locator("#sec0 output").inner_text() == "1.1"
    assert page.evaluate(TITLE) == "viscous, λ = 1.1"
    after = page.evaluate(PLOTTED)
    assert after != before

    page.locator("#sec0 select").select_option(label="Contensou-Zhuravlev")
    assert page.evaluate(TITLE) == "Contensou-Zhuravlev, λ = 1.1"
    contensou = page.evaluate(PLOTTED)
    assert contensou not in (before, after)
    names = page.evaluate("document.getElementById('plot0').data.map(t => t.name)")
    assert any("no-slip" in n for n in names)  # a law that does not conserve L: its organising curves

    # hover over the plot area: the readout of what is under the mouse (a grid point: W, Θ, growth rate, L)
    box = page.locator("#plot0 .nsewdrag").first.bounding_box()
    assert box is not None
    readouts = []
    for fx, fy in ((0.3, 0.5), (0.15, 0.2), (0.85, 0.8), (0.6, 0.35)):
        page.mouse.move(box["x"] + box["width"] * fx, box["y"] + box["height"] * fy)
        page.wait_for_selector("#plot0 .hovertext", timeout=5000)
        readouts.append(page.locator("#plot0 .hovertext").first.text_content() or "")
    assert all("W " in r and "Θ " in r for r in readouts), readouts
    assert any("growth rate" in r and "Jellett L" in r for r in readouts), readouts

    shot = page.locator("#sec0").screenshot(path=str(tmp_path / "explorer.png"))
    image = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=float)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert image.std() > 20  # not a blank page
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50  # curves, shading, text
    assert not errors, errors
    assert all(u.startswith("file://") for u in requests), requests  # nothing from the network
    context.close()
