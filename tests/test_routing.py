"""Min-max routing: OR-Tools with integer costs, free and fixed ends, the improvement phase."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tourplan.routing import RoutingProblem, improve_min_max, route_times, solve_routing


def _matrix(points: np.ndarray) -> np.ndarray:
    return np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))


def test_tiny_distances_still_route_optimally():
    """Costs are scaled before rounding: a millimetre-scale grid is toured optimally (a float
    callback would round every arc to 0 and return an arbitrary order)."""
    grid = np.array([[x, y] for x in range(4) for y in range(4)], dtype=float) * 1e-3
    problem = RoutingProblem(_matrix(grid), tuple(range(1, 16)), (0,), (0,), (1.0,))
    routes = solve_routing(problem, iterations=20)  # 15 visits: past the exact routing
    assert routes.makespan == pytest.approx(16e-3)  # a 4 x 4 grid is toured in unit steps
    assert routes.stats["ortools"]["cost_unit_s"] > 0


def test_free_end_stops_at_the_last_visit():
    """A free-end route on a line from one end costs just the line's length."""
    line = np.array([[0, 0], [3, 0], [1, 0], [2, 0]], dtype=float)
    problem = RoutingProblem(_matrix(line), (1, 2, 3), (0,), (None,), (2.0,))
    routes = solve_routing(problem, iterations=20)
    assert routes.orders[0] == (2, 3, 1)
    assert routes.makespan == pytest.approx(1.5)


def test_makespan_splits_work_between_vehicles_by_speed():
    """Two vehicles at the centre of two far groups take one group each; times use speeds."""
    points = np.array([[0, 0], [0, 0], [100, 0], [101, 0], [-100, 0], [-101, 0]], dtype=float)
    problem = RoutingProblem(_matrix(points), (2, 3, 4, 5), (0, 1), (None, None), (1.0, 2.0))
    routes = solve_routing(problem, iterations=50)
    assert sorted(len(o) for o in routes.orders) == [2, 2]
    assert routes.makespan == pytest.approx(101.0)
    assert np.allclose(routes.times, route_times(problem, routes.orders))


def test_improvement_moves_visits_off_the_longest_route():
    """Starting from everything on one vehicle, the improvement phase balances the routes."""
    rng = np.random.default_rng(0)
    points = np.vstack([[[0, 0], [0, 0]], rng.uniform(-10, 10, (12, 2))])
    problem = RoutingProblem(_matrix(points), tuple(range(2, 14)), (0, 1), (0, 1), (1.0, 1.0))
    lopsided = [list(range(2, 14)), []]
    before = route_times(problem, lopsided).max()
    orders, moves = improve_min_max(problem, lopsided, time_limit=60.0, max_moves=2000)
    after = route_times(problem, orders).max()
    assert moves > 0 and after < 0.8 * before
    assert sorted(sum(orders, [])) == list(range(2, 14))


def test_iterations_make_routing_repeatable():
    """With a search budget instead of a clock, two runs give the same routes."""
    rng = np.random.default_rng(1)
    points = np.vstack([[[0, 0]] * 3, rng.uniform(0, 100, (30, 2))])
    problem = RoutingProblem(_matrix(points), tuple(range(3, 33)), (0, 1, 2), (None,) * 3,
                             (1.0, 1.5, 2.0))
    first = solve_routing(problem, iterations=30, seed=3)
    second = solve_routing(problem, iterations=30, seed=3)
    assert first.orders == second.orders


def test_close_enough_tour_reaches_the_far_disk_and_crosses_the_rest():
    """Disks along a line: the optimal closed tour goes out to the far disk's edge and back
    (2 x 19), touching the nearer disks in passing; every disk is touched."""
    from tourplan.routing import solve_close_enough

    centres = np.array([[20.0, 0.0], [10.0, 0.5], [5.0, -0.5], [15.0, 0.0]])
    radii = np.ones(4)
    tour = solve_close_enough(centres, radii, np.zeros(2), time_limit=1.0)
    assert tour.length == pytest.approx(38.0, rel=1e-6)
    ring = np.vstack([[0.0, 0.0], tour.points, [0.0, 0.0]])
    a, b = ring[:-1], ring[1:]
    for c, r in zip(centres, radii, strict=True):
        t = np.clip(((c - a) * (b - a)).sum(1) / ((b - a) ** 2).sum(1).clip(1e-300), 0, 1)
        assert np.hypot(*(a + t[:, None] * (b - a) - c).T).min() <= r * (1 + 1e-6)


def test_single_vehicle_search_reaches_a_known_optimum():
    """Points on a circle: the iterated local search finds the convex polygon (the optimum)
    from a scrambled start."""
    angles = np.random.default_rng(2).permutation(np.linspace(0, 2 * np.pi, 40, endpoint=False))
    points = np.c_[np.cos(angles), np.sin(angles)] * 10
    problem = RoutingProblem(_matrix(points), tuple(range(1, 40)), (0,), (0,), (1.0,))
    orders, rounds = improve_min_max(problem, [list(range(1, 40))], time_limit=5.0,
                                     max_moves=2000)
    perimeter = 40 * 2 * 10 * np.sin(np.pi / 40)
    assert route_times(problem, orders)[0] == pytest.approx(perimeter, rel=1e-9)
    assert rounds > 0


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
        routes = solve_routing(problem, time_limit=1.0)
        assert routes.stats["solver"] == "exact"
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
