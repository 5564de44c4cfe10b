"""Route first, cluster second: the giant-tour decomposition of large fleets' problems."""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from tourplan.routing import DECOMPOSE_ABOVE, RoutingProblem, route_times, solve_routing
from tourplan.routing.decompose import decomposed_routes
from tourplan.stop import Stop


def _large_problem(speeds: tuple[float, ...]) -> RoutingProblem:
    m = len(speeds)
    rng = np.random.default_rng(9)
    points = np.vstack([rng.uniform(0, 1000, (DECOMPOSE_ABOVE + 20, 2)), [[500.0, 500.0]] * m])
    n = DECOMPOSE_ABOVE + 20
    return RoutingProblem(cdist(points, points), tuple(range(n)), tuple(range(n, n + m)),
                          (None,) * m, speeds)


def test_solve_routing_decomposes_large_fleet_problems():
    """Above DECOMPOSE_ABOVE visits with several vehicles, solve_routing decomposes; every
    visit is served once and the recorded times are the routes' own."""
    problem = _large_problem((1.0, 1.0, 2.0))
    routes = solve_routing(problem, stop=Stop(iterations=40))
    assert routes.stats.decomposed and routes.stats.start == "decomposition"
    assert sorted(j for o in routes.orders for j in o) == list(problem.visits)
    np.testing.assert_allclose(routes.times, route_times(problem, routes.orders))


def test_pieces_follow_the_speeds_and_balancing_only_helps():
    """The giant tour is cut by speed (the fastest vehicle gets the most visits), and the
    balanced makespan is no worse than the cut's."""
    problem = _large_problem((1.0, 3.0))
    routes = decomposed_routes(problem, stop=Stop(iterations=20), seed=1)
    assert len(routes.orders[1]) > len(routes.orders[0])
    assert routes.makespan <= routes.stats.start_makespan * (1 + 1e-12)
