"""The continuation problem: F: R^(n+1) -> R^n as a CasADi Function, its AD Jacobian,
test functions, the box window, an optional domain predicate and coordinate scales.

Everything the tracer does happens in scaled coordinates u = x / scale, so that
arclength, step sizes and tolerances can be expressed in units natural for each
coordinate; callers only ever see original coordinates x (tangents are mapped back).
"""

from __future__ import annotations

import logging
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from tippe_bif.logs import log_once

from . import small_linalg
from .branch import RESERVED_LABELS

log = logging.getLogger(__name__)

TestFunctionSpec = Mapping[str, Any] | Sequence[tuple[str, Any]] | None


def _numel_in(f: ca.Function) -> int:
    return int(f.size1_in(0) * f.size2_in(0))


def _numel_out(f: ca.Function) -> int:
    return int(f.size1_out(0) * f.size2_out(0))


def _numel_param(F: ca.Function) -> int:
    """Entries of F's parameter input p (F(x, p)); 0 for F(x)."""
    return int(F.size1_in(1) * F.size2_in(1)) if F.n_in() == 2 else 0


def lean_function(fn: ca.Function) -> ca.Function:
    """The same Function as SX with common subexpressions merged, where it expands (not every MX graph does).

    SX evaluation is much cheaper per call than MX, and the expressions of the slow functions repeat whole
    subtrees (the Jacobian re-uses the value's): CasADi's cse merges identical nodes, so every output is
    computed by the very same operations, bit for bit, in ~40 % fewer instructions.
    """
    try:
        sx = fn.expand()
    except RuntimeError as exc:  # CasADi's error for a graph that does not expand: keep MX (same numbers, slower)
        log_once(log, logging.INFO, "Function %s does not expand to SX (%s): evaluated as MX", fn.name(), exc)
        return fn
    args = sx.sx_in()
    outs = sx.call(args)
    return ca.Function(fn.name(), args, list(ca.cse(list(outs))))


class InPlaceFunction:
    """A CasADi Function of one dense input evaluated in place on preallocated numpy arrays.

    Calling a Function with numpy arguments converts them to DM and back, ~30 us per call for the small
    functions of a continuation; CasADi's buffer interface runs the same virtual machine (or compiled code) on
    the arrays directly in ~0.2 us, with bit-identical results.  The outputs must be dense (``ca.densify``).
    Not picklable (the buffer holds raw pointers): it is rebuilt after unpickling.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self._setup()

    def _setup(self) -> None:
        fn = self.fn
        self.arg = np.zeros(_numel_in(fn))
        # CasADi stores matrices column-major: a Fortran-ordered array, passed through its C-ordered transpose
        shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        self.flat = np.zeros(sum(r * c for r, c in shapes))  # all outputs, back to back (one finiteness check)
        offsets = np.cumsum([0] + [r * c for r, c in shapes])
        self.res = [
            self.flat[a:b].reshape(shape, order="F") for (a, b), shape in zip(zip(offsets, offsets[1:]), shapes)
        ]
        self._buf, self._run = fn.buffer()
        self._buf.set_arg(0, memoryview(self.arg))  # type: ignore[arg-type, call-arg]  # numpy arrays are buffers
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r.T))  # type: ignore[arg-type, call-arg]

    def __call__(self, u: np.ndarray) -> list[np.ndarray]:
        """The outputs at u, as views of the internal arrays (overwritten by the next call: copy to keep).

        u fills the leading entries of the input; any further entries keep what was written there before."""
        self.arg[: u.shape[0]] = u
        self._run()
        return self.res

    def run(self) -> None:
        """Evaluate at the current contents of ``arg`` (callers that fill the input in pieces)."""
        self._run()

    def __getstate__(self) -> dict:
        return {"fn": self.fn}

    def __setstate__(self, state: dict) -> None:
        self.fn = state["fn"]
        self._setup()


_COFACTOR_MAX_DIM = 6  # the point kernel's cofactor expansion grows like dim!: beyond this the SVD path is used


def pivoted_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A^-1 b for a small square SX matrix by Gaussian elimination with partial pivoting, as an expression.

    The pivot of column j is brought up by compare-and-swap (`if_else`) over the rows below, so the pivot
    order is that of LAPACK's getrf (the first largest |entry|) and so is the accuracy; the expression grows
    like m^3.  A singular A gives non-finite entries (division by a zero pivot)."""
    m = A.shape[0]
    rows = [[A[i, k] for k in range(m)] + [b[i]] for i in range(m)]
    for j in range(m):
        for i in range(j + 1, m):
            swap = ca.fabs(rows[i][j]) > ca.fabs(rows[j][j])
            rows[j], rows[i] = (
                [ca.if_else(swap, rows[i][k], rows[j][k]) for k in range(m + 1)],
                [ca.if_else(swap, rows[j][k], rows[i][k]) for k in range(m + 1)],
            )
        for i in range(j + 1, m):
            factor = rows[i][j] / rows[j][j]
            rows[i] = [rows[i][k] - factor * rows[j][k] if k > j else ca.SX(0) for k in range(m + 1)]
    x: list = [None] * m
    for i in reversed(range(m)):
        acc = rows[i][m]
        for k in range(i + 1, m):
            acc = acc - rows[i][k] * x[k]
        x[i] = acc / rows[i][i]
    return ca.vertcat(*x)


@dataclass(frozen=True)
class _Kernels:
    """The CasADi Functions behind a ContinuationProblem; every input is one vector ending in the parameters p.

    * fj, input [u; p]: F and J = dF/du in scaled coordinates (SX with common subexpressions merged).
    * G, input [u; p]: the CasADi test functions (None without any).
    * step, input [u; c; c_value; p]: F, J, the Newton step du of the bordered system [J; c^T] du =
      -[F; c.u - c_value], max|F| and max|du|: one call per Newton iteration.  The solve is Gaussian elimination
      with partial pivoting written out symbolically (`pivoted_solve`), as accurate as LAPACK's; CasADi's own
      symbolic solve (QR without pivoting) loses accuracy as the matrix approaches singularity next to a branch
      point.
    * point, input [u; p]: the kernel vector k of J by cofactors (k_i = (-1)^(n+i) det J with column i removed,
      so J k = 0 in exact arithmetic and det [J; t^T] = t.k), |k|, ||J||_F and G: one call per accepted point.
      With t = +-k/|k| oriented along a reference, det [J; t^T] = +-|k| is the product of the singular values of
      J, so the rank test needs an SVD only when that product is small.

    Calling CasADi, checking the result and assembling the bordered system from Python costs far more than the
    arithmetic of a small problem (issue 10): the corrector and the tracer make one call where they made several.
    step and point exist where F and G expand to SX (every closed form does) and dim <= _COFACTOR_MAX_DIM;
    otherwise they are None and the generic path (separate F/J evaluation, the SVD tangent) is used.
    """

    fj: ca.Function
    G: ca.Function | None
    step: ca.Function | None
    point: ca.Function | None


class IdentityCache:
    """Values derived from CasADi Functions, keyed by the identity of those Functions (plus hashable extras).

    A CasADi Function has no value hash worth computing on a hot path; its identity is enough as long as the
    object lives, and the cache holds it, so an identity cannot be reused while its entry lives.  Least recently
    used entries beyond `size` are dropped.  Safe to share between threads of one process."""

    def __init__(self, size: int = 64) -> None:
        self._size = size
        self._entries: OrderedDict[tuple, tuple[tuple[ca.Function, ...], Any]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, functions: tuple[ca.Function, ...], extra: Any, build: Callable[[], Any]) -> Any:
        key = (tuple(id(f) for f in functions), extra)
        with self._lock:
            hit = self._entries.get(key)
            if hit is not None:
                self._entries.move_to_end(key)
                return hit[1]
        value = build()  # outside the lock: building takes milliseconds; a race only builds twice
        with self._lock:
            self._entries[key] = (functions, value)
            if len(self._entries) > self._size:
                self._entries.popitem(last=False)
        return value


_KERNEL_CACHE = IdentityCache()


def _kernels(F: ca.Function, tests: tuple[ca.Function, ...], scale: np.ndarray) -> _Kernels:
    """The kernels of F with these CasADi test functions and scale, built once per process (see ContinuationProblem)."""
    return _KERNEL_CACHE.get((F, *tests), scale.tobytes(), lambda: _build_kernels(F, tests, scale))


def _build_kernels(F: ca.Function, tests: tuple[ca.Function, ...], scale: np.ndarray) -> _Kernels:
    dim, n = _numel_in(F), _numel_out(F)
    n_par = _numel_param(F)
    u = ca.MX.sym("u", dim)
    q = ca.MX.sym("p", n_par)
    x = u * ca.DM(scale)
    args = [ca.reshape(x, F.size1_in(0), F.size2_in(0))]
    if n_par:
        args.append(ca.reshape(q, F.size1_in(1), F.size2_in(1)))
    y = ca.reshape(F(*args), n, 1)
    uq = ca.vertcat(u, q)
    fj = lean_function(ca.Function("FJ_scaled", [uq], [ca.densify(y), ca.densify(ca.jacobian(y, u))]))
    G = None
    if tests:
        values = [ca.reshape(g(ca.reshape(_with_p(x, q, g), g.size1_in(0), g.size2_in(0))), 1, 1) for g in tests]
        G = ca.Function("G_scaled", [uq], [ca.densify(ca.vertcat(*values))])
        # expanded, not merged again: the test functions come lean already (or not), and a second merge of
        # their subexpressions costs more than it saves
        G = as_sx(G) or G
    if not fj.is_a("SXFunction") or (G is not None and not G.is_a("SXFunction")) or dim > _COFACTOR_MAX_DIM:
        return _Kernels(fj, G, None, None)
    us, c, c_value, qs = ca.SX.sym("u", dim), ca.SX.sym("c", dim), ca.SX.sym("c_value"), ca.SX.sym("p", n_par)
    uqs = ca.vertcat(us, qs)
    Fs, Js = fj(uqs)
    du = pivoted_solve(ca.vertcat(Js, c.T), -ca.vertcat(Fs, ca.dot(c, us) - c_value))
    step_outs: list[Any] = [Fs, Js, du, ca.mmax(ca.fabs(Fs)), ca.mmax(ca.fabs(du))]
    step = ca.Function("newton_step", [ca.vertcat(us, c, c_value, qs)], step_outs)  # fj is lean already
    k = ca.vertcat(*[(-1.0) ** (n + i) * ca.det(ca.horzcat(Js[:, :i], Js[:, i + 1 :])) for i in range(dim)])
    outs: list[Any] = [k, ca.norm_2(k), ca.norm_fro(Js)]
    if G is not None:
        outs.append(G(uqs))
    point = ca.Function("point", [uqs], outs)
    return _Kernels(fj, G, step, point)


def _with_p(x: Any, q: Any, g: ca.Function) -> Any:
    """The argument of a test function: x, or [x; p] for one that also takes the parameters."""
    return ca.vertcat(x, q) if _numel_in(g) > x.numel() else x


def as_sx(fn: ca.Function) -> ca.Function | None:
    """fn as an SX Function (itself, or expanded), or None where it does not expand."""
    if fn.is_a("SXFunction"):
        return fn
    try:
        return fn.expand()
    except RuntimeError as exc:  # CasADi's error for a graph that does not expand
        log_once(log, logging.INFO, "Function %s does not expand to SX (%s)", fn.name(), exc)
        return None


def bordered_det(J: np.ndarray, t: np.ndarray) -> float:
    """det([J; t^T]): zero exactly where J loses rank along the curve (a branch
    point) and continuous in t, so with a consistently oriented tangent it changes
    sign at simple branch points but not at folds. It is deliberately not
    normalised by the size of J: at a branch point of a one-equation problem J
    itself vanishes, and any such normalisation would turn the zero into a jump."""
    return small_linalg.det(np.vstack([J, t[None, :]]))


class ContinuationProblem:
    """F(x) = 0 with x in R^(n+1), plus everything a tracer needs to know about it.

    Parameters
    ----------
    F : casadi.Function
        One input x (n+1 entries), one output (n entries); or two inputs (x, p) with p the fixed parameters.
    test_functions : mapping label -> g, or sequence of (label, g)
        Each g: R^(n+1) -> R, a CasADi Function (plain Python callables returning
        a float are accepted too); a CasADi g of n+1+p entries gets x followed by the
        parameters. A sign change between two consecutive points yields a special
        point with that label. "LP", "BP", "EP" are reserved.
    parameter_index : int or None
        Coordinate for the built-in fold test LP (the tangent component t[i]).
        None switches LP off.
    detect_bp : bool
        Built-in branch-point test BP = det([J; t^T]) in scaled coordinates.
    bounds : (lower, upper) or None
        Box window in original coordinates; entries may be +-inf.
    domain : callable x -> bool, or None
        Extra domain predicate; a False value is treated like F = NaN.
    scale : array of n+1 positive numbers, or None
        Internal coordinates are u = x / scale (arclength is measured in u).
    parameters : the values of p where F takes them
        A family of problems that differ only in p (e.g. a constant of motion) shares one set of kernels: they
        are built once per F, its test functions and scale, and reused by every problem made from the same F.
    """

    def __init__(
        self,
        F: ca.Function,
        test_functions: TestFunctionSpec = None,
        *,
        parameter_index: int | None = None,
        detect_bp: bool = True,
        bounds: tuple[Sequence[float], Sequence[float]] | None = None,
        domain: Callable[[np.ndarray], bool] | None = None,
        scale: Sequence[float] | np.ndarray | None = None,
        parameters: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if not isinstance(F, ca.Function):
            raise TypeError("F must be a casadi.Function")
        if F.n_in() not in (1, 2) or F.n_out() != 1:
            raise ValueError(f"F must have one input (or two: x, p) and one output, got {F.n_in()} and {F.n_out()}")
        dim = _numel_in(F)
        n = _numel_out(F)
        if n < 1 or dim != n + 1:
            raise ValueError(f"F must map R^(n+1) -> R^n, got R^{dim} -> R^{n}")
        n_par = _numel_param(F)
        q = np.asarray([] if parameters is None else parameters, dtype=float).reshape(-1)
        if q.shape != (n_par,) or not np.all(np.isfinite(q)):
            raise ValueError(f"F takes {n_par} parameter value(s): pass them as `parameters` (finite numbers)")
        self.parameters = q
        self.F = F
        self.n = n
        self.dim = dim

        self.scale = np.ones(dim) if scale is None else np.asarray(scale, dtype=float).reshape(-1)
        if self.scale.shape != (dim,) or not np.all(np.isfinite(self.scale)) or np.any(self.scale <= 0):
            raise ValueError("scale must hold n+1 finite positive numbers")

        if parameter_index is not None:
            parameter_index = int(parameter_index)
            if not 0 <= parameter_index < dim:
                raise ValueError(f"parameter_index {parameter_index} out of range for dimension {dim}")
        self.parameter_index = parameter_index
        self.detect_bp = bool(detect_bp)

        if bounds is None:
            lower = np.full(dim, -np.inf)
            upper = np.full(dim, np.inf)
        else:
            lower = np.asarray(bounds[0], dtype=float).reshape(-1)
            upper = np.asarray(bounds[1], dtype=float).reshape(-1)
            if lower.shape != (dim,) or upper.shape != (dim,):
                raise ValueError("bounds must be two arrays of length n+1")
            if np.any(np.isnan(lower)) or np.any(np.isnan(upper)) or np.any(lower > upper):
                raise ValueError("bounds must satisfy lower <= upper (no NaN)")
        self.lower = lower
        self.upper = upper
        self.lower_u = lower / self.scale
        self.upper_u = upper / self.scale
        self.domain = domain

        self._user_labels, self._user_funcs = self._parse_test_functions(test_functions)
        ca_funcs = [(k, g) for k, g in enumerate(self._user_funcs) if isinstance(g, ca.Function)]
        self._py_funcs = [(k, g) for k, g in enumerate(self._user_funcs) if not isinstance(g, ca.Function)]
        self._ca_index = [k for k, _ in ca_funcs]
        for _, g in ca_funcs:
            if g.n_in() != 1 or _numel_in(g) not in (dim, dim + n_par) or _numel_out(g) != 1:
                raise ValueError("each CasADi test function must map R^(n+1) -> R (or R^(n+1+p) -> R: x, then p)")

        kernels = _kernels(F, tuple(g for _, g in ca_funcs), self.scale)
        q = self.parameters

        def bound(fn: ca.Function, leading: int) -> InPlaceFunction:
            """An in-place evaluator of a kernel with the parameter values written once behind its leading inputs."""
            evaluator = InPlaceFunction(fn)
            evaluator.arg[leading:] = q
            return evaluator

        self._fj = bound(kernels.fj, dim)
        self._G = None if kernels.G is None else bound(kernels.G, dim)
        self._step_kernel = None if kernels.step is None else bound(kernels.step, 2 * dim + 1)
        self._point_kernel = None if kernels.point is None else bound(kernels.point, dim)
        self._zeros_u = np.zeros(dim)
        self._zeros_fj = np.zeros(self._fj.flat.size)
        if self._step_kernel is not None:
            res, flat = self._step_kernel.res, self._step_kernel.flat
            self._step_fj = flat[: n + n * dim]  # F and J, for the finiteness check
            self._zeros_step_fj = np.zeros(n + n * dim)
            self._step_views = (res[0].reshape(-1), res[1], res[2].reshape(-1), flat[-2:])
        if self._point_kernel is not None:
            self._zeros_point = np.zeros(self._point_kernel.flat.size)

        labels = []
        oriented = []
        if self.parameter_index is not None:
            labels.append("LP")
            oriented.append(True)
        if self.detect_bp:
            labels.append("BP")
            oriented.append(True)
        labels += self._user_labels
        oriented += [False] * len(self._user_labels)
        self.labels: list[str] = labels
        # Test values that flip sign with the tangent orientation (needed when a
        # backward half-branch is reversed and joined to the forward half).
        self.oriented = np.array(oriented, dtype=bool)
        # Sign changes of built-in tests whose neighbouring values are all below
        # this level are roundoff, not bifurcations: LP is a unit-tangent
        # component (absolute floor), BP has the scale of J (floor relative to
        # the largest |BP| on the branch).
        floor_abs, floor_rel = [], []
        for lab in labels:
            floor_abs.append(1e-10 if lab == "LP" else 0.0)
            floor_rel.append(1e-10 if lab == "BP" else 0.0)
        self.noise_floor_abs = np.array(floor_abs)
        self.noise_floor_rel = np.array(floor_rel)

    @staticmethod
    def _parse_test_functions(spec: TestFunctionSpec) -> tuple[list[str], list[Any]]:
        if spec is None:
            return [], []
        items = list(spec.items()) if isinstance(spec, Mapping) else list(spec)
        labels, funcs = [], []
        for item in items:
            label, g = item
            label = str(label)
            if label in RESERVED_LABELS:
                raise ValueError(f"test-function label {label!r} is reserved")
            if label in labels:
                raise ValueError(f"duplicate test-function label {label!r}")
            if not (isinstance(g, ca.Function) or callable(g)):
                raise TypeError(f"test function {label!r} is neither a casadi.Function nor callable")
            labels.append(label)
            funcs.append(g)
        return labels, funcs

    # -- coordinates -------------------------------------------------------
    def to_internal(self, x: Sequence[float]) -> np.ndarray:
        return np.asarray(x, dtype=float).reshape(-1) / self.scale

    def to_external(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(u, dtype=float) * self.scale

    def tangent_to_external(self, t: np.ndarray) -> np.ndarray:
        v = np.asarray(t, dtype=float) * self.scale
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    def inside(self, u: np.ndarray) -> bool:
        return bool((u >= self.lower_u).all() and (u <= self.upper_u).all())

    # -- evaluation --------------------------------------------------------
    def eval_FJ(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(F, J) at u in scaled coordinates, or None outside the domain
        (non-finite values or the domain predicate says no)."""
        # x @ 0 is NaN exactly when x holds a NaN or an infinity (0 * inf = NaN): one BLAS call per check
        if math.isnan(u @ self._zeros_u):
            return None
        if self.domain is not None and not self.domain(self.to_external(u)):
            return None
        Fo, Jo = self._fj(u)
        if math.isnan(self._fj.flat @ self._zeros_fj):
            return None
        return Fo.reshape(-1).copy(), np.ascontiguousarray(Jo)

    # -- fused kernels: one CasADi call per Newton iteration and per accepted point ----------------
    def newton_step(
        self, u: np.ndarray, c: np.ndarray, c_value: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float] | None:
        """(F, J, du, max|F|, max|du|) at u: du is the Newton step of the bordered system [J; c^T] du =
        -[F; c.u - c_value] (non-finite where that matrix is singular); None outside the domain (as `eval_FJ`).

        The arrays are views of the kernel's buffers, overwritten by the next call: copy what is kept."""
        if math.isnan(u @ self._zeros_u):
            return None
        if self.domain is not None and not self.domain(self.to_external(u)):
            return None
        kernel = self._step_kernel
        if kernel is None:
            ev = self.eval_FJ(u)
            if ev is None:
                return None
            F, J = ev
            du = small_linalg.solve(np.vstack([J, c[None, :]]), -np.append(F, c @ u - c_value))
            return F, J, du, float(np.abs(F).max()), float(np.abs(du).max())
        arg, dim = kernel.arg, self.dim
        arg[:dim] = u
        arg[dim : 2 * dim] = c
        arg[2 * dim] = c_value
        kernel.run()
        if math.isnan(self._step_fj @ self._zeros_step_fj):
            return None
        F, J, du, norms = self._step_views
        return F, J, du, float(norms[0]), float(norms[1])

    def oriented_tangent(
        self, u: np.ndarray, J: np.ndarray, t_ref: np.ndarray, rank_tol: float
    ) -> tuple[np.ndarray, float, np.ndarray, bool]:
        """(t, det [J; t^T], test values, singular) at a point u of the curve with Jacobian J there.

        t is the unit kernel vector of J oriented along t_ref (t.t_ref >= 0); singular says that J is
        numerically rank deficient (smallest singular value <= rank_tol * max(1, largest)), and then t is
        arbitrary within the kernel.  The same test as `newton.null_vector`, without an SVD where the product of
        the singular values already rules rank deficiency out."""
        kernel = self._point_kernel
        if kernel is not None:
            out = kernel(u)
            if not math.isnan(kernel.flat @ self._zeros_point):
                k, knorm, jnorm = out[0].reshape(-1), float(out[1][0, 0]), float(out[2][0, 0])
                # s_min >= prod(s) / s_max^(n-1) >= |k| / ||J||_F^(n-1) > rank_tol * max(1, ||J||_F) >= the bound
                if knorm > self._rank_bound(jnorm, rank_tol):
                    sign = 1.0 if k @ t_ref >= 0 else -1.0
                    t = (sign / knorm) * k
                    det = sign * knorm
                    user = out[3].reshape(-1) if len(out) > 3 else None
                    return t, det, self.test_values(u, J, t, det, user), False
        t, singular = small_linalg.null_vector(J, rank_tol)
        if t @ t_ref < 0:
            t = -t
        det = bordered_det(J, t)
        return t, det, self.test_values(u, J, t, det), singular

    def _rank_bound(self, jnorm: float, rank_tol: float) -> float:
        return rank_tol * max(1.0, jnorm) * jnorm ** (self.n - 1)

    def residual(self, x: Sequence[float]) -> float:
        """max |F(x)| in original coordinates (NaN/inf propagate)."""
        xv = np.asarray(x, dtype=float).reshape(-1)
        args = [xv, self.parameters] if self.F.n_in() == 2 else [xv]
        return float(np.max(np.abs(np.asarray(self.F(*args)).reshape(-1))))

    def test_values(
        self, u: np.ndarray, J: np.ndarray, t: np.ndarray, det: float | None = None, user_ca: np.ndarray | None = None
    ) -> np.ndarray:
        """All test-function values at a point, in the order of ``self.labels``.

        det: det [J; t^T] if the caller has it already (the BP test value); user_ca: the values of the CasADi
        test functions at u, likewise."""
        vals = np.empty(len(self.labels))
        k = 0
        if self.parameter_index is not None:
            vals[0] = t[self.parameter_index]
            k = 1
        if self.detect_bp:
            vals[k] = bordered_det(J, t) if det is None else det
            k += 1
        if self._user_funcs:
            user = vals[k:]
            if self._G is not None:
                user[self._ca_index] = (self._G(u)[0] if user_ca is None else user_ca).reshape(-1)
            if self._py_funcs:
                x = self.to_external(u)
                for i, g in self._py_funcs:
                    user[i] = float(np.asarray(g(x)).reshape(-1)[0])
        return vals
