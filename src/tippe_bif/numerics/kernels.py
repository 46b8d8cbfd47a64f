"""The kernel compiler of the continuation core: the CasADi Functions a `ContinuationProblem` evaluates, built once.

From F (and the CasADi test functions and coordinate scales of a problem) it builds, in scaled coordinates u:
F and its AD Jacobian as one lean SX Function, the test functions, the fused Newton step of the bordered system
(Gaussian elimination with partial pivoting written out symbolically, `pivoted_solve`) and the per-point kernel
(the tangent from the cofactors of J).  They are cached by the identity of the Functions (`IdentityCache`), so a
family of problems that differ only in a parameter vector shares them, and evaluated in place on numpy arrays
(`InPlaceFunction`).  `lean_function` / `as_sx` expand MX graphs to SX where they can, and say once where not.
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from tippe_bif.logs import log_once

log = logging.getLogger(__name__)


def numel_in(f: ca.Function) -> int:
    return int(f.size1_in(0) * f.size2_in(0))


def numel_out(f: ca.Function) -> int:
    return int(f.size1_out(0) * f.size2_out(0))


def numel_param(F: ca.Function) -> int:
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
        self.arg = np.zeros(numel_in(fn))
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


COFACTOR_MAX_DIM = 6  # the point kernel's cofactor expansion grows like dim!: beyond this the SVD path is used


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
class Kernels:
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
    step and point exist where F and G expand to SX (every closed form does) and dim <= COFACTOR_MAX_DIM;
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


_CACHE = IdentityCache()


def kernels_for(F: ca.Function, tests: tuple[ca.Function, ...], scale: np.ndarray) -> Kernels:
    """The kernels of F with these CasADi test functions and scale, built once per process (see ContinuationProblem)."""
    return _CACHE.get((F, *tests), scale.tobytes(), lambda: _build(F, tests, scale))


def _build(F: ca.Function, tests: tuple[ca.Function, ...], scale: np.ndarray) -> Kernels:
    dim, n = numel_in(F), numel_out(F)
    n_par = numel_param(F)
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
    if not fj.is_a("SXFunction") or (G is not None and not G.is_a("SXFunction")) or dim > COFACTOR_MAX_DIM:
        return Kernels(fj, G, None, None)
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
    return Kernels(fj, G, step, point)


def _with_p(x: Any, q: Any, g: ca.Function) -> Any:
    """The argument of a test function: x, or [x; p] for one that also takes the parameters."""
    return ca.vertcat(x, q) if numel_in(g) > x.numel() else x


def as_sx(fn: ca.Function) -> ca.Function | None:
    """fn as an SX Function (itself, or expanded), or None where it does not expand."""
    if fn.is_a("SXFunction"):
        return fn
    try:
        return fn.expand()
    except RuntimeError as exc:  # CasADi's error for a graph that does not expand
        log_once(log, logging.INFO, "Function %s does not expand to SX (%s)", fn.name(), exc)
        return None
