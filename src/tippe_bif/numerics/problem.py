"""The continuation problem: F: R^(n+1) -> R^n as a CasADi Function, its AD Jacobian,
test functions, the box window, an optional domain predicate and coordinate scales.

Everything the tracer does happens in scaled coordinates u = x / scale, so that
arclength, step sizes and tolerances can be expressed in units natural for each
coordinate; callers only ever see original coordinates x (tangents are mapped back).
The CasADi Functions it evaluates are compiled (and shared between problems) by `tippe_bif.numerics.kernels`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from . import small_linalg
from .branch import RESERVED_LABELS
from .errors import NumericsError
from .kernels import InPlaceFunction, kernels_for, numel_in, numel_out, numel_param

TestFunctionSpec = Mapping[str, Any] | Sequence[tuple[str, Any]] | None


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
            raise NumericsError(
                f"F must have one input (or two: x, p) and one output, got {F.n_in()} and {F.n_out()}", "F"
            )
        dim = numel_in(F)
        n = numel_out(F)
        if n < 1 or dim != n + 1:
            raise NumericsError(f"F must map R^(n+1) -> R^n, got R^{dim} -> R^{n}", "F")
        n_par = numel_param(F)
        q = np.asarray([] if parameters is None else parameters, dtype=float).reshape(-1)
        if q.shape != (n_par,) or not np.all(np.isfinite(q)):
            raise NumericsError(
                f"F takes {n_par} parameter value(s): pass them as `parameters` (finite numbers)", "parameters"
            )
        self.parameters = q
        self.F = F
        self.n = n
        self.dim = dim

        self.scale = np.ones(dim) if scale is None else np.asarray(scale, dtype=float).reshape(-1)
        if self.scale.shape != (dim,) or not np.all(np.isfinite(self.scale)) or np.any(self.scale <= 0):
            raise NumericsError("scale must hold n+1 finite positive numbers", "scale")

        if parameter_index is not None:
            parameter_index = int(parameter_index)
            if not 0 <= parameter_index < dim:
                raise NumericsError(
                    f"parameter_index {parameter_index} out of range for dimension {dim}", "parameter_index"
                )
        self.parameter_index = parameter_index
        self.detect_bp = bool(detect_bp)

        if bounds is None:
            lower = np.full(dim, -np.inf)
            upper = np.full(dim, np.inf)
        else:
            lower = np.asarray(bounds[0], dtype=float).reshape(-1)
            upper = np.asarray(bounds[1], dtype=float).reshape(-1)
            if lower.shape != (dim,) or upper.shape != (dim,):
                raise NumericsError("bounds must be two arrays of length n+1", "bounds")
            if np.any(np.isnan(lower)) or np.any(np.isnan(upper)) or np.any(lower > upper):
                raise NumericsError("bounds must satisfy lower <= upper (no NaN)", "bounds")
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
            if g.n_in() != 1 or numel_in(g) not in (dim, dim + n_par) or numel_out(g) != 1:
                raise NumericsError(
                    "each CasADi test function must map R^(n+1) -> R (or R^(n+1+p) -> R: x, then p)", "test_functions"
                )

        kernels = kernels_for(F, tuple(g for _, g in ca_funcs), self.scale)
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
                raise NumericsError(f"test-function label {label!r} is reserved", "test_functions")
            if label in labels:
                raise NumericsError(f"duplicate test-function label {label!r}", "test_functions")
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
