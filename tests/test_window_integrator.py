"""The compiled window integrator of an atlas cell, held against the chunked simulator and the previous cells.

* One window of the rescaled, compiled integrator against `simulate_newton_euler` (a fresh CVODES integrator per
  chunk of 50 outputs, BDF, the unscaled field on the CasADi virtual machine): the same states to the tolerance.
* Energy balance along a window: E(t) - E(0) equals the integral of the friction power (trapezoid rule over the
  samples, an independent quadrature of the model's power Function), and Jellett's L stays constant (viscous).
* Cells of the shipped inversion atlas: the final class and the furthest class reached are those the previous
  cell implementation computed (results/inversion_atlas/outcome_map.csv at commit 30fab7e, before this
  integrator; the classes are written out below, not read from a file this code regenerates).
* A window the integrator cannot finish is rerun by the chunked simulator, which stops there and says why.
"""

import numpy as np
import pytest

from tippe_bif.analysis.inversion import initial_state
from tippe_bif.analysis.outcome import outcome_cell
from tippe_bif.analysis.simulation import simulate_newton_euler
from tippe_bif.analysis.window_integrator import WindowIntegrator, window_integrator
from tippe_bif.model.friction import get_friction_law
from tippe_bif.model.newton_euler import newton_euler_model
from tippe_bif.model.parameters import TopParameters


@pytest.mark.parametrize("model, delta", [("viscous", 1e-6), ("dry", 1e-2), ("contensou", 1e-3)])
def test_a_window_gives_the_states_of_the_chunked_simulator(model, delta):
    params = TopParameters(lam=0.9, alpha=0.2, mu=2.25, rho=0.07, eps=0.2)
    x0 = initial_state(8.0, 0.05)
    integ = window_integrator(model, rtol=1e-10, atol=1e-11, samples=200)
    win = integ.run(x0, params, delta, 3.0, 20.0)
    assert win.stop_reason == "reached end" and len(win.t) == 201
    np.testing.assert_allclose(win.t, np.linspace(3.0, 23.0, 201), rtol=0, atol=1e-12)
    ref = simulate_newton_euler(model, x0, params, win.t, delta=delta, rtol=1e-10, atol=1e-11)
    assert ref.stop_reason == "reached end"
    np.testing.assert_allclose(win.x, ref.x, rtol=0, atol=2e-6)
    np.testing.assert_allclose(win.theta, ref.theta, rtol=0, atol=2e-6)
    np.testing.assert_allclose(win.energy, ref.energy, rtol=0, atol=2e-6)
    np.testing.assert_allclose(win.normal, ref.normal, rtol=0, atol=2e-5)


def test_energy_drops_by_the_friction_work_and_jellett_is_conserved():
    params = TopParameters(lam=0.9, alpha=0.2, mu=2.25, rho=0.07, eps=0.2)
    win = window_integrator("viscous", rtol=1e-10, atol=1e-11, samples=4000).run(
        initial_state(8.0, 0.05), params, 1e-6, 0.0, 40.0
    )
    power = np.array(newton_euler_model("viscous").power.map(len(win.t))(win.x.T, params.vector(), 1e-6)).ravel()
    work = np.concatenate([[0.0], np.cumsum(np.diff(win.t) * (power[1:] + power[:-1]) / 2)])
    assert win.energy[0] - win.energy[-1] > 1.0  # the top loses energy: the balance is not trivially satisfied
    np.testing.assert_allclose(win.energy - win.energy[0], work, rtol=0, atol=2e-4)
    np.testing.assert_allclose(win.jellett, win.jellett[0], rtol=0, atol=1e-7)


# (model, lam, spin, delta) -> (final, max_class) of the previous implementation, inversion_atlas at 30fab7e
PREVIOUS_CELLS = {
    ("viscous", 0.6, 4.6, None): ("tilted", "tilted"),
    ("viscous", 1.0, 6.4, None): ("inverted", "inverted"),
    ("viscous", 1.3, 1.0, None): ("upright", "upright"),
    ("contensou", 0.8, 2.8, 1e-6): ("upright", "tilted"),
    ("contensou", 1.0, 6.4, 1e-6): ("upright", "inverted"),
    ("dry", 1.0, 6.4, 1e-6): ("upright", "upright"),
    ("dry", 1.1, 4.6, 1e-2): ("inverted", "inverted"),
}


@pytest.mark.parametrize("cell", list(PREVIOUS_CELLS))
def test_shipped_atlas_cells_end_in_the_classes_the_previous_cells_found(cell):
    model, lam, spin, delta = cell
    row = outcome_cell(model=model, lam=lam, spin=spin, tilt=0.05, eps=0.05, alpha=0.2, delta=delta)
    assert (row["final"], row["max_class"]) == PREVIOUS_CELLS[cell]


def test_a_window_the_integrator_cannot_finish_is_rerun_in_chunks_and_stops_with_a_reason():
    # a step budget far too small for one window: CVODES gives up; the chunked simulator (same budget) reports it
    integ = WindowIntegrator(get_friction_law("viscous"), rtol=1e-9, atol=1e-10, max_steps=5, samples=100)
    win = integ.run(initial_state(8.0, 0.05), TopParameters(lam=0.9, eps=0.2), 1e-6, 0.0, 20.0)
    assert win.stop_reason.startswith("integrator failed")
    assert 1 <= len(win.t) < 101 and np.all(np.isfinite(win.x))
