"""First-order averaged (slow) vector fields of the three friction models, derived from the full equations.

One procedure serves every friction law, so none of the seed's closed forms is needed (they are kept in
`seed_formulas` as an independent check).  At fixed (u, upsilon) the frictionless top nutates about the
regular precession (W, Theta).  To first order in eps the slow variables move by the average, over that
nutation, of their rate of change under friction:

  * (u, upsilon) at zero amplitude: the friction torques evaluated at the precession itself, then mapped to
    (W, Theta) with D = d(u, upsilon)/d(W, Theta);
  * the nutation energy h = E_rot - E0(u, upsilon) (E0 the energy of the precession with the same momenta) to
    second order in the amplitude.  Its rate Q = dh/dt / eps is a function on the nutation orbit; Q and its
    gradient vanish at the precession up to the term Q_delta, so
      <Q> = Q_delta <delta> + (1/4) Q_deltadelta c^2 + (1/4) omega0^2 Q_OmegaOmega c^2,
    where c is the amplitude of theta = Theta + delta and <delta> is the anharmonic mean shift of the
    oscillator (1/2) m theta'^2 - V, which the identity <V'(theta)> = <m'(theta) theta'^2>/2 gives as
      <delta> = c^2 (m' omega0^2 - V''') / (4 V'').

The rates w.r.t. eps of the full right-hand side (d/d eps at eps = 0, by CasADi's AD) supply every friction
term, the normal force included, so a new friction law needs no change here.  The growth rate of an amplitude
measure a = h^k f(W, Theta) is k <Q>/h + grad(ln f) . (dW, dTheta): the measures differ because W and Theta
drift.  Supported measures:

  paper  : c~ with h = omega0^2 c~^2 / 2 (the seed's Xi formulas hold for it)
  theta  : c with theta = Theta + c cos(nu) + O(c^2), h = m omega0^2 c^2 / 2
  energy : h
  action : h / omega0, the adiabatic invariant of the nutation
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from tippe_bif.compiled import compiled_function, pointwise_kernel
from tippe_bif.interrupt import check_interrupt, honour_interrupts
from tippe_bif.model.equations import invariant_expressions, rhs_expressions
from tippe_bif.model.evolutionary import precession_quantities, top_symbols
from tippe_bif.model.friction import FrictionLaw, get_friction_law
from tippe_bif.model.parameters import ParameterError, TopParameters, check_parameter, takes_top
from tippe_bif.model.results import ResultMapping, short

AMPLITUDE_MEASURES = ("paper", "theta", "energy", "action")
VERTICAL_GUARD = 1e-6  # |sin Theta| below which the first-order rates are returned as NaN
OUTPUT_NAMES = (
    "W",
    "theta",
    "c_paper",
    "c_theta",
    "c_energy",
    "c_action",
    "U",
    "spin_r",
    "L",
    "L_rate",
    "u_rate",
    "ups_rate",
    "omega0",
    "D",
    "W_c2",
    "theta_c2",
    "V2",
    "mass",
)


def averaged_expressions(law: FrictionLaw, W, theta, p) -> dict[str, ca.SX]:
    """SX expressions of the averaged rates (all divided by eps) at the precession (W, Theta), p = (lam, alpha, mu, rho)."""
    lam, alpha, mu, rho = ca.vertsplit(p)
    pq = precession_quantities(W, theta, p)
    delta, om_x, eps = ca.SX.sym("delta"), ca.SX.sym("om_x"), ca.SX.sym("eps")
    angle = theta + delta
    om_z = pq.u / lam
    om_y = (pq.ups - pq.u * ca.cos(angle)) / ca.sin(angle)
    state = ca.vertcat(0, 0, om_x, om_y, om_z, angle, 0, 0)
    p5 = ca.vertcat(lam, alpha, mu, rho, eps)
    xdot, _normal, _power = rhs_expressions(law, state, p5, 0.0)  # the exact law: no regularisation
    energy, u_fn, ups_fn, _ = invariant_expressions(state, p5)

    # first-order (in eps) rates of u, upsilon and of the nutation energy, along the frictionless orbit
    x_sym = ca.SX.sym("x", 8)
    E_x, u_x, ups_x, _ = invariant_expressions(x_sym, p5)
    grads = [ca.substitute(ca.gradient(q, x_sym), x_sym, state) for q in (E_x, u_x, ups_x)]
    eps_rate = ca.substitute(ca.jacobian(xdot, eps), eps, 0)
    dE, du, dups = (ca.dot(g, eps_rate) for g in grads)
    Q = dE - pq.dE0_du * du - pq.dE0_dups * dups

    at_precession = lambda e: ca.substitute(ca.substitute(e, delta, 0), om_x, 0)  # noqa: E731
    u_rate, ups_rate = at_precession(du), at_precession(dups)
    Q_d = at_precession(ca.gradient(Q, delta))
    Q_dd = at_precession(ca.hessian(Q, delta)[0])
    Q_oo = at_precession(ca.hessian(Q, om_x)[0])

    omega0_sq = pq.omega0_sq
    mean_shift = (pq.mass_slope * omega0_sq - pq.V3) / (4 * pq.V2)  # <delta> per c^2
    mean_Q = Q_d * mean_shift + 0.25 * Q_dd + 0.25 * omega0_sq * Q_oo  # per c^2
    h_rate = mean_Q / (0.5 * pq.V2)  # (1/h) dh/dt / eps

    J = ca.jacobian(ca.vertcat(pq.u, pq.ups), ca.vertcat(W, theta))
    slow = ca.solve(J, ca.vertcat(u_rate, ups_rate))

    # Second order in the amplitude: (u, upsilon) drift by the average of their rates over the nutation orbit,
    # expanded like <Q> (the mean shift carries the first derivative; <Omega_x> = 0 exactly on a periodic
    # orbit and <delta Omega_x> = 0 at this order).  Per c^2, c the amplitude of theta (the `theta` measure).
    def orbit_average_per_c2(rate):
        first = at_precession(ca.gradient(rate, delta))
        return (
            first * mean_shift
            + 0.25 * at_precession(ca.hessian(rate, delta)[0])
            + 0.25 * omega0_sq * at_precession(ca.hessian(rate, om_x)[0])
        )

    slow_c2 = ca.solve(J, ca.vertcat(orbit_average_per_c2(du), orbit_average_per_c2(dups)))
    W_rate, theta_rate = slow[0], slow[1]
    wt = ca.vertcat(W, theta)
    along = lambda f: ca.dot(ca.gradient(f, wt), slow)  # noqa: E731  (d/dt of a function of (W, Theta))
    ln_omega0 = 0.5 * ca.log(omega0_sq)
    rates = {
        "W": W_rate,
        "theta": theta_rate,
        "c_energy": h_rate,
        "c_paper": 0.5 * h_rate - along(ln_omega0),
        "c_theta": 0.5 * h_rate - 0.5 * along(ca.log(pq.V2)),
        "c_action": h_rate - along(ln_omega0),
        "U": pq.slip_U,
        "spin_r": pq.spin_r,
        "L": pq.jellett,
        "L_rate": ups_rate - alpha * u_rate,
        "u_rate": u_rate,
        "ups_rate": ups_rate,
        "omega0": ca.sqrt(omega0_sq),
        "D": pq.D,
        "W_c2": slow_c2[0],
        "theta_c2": slow_c2[1],
        "V2": pq.V2,
        "mass": pq.mass,
    }
    return rates


@dataclass(frozen=True)
class AveragedField:
    """CasADi Function rates(W, Theta, p) -> OUTPUT_NAMES, for one friction law, plus the law."""

    law: FrictionLaw
    function: ca.Function
    compiled: ca.Function | None = None  # the same Function compiled to C, for evaluation on large grids
    kernel: Callable | None = None  # the same instructions as one vectorised C loop over the points of a grid

    def expressions(self, W, theta, p) -> dict:
        outs = self.function(W, theta, p)
        return dict(zip(OUTPUT_NAMES, outs))


_FIELDS: dict[str, AveragedField] = {}


def _compiled_or_none(name, args):
    """The field compiled to C for grid evaluation (disk-cached, see `compiled`); None where no compiler works.

    Common subexpressions are merged first (ca.cse: the same operations, bit for bit, ~45 % fewer of them).
    Returns (the compiled Function, the vectorised point-wise kernel), each None where it cannot be built."""
    inputs, outputs, in_names, out_names = args
    lean = ca.Function(f"averaged_{name}_c", inputs, list(ca.cse(list(outputs))), in_names, out_names)
    return compiled_function(lean), pointwise_kernel(lean, shared=(2,))  # input 2, the parameters, is shared


def averaged_field(model: str | FrictionLaw) -> AveragedField:
    law = get_friction_law(model)
    if law.name not in _FIELDS:
        W, theta, p = top_symbols()
        ex = averaged_expressions(law, W, theta, p)
        args = ([W, theta, p], [ex[n] for n in OUTPUT_NAMES], ["W_in", "Theta_in", "p"], list(OUTPUT_NAMES))
        compiled, kernel = _compiled_or_none(law.name, args)
        _FIELDS[law.name] = AveragedField(law, ca.Function(f"averaged_{law.name}", *args), compiled, kernel)
        _EXPRESSIONS[law.name] = ([W, theta, p], ex)
    return _FIELDS[law.name]


_EXPRESSIONS: dict[str, tuple[list, dict]] = {}  # law -> (inputs, SX of every output), to build subset kernels
_SUBSET_KERNELS: dict[tuple[str, tuple[str, ...]], Callable | None] = {}


def _subset_kernel(law_name: str, names: tuple[str, ...]) -> Callable | None:
    """The vectorised kernel of only the outputs `names` (fewer operations: the second-order drift alone is ~40 %
    of the field).  Each output is the same SX expression as in the full field, so the same operations on the same
    values: bit-identical to the full kernel."""
    key = (law_name, names)
    if key not in _SUBSET_KERNELS:
        inputs, ex = _EXPRESSIONS[law_name]
        digest = hashlib.sha256(" ".join(names).encode()).hexdigest()[:8]
        lean = ca.Function(f"averaged_{law_name}_{digest}", inputs, list(ca.cse([ex[n] for n in names])))
        _SUBSET_KERNELS[key] = pointwise_kernel(lean, shared=(2,))
    return _SUBSET_KERNELS[key]


_MAPPED: dict = {}


KERNEL_SLICE = 1 << 18  # points per call of the vectorised kernel (~0.1 s): how often an interrupt is checked
GRID_CHUNK = 8192  # points per call of the mapped compiled field: building a map over 10^6 points takes seconds


def _evaluate_compiled(
    field: AveragedField, W: np.ndarray, theta: np.ndarray, params: np.ndarray, names: tuple[str, ...] = OUTPUT_NAMES
) -> list:
    """The outputs `names` of the compiled field over n points: through the vectorised kernel (of those outputs
    only) where there is one, else in chunks of GRID_CHUNK through one mapped Function whose buffer reads and
    writes numpy memory directly (no DM copies).  The inputs are padded to whole chunks (the padding's outputs
    are discarded); every point is evaluated on its own, so chunking does not change a bit."""
    n = W.size
    kernel = field.kernel if names == OUTPUT_NAMES or field.kernel is None else _subset_kernel(field.law.name, names)
    if kernel is not None:
        # the vectorised loop, in slices of KERNEL_SLICE points between interrupt checks
        results = [np.empty(n) for _ in names]
        for start in range(0, n, KERNEL_SLICE):
            check_interrupt()
            part = slice(start, min(n, start + KERNEL_SLICE))
            kernel([W[part], theta[part]], [params], out=[arr[part] for arr in results])
        return results
    key = field.law.name
    if key not in _MAPPED:
        assert field.compiled is not None  # callers use this path only for compiled fields
        mapped = field.compiled.map("grid", "serial", GRID_CHUNK, [2], [])  # the parameters are shared
        _MAPPED[key] = (mapped, *mapped.buffer())  # the buffer (work memory) is reused, its pointers set per chunk
    mapped, buf, run = _MAPPED[key]
    chunks = -(-n // GRID_CHUNK)
    padded = chunks * GRID_CHUNK
    ins = []
    for arr in (W, theta):
        full = np.full(padded, arr[-1] if n else 1.0)
        full[:n] = arr
        ins.append(full)
    outs = [np.empty(padded) for _ in range(mapped.n_out())]
    buf.set_arg(2, memoryview(params))  # type: ignore[arg-type]  # numpy arrays are buffers
    for k in range(chunks):
        check_interrupt()  # a 10^6-point grid takes about a second
        part = slice(k * GRID_CHUNK, (k + 1) * GRID_CHUNK)
        for i, arr in enumerate(ins):
            buf.set_arg(i, memoryview(arr[part]))  # type: ignore[arg-type]
        for i, arr in enumerate(outs):
            buf.set_res(i, memoryview(arr[part]))  # type: ignore[arg-type]
        run()
    return [outs[OUTPUT_NAMES.index(name)][:n] for name in names]


def evaluate_field(model: str, W, theta, params, outputs: Sequence[str] | None = None) -> dict:
    """Evaluate the outputs of the averaged field on broadcast arrays (W, theta) with numpy in and out.

    params: sequence (lam, alpha, mu, rho).  outputs: the names wanted (default: all of OUTPUT_NAMES); "U" and
    "spin_r" are always included (they mark the law's kinks).  On large grids only the wanted outputs are computed;
    the values are the same whichever are asked for.
    """
    names: tuple[str, ...]
    if outputs is None:
        names = OUTPUT_NAMES
    else:
        unknown = set(outputs) - set(OUTPUT_NAMES)
        if unknown:
            raise ParameterError(
                f"outputs must be among {', '.join(OUTPUT_NAMES)}; got {', '.join(sorted(unknown))}", "outputs"
            )
        wanted = set(outputs) | {"U", "spin_r"}
        names = tuple(name for name in OUTPUT_NAMES if name in wanted)
    field = averaged_field(model)
    Wb, Tb = np.broadcast_arrays(np.asarray(W, dtype=float), np.asarray(theta, dtype=float))
    shape = Wb.shape
    n = max(Wb.size, 1)
    pvec = np.ascontiguousarray(np.asarray(params, dtype=float).ravel())
    with np.errstate(all="ignore"):
        if field.compiled is not None and n >= 1000:
            flat_W, flat_T = np.ascontiguousarray(Wb.ravel()), np.ascontiguousarray(Tb.ravel())
            outs = _evaluate_compiled(field, flat_W, flat_T, pvec, names)
        else:
            every = field.function.map(n)(Wb.reshape(1, -1), Tb.reshape(1, -1), pvec.reshape(-1, 1))
            outs = [every[OUTPUT_NAMES.index(name)] for name in names]
    # every output is a fresh array (kernel, map buffers or DM conversion), so the masking below may write into it
    result = {name: np.asarray(v, dtype=float).reshape(shape) for name, v in zip(names, outs)}
    # Where first-order averaging does not apply, say so with NaN rather than a finite wrong number.
    with np.errstate(all="ignore"):
        # within 1e-6 of the vertical the formulas lose their accuracy to rounding (error ~ 1e-16 / sin^2 Theta)
        singular = (np.abs(np.sin(Tb)) < VERTICAL_GUARD) | (Wb == 0) | ~np.isfinite(Wb) | ~np.isfinite(Tb)
        # a kink of the law (zero slip, zero vertical spin): |value| below round-off of its closed form is zero
        roundoff = 1e-12 * (1 + np.abs(Wb) + 1 / np.abs(Wb))
        at = {"slip": np.abs(result["U"]) <= roundoff, "spin": np.abs(result["spin_r"]) <= roundoff}
        at["slip_and_spin"] = at["slip"] & at["spin"]  # the exact Contensou law: undefined only where both vanish
    no_rates = singular.copy()  # where even the drift of (W, Theta) is undefined
    no_growth = singular.copy()  # where the second-order expansion behind the nutation rate fails
    for kink in field.law.discontinuous_at:
        no_rates |= at[kink]
    for kink in field.law.not_differentiable_at:
        no_growth |= at[kink]
    no_growth |= no_rates
    for name in names:
        if name.startswith("c_") or name.endswith("_c2"):
            result[name][no_growth] = np.nan
        elif name in ("W", "theta", "L_rate", "u_rate", "ups_rate"):
            result[name][no_rates] = np.nan
    return result


def theta_amplitude_squared(amplitude: str, a, V2, mass, omega0):
    """c^2 of the `theta` measure (theta = Theta + c cos nu) for the value a of the measure `amplitude`.

    All measures are fixed by the nutation energy h = V'' c^2 / 2: paper c~^2 = h / (omega0^2 / 2) = m c^2,
    energy a = h, action a = h / omega0.  Works on numpy arrays and on CasADi expressions alike.
    """
    check_amplitude(amplitude)
    if amplitude == "theta":
        return a**2
    if amplitude == "paper":
        return a**2 / mass
    if amplitude == "energy":
        return 2 * a / V2
    return 2 * a * omega0 / V2  # "action"


def check_amplitude(amplitude: object) -> str:
    """The amplitude measure's name, or a ParameterError (key "amplitude") naming the allowed ones."""
    if amplitude not in AMPLITUDE_MEASURES:
        raise ParameterError(
            f"amplitude must be one of {', '.join(map(repr, AMPLITUDE_MEASURES))}; got {amplitude!r}", "amplitude"
        )
    return str(amplitude)


@takes_top
@honour_interrupts()
def averaged_rates(model, W, theta, *, lam, alpha, mu, rho, amplitude="paper", c=None, eps=None) -> AveragedRates:
    """Averaged rates of the tippe top's slow variables, divided by eps (first order in eps).

    model      "viscous", "dry", "contensou" or "contensou_exact"
    W, theta   precession rate and nutation angle of the reference regular precession (floats or arrays;
               broadcast against each other): the precession with the same u and upsilon as the top
    lam, alpha, mu, rho   the top (C/A, a/R, mR^2/A, sigma/R), validated as in TopParameters
    amplitude  the nutation amplitude measure a whose growth rate is returned under "c": "paper" (c~ with
               nutation energy h = omega0^2 c~^2/2, the seed's), "theta" (amplitude of theta's oscillation),
               "energy" (h) or "action" (h/omega0)
    c          None (default): "W" and "theta" are the zero-amplitude drift, O(c^0).  A nutation amplitude in
               the measure `amplitude` (scalar, or broadcast with W): "W" and "theta" are the drift averaged
               over the nutation orbit of that amplitude, to O(c^2) inclusive (error O(c^4)); the c^2 term
               is even in c ("energy" and "action" are quadratic in c: c >= 0 is required for them).  For
               laws with a kink it needs the nutation to keep away from it: c omega0 << |U| (dry and
               Contensou), and for Contensou also c << |vertical spin| / |its Theta-derivative| (see
               docs/theory.md).

    eps is the small friction constant of the law (the body feels the contact force eps * N * traction /
    alpha, N the normal force in m g; for a top in SI units: the Coulomb coefficient for the dry and Contensou
    laws, e R / T for the viscous law f = -e n v_P, see `from_physical`).  The slow variables move on the time
    scale tau / eps, so every rate here is returned DIVIDED BY eps: multiply by eps for d/dtau.  With
    ``eps=`` given, the rates ("W", "theta", "c", "L_rate", "W0", "theta0") are returned multiplied by it, i.e.
    as d/dtau at that eps (first order in eps); "U", "L" and "omega0" are not rates and do not change.  The eps
    of ``top=`` is not used here (a top always has one): pass eps= to scale.

    Returns an `AveragedRates`: a frozen result with these attributes, also read as a mapping (``r["W"]``,
    ``dict(r)``); numpy arrays of the broadcast shape of (W, theta), floats where both are scalars; all per unit
    eps unless eps is given:
      "W"       dW/dtau / eps, the drift of the precession rate W (orders as above);
      "theta"   dTheta/dtau / eps, the drift of the nutation angle Theta;
      "c"       (1/a) da/dtau / eps, the relative growth rate of the nutation amplitude a in the measure
                `amplitude`, always the leading order, O(c^0) (whatever `c`): a grows where it is positive;
      "U"       the slip of the contact point at the precession (zero on the rolling curve);
      "L"       Jellett's constant L = upsilon - alpha u of the precession (u = W cos Theta - 1/W, upsilon =
                W - cos Theta / W; in units of A R / T; L = lam n (1 - alpha) for upright spin n > 0);
      "L_rate"  dL/dtau / eps at zero amplitude (zero for laws without pivot torque, which conserve L);
      "omega0"  the frequency of small nutations (1/T).
    With `c` given, "W0" and "theta0" hold the zero-amplitude drift as well.

    Points where the theory does not hold are NaN, never a wrong finite number: everything at
    |sin(Theta)| < 1e-6 (the vertical states, where rounding would dominate) or W = 0 (the variables are
    singular); for dry friction everything at U = 0 (the force jumps there: the curve is a sliding set of the
    slow flow, see docs/theory.md); for Contensou friction the nutation rate "c" and the finite-amplitude
    drift at U = 0 and at zero vertical spin, where the law has a kink (its zero-amplitude drift of W, Theta
    and L is continuous there and is returned).  The exact Contensou law ("contensou_exact") is C^2
    everywhere in the plane (it is undefined only at zero slip and zero spin together, which U = 0 excludes), so
    all its rates are returned, on the no-slip curve too.
    """
    check_amplitude(amplitude)
    top = TopParameters(lam, alpha, mu, rho)
    if c is not None:
        c_arr = np.asarray(c, dtype=float)
        if not np.all(np.isfinite(c_arr)) or (amplitude in ("energy", "action") and np.any(c_arr < 0)):
            allowed = "[0, inf)" if amplitude in ("energy", "action") else "(-inf, inf)"
            raise ParameterError(f"c must be finite and in {allowed} for amplitude {amplitude!r}; got {c!r}", "c")
        W, theta, c_arr = np.broadcast_arrays(np.asarray(W, dtype=float), np.asarray(theta, dtype=float), c_arr)
    wanted = ["W", "theta", f"c_{amplitude}", "U", "L", "L_rate", "omega0"]
    if c is not None:
        wanted += ["V2", "mass", "W_c2", "theta_c2"]
    res = evaluate_field(model, W, theta, [top.lam, top.alpha, top.mu, top.rho], outputs=wanted)
    out = {
        "W": res["W"],
        "theta": res["theta"],
        "c": res[f"c_{amplitude}"],
        "U": res["U"],
        "L": res["L"],
        "L_rate": res["L_rate"],
        "omega0": res["omega0"],
    }
    if c is not None:
        c_theta_sq = theta_amplitude_squared(
            amplitude, np.asarray(c_arr, dtype=float), res["V2"], res["mass"], res["omega0"]
        )
        out["W0"], out["theta0"] = res["W"], res["theta"]
        out["W"] = res["W"] + c_theta_sq * res["W_c2"]
        out["theta"] = res["theta"] + c_theta_sq * res["theta_c2"]
    if eps is not None:
        scale = check_parameter("eps", eps)
        out.update({k: v * scale for k, v in out.items() if k in AveragedRates.RATES})
    if np.ndim(W) == 0 and np.ndim(theta) == 0 and (c is None or np.ndim(c) == 0):
        out = {k: np.float64(v) for k, v in out.items()}  # floats (not 0-d arrays) for a single point
    return AveragedRates(**out, eps=None if eps is None else float(eps))


@dataclass(frozen=True, eq=False, repr=False)
class AveragedRates(ResultMapping):
    """The result of `averaged_rates` (see there for each name); read also as the mapping it used to be.

    eps: None when the rates are per unit eps (the default), else the eps they were multiplied by.
    """

    RATES: ClassVar[tuple[str, ...]] = ("W", "theta", "c", "L_rate", "W0", "theta0")

    W: Any
    theta: Any
    c: Any
    U: Any
    L: Any
    L_rate: Any
    omega0: Any
    W0: Any = None
    theta0: Any = None
    eps: float | None = None

    def _mapping_keys(self) -> tuple[str, ...]:
        keys = ("W", "theta", "c", "U", "L", "L_rate", "omega0")
        return keys + (("W0", "theta0") if self.W0 is not None else ())

    def __repr__(self) -> str:
        per = "per unit eps" if self.eps is None else f"at eps={self.eps:g}"
        shape = np.shape(self.W)
        if shape:
            return f"AveragedRates({per}, shape={shape}, keys={', '.join(self)})"
        return f"AveragedRates({per}, " + ", ".join(f"{k}={short(self[k])}" for k in self) + ")"
