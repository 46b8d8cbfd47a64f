"""The work units that trace the curves of the (W, Θ) plane and of λ: each calls its physics function
(`tippe_bif.analysis.plane_curves`, `tippe_bif.analysis.lambda_family`) and returns the curves as stored documents
(`tippe_bif.study.products._common.traced_curves`).  Shared by the portraits, the comparison, the validation and
the stability chart (a curve shared by several products is traced once per run: same function, same inputs, same
unit key).
"""

from __future__ import annotations

from typing import Any

from tippe_bif.analysis.lambda_family import lambda_continuation
from tippe_bif.analysis.plane_curves import equilibrium_branches, nutation_boundaries, organising_curves
from tippe_bif.study.products._common import traced_curves


def equilibrium_curves(model: str, **kwargs: Any) -> list[dict[str, Any]]:
    """WORK UNIT: `tippe_bif.analysis.plane_curves.equilibrium_branches` as stored curve documents."""
    return traced_curves(equilibrium_branches, model, **kwargs)


def boundary_curves(model: str, **kwargs: Any) -> list[dict[str, Any]]:
    """WORK UNIT: `tippe_bif.analysis.plane_curves.nutation_boundaries` as stored curve documents."""
    return traced_curves(nutation_boundaries, model, **kwargs)


def organising_curve_docs(model: str, **kwargs: Any) -> list[dict[str, Any]]:
    """WORK UNIT: `tippe_bif.analysis.plane_curves.organising_curves` (no-slip curve, nullclines) as stored documents."""
    return traced_curves(organising_curves, model, **kwargs)


def lambda_curves(model: str, **kwargs: Any) -> list[dict[str, Any]]:
    """WORK UNIT: `tippe_bif.analysis.lambda_family.lambda_continuation` (the rolling family in lambda) as documents."""
    return traced_curves(lambda_continuation, model, **kwargs)


__all__ = ["boundary_curves", "equilibrium_curves", "lambda_curves", "organising_curve_docs"]
