"""The curves of the averaged (W, Theta) plane at fixed lam: equilibria, nutation boundaries, organising curves.

Built on the generic continuation core (tippe_bif.numerics) with the slow functions of `slow_functions`; each
curve is a `tippe_bif.display.CurveBranch` (the curve type of `tippe_bif.curve` with its notebook display).

* equilibria (viscous, dry): the rolling precessions U = 0.  Stability on every point from the transverse
  index sigma (eigenvalue of the (W, Theta) flow across the curve; for dry friction, Filippov attractivity
  of the sliding set) and, for viscous friction, the sign of the nutation growth rate.  Special points:
  LP where sigma changes sign (fold of the rolling family at fixed Jellett constant L), HB where the
  nutation growth rate changes sign, EP at branch ends.  For dry friction the first-order nutation rate
  diverges to -infinity as U -> 0 (the seed's Xi1/|U| with Xi1 < 0); that expansion needs c omega0 << |U|
  and is not uniform as U -> 0, so `stable` on the dry sliding set is its attractivity in the averaged
  (W, Theta) flow alone (the full model sticks instead: see docs/theory.md).
* Contensou: the slow flow has no equilibria in the plane (docs/theory.md), so `equilibrium_branches`
  returns no branch; `organising_curves` traces what organises that flow instead: the no-slip curve U = 0
  and the nullclines dW/dtau = 0 and dTheta/dtau = 0.
* nutation boundaries: every component of {(1/a) da/dtau = 0} in the window, traced on the rate times a
  positive factor that removes its poles (see `slow_functions`).  `stable` on a boundary point
  says that the slow flow there carries the state into the region where the nutation decays.  Special
  points: HB where a boundary crosses the equilibrium curve (UZ where it crosses the no-slip curve of a law
  with pivot torque), BP where two boundary components cross, EP at ends.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tippe_bif.analysis.slow_functions import SlowFunctions, slow_functions
from tippe_bif.analysis.tracing import (
    check_window,
    evaluate_along,
    relabel_special_points,
    stable_flags,
    top_and_params,
    with_step_control,
)
from tippe_bif.display import CurveBranch, CurveList
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import takes_top
from tippe_bif.numerics import DEFAULT_CURVE_SETTINGS, find_curve_components

DEFAULT_GRID = (81, 81)


@takes_top
@honour_interrupts()
def equilibrium_branches(
    model, *, lam, alpha, mu, rho, window=None, grid=DEFAULT_GRID, amplitude="paper", continuation=None
) -> list[CurveBranch]:
    """Regular-precession equilibria of the averaged (W, Theta) flow in the window, with stability.

    window = (W_min, W_max, theta_min, theta_max), default (-5, 5, 0.05, pi - 0.05).  No window shows a whole
    rolling curve: W^2 = 1/((1 - lam) cos Theta + lam alpha) runs to infinity where the denominator vanishes (for
    lam = 1.5 at Theta = 0.93); a branch cut by the window ends with the stop reason "left the window".  For viscous and dry
    friction these are the rolling precessions; for Contensou friction there are none (an empty list: see
    `organising_curves`).  Each branch has arrays W, theta, stable, special points (LP, HB, EP) and stop
    reasons for both ends.
    """
    law = get_friction_law(model)
    w = check_window(window)
    top, params = top_and_params(lam, alpha, mu, rho)
    if law.has_pivot_torque:
        return CurveList()
    sf = slow_functions(law.name, lam=None, alpha=top.alpha, mu=top.mu, rho=top.rho, amplitude=amplitude)
    nutation_known = "slip" not in law.discontinuous_at
    tests = {"FOLD_L": sf["fold"]}
    if nutation_known:
        tests["HB"] = sf["growth"]
    raw = find_curve_components(
        sf["rolling"],
        w,
        grid,
        params=[top.lam],
        settings=with_step_control(DEFAULT_CURVE_SETTINGS, continuation),
        test_functions=tests,
        parameter_index=None,
        detect_bp=True,
    )
    out = []
    for br in raw:
        X = br.x
        XL = _with_lam(X, top.lam)
        sigma = evaluate_along(sf, "sigma", XL)
        growth = evaluate_along(sf, "growth", XL) if nutation_known else np.full(len(X), -np.inf)
        stable = stable_flags(sigma, growth)
        out.append(
            CurveBranch(
                kind="equilibria",
                model=law.name,
                W=X[:, 0],
                theta=X[:, 1],
                stable=stable,
                special_points=relabel_special_points(br, {"FOLD_L": "LP"}, stable=stable),
                stop_reasons=br.stop_reasons,
                closed=br.closed,
                params=params,
                indicators={"sigma": sigma, "growth": growth},
            )
        )
    return CurveList(out)


@takes_top
@honour_interrupts()
def nutation_boundaries(
    model, *, lam, alpha, mu, rho, window=None, grid=DEFAULT_GRID, amplitude="paper", continuation=None
) -> list[CurveBranch]:
    """Every component of the curve (1/a) da/dtau = 0 in the window (the borders of the regions where the
    nutation amplitude a grows), for the amplitude measure `amplitude` ("paper", "theta", "energy", "action").
    """
    law = get_friction_law(model)
    w = check_window(window)
    top, params = top_and_params(lam, alpha, mu, rho)
    plane = _plane_functions(law.name, top.alpha, top.mu, top.rho, amplitude)
    crossing_label = "UZ" if law.has_pivot_torque else "HB"
    raw = find_curve_components(
        plane.sf["growth_scaled"],
        w,
        grid,
        params=[top.lam],
        settings=with_step_control(DEFAULT_CURVE_SETTINGS, continuation),
        test_functions={crossing_label: plane.slip_times_W},
        parameter_index=None,
        detect_bp=True,
    )
    out = []
    for br in raw:
        X = br.x
        XL = _with_lam(X, top.lam)
        flux = np.array(plane.into_decay.map(len(X))(XL.T)).ravel()
        out.append(
            CurveBranch(
                kind="nutation boundary",
                model=law.name,
                W=X[:, 0],
                theta=X[:, 1],
                stable=flux < 0,
                special_points=relabel_special_points(br, {}),
                stop_reasons=br.stop_reasons,
                closed=br.closed,
                params=params,
                indicators={"flux": flux},
            )
        )
    return CurveList(out)


def _with_lam(X, lam):
    """Rows (W, Theta) with lam appended: the arguments of the slow functions of free lam."""
    return np.column_stack([X, np.full(len(X), float(lam))])


@dataclass(frozen=True)
class _PlaneFunctions:
    """The slow functions of free lam (z = (W, Theta, lam)) and those derived from them for the plane curves."""

    sf: SlowFunctions
    slip_times_W: ca.Function  # U W: vanishes with U but, unlike U, does not change sign through U's pole at W = 0
    into_decay: ca.Function  # grad(growth) . (dW, dTheta): < 0 where the flow enters the region of decay
    towards_less_slip: ca.Function  # grad(U) . (dW, dTheta): < 0 where the flow crosses towards decreasing U


@functools.lru_cache(maxsize=32)
def _plane_functions(law_name, alpha, mu, rho, amplitude) -> _PlaneFunctions:
    """Built once per law and top, for every lam: the plane curves at different lam then share the continuation
    core's kernels (lam is the curves' parameter input)."""
    sf = slow_functions(law_name, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    z = ca.SX.sym("z", 3)
    flow = ca.vertcat(sf["dW"](z), sf["dtheta"](z))

    def flux(name):
        return ca.dot(ca.gradient(sf[name](z), z)[:2], flow)

    return _PlaneFunctions(
        sf,
        ca.Function("UW", [z], [sf["U"](z) * z[0]]),
        ca.Function("into_decay", [z], [flux("growth")]),
        ca.Function("towards_less_slip", [z], [flux("U")]),
    )


def _crossing_towards_smaller_slip(plane, XL):
    """grad(U) . (dW, dTheta) < 0 along the curve (rows W, Theta, lam): the slow flow crosses it towards
    decreasing U."""
    return np.array(plane.towards_less_slip.map(len(XL))(XL.T)).ravel() < 0


@takes_top
@honour_interrupts()
def organising_curves(model, *, lam, alpha, mu, rho, window=None, grid=DEFAULT_GRID, continuation=None):
    """The no-slip curve U = 0 and the nullclines dW/dtau = 0, dTheta/dtau = 0 of the slow flow.

    For Contensou friction these organise the phase portrait in place of equilibria; `stable` is True where
    the flow crosses the curve towards decreasing U (no special meaning for the nullclines: all False).
    """
    law = get_friction_law(model)
    w = check_window(window)
    top, params = top_and_params(lam, alpha, mu, rho)
    plane = _plane_functions(law.name, top.alpha, top.mu, top.rho, "paper")
    out = []
    for kind, name in (("no-slip curve", "rolling"), ("nullcline dW=0", "dW"), ("nullcline dTheta=0", "dtheta")):
        settings = with_step_control(DEFAULT_CURVE_SETTINGS, continuation)
        curves = find_curve_components(plane.sf[name], w, grid, params=[top.lam], settings=settings, detect_bp=False)
        for br in curves:
            X = br.x
            flags = (
                _crossing_towards_smaller_slip(plane, _with_lam(X, top.lam))
                if name == "rolling"
                else np.zeros(len(X), bool)
            )
            out.append(
                CurveBranch(
                    kind=kind,
                    model=law.name,
                    W=X[:, 0],
                    theta=X[:, 1],
                    stable=flags,
                    special_points=relabel_special_points(br, {}),
                    stop_reasons=br.stop_reasons,
                    closed=br.closed,
                    params=params,
                )
            )
    return CurveList(out)


def nutation_boundary_family(model, lams, **kwargs):
    """The nutation boundaries at each lam of `lams`: a list of (lam, branches), for drawing how they move."""
    return [(float(lam), nutation_boundaries(model, lam=float(lam), **kwargs)) for lam in lams]
