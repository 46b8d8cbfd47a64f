"""Where the nutation boundaries change topology as lam varies, and their lobe tips as curves in lam.

The boundaries are the zero set of the nutation growth rate g(W, Theta; lam).  In the space (W, Theta, lam)
they form a surface S = {g = 0}; its slice at fixed lam is the diagram a user sees.  A slice changes topology
exactly where S is tangent to the slice, i.e. at a point where

    g = g_W = g_Theta = 0                                                                  (a transition)

(a saddle of g on its zero level: two arcs meet and reconnect; or an extremum: a closed lobe is born or dies).
Everything is computed on the pole-free `growth_scaled` = g * phi, phi = V''^2 W^2 sin^2 Theta > 0 inside the
plane: its zero set is g's, and on that zero set grad(g phi) = phi grad(g), so its saddles and extrema on the
zero level are g's as well.

Search (no sampling in lam).  Every transition lies on the tip curve

    T = {g = 0, g_W = 0}   in (W, Theta, lam),

the locus of the lobe tips (extrema of Theta along a boundary at fixed lam), a 1-D curve traced by the
continuation core; along T, g_Theta changes sign at a transition (there T folds in lam: two tips of the
reconnecting arcs meet), so transitions are located as zeros of the test function g_Theta on T and polished by
Newton's method on (g, g_W, g_Theta) = 0.  T is seeded where it pierces a set of planes: the faces of the
box (lam at both ends of lam_range, the window's four sides) and interior planes W = const and Theta = const
(`planes` per axis).  On each plane the curve g = 0 is found with the core's component search and the seeds
are the located zeros of the normal derivative g_W (lam and Theta planes) along it.  A component of T is found
whenever it meets one of those planes; only a closed loop of T inside one cell of the plane lattice (smaller
than the window / `planes` in both W and Theta) could be missed.  Tip curves end with the core's stop reasons
(window, singular points of the first-order rate where omega0 -> 0 or W -> 0, the kinks of dry and Contensou
friction where g is not differentiable).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.slow_functions import slow_functions
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import DEFAULT_WINDOW, TopParameters, check_parameter, takes_top
from tippe_bif.numerics import ContinuationProblem, ContinuationSettings, continue_branch, find_curve_components

log = logging.getLogger(__name__)  # INFO: the progress of the search (seeds, tip curves traced)

TIP_SETTINGS = ContinuationSettings(initial_step=0.02, max_step=0.2, min_step=1e-7, max_points=4000)
PLANE_GRID = 41  # nodes per side of each searched plane
TRANSITION_TOL = 1e-12  # |(g, g_W, g_Theta)| of the scaled rate after polishing
SAME_POINT = 1e-6  # transitions closer than this (in W, Theta, lam) are one


@dataclass(frozen=True)
class BoundaryTransition:
    """One point where the nutation boundary changes topology.

    kind: "saddle" (two arcs of the boundary meet and reconnect: det Hess(g) < 0) or "extremum" (a closed lobe
    shrinks to a point and vanishes, or is born: det Hess(g) > 0).  residual: max |(g_s, d g_s/dW,
    d g_s/dTheta)| of the scaled rate g_s there.  growth_lam_sign: the sign of dg/dlam at the point, so g > 0
    there for (lam - lam*) * growth_lam_sign > 0: on that side the regions of growing nutation are joined
    through the point (saddle) or the lobe of growing nutation exists (extremum with g at a maximum).
    """

    lam: float
    W: float
    theta: float
    kind: str
    residual: float
    growth_lam_sign: int


@dataclass(frozen=True, kw_only=True)
class TipCurve:
    """A curve of lobe tips (g = 0, dg/dW = 0) in (W, Theta, lam), as traced by the continuation core."""

    lam: np.ndarray
    W: np.ndarray
    theta: np.ndarray
    stop_reasons: list[str]
    closed: bool
    transitions: list[int] = field(default_factory=list)  # indices of transition points along the curve


@dataclass
class BoundaryTopology:
    """Transitions and tip curves of one law over a lam range."""

    model: str
    params: dict
    window: tuple
    lam_range: tuple
    amplitude: str
    transitions: list[BoundaryTransition]
    tip_curves: list[TipCurve]
    failed_seeds: list[tuple[np.ndarray, str]] = field(default_factory=list)  # seeds the core could not start from


def _check_range(lam_range):
    try:
        lo, hi = (float(v) for v in lam_range)
    except (TypeError, ValueError):
        raise AnalysisError(
            f"lam_range must be two numbers (lam_min, lam_max) in (0, 2]; got {lam_range!r}", "lam_range"
        ) from None
    for v in (lo, hi):
        check_parameter("lam", v)
    if not lo < hi:
        raise AnalysisError(f"lam_range must satisfy lam_min < lam_max; got {lam_range!r}", "lam_range")
    return lo, hi


def _window(window):
    w = DEFAULT_WINDOW if window is None else tuple(float(v) for v in window)
    if len(w) != 4 or not (w[1] > w[0] and w[3] > w[2]) or not (0 < w[2] and w[3] < np.pi):
        raise AnalysisError(
            f"window must be (W_min, W_max, Theta_min, Theta_max) with 0 < Theta < pi; got {window!r}", "window"
        )
    return w


class _Growth:
    """The scaled growth rate and its derivatives as Functions of z = (W, Theta, lam)."""

    def __init__(self, model, alpha, mu, rho, amplitude):
        sf = slow_functions(model, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
        z = ca.SX.sym("z", 3)
        g = sf["growth_scaled"](z)
        grad = ca.gradient(g, z)
        self.sf = sf
        self.z = z
        self.g = ca.Function("g", [z], [g])
        self.system = ca.Function("transition", [z], [ca.vertcat(g, grad[0], grad[1])])
        self.tip = ca.Function("tip", [z], [ca.vertcat(g, grad[0])])
        self.g_W = ca.Function("g_W", [z], [grad[0]])
        self.g_theta = ca.Function("g_theta", [z], [grad[1]])
        self.g_lam = ca.Function("g_lam", [z], [grad[2]])
        self.hessian = ca.Function("g_hessian", [z], [ca.hessian(g, z)[0]])
        self.newton = ca.rootfinder("transition_newton", "newton", self.system, {"abstol": 1e-14, "max_iter": 30})

    def on_plane(self, axis: int, value: float) -> tuple[ca.Function, ca.Function, list[int]]:
        """g and g_W as functions of the two free coordinates of z, with z[axis] = value; the free axes."""
        y = ca.SX.sym("y", 2)
        free = [k for k in range(3) if k != axis]
        parts: list[ca.SX | float] = [0.0, 0.0, 0.0]
        parts[free[0]], parts[free[1]], parts[axis] = y[0], y[1], value
        z = ca.vertcat(*parts)
        return ca.Function("g_plane", [y], [self.g(z)]), ca.Function("g_W_plane", [y], [self.g_W(z)]), free


def _plane_seeds(growth: _Growth, box, axis, value, grid) -> list[np.ndarray]:
    """Points of the tip curve T where it pierces the plane z[axis] = value: zeros of g_W along g = 0 there."""
    f_plane, tip_test, free = growth.on_plane(axis, value)
    window = (box[free[0]][0], box[free[0]][1], box[free[1]][0], box[free[1]][1])
    seeds = []
    for br in find_curve_components(f_plane, window, grid, test_functions={"TIP": tip_test}, detect_bp=False):
        for sp in br.special("TIP"):
            point = np.empty(3)
            point[free[0]], point[free[1]], point[axis] = sp.x[0], sp.x[1], value
            seeds.append(point)
    return seeds


def _polish(growth: _Growth, guess: np.ndarray, box) -> tuple[np.ndarray, float] | None:
    try:
        z = np.array(growth.newton(guess)).ravel()
    except RuntimeError:
        return None
    if not np.all(np.isfinite(z)) or np.linalg.norm(z - guess) > 1e-3:
        return None
    if any(not (lo - 1e-12 <= v <= hi + 1e-12) for v, (lo, hi) in zip(z, box)):
        return None
    residual = float(np.max(np.abs(np.array(growth.system(z)).ravel())))
    return (z, residual) if residual <= TRANSITION_TOL else None


@takes_top
@honour_interrupts()
def boundary_topology(
    model,
    *,
    lam_range=(0.6, 1.5),
    alpha,
    mu,
    rho,
    window=None,
    amplitude="paper",
    planes: int = 6,
    grid: int = PLANE_GRID,
) -> BoundaryTopology:
    """The tip curves of the nutation boundaries over lam_range and the transitions on them (see the module)."""
    law = get_friction_law(model)
    lo, hi = _check_range(lam_range)
    w = _window(window)
    top = TopParameters(lo, alpha, mu, rho)
    growth = _Growth(law.name, top.alpha, top.mu, top.rho, amplitude)
    box = ((w[0], w[1]), (w[2], w[3]), (lo, hi))
    scale = np.array([(w[1] - w[0]) / 40, (w[3] - w[2]) / 40, (hi - lo) / 40])

    seeds: list[np.ndarray] = []
    for axis in range(3):
        ends = list(box[axis])
        inner = [] if axis == 2 else list(np.linspace(*box[axis], planes + 2)[1:-1])
        for value in ends + inner:
            seeds += _plane_seeds(growth, box, axis, float(value), (grid, grid))

    # kinks of the law (g not differentiable there): the tip curve may not be continued through them
    tests = {"TR": growth.g_theta}
    slip_times_W = ca.Function("UW", [growth.z], [growth.sf["U"](growth.z) * growth.z[0]])
    if law.not_differentiable_at:
        tests["UZ"] = slip_times_W
    problem = ContinuationProblem(
        growth.tip,
        tests,
        parameter_index=2,
        detect_bp=False,
        bounds=([b[0] for b in box], [b[1] for b in box]),
        scale=list(scale),
    )
    curves: list[TipCurve] = []
    traced_u: list[np.ndarray] = []
    found: list[tuple[np.ndarray, float, int]] = []
    failed: list[tuple[np.ndarray, str]] = []
    log.info("boundary_topology(%s, lam in [%g, %g]): %d seeds on %d planes", law.name, lo, hi, len(seeds), planes)
    for i_seed, seed in enumerate(seeds, start=1):
        if i_seed % 10 == 0 or i_seed == len(seeds):
            log.info("boundary_topology(%s): seed %d of %d, %d tip curves", law.name, i_seed, len(seeds), len(curves))
        u = seed / scale
        if any(np.min(np.linalg.norm(t - u, axis=1)) < 0.5 for t in traced_u):
            continue  # on a tip curve already traced
        try:
            br = continue_branch(problem, list(seed), TIP_SETTINGS, both_directions=True)
        except ValueError as exc:
            failed.append((seed, str(exc)))
            continue
        if len(br) < 2:
            failed.append((seed, br.stop_reasons[0] if br.stop_reasons else "one-point branch"))
            continue
        traced_u.append(br.x / scale)
        at: list[int] = []
        for sp in br.special("TR"):
            polished = _polish(growth, np.asarray(sp.x, dtype=float), box)
            if polished is None:
                continue  # a jump of g_Theta at a kink, not a zero
            at.append(sp.index)
            found.append((polished[0], polished[1], len(curves)))
        curves.append(
            TipCurve(
                lam=br.x[:, 2].copy(),
                W=br.x[:, 0].copy(),
                theta=br.x[:, 1].copy(),
                stop_reasons=list(br.stop_reasons),
                closed=br.closed,
                transitions=at,
            )
        )

    transitions: list[BoundaryTransition] = []
    # sorted by lam (to 1e-9, so that a mirror pair at the same lam comes out W < 0 first), then W, Theta
    for z, residual, _k in sorted(found, key=lambda f: (round(float(f[0][2]), 9), f[0][0], f[0][1])):
        if any(np.linalg.norm(z - np.array([t.W, t.theta, t.lam])) < SAME_POINT for t in transitions):
            continue
        H = np.array(growth.hessian(z))
        det = H[0, 0] * H[1, 1] - H[0, 1] ** 2
        grad_lam = float(growth.g_lam(z))
        transitions.append(
            BoundaryTransition(
                float(z[2]),
                float(z[0]),
                float(z[1]),
                "saddle" if det < 0 else "extremum",
                residual,
                int(np.sign(grad_lam)),
            )
        )
    params = {"alpha": top.alpha, "mu": top.mu, "rho": top.rho}
    return BoundaryTopology(law.name, params, w, (lo, hi), amplitude, transitions, curves, failed)


@takes_top
@honour_interrupts()
def boundary_transitions(
    model, *, lam_range=(0.6, 1.5), alpha, mu, rho, window=None, amplitude="paper"
) -> list[BoundaryTransition]:
    """Every point (lam, W, theta) in the window and lam range where the nutation boundary changes topology:
    the growth rate g and both its partial derivatives in (W, Theta) vanish.  Sorted by lam; see the module."""
    return boundary_topology(
        model, lam_range=lam_range, alpha=alpha, mu=mu, rho=rho, window=window, amplitude=amplitude
    ).transitions
