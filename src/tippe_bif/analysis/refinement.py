"""Adaptive sampling of a categorical map: quadtree bisection of the cells whose corners disagree.

A map over two axes is sampled at the nodes of a lattice.  The finest lattice has (nx - 1) 2^K + 1 by
(ny - 1) 2^K + 1 nodes, indexed (i, j) with i along x and j along y; the coarse grid (the map's nx by ny values) is
the nodes at multiples of 2^K.  Level 0 computes the coarse nodes and takes the (nx - 1)(ny - 1) coarse squares as
its cells.  A cell of level l < K whose four corners do not all have the same class is split into its four
quarters (bisection in both axes), which are the cells of level l + 1; their corners not computed yet (edge
midpoints and centres) are the nodes of level l + 1.  So a class boundary is resolved as finely as the full
(nx - 1) 2^K + 1 lattice at a cost that grows with its length, not the map's area.  A region of one class
inside a cell whose corners agree is not seen (the coarse grid has to be fine enough for the smallest region).

Everything is a function of the classes of the nodes: the same classes give the same cells whatever computed
them, in whatever order.  The nodes of one level are listed in a fixed order (j, then i), so they can be work
units, and the refinement can be replayed from any stored set of classes (`refine_grid` with a lookup that
answers None where a level is not available yet: the plan up to there).

`fine_classes` fills the whole fine lattice: a node that was computed has its class; any other lies in (or on
the border of) a cell that was not split, whose corners agree, and takes their class.  No node is left empty.
This module knows nothing of tops: the classes are any hashable values.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tippe_bif.analysis.errors import AnalysisError

Node = tuple[int, int]
Cell = tuple[int, int, int]  # (i, j, side) in fine-lattice units: corners (i, j) ... (i + side, j + side)


def fine_shape(nx: int, ny: int, levels: int) -> tuple[int, int]:
    """(number of nodes along x, along y) of the finest lattice."""
    return (nx - 1) * 2**levels + 1, (ny - 1) * 2**levels + 1


def _corners(cell: Cell) -> tuple[Node, Node, Node, Node]:
    i, j, s = cell
    return (i, j), (i + s, j), (i, j + s), (i + s, j + s)


def _children(cell: Cell) -> list[Cell]:
    i, j, s = cell
    h = s // 2
    return [(i, j, h), (i + h, j, h), (i, j + h, h), (i + h, j + h, h)]


def _coarse_cells(nx: int, ny: int, levels: int) -> list[Cell]:
    s = 2**levels
    return [(a * s, b * s, s) for b in range(ny - 1) for a in range(nx - 1)]


def _ordered(nodes) -> list[Node]:
    return sorted(set(nodes), key=lambda n: (n[1], n[0]))


@dataclass(frozen=True)
class RefinedGrid:
    """The nodes computed by `refine_grid`, level by level (each level's nodes in (j, i) order)."""

    nx: int
    ny: int
    levels: int
    nodes: tuple[tuple[Node, ...], ...]  # nodes[l]: the nodes first computed at level l
    complete: bool  # False: the lookup could not answer for level len(nodes) (the plan so far)

    @property
    def computed(self) -> int:
        return sum(len(level) for level in self.nodes)

    @property
    def fine_nodes(self) -> int:
        fx, fy = fine_shape(self.nx, self.ny, self.levels)
        return fx * fy

    def level_of(self) -> dict[Node, int]:
        return {node: level for level, nodes in enumerate(self.nodes) for node in nodes}

    def __repr__(self) -> str:
        state = "complete" if self.complete else f"planned to level {len(self.nodes) - 1}"
        return (
            f"RefinedGrid({self.nx}x{self.ny}, levels={self.levels}, {self.computed} of {self.fine_nodes} fine "
            f"nodes, {state})"
        )


def refine_grid(
    nx: int, ny: int, levels: int, classes_of: Callable[[list[Node], int], Sequence[Hashable] | None]
) -> RefinedGrid:
    """Refine the map: classes_of(nodes, level) -> their classes (in order), or None if not available yet.

    nx, ny >= 2 coarse nodes per axis, levels >= 0.  classes_of is called once per level with that level's new
    nodes (possibly none); where it answers None the refinement stops and the grid says it is not complete.
    """
    if nx < 2 or ny < 2 or levels < 0:
        raise AnalysisError(f"refinement needs nx, ny >= 2 and levels >= 0; got {nx}, {ny}, {levels}")
    known: dict[Node, Hashable] = {}
    per_level: list[tuple[Node, ...]] = []
    cells = _coarse_cells(nx, ny, levels)
    for level in range(levels + 1):
        new = [n for n in _ordered(c for cell in cells for c in _corners(cell)) if n not in known]
        got = classes_of(new, level)
        if got is None:
            return RefinedGrid(nx, ny, levels, tuple(per_level), False)
        if len(got) != len(new):
            raise AnalysisError(f"classes_of answered {len(got)} classes for {len(new)} nodes")
        known.update(zip(new, got))
        per_level.append(tuple(new))
        if level == levels:
            break
        cells = [child for cell in cells if _disagree(cell, known) for child in _children(cell)]
        if not cells:
            break
    return RefinedGrid(nx, ny, levels, tuple(per_level), True)


def _disagree(cell: Cell, known: Mapping[Node, Hashable]) -> bool:
    first, *others = (known[c] for c in _corners(cell))
    return any(o != first for o in others)


def fine_classes(nx: int, ny: int, levels: int, known: Mapping[Node, int]) -> np.ndarray:
    """The class of every node of the fine lattice, shape (ny_fine, nx_fine) (see the module docstring).

    known: the integer class of every node a complete refinement computed.  Raises ValueError if a node the
    refinement needs is missing.
    """
    fx, fy = fine_shape(nx, ny, levels)
    out = np.full((fy, fx), -1, dtype=int)
    cells = _coarse_cells(nx, ny, levels)
    try:
        while cells:
            split = []
            for cell in cells:
                if cell[2] > 1 and _disagree(cell, known):
                    split.append(cell)
                elif not _disagree(cell, known):
                    i, j, s = cell
                    out[j : j + s + 1, i : i + s + 1] = known[(i, j)]
            cells = [child for cell in split for child in _children(cell)]
    except KeyError as exc:
        raise AnalysisError(f"node {exc.args[0]} of the refinement has no class") from None
    for (i, j), cls in known.items():  # computed nodes (the corners of split finest cells among them)
        out[j, i] = cls
    if (out < 0).any():  # cannot happen for a complete refinement: every node is in an unsplit cell or computed
        raise AnalysisError("the refinement left fine nodes without a class")
    return out


__all__ = ["RefinedGrid", "refine_grid", "fine_classes", "fine_shape"]
