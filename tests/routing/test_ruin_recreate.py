"""The min-max improvement phase: moves off the longest route and ruin-and-recreate."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, improve_min_max, route_times, ruin_recreate
from tourplan.routing.insertion import insertion_routes
from tourplan.routing.local_search import seed_state
from tourplan.routing.problem import NodePaths
from tourplan.stop import Stop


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


def _thresholds(monkeypatch, iterations: int) -> list[float]:
    """The thresholds of every ruin-and-recreate round on a 20-visit, 2-vehicle problem with
    a stall of 60 rounds and cycles of 40 (the module's counts shrunk to fit a test)."""
    monkeypatch.setattr(ruin_recreate, "_STALL_BASE", 60)
    monkeypatch.setattr(ruin_recreate, "_STALL_PER_VISIT", 0)
    monkeypatch.setattr(ruin_recreate, "_CYCLE_BASE", 40)
    monkeypatch.setattr(ruin_recreate, "_CYCLE_PER_VISIT", 0)
    seen: list[float] = []
    original = ruin_recreate._RuinRecreate.round

    def spy(self, threshold: float) -> bool:
        seen.append(threshold)
        return original(self, threshold)

    monkeypatch.setattr(ruin_recreate._RuinRecreate, "round", spy)
    points = np.vstack([[[0, 0], [0, 0]], np.random.default_rng(3).uniform(-10, 10, (20, 2))])
    problem = RoutingProblem(cdist(points, points), tuple(range(2, 22)), (0, 1), (0, 1),
                             (1.0, 1.0))
    improve_min_max(problem, insertion_routes(problem), stop=Stop(iterations=iterations))
    return seen


def test_a_stalled_descent_goes_on_in_cycles_until_four_bring_nothing(monkeypatch):
    """Once 60 rounds bring no new best, the budget left is spent in cycles of 40 rounds
    whose thresholds fall from 30 % and from 5 % in turn; the search ends by itself after
    four fruitless cycles, long before its 100,000 iterations."""
    seen = _thresholds(monkeypatch, 100_000)
    assert len(seen) < 100_000
    descent = next(i for i, t in enumerate(seen) if t > ruin_recreate._THRESHOLD)
    cycles = np.reshape(seen[descent:], (-1, 40))  # whole cycles: none was cut short
    assert len(cycles) >= 4
    assert np.allclose(cycles[:, 0] / (1 - 1 / 40), [(0.3, 0.05)[c % 2]
                                                     for c in range(len(cycles))])
    assert np.all(np.diff(cycles, axis=1) < 0) and np.allclose(cycles[:, -1], 0.0)


def test_a_budget_the_descent_fills_has_no_cycles(monkeypatch):
    """A budget that ends before the descent stalls is the descent alone (as in the
    planner's rungs): every threshold at most 5 %, one per iteration."""
    seen = _thresholds(monkeypatch, 50)
    assert len(seen) == 50 and max(seen) <= ruin_recreate._THRESHOLD


def test_the_compiled_round_is_the_python_round():
    """On a dense matrix the round runs compiled (`compiled_round`); from the same start and
    seed it finds the very orders the Python round (the one `PointCosts` use) finds, with
    service times, mixed speeds, closed and free ends, and leaves the random state alike."""
    for trial in range(3):
        rng = np.random.default_rng(trial)
        n, m = 30 + 10 * trial, 2 + trial
        points = np.vstack([rng.uniform(0, 100, (m, 2)), rng.uniform(0, 100, (n, 2))])
        problem = RoutingProblem(cdist(points, points), tuple(range(m, m + n)),
                                 tuple(range(m)), tuple(range(m)) if trial % 2 else (None,) * m,
                                 tuple(1.0 + 0.5 * (v % 2) for v in range(m)),
                                 service=rng.uniform(0, 3, m + n))
        paths, start = NodePaths(problem), insertion_routes(problem)
        compiled = ruin_recreate._MatrixRuinRecreate(paths, start, seed_state(trial))
        python = ruin_recreate._PointRuinRecreate(paths, start, seed_state(trial))
        for k in range(1000):
            assert compiled.round(0.05 * (1 - k / 1000)) == python.round(0.05 * (1 - k / 1000))
        assert compiled.best_orders == python.best_orders
        assert np.isclose(compiled.best_key[0], python.best_key[0], rtol=1e-12)
        assert compiled.state == python.state
