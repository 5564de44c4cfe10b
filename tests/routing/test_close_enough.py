"""The close-enough TSP: closed tours that touch every disk."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan.routing import solve_close_enough
from tourplan.stop import Stop


def _touches(tour_points: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> bool:
    ring = np.vstack([[0.0, 0.0], tour_points, [0.0, 0.0]])
    a, b = ring[:-1], ring[1:]
    for c, r in zip(centres, radii, strict=True):
        t = np.clip(((c - a) * (b - a)).sum(1) / ((b - a) ** 2).sum(1).clip(1e-300), 0, 1)
        if np.hypot(*(a + t[:, None] * (b - a) - c).T).min() > r * (1 + 1e-6):
            return False
    return True


def test_close_enough_tour_reaches_the_far_disk_and_crosses_the_rest():
    """Disks along a line: the optimal closed tour goes out to the far disk's edge and back
    (2 x 19), touching the nearer disks in passing; every disk is touched."""
    centres = np.array([[20.0, 0.0], [10.0, 0.5], [5.0, -0.5], [15.0, 0.0]])
    radii = np.ones(4)
    tour = solve_close_enough(centres, radii, np.zeros(2), stop=Stop(seconds=1.0))
    assert tour.length == pytest.approx(38.0, rel=1e-6)
    assert _touches(tour.points, centres, radii)


def test_close_enough_on_an_iteration_budget_is_repeatable():
    """With iterations (kick rounds) alone, two runs give the same tour, touching every disk;
    the kicks run are the budget's."""
    rng = np.random.default_rng(10)
    centres = rng.uniform(-50, 50, (16, 2))
    radii = rng.uniform(1.0, 6.0, 16)
    first, second = (solve_close_enough(centres, radii, np.zeros(2), stop=Stop(iterations=4),
                                        seed=2) for _ in range(2))
    assert first.order == second.order and first.length == second.length
    np.testing.assert_array_equal(first.points, second.points)
    assert _touches(first.points, centres, radii)
    assert first.stats.kicks <= 4 and first.stats.routing.solver == "search"


def test_nearest_segments_is_the_distance_to_the_closest_segment():
    """The compiled nearest-segment search against brute force: distances to segments (not
    to their end points), and which segment is nearest."""
    from tourplan.routing.close_enough import _nearest_segments

    rng = np.random.default_rng(5)
    centres = rng.uniform(-10, 10, (40, 2))
    starts, ends = rng.uniform(-10, 10, (7, 2)), rng.uniform(-10, 10, (7, 2))
    gaps, nearest = _nearest_segments(centres, starts, ends)
    t = np.linspace(0.0, 1.0, 20001)
    along = starts[None, :, None, :] + t[None, None, :, None] * (ends - starts)[None, :, None, :]
    brute = np.hypot(*(along - centres[:, None, None, :]).transpose(3, 0, 1, 2)).min(axis=2)
    np.testing.assert_allclose(gaps, brute.min(axis=1), atol=1e-3)
    np.testing.assert_array_equal(nearest, brute.argmin(axis=1))
