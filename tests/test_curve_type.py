"""The one curve type (tippe_bif.curve): stored and read back unchanged, frozen, built by keyword, and its special
points sit on the curve's own points (checked on random curves and on curves the analyses trace)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tippe_bif as tb
from tippe_bif.curve import Curve, CurvePoint, curves_from_docs
from tippe_bif.display import CurveBranch
from tippe_bif.stored import json_bytes

LABELS = ("LP", "BP", "HB", "UZ", "EP")
# numbers as the curves hold them: finite, or NaN where a slow function is undefined (stored as null)
numbers = st.one_of(st.floats(allow_nan=False, allow_infinity=False, width=64), st.just(math.nan))


@st.composite
def curves(draw, cls=Curve):
    """A random curve with everything the stored document holds; its special points are points of the curve."""
    n = draw(st.integers(1, 12))
    W = np.array(draw(st.lists(numbers, min_size=n, max_size=n)))
    theta = np.array(draw(st.lists(numbers, min_size=n, max_size=n)))
    family = draw(st.booleans())
    lam = np.array(draw(st.lists(numbers, min_size=n, max_size=n))) if family else None
    points = []
    for k in draw(st.lists(st.integers(0, n - 1), max_size=4)):
        points.append(
            CurvePoint(
                label=draw(st.sampled_from(LABELS)),
                W=float(W[k]),
                theta=float(theta[k]),
                test_value=draw(numbers),
                note=draw(st.text(max_size=8)),
                lam=float(lam[k]) if lam is not None else None,
                L=draw(numbers) if family else None,
                index=k,
                stability_change=draw(st.sampled_from(("", "stable -> unstable", "unstable -> stable"))),
            )
        )
    return cls(
        kind=draw(st.sampled_from(("equilibria", "nutation boundary", "rolling family", "no-slip curve"))),
        W=W,
        theta=theta,
        stable=np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n))),
        lam=lam,
        special_points=points,
        stop_reasons=draw(st.lists(st.sampled_from(("left the window", "closed", "reached the bound")), max_size=2)),
        closed=draw(st.booleans()),
    )


def _same_number(a, b) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@settings(max_examples=150, deadline=None)
@given(curves(), st.sampled_from((Curve, CurveBranch)))
def test_a_stored_curve_reads_back_equal_and_its_points_by_index(curve, cls):
    text = json_bytes(curve.to_doc()).decode("utf-8")  # the bytes a product holds (NaN as null)
    back = cls.from_doc(json.loads(text))
    assert type(back) is cls and back == curve
    assert json_bytes(back.to_doc()).decode("utf-8") == text  # stored again: the same bytes
    coords = ("W", "theta") + (("lam",) if curve.lam is not None else ())
    for sp in back.special_points:
        k = back.point_at(sp)
        assert k is not None
        for c in coords:
            assert _same_number(getattr(sp, c), float(getattr(back, c)[k]))


def test_equality_sees_a_changed_value():
    curve = Curve(kind="equilibria", W=[1.0, np.nan], theta=[0.5, 0.6], stable=[True, False])
    assert curve == Curve(kind="equilibria", W=[1.0, np.nan], theta=[0.5, 0.6], stable=[True, False])
    assert curve != dataclasses.replace(curve, W=[1.0, 2.0])
    assert curve != dataclasses.replace(curve, stable=[True, True])
    assert curve != dataclasses.replace(curve, special_points=[CurvePoint(label="EP", W=1.0, theta=0.5, index=0)])


def test_curves_are_frozen_with_read_only_arrays_and_built_by_keyword():
    W = np.array([0.0, 1.0, 2.0])
    curve = Curve(kind="equilibria", W=W, theta=[0.1, 0.2, 0.3], stable=[True, True, False], indicators={"s": W})
    with pytest.raises(dataclasses.FrozenInstanceError):
        curve.kind = "other"  # type: ignore[misc]
    for array in (curve.W, curve.theta, curve.stable, curve.indicators["s"]):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1
    W[0] = 9.0  # the caller's array stays its own: the curve holds a copy
    assert curve.W[0] == 0.0
    with pytest.raises(TypeError):
        Curve("equilibria", W, W, W)  # type: ignore[misc]
    with pytest.raises(TypeError):
        CurvePoint("LP", 0.0, 1.0)  # type: ignore[misc]
    point = CurvePoint(label="LP", W=0.0, theta=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        point.index = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="theta: 2 values for 3 points"):
        Curve(kind="equilibria", W=W, theta=[0.1, 0.2], stable=[True, True, False])


def _check_points_on_their_curve(branches, coords):
    assert branches
    for br in branches:
        assert isinstance(br, CurveBranch) and isinstance(br, tb.Curve)
        assert not br.W.flags.writeable and not br.stable.flags.writeable
        for sp in br.special_points:
            k = br.point_at(sp)
            assert k is not None, sp
            for c in coords:
                assert getattr(sp, c) == float(getattr(br, c)[k]), (sp, c)
        stored = curves_from_docs([br.to_doc()])[0]
        assert [(sp.label, sp.index) for sp in stored.special_points] == [
            (sp.label, sp.index) for sp in br.special_points
        ]


def test_traced_special_points_are_points_of_their_curve():
    """On curves the analyses trace (LP, HB on equilibria; BP, LP on a lam-family): the index of every special
    point names the curve point with exactly its coordinates, and the stored curve keeps it."""
    eq = tb.equilibrium_branches("viscous", lam=1.1, window=(-3, 3, 0.05, math.pi - 0.05), grid=(41, 41))
    assert {"LP"} <= {sp.label for br in eq for sp in br.special_points}
    _check_points_on_their_curve(eq, ("W", "theta"))
    _check_points_on_their_curve(tb.nutation_boundaries("viscous", lam=1.1, grid=(41, 41)), ("W", "theta"))
    family = tb.lambda_continuation("viscous", L=1.5)
    assert {"BP"} <= {sp.label for br in family for sp in br.special_points}
    _check_points_on_their_curve(family, ("lam", "W", "theta"))


def test_a_family_in_lam_through_continuation_is_a_new_curve_with_vary_set():
    """continuation(vary="lam") marks the varied parameter on new curves (dataclasses.replace): the curves of
    lambda_continuation itself are unchanged."""
    kwargs = dict(L=1.5, lam_range=(0.8, 1.2))
    direct = tb.lambda_continuation("viscous", **kwargs)
    varied = tb.continuation("viscous", vary="lam", range=kwargs["lam_range"], L=kwargs["L"])
    assert len(direct) == len(varied) > 0
    for a, b in zip(direct, varied):
        assert a.vary == "" and a.values is None
        assert b.vary == "lam" and np.array_equal(b.values, b.lam) and np.array_equal(a.lam, b.lam)
        assert dataclasses.replace(b, vary="", values=None) == a


def test_the_tables_place_a_special_point_by_its_index_not_by_its_coordinates():
    """A closed curve passes twice through (1, 0.5): the LP at the second passage is labelled there, not at the
    first point with the same coordinates (what matching by float equality would do)."""
    from tippe_bif.curve_tables import curve_rows

    lp = CurvePoint(label="LP", W=1.0, theta=0.5, index=2)
    curve = Curve(kind="equilibria", W=[1.0, 2.0, 1.0], theta=[0.5, 0.7, 0.5], stable=[True] * 3, special_points=[lp])
    points, specials, _ends, _notes = curve_rows([curve], {"model": "viscous"})
    assert [r["label"] for r in points] == ["", "", "LP"]
    assert [(s["label"], s["point"]) for s in specials] == [("LP", 2)]
    off = dataclasses.replace(curve, special_points=[dataclasses.replace(lp, index=-1)])
    assert curve_rows([off], {"model": "viscous"})[1][0]["point"] is None  # no index: on no row


def test_the_curve_type_and_the_display_import_nothing_above_them():
    """curve and curve_tables sit below the figures (numpy and the stored format only); display, used by the
    analyses for their results' notebook display, reaches only down (curve, curve_tables, plots)."""
    import ast
    from pathlib import Path

    src = Path(tb.__file__).parent
    allowed = {
        "curve.py": ("tippe_bif.stored",),
        "curve_tables.py": (),
        "display.py": ("tippe_bif.curve", "tippe_bif.curve_tables", "tippe_bif.plots"),
    }
    for name, ok in allowed.items():
        tree = ast.parse((src / name).read_text(encoding="utf-8"))
        imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        ours = sorted(m for m in imported if m.startswith("tippe_bif"))
        assert all(m.startswith(ok) for m in ours) if ok else not ours, (name, ours)
