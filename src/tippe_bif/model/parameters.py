"""Physical parameters of the top and the friction constant, validated once; how the public API takes a top.

Dimensionless groups of the seed: lam = C/A, alpha = a/R, mu = m R^2/A, rho = sigma/R, and the
small friction constant eps.  Anything that is not a physical top is rejected here, so that no
other layer has to guess what a negative inertia ratio would mean.

The convention of every public physics function (`takes_top`):

* the friction law's name is the first argument, ``law`` (positional, or ``law=``; the old keyword ``model=``
  still works and warns DeprecationWarning);
* the top is given either as keywords ``lam, alpha, mu, rho[, eps]`` or as ``top=TopParameters(...)``; the
  defaults of the keywords are TopParameters' (the seed's top, `tippe_bif.defaults.SEED_TOP`) and are
  written nowhere else; a function takes from ``top`` only the parameters it has (``lambda_continuation`` has no
  lam); a keyword that disagrees with ``top`` is an error;
* the default (W, theta) window is `DEFAULT_WINDOW` (`tippe_bif.defaults`, which the figures may import).

A new public function declares the top's parameters it uses as keyword-only arguments WITHOUT defaults and is
decorated with ``@takes_top``: the decorator supplies the defaults, ``top=``, the ``law``/``model`` names and the
signature shown by ``help()``.  A top parameter declared with the default None is the function's own option, not
taken from ``top`` nor defaulted (``averaged_rates(..., eps=None)``: rates per unit eps unless eps is given).
"""

from __future__ import annotations

import functools
import inspect
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any, TypeVar

from tippe_bif.defaults import SEED_TOP
from tippe_bif.errors import KeyedError


class ParameterError(KeyedError, ValueError):
    """A parameter is outside the physically admissible range (the message names it and the range).

    ``key``: the parameter's name as a user writes it ("lam", "alpha", ...; for a top in SI units the quantity:
    "radius", "mass", "A", "friction_coefficient", ...), None where no single parameter is to blame."""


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
        raise ParameterError(f"{name} must be a number in {describe_range(name)} ({meaning}); got {value!r}", name)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a number in {describe_range(name)} ({meaning}); got {value!r}", name
        ) from None
    ok = x == x and (x >= lo if lo_in else x > lo) and (x <= hi if hi_in else x < hi)
    if not ok:
        raise ParameterError(
            f"{name} = {value!r} is outside the allowed range {describe_range(name)} ({meaning})", name
        )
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
    alpha: float = SEED_TOP["alpha"]
    mu: float = SEED_TOP["mu"]
    rho: float = SEED_TOP["rho"]
    eps: float = SEED_TOP["eps"]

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


from tippe_bif.defaults import DEFAULT_WINDOW as DEFAULT_WINDOW  # noqa: E402 - re-exported: the default window

# name -> default of TopParameters (lam has none): the seed's top, `tippe_bif.defaults.SEED_TOP` itself
TOP_DEFAULTS: dict[str, float] = SEED_TOP

_LAW_NAMES = ("law", "model")
R = TypeVar("R")


def law_argument(qualname: str, law: Any, model: Any, stacklevel: int = 3) -> Any:
    """The friction law given as ``law`` or as the deprecated keyword ``model`` (DeprecationWarning); TypeError
    when both are given.  Used by `takes_top` and by the functions it cannot wrap (`simulate`)."""
    if model is None:
        return law
    warnings.warn(f"{qualname}(model=...) is deprecated: the friction law is `law`", DeprecationWarning, stacklevel)
    if law is not None:
        raise TypeError(f"{qualname}() got the friction law twice (give it once, as `law`)")
    return model


def takes_top(fn: Callable[..., R]) -> Callable[..., R]:
    """Decorator of a public physics function: ``top=TopParameters(...)`` or the keywords, one set of defaults,
    ``law`` with ``model`` as a deprecated alias (see the module docstring)."""
    sig = inspect.signature(fn)
    params = list(sig.parameters.values())
    names = [n for n in PARAMETER_ORDER if n in sig.parameters and sig.parameters[n].default is not None]
    for n in names:
        if sig.parameters[n].kind is not inspect.Parameter.KEYWORD_ONLY:
            raise TypeError(f"{fn.__qualname__}: the top's parameter {n} must be keyword-only")
        if sig.parameters[n].default is not inspect.Parameter.empty:
            raise TypeError(f"{fn.__qualname__}: {n} must have no default of its own (it is TOP_DEFAULTS')")
    law_first = bool(params) and params[0].name in _LAW_NAMES
    qualname = fn.__qualname__

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> R:
        if law_first and ("law" in kwargs or "model" in kwargs):
            named = law_argument(qualname, kwargs.pop("law", None), kwargs.pop("model", None))
            if args:
                raise TypeError(f"{qualname}() got the friction law twice (give it once, as `law`)")
            args = (named,)
        top = kwargs.pop("top", None)
        if top is not None:
            if not isinstance(top, TopParameters):
                hint = " (a PhysicalTop: pass top.parameters(law))" if hasattr(top, "parameters") else ""
                raise ParameterError(f"top must be a TopParameters; got {type(top).__name__}{hint}", "top")
            for n in names:
                value = getattr(top, n)
                if n in kwargs and kwargs[n] != value:
                    raise ParameterError(
                        f"{n} = {kwargs[n]!r} conflicts with top.{n} = {value!r}: give the top or the keyword, not both",
                        n,
                    )
                kwargs[n] = value
        else:
            for n in names:
                if n not in kwargs and n in TOP_DEFAULTS:
                    kwargs[n] = TOP_DEFAULTS[n]
        return fn(*args, **kwargs)

    shown = []
    for i, prm in enumerate(params):
        if i == 0 and law_first:
            prm = prm.replace(name="law")
        elif prm.name in names and prm.name in TOP_DEFAULTS:
            prm = prm.replace(default=TOP_DEFAULTS[prm.name])
        shown.append(prm)
    top_param = inspect.Parameter(
        "top", inspect.Parameter.KEYWORD_ONLY, default=None, annotation="TopParameters | None"
    )
    at = next((i for i, prm in enumerate(shown) if prm.kind is inspect.Parameter.VAR_KEYWORD), len(shown))
    shown.insert(at, top_param)
    wrapper.__signature__ = sig.replace(parameters=shown)  # type: ignore[attr-defined]
    wrapper.takes_top = tuple(names)  # type: ignore[attr-defined]
    return wrapper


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
