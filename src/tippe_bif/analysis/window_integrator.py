"""A compiled, reusable integrator of the Newton-Euler top over one window of time: the engine of an atlas cell.

`tippe_bif.analysis.outcome.outcome` runs a top window by window and decides after each window whether the motion
has settled.  `simulate_newton_euler` builds a CasADi integrator for every chunk of 50 outputs (the output grid is
an option of a CasADi integrator), so a cell of 35 windows built 560 integrators, which cost more than integrating.
Here the time is rescaled, tau = t0 + T s with s in [0, 1]: the ODE is autonomous, so dx/ds = T f(x, p, delta) on
the fixed grid s_k = k/samples, and the window length T is an input like the top's parameters.  The integrator is
built once per (law, tolerances, samples) in a process and reused for every window of every cell.

* The scaled field and its Jacobian are compiled to C (`tippe_bif.compiled.compiled_function`, disk-cached
  and shared by the worker processes); without a C compiler the same integrator runs on CasADi's virtual machine.
* Integrator and the diagnostics along the window (theta, E, L, N, |v_P| at every sample, a mapped Function) form
  ONE CasADi Function: a window is one call, with no Python per step or per sample.
* Method: CVODES, Adams-Moulton for a law that is smooth at zero slip (viscous friction: not stiff, and Adams
  takes ~40 % fewer steps than BDF at the same tolerance), BDF for the others (the regularised dry law is stiff
  near rolling, at a rate ~ eps/delta).  Newton iterations with a dense LU (11 states).
* The quaternion is renormalised at the start of every window (the radial term of the field keeps |q| = 1 in
  between; R(q) does not depend on |q|).
* Domain: the samples of a window are checked (finite, N > 0) and the window is cut at the first bad sample with
  the reason `simulate_newton_euler` gives.  When CVODES fails inside a window, the window is rerun by
  `simulate_newton_euler` (chunks of 50 outputs), which stops at the last good chunk and says why; a failing cell
  thus reports what the chunked simulator reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tippe_bif.compiled import compiled_function
from tippe_bif.interrupt import check_interrupt
from tippe_bif.model import newton_euler as ne
from tippe_bif.model.friction import FrictionLaw, get_friction_law


@dataclass(frozen=True)
class Window:
    """The samples of one window: times, states (n, 11) and theta, E, L, N, |v_P| at each; why it ended."""

    t: np.ndarray
    x: np.ndarray
    theta: np.ndarray
    energy: np.ndarray
    jellett: np.ndarray
    normal: np.ndarray
    slip: np.ndarray
    stop_reason: str = "reached end"

    def __repr__(self) -> str:
        return f"Window(t={self.t[0]:g}..{self.t[-1]:g}, {len(self.t)} samples, {self.stop_reason!r})"


def _diagnostics(nem, law_name: str) -> ca.Function:
    """(theta, E, L, N, |v_P|) of one state: theta = angle of the symmetry axis from the vertical, v_P the slip."""
    x, p, d = ne.symbols()
    e_zeta = ne.symmetry_axis(x[ne.QUATERNION])
    theta = ca.atan2(ca.sqrt(e_zeta[0] ** 2 + e_zeta[1] ** 2), e_zeta[2])
    energy, _, _, jellett = nem.invariants(x, p)
    slip = ne.slip_expression(x, p)  # v_P in (X, Y)
    outputs = [theta, energy, jellett, nem.normal(x, p, d), ca.sqrt(slip[0] ** 2 + slip[1] ** 2)]
    return ca.Function(f"window_diag_{law_name}", [x, p, d], outputs)


class WindowIntegrator:
    """run(x0, params, delta, t0, length) -> `Window` of samples + 1 equally spaced samples (both ends included)."""

    def __init__(self, law: FrictionLaw, *, rtol: float, atol: float, max_steps: int, samples: int):
        self.law, self.rtol, self.atol, self.max_steps, self.samples = law, rtol, atol, max_steps, samples
        nem = ne.newton_euler_model(law)
        x, p, d = ne.symbols()
        length = ca.SX.sym("T")
        t, empty = ca.SX.sym("t"), ca.SX(0, 1)
        ode = ca.Function(
            f"window_ode_{law.name}",
            [t, x, empty, ca.vertcat(p, d, length), empty],
            [length * nem.rhs(x, p, d), empty, empty, empty],
            ca.dyn_in(),
            ca.dyn_out(),
        )
        oracle = compiled_function(ode, (ode.jacobian(),)) or ode
        opts = {
            "abstol": atol,
            "reltol": rtol,
            "max_num_steps": max_steps,
            "linear_multistep_method": "adams" if law.smooth_at_zero_slip else "bdf",
            "linear_solver": "lapacklu",
        }
        grid = [k / samples for k in range(1, samples + 1)]
        integrator = ca.integrator(f"window_{law.name}", "cvodes", oracle, 0.0, grid, opts)
        diag = _diagnostics(nem, law.name)
        diag = compiled_function(diag) or diag
        x0, pp = ca.MX.sym("x0", ne.N_STATE), ca.MX.sym("p", len(ne.PARAM_NAMES) + 2)
        xs = ca.horzcat(x0, integrator(x0=x0, p=pp)["xf"])
        along = diag.map(samples + 1)(xs, pp[: len(ne.PARAM_NAMES)], pp[len(ne.PARAM_NAMES)])
        # one (11 + 5) x (samples + 1) output, evaluated through a buffer straight into numpy arrays (no DM)
        self._window = ca.Function(f"window_run_{law.name}", [x0, pp], [ca.vertcat(xs, *along)])
        self._buffer, self._evaluate = self._window.buffer()
        self._x0, self._p = np.zeros(ne.N_STATE), np.zeros(len(ne.PARAM_NAMES) + 2)
        self._out = np.zeros((samples + 1, ne.N_STATE + 5))  # row k: column k of the output (column-major)
        # (the stubs list the size argument that CasADi's typemap takes from the buffer itself)
        self._buffer.set_arg(0, memoryview(self._x0))  # type: ignore[call-arg, arg-type]
        self._buffer.set_arg(1, memoryview(self._p))  # type: ignore[call-arg, arg-type]
        self._buffer.set_res(0, memoryview(self._out))  # type: ignore[call-arg, arg-type]

    def run(self, x0, params, delta: float, t0: float, length: float) -> Window:
        """The window [t0, t0 + length] from x0 (params: a TopParameters or (lam, alpha, mu, rho, eps))."""
        check_interrupt()
        pvec, _ = ne.param_vector(params)
        x0 = np.array(x0, dtype=float)
        x0[ne.QUATERNION] /= np.linalg.norm(x0[ne.QUATERNION])
        t = t0 + length * np.linspace(0.0, 1.0, self.samples + 1)
        self._x0[:] = x0
        self._p[:] = [*pvec, delta, length]
        try:
            self._evaluate()
            failed = self._buffer.ret() != 0
        except RuntimeError:
            failed = True
        if failed:
            check_interrupt()  # an interrupt inside CVODES arrives as a failure
            return self._chunked(x0, params, delta, t)
        table = self._out.copy()
        xs, (theta, energy, jellett, normal, slip) = table[:, : ne.N_STATE], table[:, ne.N_STATE :].T
        ok = np.all(np.isfinite(xs), axis=1) & (normal > 0)
        reason, n = "reached end", len(t)
        if not ok.all():
            n = max(int(np.argmin(ok)), 1)  # the first sample is the start state, kept as the chunked run does
            reason = "left the domain: contact lost (N <= 0)" if normal[n] <= 0 else "state not finite"
        return Window(t[:n], xs[:n], theta[:n], energy[:n], jellett[:n], normal[:n], slip[:n], reason)

    def _chunked(self, x0, params, delta: float, t: np.ndarray) -> Window:
        """The window by `simulate_newton_euler` (chunks of 50 outputs, a fresh integrator per chunk)."""
        from tippe_bif.analysis.inversion import contact_slip
        from tippe_bif.analysis.simulation import simulate_newton_euler

        pvec, _ = ne.param_vector(params)
        seg = simulate_newton_euler(
            self.law, x0, pvec, t, delta=delta, rtol=self.rtol, atol=self.atol, max_steps=self.max_steps
        )
        return Window(
            seg.t, seg.x, seg.theta, seg.energy, seg.jellett, seg.normal, contact_slip(seg, pvec[1]), seg.stop_reason
        )


_BUILT: dict[tuple, WindowIntegrator] = {}


def window_integrator(model, *, rtol: float, atol: float, max_steps: int = 200000, samples: int) -> WindowIntegrator:
    """The `WindowIntegrator` of a law (name or FrictionLaw) and options, built once per process and reused."""
    law = get_friction_law(model)
    key = (law.name, float(rtol), float(atol), int(max_steps), int(samples))
    built = _BUILT.get(key)
    if built is None or built.law is not law:
        built = _BUILT[key] = WindowIntegrator(law, rtol=rtol, atol=atol, max_steps=max_steps, samples=samples)
    return built


__all__ = ["Window", "WindowIntegrator", "window_integrator"]
