"""The fused kernels of the continuation core, checked from outside: LAPACK, the SVD, closed-form curves.

`ContinuationProblem` evaluates one CasADi call per Newton iteration (F, J and the step of the bordered system,
solved by `pivoted_solve`) and one per accepted point (the tangent from the cofactors of J, det [J; t^T] and the
test functions).  Problems that differ only in a parameter input share those kernels.  Here: the symbolic solve
against numpy's LAPACK solve, the cofactor tangent against the SVD null vector, parametrised circles against
their closed form and against problems with the constant written into F, and the generic path (no kernels) on
a problem too large for the cofactor expansion.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tippe_bif.numerics import ContinuationProblem, ContinuationSettings, continue_branch
from tippe_bif.numerics.kernels import pivoted_solve

RNG = np.random.default_rng(20261216)


def _solver(m: int) -> ca.Function:
    A, b = ca.SX.sym("A", m, m), ca.SX.sym("b", m)
    return ca.Function("solve", [A, b], [pivoted_solve(A, b)])


@pytest.mark.parametrize("m", [2, 3, 4, 5])
def test_pivoted_solve_matches_lapack(m):
    solve = _solver(m)
    for _ in range(20):
        A = RNG.normal(size=(m, m))
        A[0, 0] = 0.0  # no pivoting would divide by zero here
        b = RNG.normal(size=m)
        x = np.array(solve(A, b)).ravel()
        x_ref = np.linalg.solve(A, b)
        assert np.abs(x - x_ref).max() <= 1e-12 * max(1.0, np.abs(x_ref).max())


def test_pivoted_solve_is_as_accurate_as_lapack_when_ill_conditioned():
    solve = _solver(3)
    for cond in (1e6, 1e10):
        U, _ = np.linalg.qr(RNG.normal(size=(3, 3)))
        V, _ = np.linalg.qr(RNG.normal(size=(3, 3)))
        A = U @ np.diag([1.0, cond**-0.5, 1.0 / cond]) @ V.T
        b = RNG.normal(size=3)
        residual = np.abs(A @ np.array(solve(A, b)).ravel() - b).max()
        residual_lapack = np.abs(A @ np.linalg.solve(A, b) - b).max()
        assert residual <= 100 * max(residual_lapack, 1e-16)


def test_pivoted_solve_of_a_singular_matrix_is_not_finite():
    x = np.array(_solver(3)(np.zeros((3, 3)), np.ones(3))).ravel()
    assert not np.isfinite(x).all()


def _random_problem(dim: int) -> tuple[ContinuationProblem, ca.Function]:
    """F(x) = A x + 0.1 sin(B x) with random A, B: R^dim -> R^(dim-1)."""
    x = ca.SX.sym("x", dim)
    A, B = RNG.normal(size=(dim - 1, dim)), RNG.normal(size=(dim - 1, dim))
    F = ca.Function("F", [x], [ca.mtimes(ca.DM(A), x) + 0.1 * ca.sin(ca.mtimes(ca.DM(B), x))])
    return ContinuationProblem(F, scale=RNG.uniform(0.5, 2.0, size=dim)), ca.Function("J", [x], [ca.jacobian(F(x), x)])


@pytest.mark.parametrize("dim", [2, 3, 4, 6])
def test_cofactor_tangent_is_the_svd_null_vector(dim):
    problem, _ = _random_problem(dim)
    for _ in range(10):
        u = RNG.normal(size=dim)
        J = problem.eval_FJ(u)[1]
        t_ref = RNG.normal(size=dim)
        t, det, _g, singular = problem.oriented_tangent(u, J, t_ref, 1e-12)
        assert not singular
        null = np.linalg.svd(J)[2][-1]
        null = null if null @ t_ref >= 0 else -null
        assert t @ t_ref >= 0
        assert np.abs(t - null).max() <= 1e-12
        assert abs(det - np.linalg.det(np.vstack([J, t]))) <= 1e-12 * max(1.0, abs(det))


def test_rank_deficient_jacobian_is_reported_singular():
    x = ca.SX.sym("x", 2)
    problem = ContinuationProblem(ca.Function("F", [x], [x[0] * x[1]]))  # J = (x1, x0) vanishes at the origin
    u = np.zeros(2)
    _t, _det, _g, singular = problem.oriented_tangent(u, problem.eval_FJ(u)[1], np.array([1.0, 0.0]), 1e-12)
    assert singular
    _t, _det, _g, singular = problem.oriented_tangent(
        np.array([1.0, 0.0]), problem.eval_FJ(np.array([1.0, 0.0]))[1], np.array([1.0, 0.0]), 1e-12
    )
    assert not singular


def _circle() -> ca.Function:
    """x^2 + y^2 - r^2 with the radius r as F's parameter input."""
    x, r = ca.SX.sym("x", 2), ca.SX.sym("r")
    return ca.Function("circle", [x, r], [x[0] ** 2 + x[1] ** 2 - r**2])


@pytest.mark.parametrize("radius", [0.5, 1.0, 2.5])
def test_parametrised_circle_matches_its_closed_form_and_the_baked_constant(radius):
    F = _circle()
    settings = ContinuationSettings(max_step=0.1)
    shared = continue_branch(ContinuationProblem(F, parameter_index=0, parameters=[radius]), [radius, 0.0], settings)
    x = ca.SX.sym("x", 2)
    baked = ca.Function("circle_r", [x], [x[0] ** 2 + x[1] ** 2 - radius**2])
    alone = continue_branch(ContinuationProblem(baked, parameter_index=0), [radius, 0.0], settings)
    assert shared.closed and alone.closed
    assert np.abs(np.hypot(shared.x[:, 0], shared.x[:, 1]) - radius).max() <= 1e-12
    assert shared.x.shape == alone.x.shape and np.abs(shared.x - alone.x).max() <= 1e-12
    folds = sorted(sp.x[0] for sp in shared.special_points if sp.label == "LP")  # where dx/ds = 0: x = +-r
    assert np.allclose(folds, [-radius, radius], atol=1e-10)


def test_problems_sharing_kernels_do_not_interfere():
    F = _circle()
    settings = ContinuationSettings(max_step=0.1)
    small = ContinuationProblem(F, parameter_index=0, parameters=[0.5])
    large = ContinuationProblem(F, parameter_index=0, parameters=[3.0])
    first = continue_branch(small, [0.5, 0.0], settings)
    other = continue_branch(large, [3.0, 0.0], settings)
    again = continue_branch(small, [0.5, 0.0], settings)
    assert np.array_equal(first.x, again.x)
    assert np.abs(np.hypot(other.x[:, 0], other.x[:, 1]) - 3.0).max() <= 1e-12
    assert small.residual([0.5, 0.0]) == 0.0 and large.residual([3.0, 0.0]) == 0.0


def test_missing_or_wrong_parameters_are_errors():
    F = _circle()
    with pytest.raises(ValueError, match="parameter"):
        ContinuationProblem(F)
    with pytest.raises(ValueError, match="parameter"):
        ContinuationProblem(F, parameters=[1.0, 2.0])
    with pytest.raises(ValueError, match="parameter"):
        ContinuationProblem(F, parameters=[float("nan")])


def test_a_problem_beyond_the_cofactor_kernels_is_traced_by_the_generic_path():
    """Seven unknowns (the point kernel's cofactor expansion stops at six): the SVD path gives the same loop."""
    x = ca.SX.sym("x", 7)
    eqs = [x[0] ** 2 + x[1] ** 2 - 1.0] + [x[k] - x[0] * (k - 1) for k in range(2, 7)]
    problem = ContinuationProblem(ca.Function("F", [x], [ca.vertcat(*eqs)]), parameter_index=1)
    assert problem._point_kernel is None  # the generic path is the one under test here
    start = np.array([1.0, 0.0] + [k - 1.0 for k in range(2, 7)])
    br = continue_branch(problem, start, ContinuationSettings(max_step=0.1))
    assert br.closed
    assert np.abs(np.hypot(br.x[:, 0], br.x[:, 1]) - 1.0).max() <= 1e-12
    assert np.abs(br.x[:, 2:] - br.x[:, :1] * np.arange(1, 6)).max() <= 1e-12
    folds = sorted(sp.x[1] for sp in br.special_points if sp.label == "LP")  # where d x1/ds = 0: x1 = +-1
    assert np.allclose(folds, [-1.0, 1.0], atol=1e-10)


def test_problems_from_one_function_traced_in_threads_agree_with_serial():
    """The kernels are shared; each problem has its own buffers: threads (a threaded Dask worker) trace the same
    curves as one thread does."""
    from concurrent.futures import ThreadPoolExecutor

    F = _circle()
    settings = ContinuationSettings(max_step=0.05)
    radii = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]

    def trace(radius):
        return continue_branch(ContinuationProblem(F, parameter_index=0, parameters=[radius]), [radius, 0.0], settings)

    serial = [trace(r) for r in radii]
    with ThreadPoolExecutor(max_workers=3) as pool:
        threaded = list(pool.map(trace, radii))
    for a, b in zip(serial, threaded):
        assert np.array_equal(a.x, b.x)
