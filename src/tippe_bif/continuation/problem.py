"""The continuation problem: F: R^(n+1) -> R^n as a CasADi Function, its AD Jacobian,
test functions, the box window, an optional domain predicate and coordinate scales.

Everything the tracer does happens in scaled coordinates u = x / scale, so that
arclength, step sizes and tolerances can be expressed in units natural for each
coordinate; callers only ever see original coordinates x (tangents are mapped back).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from . import small_linalg
from .branch import RESERVED_LABELS

TestFunctionSpec = Mapping[str, Any] | Sequence[tuple[str, Any]] | None


def _numel_in(f: ca.Function) -> int:
    return int(f.size1_in(0) * f.size2_in(0))


def _numel_out(f: ca.Function) -> int:
    return int(f.size1_out(0) * f.size2_out(0))


def lean_function(fn: ca.Function) -> ca.Function:
    """The same Function as SX with common subexpressions merged, where it expands (not every MX graph does).

    SX evaluation is much cheaper per call than MX, and the expressions of the slow functions repeat whole
    subtrees (the Jacobian re-uses the value's): CasADi's cse merges identical nodes, so every output is
    computed by the very same operations, bit for bit, in ~40 % fewer instructions.
    """
    try:
        sx = fn.expand()
    except Exception:  # noqa: BLE001 - any expansion failure just means "keep MX"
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
        """The outputs at u, as views of the internal arrays (overwritten by the next call: copy to keep)."""
        self.arg[:] = u
        self._run()
        return self.res

    def __getstate__(self) -> dict:
        return {"fn": self.fn}

    def __setstate__(self, state: dict) -> None:
        self.fn = state["fn"]
        self._setup()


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
        One input (n+1 entries), one output (n entries).
    test_functions : mapping label -> g, or sequence of (label, g)
        Each g: R^(n+1) -> R, a CasADi Function (plain Python callables returning
        a float are accepted too). A sign change between two consecutive points
        yields a special point with that label. "LP", "BP", "EP" are reserved.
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
    ) -> None:
        if not isinstance(F, ca.Function):
            raise TypeError("F must be a casadi.Function")
        if F.n_in() != 1 or F.n_out() != 1:
            raise ValueError(f"F must have exactly one input and one output, got {F.n_in()} and {F.n_out()}")
        dim = _numel_in(F)
        n = _numel_out(F)
        if n < 1 or dim != n + 1:
            raise ValueError(f"F must map R^(n+1) -> R^n, got R^{dim} -> R^{n}")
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

        u = ca.MX.sym("u", dim)
        x = u * ca.DM(self.scale)
        y = F(ca.reshape(x, F.size1_in(0), F.size2_in(0)))
        y = ca.reshape(y, n, 1)
        fj = lean_function(ca.Function("FJ_scaled", [u], [ca.densify(y), ca.densify(ca.jacobian(y, u))]))
        self._fj = InPlaceFunction(fj)
        self._zeros_u = np.zeros(dim)
        self._zeros_fj = np.zeros(self._fj.flat.size)

        self._user_labels, self._user_funcs = self._parse_test_functions(test_functions)
        ca_funcs = [(k, g) for k, g in enumerate(self._user_funcs) if isinstance(g, ca.Function)]
        self._py_funcs = [(k, g) for k, g in enumerate(self._user_funcs) if not isinstance(g, ca.Function)]
        self._ca_index = [k for k, _ in ca_funcs]
        if ca_funcs:
            outs = []
            for _, g in ca_funcs:
                if g.n_in() != 1 or _numel_in(g) != dim or _numel_out(g) != 1:
                    raise ValueError("each CasADi test function must map R^(n+1) -> R")
                outs.append(ca.reshape(g(ca.reshape(x, g.size1_in(0), g.size2_in(0))), 1, 1))
            G = ca.Function("G_scaled", [u], [ca.densify(ca.vertcat(*outs))])
            self._G: InPlaceFunction | None = InPlaceFunction(G)
        else:
            self._G = None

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

    def residual(self, x: Sequence[float]) -> float:
        """max |F(x)| in original coordinates (NaN/inf propagate)."""
        xv = np.asarray(x, dtype=float).reshape(-1)
        return float(np.max(np.abs(np.asarray(self.F(xv)).reshape(-1))))

    def test_values(self, u: np.ndarray, J: np.ndarray, t: np.ndarray, det: float | None = None) -> np.ndarray:
        """All test-function values at a point, in the order of ``self.labels``.

        det: det [J; t^T] if the caller has it already (the BP test value)."""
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
                user[self._ca_index] = self._G(u)[0].reshape(-1)
            if self._py_funcs:
                x = self.to_external(u)
                for i, g in self._py_funcs:
                    user[i] = float(np.asarray(g(x)).reshape(-1)[0])
        return vals
