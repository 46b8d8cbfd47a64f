"""What the Pade approximation of the Contensou law changes (compute item ``friction_models``, scope study).

Always the two Contensou laws ("contensou", the seed's Pade forms, and "contensou_exact", the Hertz-disc law),
whatever the study's model list, at every λ of the study, over the study's window.  One work unit per λ
(`friction_models_unit`, via `tippe_bif.analysis.friction_comparison`).

Tables
  ``friction_law_curves``   f, m of both laws and the Pade relative errors against the slip ratio s
  ``friction_models``       per λ: the drift-speed ratio and angle over the window (quantiles), the nutation
                            growth fractions and where the two growth rates disagree in sign, the distance
                            between the nutation boundaries, the spin decay on the no-slip curve, inversion
  ``friction_spin_decay``   dL/dτ/ε along the no-slip curve (W > 0) per nutation amplitude c, both laws
  ``friction_inversion``    whether and when a fast top started near upright turns over, both laws
Products
  ``friction_models/law_curves.npz``, ``friction_models/lam<λ>.npz`` (the maps on the grid, the no-slip curve,
  the spin decay), ``friction_models/lam<λ>_boundaries.json`` (both laws' nutation boundaries)
Figures (`tippe_bif.plots.friction_models`)
  ``friction_law_comparison``, ``friction_drift_comparison``, ``friction_boundary_shift``, ``friction_spin_decay``
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tippe_bif.execution import Unit
from tippe_bif.study.contract import FigureSpec, Product, Results, TaskOutput, needs_lambdas
from tippe_bif.study.products._common import slug_number, top_keywords
from tippe_bif.study.spec import StudySpec as Study

SPIN_DECAY_AMPLITUDES = (0.0, 0.02, 0.05)  # theta amplitudes of the nutation on the no-slip curve
SPIN_DECAY_POINTS = 25  # Theta samples of the no-slip curve
LAW_CURVE_S = (1e-2, 1e2, 401)  # log-spaced slip ratios of the law table


def friction_models_unit(lam, alpha, mu, rho, eps, window, grid, amplitude) -> dict[str, Any]:
    """Everything the comparison needs at one λ: picklable arrays and lists only."""
    from tippe_bif.analysis import friction_comparison as fc

    W_min, W_max, t_min, t_max = window
    Wg, Tg = np.meshgrid(np.linspace(W_min, W_max, grid[0]), np.linspace(t_min, t_max, grid[1]))
    maps = fc.drift_comparison(Wg, Tg, lam=lam, alpha=alpha, mu=mu, rho=rho, amplitude=amplitude)
    b = fc.boundary_shift(lam=lam, alpha=alpha, mu=mu, rho=rho, window=tuple(window), amplitude=amplitude)
    theta = np.linspace(max(t_min, 0.1), min(t_max, np.pi - 0.1), SPIN_DECAY_POINTS)
    decay = fc.spin_decay_on_no_slip_curve(
        lam, SPIN_DECAY_AMPLITUDES, alpha=alpha, mu=mu, rho=rho, theta=theta, W_max=W_max
    )
    w_ns, t_ns = fc.no_slip_curve(lam, alpha=alpha, theta=np.linspace(t_min, t_max, 400))
    keep = w_ns <= max(abs(W_min), abs(W_max))
    return {
        "maps": {k: np.asarray(v, dtype=float) for k, v in maps.items()},
        "boundaries": {
            law: [{"W": np.asarray(br.W).tolist(), "theta": np.asarray(br.theta).tolist()} for br in b[law]]
            for law in ("exact", "pade")
        },
        "exact_to_pade": np.asarray(b["exact_to_pade"]),
        "pade_to_exact": np.asarray(b["pade_to_exact"]),
        "spin_decay": decay,
        "no_slip_W": w_ns[keep],
        "no_slip_theta": t_ns[keep],
        "inversion": fc.inversion_comparison(lam, alpha=alpha, mu=mu, rho=rho, eps=eps),
    }


def _unit(study: Study, lam: float) -> Unit:
    return Unit(
        friction_models_unit,
        {
            "lam": lam,
            **top_keywords(study),
            "eps": study.top.eps,
            "window": list(study.window.as_tuple()),
            "grid": list(study.numerics.grid),
            "amplitude": study.numerics.amplitude,
        },
        label=f"friction_models lam={lam:g}",
    )


def units_friction_models(study: Study, model: None = None, lam: None = None) -> list[Unit]:
    return [_unit(study, lam_k) for lam_k in study.lambdas or []]


def _quantiles(x: np.ndarray, qs=(5, 50, 95)) -> list[float | None]:
    x = x[np.isfinite(x)]
    return [float(np.percentile(x, q)) if x.size else None for q in qs]


def _summary_row(study: Study, lam: float, r: dict) -> dict[str, Any]:
    m = r["maps"]
    ratio, angle = m["ratio"], np.abs(m["angle_deg"])
    ge, gp = m["growth_exact"], m["growth_pade"]
    both = np.isfinite(ge) & np.isfinite(gp)
    dist = np.concatenate([r["exact_to_pade"], r["pade_to_exact"]])
    dist = dist[np.isfinite(dist)]
    sd = r["spin_decay"]
    inv = {row["model"]: row for row in r["inversion"]}
    row: dict[str, Any] = {"lam": lam, **top_keywords(study), "amplitude": study.numerics.amplitude}
    q = _quantiles(ratio)
    row.update(
        {
            "grid_points": int(ratio.size),
            "inside_rim_fraction": float(np.mean(m["slip_ratio"] < 1)),
            "drift_ratio_min": float(np.nanmin(ratio)),
            "drift_ratio_p05": q[0],
            "drift_ratio_median": q[1],
            "drift_ratio_p95": q[2],
            "drift_angle_median_deg": _quantiles(angle)[1],
            "drift_angle_p95_deg": _quantiles(angle)[2],
            "drift_angle_max_deg": float(np.nanmax(angle)),
            "growth_fraction_exact": float(np.mean(ge[both] > 0)) if both.any() else None,
            "growth_fraction_pade": float(np.mean(gp[both] > 0)) if both.any() else None,
            "growth_sign_disagreement": float(np.mean(np.sign(ge[both]) != np.sign(gp[both]))) if both.any() else None,
            "boundaries_exact": len(r["boundaries"]["exact"]),
            "boundaries_pade": len(r["boundaries"]["pade"]),
            "boundary_shift_max": float(dist.max()) if dist.size else None,
            "boundary_shift_median": float(np.median(dist)) if dist.size else None,
        }
    )
    for c in SPIN_DECAY_AMPLITUDES:
        sel = sd["c"] == c
        ratio_c = sd["L_rate_pade"][sel] / sd["L_rate_exact"][sel]
        row[f"spin_decay_ratio_c{slug_number(c)}_min"] = float(np.min(ratio_c)) if sel.any() else None
        row[f"spin_decay_ratio_c{slug_number(c)}_max"] = float(np.max(ratio_c)) if sel.any() else None
    for law, key in (("contensou", "pade"), ("contensou_exact", "exact")):
        row[f"inverts_{key}"] = inv[law]["inverted"]
        row[f"time_to_invert_{key}"] = inv[law]["time_to_invert"]
    return row


def task_friction_models(study: Study, model: None, lam: None, results: Results) -> TaskOutput:
    from tippe_bif.analysis.friction_comparison import law_comparison

    lams = list(study.lambdas or [])
    curves = law_comparison(np.geomspace(*LAW_CURVE_S[:2], int(LAW_CURVE_S[2])))
    law_rows = [{k: float(curves[k][i]) for k in curves} for i in range(len(curves["s"]))]
    products: dict[str, Any] = {"friction_models/law_curves.npz": curves}
    summary, decay_rows, inversion_rows, notes = [], [], [], []
    for lam_k in lams:
        r = results[_unit(study, lam_k)]
        slug = slug_number(lam_k)
        sd = r["spin_decay"]
        products[f"friction_models/lam{slug}.npz"] = {
            **{k: v for k, v in r["maps"].items()},
            "no_slip_W": r["no_slip_W"],
            "no_slip_theta": r["no_slip_theta"],
            **{f"spin_decay_{k}": v for k, v in sd.items()},
        }
        products[f"friction_models/lam{slug}_boundaries.json"] = {
            "lam": lam_k,
            **r["boundaries"],
            "shift_max": float(np.nanmax(np.concatenate([r["exact_to_pade"], r["pade_to_exact"]]))),
        }
        summary.append(_summary_row(study, lam_k, r))
        for i in range(len(sd["W"])):
            decay_rows.append({"lam": lam_k, **{k: float(sd[k][i]) for k in sd}})
        inversion_rows += [{**row, **top_keywords(study), "eps": study.top.eps} for row in r["inversion"]]
        if not r["boundaries"]["exact"] or not r["boundaries"]["pade"]:
            notes.append(f"friction_models, lam={lam_k:g}: a law has no nutation boundary in the window")
    window = list(study.window.as_tuple())
    lam_slugs = [slug_number(x) for x in lams]
    figures = {
        "friction_law_comparison": FigureSpec("friction_models:render_law_comparison", {}),
        "friction_drift_comparison": FigureSpec(
            "friction_models:render_drift_comparison", {"lams": lams, "slugs": lam_slugs, "window": window}
        ),
        "friction_boundary_shift": FigureSpec(
            "friction_models:render_boundary_shift", {"lams": lams, "slugs": lam_slugs, "window": window}
        ),
        "friction_spin_decay": FigureSpec("friction_models:render_spin_decay", {"lams": lams, "slugs": lam_slugs}),
    }
    tables = {
        "friction_law_curves": law_rows,
        "friction_models": summary,
        "friction_spin_decay": decay_rows,
        "friction_inversion": inversion_rows,
    }
    return TaskOutput(tables, figures, notes, products)


__all__ = ["friction_models_unit", "units_friction_models", "task_friction_models", "SPIN_DECAY_AMPLITUDES"]


FRICTION_MODELS = Product(
    "friction_models",
    "study",
    task_friction_models,
    units_friction_models,
    renderers=("friction_models",),
    needs=needs_lambdas("friction_models"),
    step_control="own",
)
