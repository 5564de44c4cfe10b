"""Single-route search: 2-opt, Or-opt, the double-bridge kick and iterated local search."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, improve_min_max, route_times
from tourplan.routing.local_search import _double_bridge, optimise_route, seed_state
from tourplan.routing.problem import NodePaths
from tourplan.stop import Stop


def test_single_vehicle_search_reaches_a_known_optimum():
    """Points on a circle: the iterated local search finds the convex polygon (the optimum)
    from a scrambled start."""
    angles = np.random.default_rng(2).permutation(np.linspace(0, 2 * np.pi, 40, endpoint=False))
    points = np.c_[np.cos(angles), np.sin(angles)] * 10
    problem = RoutingProblem(cdist(points, points), tuple(range(1, 40)), (0,), (0,), (1.0,))
    orders, rounds = improve_min_max(problem, [list(range(1, 40))], stop=Stop(iterations=2000))
    perimeter = 40 * 2 * 10 * np.sin(np.pi / 40)
    assert route_times(problem, orders)[0] == pytest.approx(perimeter, rel=1e-9)
    assert rounds > 0


def test_local_search_untangles_a_crossing():
    """A route that crosses itself on a square is made the square's perimeter."""
    square = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    problem = RoutingProblem(cdist(square, square), (1, 2, 3), (0,), (0,), (1.0,))
    order = optimise_route(NodePaths(problem), 0, [1, 2, 3])
    assert route_times(problem, [order])[0] == pytest.approx(4.0)


def test_double_bridge_swaps_two_adjacent_runs_within_its_window():
    """The kick is a permutation that swaps two neighbouring runs (A B C D -> A C B D) no
    more than the window apart, and a seed gives one kick."""
    order = np.arange(100, 140)

    def double_bridge(order: np.ndarray, state: np.ndarray, window: int) -> np.ndarray:
        """The kick on `order` between two fixed sentinels (the search's path ends)."""
        path = np.arange(len(order) + 2, dtype=np.int64)
        _double_bridge(path, path.copy(), state, window, np.empty_like(path))
        return order[path[1:-1] - 1]

    kicked = double_bridge(order, seed_state(7), window=12)
    assert sorted(kicked) == list(order)
    moved = np.flatnonzero(kicked != order)
    assert 2 <= len(moved) and moved[-1] - moved[0] < 12
    lo, hi = moved[0], moved[-1] + 1
    cut = int(np.flatnonzero(kicked[lo:hi] == order[lo])[0])  # where run B now begins
    np.testing.assert_array_equal(np.r_[kicked[lo + cut:hi], kicked[lo:lo + cut]], order[lo:hi])
    np.testing.assert_array_equal(kicked, double_bridge(order, seed_state(7), window=12))
