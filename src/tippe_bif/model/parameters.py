"""Physical parameters of the top and the friction constant, validated once.

Dimensionless groups of the seed: lam = C/A, alpha = a/R, mu = m R^2/A, rho = sigma/R, and the
small friction constant eps.  Anything that is not a physical top is rejected here, so that no
other layer has to guess what a negative inertia ratio would mean.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace


class ParameterError(ValueError):
    """A parameter is outside the physically admissible range (the message names it and the range)."""


# name -> (lower, lower_inclusive, upper, upper_inclusive, meaning)
PARAMETER_RANGES: dict[str, tuple[float, bool, float, bool, str]] = {
    "lam": (0.0, False, 2.0, True, "C/A; the inertia triangle inequality C <= 2A bounds it by 2"),
    "alpha": (0.0, False, 1.0, False, "a/R; the centre of mass lies inside the sphere, off its centre"),
    "mu": (0.0, False, float("inf"), False, "m R^2 / A"),
    "rho": (0.0, True, 1.0, False, "sigma/R, the contact-patch radius over the sphere radius"),
    "eps": (0.0, True, float("inf"), False, "the friction constant"),
}


def describe_range(name: str) -> str:
    lo, lo_in, hi, hi_in, _ = PARAMETER_RANGES[name]
    left = "[" if lo_in else "("
    right = "]" if hi_in else ")"
    hi_txt = "inf" if hi == float("inf") else f"{hi:g}"
    return f"{left}{lo:g}, {hi_txt}{right}"


def check_parameter(name: str, value) -> float:
    """Return value as float, or raise ParameterError naming the parameter and its allowed range."""
    lo, lo_in, hi, hi_in, meaning = PARAMETER_RANGES[name]
    if isinstance(value, (str, bytes, bool)):  # as in study files: numbers are not parsed from text
        raise ParameterError(f"{name} must be a number in {describe_range(name)} ({meaning}); got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number in {describe_range(name)} ({meaning}); got {value!r}") from None
    ok = x == x and (x >= lo if lo_in else x > lo) and (x <= hi if hi_in else x < hi)
    if not ok:
        raise ParameterError(f"{name} = {value!r} is outside the allowed range {describe_range(name)} ({meaning})")
    return x


@dataclass(frozen=True)
class TopParameters:
    """A spherical top with an offset centre of mass, plus the friction constant.

    lam   C/A, in (0, 2]
    alpha a/R, in (0, 1)
    mu    m R^2 / A, > 0
    rho   sigma/R (contact patch radius, Contensou friction only), in [0, 1)
    eps   friction constant, >= 0 (the averaged fields are divided by it)
    """

    lam: float
    alpha: float = 0.2
    mu: float = 2.25
    rho: float = 0.07
    eps: float = 0.05

    def __post_init__(self):
        for name in PARAMETER_RANGES:
            object.__setattr__(self, name, check_parameter(name, getattr(self, name)))

    def with_(self, **changes) -> TopParameters:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @property
    def inversion_window(self) -> tuple[float, float]:
        """The lam interval 1/(1+alpha) < lam < 1/(1-alpha) in which the rolling family joins both vertical states."""
        return 1.0 / (1.0 + self.alpha), 1.0 / (1.0 - self.alpha)

    def vector(self) -> list[float]:
        """Parameter vector in the order the CasADi Functions of the model expect: (lam, alpha, mu, rho, eps)."""
        return [self.lam, self.alpha, self.mu, self.rho, self.eps]


PARAMETER_ORDER = ("lam", "alpha", "mu", "rho", "eps")


# The averaged theory (model/averaged.py and everything built on it) is first order in eps: beyond this the package
# says so once (run.json notes and the console for a study, a warning from `from_physical`).  The seed works at
# eps = 0.05; at the eps = k = 0.3 of a real dry top the validation's log-amplitude errors reach 10-18.
AVERAGED_EPS_LIMIT = 0.1


def small_eps_note(eps_by_model) -> str | None:
    """One line when some law's eps exceeds AVERAGED_EPS_LIMIT (else None), pointing to the full-motion tools."""
    big = {m: float(e) for m, e in eps_by_model.items() if e is not None and float(e) > AVERAGED_EPS_LIMIT}
    if not big:
        return None
    which = ", ".join(f"{m} eps = {e:.3g}" for m, e in big.items())
    return (
        f"{which}: well outside the averaged theory's small-eps regime (eps <= {AVERAGED_EPS_LIMIT:g}); its curves "
        "and forecasts are first order in eps, so for this top trust the full motion (invert, outcome, outcome_map)"
    )
