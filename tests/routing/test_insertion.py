"""Cheapest insertion for the makespan."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, route_times
from tourplan.routing.insertion import (
    insert_cheapest,
    insertion_routes,
    shuffled_insertion_routes,
)
from tourplan.routing.problem import NodePaths
from tourplan.routing.search import search_routes
from tourplan.stop import Stop


def _mixed_problem() -> RoutingProblem:
    """37 visits, three vehicles of different speeds, fixed and free ends."""
    rng = np.random.default_rng(6)
    points = rng.uniform(0, 100, (40, 2))
    return RoutingProblem(cdist(points, points), tuple(range(3, 40)), (0, 1, 2),
                          (0, None, 2), (1.0, 2.0, 1.5))


def test_insertion_routes_serve_every_visit_once():
    """Built from nothing, the routes partition the visits, on fixed and free ends."""
    orders = insertion_routes(_mixed_problem())
    assert sorted(j for order in orders for j in order) == list(range(3, 40))


def test_shuffled_insertion_differs_by_seed_and_repeats_by_seed():
    """Shuffled first solutions partition the visits, are the same for the same seed, and
    differ between seeds (what lets short restarts begin apart); negative seeds (Python's
    hash of a tuple) are accepted."""
    problem = _mixed_problem()
    drawn = [shuffled_insertion_routes(problem, seed) for seed in (0, 1, 2, 3, -5)]
    for orders in drawn:
        assert sorted(j for order in orders for j in order) == list(range(3, 40))
    assert shuffled_insertion_routes(problem, 1) == drawn[1]
    assert len({str(orders) for orders in drawn}) == len(drawn)


def test_a_shuffled_search_starts_from_its_own_first_solution():
    """`search_routes(shuffled=True)` starts from the seed's shuffled insertion, not from
    OR-Tools (whose first solution is the same for every seed), and then improves it."""
    problem = _mixed_problem()
    stop = Stop(iterations=50)
    routes = search_routes(problem, stop=stop, seed=3, shuffled=True)
    first = shuffled_insertion_routes(problem, 3)
    assert routes.stats.start == "shuffled insertion" and routes.stats.ortools is None
    assert routes.stats.start_makespan == pytest.approx(route_times(problem, first).max())
    assert routes.stats.makespan <= routes.stats.start_makespan
    assert sorted(j for order in routes.orders for j in order) == list(range(3, 40))


def test_a_visit_goes_where_it_least_raises_the_makespan():
    """A visit 2 m past the busy vehicle's last one goes to the idle vehicle 18 m away (the
    makespan stays 50 s); one on the busy vehicle's way costs it nothing and goes there,
    though the idle vehicle would still stay under the makespan."""
    points = np.array([[0.0, 0.0], [70.0, 0.0], [50.0, 0.0], [52.0, 0.0], [30.0, 0.0]])
    problem = RoutingProblem(cdist(points, points), (2, 3, 4), (0, 1), (None, None), (1.0, 1.0))
    paths = NodePaths(problem)
    orders = [[2], []]
    times = route_times(problem, orders)  # 50 s and 0 s
    assert insert_cheapest(paths, orders, times, 3) == 1
    assert orders == [[2], [3]] and times[1] == pytest.approx(18.0)
    assert insert_cheapest(paths, orders, times, 4) == 0
    assert orders == [[4, 2], [3]]
    np.testing.assert_allclose(times, route_times(problem, orders))
