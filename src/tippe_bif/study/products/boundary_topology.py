"""Where the nutation boundaries change topology as λ varies (compute item ``boundary_topology``, scope model).

Tables ``boundary_transitions`` (one row per transition: g = ∂g/∂W = ∂g/∂Θ = 0) and ``lobe_tips`` (the lobe-tip
curves continued in λ, one row per point); a figure ``boundary_topology_<model>`` drawn from the product
``products/boundary_topology/<model>.json`` (format: `tippe_bif.plots.boundary_topology`).  One work unit per
model: `tippe_bif.boundary_topology` over lambda_range in the study's window, and the nutation boundaries at
every distinct transition λ* and at λ* ± `SIDE_STEP`, which the figure draws.
"""

from __future__ import annotations

from typing import Any

from tippe_bif.analysis.plane_curves import nutation_boundaries
from tippe_bif.analysis.transitions import boundary_topology
from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, needs_range
from tippe_bif.study.products._common import base_columns, model_title, top_keywords
from tippe_bif.study.spec import StudySpec as Study

SIDE_STEP = 0.03  # the boundaries are drawn at lam* and lam* -+ this


def topology_run(model: str, *, lam_range, alpha, mu, rho, window, grid, amplitude: str) -> dict[str, Any]:
    """WORK UNIT: transitions, tip curves and the boundaries around each transition, as JSON-like data."""
    topo = boundary_topology(
        model, lam_range=tuple(lam_range), alpha=alpha, mu=mu, rho=rho, window=tuple(window), amplitude=amplitude
    )
    transitions: list[dict[str, Any]] = [
        {
            "lam": t.lam,
            "W": t.W,
            "theta": t.theta,
            "kind": t.kind,
            "residual": t.residual,
            "growth_lam_sign": t.growth_lam_sign,
        }
        for t in topo.transitions
    ]
    tips = [
        {
            "lam": [float(v) for v in c.lam],
            "W": [float(v) for v in c.W],
            "theta": [float(v) for v in c.theta],
            "stop_reasons": list(c.stop_reasons),
            "closed": bool(c.closed),
            "transitions": [int(i) for i in c.transitions],
        }
        for c in topo.tip_curves
    ]
    boundaries = []
    for lam_star in sorted({round(t["lam"], 9) for t in transitions}):
        for lam in (lam_star - SIDE_STEP, lam_star, lam_star + SIDE_STEP):
            branches = nutation_boundaries(
                model, lam=lam, alpha=alpha, mu=mu, rho=rho, window=tuple(window), grid=tuple(grid), amplitude=amplitude
            )
            boundaries.append({"lam": lam, "curves": [b.to_doc() for b in branches]})
    failed = [{"W": float(s[0]), "theta": float(s[1]), "lam": float(s[2]), "reason": r} for s, r in topo.failed_seeds]
    return {"transitions": transitions, "tip_curves": tips, "boundaries": boundaries, "failed_seeds": failed}


def _unit(study: Study, model: str) -> Unit:
    lr = study.lambda_range
    assert lr is not None  # the schema requires lambda_range for this item
    study.top_parameters(lr.min)
    kwargs = {
        "model": model,
        "lam_range": [lr.min, lr.max],
        **top_keywords(study),
        "window": list(study.window.as_tuple()),
        "grid": list(study.numerics.grid),
        "amplitude": study.numerics.amplitude,
    }
    return Unit(topology_run, kwargs, label=f"boundary_topology ({model})")


def units_boundary_topology(study: Study, model: str, lam: None = None) -> list[Unit]:
    return [_unit(study, model)]


def task_boundary_topology(study: Study, model: str, lam: None, results: Results) -> TaskOutput:
    """Transitions of the nutation boundaries and their lobe-tip curves over lambda_range; a figure per law."""
    lr = study.lambda_range
    assert lr is not None
    out = results[_unit(study, model)]
    base = base_columns(study, model, None)
    transition_rows = [
        {
            **base,
            "transition": k,
            **{key: t[key] for key in ("lam", "W", "theta", "kind", "residual", "growth_lam_sign")},
        }
        for k, t in enumerate(out["transitions"])
    ]
    tip_rows = []
    for k, c in enumerate(out["tip_curves"]):
        reasons = c["stop_reasons"]
        n = len(c["lam"])
        for i in range(n):
            end = reasons[0] if i == 0 and len(reasons) >= 2 else (reasons[-1] if i == n - 1 and reasons else "")
            tip_rows.append(
                {
                    **base,
                    "curve": k,
                    "point": i,
                    "lam": c["lam"][i],
                    "W": c["W"][i],
                    "theta": c["theta"][i],
                    "transition": i in c["transitions"],
                    "stop_reason": end,
                }
            )
    notes = [
        f"{len(out['transitions'])} transition(s) of the nutation boundaries for lam in [{lr.min:g}, {lr.max:g}], "
        f"{len(out['tip_curves'])} lobe-tip curve(s)"
    ]
    if out["failed_seeds"]:
        notes.append(
            f"{len(out['failed_seeds'])} tip-curve seed(s) could not be continued (near the singular lines W -> 0 "
            "or omega0 -> 0; see the product's failed_seeds)"
        )
    name = f"boundary_topology/{model}"
    products = {
        f"{name}.json": {
            "model": model,
            "model_title": model_title(model),
            "lam_range": [lr.min, lr.max],
            "window": list(study.window.as_tuple()),
            "top": top_keywords(study),
            "amplitude": study.numerics.amplitude,
            **out,
        }
    }
    figures = {f"boundary_topology_{model}": FigureSpec("boundary_topology:render_topology", {"product": name})}
    return TaskOutput({"boundary_transitions": transition_rows, "lobe_tips": tip_rows}, figures, notes, products)


BOUNDARY_TOPOLOGY = Product(
    "boundary_topology",
    "model",
    task_boundary_topology,
    units_boundary_topology,
    renderers=("boundary_topology",),
    needs=needs_range("boundary_topology"),
    step_control="own",
)
