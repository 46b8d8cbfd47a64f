"""Which tops invert: the classification of a top (alpha, lam) from its rolling family, by the analyser itself.

`classify` continues the rolling precessions (W > 0; W -> -W is their mirror image) in Jellett's L at the
top's lam (`parameter_space.continuation(vary="L")`) and reads the classification off the branch:

  L_upright, L_inverted  the L of its BP ends (root finding on the vertical state, so found at any W up to
                         HANGING_W): upright spinning is unstable above L_upright, inverted spinning stable above
                         L_inverted (None where the family does not reach that vertical state)
  ueda_group             "I" (no L_upright: upright spinning stable at every spin, the top cannot invert),
                         "II" (both: it inverts above a spin threshold), "III" (no L_inverted: inverted spinning
                         is never stable, a fast top ends hanging at an angle)
  tilted_family          "all stable", "one fold" or "all unstable": the sign of sigma (the slow (W, Theta)
                         flow across the family, the same for viscous and dry friction) along the branch
  fold                   the LP of the branch (where sigma changes sign): its L, W, Theta
  hanging_angle          group III: the limit of the family's stable tilt as W (and the spin) grows, by root
                         finding on rolling(W, cos Theta) = 0 at W = HANGING_W (the residual's 1/W^2 term is then
                         below rounding)

`Classification.end_state(spin, tilt)` follows the first-order theory along the level curve of L of the launch
(L = lam spin (cos tilt - alpha), conserved by viscous and dry friction): the top moves along it, away from
the launch in the direction of the slow flow there, until it reaches the first stable steady state on it
(upright, a rolling precession with that L, or inverted).  Along the curve the states are ordered by the arc
s = Theta on its branch W+ (the larger root of (1 - alpha x) W^2 - L W - (x - alpha) = 0, x = cos Theta,
which starts at upright), s = 2 Theta_t - Theta on the smaller root W- beyond the turning point Theta_t where
the two meet (that branch ends at W -> 0, where the averaged variables are singular).

A law with pivot torque (Contensou) drains Jellett's L and has no rolling precessions: its Classification has
the groups of the linearised vertical thresholds at its eps (which depend on eps), no tilted family, and
`end_state` raises ValueError (use `tippe_bif.outcome` for such a top).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.parameter_space import continuation
from tippe_bif.analysis.slow_functions import fold_expression, free_slow_functions
from tippe_bif.analysis.vertical import vertical_thresholds
from tippe_bif.model.averaged import averaged_rates
from tippe_bif.model.evolutionary import jellett_from_cos, precession_from_momenta, rolling_residual_from_cos
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import TopParameters, takes_top

UEDA_GROUPS = ("I", "II", "III")
TILTED_FAMILY = ("all stable", "one fold", "all unstable")
END_STATES = ("upright", "tilted", "inverted")
CLASSIFY_W_MAX = 20.0  # the branch is traced up to |W| = 20, far enough to see its stability settle
CLASSIFY_L_RANGE = (0.0, 200.0)
HANGING_W = 1e6
END_OFFSET = 1e-4  # rad from a vertical state where the family's stability at that end is read
# coarser steps than the default: the branch only has to show where sigma changes sign, and its BP and LP are located
# by the core to its tolerance whatever the step (4x fewer points, for the charts' thousands of tops)
CLASSIFY_STEPS = {"initial_step": 0.05, "max_step": 0.2}


@dataclass(frozen=True)
class Fold:
    """The fold (LP) of the rolling family at fixed lam: its Jellett constant and state."""

    L: float
    W: float
    theta: float


@dataclass(frozen=True)
class _Family:
    """The W > 0 branch of the rolling family at the top's lam, as traced (internal to end_state)."""

    W: np.ndarray
    theta: np.ndarray
    L: np.ndarray


@dataclass(frozen=True, repr=False)
class Classification:
    """Where a top (lam, alpha, mu, rho) lies in the classification; see the module docstring."""

    model: str
    lam: float
    alpha: float
    mu: float
    rho: float
    ueda_group: str
    tilted_family: str | None
    L_upright: float | None
    L_inverted: float | None
    fold: Fold | None
    hanging_angle: float | None
    note: str = ""
    _family: _Family | None = field(default=None, compare=False)

    def __repr__(self) -> str:
        def f(v):
            return "None" if v is None else f"{v:.4g}"

        fold = "None" if self.fold is None else f"L={self.fold.L:.4g}"
        return (
            f"Classification({self.model}, lam={self.lam:g}, alpha={self.alpha:g}: group {self.ueda_group}, "
            f"tilted family {self.tilted_family}, L_upright={f(self.L_upright)}, L_inverted={f(self.L_inverted)}, "
            f"fold {fold}, hanging_angle={f(self.hanging_angle)})"
        )

    def end_state(self, spin, tilt=0.0) -> tuple[str, float]:
        """(state, Theta) where the first-order theory takes a top launched with `spin` at `tilt` (module
        docstring); state is "upright", "tilted" or "inverted"."""
        if self._family is None:
            raise AnalysisError(
                f"{self.model} friction drains Jellett's L (pivot torque): the first-order theory has no end state "
                "fixed by the launch's L; simulate the top instead (tippe_bif.outcome)",
                "law",
            )
        spin, tilt = float(spin), float(tilt)
        if not (np.isfinite(spin) and spin != 0 and 0 <= tilt < np.pi):
            raise AnalysisError(f"end_state needs a finite non-zero spin and 0 <= tilt < pi; got {spin!r}, {tilt!r}")
        L_launch = self.lam * spin * (np.cos(tilt) - self.alpha)
        mirror = -1.0 if L_launch < 0 else 1.0  # the mirror image W -> -W has -L: follow it on W > 0
        L0 = abs(L_launch)
        states = self._states_with(L0)
        if tilt == 0.0:
            s0, direction = 0.0, 1.0  # from upright spinning the fast precession W+ takes it away
        else:
            pairs = precession_from_momenta(self.lam * spin, self.lam * spin * np.cos(tilt))
            W0, th0 = min(pairs, key=lambda p: abs(p[1] - tilt))  # the precession the launch nutates about
            s0, ds_dtheta = _arc_position(mirror * W0, np.cos(th0), L0, self.alpha)
            rate = averaged_rates(self.model, W0, th0, lam=self.lam, alpha=self.alpha, mu=self.mu, rho=self.rho)
            direction = np.sign(float(rate["theta"])) * ds_dtheta
        for s, state, theta, stable in states if direction > 0 else reversed(states):
            if stable and (s >= s0 if direction > 0 else s <= s0):
                return state, theta
        return "tilted", float("nan")  # runs into W -> 0 without a stable state: not reached by the theory

    def _states_with(self, L0):
        """[(s, state, Theta, stable)] along the level curve L = L0, ordered by s."""
        out = [(0.0, "upright", 0.0, self.L_upright is None or L0 < self.L_upright)]
        fam = self._family
        assert fam is not None
        d = fam.L - L0
        law_sf = free_slow_functions(self.model)
        for k in np.flatnonzero(np.isfinite(d[:-1]) & (d[:-1] * d[1:] <= 0) & (d[:-1] != d[1:])):
            W, x = _rolling_state_with(L0, fam.W[k], np.cos(fam.theta[k]), self.lam, self.alpha)
            th = float(np.arccos(np.clip(x, -1, 1)))
            if th < 1e-9 or th > np.pi - 1e-9:
                continue  # the family's end on a vertical state is that state, listed separately
            sigma = float(law_sf["sigma"]([W, th, self.lam, self.alpha, self.mu, self.rho]))
            out.append((_arc_position(W, x, L0, self.alpha)[0], "tilted", th, sigma < 0))
        if _turning_cos(L0, self.alpha) < -1:  # the level curve reaches the inverted state
            out.append((np.pi, "inverted", np.pi, self.L_inverted is not None and L0 > self.L_inverted))
        return sorted(out)


def _turning_cos(L0, alpha) -> float:
    """cos Theta_t where the two roots W+- of the level curve L = L0 meet (-inf where they never do)."""
    # (1 - alpha x)(alpha - x) = L0^2 / 4, i.e. alpha x^2 - (1 + alpha^2) x + alpha - L0^2/4 = 0, smaller root
    b = 1 + alpha**2
    disc = b**2 - 4 * alpha * (alpha - L0**2 / 4)
    return (b - np.sqrt(disc)) / (2 * alpha) if disc >= 0 else -np.inf


def _arc_position(W, x, L0, alpha) -> tuple[float, float]:
    """(s, ds/dTheta) of the point (W, x = cos Theta) on the level curve L = L0 >= 0, a loop through upright:
    s = Theta on the fast branch W+, s = -Theta on the slow branch W- < 0 (x > alpha, it ends at W -> 0- on
    x = alpha), s = 2 Theta_t - Theta on W- > 0 beyond the turning point Theta_t (it ends at W -> 0+)."""
    theta = float(np.arccos(np.clip(x, -1, 1)))
    disc = max(L0**2 + 4 * (1 - alpha * x) * (x - alpha), 0.0)
    w_plus = (L0 + np.sqrt(disc)) / (2 * (1 - alpha * x))
    w_minus = (L0 - np.sqrt(disc)) / (2 * (1 - alpha * x))
    if abs(W - w_plus) <= abs(W - w_minus):
        return theta, 1.0
    if W < 0:
        return -theta, -1.0
    return 2 * float(np.arccos(np.clip(_turning_cos(L0, alpha), -1, 1))) - theta, -1.0


def _rolling_state_with(L0, W_guess, x_guess, lam, alpha):
    """The rolling precession (W, cos Theta) with Jellett constant L0 near the guess (CasADi's Newton rootfinder)."""
    v = ca.SX.sym("v", 2)
    g = ca.vertcat(rolling_residual_from_cos(v[0], v[1], lam, alpha), jellett_from_cos(v[0], v[1], alpha) - L0)
    solve = ca.rootfinder("rolling_with_L", "newton", ca.Function("g", [v], [g]), {"abstol": 1e-13})
    W, x = (float(c) for c in np.asarray(solve([W_guess, x_guess])).ravel())
    return W, x


def _vertical_end(x_v, lam, alpha) -> tuple[float, float] | None:
    """(W, L) where the family meets the vertical state x_v = +-1, by CasADi's Newton rootfinder on
    rolling(W, x_v) / W = 0 in u = 1/W^2 (in which it is linear and decreasing, so Newton is exact and free of the
    cancellation of the W^2 terms next to a group border); None where the root has u <= 1/HANGING_W^2, i.e. W
    beyond HANGING_W or no meeting at all (the family does not reach that vertical state)."""
    u = ca.SX.sym("u")
    W = 1 / ca.sqrt(u)
    r = ca.Function("r", [u], [rolling_residual_from_cos(W, x_v, lam, alpha) / W])
    u0 = 1 / HANGING_W**2
    if not float(r(u0)) > 0:  # r decreases in u: no root with u > u0
        return None
    root = float(ca.rootfinder("vertical", "newton", r, {"abstol": 1e-15})(u0))
    W_root = 1 / np.sqrt(root)
    return float(W_root), float(jellett_from_cos(W_root, x_v, alpha))


def _sigma_near_vertical(x_v, W_v, top, sf) -> float:
    """sigma on the family END_OFFSET rad from the vertical state x_v (where sigma itself vanishes like
    sin^2 Theta): its sign is the family's stability at that end, whatever the continuation's step."""
    theta = END_OFFSET if x_v > 0 else np.pi - END_OFFSET
    w = ca.SX.sym("w")
    r = ca.Function("r", [w], [rolling_residual_from_cos(w, np.cos(theta), top.lam, top.alpha)])
    W = float(ca.rootfinder("near_vertical", "newton", r, {"abstol": 1e-14})(W_v))
    return float(sf["sigma"]([W, theta, top.lam, top.alpha, top.mu, top.rho]))


def _fold_near(W0, x0, lam, alpha) -> Fold | None:
    """The fold (rolling = 0, fold = 0) by Newton from (W0, cos Theta = x0); None if it does not converge onto the
    family (|cos Theta| <= 1)."""
    v = ca.SX.sym("v", 2)
    g = ca.vertcat(rolling_residual_from_cos(v[0], v[1], lam, alpha), fold_expression(v[0], v[1], lam, alpha))
    try:
        W, x = (float(c) for c in np.asarray(ca.rootfinder("fold", "newton", ca.Function("g", [v], [g]),
                                                           {"abstol": 1e-13})([W0, x0])).ravel())  # fmt: skip
    except RuntimeError:
        return None
    if not (abs(x) <= 1 and W > 0):
        return None
    return Fold(float(jellett_from_cos(W, x, alpha)), W, float(np.arccos(x)))


def _hanging_cos(x_guess, lam, alpha) -> float:
    """cos Theta of the family as W -> infinity: rolling(W, x)/W = (x - 1/W^2)/lam - (x - alpha) = 0 at W = HANGING_W."""
    x = ca.SX.sym("x")
    g = ca.Function("g", [x], [rolling_residual_from_cos(HANGING_W, x, lam, alpha) / HANGING_W])
    solve = ca.rootfinder("hanging", "newton", g, {"abstol": 1e-15})
    return float(solve(x_guess))


@takes_top
def classify(model, *, lam, alpha, mu, rho, eps) -> Classification:
    """The top's place in the (alpha, lam) classification (module docstring).  eps is used only by a law with
    pivot torque (Contensou), whose vertical thresholds depend on it; viscous and dry friction share one
    classification (their rolling precessions and their stability in the slow flow are the same)."""
    law = get_friction_law(model)
    top = TopParameters(lam, alpha, mu, rho, eps)
    if law.has_pivot_torque:
        th = vertical_thresholds(law.name, lam=top.lam, alpha=top.alpha, mu=top.mu, rho=top.rho, eps=top.eps)
        up = None if th["upright"] is None else top.lam * th["upright"] * (1 - top.alpha)
        inv = None if th["inverted"] is None else top.lam * th["inverted"] * (1 + top.alpha)
        return Classification(
            law.name, top.lam, top.alpha, top.mu, top.rho, _group(up, inv), None, up, inv, None, None,
            f"{law.name} friction: no rolling precessions (the pivot torque drains Jellett's L); L_upright and "
            f"L_inverted are lam n (1 -+ alpha) at the linearised spin thresholds for eps = {top.eps:g}, which depend "
            "on eps; no end state from L (simulate the top: tippe_bif.outcome)",
        )  # fmt: skip
    branches = continuation(
        law.name, vary="L", range=CLASSIFY_L_RANGE, lam=top.lam, alpha=top.alpha, mu=top.mu, rho=top.rho,
        W_max=CLASSIFY_W_MAX, continuation=CLASSIFY_STEPS,
    )  # fmt: skip
    positive = [b for b in branches if np.nanmedian(b.W) > 0]
    if len(positive) != 1:
        raise AnalysisError(f"expected one rolling family with W > 0 at lam = {top.lam:g}, found {len(positive)}")
    br = positive[0]
    # the BP ends by root finding on the vertical states: near a group border they lie beyond the traced W_max
    ends = {x_v: _vertical_end(x_v, top.lam, top.alpha) for x_v in (1.0, -1.0)}
    up = None if ends[1.0] is None else ends[1.0][1]
    inv = None if ends[-1.0] is None else ends[-1.0][1]
    sigma = br.indicators["sigma"]
    sf = free_slow_functions(law.name)
    # sigma changes sign only at the (at most one) fold, so the stability at the two ends decides the family;
    # at a vertical end it is read next to the vertical state, so that a fold arbitrarily close to it counts
    end_sigma = [_sigma_near_vertical(x_v, e[0], top, sf) for x_v, e in ends.items() if e is not None]
    if len(end_sigma) < 2:  # the other end runs to W -> infinity: the branch's point of largest W
        end_sigma.append(float(sigma[int(np.nanargmax(br.W))]))
    stable_ends = [v < 0 for v in end_sigma]
    family = "all stable" if all(stable_ends) else "all unstable" if not any(stable_ends) else "one fold"
    folds = [Fold(float(sp.L), sp.W, sp.theta) for sp in br.special_points if sp.label == "LP" and sp.L is not None]
    note = ""
    if family == "one fold" and not folds:  # the fold lies between the last traced point and a vertical end
        seeds = [(e[0], x_v * (1 - 1e-6)) for x_v, e in ends.items() if e is not None]
        folds = [f for f in (_fold_near(W0, x0, top.lam, top.alpha) for W0, x0 in seeds) if f is not None][:1]
        if not folds:
            note = "the family's stability changes, but its fold (next to a vertical state) was not located"
    elif family != "one fold" and folds:
        note = f"{len(folds)} fold(s) located on a family of one stability"
    hanging = None
    if inv is None:
        end = int(np.nanargmax(br.W))
        if sigma[end] < 0:
            hanging = float(np.arccos(np.clip(_hanging_cos(np.cos(br.theta[end]), top.lam, top.alpha), -1, 1)))
    return Classification(
        law.name, top.lam, top.alpha, top.mu, top.rho, _group(up, inv), family, up, inv,
        folds[0] if folds else None, hanging, note, _Family(br.W, br.theta, np.asarray(br.values)),
    )  # fmt: skip


def _group(L_upright, L_inverted) -> str:
    if L_upright is None:
        return "I"
    return "II" if L_inverted is not None else "III"
