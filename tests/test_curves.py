"""The curves of the averaged system against closed forms, dense grids and the flow itself."""

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

import tippe_bif as tb
from conftest import MODELS, SEED_LAMBDAS
from tippe_bif.analysis.slow_functions import slow_functions, vertical_chart_functions
from tippe_bif.model.averaged import evaluate_field

ALPHA, MU, RHO = 0.2, 2.25, 0.07
WINDOW = tb.DEFAULT_WINDOW
SINGULAR_W, SINGULAR_OMEGA0 = 0.3, 0.3


def rolling_W(theta, lam):
    return 1 / np.sqrt((1 - lam) * np.cos(theta) + lam * ALPHA)


@pytest.mark.parametrize("model", ["viscous", "dry"])
@pytest.mark.parametrize("lam", [0.6, 0.75, 0.9, 1.1, 1.3, 1.5])
def test_equilibria_are_the_rolling_precessions(model, lam):
    branches = tb.equilibrium_branches(model, lam=lam)
    assert len(branches) >= 2  # both signs of W
    covered_signs = set()
    for br in branches:
        assert len(br.W) == len(br.theta) == len(br.stable) and len(br.stop_reasons) == 2
        closed = rolling_W(br.theta, lam)
        assert np.max(np.abs(np.abs(br.W) - closed)) < 1e-9
        covered_signs |= set(np.sign(br.W).astype(int))
        # the whole extent in the window: both ends of an open branch lie on the window's edge
        for end in (0, -1):
            W, th = br.W[end], br.theta[end]
            on_edge = min(abs(W - WINDOW[0]), abs(W - WINDOW[1]), abs(th - WINDOW[2]), abs(th - WINDOW[3])) < 1e-9
            assert on_edge and br.stop_reasons[end] == "left the window"
    assert covered_signs == {-1, 1}


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_every_reported_point_satisfies_its_equation(model, lam):
    sf = slow_functions(model, lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
    for br in tb.equilibrium_branches(model, lam=lam):
        res = np.array(sf["rolling"].map(len(br.W))(np.vstack([br.W, br.theta]))).ravel()
        assert np.max(np.abs(res)) <= 1e-10
        for sp in br.special_points:
            assert sp.label in ("LP", "HB", "BP", "EP")
    for br in tb.nutation_boundaries(model, lam=lam):
        # the defining equation: the rate times V''^2 W^2 (same zero set, no poles)
        res = np.array(sf["growth_scaled"].map(len(br.W))(np.vstack([br.W, br.theta]))).ravel()
        assert np.all(np.isfinite(res)) and np.max(np.abs(res)) <= 1e-10
        assert all(
            r
            in (
                "left the window",
                "left the domain (F undefined)",
                "singular Jacobian",
                "step below minimum",
                "closed loop",
                "max points",
            )
            for r in br.stop_reasons
        )


def distance_to_polyline(points, line):
    """Euclidean distance of each point to a polyline (both in the same scaled units)."""
    if len(line) == 1:
        return np.linalg.norm(points - line[0], axis=1)
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("pkd,kd->pk", points[:, None, :] - a[None], ab) / np.maximum((ab**2).sum(1), 1e-300), 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)


def true_zero_crossings(f, W, T):
    """Midpoints of grid edges where f changes sign through a zero (not through a jump or a pole)."""
    mids = []
    for axis in (0, 1):
        a = f[:-1, :] if axis == 0 else f[:, :-1]
        b = f[1:, :] if axis == 0 else f[:, 1:]
        idx = np.argwhere(np.isfinite(a) & np.isfinite(b) & (np.sign(a) * np.sign(b) < 0))
        for i, j in idx:
            p0 = (W[i, j], T[i, j])
            p1 = (W[i + 1, j], T[i + 1, j]) if axis == 0 else (W[i, j + 1], T[i, j + 1])
            mids.append((p0, p1, a[i, j], b[i, j]))
    return mids


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_nutation_boundaries_are_complete_on_a_fine_grid(model, lam):
    n = 400
    W, T = np.meshgrid(np.linspace(WINDOW[0], WINDOW[1], n), np.linspace(WINDOW[2], WINDOW[3], n), indexing="xy")
    f = evaluate_field(model, W.T, T.T, [lam, ALPHA, MU, RHO])["c_paper"]  # f[i, j]: W index i, theta index j
    Wt, Tt = W.T, T.T
    cell = np.array([(WINDOW[1] - WINDOW[0]) / (n - 1), (WINDOW[3] - WINDOW[2]) / (n - 1)])
    edges = true_zero_crossings(f, Wt, Tt)
    # keep only sign changes through a zero: a jump or pole keeps |f| large at the refined crossing
    candidates = [((p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2, fa, fb, p0, p1) for p0, p1, fa, fb in edges]
    pts = np.array([(c[0], c[1]) for c in candidates])
    # refine all candidate edges at once by bisection on the straight edge
    p0 = np.array([c[4] for c in candidates])
    p1 = np.array([c[5] for c in candidates])
    fa = np.array([c[2] for c in candidates])
    lo, hi = np.zeros(len(p0)), np.ones(len(p0))
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        pm = p0 + mid[:, None] * (p1 - p0)
        fm = evaluate_field(model, pm[:, 0], pm[:, 1], [lam, ALPHA, MU, RHO])["c_paper"]
        left = np.sign(fm) == np.sign(fa)
        lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
    scale = np.maximum(np.abs(fa), np.abs(np.array([c[3] for c in candidates])))
    genuine = np.isfinite(fm) & (np.abs(fm) < 1e-6 * (1 + scale))
    grid_zeros = pts[genuine]

    # The first-order rate diverges at W = 0 (u = -1/W) and where omega0 -> 0 (W = +-1 at Theta = pi); curves
    # accumulate there and end with "step below minimum".  Completeness is claimed away from that set.
    def regular(P):
        omega0 = evaluate_field("viscous", P[:, 0], P[:, 1], [lam, ALPHA, MU, RHO])["omega0"]
        return (np.abs(P[:, 0]) > SINGULAR_W) & (omega0 > SINGULAR_OMEGA0)

    grid_zeros = grid_zeros[regular(grid_zeros)]

    branches = tb.nutation_boundaries(model, lam=lam)
    traced = np.concatenate([np.column_stack([b.W, b.theta]) for b in branches])
    traced = traced[regular(traced)]
    # every sign change lies within one grid cell of a traced boundary ...
    dist = np.full(len(grid_zeros), np.inf)
    for b in branches:
        dist = np.minimum(dist, distance_to_polyline(grid_zeros / cell, np.column_stack([b.W, b.theta]) / cell))
    assert np.all(dist <= 1.0), grid_zeros[dist > 1.0]
    # ... and every traced point within one cell of a sign change of the grid
    for q in traced:
        d = np.linalg.norm((pts - q) / cell, axis=1).min()
        assert d <= 1.0, (q, d)


@pytest.mark.parametrize("lam", [0.6, 0.8, 0.84, 0.9, 1.0, 1.1, 1.2, 1.26, 1.5])
def test_rolling_family_joins_upright_and_inverted_exactly_in_the_inversion_window(lam):
    window = (-20.0, 20.0, 1e-7, np.pi - 1e-7)
    joins = False
    for br in tb.equilibrium_branches("viscous", lam=lam, window=window, grid=(121, 121)):
        touches_up = np.min(br.theta) < 1e-6
        touches_down = np.max(br.theta) > np.pi - 1e-6
        joins |= touches_up and touches_down
    inside = 1 / (1 + ALPHA) < lam < 1 / (1 - ALPHA)
    assert joins == inside


def closed_form_bp(lam, vertical):
    if vertical == "BP0":
        den = 1 - lam + lam * ALPHA
        W = 1 / np.sqrt(den)
        return W, (1 - ALPHA) * (W - 1 / W)
    den = lam * (1 + ALPHA) - 1
    W = 1 / np.sqrt(den)
    return W, (1 + ALPHA) * (W + 1 / W)


@pytest.fixture(scope="module")
def chart():
    return tb.stability_chart("viscous", lam_range=(0.6, 1.5))


def test_bp_loci_match_closed_forms_and_exist_where_they_should(chart):
    loci, _points = chart
    bp = [l for l in loci if l.label in ("BP0", "BPpi")]
    assert sorted(l.label for l in bp) == ["BP0", "BP0", "BPpi", "BPpi"]
    for locus in bp:
        W, L = closed_form_bp(locus.lam, locus.label)
        sign = np.sign(locus.W)
        assert np.max(np.abs(locus.W - sign * W)) < 1e-9
        assert np.max(np.abs(locus.L - sign * L)) < 1e-9
        if locus.label == "BP0":  # exists for lam < 1/(1 - alpha): W -> infinity there
            assert locus.lam.min() == pytest.approx(0.6, abs=1e-12)
            assert 1 / (1 - ALPHA) - 0.01 < locus.lam.max() < 1 / (1 - ALPHA)
        else:  # exists for lam > 1/(1 + alpha)
            assert locus.lam.max() == pytest.approx(1.5, abs=1e-12)
            assert 1 / (1 + ALPHA) < locus.lam.min() < 1 / (1 + ALPHA) + 0.01


def test_lp_locus_ends_on_a_bp_locus_or_the_window_edge(chart):
    loci, points = chart
    lps = [l for l in loci if l.label == "LP"]
    assert lps, "the seed's example has folds for lam > ~1.09"
    vc = vertical_chart_functions(ALPHA)
    for locus in lps:
        for end in (0, -1):
            lam, th = locus.lam[end], locus.theta[end]
            at_edge = min(abs(lam - 0.6), abs(lam - 1.5)) < 1e-9
            at_vertical = min(th, np.pi - th) < 1e-5
            assert at_edge or at_vertical
            if at_vertical:
                cp = [p for p in points if p.label == "LP-BP" and abs(p.lam - lam) < 1e-9]
                assert cp, "the codimension-2 end must be labelled"
                W, L = closed_form_bp(lam, "BP0" if th < 1 else "BPpi")
                assert abs(abs(locus.L[end]) - L) < 1e-8
        # every point is a fold: rolling = fold = 0
        Y = np.column_stack([locus.W, np.cos(locus.theta), locus.lam])
        for name in ("rolling", "fold"):
            assert np.max(np.abs(np.array(vc[name].map(len(Y))(Y.T)))) < 1e-9


@pytest.mark.parametrize("L", [1.0, 2.5, -2.0])
def test_lambda_continuation_bp_points_are_located_to_1e9(L):
    for br in tb.lambda_continuation("viscous", L=L, lam_range=(0.6, 1.5)):
        assert np.all(np.isfinite(br.lam)) and len(br.lam) == len(br.W) == len(br.stable)
        for sp in br.special_points:
            if sp.label != "BP":
                continue
            vertical = "BP0" if sp.theta < 1 else "BPpi"
            lam_exact = brentq(
                lambda lm, vertical=vertical: np.sign(L) * closed_form_bp(lm, vertical)[1] - L,
                0.6 if vertical == "BP0" else 1 / (1 + ALPHA) + 1e-9,
                1 / (1 - ALPHA) - 1e-9 if vertical == "BP0" else 1.5,
            )
            assert sp.lam == pytest.approx(lam_exact, abs=1e-9)


def test_lp_on_the_equilibrium_curve_is_located_to_1e9():
    lam = 1.5
    sf = slow_functions("viscous", lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
    lps = [sp for br in tb.equilibrium_branches("viscous", lam=lam) for sp in br.special_points if sp.label == "LP"]
    assert len(lps) == 2
    for sp in lps:
        assert sp.stability_change in ("stable -> unstable", "unstable -> stable")  # sigma changes sign there
        exact = fsolve(lambda z: [sf.value("rolling", z), sf.value("fold", z)], [sp.W, sp.theta], xtol=1e-14)
        assert np.hypot(exact[0] - sp.W, exact[1] - sp.theta) < 1e-9


@pytest.mark.parametrize("lam", SEED_LAMBDAS)
def test_dry_sliding_set_stability_is_filippov_attractivity(lam):
    """Just off the no-slip curve on both sides, the dry flow points at the curve exactly where `stable`."""
    for br in tb.equilibrium_branches("dry", lam=lam):
        for k in range(0, len(br.W), max(1, len(br.W) // 15)):
            W, th = br.W[k], br.theta[k]
            sf = slow_functions("dry", lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
            grad = np.array(ca.Function("g", [z := ca.SX.sym("z", 2)], [ca.gradient(sf["U"](z), z)])([W, th])).ravel()
            n = grad / np.linalg.norm(grad)
            h = 1e-4
            towards = []
            for side in (1, -1):
                q = np.array([W, th]) + side * h * n
                r = tb.averaged_rates("dry", q[0], q[1], lam=lam)
                v = np.array([float(r["W"]), float(r["theta"])])
                towards.append(np.dot(v, -side * n) > 0)
            if abs(br.indicators["sigma"][k]) > 1e-3:
                assert (towards[0] and towards[1]) == bool(br.stable[k])


def test_contensou_has_no_equilibria_but_organising_curves():
    assert tb.equilibrium_branches("contensou", lam=0.9) == []
    kinds = {b.kind for b in tb.organising_curves("contensou", lam=0.9)}
    assert {"no-slip curve", "nullcline dW=0", "nullcline dTheta=0"} <= kinds
    with pytest.raises(ValueError, match="no rolling equilibria"):
        tb.lambda_continuation("contensou", L=1.0)


def test_rates_next_to_the_vertical_are_undefined_not_rounding_noise():
    """At Theta = pi - 1e-8 the formulas' rounding error (~1e-16/sin^2) would flip the sign of the growth rate."""
    r = tb.averaged_rates("viscous", 2.0, np.pi - 1e-8, lam=1.041667)
    assert np.isnan(r["c"]) and np.isnan(r["W"])
    r_ok = tb.averaged_rates("viscous", 2.0, np.pi - 1e-4, lam=1.041667)
    assert np.isfinite(r_ok["c"]) and float(r_ok["c"]) < 0


def test_stable_flag_at_the_bp_is_the_limit_along_the_family():
    for br in tb.lambda_continuation("viscous", L=3.0):
        for sp in br.special_points:
            if sp.label == "BP":
                k = sp.index
                neighbour = k - 1 if k > 0 else k + 1
                assert br.stable[k] == br.stable[neighbour]


@pytest.mark.parametrize("lam", [0.6, 1.1, 1.5])
def test_contensou_no_slip_flag_is_the_crossing_direction(lam):
    """`stable` on the Contensou no-slip curve: the slow flow crosses it towards decreasing U (checked by a step)."""
    sf = slow_functions("contensou", lam=lam, alpha=ALPHA, mu=MU, rho=RHO)
    for br in tb.organising_curves("contensou", lam=lam):
        if br.kind != "no-slip curve":
            continue
        for k in range(0, len(br.W), max(1, len(br.W) // 20)):
            z = np.array([br.W[k], br.theta[k]])
            v = np.array([sf.value("dW", z), sf.value("dtheta", z)])
            step = 1e-6 * v / np.linalg.norm(v)
            dU = sf.value("U", z + step) - sf.value("U", z - step)
            if abs(dU) > 1e-12:
                assert bool(br.stable[k]) == (dU < 0)
