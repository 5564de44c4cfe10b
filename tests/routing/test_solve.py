"""The routing entry point: dispatch, and budgets that make results repeatable."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from tourplan.routing import (
    DECOMPOSE_ABOVE,
    RoutingProblem,
    route_times,
    solve_close_enough,
    solve_routing,
)
from tourplan.stop import Stop


def _problem(visits: int, speeds: tuple[float, ...], seed: int = 1) -> RoutingProblem:
    m = len(speeds)
    rng = np.random.default_rng(seed)
    points = np.vstack([[[0, 0]] * m, rng.uniform(0, 100, (visits, 2))])
    return RoutingProblem(cdist(points, points), tuple(range(m, m + visits)), tuple(range(m)),
                          (None,) * m, speeds)


def _no_clock() -> float:
    raise AssertionError("the clock was read under an iteration budget")


def test_makespan_splits_work_between_vehicles_by_speed():
    """Two vehicles at the centre of two far groups take one group each; times use speeds."""
    points = np.array([[0, 0], [0, 0], [100, 0], [101, 0], [-100, 0], [-101, 0]], dtype=float)
    problem = RoutingProblem(cdist(points, points), (2, 3, 4, 5), (0, 1), (None, None),
                             (1.0, 2.0))
    routes = solve_routing(problem, stop=Stop(iterations=50))
    assert sorted(len(o) for o in routes.orders) == [2, 2]
    assert routes.makespan == pytest.approx(101.0)
    assert np.allclose(routes.times, route_times(problem, routes.orders))


def test_iterations_make_routing_repeatable():
    """With a search budget instead of a clock, two runs give the same routes."""
    problem = _problem(30, (1.0, 1.5, 2.0))
    first = solve_routing(problem, stop=Stop(iterations=30), seed=3)
    second = solve_routing(problem, stop=Stop(iterations=30), seed=3)
    assert first.orders == second.orders


def _runaway_clock(monkeypatch: pytest.MonkeyPatch) -> itertools.count:
    """time.perf_counter jumps a day per call from now on; returns the call counter."""
    ticks = itertools.count()
    monkeypatch.setattr(time, "perf_counter", lambda: 86_400.0 * next(ticks))
    return ticks


@pytest.mark.parametrize("visits, speeds", [
    (40, (1.0,)),  # one vehicle: iterated local search
    (30, (1.0, 1.5, 2.0)),  # several: OR-Tools, moves, ruin-and-recreate
    (DECOMPOSE_ABOVE + 10, (1.0, 2.0)),  # decomposition
])
def test_an_iteration_budget_never_decides_by_the_clock(monkeypatch, visits, speeds):
    """Under iterations alone, a Stop whose clock raises and a perf_counter that jumps a day
    per call give the same routes as the real clock: the clock is read for statistics only."""
    problem = _problem(visits, speeds)
    expected = solve_routing(problem, stop=Stop(iterations=300), seed=4)
    ticks = _runaway_clock(monkeypatch)
    routes = solve_routing(problem, stop=Stop(iterations=300, clock=_no_clock), seed=4)
    assert routes.orders == expected.orders and routes.stats.improvement_moves > 0
    assert routes.stats.improvement_moves == expected.stats.improvement_moves
    assert routes.stats.start_makespan == expected.stats.start_makespan
    assert next(ticks) > 1  # the statistics did read the runaway clock


def test_close_enough_iteration_budget_never_decides_by_the_clock(monkeypatch):
    """The close-enough search, too: the same tour with the real and a runaway clock."""
    rng = np.random.default_rng(12)
    centres, radii = rng.uniform(-50, 50, (14, 2)), np.full(14, 2.0)
    expected = solve_close_enough(centres, radii, np.zeros(2), stop=Stop(iterations=3))
    _runaway_clock(monkeypatch)
    tour = solve_close_enough(centres, radii, np.zeros(2),
                              stop=Stop(iterations=3, clock=_no_clock))
    assert tour.order == expected.order and tour.length == expected.length
    assert tour.stats.rounds == expected.stats.rounds
    assert tour.stats.lengths == expected.stats.lengths


def test_no_visits_give_empty_routes():
    """Nothing to visit: empty routes; a fixed end still costs the way there."""
    points = np.array([[0.0, 0.0], [3.0, 4.0]])
    problem = RoutingProblem(cdist(points, points), (), (0, 0), (None, 1), (1.0, 1.0))
    routes = solve_routing(problem, stop=Stop(iterations=1))
    assert routes.orders == ((), ()) and routes.stats.solver == "none"
    np.testing.assert_allclose(routes.times, [0.0, 5.0])


def test_without_improvement_the_first_solution_is_returned():
    """improve=False: OR-Tools' routes as they are, no improvement rounds."""
    problem = _problem(30, (1.0, 2.0))
    routes = solve_routing(problem, stop=Stop(iterations=50), improve=False)
    assert routes.stats.start == "ortools" and routes.stats.improvement_moves == 0
    assert routes.makespan == routes.stats.start_makespan


def test_a_continued_search_never_loses_its_start():
    """Routes continued from an earlier call (`start`) are never longer than it (the search
    keeps its best from the start's orders on), and exact routes come back as they were."""
    problem = _problem(40, (1.0, 2.0))
    first = solve_routing(problem, stop=Stop(iterations=20), seed=1)
    more = solve_routing(problem, stop=Stop(iterations=200), seed=2, start=first)
    assert more.makespan <= first.makespan + 1e-9 and more.stats.start == "continued"
    assert sorted(v for o in more.orders for v in o) == list(problem.visits)
    small = _problem(4, (1.0,))
    exact = solve_routing(small, stop=Stop(iterations=5))
    assert solve_routing(small, stop=Stop(iterations=5), start=exact) is exact
