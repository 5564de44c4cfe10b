"""The min-max improvement phase: moves off the longest route and ruin-and-recreate."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, improve_min_max, route_times, ruin_recreate
from tourplan.routing.insertion import insertion_routes
from tourplan.stop import Stop


def _scattered(seed: int, visits: int, vehicles: int) -> RoutingProblem:
    """Closed routes from one depot in the middle of uniform visits."""
    rng = np.random.default_rng(seed)
    points = np.vstack([[[50, 50]], rng.uniform(0, 100, (visits, 2))])
    return RoutingProblem(cdist(points, points), tuple(range(1, visits + 1)),
                          (0,) * vehicles, (0,) * vehicles, (1.0,) * vehicles)


def _counter(step: float):
    """A clock that advances `step` seconds at every reading."""
    ticks = itertools.count()
    return lambda: step * next(ticks)


def test_improvement_moves_visits_off_the_longest_route():
    """Starting from everything on one vehicle, the improvement phase balances the routes."""
    rng = np.random.default_rng(0)
    points = np.vstack([[[0, 0], [0, 0]], rng.uniform(-10, 10, (12, 2))])
    problem = RoutingProblem(cdist(points, points), tuple(range(2, 14)), (0, 1), (0, 1),
                             (1.0, 1.0))
    lopsided = [list(range(2, 14)), []]
    before = route_times(problem, lopsided).max()
    orders, moves = improve_min_max(problem, lopsided, stop=Stop(iterations=2000))
    after = route_times(problem, orders).max()
    assert moves > 0 and after < 0.8 * before
    assert sorted(sum(orders, [])) == list(range(2, 14))


def test_ruin_and_recreate_keeps_the_best_it_saw():
    """Record-to-record travel accepts worse solutions on the way (up to 5 % above the
    record), yet what comes back is never worse than the start, even from a start that is
    hard to improve (returning the last accepted solution instead fails this)."""
    rng = np.random.default_rng(8)
    points = np.vstack([[[50, 50]] * 4, rng.uniform(0, 100, (60, 2))])
    problem = RoutingProblem(cdist(points, points), tuple(range(4, 64)), (0, 1, 2, 3),
                             (0, 1, 2, 3), (1.0,) * 4)
    start, _ = improve_min_max(problem, insertion_routes(problem), stop=Stop(iterations=3000))
    before = route_times(problem, start).max()
    for seed, iterations in itertools.product(range(6), (20, 40, 100)):
        orders, _ = improve_min_max(problem, start, stop=Stop(iterations=iterations), seed=seed)
        assert route_times(problem, orders).max() <= before * (1 + 1e-12)
        assert sorted(sum(orders, [])) == list(range(4, 64))


def test_asymmetric_distances_are_left_alone():
    """2-opt reverses runs, so asymmetric distances skip the improvement phase."""
    distances = np.array([[0.0, 1.0, 2.0], [5.0, 0.0, 1.0], [2.0, 1.0, 0.0]])
    problem = RoutingProblem(distances, (1, 2), (0,), (0,), (1.0,))
    assert improve_min_max(problem, [[2, 1]], stop=Stop(iterations=10)) == ([[2, 1]], 0)


def test_the_clock_only_decides_where_the_search_stops(monkeypatch):
    """The threshold falls over each cycle's rounds, not over the clock, so the same seed
    gives the same routes whether the clock runs fast or slow, as long as neither ends the
    search (here the search ends by itself: 4 cycles of 60 rounds without a new best).
    Before, the threshold fell with the share of the seconds spent, so the clock steered the
    search."""
    monkeypatch.setattr(ruin_recreate, "_CYCLE_BASE", 60)
    monkeypatch.setattr(ruin_recreate, "_CYCLE_PER_VISIT", 0)
    problem = _scattered(3, 30, 3)
    start = insertion_routes(problem)
    slow, fast = (improve_min_max(problem, start, seed=1,
                                  stop=Stop(seconds=1e6, clock=_counter(step)))
                  for step in (1.0, 50.0))
    assert slow == fast
    assert slow[1] >= 4 * 60  # at least the four fruitless cycles


def test_a_fruitless_search_gives_up_after_four_cycles(monkeypatch):
    """From a start the rounds cannot improve, the search runs exactly 4 cycles and ends,
    however many iterations are left."""
    monkeypatch.setattr(ruin_recreate, "_CYCLE_BASE", 40)
    monkeypatch.setattr(ruin_recreate, "_CYCLE_PER_VISIT", 0)
    problem = _scattered(5, 12, 2)
    best, _ = improve_min_max(problem, insertion_routes(problem), stop=Stop(iterations=5000))
    best, _ = improve_min_max(problem, best, stop=Stop(iterations=5000), polished=True)
    again, rounds = improve_min_max(problem, best, stop=Stop(iterations=10**6), polished=True)
    assert route_times(problem, again).max() <= route_times(problem, best).max() * (1 + 1e-12)
    assert rounds % 40 == 0 and 4 * 40 <= rounds < 10**6
