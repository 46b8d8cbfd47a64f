"""Discovery of all components of an implicit curve f(x, y) = 0 in a 2-D window.

f is sampled on a coarse grid; every grid edge with a strict sign change between
finite values is a candidate. All candidates are refined together along their
edges (Illinois iterations, one mapped evaluation of f per iteration for all of
them) and one is accepted only if the refined value is tiny compared with the end values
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
from .errors import NumericsError
from .kernels import IdentityCache, as_sx, lean_function
from .problem import ContinuationProblem, TestFunctionSpec
from .tracer import ContinuationSettings, continue_branch

DEFAULT_CURVE_SETTINGS = ContinuationSettings(
    initial_step=0.25,
    max_step=0.5,
    min_step=1e-7,
    max_points=200_000,
)


def _planar_function(f: ca.Function, params: Sequence[float] | None) -> ca.Function:
    if not isinstance(f, ca.Function) or f.n_in() != 1 or f.n_out() != 1:
        raise TypeError("f must be a casadi.Function with one input and one output")
    n_in = int(f.size1_in(0) * f.size2_in(0))
    if int(f.size1_out(0) * f.size2_out(0)) != 1:
        raise NumericsError("f must be scalar-valued", "f")
    p = np.zeros(0) if params is None else np.asarray(params, dtype=float).reshape(-1)
    if n_in != 2 + p.size:
        raise NumericsError(f"f takes {n_in} inputs; expected 2 + len(params) = {2 + p.size}", "params")
    z = ca.MX.sym("z", 2)
    arg = ca.vertcat(z, ca.DM(p)) if p.size else z
    out = f(ca.reshape(arg, f.size1_in(0), f.size2_in(0)))
    return ca.Function("f_xy", [z], [ca.reshape(out, 1, 1)])


_PARAMETRISED = IdentityCache()


def _with_parameter_input(f: ca.Function) -> ca.Function:
    """F(z, p) = f([z; p]) for f of 2 + p entries, one per f: the curves of one f at different parameters then
    share the continuation core's kernels (`ContinuationProblem`)."""

    def build() -> ca.Function:
        n_par = int(f.size1_in(0) * f.size2_in(0)) - 2
        z, q = ca.MX.sym("z", 2), ca.MX.sym("p", n_par)
        out = f(ca.reshape(ca.vertcat(z, q), f.size1_in(0), f.size2_in(0)))
        return ca.Function("f_xy_p", [z, q], [ca.reshape(out, 1, 1)])

    return _PARAMETRISED.get((f,), None, build)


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


class _Edges:
    """Candidate edges p_a -> p_b with opposite signs of f at their ends; `axis` is the coordinate that varies."""

    def __init__(self) -> None:
        self.pa: list[np.ndarray] = []
        self.pb: list[np.ndarray] = []
        self.va: list[np.ndarray] = []
        self.vb: list[np.ndarray] = []
        self.axis: list[np.ndarray] = []

    def add(self, pa: np.ndarray, pb: np.ndarray, va: np.ndarray, vb: np.ndarray, axis: int) -> None:
        self.pa.append(pa)
        self.pb.append(pb)
        self.va.append(va)
        self.vb.append(vb)
        self.axis.append(np.full(len(va), axis))

    def arrays(self) -> tuple[np.ndarray, ...]:
        if not self.va:
            return (np.zeros((0, 2)),) * 2 + (np.zeros(0),) * 2 + (np.zeros(0, dtype=int),)
        cat = np.concatenate
        return cat(self.pa), cat(self.pb), cat(self.va), cat(self.vb), cat(self.axis)


def _edge_roots(f2: ca.Function, pa, pb, va, vb, max_iter: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Zeros of f along every edge at once: Illinois (modified regula falsi) on s in [0, 1], x = pa + s (pb - pa).

    Each iteration evaluates f at the trial points of all unfinished edges in one mapped call.  An edge is
    finished when its bracket has shrunk to rounding level (as brentq's xtol = 1e-15, rtol = 4 eps) or f is
    exactly zero; one where f is not finite at a trial point gets NaN.  Returns (s, f at s) per edge, at the
    trial point with the smallest |f|: where f is only known to within rounding noise (next to the vertical
    states) that is the best start for the corrector, which must bring |f| below ftol.
    """
    m = len(va)
    a, b = np.zeros(m), np.ones(m)
    fa, fb = np.array(va, dtype=float), np.array(vb, dtype=float)
    s_best, f_best = np.where(np.abs(fa) <= np.abs(fb), a, b), np.where(np.abs(fa) <= np.abs(fb), fa, fb)
    todo = np.arange(m)
    maps: dict[int, ca.Function] = {}
    for _ in range(max_iter):
        if not todo.size:
            break
        check_interrupt()
        A, B, FA, FB = a[todo], b[todo], fa[todo], fb[todo]
        c = B - FB * (B - A) / (FB - FA)
        pts = pa[todo] + c[:, None] * (pb[todo] - pa[todo])
        k = len(todo)
        if k not in maps:
            maps[k] = f2.map(k)
        with np.errstate(all="ignore"):
            fc = np.asarray(maps[k](pts.T)).ravel()
        bad = ~np.isfinite(fc)
        better = np.abs(fc) < np.abs(f_best[todo])
        s_best[todo[better]], f_best[todo[better]] = c[better], fc[better]
        flip = fc * FB < 0  # the root lies between c and b: b becomes the retained end
        a[todo] = np.where(flip, B, A)
        fa[todo] = np.where(flip, FB, 0.5 * FA)  # Illinois: halve the retained end's value when it is kept
        b[todo], fb[todo] = c, fc
        f_best[todo[bad]] = np.nan
        width = np.abs(c - np.where(flip, B, A))
        done = bad | (fc == 0.0) | (width <= 1e-15 + 4 * np.finfo(float).eps * np.abs(c)) | (c == A) | (c == B)
        todo = todo[~done]
    if todo.size:
        f_best[todo] = np.nan  # no convergence: not a certified zero
    return s_best, f_best


def _certified_seeds(problem, settings, f2: ca.Function, edges: _Edges) -> list[np.ndarray | None]:
    """Per candidate edge, its point of f = 0 or None for a pole, a jump or anything the corrector cannot certify.

    The edge's root (`_edge_roots`) is accepted only if |f| there collapsed to roundoff (a pole or jump keeps it
    comparable to the end values however far it is bisected); the corrector, with the edge's fixed coordinate
    pinned, then certifies |f| <= ftol exactly on the grid line."""
    pa, pb, va, vb, axes = edges.arrays()
    if not len(va):
        return []
    s_root, v_root = _edge_roots(f2, pa, pb, va, vb)
    out: list[np.ndarray | None] = []
    for k in range(len(va)):
        check_interrupt()
        if not np.isfinite(v_root[k]) or abs(v_root[k]) > max(settings.ftol, 1e-6 * max(abs(va[k]), abs(vb[k]))):
            out.append(None)
            continue
        out.append(_pin_on_line(problem, settings, pa[k] + s_root[k] * (pb[k] - pa[k]), int(axes[k])))
    return out


def _pin_on_line(problem, settings, x: np.ndarray, axis: int) -> np.ndarray | None:
    """x corrected onto f = 0 along the grid line through it (the coordinate other than `axis` held), or None."""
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
    the window's sides sampled `edge_refinement` times finer.

    Grid order: nodes by rows of increasing y, then increasing x; at a node, its exact zero, else the zeros on
    its edge to the right, then on its edge upwards.  All candidate edges are refined together (`_edge_roots`)."""
    if not f2.is_a("SXFunction"):
        f2 = lean_function(f2)
    xs, ys, V = _sample(f2, window, grid)
    X, Y = np.meshgrid(xs, ys)
    nodes = np.stack([X, Y], axis=-1)  # (ny, nx, 2)
    nonzero = np.isfinite(V) & (V != 0.0)
    with np.errstate(invalid="ignore"):
        right = nonzero[:, :-1] & nonzero[:, 1:] & (V[:, :-1] * V[:, 1:] < 0)
        up = nonzero[:-1, :] & nonzero[1:, :] & (V[:-1, :] * V[1:, :] < 0)
    # one sort key per candidate: (row, column, 0 node zero | 1 edge right | 2 edge up)
    zj, zi = np.nonzero(np.isfinite(V) & (V == 0.0))
    rj, ri = np.nonzero(right)
    uj, ui = np.nonzero(up)
    edges = _Edges()
    edges.add(nodes[rj, ri], nodes[rj, ri + 1], V[rj, ri], V[rj, ri + 1], 0)
    edges.add(nodes[uj, ui], nodes[uj + 1, ui], V[uj, ui], V[uj + 1, ui], 1)
    n_grid_edges = len(rj) + len(uj)
    boundary = _boundary_edges(f2, xs, ys, edge_refinement)
    for e in boundary:
        edges.add(*e)
    found = _certified_seeds(problem, settings, f2, edges)
    keys = np.concatenate(
        [zj * 3 * V.shape[1] + zi * 3, rj * 3 * V.shape[1] + ri * 3 + 1, uj * 3 * V.shape[1] + ui * 3 + 2]
    )
    candidates = [nodes[j, i].copy() for j, i in zip(zj, zi)] + found[:n_grid_edges]
    seeds = [candidates[k] for k in np.argsort(keys, kind="stable") if candidates[k] is not None]
    seeds += [x for x in found[n_grid_edges:] if x is not None]
    return np.array(seeds).reshape(-1, 2)


def _boundary_edges(f2, xs, ys, refinement):
    """Candidate edges on the window's four sides, sampled `refinement` times finer than the grid: (pa, pb, va,
    vb, axis) per side, in the order bottom, top, left, right and along each side.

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
            k = np.flatnonzero(np.isfinite(vals[:-1]) & np.isfinite(vals[1:]) & (vals[:-1] * vals[1:] < 0))
        out.append((pts[k], pts[k + 1], vals[k], vals[k + 1], axis))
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
    test_functions, parameter_index, detect_bp : as for ContinuationProblem, in (x, y) (a CasADi test function
        of 2 + p entries gets (x, y) followed by ``params``).  With params, the curves of one f at different
        parameters share the core's kernels: they are built once.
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
        raise NumericsError("need x_max > x_min, y_max > y_min and at least 2 x 2 grid nodes", "window")
    s = settings or DEFAULT_CURVE_SETTINGS
    f2 = _planar_function(f, params)  # checks f and params
    p = np.zeros(0) if params is None else np.asarray(params, dtype=float).reshape(-1)
    cell = np.array([(x1 - x0) / (nx - 1), (y1 - y0) / (ny - 1)])
    problem = ContinuationProblem(
        _with_parameter_input(f) if p.size else lean_function(f2),
        test_functions,
        parameter_index=parameter_index,
        detect_bp=detect_bp,
        bounds=([x0, y0], [x1, y1]),
        scale=cell,
        parameters=p if p.size else None,
    )
    # f2 expanded, not merged again (f is lean already), for the grid and edge evaluations
    seeds = find_curve_seeds(problem, as_sx(f2) or f2, (x0, x1, y0, y1), (nx, ny), s, edge_refinement)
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
