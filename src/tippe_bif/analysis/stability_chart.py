"""Two-parameter continuation of the rolling family's special points in the (lam, L) plane (`stability_chart`).

Loci (`Locus`): "BP0" / "BPpi" where the family meets upright / inverted spinning, "LP" its folds, "HB" changes
of nutation stability (viscous only); the codimension-2 points where an LP locus ends on a BP locus.  The result
is a `StabilityChart` (unpacks as ``loci, points``).  The LP and HB loci are seeded from the closed-form no-slip
curve (`_locus_seeds`), the BP loci from the closed form on the vertical (`_vertical_seed`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from tippe_bif.analysis.slow_functions import slow_functions, vertical_chart_functions
from tippe_bif.analysis.tracing import (
    LAMBDA_CONTINUATION_SETTINGS,
    check_lam_range,
    evaluate_along,
    trace_new_branches,
    with_step_control,
)
from tippe_bif.curve import CurvePoint, frozen_array, value_span
from tippe_bif.display import ChartDisplay, LocusDisplay
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.parameters import takes_top
from tippe_bif.numerics import ContinuationProblem, continue_branch


@dataclass(frozen=True, kw_only=True, repr=False, eq=False)
class Locus(LocusDisplay):
    """A curve of special points in the (lam, L) plane, with the (W, Theta) it passes through (frozen, read-only
    arrays, as the traced curves)."""

    label: str
    lam: np.ndarray
    L: np.ndarray
    W: np.ndarray
    theta: np.ndarray
    stop_reasons: Sequence[str]
    note: str = ""

    def __post_init__(self) -> None:
        for name in ("lam", "L", "W", "theta"):
            object.__setattr__(self, name, frozen_array(getattr(self, name), float))
        object.__setattr__(self, "stop_reasons", tuple(self.stop_reasons))

    def __repr__(self) -> str:
        note = f", {self.note!r}" if self.note else ""
        return (
            f"Locus({self.label!r}, {len(self.lam)} points, lam {value_span(self.lam)}, L {value_span(self.L)}{note})"
        )


@takes_top
@honour_interrupts()
def stability_chart(
    model,
    *,
    lam_range=(0.6, 1.5),
    alpha,
    mu,
    rho,
    W_max=20.0,
    amplitude="paper",
    lambda_seeds=19,
    continuation=None,
):
    """Two-parameter continuation of the rolling family's special points in the (lam, L) plane.

    Loci: "BP0" where the family meets upright spinning (Theta = 0), "BPpi" where it meets inverted spinning
    (Theta = pi), "LP" folds of the family (sigma = 0), "HB" changes of nutation stability (viscous only).
    Returns a `StabilityChart` (unpacks as ``loci, points``): points are the codimension-2 ends of LP/HB loci on a
    BP locus, labelled "LP-BP" / "HB-BP", as CurvePoint objects with lam and L set.  A law with a pivot torque
    (Contensou) has no rolling family and no Jellett integral: both lists are empty and `note` says why (its
    vertical states still have spin thresholds: `vertical_thresholds`), as in the study's chart, which then
    shows the thresholds only.
    """
    law = get_friction_law(model)
    lo, hi = check_lam_range(lam_range, alpha, mu, rho)
    settings = with_step_control(LAMBDA_CONTINUATION_SETTINGS, continuation)
    chart_params = {"alpha": alpha, "mu": mu, "rho": rho, "amplitude": amplitude, "lam_range": (lo, hi)}
    if law.has_pivot_torque:  # no rolling family, so no loci (the study's chart then shows the vertical thresholds)
        return StabilityChart(law.name, [], [], NO_CHART_NOTE.format(law=law.name), chart_params)
    sf = slow_functions(law.name, lam=None, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    loci = []
    # BP loci: rolling(W, Theta_v, lam) = 0 in (W, lam) at Theta_v = 0 and pi
    for label, theta_v in (("BP0", 0.0), ("BPpi", np.pi)):
        y = ca.SX.sym("y", 2)
        z = ca.vertcat(y[0], theta_v, y[1])
        F = ca.Function("F", [y], [sf["rolling"](z)])
        problem = ContinuationProblem(
            F, None, parameter_index=1, detect_bp=False, bounds=([-W_max, lo], [W_max, hi]), scale=[1.0, 0.2]
        )
        for sign in (1.0, -1.0):
            seed = _vertical_seed(sf, theta_v, sign, lo, hi, alpha, W_max)
            if seed is None:
                continue
            br = continue_branch(problem, seed, settings, both_directions=True)
            Z = np.column_stack([br.x[:, 0], np.full(len(br), theta_v), br.x[:, 1]])
            loci.append(
                Locus(
                    label=label,
                    lam=Z[:, 2],
                    L=evaluate_along(sf, "L", Z),
                    W=Z[:, 0],
                    theta=Z[:, 1],
                    stop_reasons=br.stop_reasons,
                    note=f"W {'>' if sign > 0 else '<'} 0",
                )
            )
    # LP locus: (rolling, fold) = 0 in (W, cos Theta, lam); HB locus: (rolling, growth) = 0 in (W, Theta, lam)
    vc = vertical_chart_functions(alpha)
    y = ca.SX.sym("y", 3)
    kinds = [("LP", ca.Function("F", [y], [ca.vertcat(vc["rolling"](y), vc["fold"](y))]), True)]
    if "slip" not in law.discontinuous_at:
        kinds.append(("HB", ca.Function("F", [y], [ca.vertcat(sf["rolling"](y), sf["growth"](y))]), False))
    points = []
    for label, F, in_cos in kinds:
        lower = [-W_max, -1.0 if in_cos else 0.0, lo]
        upper = [W_max, 1.0 if in_cos else np.pi, hi]
        problem = ContinuationProblem(
            F, None, parameter_index=2, detect_bp=False, bounds=(lower, upper), scale=[1.0, 0.2, 0.2]
        )
        traced: list = []
        seeds = _locus_seeds(vc["fold"] if in_cos else sf["growth"], in_cos, lo, hi, lambda_seeds, alpha, W_max)
        for br in trace_new_branches(problem, seeds, traced, hold=2, settings=settings):
            Y = br.x
            theta = np.arccos(np.clip(Y[:, 1], -1, 1)) if in_cos else Y[:, 1]
            X = np.column_stack([Y[:, 0], theta, Y[:, 2]])
            locus = Locus(
                label=label,
                lam=X[:, 2],
                L=evaluate_along(sf, "L", X),
                W=X[:, 0],
                theta=theta,
                stop_reasons=br.stop_reasons,
            )
            loci.append(locus)
            for end in (0, -1):
                vertical = in_cos and abs(abs(Y[end, 1]) - 1) < 1e-12
                if vertical:
                    where = "upright" if Y[end, 1] > 0 else "inverted"
                    points.append(
                        CurvePoint(
                            label=f"{label}-BP",
                            W=float(X[end, 0]),
                            theta=float(theta[end]),
                            test_value=0.0,
                            note=f"codimension 2: the {label} locus ends on the {where} BP locus",
                            lam=float(X[end, 2]),
                            L=float(locus.L[end]),
                        )
                    )
    note = "" if loci else f"no special points of the rolling family for lam in [{lo:g}, {hi:g}]"
    return StabilityChart(law.name, loci, points, note, chart_params)


NO_CHART_NOTE = (
    "{law} friction has a pivot torque: no Jellett integral and no rolling family, so no loci in the (lam, L) "
    "plane; its vertical states still have spin thresholds (vertical_thresholds)"
)


@dataclass(frozen=True, repr=False)
class StabilityChart(ChartDisplay):
    """The result of `stability_chart`: the loci and the codimension-2 points; unpacks as ``loci, points``.

    law: the friction law; note: why the chart is empty ("" when it is not); params: the top and the lam range
    it was computed for (for its table and drawing, `tippe_bif.display.ChartDisplay`).
    """

    law: str
    loci: list[Locus]
    points: list[CurvePoint]
    note: str = ""
    params: dict[str, Any] = field(default_factory=dict)

    def __iter__(self):  # loci, points = stability_chart(...), as when it returned that tuple
        return iter((self.loci, self.points))

    def __len__(self) -> int:
        return 2

    def __getitem__(self, i: int):
        return (self.loci, self.points)[i]

    def __repr__(self) -> str:
        labels = ", ".join(sorted({lc.label for lc in self.loci}))
        pts = ", ".join(p.label for p in self.points)
        tail = f", note={self.note!r}" if self.note else ""
        return (
            f"StabilityChart({self.law!r}, {len(self.loci)} loci [{labels}], {len(self.points)} points [{pts}]{tail})"
        )


LOCUS_SEED_THETAS = 241  # Theta samples of the no-slip curve per lam when the LP / HB loci are seeded


def _locus_seeds(test, in_cos, lo, hi, n_lam, alpha, W_max, n_theta=LOCUS_SEED_THETAS):
    """Approximate zeros of a test function (fold or nutation growth) on the rolling family, at n_lam values of lam.

    At fixed lam the family is the no-slip curve in closed form, W = +-1/sqrt(den), den = (1 - lam) cos Theta +
    lam alpha (exact zeros of `rolling`), so one mapped call evaluates the test function on the whole
    (lam, Theta) sample and its sign changes between neighbouring Theta are the seeds, linearly interpolated:
    rows (W, cos Theta or Theta, lam), ordered by lam, then Theta, then W (the corrector refines them at fixed lam).
    """
    lams = np.linspace(lo, hi, n_lam)
    th = np.linspace(1e-3, np.pi - 1e-3, n_theta)
    LAM, TH = np.meshgrid(lams, th, indexing="ij")
    X = np.cos(TH)
    den = (1 - LAM) * X + LAM * alpha
    found = []
    for sign in (1.0, -1.0):
        with np.errstate(all="ignore"):
            W = sign / np.sqrt(den)
        ok = np.isfinite(W) & (np.abs(W) < W_max)
        vals = np.full(W.shape, np.nan)
        if ok.any():
            Z = np.column_stack([W[ok], X[ok] if in_cos else TH[ok], LAM[ok]])
            with np.errstate(all="ignore"):
                vals[ok] = np.asarray(test.map(len(Z))(Z.T)).ravel()
        a, b = vals[:, :-1], vals[:, 1:]
        with np.errstate(invalid="ignore"):
            change = np.isfinite(a) & np.isfinite(b) & (a * b <= 0) & (a != b)
        for i, k in zip(*np.nonzero(change)):
            t = th[k] + (th[k + 1] - th[k]) * a[i, k] / (a[i, k] - b[i, k])
            lam = lams[i]
            W_t = sign / np.sqrt((1 - lam) * np.cos(t) + lam * alpha)
            found.append((lam, t, W_t, np.array([W_t, np.cos(t) if in_cos else t, lam])))
    found.sort(key=lambda f: f[:3])
    return [f[3] for f in found]


def _vertical_seed(sf, theta_v, sign, lo, hi, alpha, W_max, margin=0.05):
    """A point (W, lam) of the rolling family at the vertical state theta_v, for the sign of W, well inside the
    bounds |W| <= W_max, lo <= lam <= hi; None when the family has no such point.

    On the vertical the family is the closed form W^2 = 1/den, den = (1 - lam) cos(theta_v) + lam alpha (exact
    zeros of `rolling`, so the corrector does not move the seed).  den is linear in lam, so the lam where
    |W| <= W_max / (1 + margin) form one interval; the seed is its first point on a 41-point lam grid (or its
    midpoint when it falls between grid points).  The whole locus is then traced from there: it is the graph
    W(lam), connected in the window.
    """
    c = np.cos(theta_v)
    den_min = ((1 + margin) / W_max) ** 2  # |W| <= W_max / (1 + margin)
    slope, at_lo = alpha - c, c  # den(lam) = c + lam (alpha - c)
    lams = np.linspace(lo, hi, 41)
    ok = c + lams * slope >= den_min
    if ok.any():
        lam = float(lams[np.argmax(ok)])
    else:  # the interval {den >= den_min} may lie between two grid points
        if slope == 0:
            return None
        edge = (den_min - at_lo) / slope
        a, b = (max(lo, edge), hi) if slope > 0 else (lo, min(hi, edge))
        if not a < b:
            return None
        lam = 0.5 * (a + b)
    return np.array([sign / np.sqrt(c + lam * slope), lam])
