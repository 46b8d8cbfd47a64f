"""Where the full motion ends, held against conservation of Jellett's L and the rolling family's closed form.

The expected end states are derived here from the closed forms alone (not from tippe_bif.analysis.outcome): for
viscous friction L is conserved exactly, so a top that leaves the upright state must end on the rolling family
W^2 = 1/((1 - lam) cos Theta + lam alpha) at the Theta where the family's L equals the launch's, or spinning
inverted at n = L/(lam (1 + alpha)).
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from tippe_bif.analysis.outcome import outcome, predicted_final

ALPHA = 0.2


def launch_jellett(lam, spin, tilt):
    # omega = spin e_zeta at tilt from upright: u = lam spin, upsilon = e_Z.(I omega) = lam spin cos(tilt)
    return lam * spin * (np.cos(tilt) - ALPHA)


def family_jellett(theta, lam):
    w = 1 / np.sqrt((1 - lam) * np.cos(theta) + lam * ALPHA)
    return w * (1 - ALPHA * np.cos(theta)) + (ALPHA - np.cos(theta)) / w


def upright_threshold(lam):
    return (1 - ALPHA) / np.sqrt(1 - lam + lam * ALPHA)


def inverted_threshold(lam):
    return (1 + ALPHA) / np.sqrt(lam * (1 + ALPHA) - 1)


def test_viscous_top_below_the_upright_threshold_stays_upright():
    lam, spin = 1.1, 1.5
    assert spin < upright_threshold(lam)
    o = outcome("viscous", lam=lam, spin=spin, eps=0.05)
    assert o.settled and o.final == "upright" and o.t_half is None
    assert o.theta_final < 0.01 and o.theta_max == pytest.approx(0.05, abs=1e-3)
    assert o.jellett_start == pytest.approx(launch_jellett(lam, spin, 0.05), rel=1e-12)


@pytest.mark.parametrize(("lam", "spin"), [(0.9, 2.0), (0.8, 6.0), (0.6, 10.0)])
def test_viscous_top_ends_on_the_rolling_precession_with_its_launch_jellett_constant(lam, spin):
    l0 = launch_jellett(lam, spin, 0.05)
    # inverted spinning with that L would be below its threshold (or does not exist): the end is a rolling precession
    assert lam * (1 + ALPHA) <= 1 or l0 / (lam * (1 + ALPHA)) < inverted_threshold(lam)
    theta_hi = np.pi - 1e-9 if (1 - lam) * -1 + lam * ALPHA > 0 else np.arccos(-lam * ALPHA / (1 - lam)) - 1e-9
    theta_end = brentq(lambda th: family_jellett(th, lam) - l0, 1e-6, theta_hi)
    o = outcome("viscous", lam=lam, spin=spin, eps=0.05)
    assert o.settled and o.stop_reason == "settled"
    assert o.final == "tilted"
    assert o.theta_final == pytest.approx(theta_end, abs=5e-3)
    assert abs(o.jellett_end - l0) < 1e-5 * abs(l0)
    assert o.energy_end < o.energy_start
    assert predicted_final("viscous", lam=lam, spin=spin).theta == pytest.approx(theta_end, abs=1e-9)


@pytest.mark.parametrize("lam", [0.9, 1.1])
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_viscous_fast_top_inverts_and_spins_at_the_speed_jellett_leaves_it(lam):
    spin = {0.9: 9.55, 1.1: 6.93}[lam]
    l0 = launch_jellett(lam, spin, 0.05)
    n_inverted = l0 / (lam * (1 + ALPHA))
    assert n_inverted > inverted_threshold(lam)
    o = outcome("viscous", lam=lam, spin=spin, eps=0.05)
    assert o.settled and o.final == "inverted" and o.t_half is not None
    assert o.theta_final > np.pi - 0.01
    # energy of inverted spinning at that speed: E = lam n^2/2 + 1 (G at its highest)
    assert o.energy_end == pytest.approx(lam * n_inverted**2 / 2 + 1, rel=2e-3)


@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_a_top_that_passes_the_horizontal_and_stalls_is_tilted_not_inverted():
    # lam = 1.1, spin 3: upright unstable (3 > 2.31), inverted spinning with that L below its threshold (2.0 < 2.12),
    # so the top passes pi/2 and stops on the rolling precession near Theta = 2.42.
    lam, spin = 1.1, 3.0
    l0 = launch_jellett(lam, spin, 0.05)
    assert spin > upright_threshold(lam) and l0 / (lam * (1 + ALPHA)) < inverted_threshold(lam)
    theta_end = brentq(lambda th: family_jellett(th, lam) - l0, np.pi / 2, np.pi - 1e-6)
    o = outcome("viscous", lam=lam, spin=spin, eps=0.05)
    assert o.t_half is not None and o.theta_max > np.pi / 2
    assert o.final == "tilted" and o.theta_final == pytest.approx(theta_end, abs=5e-3)


@pytest.mark.parametrize("lam", [0.9, 1.1])
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_dry_top_stops_slipping_and_stays_up_unless_the_law_is_softened(lam):
    spin = {0.9: 9.55, 1.1: 6.93}[lam]
    stiff = outcome("dry", lam=lam, spin=spin, eps=0.3)
    assert stiff.slip_died and stiff.t_stick < 1.0 and stiff.final == "upright" and stiff.theta_max <= 0.05 + 1e-9
    soft = outcome("dry", lam=lam, spin=spin, eps=0.3, delta=1e-2, t_max=200.0)
    assert not soft.slip_died and soft.final == "inverted"
    assert soft.t_half == pytest.approx({0.9: 15.4, 1.1: 82.6}[lam], rel=0.05)  # the independent engine


def test_bad_arguments_fail_loudly():
    with pytest.raises(ValueError, match="lam"):
        outcome("viscous", lam=3.0, spin=5.0)
    with pytest.raises(ValueError, match="delta"):
        outcome("dry", lam=1.0, spin=5.0, delta=0.0)
    with pytest.raises(ValueError, match="tilt"):
        outcome("viscous", lam=1.0, spin=5.0, tilt=0.0)


def test_stick_ratio_is_the_traction_a_stuck_dry_contact_actually_carries():
    # In the stuck phase of a Coulomb run (delta = 1e-6) the regularised law carries |f| = |v|/sqrt(|v|^2 + delta^2);
    # chi is computed independently from the equations by asking d v_P/dt = 0.  They must agree.
    from tippe_bif.analysis.inversion import invert
    from tippe_bif.analysis.sticking import stick_ratio
    from tippe_bif.model.parameters import TopParameters

    r = invert("dry", lam=0.9, eps=0.05, t_max=40.0, n_out=801, stop_when_inverted=False, delta=1e-6)
    stuck = r.t > 5.0
    assert r.slip[stuck].max() < 1e-5
    carried = r.slip / np.hypot(r.slip, 1e-6)
    chi = stick_ratio(r.trajectory.x, TopParameters(lam=0.9, eps=0.05))
    assert 0.05 < chi[stuck].max() < 1
    assert np.abs(chi[stuck] - carried[stuck]).max() < 2e-3


@pytest.mark.parametrize(
    ("lam", "spin", "tilt", "eps"),
    [(0.9, 9.55, 0.05, 0.05), (1.1, 6.93, 0.5, 0.05), (0.9, 9.55, 0.5, 0.05), (0.6, 10.0, 0.05, 0.3)],
)
@pytest.mark.slow  # a full simulation or end-to-end run: CI tier (pytest -m slow)
def test_slide_stick_ratio_tells_which_coulomb_tops_stop_sliding_and_never_rise(lam, spin, tilt, eps):
    # chi of the rolling motion entered when the launch slide ends: below 1 the top rolls on at no more than its
    # launch tilt for the whole run; otherwise it keeps sliding and rises (the last two launches).
    from tippe_bif.analysis.sticking import slide_stick_ratio

    chi = slide_stick_ratio(lam=lam, spin=spin, tilt=tilt, eps=eps)
    o = outcome("dry", lam=lam, spin=spin, tilt=tilt, eps=eps, t_max=400.0)
    stays = o.slip_died and o.theta_max <= tilt + 1e-6 and o.final == "upright"
    assert stays == (chi < 1), (chi, o)
    if chi < 1:
        # the slide lasts about v0/(eps K), K = (1/mu + (1 - alpha)^2)/alpha (within a factor 2: gyroscopic coupling)
        t_slide = spin * np.sin(tilt) / (eps * (1 / 2.25 + 0.8**2) / ALPHA)
        assert 0.3 * t_slide < o.t_stick < 2 * t_slide
