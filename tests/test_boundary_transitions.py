"""Topology changes of the nutation boundaries in lam (issue 13, part 2), checked from outside the search.

At each transition found by `boundary_transitions`: the first-order growth rate itself (not the scaled form the
search uses) and its gradient in (W, Theta) vanish; the project's own `nutation_boundaries`, drawn in a small
window around the point just below and just above lam*, have a different component structure (which ends are
joined, how many closed curves), while two slices on the same side agree; and the set of transitions is
mapped to itself by the mirror symmetry W -> -W of all three laws (isotropic friction: the mirror image of a
precessing top spins and precesses the other way).
"""

import casadi as ca
import numpy as np
import pytest

from conftest import MODELS
from tippe_bif import boundary_topology as tb_topology
from tippe_bif import boundary_transitions, nutation_boundaries
from tippe_bif.analysis.slow_functions import slow_functions

ALPHA, MU, RHO = 0.2, 2.25, 0.07
HALF_WIDTH = 0.15  # of the local window around a transition
DLAM = 1e-3


@pytest.fixture(scope="module", params=MODELS)
def found(request):
    return request.param, boundary_transitions(request.param, lam_range=(0.6, 1.5))


def perimeter_position(W, theta, window):
    """Arclength along the window's border (counter-clockwise from the lower left corner) of a border point."""
    x0, x1, y0, y1 = window
    sides = [abs(theta - y0), abs(W - x1), abs(theta - y1), abs(W - x0)]
    k = int(np.argmin(sides))
    assert sides[k] < 1e-6, "a boundary inside the local window ended away from its border"
    along = [W - x0, theta - y0, x1 - W, y1 - theta][k]
    return sum([x1 - x0, y1 - y0, x1 - x0, y1 - y0][:k]) + along


def structure(branches, window):
    """(number of closed components, which border crossings are joined): the topology of the boundary."""
    ends, closed = [], 0
    for k, br in enumerate(branches):
        if br.closed:
            closed += 1
            continue
        ends += [(perimeter_position(br.W[j], br.theta[j], window), k) for j in (0, -1)]
    rank: dict = {}
    for r, (_pos, k) in enumerate(sorted(ends)):
        rank.setdefault(k, []).append(r)
    return closed, sorted(tuple(v) for v in rank.values())


@pytest.mark.slow
def test_growth_rate_and_its_gradient_vanish_at_every_transition(found):
    model, transitions = found
    assert len(transitions) >= 2
    for tr in transitions:
        sf = slow_functions(model, lam=tr.lam, alpha=ALPHA, mu=MU, rho=RHO)
        z = ca.SX.sym("z", 2)
        g = sf["growth"](z)
        values = np.array(ca.Function("g_and_grad", [z], [ca.vertcat(g, ca.gradient(g, z))])([tr.W, tr.theta])).ravel()
        assert np.max(np.abs(values)) <= 1e-10, (tr, values)


@pytest.mark.slow
def test_nutation_boundaries_change_structure_across_each_transition(found):
    model, transitions = found
    for tr in transitions:
        window = (tr.W - HALF_WIDTH, tr.W + HALF_WIDTH, tr.theta - HALF_WIDTH, tr.theta + HALF_WIDTH)
        nearby = [
            o for o in transitions if abs(o.W - tr.W) < 2 * HALF_WIDTH and abs(o.theta - tr.theta) < 2 * HALF_WIDTH
        ]
        assert all(abs(o.lam - tr.lam) > 3 * DLAM or o is tr for o in nearby)
        shapes = {
            lam: structure(nutation_boundaries(model, lam=lam, window=window, grid=(41, 41)), window)
            for lam in (tr.lam - 2 * DLAM, tr.lam - DLAM, tr.lam + DLAM, tr.lam + 2 * DLAM)
        }
        below, above = shapes[tr.lam - DLAM], shapes[tr.lam + DLAM]
        assert below != above, (tr, below, above)
        assert shapes[tr.lam - 2 * DLAM] == below and shapes[tr.lam + 2 * DLAM] == above


@pytest.mark.slow
def test_transitions_come_in_mirror_pairs(found):
    _model, transitions = found
    for tr in transitions:
        partners = [o for o in transitions if abs(o.lam - tr.lam) < 1e-9 and abs(o.theta - tr.theta) < 1e-9]
        assert any(abs(o.W + tr.W) < 1e-9 for o in partners), tr


def test_bad_lam_range_is_refused():
    with pytest.raises(ValueError, match="lam"):
        boundary_transitions("viscous", lam_range=(1.2, 0.9))
    with pytest.raises(ValueError, match="lam"):
        boundary_transitions("viscous", lam_range=(0.5, 2.5))


@pytest.mark.slow
def test_transitions_do_not_depend_on_the_search_settings():
    """Other seeds (fewer planes, coarser plane grids, a smaller window) reach the same points to 1e-9."""
    default = boundary_transitions("viscous")
    other = tb_topology("viscous", window=(-3.0, 3.0, 0.05, np.pi - 0.05), planes=3, grid=31).transitions
    assert len(other) == len(default) >= 2
    for a, b in zip(default, other):
        assert max(abs(a.lam - b.lam), abs(a.W - b.W), abs(a.theta - b.theta)) <= 1e-9


TOPOLOGY_STUDY = """\
name: topo
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous]
lambda_range: {min: 0.70, max: 0.78, step: 0.02}
window: {W_min: -3, W_max: 3}
compute: [boundary_topology]
numerics: {grid: [41, 41]}
output: {formats: [png], dpi: 40}
"""


@pytest.mark.slow
def test_study_item_writes_the_transition_and_render_redraws_it_without_the_physics(tmp_path, monkeypatch):
    import csv

    import tippe_bif.analysis.transitions as transitions
    from tippe_bif.execution import ExecutionSettings
    from tippe_bif.study import load_study_text, render_study, run_study

    study = load_study_text(TOPOLOGY_STUDY, "topo.yaml")
    run_study(study, out_dir=tmp_path, execution=ExecutionSettings(workers=1))
    folder = tmp_path / "topo"
    rows = list(csv.DictReader((folder / "boundary_transitions.csv").open()))
    direct = boundary_transitions("viscous", lam_range=(0.70, 0.78), window=(-3, 3, 0.05, np.pi - 0.05))
    assert len(rows) == len(direct) == 2  # the mirror pair at lam* = 0.738
    for row, tr in zip(rows, direct):
        assert float(row["lam"]) == tr.lam and float(row["W"]) == tr.W and row["kind"] == "saddle"
    tips = list(csv.DictReader((folder / "lobe_tips.csv").open()))
    assert sum(r["transition"] == "true" for r in tips) == 2
    figure = folder / "figures" / "boundary_topology_viscous.png"
    drawn = figure.read_bytes()

    def boom(*args, **kwargs):
        raise AssertionError("the physics was called while rendering")

    monkeypatch.setattr(transitions, "boundary_topology", boom)
    render_study(study, out_dir=tmp_path)
    assert figure.read_bytes() == drawn
