"""Exact routing: Held-Karp per vehicle and the best split between vehicles."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, exact_routes, route_times, solve_routing
from tourplan.stop import Stop


def test_exact_routes_match_brute_force_on_tiny_problems():
    """Up to a handful of visits, routing is exact: the makespan equals that of the best of
    every assignment and order (fixed and free ends, unequal speeds, service at the nodes)."""
    rng = np.random.default_rng(11)
    for _ in range(25):
        n, m = int(rng.integers(1, 6)), int(rng.integers(1, 4))
        points = rng.uniform(0.0, 100.0, (n + m + 1, 2))
        distances = np.hypot(*(points[:, None] - points[None]).transpose(2, 0, 1))
        ends = tuple(None if rng.random() < 0.5 else n + m for _ in range(m))
        problem = RoutingProblem(distances, tuple(range(n)), tuple(range(n, n + m)), ends,
                                 tuple(rng.uniform(0.5, 2.0, m)), rng.uniform(0.0, 5.0, n + m + 1))
        routes = solve_routing(problem, stop=Stop(seconds=1.0))
        assert routes.stats.solver == "exact"
        assert sorted(j for order in routes.orders for j in order) == list(range(n))
        best = math.inf
        for owner in itertools.product(range(m), repeat=n):
            longest = 0.0
            for v in range(m):
                mine = [j for j in range(n) if owner[j] == v]
                empty: list[tuple[int, ...]] = [()] * m
                longest = max(longest, min(
                    route_times(problem, empty[:v] + [order] + empty[v + 1:])[v]
                    for order in itertools.permutations(mine)))
            best = min(best, longest)
        assert routes.makespan == pytest.approx(best, rel=1e-12)


def test_exact_split_gives_the_fast_vehicle_the_far_visits():
    """Two vehicles at the origin, one three times faster, closed tours: the best split sends
    the fast one to the far pair (120 m at 3 m/s) and the slow one to the near pair (40 m at
    1 m/s), 40 s; the next best (the slow one takes a single near visit) needs 41.1 s."""
    points = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 10.0], [0.0, -10.0], [30.0, 0.0],
                       [-30.0, 0.0]])
    problem = RoutingProblem(cdist(points, points), (2, 3, 4, 5), (0, 1), (0, 1), (1.0, 3.0))
    orders = exact_routes(problem)
    assert sorted(orders[0]) == [2, 3] and sorted(orders[1]) == [4, 5]
    assert route_times(problem, orders).max() == pytest.approx(40.0)


def test_exact_routes_are_deterministic_on_ties():
    """Symmetric ties (two identical vehicles) are broken the same way every time."""
    points = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    problem = RoutingProblem(cdist(points, points), (1, 2, 3, 4), (0, 0), (0, 0), (1.0, 1.0))
    assert exact_routes(problem) == exact_routes(problem)
