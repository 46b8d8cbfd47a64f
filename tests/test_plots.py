"""The figure functions: structure (axes, labels, legends), clean data (no NaN drawn), styles that tell stable
from unstable, annotations of special points, and that each renders to a real PNG."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.quiver import Quiver

from tippe_bif import plots
from tippe_bif.plots.boundary_topology import boundary_topology

SMALL_GRID = (60, 48)
WINDOW = plots.DEFAULT_WINDOW


# ------------------------------------------------------------------------------------------ test doubles
@dataclass
class FakeSpecialPoint:
    """Test double of the continuation's special point (label, W, theta, test_value; lam in λ-families)."""

    label: str
    W: float
    theta: float
    test_value: float = 0.0
    lam: float = float("nan")


@dataclass
class FakeBranch:
    """Test double of the continuation's branch object: only the attributes the plots may read."""

    W: np.ndarray
    theta: np.ndarray
    stable: np.ndarray
    special_points: list = field(default_factory=list)
    stop_reasons: list = field(default_factory=lambda: ["left window"])
    lam: np.ndarray | None = None


def closed_form_rolling(lam, alpha=0.2, window=WINDOW, n=300):
    """The rolling curve U = 0 in closed form, W^2 = 1 / ((1 - lam) cos Theta + lam alpha), as fake branches."""
    T = np.linspace(window[2], window[3], n)
    with np.errstate(invalid="ignore", divide="ignore"):
        W = 1.0 / np.sqrt((1 - lam) * np.cos(T) + lam * alpha)
    ok = np.isfinite(W) & (W < window[1])
    T, W = T[ok], W[ok]
    stable = T < 1.6  # arbitrary, only to have both kinds
    k = int(np.argmin(np.abs(T - 1.6)))
    right = FakeBranch(W, T, stable, [FakeSpecialPoint("HB", W[k], T[k]), FakeSpecialPoint("EP", W[-1], T[-1])])
    left = FakeBranch(-W, T.copy(), stable.copy(), [FakeSpecialPoint("LP", -W[k // 2], T[k // 2])])
    return [right, left]


def fake_boundary():
    T = np.linspace(0.3, 2.8, 80)
    W = 0.6 + 0.2 * np.sin(T)
    W[40] = np.nan  # a gap the plot must bridge by splitting, not by drawing NaN
    return [FakeBranch(W, T, np.ones_like(T, dtype=bool), [FakeSpecialPoint("BP", W[10], T[10])])]


def field_inputs(model, lam, grid=SMALL_GRID, window=WINDOW, alpha=0.2):
    """What a stored portrait product gives the figure: the averaged field on a grid (computed here by the
    product's own work unit, the figures never call the model), the law's title and whether L is conserved."""
    from tippe_bif.model.friction import get_friction_law
    from tippe_bif.study.products.portraits import averaged_field

    law = get_friction_law(model)
    field = averaged_field(
        model, lam=lam, alpha=alpha, mu=2.25, rho=0.07, window=list(window), grid=list(grid), amplitude="paper"
    )
    return {"field": field, "conserves_jellett": not law.has_pivot_torque, "model_title": law.title}


# ------------------------------------------------------------------------------------------ checks
def all_lines(fig):
    return [ln for ax in fig.axes for ln in ax.get_lines()]


def assert_finite_lines(fig):
    lines = all_lines(fig)
    assert lines
    for ln in lines:
        xy = np.asarray(ln.get_xydata(), dtype=float)
        assert xy.size and np.isfinite(xy).all(), ln


def texts(fig):
    out = [t.get_text() for ax in fig.axes for t in ax.texts]
    out += [t.get_text() for t in fig.texts]
    return out


def assert_png(fig, path):
    fig.savefig(path, dpi=60)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 5000
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.std() > 0.01  # not a blank canvas


def styles_of(fig, color):
    from matplotlib.colors import to_rgba

    return {
        str(ln.get_linestyle())
        for ln in all_lines(fig)
        if to_rgba(ln.get_color()) == to_rgba(color) and len(ln.get_xydata()) > 1
    }


# ------------------------------------------------------------------------------------------ tests
def test_phase_portrait_viscous(tmp_path):
    fig = plots.phase_portrait(
        None,
        "viscous",
        lam=0.9,
        window=WINDOW,
        equilibria=closed_form_rolling(0.9),
        boundaries=fake_boundary(),
        **field_inputs("viscous", 0.9),
    )
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_xlabel() == plots.W_LABEL and ax.get_ylabel() == plots.THETA_LABEL
    assert "λ = 0.9" in ax.get_title() and "α = 0.2" in ax.get_title() and "viscous" in ax.get_title()
    assert_finite_lines(fig)
    assert styles_of(fig, "black") >= {"-", "--"}  # stable solid, unstable dashed
    t = texts(fig)
    assert {"HB", "LP", "BP"} <= set(t) and "EP" not in t  # EP marked only
    legend = [x.get_text() for x in ax.get_legend().get_texts()]
    assert "c grows" in legend and "equilibria, stable" in legend and "equilibria, unstable" in legend
    assert "U = 0 (rolling)" not in legend  # equilibria given: the rolling curve is not repeated
    assert ax.collections  # shading, Jellett curves, arrows
    assert any(isinstance(c, Quiver) for c in ax.collections)
    assert_png(fig, tmp_path / "portrait.png")


def test_stable_unstable_pieces_join():
    x = np.arange(8.0)
    flags = [True, True, True, False, False, True, True, True]
    y = x.copy()
    y[6] = np.nan
    runs = list(plots._finite_runs(x, y, flags=flags))
    assert [f for f, _ in runs] == [True, False, True, True]
    assert list(runs[0][1]) == [0, 1, 2, 3] and list(runs[1][1]) == [3, 4, 5]  # shared junction points
    assert all(np.isfinite(y[idx]).all() for _, idx in runs)


def test_rolling_curve_matches_closed_form_when_no_equilibria():
    lam, alpha = 0.9, 0.2
    fig = plots.phase_portrait(
        None, "viscous", lam=lam, alpha=alpha, **field_inputs("viscous", lam, grid=(120, 100)), flow="none"
    )
    ax = fig.axes[0]
    assert "U = 0 (rolling)" in [x.get_text() for x in ax.get_legend().get_texts()]
    pts = np.vstack([ln.get_xydata() for ln in ax.get_lines() if len(ln.get_xydata()) > 1])
    W, T = pts[:, 0], pts[:, 1]
    expected = 1 / np.sqrt((1 - lam) * np.cos(T) + lam * alpha)
    assert np.allclose(np.abs(W), expected, rtol=0.02)
    assert (W > 0).any() and (W < 0).any()
    assert not np.any(np.abs(W) < 0.5)  # no false contour along the singular line W = 0
    assert_finite_lines(fig)


def test_contensou_uses_arrows_not_jellett_curves():
    fig = plots.phase_portrait(None, "contensou", lam=1.1, **field_inputs("contensou", 1.1))
    ax = fig.axes[0]
    assert any(isinstance(c, Quiver) for c in ax.collections)
    assert "direction of (dW, dΘ)" in [x.get_text() for x in ax.get_legend().get_texts()]
    with pytest.raises(ValueError, match="Jellett"):
        plots.phase_portrait(None, "contensou", lam=1.1, **field_inputs("contensou", 1.1), flow="jellett")


def test_phase_portrait_into_given_axes_and_deterministic():
    def render():
        fig = Figure(figsize=(4, 3))
        ax = fig.add_subplot()
        out = plots.phase_portrait(ax, "dry", lam=1.1, **field_inputs("dry", 1.1), legend=False)
        assert out is fig and ax.get_legend() is None
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=50)
        return buf.getvalue()

    assert render() == render()


def test_comparison_grid(tmp_path):
    models, lams = ["viscous", "dry", "contensou"], [0.6, 0.9, 1.1, 1.5]
    data = {
        (m, lam): dict(**field_inputs(m, lam, grid=(40, 32)), flow="none", rolling_curve=True)
        for m in models
        for lam in lams
    }
    del data[("dry", 1.5)]  # a missing cell is left blank, not an error
    fig = plots.comparison_grid(data, models, lams)
    assert len(fig.axes) == 12
    w, h = fig.get_size_inches()
    assert w == pytest.approx(3.2 * 3) and h == pytest.approx(2.6 * 4, abs=1.0)
    grid = np.array(fig.axes).reshape(4, 3)
    assert all(ax.get_xlabel() for ax in grid[-1]) and all(ax.get_ylabel() for ax in grid[:, 0])
    assert not grid[0, 1].get_xlabel() and not grid[1, 1].get_ylabel()  # shared: inner labels dropped
    assert [ax.get_title() for ax in grid[0]] == ["viscous", "dry (Coulomb)", "Contensou-Zhuravlev"]
    assert {f"λ = {lam:g}" for lam in lams} <= set(texts(fig)) and "not computed" in texts(fig)
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    assert_finite_lines(fig)
    assert_png(fig, tmp_path / "grid.png")


def test_overlay_models(tmp_path):
    data = {
        m: {"equilibria": closed_form_rolling(lam), "boundaries": fake_boundary()}
        for m, lam in (("viscous", 0.9), ("dry", 0.95), ("contensou", 1.0))
    }
    titles = {"viscous": "viscous", "dry": "dry (Coulomb)", "contensou": "Contensou-Zhuravlev"}  # as stored
    fig = plots.overlay_models(0.9, data, alpha=0.2, mu=2.25, rho=0.07, titles=titles)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_xlabel() and ax.get_ylabel() and "λ = 0.9" in ax.get_title()
    assert_finite_lines(fig)
    for m in data:
        assert styles_of(fig, plots.MODEL_COLORS[m]) >= {"-", "--"}
    legend_texts = {t.get_text() for t in ax.get_legend().get_texts()}
    assert {"viscous", "dry (Coulomb)", "Contensou-Zhuravlev"} <= legend_texts
    # each law's nutation boundary has its own legend entry and line style (not only a colour)
    boundary_entries = [h for h in ax.get_legend().legend_handles if h.get_label().startswith("nutation boundary, ")]
    assert {h.get_label() for h in boundary_entries} == {f"nutation boundary, {t}" for t in titles.values()}
    assert len({str(h._unscaled_dash_pattern) for h in boundary_entries}) == 3  # three different dash patterns
    assert texts(fig).count("LP") == 1  # the same point of three models: labelled once, not stacked
    assert len(set(plots.MODEL_COLORS.values())) == len(plots.MODEL_COLORS)  # one colour per law
    assert_png(fig, tmp_path / "overlay.png")


def fake_lambda_family(shift):
    lam = np.linspace(0.6, 1.5, 60)
    theta = np.clip(np.pi * (lam - 0.8 - shift) / 0.5, 0.0, np.pi)
    W = 1.5 + 0.5 * lam
    stable = (lam < 0.8 + shift) | (lam > 1.3 + shift)
    sps = [FakeSpecialPoint("BP", W[k], theta[k], lam=lam[k]) for k in (int(np.argmax(~stable)),)]
    sps.append(FakeSpecialPoint("HB", W[40], theta[40], lam=lam[40]))
    return [FakeBranch(W, theta, stable, sps, lam=lam)]


def test_bifurcation_diagram(tmp_path):
    fig = plots.bifurcation_diagram(
        {"viscous": fake_lambda_family(0.0), "dry": fake_lambda_family(0.05)},
        L=1.2,
        lam_range=(0.6, 1.5),
        alpha=0.2,
        mu=2.25,
        rho=0.07,
    )
    assert len(fig.axes) == 2
    ax_t, ax_w = fig.axes
    assert ax_t.get_ylabel() == plots.THETA_LABEL and ax_w.get_ylabel() == plots.W_LABEL
    assert ax_w.get_xlabel() == plots.LAMBDA_LABEL
    assert ax_t.get_xlim() == pytest.approx((0.6, 1.5))
    assert_finite_lines(fig)
    assert styles_of(fig, plots.MODEL_COLORS["viscous"]) >= {"-", "--"}
    assert {"BP", "HB"} <= set(texts(fig))
    assert "L = 1.2" in fig.get_suptitle()
    assert_png(fig, tmp_path / "bif.png")


def test_stability_chart(tmp_path):
    lam = np.linspace(0.6, 1.5, 30)
    loci = [
        {"label": "BP Θ=0", "lam": lam, "L": 1 + lam},
        {"label": "BP Θ=π", "lam": lam, "L": 3 - lam},
        type("Locus", (), {"label": "LP", "lam": lam, "L": 2 + 0.1 * np.sin(lam * 5)})(),
        {"label": "HB", "lam": lam, "L": np.where(lam > 1.4, np.nan, 1.5 + 0.2 * lam)},
    ]
    points = [{"label": "BT", "lam": 1.0, "L": 2.0}, {"label": "CP", "lam": 1.2, "L": 1.9}]
    regions = [{"text": "inverts", "lam": 0.8, "L": 2.6}]
    fig = plots.stability_chart(loci, points=points, regions=regions, lam_range=(0.6, 1.5))
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_xlabel() == plots.LAMBDA_LABEL and ax.get_ylabel()
    assert_finite_lines(fig)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["BP Θ=0", "BP Θ=π", "LP", "HB"]
    assert {"BT", "CP", "inverts"} <= set(texts(fig))
    bp = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith("BP")]
    assert len({str(ln.get_linestyle()) for ln in bp}) == 2  # two BP loci told apart
    assert_png(fig, tmp_path / "chart.png")


def test_time_series(tmp_path):
    t = np.linspace(0, 50, 2000)
    slow = 0.3 + 2.5 * (1 - np.exp(-t / 20))
    full = {"theta": slow + 0.05 * np.sin(15 * t), "c": 0.05 + 0 * t, "E": 2 - 0.01 * t, "L": 1.3 + 1e-6 * t}
    full["c"][100] = np.nan
    ta = t[::50]
    avg = {"theta": slow[::50], "c": 0.05 + 0 * ta}
    fig = plots.time_series(t, full, averaged=avg, t_averaged=ta, title="validation, viscous, λ = 1.1")
    assert len(fig.axes) == 4
    assert all(ax.get_ylabel() for ax in fig.axes) and fig.axes[-1].get_xlabel() == plots.TIME_LABEL
    assert fig.axes[0].get_ylabel() == "Θ (rad)"
    assert_finite_lines(fig)
    s0 = {(str(ln.get_linestyle()), ln.get_linewidth()) for ln in fig.axes[0].get_lines()}
    assert len(s0) == 2  # full and averaged drawn in two styles
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["full equations", "averaged"]
    assert_png(fig, tmp_path / "ts.png")


def test_boundary_family(tmp_path):
    family = [(lam, fake_boundary()) for lam in (0.6, 1.0, 1.5)]
    fig = plots.boundary_family(family, model="viscous", window=WINDOW, alpha=0.2, mu=2.25, rho=0.07)
    ax = fig.axes[0]
    assert ax.get_xlabel() and ax.get_ylabel()
    lines = ax.get_lines()
    assert len(lines) == 3 and len({tuple(line.get_color()) for line in lines}) == 3  # one colour per lam
    for line in lines:
        assert np.all(np.isfinite(line.get_xydata()))
    assert_png(fig, tmp_path / "family.png")


def test_boundary_topology(tmp_path):
    @dataclass
    class Tr:
        lam: float
        W: float
        theta: float
        kind: str = "saddle"

    @dataclass
    class Tip:
        lam: np.ndarray
        W: np.ndarray
        theta: np.ndarray

    s = np.linspace(-1, 1, 41)
    tips = [Tip(1.0 - 0.2 * s**2, 0.4 + 0 * s, 1.5 + s), Tip(1.0 - 0.2 * s**2, -0.4 + 0 * s, 1.5 + s)]
    tips[0].lam[5] = np.nan  # a gap is skipped, not drawn
    topology = {
        "model": "viscous",
        "lam_range": (0.6, 1.5),
        "tip_curves": tips,
        "transitions": [Tr(1.0, 0.4, 1.5), Tr(1.0, -0.4, 1.5)],
    }
    boundary = fake_boundary()
    fig = boundary_topology(topology, {0.97: boundary, 1.0: boundary, 1.03: boundary}, alpha=0.2)
    assert len(fig.axes) == 2  # the (lam, Theta) plane and one zoom for the one distinct lam*
    top, zoom = fig.axes
    assert top.get_xlabel() == plots.LAMBDA_LABEL and zoom.get_xlabel() == plots.W_LABEL
    assert "λ* = 1.000000" in " ".join(t.get_text() for t in top.texts)
    assert_finite_lines(fig)
    assert_png(fig, tmp_path / "topology.png")
    empty = boundary_topology({"model": "dry", "lam_range": (0.6, 1.5), "tip_curves": [], "transitions": []}, {})
    assert len(empty.axes) == 1 and "no transition" in " ".join(t.get_text() for t in empty.axes[0].texts)


# ------------------------------------------------------------------------------------------ fixed layouts
def drawn_tick_labels(axis):
    """The tick labels matplotlib draws: the locator's ticks inside the view limits."""
    lo, hi = sorted(axis.get_view_interval())
    span = hi - lo
    locs, labels = axis.get_majorticklocs(), axis.get_majorticklabels()
    return [t for x, t in zip(locs, labels) if lo - 1e-9 * span <= x <= hi + 1e-9 * span]


def margin_boxes(fig, renderer):
    """Window extents of what sits outside the axes: tick labels, axis labels, titles, texts placed outside
    (row labels), the suptitle, and the legends; as (name, Bbox) pairs."""
    boxes = []
    for k, ax in enumerate(fig.axes):
        parts = [*drawn_tick_labels(ax.xaxis), *drawn_tick_labels(ax.yaxis), ax.xaxis.label, ax.yaxis.label, ax.title]
        parts += [t for t in ax.texts if t.get_transform() == ax.transAxes and not 0 <= t.get_position()[0] <= 1]
        for t in parts:
            if t.get_visible() and t.get_text():
                boxes.append((f"axes {k}: {t.get_text()!r}", t.get_window_extent(renderer)))
        if ax.get_legend() is not None:
            boxes.append((f"axes {k}: legend", ax.get_legend().get_window_extent(renderer)))
    boxes += [(f"figure: {t.get_text()!r}", t.get_window_extent(renderer)) for t in fig.texts if t.get_text()]
    boxes += [("figure legend", leg.get_window_extent(renderer)) for leg in fig.legends]
    return boxes


def assert_nothing_clipped_or_covered(fig, dpi):
    """Everything outside the axes lies inside the figure and covers no axes and nothing else outside them."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    assert fig.get_layout_engine() is None  # the fixed layout is the one drawn
    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    page = fig.bbox.padded(-0.5)  # half a pixel of rounding
    boxes = margin_boxes(fig, renderer)
    assert len(boxes) > 5
    for name, box in boxes:
        assert page.x0 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 <= box.y0 and box.y1 <= page.y1 + 1, (
            f"{name} clipped at {dpi} dpi: {box.extents} outside {fig.bbox.extents}"
        )
        for ax in fig.axes:
            inner = ax.bbox.padded(-0.5)
            assert not box.overlaps(inner), f"{name} covers an axes at {dpi} dpi"
    for i, (name, box) in enumerate(boxes):
        for other, obox in boxes[i + 1 :]:
            assert not box.padded(-0.5).overlaps(obox.padded(-0.5)), f"{name} overlaps {other} at {dpi} dpi"


LONG_TITLES = {"viscous": "viscous", "dry": "dry (Coulomb)", "contensou": "Contensou-Zhuravlev, exact pivot"}


@pytest.mark.parametrize("dpi", [40, 72, 150])  # 72: the PDF's resolution
def test_fixed_layouts_clip_nothing_and_cover_nothing(dpi):
    every_point = closed_form_rolling(0.9)
    every_point[0].special_points.append(FakeSpecialPoint("UZ", 1.0, 1.0))
    every_point[0].special_points.append(FakeSpecialPoint("BP", 1.1, 1.2))
    portrait = plots.phase_portrait(
        None,
        "viscous",
        lam=0.9,
        window=WINDOW,
        equilibria=every_point,
        boundaries=fake_boundary(),
        **field_inputs("viscous", 0.9, grid=(40, 32)),
    )
    assert len(portrait.axes[0].get_legend().get_texts()) >= 9  # every kind of legend entry: the widest legend
    overlay = plots.overlay_models(
        0.9,
        {m: {"equilibria": closed_form_rolling(0.9), "boundaries": fake_boundary()} for m in LONG_TITLES},
        alpha=0.2,
        mu=2.25,
        rho=0.07,
        titles=LONG_TITLES,
    )
    models, lams = ["viscous", "dry", "contensou"], [0.6, 1.5]
    data = {(m, lam): dict(**field_inputs(m, lam, grid=(30, 24)), flow="auto") for m in models for lam in lams}
    data[("viscous", 0.6)]["equilibria"] = every_point
    grid = plots.comparison_grid(data, models, lams)
    # without its legend (the validation overlay puts its own inside) the axes take the figure's width
    bare = plots.phase_portrait(None, "dry", lam=0.9, legend=False, **field_inputs("dry", 0.9, grid=(30, 24)))
    assert bare.axes[0].get_position().x1 > 0.93
    # two laws, one λ, many kinds of entries: a figure narrower than a 4-column legend, which takes fewer columns
    cells = {k: data[k] for k in (("viscous", 0.6), ("contensou", 0.6))}
    narrow = plots.comparison_grid(cells, ["viscous", "contensou"], [0.6])
    assert narrow.get_figwidth() < 7 and narrow.legends[0]._ncols < 4
    for fig in (portrait, overlay, grid, bare, narrow):
        assert_nothing_clipped_or_covered(fig, dpi)
