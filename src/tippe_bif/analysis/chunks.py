"""CVODES over an output grid in chunks, the domain checked after each: the shared loop of the full-motion simulators.

`tippe_bif.analysis.simulation` (the smooth laws) and `tippe_bif.analysis.stick_slip` (each phase of exact Coulomb
friction) both integrate this way, so a run that leaves the domain (contact lost, a state not finite) stops at the
last good output and says why, and Ctrl-C is honoured between chunks.  `integrator_failure` words the stop of a
failed CVODES call for every integrator of the analysis.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tippe_bif.interrupt import check_interrupt


def integrator_failure(exc: RuntimeError, width: int = 120) -> str:
    """The stop reason of a run whose CVODES call raised: the first line of CasADi's message, cut to `width`."""
    return f"integrator failed: {str(exc).splitlines()[0][:width]}"


def integrate_in_chunks(dae, opts, x0, pvec, t_grid, chunk, check, renormalise=None):
    """CVODES over t_grid in chunks of `chunk` outputs, checking the domain after each chunk.

    check(out) -> (index of the first bad row or None, reason); renormalise(x) is applied to the last state of
    each chunk before the next starts (e.g. a quaternion's norm).  Returns (states, stop reason): the states
    up to the last good output, so a run that leaves the domain stops there and says why.
    """
    xs = [x0 if renormalise is None else renormalise(x0)]
    reason = "reached end"
    i = 0
    while i < len(t_grid) - 1:
        check_interrupt()
        j = min(i + chunk, len(t_grid) - 1)
        sub = t_grid[i : j + 1]
        integ = ca.integrator("sim", "cvodes", dae, float(sub[0]), list(sub[1:]), opts)
        try:
            out = np.array(integ(x0=xs[-1], p=pvec)["xf"]).T
        except RuntimeError as exc:
            check_interrupt()  # an interrupt inside CVODES arrives as RuntimeError
            reason = integrator_failure(exc)
            break
        bad, why = check(out)
        if bad is not None:
            xs.extend(out[:bad])
            reason = why
            break
        if renormalise is not None:
            out[-1] = renormalise(out[-1])
        xs.extend(out)
        i = j
    return np.array(xs), reason
