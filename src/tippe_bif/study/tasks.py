"""The real tasks of a study: each `compute` item wired to the physics API and to `tippe_bif.plots`.

=====================  =========  ==================================================================
item                   scope      computes (tables; figures)
=====================  =========  ==================================================================
phase_portraits        model, λ   equilibria (viscous, dry) or organising curves (Contensou: no-slip
                                  curve, nullclines) and the nutation boundaries
                                  (phase_portraits, phase_portraits_special_points,
                                  phase_portraits_branches; figures/phase_portrait_<model>_lam<λ>)
equilibria             model, λ   equilibrium branches (equilibria, equilibria_special_points,
                                  equilibria_branches; no figure)
nutation_boundaries    model, λ   nutation boundaries (nutation_boundaries, ..._special_points,
                                  ..._branches; no figure)
comparison             study      all models at every λ (comparison: share of the window where the
                                  nutation grows; figures/comparison_grid, comparison_lam<λ>)
lambda_continuation    model      the rolling family at each Jellett constant L continued in λ
                                  (lambda_continuation, ..._special_points, ..._branches;
                                  figures/bifurcation_<model>_L<L>)
stability_chart        model      the (λ, L) loci and codimension-2 points (stability_chart,
                                  stability_chart_points) and the vertical thresholds on the λ grid
                                  (vertical_thresholds); figures/stability_chart_<model>
validation             model, λ   tippe_bif.analysis.validation.validate_averaging (validation)
=====================  =========  ==================================================================

The curves of one (model, λ) are computed once per run and shared by every task that needs them
(phase portraits, equilibria, nutation boundaries, comparison): `clear_cache` is called by the
runner at the start and end of a run.

Every point row is tidy and self-describing (model, lam, the top, the amplitude measure, the kind of
curve, branch and point index, W, theta, stable, label).  `stable` means, per kind of curve:
equilibria and the λ-family -- the equilibrium is stable (transverse index and nutation); nutation
boundary -- the slow flow there carries the state into the region where the nutation decays;
no-slip curve -- the flow crosses it towards decreasing slip; nullclines -- empty (no meaning).
`label` is the AUTO label (EP, LP, BP, HB, UZ) of a special point, which the continuation inserts
into its branch, and empty elsewhere.  Non-finite points are dropped and counted in a note.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from tippe_bif.study.runner import PhysicsUnavailable, TaskOutput, TaskSpec, resolve_requirement
from tippe_bif.study.schema import Study

# ------------------------------------------------------------------------------------------ per-run cache
_CACHE: dict[tuple, Any] = {}


def clear_cache() -> None:
    _CACHE.clear()


def _cached(key: tuple, compute: Callable[[], Any]) -> Any:
    if key not in _CACHE:
        _CACHE[key] = compute()
    return _CACHE[key]


def _study_key(study: Study) -> str:
    import json

    return json.dumps(study.normalised(), sort_keys=True)


# ------------------------------------------------------------------------------------------ physics calls
def _fn(req: str) -> Callable:
    return resolve_requirement(req)


def _has_pivot_torque(model: str) -> bool:
    from tippe_bif.model.friction import get_friction_law

    return get_friction_law(model).has_pivot_torque


def _top(study: Study) -> dict[str, float]:
    return {"alpha": study.top.alpha, "mu": study.top.mu, "rho": study.top.rho}


def _curve_kwargs(study: Study, lam: float) -> dict[str, Any]:
    study.top_parameters(lam)  # validates the whole parameter set (ParameterError -> exit 2)
    return {"lam": lam, **_top(study), "window": study.window.as_tuple(), "grid": tuple(study.numerics.grid)}


def equilibria_of(study: Study, model: str, lam: float) -> list:
    """Equilibrium branches of (model, λ), computed once per run ([] for laws with pivot torque)."""

    def compute():
        if _has_pivot_torque(model):
            return []
        return _fn("equilibrium_branches")(model, **_curve_kwargs(study, lam), amplitude=study.numerics.amplitude)

    return _cached(("equilibria", _study_key(study), model, lam), compute)


def boundaries_of(study: Study, model: str, lam: float) -> list:
    return _cached(
        ("boundaries", _study_key(study), model, lam),
        lambda: _fn("nutation_boundaries")(model, **_curve_kwargs(study, lam), amplitude=study.numerics.amplitude),
    )


def organising_of(study: Study, model: str, lam: float) -> list:
    """No-slip curve and nullclines; only for laws without equilibria (Contensou), [] otherwise."""

    def compute():
        if not _has_pivot_torque(model):
            return []
        return _fn("organising_curves")(model, **_curve_kwargs(study, lam))

    return _cached(("organising", _study_key(study), model, lam), compute)


# ------------------------------------------------------------------------------------------ tidy rows
_KIND_SLUG = {
    "equilibria": "equilibrium",
    "nutation boundary": "nutation_boundary",
    "no-slip curve": "no_slip",
    "nullcline dW=0": "nullcline_dW",
    "nullcline dTheta=0": "nullcline_dTheta",
    "rolling family": "rolling_family",
}
_LABEL_PRIORITY = {"BP": 0, "LP": 1, "HB": 2, "UZ": 3, "EP": 9}
_NO_STABILITY = ("nullcline dW=0", "nullcline dTheta=0")


def _finite(x) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _f(x) -> float | None:
    return float(x) if _finite(x) else None


def curve_rows(
    branches: Sequence, base: Mapping[str, Any], coords: Sequence[str] = ("W", "theta"), counters: dict | None = None
):
    """(points, specials, ends, notes) of a list of CurveBranch objects.

    base: leading columns of every row.  coords: the per-point arrays written (the special points'
    attributes of the same names).  counters: branch numbering per kind, shared between calls so that
    (kind, branch) stays unique within one (model, λ).
    """
    import numpy as np

    counters = {} if counters is None else counters
    points, specials, ends, notes = [], [], [], []
    dropped_pts = dropped_sp = 0
    for br in branches:
        kind = _KIND_SLUG.get(br.kind, br.kind.replace(" ", "_"))
        b = counters.get(kind, 0)
        counters[kind] = b + 1
        arrays = {c: np.asarray(getattr(br, c), dtype=float) for c in coords}
        n = len(br)
        stable = np.asarray(br.stable, dtype=bool)
        ok = np.ones(n, dtype=bool)
        for a in arrays.values():
            ok &= np.isfinite(a)
        dropped_pts += int((~ok).sum())
        # the continuation inserts its special points into the branch: find them by exact coordinates
        at: dict[int, list[str]] = {}
        sp_rows = []
        for sp in br.special_points:
            vals = {c: getattr(sp, c, None) for c in coords}
            if not all(_finite(v) for v in vals.values()):
                dropped_sp += 1
                continue
            hit = np.ones(n, dtype=bool)
            for c, v in vals.items():
                hit &= arrays[c] == float(v)
            idx = np.flatnonzero(hit & ok)
            k = int(idx[0]) if idx.size else None
            if k is not None:
                at.setdefault(k, []).append(sp.label)
            sp_rows.append(
                {
                    **base,
                    "kind": kind,
                    "branch": b,
                    "point": k,
                    "label": str(sp.label),
                    **{c: float(v) for c, v in vals.items()},
                    "test_value": _f(sp.test_value),
                    "note": str(sp.note or ""),
                }
            )
        specials += sp_rows
        for k in np.flatnonzero(ok):
            k = int(k)
            labels = sorted(set(at.get(k, ())), key=lambda lb: (_LABEL_PRIORITY.get(lb, 5), lb))
            points.append(
                {
                    **base,
                    "kind": kind,
                    "branch": b,
                    "point": k,
                    **{c: float(arrays[c][k]) for c in coords},
                    "stable": None if br.kind in _NO_STABILITY else bool(stable[k]),
                    "label": labels[0] if labels else "",
                }
            )
        reasons = list(br.stop_reasons or [])
        first, last = np.flatnonzero(ok)[[0, -1]] if ok.any() else (None, None)
        end = {**base, "kind": kind, "branch": b, "points": int(ok.sum()), "closed": bool(br.closed)}
        for side, k, reason in (
            ("start", first, reasons[0] if len(reasons) >= 2 else ""),
            ("end", last, reasons[-1] if reasons else ""),
        ):
            for c in coords:
                end[f"{side}_{c}"] = float(arrays[c][k]) if k is not None else None
            end[f"{side}_stop_reason"] = reason
        ends.append(end)
    if dropped_pts:
        notes.append(f"{dropped_pts} non-finite curve point(s) dropped")
    if dropped_sp:
        notes.append(f"{dropped_sp} special point(s) with non-finite coordinates dropped")
    return points, specials, ends, notes


def _base(study: Study, model: str, lam: float | None, **extra) -> dict[str, Any]:
    out: dict[str, Any] = {"model": model}
    if lam is not None:
        out["lam"] = lam
    out.update(extra)
    out.update(_top(study))
    out["eps"] = study.top.eps
    out["amplitude"] = study.numerics.amplitude
    return out


def _tables(prefix: str, rows) -> dict[str, list]:
    points, specials, ends, _ = rows
    return {prefix: points, f"{prefix}_special_points": specials, f"{prefix}_branches": ends}


def _slug_number(x: float) -> str:
    return f"{x:g}"


# ------------------------------------------------------------------------------------------ tasks
def task_phase_portraits(study: Study, model: str, lam: float) -> TaskOutput:
    """Equilibria or organising curves, nutation boundaries and special points at one (model, λ); a figure."""
    eq = equilibria_of(study, model, lam)
    nb = boundaries_of(study, model, lam)
    oc = organising_of(study, model, lam)
    counters: dict = {}
    base = _base(study, model, lam)
    parts = [curve_rows(branches, base, counters=counters) for branches in (eq, oc, nb)]
    rows = tuple(sum((p[i] for p in parts), []) for i in range(4))
    notes = rows[3]
    if _has_pivot_torque(model):
        notes = notes + [
            f"{model} friction has no equilibria in the (W, theta) plane: its no-slip curve and "
            "nullclines are drawn instead"
        ]

    def make():
        from tippe_bif.plots import phase_portrait

        return phase_portrait(
            None,
            model,
            lam=lam,
            **_top(study),
            window=study.window.as_tuple(),
            equilibria=eq,
            boundaries=nb,
            curves=oc,
            grid=tuple(study.numerics.grid),
            amplitude=study.numerics.amplitude,
        )

    return TaskOutput(_tables("phase_portraits", rows), {f"phase_portrait_{model}_lam{_slug_number(lam)}": make}, notes)


def task_equilibria(study: Study, model: str, lam: float) -> TaskOutput:
    """The equilibrium branches at one (model, λ), no figure."""
    rows = curve_rows(equilibria_of(study, model, lam), _base(study, model, lam))
    notes = list(rows[3])
    if _has_pivot_torque(model):
        notes.append(f"{model} friction has no equilibria in the (W, theta) plane (no rows)")
    return TaskOutput(_tables("equilibria", rows), {}, notes)


def task_nutation_boundaries(study: Study, model: str, lam: float) -> TaskOutput:
    """The nutation boundaries at one (model, λ), no figure."""
    rows = curve_rows(boundaries_of(study, model, lam), _base(study, model, lam))
    return TaskOutput(_tables("nutation_boundaries", rows), {}, list(rows[3]))


def task_comparison(study: Study, model: None = None, lam: None = None) -> TaskOutput:
    """All models at every λ: the comparison grid, an overlay per λ, and where the nutation grows."""
    import numpy as np

    averaged_rates = _fn("averaged_rates")
    lams, models = list(study.lambdas or []), list(study.models)
    w = study.window
    nW, nT = study.numerics.grid
    WW, TT = np.meshgrid(np.linspace(w.W_min, w.W_max, nW), np.linspace(w.theta_min, w.theta_max, nT))
    rows, notes = [], []
    for lam in lams:
        for m in models:
            c = np.asarray(averaged_rates(m, WW, TT, lam=lam, **_top(study), amplitude=study.numerics.amplitude)["c"])
            defined = np.isfinite(c)
            eq = equilibria_of(study, m, lam)
            n_eq = sum(len(b) for b in eq)
            n_st = sum(int(np.sum(b.stable)) for b in eq)
            rows.append(
                {
                    "model": m,
                    "lam": lam,
                    **_top(study),
                    "eps": study.top.eps,
                    "amplitude": study.numerics.amplitude,
                    "grid_points": int(c.size),
                    "undefined_fraction": float(1 - defined.mean()),
                    "growth_fraction": float((c[defined] > 0).mean()) if defined.any() else None,
                    "equilibrium_branches": len(eq),
                    "equilibrium_points": n_eq,
                    "stable_equilibrium_points": n_st,
                    "special_points": " ".join(
                        sorted(sp.label for b in eq for sp in b.special_points if sp.label != "EP")
                    ),
                    "nutation_boundaries": len(boundaries_of(study, m, lam)),
                }
            )
            if not defined.any():
                notes.append(f"{m}, lam={lam:g}: the nutation rate is undefined on the whole grid")

    def overlay(lam):
        def make():
            from tippe_bif.plots import overlay_models

            data = {
                m: {"equilibria": equilibria_of(study, m, lam), "boundaries": boundaries_of(study, m, lam)}
                for m in models
            }
            return overlay_models(lam, data, **_top(study), window=w.as_tuple())

        return make

    def grid():
        from tippe_bif.plots import comparison_grid

        cells = {
            (m, lam): dict(
                **_top(study),
                window=w.as_tuple(),
                equilibria=equilibria_of(study, m, lam),
                boundaries=boundaries_of(study, m, lam),
                curves=organising_of(study, m, lam),
                grid=tuple(study.numerics.grid),
                amplitude=study.numerics.amplitude,
            )
            for m in models
            for lam in lams
        }
        return comparison_grid(cells, models, lams)

    figures = {"comparison_grid": grid}
    figures.update({f"comparison_lam{_slug_number(lam)}": overlay(lam) for lam in lams})
    return TaskOutput({"comparison": rows}, figures, notes)


def task_lambda_continuation(study: Study, model: str, lam: None = None) -> TaskOutput:
    """The rolling family at each Jellett constant L, continued in λ over lambda_range; a diagram per L."""
    lr = study.lambda_range
    empty = {"lambda_continuation": [], "lambda_continuation_special_points": [], "lambda_continuation_branches": []}
    if _has_pivot_torque(model):
        return TaskOutput(
            empty,
            {},
            [f"{model} friction has no rolling equilibria and no Jellett integral: no lambda-continuation at fixed L"],
        )
    fn = _fn("lambda_continuation")
    tables = {k: list(v) for k, v in empty.items()}
    figures, notes = {}, [UNUSED_NUMERICS]
    for L in study.lambda_continuation.jellett_L:
        branches = fn(model, L=L, lam_range=(lr.min, lr.max), **_top(study), amplitude=study.numerics.amplitude)
        rows = curve_rows(branches, _base(study, model, None, L=L), coords=("lam", "W", "theta"))
        for name, part in zip(empty, rows[:3]):
            tables[name] += part
        notes += [f"L={L:g}: {n}" for n in rows[3]]
        if not branches:
            notes.append(
                f"L={L:g}: no rolling precession with this Jellett constant for lam in [{lr.min:g}, {lr.max:g}]"
            )

        def make(branches=branches, L=L):
            from tippe_bif.plots import bifurcation_diagram

            return bifurcation_diagram({model: branches}, L=L, lam_range=(lr.min, lr.max), **_top(study))

        figures[f"bifurcation_{model}_L{_slug_number(L)}"] = make
    return TaskOutput(tables, figures, notes)


UNUSED_NUMERICS = (
    "numerics.ds, ds_min, ds_max and max_points are not used: the physics API's continuation "
    "settings are fixed (tippe_bif.analysis.curves.LAMBDA_CONTINUATION_SETTINGS)"
)

_LOCUS_LABELS = {
    "BP0": "BP Θ = 0 (meets upright spinning)",
    "BPpi": "BP Θ = π (meets inverted spinning)",
    "LP": "LP (fold)",
    "HB": "HB (nutation stability changes)",
}


def _jellett_of_vertical(state: str, lam: float, alpha: float, n: float | None) -> float | None:
    """Jellett's L of vertical spinning at spin n: lam n (1 - alpha) upright, lam n (1 + alpha) inverted."""
    if n is None or not _finite(n):
        return None
    return lam * n * ((1 - alpha) if state == "upright" else (1 + alpha))


def task_stability_chart(study: Study, model: str, lam: None = None) -> TaskOutput:
    """The (λ, L) chart of the rolling family's special points, and the vertical thresholds on the λ grid."""
    import numpy as np

    lr = study.lambda_range
    alpha = study.top.alpha
    thresholds_fn = _fn("vertical_thresholds")
    thr_rows, notes, failed = [], [], []
    for lam_k in study.range_lambdas():
        study.top_parameters(lam_k)
        row = {"model": model, "lam": lam_k, **_top(study), "eps": study.top.eps}
        remark = []
        try:
            th = thresholds_fn(model, lam=lam_k, **_top(study), eps=study.top.eps)
        except (ValueError, RuntimeError, ArithmeticError) as exc:  # local failure: recorded, not fatal
            th = {}
            remark.append(f"vertical_thresholds failed: {type(exc).__name__}: {exc}")
            failed.append(f"{lam_k:g}")
        for state in ("upright", "inverted"):
            v = th.get(state)
            if v is not None and not _finite(v):
                remark.append(f"{state}: no change of stability in the scanned spin range")
                v = None
            row[state] = _f(v)
            row[f"L_{state}"] = _jellett_of_vertical(state, lam_k, alpha, v)
        row["note"] = "; ".join(remark)
        thr_rows.append(row)
    n_bad = sum(1 for r in thr_rows if "scanned spin range" in r["note"])
    if n_bad:
        notes.append(f"vertical thresholds: {n_bad} lambda(s) without a change of stability in the scanned spins")
    if failed:
        notes.append(
            f"vertical thresholds failed at lam = {', '.join(failed)} (empty cells; see the note column "
            "of vertical_thresholds.csv)"
        )

    loci, points = [], []
    if _has_pivot_torque(model):
        notes.append(
            f"{model} friction has no rolling equilibria and no Jellett integral: the chart shows the "
            "vertical thresholds only (as the Jellett value of the vertical state at the threshold spin)"
        )
    else:
        loci, points = _fn("stability_chart")(
            model, lam_range=(lr.min, lr.max), **_top(study), amplitude=study.numerics.amplitude
        )
    chart_rows, point_rows, dropped = [], [], 0
    for i, lc in enumerate(loci):
        arrs = [np.asarray(getattr(lc, a), dtype=float) for a in ("lam", "L", "W", "theta")]
        ok = np.all([np.isfinite(a) for a in arrs], axis=0)
        dropped += int((~ok).sum())
        reasons = list(lc.stop_reasons or [])
        for k in np.flatnonzero(ok):
            chart_rows.append(
                {
                    "model": model,
                    "locus": lc.label,
                    "locus_id": i,
                    "note": lc.note,
                    "point": int(k),
                    **_top(study),
                    "amplitude": study.numerics.amplitude,
                    "lam": float(arrs[0][k]),
                    "L": float(arrs[1][k]),
                    "W": float(arrs[2][k]),
                    "theta": float(arrs[3][k]),
                    "stop_reason": (
                        reasons[0]
                        if k == 0 and len(reasons) >= 2
                        else reasons[-1]
                        if k == len(ok) - 1 and reasons
                        else ""
                    ),
                }
            )
    for p in points:
        if not all(_finite(getattr(p, a)) for a in ("lam", "L", "W", "theta")):
            dropped += 1
            continue
        point_rows.append(
            {
                "model": model,
                "label": p.label,
                **_top(study),
                "lam": float(p.lam),
                "L": float(p.L),
                "W": float(p.W),
                "theta": float(p.theta),
                "note": p.note,
            }
        )
    if dropped:
        notes.append(f"{dropped} non-finite locus point(s) dropped")

    def make():
        from tippe_bif.plots import stability_chart as draw_chart

        shown = [
            dict(label=_LOCUS_LABELS.get(lc.label, lc.label), lam=np.asarray(lc.lam, float), L=np.asarray(lc.L, float))
            for lc in loci
            if np.nanmax(np.asarray(lc.L, float)) > 0
        ]
        thr = {
            s: (
                np.array([r["lam"] for r in thr_rows if r[f"L_{s}"] is not None]),
                np.array([r[f"L_{s}"] for r in thr_rows if r[f"L_{s}"] is not None]),
            )
            for s in ("upright", "inverted")
        }
        if _has_pivot_torque(model):
            shown = [dict(label=f"{s} threshold (full equations)", lam=x, L=y) for s, (x, y) in thr.items() if len(x)]
            markers = None
        else:
            markers = thr
        pts = [dict(label=r["label"], lam=r["lam"], L=r["L"]) for r in point_rows if r["L"] > 0]
        L_top = _chart_L_top(shown, markers)
        t = study.top
        return draw_chart(
            shown,
            points=pts,
            regions=chart_regions(thr_rows, (lr.min, lr.max), (0.0, L_top)),
            lam_range=(lr.min, lr.max),
            L_range=(0.0, L_top),
            **_top(study),
            title=f"{_title(model)} friction: "
            + ("vertical states, L = λn(1 ∓ α)\n" if _has_pivot_torque(model) else "stability chart, W > 0\n")
            + f"(α = {t.alpha:g}, μ = {t.mu:g}, ρ = {t.rho:g})",
            thresholds=markers,
        )

    # how the nutation boundaries move with lam: the curves at a few lam across the range
    family_lams = [float(v) for v in np.linspace(lr.min, lr.max, 7)]
    family = [(lm, boundaries_of(study, model, lm)) for lm in family_lams]
    family_rows = []
    for lm, branches in family:
        for b_id, br in enumerate(branches):
            for k, (W, th) in enumerate(zip(br.W, br.theta)):
                if _finite(W) and _finite(th):
                    family_rows.append(
                        {
                            "model": model,
                            "lam": lm,
                            **_top(study),
                            "amplitude": study.numerics.amplitude,
                            "branch": b_id,
                            "point": k,
                            "W": float(W),
                            "theta": float(th),
                        }
                    )

    def make_family():
        from tippe_bif.plots import boundary_family

        return boundary_family(family, model=model, window=study.window.as_tuple(), **_top(study))

    tables = {"vertical_thresholds": thr_rows, "nutation_family": family_rows}
    if not _has_pivot_torque(model):
        tables.update({"stability_chart": chart_rows, "stability_chart_points": point_rows})
    return TaskOutput(
        tables, {f"stability_chart_{model}": make, f"nutation_boundaries_vs_lam_{model}": make_family}, notes
    )


REGION_TEXT = {
    (False, False): "upright stable",
    (True, False): "neither vertical\nstate stable",
    (True, True): "upright unstable,\ninverted stable",
    (False, True): "both vertical\nstates stable",
}


def chart_regions(thr_rows: Sequence[Mapping], lam_range, L_range, n_L: int = 80) -> list[dict]:
    """Labels of the regions of the (λ, L) plane cut out by the vertical thresholds (as Jellett values).

    Upright spinning with Jellett constant L is unstable above L_upright(λ), inverted spinning stable above
    L_inverted(λ) (no threshold: upright always stable, inverted never).  Each region that occupies the
    view gets its label at the sampled point farthest from the other regions.
    """
    import numpy as np

    rows = [r for r in thr_rows if "failed" not in (r.get("note") or "")]
    if not rows:
        return []
    lam = np.array([r["lam"] for r in rows], float)
    Lu = np.array([np.nan if r["L_upright"] is None else r["L_upright"] for r in rows], float)
    Li = np.array([np.nan if r["L_inverted"] is None else r["L_inverted"] for r in rows], float)
    Ls = np.linspace(L_range[0], L_range[1], n_L)[1:-1]
    LL, KK = np.meshgrid(Ls, np.arange(len(lam)))
    up_unstable = np.isfinite(Lu[KK]) & (LL > Lu[KK])
    inv_stable = np.isfinite(Li[KK]) & (LL > Li[KK])
    x = (lam[KK] - lam_range[0]) / (lam_range[1] - lam_range[0])
    y = (LL - L_range[0]) / (L_range[1] - L_range[0])
    out = []
    for key, text in REGION_TEXT.items():
        mine = (up_unstable == key[0]) & (inv_stable == key[1])
        if mine.sum() < 20:
            continue
        others = ~mine
        px, py, ox, oy = x[mine], y[mine], x[others], y[others]
        # distance to the other regions and to the frame (a label must not sit on the axes)
        d = np.minimum.reduce([px, 1 - px, py, 1 - py]) * 1.5
        if ox.size:
            d = np.minimum(
                d, np.sqrt(np.min((px[:, None] - ox[None, :]) ** 2 + (py[:, None] - oy[None, :]) ** 2, axis=1))
            )
        k = int(np.argmax(d))
        out.append({"text": text, "lam": float(lam[KK[mine][k]]), "L": float(LL[mine][k])})
    return out


def _chart_L_top(loci: Iterable[Mapping], markers) -> float:
    """Upper L of the chart: the loci run off to L ~ W_max near the ends of the inversion window, so show
    the part where they are close together (twice the largest L of the fold/HB loci and of the BP loci at the
    ends of the λ range, at least 6)."""
    import numpy as np

    top = 3.0
    for lc in loci:
        L = np.asarray(lc["L"], float)
        L = L[np.isfinite(L)]
        if L.size:
            top = max(top, float(np.min(L)) * 2.0)
    return max(6.0, math.ceil(top))


def _title(model: str) -> str:
    from tippe_bif.model.friction import get_friction_law

    return get_friction_law(model).title


VALIDATION = "tippe_bif.analysis.validation:validate_averaging"


def task_validation(study: Study, model: str, lam: float) -> TaskOutput:
    """Full simulations against the averaged prediction, by tippe_bif.analysis.validation.validate_averaging.

    Called as validate_averaging(model, lam=, alpha=, mu=, rho=, eps=, window=, amplitude=), each keyword only
    if its signature names it; it may return
    a list of flat rows, a mapping table -> rows, or an object with `rows` (and optionally `figures`).
    """
    import inspect

    fn = _fn(VALIDATION)
    wanted = {
        "lam": lam,
        **_top(study),
        "eps": study.top.eps,
        "window": study.window.as_tuple(),
        "amplitude": study.numerics.amplitude,
    }
    try:
        params = inspect.signature(fn).parameters
        if not any(p.kind is p.VAR_KEYWORD for p in params.values()):
            wanted = {k: v for k, v in wanted.items() if k in params}
    except (TypeError, ValueError):
        pass
    result = fn(model, **wanted)
    figures = {}
    if hasattr(result, "series") and result.series:
        figures = _validation_figures(study, model, lam, result.series)
    if hasattr(result, "rows"):
        figures.update(dict(getattr(result, "figures", {}) or {}))
        result = result.rows
    if isinstance(result, Mapping) and all(isinstance(v, (list, tuple)) for v in result.values()):
        tables = {str(k): [dict(r) for r in v] for k, v in result.items()}
    elif isinstance(result, (list, tuple)):
        tables = {"validation": [dict(r) for r in result]}
    else:
        raise TypeError(f"validate_averaging returned {type(result).__name__}; expected rows (a list of dicts)")
    return TaskOutput(tables, figures)


def _validation_figures(study: Study, model: str, lam: float, series: list) -> dict:
    """The full motions projected on (W, Theta) over the phase portrait, and Theta, c, E, L against time."""
    from tippe_bif import plots

    def overlay():
        fig = plots.phase_portrait(
            None,
            model,
            lam=lam,
            **_top(study),
            window=study.window.as_tuple(),
            equilibria=equilibria_of(study, model, lam),
            boundaries=boundaries_of(study, model, lam),
            curves=organising_of(study, model, lam),
            amplitude=study.numerics.amplitude,
        )
        ax = fig.axes[0]
        for k, s in enumerate(series):
            ok = np.isfinite(s["W_full"]) & np.isfinite(s["theta_full"])
            ax.plot(
                np.asarray(s["W_full"])[ok],
                np.asarray(s["theta_full"])[ok],
                color="#D55E00",
                lw=1.2,
                label=f"full equations (ε = {study.top.eps:g})" if k == 0 else None,
            )
            ok = np.isfinite(s["W_avg"]) & np.isfinite(s["theta_avg"])
            ax.plot(
                np.asarray(s["W_avg"])[ok],
                np.asarray(s["theta_avg"])[ok],
                color="black",
                lw=1.5,
                ls=(0, (4, 2)),
                label="averaged equations" if k == 0 else None,
            )
            ax.plot([s["W_full"][0]], [s["theta_full"][0]], "o", color="#D55E00", ms=4)
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
        return fig

    figures = {f"validation_{model}_lam{lam:g}": overlay}
    for k, s in enumerate(series):

        def ts(s=s, k=k):
            # theta itself (the nutation seen in full), against the slow quantities sampled once per period
            t_raw = np.asarray(s["t_raw"])
            slow_t = np.asarray(s["t_full"])

            def on_raw(name):
                y = np.asarray(s[name], dtype=float)
                ok = np.isfinite(y)
                if ok.sum() < 2:
                    return np.full(len(t_raw), np.nan)
                inside = (t_raw >= slow_t[ok][0]) & (t_raw <= slow_t[ok][-1])
                return np.where(inside, np.interp(t_raw, slow_t[ok], y[ok]), np.nan)

            L0 = float(np.asarray(s["L_avg"])[0])
            full = {
                "theta": np.asarray(s["theta_raw"]),
                "c": on_raw("c_full"),
                "E": on_raw("E_full"),
                "L": on_raw("L_full") - L0,
            }
            avg = {
                "theta": np.asarray(s["theta_avg"]),
                "c": np.asarray(s["c_avg"]),
                "E": np.asarray(s["E_avg"]),
                "L": np.asarray(s["L_avg"]) - L0,
            }
            return plots.time_series(
                t_raw,
                full,
                averaged=avg,
                t_averaged=s["t_avg"],
                labels={"theta": "ϑ, Θ (rad)", "L": "L − L(0)"},
                title=f"{_title(model)}, λ = {lam:g}, start {k + 1}",
            )

        figures[f"validation_{model}_lam{lam:g}_start{k + 1}"] = ts
    return figures


TASKS: dict[str, TaskSpec] = {
    "phase_portraits": TaskSpec(
        task_phase_portraits, "model_lambda", ("equilibrium_branches", "nutation_boundaries", "organising_curves")
    ),
    "equilibria": TaskSpec(task_equilibria, "model_lambda", ("equilibrium_branches",)),
    "nutation_boundaries": TaskSpec(task_nutation_boundaries, "model_lambda", ("nutation_boundaries",)),
    "lambda_continuation": TaskSpec(task_lambda_continuation, "model", ("lambda_continuation",)),
    "stability_chart": TaskSpec(task_stability_chart, "model", ("stability_chart", "vertical_thresholds")),
    "comparison": TaskSpec(task_comparison, "study", ("averaged_rates", "equilibrium_branches", "nutation_boundaries")),
    "validation": TaskSpec(task_validation, "model_lambda", (VALIDATION,)),
}

__all__ = [
    "TASKS",
    "clear_cache",
    "curve_rows",
    "equilibria_of",
    "boundaries_of",
    "organising_of",
    "PhysicsUnavailable",
]
