"""Result containers of the continuation core: branches, their per-point arrays,
special points and the fixed vocabulary of reasons why a branch ends."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np


class StopReason(StrEnum):
    """The only strings that ever appear in ``Branch.stop_reasons`` (str-valued: CSVs and JSON hold the value)."""

    LEFT_WINDOW = "left the window"
    LEFT_DOMAIN = "left the domain (F undefined)"
    SINGULAR = "singular Jacobian"
    STEP_BELOW_MIN = "step below minimum"
    CLOSED_LOOP = "closed loop"
    MAX_POINTS = "max points"
    REACHED_TARGET = "reached target"


STOP_REASONS: tuple[str, ...] = tuple(StopReason)

# Labels the core assigns itself; user test functions may not take them.
RESERVED_LABELS: tuple[str, ...] = ("LP", "BP", "EP")


@dataclass
class SpecialPoint:
    """A labelled point of a branch. ``index`` points into the branch arrays,
    so ``branch.x[sp.index]`` is ``sp.x``. For EP the test value is 0.0 (there
    is no test function) and ``note`` holds the stop reason."""

    label: str
    x: np.ndarray
    index: int
    test_value: float
    note: str = ""

    def __repr__(self) -> str:
        xs = np.array2string(np.asarray(self.x), precision=6, separator=", ")
        return f"SpecialPoint({self.label!r}, x={xs}, index={self.index}, test_value={self.test_value:.3g}, note={self.note!r})"


@dataclass
class BranchPoints:
    """Per-point arrays, all of length m along the first axis.

    x:                 (m, n+1) points, every one with |F(x)| <= the corrector tolerance
    tangent:           (m, n+1) unit tangents, oriented along increasing index
    test_values:       label -> (m,) values of every test function at every point
    newton_iterations: (m,) corrector iterations that produced the point
    step_sizes:        (m,) pseudo-arclength step that produced the point (0 at the start;
                       for inserted special points the chord length from the previous point)
    """

    x: np.ndarray
    tangent: np.ndarray
    test_values: dict[str, np.ndarray]
    newton_iterations: np.ndarray
    step_sizes: np.ndarray

    def __len__(self) -> int:
        return int(self.x.shape[0])


@dataclass
class Branch:
    """One continuation branch.

    ``stop_reasons`` has one entry per traced end: ``[reason]`` for a one-way trace,
    ``[reason at index 0, reason at index -1]`` for ``both_directions=True``, and
    ``["closed loop"]`` for a closed loop (whose last point repeats the first one).
    """

    points: BranchPoints
    special_points: list[SpecialPoint] = field(default_factory=list)
    stop_reasons: list[str] = field(default_factory=list)
    closed: bool = False

    @property
    def x(self) -> np.ndarray:
        return self.points.x

    @property
    def tangent(self) -> np.ndarray:
        return self.points.tangent

    @property
    def test_values(self) -> dict[str, np.ndarray]:
        return self.points.test_values

    @property
    def newton_iterations(self) -> np.ndarray:
        return self.points.newton_iterations

    @property
    def step_sizes(self) -> np.ndarray:
        return self.points.step_sizes

    def __len__(self) -> int:
        return len(self.points)

    def special(self, label: str) -> list[SpecialPoint]:
        """Special points carrying ``label``, in branch order."""
        return [sp for sp in self.special_points if sp.label == label]

    @property
    def labels(self) -> list[str]:
        """Labels of all special points, in branch order."""
        return [sp.label for sp in self.special_points]

    def arclength(self) -> np.ndarray:
        """Cumulative Euclidean chord length along ``x`` (original coordinates)."""
        if len(self) == 0:
            return np.zeros(0)
        seg = np.linalg.norm(np.diff(self.x, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])

    def summary(self) -> str:
        sps = ", ".join(f"{sp.label}@{sp.index}" for sp in self.special_points)
        kind = "closed" if self.closed else "open"
        return f"Branch({len(self)} points, {kind}, stops={[str(r) for r in self.stop_reasons]}, special=[{sps}])"
