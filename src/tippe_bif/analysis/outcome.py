"""Where does a launched top end up?  The full motion run until it settles, and the averaged theory's forecast.

`outcome` launches the top as `invert` does (spin about the symmetry axis, tilted by `tilt` from upright,
horizontal V_G = 0), integrates the space-frame Newton-Euler equations window by window (one compiled integrator
per law, reused for every window and cell: `tippe_bif.analysis.window_integrator`) and stops once the motion has
settled (or at t_max).  It does not stop at the first pass over pi/2: a top that turns past the
horizontal and stalls at theta ~ 2.3-2.6 is reported as "tilted", with its theta_max.

Settling is detected, not assumed.  The run is cut into windows of `settle_window(...)` time units (the longer
of 2/eps, the friction time, and SETTLE_NUTATION_PERIODS nutation periods).  The motion has settled when, over
three consecutive windows (two transitions), the mean, the minimum and the maximum of theta each moved by less than
SETTLE_THETA_TOL and the energy changed by less than SETTLE_ENERGY_TOL (relative): the slow variables are
frozen, whatever nutation is left.  Near a vertical state (theta_final < UPRIGHT_THETA or > INVERTED_THETA) the
largest tilt from it must moreover change by less than SETTLE_VERTICAL_CHANGE (relative) per window, or be below
VERTICAL_RESOLUTION: an instability growing from a tiny tilt, or a slow mode dying while a fast one grows, would
pass an absolute test.  A top whose spin friction keeps draining (Contensou) may never settle;
it runs to t_max and says so (settled = False, stop_reason "t_max reached").

final: theta_final (the mean of theta over the last window) below UPRIGHT_THETA -> "upright", above
INVERTED_THETA -> "inverted", otherwise "tilted".  slip_died: the contact slip speed stayed below SLIP_DEAD
from some time t_stick on, and t_stick lies before the last window (so the no-slip motion was watched for at
least one whole window).  With the regularised dry law the "stuck" contact creeps at a slip of order delta,
so SLIP_DEAD (1e-4) counts as died only for delta well below it.  The dry law with delta = None (the default) is
Coulomb's law itself, run as slip and stick phases (`tippe_bif.analysis.stick_slip`): the phase log is `phases`,
and slip_died / t_stick come from the last stick phase (the slip is exactly 0 there).

The theory's forecast (`predicted_final`): for the laws without pivot torque Jellett's L is conserved by the full
motion, so the top can only end in a steady state with the launch's L: upright spinning at n = L/(lam(1 - alpha))
(if that spin is below the upright threshold), inverted spinning at n = L/(lam(1 + alpha)) (if above the inverted
threshold), or a rolling precession of the closed-form family W^2 = 1/((1 - lam) cos Theta + lam alpha) whose L
equals the launch's.  Friction lowers the energy at fixed L, so the forecast is the admissible state of least
energy.  This is the sliding (averaged) theory: it says nothing of a top whose slip dies early (dry friction, see
docs/theory.md, "Why a dry top stops sliding").
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.inversion import INVERTED_THETA, contact_slip, initial_state
from tippe_bif.analysis.simulation import simulate_newton_euler
from tippe_bif.analysis.stick_slip import join_phases, phase_summary
from tippe_bif.analysis.vertical import rolling_family_vertical_spins
from tippe_bif.analysis.window_integrator import window_integrator
from tippe_bif.defaults import SEED_TOP
from tippe_bif.display import RowDisplay
from tippe_bif.interrupt import honour_interrupts
from tippe_bif.model.friction import DEFAULT_SLIP_REGULARISATION, get_friction_law
from tippe_bif.model.newton_euler import newton_euler_model
from tippe_bif.model.parameters import TOP_DEFAULTS, TopParameters, takes_top
from tippe_bif.progress import progress_bar

log = logging.getLogger(__name__)  # INFO: the progress of a long run, one line per simulated window

UPRIGHT_THETA = np.pi - INVERTED_THETA  # 0.34 rad: final theta below it is "upright"
FINALS = ("upright", "tilted", "inverted")
SETTLE_THETA_TOL = 0.01  # rad: change of the window mean / min / max of theta between two windows
SETTLE_ENERGY_TOL = 1e-4  # relative change of the energy between two windows
SETTLE_NUTATION_PERIODS = 20
SETTLE_VERTICAL_CHANGE = 0.01  # near a vertical state: largest relative change of the tilt between two windows
VERTICAL_RESOLUTION = 1e-4  # rad: a largest tilt below this counts as vertical
SLIP_DEAD = 1e-4  # contact slip speed below which the contact counts as not slipping
SAMPLES_PER_WINDOW = 800
# how the contact was modelled: exact stick-slip (dry, delta None), the dry law regularised at delta, a smooth law
CONTACT_KINDS = ("stick-slip", "regularised", "smooth")
DEFAULT_T_MAX_FRICTION_TIMES = 60.0  # t_max = 60/eps by default (the inversions take ~ 5-20 /eps)


@dataclass(frozen=True)
class Outcome(RowDisplay):
    """What the full motion did from one launch (see the module docstring for every threshold)."""

    model: str
    lam: float
    spin: float
    tilt: float
    eps: float
    alpha: float
    mu: float
    rho: float
    delta: float | None  # None: exact (dry: stick-slip; the other laws their default regularisation)
    final: str  # "upright" | "tilted" | "inverted"
    theta_final: float  # mean theta over the last window
    theta_max: float
    t_half: float | None  # first time theta > pi/2
    slip_died: bool
    t_stick: float | None  # time from which the slip stayed below SLIP_DEAD (None if it did not die)
    settled: bool
    stop_reason: str
    t_end: float
    jellett_start: float
    jellett_end: float
    energy_start: float
    energy_end: float
    contact: str = ""  # how the contact was modelled: CONTACT_KINDS
    phases: tuple = ()  # exact dry runs: the stick-slip phase log (`tippe_bif.analysis.stick_slip.Phase`)

    def __repr__(self) -> str:
        return (
            f"Outcome({self.model}, lam={self.lam:g}, spin={self.spin:g}, tilt={self.tilt:g}: {self.final}, "
            f"theta_final={self.theta_final:.4g}, {self.stop_reason} at t={self.t_end:.6g}, {self.contact}"
            + (f", {len(self.phases)} phases" if self.phases else "")
            + ")"
        )

    def as_row(self) -> dict:
        return asdict(self)


def classify(theta_final: float) -> str:
    if theta_final < UPRIGHT_THETA:
        return "upright"
    if theta_final > INVERTED_THETA:
        return "inverted"
    return "tilted"


def settle_window(*, lam: float, spin: float, eps: float) -> float:
    """Window length of the settling test: max(2/eps, SETTLE_NUTATION_PERIODS fast nutation periods 2 pi/(lam |n|))."""
    nutation_period = 2 * np.pi / max(lam * abs(spin), 1.0)
    friction_time = 2.0 / eps if eps > 0 else 50.0
    return max(friction_time, SETTLE_NUTATION_PERIODS * nutation_period)


def _window_stats(theta: np.ndarray, energy: np.ndarray) -> tuple[float, float, float, float, float]:
    """(mean, min, max of theta, mean energy, largest angular distance from the nearest vertical state)."""
    mean = float(theta.mean())
    off_vertical = float(theta.max()) if mean < np.pi / 2 else float(np.pi - theta.min())
    return mean, float(theta.min()), float(theta.max()), float(energy.mean()), off_vertical


def _has_settled(prev, cur) -> bool:
    if prev is None:
        return False
    same_theta = all(abs(a - b) < SETTLE_THETA_TOL for a, b in zip(prev[:3], cur[:3]))
    same_energy = abs(prev[3] - cur[3]) <= SETTLE_ENERGY_TOL * max(1.0, abs(cur[3]))
    # Near a vertical state an absolute tolerance cannot see an instability growing from a small tilt (nor a slow
    # mode decaying while a fast one grows, which passes through a minimum): there the distance from the vertical
    # must stay constant to SETTLE_VERTICAL_CHANGE (relative) or be below VERTICAL_RESOLUTION.
    near_vertical = cur[0] < UPRIGHT_THETA or cur[0] > INVERTED_THETA
    at_vertical = max(cur[4], prev[4]) < VERTICAL_RESOLUTION
    steady_tilt = abs(cur[4] - prev[4]) <= SETTLE_VERTICAL_CHANGE * max(cur[4], prev[4])
    return same_theta and same_energy and (not near_vertical or at_vertical or steady_tilt)


@takes_top
@honour_interrupts()
def outcome(
    model,
    *,
    lam,
    spin,
    tilt=0.05,
    alpha,
    mu,
    rho,
    eps,
    t_max=None,
    delta=None,
    rtol=1e-9,
    atol=1e-10,
    progress=None,
) -> Outcome:
    """Run the full motion from the usual launch until it settles (or t_max) and say where the top ended.

    spin: axial angular velocity (units sqrt(mga/A)); tilt: initial angle from upright (rad); t_max: None =
    60/eps (100 for eps = 0); delta: slip regularisation, None = exact: for the dry law the event-driven stick-slip
    motion (`tippe_bif.analysis.stick_slip`; the phase log in `phases`, slip_died / t_stick from the last stick
    phase), for the Contensou laws their default regularisation 1e-6 of |v| and |omega|; progress: a bar over the
    simulated time (True, False; None: only in Jupyter, see `tippe_bif.progress`).
    """
    law = get_friction_law(model)
    params = TopParameters(lam=lam, alpha=alpha, mu=mu, rho=rho, eps=eps)
    if not 0 < float(tilt) < np.pi:
        raise AnalysisError(f"tilt must be in (0, pi) rad; got {tilt!r}", "tilt")
    if not np.isfinite(float(spin)):
        raise AnalysisError(f"spin must be a finite number; got {spin!r}", "spin")
    exact_dry = delta is None and law.name == "dry"
    if delta is None and not exact_dry:
        delta = DEFAULT_SLIP_REGULARISATION
    if delta is not None and not float(delta) > 0:
        raise AnalysisError(f"delta must be > 0 or None (exact); got {delta!r}", "delta")
    delta = None if delta is None else float(delta)
    t_max = (DEFAULT_T_MAX_FRICTION_TIMES / eps if eps > 0 else 100.0) if t_max is None else float(t_max)
    if not t_max > 0:
        raise AnalysisError(f"t_max must be > 0; got {t_max!r}", "t_max")
    window = min(settle_window(lam=lam, spin=spin, eps=eps), t_max)
    x = initial_state(float(spin), float(tilt))
    inv = newton_euler_model(law).invariants
    e0, _, _, l0 = (float(v) for v in inv(x, params.vector()))
    # one compiled integrator per law and tolerances, reused for every window (and every cell of this process); the
    # exact dry law runs its own event-driven stick-slip integration (analysis/stick_slip.py) instead
    integrator = None if exact_dry else window_integrator(law, rtol=rtol, atol=atol, samples=SAMPLES_PER_WINDOW)

    t0, before, prev, cur = 0.0, None, None, None
    theta_max, t_half, last_slipping = float(tilt), None, 0.0
    settled, reason = False, "t_max reached"
    e_end, l_end = e0, l0
    bar = progress_bar(t_max, f"outcome {law.name} lam={float(lam):g} n={float(spin):g}", progress, unit="τ")
    phases: tuple = ()
    while t0 < t_max - 1e-12:
        t1 = min(t0 + window, t_max)
        if integrator is None:
            grid = np.linspace(t0, t1, SAMPLES_PER_WINDOW + 1)
            seg = simulate_newton_euler(law, x, params, grid, delta=None, rtol=rtol, atol=atol)
            slip = contact_slip(seg, alpha)
            phases = join_phases(phases, seg.phases)
        else:
            seg = integrator.run(x, params, delta, t0, t1 - t0)
            slip = seg.slip
        bar.update(t1 - t0)
        theta = seg.theta
        theta_max = max(theta_max, float(theta.max()))
        above = np.flatnonzero(theta > np.pi / 2)
        if t_half is None and above.size:
            t_half = float(seg.t[above[0]])
        slipping = np.flatnonzero(slip >= SLIP_DEAD)
        if slipping.size:
            last_slipping = float(seg.t[slipping[-1]])
        e_end, l_end = float(seg.energy[-1]), float(seg.jellett[-1])
        if seg.stop_reason != "reached end":
            reason = seg.stop_reason
            cur = _window_stats(theta, seg.energy)
            t1 = float(seg.t[-1])
            break
        before, prev, cur = prev, cur, _window_stats(theta, seg.energy)
        x, t0 = seg.x[-1], t1
        log.info(
            "outcome(%s, lam=%g, spin=%g): t = %.6g of %.6g, theta = %.4g", law.name, lam, spin, t1, t_max, theta[-1]
        )
        # two consecutive quiet transitions (three windows): one alone can be the turning point between a decaying
        # and a growing mode near a vertical state
        if _has_settled(before, prev) and _has_settled(prev, cur):
            settled, reason = True, "settled"
            break
    bar.close()
    assert cur is not None
    t_end = t1
    if exact_dry and phases and phases[-1].kind == "stick":
        last_slipping = phases[-1].start  # exact: the slip is 0 from the start of the last stick phase on
    elif exact_dry:
        last_slipping = t_end
    slip_died = reason in ("settled", "t_max reached") and last_slipping < t_end - window
    return Outcome(
        model=law.name,
        lam=float(lam),
        spin=float(spin),
        tilt=float(tilt),
        eps=float(eps),
        alpha=float(alpha),
        mu=float(mu),
        rho=float(rho),
        delta=delta,
        final=classify(cur[0]),
        theta_final=cur[0],
        theta_max=theta_max,
        t_half=t_half,
        slip_died=bool(slip_died),
        t_stick=last_slipping if slip_died else None,
        settled=settled,
        stop_reason=reason,
        t_end=float(t_end),
        jellett_start=l0,
        jellett_end=l_end,
        energy_start=e0,
        energy_end=e_end,
        contact="stick-slip" if exact_dry else ("regularised" if law.name == "dry" else "smooth"),
        phases=phases,
    )


# ----------------------------------------------------------------------------------------------------------
# The averaged theory's forecast
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Forecast:
    """The state the sliding theory sends a launch to: final class, its theta, its energy and Jellett's L."""

    final: str
    theta: float
    energy: float
    jellett: float


def launch_invariants(*, lam, spin, tilt, alpha=SEED_TOP["alpha"], mu=SEED_TOP["mu"]) -> tuple[float, float]:
    """(E, L) of the launch state (exact, from the full model's invariants)."""
    params = TopParameters(lam=lam, alpha=alpha, mu=mu)
    e, _, _, jl = newton_euler_model("viscous").invariants(initial_state(float(spin), float(tilt)), params.vector())
    return float(e), float(jl)


def rolling_family(theta, *, lam, alpha=SEED_TOP["alpha"], sign=1.0):
    """Closed form of the rolling precessions: (W, L, E) at theta for the branch W = sign/sqrt((1-lam)cos + lam alpha).

    u = W cos - 1/W, upsilon = W - cos/W, L = upsilon - alpha u, E = V(Theta; u, upsilon) = W^2 sin^2/2 + u^2/(2 lam) - cos.
    NaN where the family does not exist ((1 - lam) cos Theta + lam alpha <= 0).
    """
    theta = np.asarray(theta, dtype=float)
    c = np.cos(theta)
    d = (1 - lam) * c + lam * alpha
    with np.errstate(invalid="ignore", divide="ignore"):
        w = sign / np.sqrt(np.where(d > 0, d, np.nan))
        u = w * c - 1 / w
        ups = w - c / w
        energy = 0.5 * w**2 * np.sin(theta) ** 2 + u**2 / (2 * lam) - c
    return w, ups - alpha * u, energy


def _rolling_states_with(jellett, *, lam, alpha, n_grid=4001):
    """All (theta, energy) on the rolling family with Jellett constant `jellett` (both signs of W)."""
    grid = np.linspace(1e-6, np.pi - 1e-6, n_grid)
    out = []
    for sign in (1.0, -1.0):

        def f(th, sign=sign):
            return float(rolling_family(th, lam=lam, alpha=alpha, sign=sign)[1]) - jellett

        vals = rolling_family(grid, lam=lam, alpha=alpha, sign=sign)[1] - jellett
        for i in np.flatnonzero(
            np.isfinite(vals[:-1]) & np.isfinite(vals[1:]) & (np.sign(vals[:-1]) != np.sign(vals[1:]))
        ):
            th = brentq(f, grid[i], grid[i + 1], xtol=1e-13)
            out.append((th, float(rolling_family(th, lam=lam, alpha=alpha, sign=sign)[2])))
    return out


@takes_top
def predicted_final(model, *, lam, spin, tilt=0.05, alpha, mu) -> Forecast | None:
    """The sliding theory's end state for a launch, from conservation of Jellett's L (None for a law with pivot
    torque, which drains L).  See the module docstring: the admissible steady state with the launch's L and the
    least energy; vertical states are admissible on their stable side of the spin thresholds (closed forms of
    `rolling_family_vertical_spins`, equal to the linearised thresholds for viscous and dry friction)."""
    if get_friction_law(model).has_pivot_torque:
        return None
    _, jl = launch_invariants(lam=lam, spin=spin, tilt=tilt, alpha=alpha, mu=mu)
    thresholds = rolling_family_vertical_spins(lam, alpha)
    n_up = jl / (lam * (1 - alpha))
    if thresholds["upright"] is None or abs(n_up) < thresholds["upright"][0]:
        # launched close to a stable upright state, the top stays there
        return Forecast(final="upright", theta=0.0, energy=lam * n_up**2 / 2 - 1.0, jellett=jl)
    candidates = []  # (energy, final, theta)
    n_inv = jl / (lam * (1 + alpha))
    if thresholds["inverted"] is not None and abs(n_inv) > thresholds["inverted"][0]:
        candidates.append((lam * n_inv**2 / 2 + 1.0, "inverted", float(np.pi)))
    for th, energy in _rolling_states_with(jl, lam=lam, alpha=alpha):
        candidates.append((energy, classify(th), th))
    if not candidates:
        return None
    energy, final, theta = min(candidates)
    return Forecast(final=final, theta=float(theta), energy=float(energy), jellett=jl)


# ----------------------------------------------------------------------------------------------------------
# One cell of an outcome map: a pure function of JSON-like inputs, for the execution layer
# ----------------------------------------------------------------------------------------------------------
MAP_AXES = ("lam", "spin", "tilt", "eps", "alpha")
MAP_COLUMNS = (
    "model",
    "lam",
    "spin",
    "tilt",
    "eps",
    "alpha",
    "delta",
    "final",
    "theta_final",
    "theta_max",
    "t_half",
    "slip_died",
    "t_stick",
    "settled",
    "stop_reason",
    "t_end",
    "jellett_start",
    "jellett_end",
    "max_class",
    "predicted_final",
    "predicted_theta",
    "stick_ratio_launch",
    "stick_ratio_slide",
    "predicted_with_sticking",
    "agrees",
    "agrees_with_sticking",
    "contact",
    "n_phases",
    "phases",
)


def threshold_rule(*, lam, spin, alpha=SEED_TOP["alpha"]) -> str:
    """The averaged theory's verdict without Jellett's L (used for a law with pivot torque): a top spun above the
    upright threshold n0 leaves upright; inside the inversion window 1/(1+alpha) < lam < 1/(1-alpha) it inverts,
    outside it ends tilted; below n0 it stays upright."""
    n0 = rolling_family_vertical_spins(lam, alpha)["upright"]
    if n0 is not None and abs(spin) < n0[0]:
        return "upright"
    if n0 is None:
        return "upright"  # lam >= 1/(1 - alpha): upright spinning is stable at every spin
    return "inverted" if 1 / (1 + alpha) < lam < 1 / (1 - alpha) else "tilted"


def outcome_cell(
    *,
    model,
    lam,
    spin,
    tilt,
    eps,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    delta=None,
    t_max=None,
) -> dict[str, object]:
    """One map cell: the full motion's outcome and the theory's forecasts, as a flat row in MAP_COLUMNS order.

    predicted_final: the sliding theory (L conserved: `predicted_final`, compared with `final`; pivot torque:
    `threshold_rule`, compared with max_class = classify(theta_max), the furthest the top got).
    stick_ratio_launch, stick_ratio_slide (dry only): chi of `sticking.launch_stick_ratio` (the rolling motion from the
    launch attitude, a cheap estimate) and of `sticking.slide_stick_ratio` (the rolling motion entered when the launch
    slide ends; empty if it does not end); predicted_with_sticking: the sliding forecast, except that a dry top with
    stick_ratio_slide < 1 (exact, or delta <= SLIP_DEAD) stops sliding and stays in the class of the mean tilt of the
    rolling motion the slide left it in (`sticking.slide_end`).
    """
    from tippe_bif.analysis.sticking import launch_stick_ratio, slide_end

    law = get_friction_law(model)
    o = outcome(law.name, lam=lam, spin=spin, tilt=tilt, alpha=alpha, mu=mu, rho=rho, eps=eps, t_max=t_max, delta=delta)
    forecast = predicted_final(law.name, lam=lam, spin=spin, tilt=tilt, alpha=alpha, mu=mu)
    predicted = forecast.final if forecast else threshold_rule(lam=lam, spin=spin, alpha=alpha)
    chi, chi_slide = None, None
    with_sticking = predicted
    if law.name == "dry" and eps > 0:
        chi = launch_stick_ratio(lam=lam, spin=spin, tilt=tilt, alpha=alpha, mu=mu, eps=eps)
        chi_slide, theta_roll = slide_end(lam=lam, spin=spin, tilt=tilt, alpha=alpha, mu=mu, eps=eps)
        # only near the Coulomb limit: a softened law "sticks" by creeping at a slip ~ delta, which does work; the top
        # then stays where the slide left it (the mean tilt of the rolling motion it entered)
        if chi_slide < 1 and (o.delta is None or o.delta <= SLIP_DEAD):
            with_sticking = classify(theta_roll)
    row = o.as_row()
    if law.smooth_at_zero_slip and not law.has_pivot_torque:
        row["delta"] = None  # viscous-like laws do not use the slip regularisation: no delta to report
    # the threshold rule answers "does it turn over", not "where does it end": a Contensou top inverts and, its spin
    # drained by the pivot torque, falls back to rest upright; it is compared with the furthest class reached
    max_class = classify(o.theta_max)
    observed = max_class if forecast is None else o.final
    row.update(
        max_class=max_class,
        predicted_final=predicted,
        predicted_theta=forecast.theta if forecast else None,
        stick_ratio_launch=chi,
        stick_ratio_slide=chi_slide if chi_slide is None or np.isfinite(chi_slide) else None,
        predicted_with_sticking=with_sticking,
        agrees=predicted == observed,
        agrees_with_sticking=with_sticking == observed,
        n_phases=len(o.phases) if o.phases else None,
        phases=phase_summary(o.phases) if o.phases else None,
    )
    return {k: row[k] for k in MAP_COLUMNS}


def map_axis_values(spec) -> list[float]:
    """The n values of one map axis {name, min, max, n}, evenly spaced, ends included (n = 1: the min)."""
    n = int(spec["n"])
    # rounded to 12 digits so that a CSV shows 1.2, not linspace's 1.2000000000000002
    values = np.linspace(float(spec["min"]), float(spec["max"]), n) if n > 1 else [float(spec["min"])]
    return [float(f"{v:.12g}") for v in values]


def map_cells(models, x, y, fixed) -> list[dict[str, object]]:
    """kwargs of `outcome_cell` for every model and (y, x) cell, in a fixed order: model, then y, then x.

    x, y: {name, min, max, n} with name in MAP_AXES (different); fixed: the other inputs (lam, spin, tilt, eps,
    alpha, mu, rho, delta, t_max; spin None = the default spin of `invert` at that lam).
    """
    from tippe_bif.analysis.inversion import default_spin

    if x["name"] == y["name"] or x["name"] not in MAP_AXES or y["name"] not in MAP_AXES:
        raise AnalysisError(f"map axes must be two different names of {MAP_AXES}; got {x['name']!r}, {y['name']!r}")
    cells = []
    for model in models:
        for yv in map_axis_values(y):
            for xv in map_axis_values(x):
                kw = dict(fixed) | {"model": model, x["name"]: xv, y["name"]: yv}
                if kw.get("spin") is None:
                    kw["spin"] = float(
                        default_spin("viscous", lam=kw["lam"], alpha=kw.get("alpha", TOP_DEFAULTS["alpha"]))
                    )
                cells.append(kw)
    return cells


__all__ = [
    "Outcome",
    "Forecast",
    "outcome",
    "predicted_final",
    "rolling_family",
    "launch_invariants",
    "classify",
    "settle_window",
    "FINALS",
    "MAP_AXES",
    "MAP_COLUMNS",
    "outcome_cell",
    "map_cells",
    "map_axis_values",
    "threshold_rule",
    "UPRIGHT_THETA",
    "SETTLE_THETA_TOL",
    "SETTLE_ENERGY_TOL",
    "SETTLE_NUTATION_PERIODS",
    "SETTLE_VERTICAL_CHANGE",
    "VERTICAL_RESOLUTION",
    "SLIP_DEAD",
    "CONTACT_KINDS",
]
