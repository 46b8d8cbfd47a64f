"""Helpers shared by the product modules: the top's keywords, the curve units, the curve tables (rows:
`tippe_bif.curve_tables`).

Private to `tippe_bif.study.products`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from tippe_bif.curve import curve_docs
from tippe_bif.execution import Unit
from tippe_bif.study.spec import StudySpec as Study


def top_keywords(study: Study) -> dict[str, float]:
    return {"alpha": study.top.alpha, "mu": study.top.mu, "rho": study.top.rho}


def time_unit_s(study: Study) -> float | None:
    """The time unit T = sqrt(A/(m g a)) in seconds of a physical top (None for a dimensionless one)."""
    physical = study.top.physical_top()
    return None if physical is None else physical.time_unit


def has_pivot_torque(model: str) -> bool:
    from tippe_bif.model.friction import get_friction_law

    return get_friction_law(model).has_pivot_torque


def model_title(model: str) -> str:
    from tippe_bif.model.friction import get_friction_law

    return get_friction_law(model).title


def slug_number(x: float) -> str:
    return f"{x:g}"


# ------------------------------------------------------------------------------------------ work units
def traced_curves(trace: Callable[..., Any], model: str, **kwargs: Any) -> list[dict[str, Any]]:
    """The curves traced by the physics function `trace`, as stored curve documents (the curve work units' body)."""
    for name in ("window", "grid", "lam_range"):
        if name in kwargs and kwargs[name] is not None:
            kwargs[name] = tuple(kwargs[name])
    return curve_docs(trace(model, **kwargs))


def curve_unit(
    work: Callable[..., list[dict[str, Any]]],
    name: str,
    study: Study,
    model: str,
    lam: float,
    *,
    amplitude: bool = True,
) -> Unit:
    """The unit `work` (a curve work unit of `tippe_bif.study.products.curve_units`) at (model, λ); name: its
    label (the physics function it calls)."""
    kwargs = plane_inputs(study, model, lam, amplitude=amplitude)
    return Unit(work, with_continuation(kwargs, study), label=f"{name} ({model}, lam={lam:g})")


def plane_inputs(study: Study, model: str, lam: float, *, amplitude: bool = True) -> dict[str, Any]:
    """The inputs of a unit over the study's (W, Θ) window at (model, λ): the law, the top, the window, the grid
    and (if `amplitude`) the amplitude measure; the whole parameter set is validated first (ParameterError ->
    exit 2 before anything runs)."""
    study.top_parameters(lam)
    kwargs: dict[str, Any] = {
        "model": model,
        "lam": lam,
        **top_keywords(study),
        "window": list(study.window.as_tuple()),
        "grid": list(study.numerics.grid),
    }
    if amplitude:
        kwargs["amplitude"] = study.numerics.amplitude
    return kwargs


def with_continuation(kwargs: dict[str, Any], study: Study) -> dict[str, Any]:
    """kwargs with the study's continuation step control added, only when set, so that default runs keep their
    unit keys."""
    control = study.numerics.step_control()
    if control:
        kwargs["continuation"] = control
    return kwargs


def base_columns(study: Study, model: str, lam: float | None, **extra) -> dict[str, Any]:
    out: dict[str, Any] = {"model": model}
    if lam is not None:
        out["lam"] = lam
    out.update(extra)
    out.update(top_keywords(study))
    out["eps"] = study.top.eps_for(model)
    out["amplitude"] = study.numerics.amplitude
    return out


def curve_tables(prefix: str, rows) -> dict[str, list]:
    """The three tables of a curve product: points, special points, one row per branch (ends, stop reasons)."""
    points, specials, ends, _ = rows
    return {prefix: points, f"{prefix}_special_points": specials, f"{prefix}_branches": ends}


__all__ = [
    "base_columns",
    "curve_tables",
    "curve_unit",
    "plane_inputs",
    "has_pivot_torque",
    "model_title",
    "slug_number",
    "top_keywords",
    "traced_curves",
]
