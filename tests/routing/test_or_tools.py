"""The OR-Tools adapter: integer costs, free ends, and a budget from the stop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, solve_routing
from tourplan.routing.or_tools import ortools_routes
from tourplan.stop import Stop


def test_tiny_distances_still_route_optimally():
    """Costs are scaled before rounding: a millimetre-scale grid is toured optimally (a float
    callback would round every arc to 0 and return an arbitrary order)."""
    grid = np.array([[x, y] for x in range(4) for y in range(4)], dtype=float) * 1e-3
    problem = RoutingProblem(cdist(grid, grid), tuple(range(1, 16)), (0,), (0,), (1.0,))
    routes = solve_routing(problem, stop=Stop(iterations=20))  # 15 visits: past the exact
    assert routes.makespan == pytest.approx(16e-3)  # a 4 x 4 grid is toured in unit steps
    assert routes.stats.ortools.cost_unit_s > 0


def test_free_end_stops_at_the_last_visit():
    """A free-end route on a line from one end costs just the line's length."""
    line = np.array([[0, 0], [3, 0], [1, 0], [2, 0]], dtype=float)
    problem = RoutingProblem(cdist(line, line), (1, 2, 3), (0,), (None,), (2.0,))
    routes = solve_routing(problem, stop=Stop(iterations=20))
    assert routes.orders[0] == (2, 3, 1)
    assert routes.makespan == pytest.approx(1.5)
    orders, _ = ortools_routes(problem, stop=Stop(iterations=5))
    assert orders == [[2, 3, 1]]


def test_an_iteration_budget_is_a_solution_limit_and_no_time_limit():
    """OR-Tools gets a solution limit from iterations, a time limit only from seconds."""
    points = np.random.default_rng(5).uniform(0, 100, (25, 2))
    problem = RoutingProblem(cdist(points, points), tuple(range(2, 25)), (0, 1), (None, None),
                             (1.0, 1.0))
    _, counted = ortools_routes(problem, stop=Stop(iterations=7))
    assert counted.solution_limit == 7 and counted.time_limit_s is None
    _, clocked = ortools_routes(problem, stop=Stop(seconds=0.5))
    assert clocked.solution_limit is None and 0 < clocked.time_limit_s <= 0.5
