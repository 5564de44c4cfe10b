"""The routing problem, route times and the typed statistics."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from tourplan.routing import RoutingProblem, route_times, solve_routing
from tourplan.stop import Stop


def test_route_times_stop_at_a_free_end_and_count_service():
    """A free end has no last leg; a fixed end has; service metres are flown at speed."""
    points = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    problem = RoutingProblem(cdist(points, points), (1, 2), (0, 0), (None, 0), (1.0, 2.0),
                             service=np.array([0.0, 1.0, 0.0]))
    np.testing.assert_allclose(route_times(problem, [[1, 2], [1, 2]]), [8.0, 13.0 / 2.0])
    np.testing.assert_allclose(route_times(problem, [[], []]), [0.0, 0.0])


@pytest.mark.parametrize("distances, starts, ends, speeds", [
    (np.ones((2, 3)), (0,), (None,), (1.0,)),
    (np.array([[0.0, -1.0], [1.0, 0.0]]), (0,), (None,), (1.0,)),
    (np.array([[0.0, np.inf], [1.0, 0.0]]), (0,), (None,), (1.0,)),
    (np.zeros((2, 2)), (0, 1), (None,), (1.0, 1.0)),
    (np.zeros((2, 2)), (), (), ()),
])
def test_bad_problems_are_rejected(distances, starts, ends, speeds):
    """Non-square, negative or infinite distances and mismatched fleets raise ValueError."""
    with pytest.raises(ValueError):
        RoutingProblem(distances, (1,), starts, ends, speeds)


def test_stats_are_typed_and_serialise_to_json():
    """Routes.stats is a frozen dataclass whose to_dict() is plain JSON (wall_s, one spelling)."""
    points = np.random.default_rng(4).uniform(0, 10, (20, 2))
    problem = RoutingProblem(cdist(points, points), tuple(range(2, 20)), (0, 1), (0, 1),
                             (1.0, 1.0))
    routes = solve_routing(problem, stop=Stop(iterations=20))
    with pytest.raises(AttributeError):
        routes.stats.makespan = 0.0  # type: ignore[misc]
    record = json.loads(json.dumps(routes.stats.to_dict()))
    assert record["solver"] == "search" and record["start"] == "ortools"
    assert record["makespan"] == pytest.approx(routes.makespan)
    assert record["wall_s"] >= 0 and record["ortools"]["wall_s"] >= 0
    assert record["improvement_moves"] > 0 and record["decomposed"] is False
