"""The shortest route through disks: where a vehicle turns."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan.geometry import shortest_through_disks


def test_disk_crossed_by_a_straight_leg_needs_no_turn():
    """A disk lying across the straight line from start to end leaves that line straight."""
    points = shortest_through_disks(np.array([0.0, 0.0]), np.array([[5.0, 1.0]]),
                                    np.array([2.0]), np.array([10.0, 0.0]))
    length = np.hypot(*points[0]) + np.hypot(*(points[0] - [10.0, 0.0]))
    assert length == pytest.approx(10.0, rel=1e-7)
    assert np.hypot(*(points[0] - [5.0, 1.0])) <= 2.0


def test_overlapping_disks_are_crossed_in_one_straight_leg():
    """A row of overlapping disks beside the line start-end costs no detour at all."""
    centres = np.c_[np.linspace(1, 9, 9), np.full(9, 0.8)]
    points = shortest_through_disks(np.array([0.0, 0.0]), centres, np.full(9, 1.0),
                                    np.array([10.0, 0.0]))
    route = np.vstack([[0.0, 0.0], points, [10.0, 0.0]])
    assert np.hypot(*np.diff(route, axis=0).T).sum() == pytest.approx(10.0, rel=1e-7)


def test_turning_point_on_the_circle_satisfies_the_reflection_law():
    """Off the straight line, the best point is on the circle with equal angles to both legs
    about the normal (the optimality condition); the route is shorter than via the centre."""
    start, end = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    centre, radius = np.array([5.0, 6.0]), np.array([2.0])
    p = shortest_through_disks(start, centre[None], radius, end)[0]
    assert np.hypot(*(p - centre)) == pytest.approx(2.0)
    normal = (p - centre) / 2.0
    to_a, to_b = (start - p) / np.hypot(*(start - p)), (end - p) / np.hypot(*(end - p))
    assert np.dot(to_a, normal) == pytest.approx(np.dot(to_b, normal))
    assert_allclose(p, [5.0, 4.0], atol=1e-7)


def test_free_end_stops_on_the_last_disk():
    """With no end point the last turning point is the nearest point of the last disk."""
    points = shortest_through_disks(np.array([0.0, 0.0]), np.array([[10.0, 0.0]]),
                                    np.array([3.0]))
    assert_allclose(points[0], [7.0, 0.0])
