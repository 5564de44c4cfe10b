"""Costs computed from coordinates: the same entries, neighbours and routes as the matrix they
stand for, and the Hilbert-curve start."""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from tourplan.routing import PointCosts, RoutingProblem
from tourplan.routing.curve import hilbert_order
from tourplan.routing.local_search import route_search, seed_state
from tourplan.routing.problem import NodePaths


def _points(n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 1000, (n, 2)), rng.uniform(0, 2.0, n)


def _dense(points: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    return np.maximum(0.0, cdist(points, points) - offsets[:, None] - offsets[None, :])


def test_entries_blocks_and_the_virtual_node_match_the_matrix():
    points, offsets = _points(60)
    costs, dense = PointCosts(points, offsets), _dense(points, offsets)
    a, b = np.arange(0, 60, 7), np.arange(3, 60, 5)
    np.testing.assert_allclose(costs[np.ix_(a, b)], dense[np.ix_(a, b)], rtol=1e-12)
    np.testing.assert_allclose(costs[a, a + 1], dense[a, a + 1], rtol=1e-12)
    assert costs[4, 9] == costs[9, 4] and costs[5, 5] == 0.0
    virtual = costs.with_virtual()
    assert virtual[60, 17] == virtual[17, 60] == virtual[60, 60] == 0.0
    np.testing.assert_allclose(costs.subset(b).dense(), dense[np.ix_(b, b)], rtol=1e-12)


def test_neighbour_lists_are_the_matrix_ranking():
    """The KD-tree candidates, ranked by cost, are the first columns of the dense argsort
    (offsets small against the spacing, so no near neighbour falls outside the candidates)."""
    points, offsets = _points(400)
    nodes = np.arange(0, 400, 2)
    dense = _dense(points[nodes], offsets[nodes]) + np.diag(np.full(len(nodes), np.inf))
    expected = np.argsort(dense, axis=1, kind="stable")[:, :10]
    np.testing.assert_array_equal(PointCosts(points, offsets).neighbours(nodes, 10), expected)


def test_the_compiled_search_flies_the_same_route_on_either_costs():
    """Same costs, same neighbour lists, same seed: the iterated local search on coordinates
    takes the moves it takes on the matrix, for a closed route and a free end."""
    points, offsets = _points(301)
    costs = PointCosts(points, offsets)
    visits = tuple(range(1, 301))
    for end in (0, None):
        on_points = NodePaths(RoutingProblem(costs, visits, (0,), (end,), (1.0,)))
        on_matrix = NodePaths(RoutingProblem(costs.dense(), visits, (0,), (end,), (1.0,)))
        start = list(np.random.default_rng(1).permutation(visits))
        routes = [route_search(paths, 0, start, kicks=300, stall=300, state=seed_state(5))
                  for paths in (on_points, on_matrix)]
        assert routes[0] == routes[1]
        assert on_points.time(0, routes[0]) < 0.5 * on_points.time(0, start)


def test_hilbert_order_steps_between_adjacent_cells():
    """On a 16 x 16 grid the curve visits every cell once, each step to a neighbouring cell."""
    grid = np.array([(x, y) for x in range(16) for y in range(16)], dtype=float)
    order = hilbert_order(grid[np.random.default_rng(2).permutation(256)])
    assert sorted(order.tolist()) == list(range(256))
    shuffled = grid[np.random.default_rng(2).permutation(256)]
    steps = np.abs(np.diff(shuffled[order], axis=0)).sum(axis=1)
    np.testing.assert_array_equal(steps, 1.0)
