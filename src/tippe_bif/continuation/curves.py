"""Discovery of all components of an implicit curve f(x, y) = 0 in a 2-D window.

f is sampled on a coarse grid; every grid edge with a strict sign change between
finite values is a candidate. A candidate is refined by Brent's method along its
edge and accepted only if the refined value is tiny compared with the end values
(a pole or jump keeps |f| large however far it is bisected) and the corrector,
with the edge's fixed coordinate pinned, certifies |f| <= ftol there. Seeds are
processed in grid order: the first seed not yet covered is traced in both
directions by the pseudo-arclength core inside the window, and every seed
within ``cover_radius`` cells of the traced branch is marked covered. Closed
curves come out as single closed branches, curves crossing the window boundary
end with EP on the boundary.

Tracing happens in cell units (scale = grid spacing per axis), so step sizes and
``cover_radius`` in the settings are measured in cells, whatever the aspect
ratio of the window.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from tippe_bif.interrupt import check_interrupt

from . import newton as nw
from .branch import Branch
from .problem import ContinuationProblem, InPlaceFunction, TestFunctionSpec, lean_function
from .tracer import ContinuationSettings, continue_branch

DEFAULT_CURVE_SETTINGS = ContinuationSettings(
    initial_step=0.25,
    max_step=0.5,
    min_step=1e-7,
    max_points=200_000,
)


class _NonFinite(Exception):
    pass


def _planar_function(f: ca.Function, params: Sequence[float] | None) -> ca.Function:
    if not isinstance(f, ca.Function) or f.n_in() != 1 or f.n_out() != 1:
        raise TypeError("f must be a casadi.Function with one input and one output")
    n_in = int(f.size1_in(0) * f.size2_in(0))
    if int(f.size1_out(0) * f.size2_out(0)) != 1:
        raise ValueError("f must be scalar-valued")
    p = np.zeros(0) if params is None else np.asarray(params, dtype=float).reshape(-1)
    if n_in != 2 + p.size:
        raise ValueError(f"f takes {n_in} inputs; expected 2 + len(params) = {2 + p.size}")
    z = ca.MX.sym("z", 2)
    arg = ca.vertcat(z, ca.DM(p)) if p.size else z
    out = f(ca.reshape(arg, f.size1_in(0), f.size2_in(0)))
    return ca.Function("f_xy", [z], [ca.reshape(out, 1, 1)])


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Euclidean distance from each of ``points`` (k, 2) to the polyline (m, 2)."""
    if len(line) == 1:
        return np.linalg.norm(points - line[0], axis=1)
    a = line[:-1][None, :, :]
    ab = (line[1:] - line[:-1])[None, :, :]
    ap = points[:, None, :] - a
    denom = np.maximum(np.sum(ab * ab, axis=2), 1e-300)
    s = np.clip(np.sum(ap * ab, axis=2) / denom, 0.0, 1.0)
    diff = ap - s[:, :, None] * ab
    return np.sqrt(np.min(np.sum(diff * diff, axis=2), axis=1))


def sample_grid(f: ca.Function, window, grid, params=None):
    """Grid nodes xs (nx,), ys (ny,) and values V (ny, nx) of f (non-finite kept)."""
    f2 = lean_function(_planar_function(f, params))
    return _sample(f2, window, grid)


def _sample(f2: ca.Function, window, grid):
    x0, x1, y0, y1 = (float(w) for w in window)
    nx, ny = (int(g) for g in grid)
    xs = np.linspace(x0, x1, nx)
    ys = np.linspace(y0, y1, ny)
    X, Y = np.meshgrid(xs, ys)
    pts = np.vstack([X.ravel(), Y.ravel()])
    with np.errstate(all="ignore"):
        V = np.asarray(f2.map(pts.shape[1])(pts).full()).reshape(ny, nx)
    return xs, ys, V


def _refine_edge(problem, settings, f_at: InPlaceFunction, pa, pb, va, vb, axis):
    """Point of f = 0 on the grid edge pa-pb (sign change va*vb < 0), or None
    for a pole, a jump or anything the corrector cannot certify."""
    check_interrupt()

    def phi(s):
        v = float(f_at(pa + s * (pb - pa))[0][0, 0])
        if not np.isfinite(v):
            raise _NonFinite
        return v

    from scipy.optimize import brentq  # here, not at import: scipy.optimize costs ~0.8 s of every CLI start

    try:
        s_root = brentq(phi, 0.0, 1.0, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        v_root = phi(s_root)
    except (_NonFinite, ValueError, RuntimeError):
        check_interrupt()  # an interrupt inside CasADi arrives as RuntimeError
        return None
    # A genuine simple zero makes |f| collapse to roundoff; a pole or jump keeps it
    # comparable to (or larger than) the bracket values.
    if abs(v_root) > max(settings.ftol, 1e-6 * max(abs(va), abs(vb))):
        return None
    x = pa + s_root * (pb - pa)
    u = problem.to_internal(x)
    fixed = 1 - axis  # a horizontal edge (axis 0) has y fixed
    c = np.zeros(2)
    c[fixed] = 1.0
    res = nw.bordered_newton(
        problem,
        u,
        c,
        float(u[fixed]),
        ftol=settings.ftol,
        xtol=settings.xtol,
        max_iter=settings.newton_max_iter,
        max_distance=1.0,
    )
    if not res.ok:
        return None
    uu = res.solution()[0].copy()
    uu[fixed] = u[fixed]  # keep the seed exactly on its grid line (and inside the window)
    ev = problem.eval_FJ(uu)
    if ev is None or abs(ev[0][0]) > settings.ftol or not problem.inside(uu):
        return None
    return problem.to_external(uu)


def find_curve_seeds(
    problem: ContinuationProblem,
    f2: ca.Function,
    window,
    grid,
    settings: ContinuationSettings,
    edge_refinement: int = 1,
) -> np.ndarray:
    """Certified points of f = 0 on grid edges (and exact zeros at nodes), in grid order, then the zeros on
    the window's sides sampled `edge_refinement` times finer."""
    if not f2.is_a("SXFunction"):
        f2 = lean_function(f2)
    xs, ys, V = _sample(f2, window, grid)
    f_at = InPlaceFunction(f2)  # one in-place evaluator for every edge refinement
    ny, nx = V.shape
    finite = np.isfinite(V)
    seeds = []
    for j in range(ny):
        for i in range(nx):
            if not finite[j, i]:
                continue
            p = np.array([xs[i], ys[j]])
            if V[j, i] == 0.0:
                seeds.append(p)
                continue
            for axis, (jj, ii) in enumerate(((j, i + 1), (j + 1, i))):
                if ii >= nx or jj >= ny or not finite[jj, ii] or V[jj, ii] == 0.0:
                    continue
                if V[j, i] * V[jj, ii] < 0:
                    q = np.array([xs[ii], ys[jj]])
                    x = _refine_edge(problem, settings, f_at, p, q, V[j, i], V[jj, ii], axis)
                    if x is not None:
                        seeds.append(x)
    seeds.extend(_boundary_seeds(problem, f2, f_at, xs, ys, settings, edge_refinement))
    return np.array(seeds).reshape(-1, 2)


def _boundary_seeds(problem, f2, f_at, xs, ys, settings, refinement):
    """Zeros on the window's four sides, sampled `refinement` times finer than the grid.

    A component that dips into the window and out again between two grid nodes crosses no grid edge
    inside, but it does cross the window's side twice: sampling the sides finely catches it.
    """
    if refinement <= 1:
        return []
    out = []
    fine_x = np.linspace(xs[0], xs[-1], refinement * (len(xs) - 1) + 1)
    fine_y = np.linspace(ys[0], ys[-1], refinement * (len(ys) - 1) + 1)
    sides = [(np.column_stack([fine_x, np.full_like(fine_x, y)]), 0) for y in (ys[0], ys[-1])]
    sides += [(np.column_stack([np.full_like(fine_y, x), fine_y]), 1) for x in (xs[0], xs[-1])]
    for pts, axis in sides:
        with np.errstate(all="ignore"):
            vals = np.asarray(f2.map(len(pts))(pts.T).full()).ravel()
        for k in range(len(pts) - 1):
            va, vb = vals[k], vals[k + 1]
            if np.isfinite(va) and np.isfinite(vb) and va * vb < 0:
                x = _refine_edge(problem, settings, f_at, pts[k], pts[k + 1], va, vb, axis)
                if x is not None:
                    out.append(x)
    return out


def find_curve_components(
    f: ca.Function,
    window: tuple[float, float, float, float],
    grid: tuple[int, int] = (41, 41),
    *,
    params: Sequence[float] | None = None,
    settings: ContinuationSettings | None = None,
    test_functions: TestFunctionSpec = None,
    parameter_index: int | None = None,
    detect_bp: bool = True,
    cover_radius: float = 1.0,
    edge_refinement: int = 8,
) -> list[Branch]:
    """All components of {f = 0} in window = (x_min, x_max, y_min, y_max).

    f : casadi.Function of one input. Either R^2 -> R, or R^(2+p) -> R with the
        trailing p inputs fixed to ``params`` (the curve lives in the first two).
    grid : (nx, ny) sample nodes per axis, including the window edges.
    settings : continuation settings in cell units (default DEFAULT_CURVE_SETTINGS).
    test_functions, parameter_index, detect_bp : as for ContinuationProblem, in (x, y).
    cover_radius : seeds closer than this many cells to a traced branch are covered.
    edge_refinement : the window's sides are also searched for zeros on a grid this many times finer, so
        that components dipping into the window between two grid nodes are found too.

    Returns branches in the order their first seed appears in the grid scan
    (rows of increasing y, then increasing x); deterministic. Components that
    pass through no grid edge with a sign change (smaller than a cell, or
    touching zero without a sign change) cannot be found.
    """
    x0, x1, y0, y1 = (float(w) for w in window)
    nx, ny = (int(g) for g in grid)
    if not (x1 > x0 and y1 > y0) or nx < 2 or ny < 2:
        raise ValueError("need x_max > x_min, y_max > y_min and at least 2 x 2 grid nodes")
    s = settings or DEFAULT_CURVE_SETTINGS
    f2 = lean_function(_planar_function(f, params))
    cell = np.array([(x1 - x0) / (nx - 1), (y1 - y0) / (ny - 1)])
    problem = ContinuationProblem(
        f2,
        test_functions,
        parameter_index=parameter_index,
        detect_bp=detect_bp,
        bounds=([x0, y0], [x1, y1]),
        scale=cell,
    )
    seeds = find_curve_seeds(problem, f2, (x0, x1, y0, y1), (nx, ny), s, edge_refinement)
    seeds_u = seeds / cell if len(seeds) else seeds
    covered = np.zeros(len(seeds), dtype=bool)
    branches: list[Branch] = []
    for k in range(len(seeds)):
        if covered[k]:
            continue
        covered[k] = True
        try:
            br = continue_branch(problem, seeds[k], s, both_directions=True)
        except ValueError:
            continue
        if len(br) < 2:
            continue  # singular seed (e.g. an isolated or crossing point exactly on the grid)
        covered |= _distance_to_polyline(seeds_u, br.x / cell) <= cover_radius
        branches.append(br)
    return branches
