"""Adaptive refinement of a categorical map against a brute-force fine grid, on cheap synthetic classifiers.

The brute force classifies every node of the (n - 1) 2^K + 1 lattice.  Its boundary cells are the finest cells
whose corners disagree; the refinement must compute every corner of every one of them (the same cells found), and
its filled fine grid must equal the brute force wherever no region is thinner than a coarse cell.  The classifiers
are closed-form regions (half-planes, a band, the curve n0(lam) of the upright threshold), evaluated here.
"""

import numpy as np
import pytest

from tippe_bif.analysis.refinement import fine_classes, fine_shape, refine_grid


def _lattice(nx, ny, levels):
    fx, fy = fine_shape(nx, ny, levels)
    return np.linspace(0.6, 1.5, fx), np.linspace(1.0, 10.0, fy)


def threshold_curve(lam):  # a class boundary shaped like the upright threshold n0(lam)
    return 0.8 / np.sqrt(np.clip(1.3 - 0.8 * lam, 1e-3, None))


CLASSIFIERS = {
    "half-plane": lambda lam, n: int(n > 3 + 6 * (lam - 0.6)),
    "band": lambda lam, n: int(n > 2 + 2 * lam) + int(n > 6.5 + lam),  # three classes, two parallel boundaries
    "curve": lambda lam, n: 2 if n > threshold_curve(lam) else (1 if lam > 1.2 else 0),
}


def _brute(classify, xs, ys):
    return np.array([[classify(x, y) for x in xs] for y in ys])


def _boundary_corners(grid):
    """Corners (i, j) of the fine cells whose four corners disagree."""
    a, b, c, d = grid[:-1, :-1], grid[:-1, 1:], grid[1:, :-1], grid[1:, 1:]
    jj, ii = np.nonzero((a != b) | (a != c) | (a != d))
    return {(i + di, j + dj) for i, j in zip(ii, jj) for di in (0, 1) for dj in (0, 1)}


@pytest.mark.parametrize("name", list(CLASSIFIERS))
@pytest.mark.parametrize("nx, ny, levels", [(10, 6, 3), (5, 4, 4), (7, 7, 1)])
def test_refinement_finds_the_boundary_cells_of_the_brute_force_fine_grid(name, nx, ny, levels):
    classify = CLASSIFIERS[name]
    xs, ys = _lattice(nx, ny, levels)
    calls = []

    def classes_of(nodes, level):
        calls.append((level, list(nodes)))
        return [classify(xs[i], ys[j]) for i, j in nodes]

    grid = refine_grid(nx, ny, levels, classes_of)
    assert grid.complete
    brute = _brute(classify, xs, ys)
    computed = grid.level_of()
    assert _boundary_corners(brute) <= set(computed)  # every boundary cell of the fine grid was resolved
    assert sum(len(nodes) for _, nodes in calls) == len(computed)  # no node computed twice
    assert [level for level, _ in calls] == list(range(len(calls)))
    assert calls[0][1] == [(i * 2**levels, j * 2**levels) for j in range(ny) for i in range(nx)]  # the coarse grid
    filled = fine_classes(nx, ny, levels, {n: classify(xs[n[0]], ys[n[1]]) for n in computed})
    np.testing.assert_array_equal(filled, brute)


def test_a_boundary_costs_its_length_not_the_map_area():
    classify = CLASSIFIERS["half-plane"]
    fractions = []
    for levels in (2, 3, 4):
        xs, ys = _lattice(10, 6, levels)
        grid = refine_grid(10, 6, levels, lambda nodes, level, xs=xs, ys=ys: [classify(xs[i], ys[j]) for i, j in nodes])
        fractions.append(grid.computed / grid.fine_nodes)
        assert len(grid.nodes) == levels + 1
    assert fractions[1] < 0.25
    assert fractions[0] > fractions[1] > fractions[2]  # each level halves the cells, but only along the line


def test_one_class_everywhere_stops_at_the_coarse_grid():
    grid = refine_grid(4, 3, 3, lambda nodes, level: ["upright"] * len(nodes))
    assert grid.complete and len(grid.nodes) == 1 and grid.computed == 12
    filled = fine_classes(4, 3, 3, dict.fromkeys(grid.nodes[0], 2))
    assert filled.shape == (17, 25) and (filled == 2).all()


def test_the_plan_stops_where_results_are_missing_and_resumes_to_the_same_grid():
    # as the runner drives it: each round plans up to the first level without results, which is then computed
    classify = CLASSIFIERS["band"]
    xs, ys = _lattice(6, 5, 3)
    known: dict = {}
    rounds = 0
    while True:
        batch: list = []

        def lookup(nodes, level, batch=batch):
            if all(n in known for n in nodes):
                return [known[n] for n in nodes]
            batch.extend(nodes)
            return None

        plan = refine_grid(6, 5, 3, lookup)
        if plan.complete:
            break
        assert len(plan.nodes) == rounds and batch  # one more level per round
        known.update({(i, j): classify(xs[i], ys[j]) for i, j in batch})
        rounds += 1
    direct = refine_grid(6, 5, 3, lambda nodes, level: [classify(xs[i], ys[j]) for i, j in nodes])
    assert plan == direct and rounds == len(direct.nodes) == 4


def test_bad_grids_and_answers_fail_loudly():
    with pytest.raises(ValueError, match="nx, ny >= 2"):
        refine_grid(1, 5, 2, lambda nodes, level: [0] * len(nodes))
    with pytest.raises(ValueError, match="answered 1 classes"):
        refine_grid(3, 3, 1, lambda nodes, level: [0])
    with pytest.raises(ValueError, match="has no class"):
        fine_classes(3, 3, 1, {(0, 0): 1})
