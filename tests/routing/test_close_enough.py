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
        if np.hypot(*(a + t[:, None] * (b - a) - c).T).min() > r * (1 + 1e-6) + 1e-9:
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
    """With iterations (ruin-and-recreate rounds) alone, two runs give the same tour,
    touching every disk; the rounds run are the budget's."""
    rng = np.random.default_rng(10)
    centres = rng.uniform(-50, 50, (16, 2))
    radii = rng.uniform(1.0, 6.0, 16)
    first, second = (solve_close_enough(centres, radii, np.zeros(2), stop=Stop(iterations=4),
                                        seed=2) for _ in range(2))
    assert first.order == second.order and first.length == second.length
    np.testing.assert_array_equal(first.points, second.points)
    assert _touches(first.points, centres, radii)
    assert first.stats.rounds <= 4 and first.stats.routing.solver == "search"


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


def test_only_the_changed_runs_are_solved_again():
    """A position keeps its turning point when its disk has the same two neighbours as before
    (the depot counts as -1 at both ends); a swap and an appended disk each give one run,
    widened by the margin and clipped to the order."""
    from tourplan.routing.close_enough import _changed_runs

    before = np.arange(10)
    assert _changed_runs(before, before, 2) == []
    swapped = before.copy()
    swapped[[4, 5]] = swapped[[5, 4]]  # 3..6 change neighbours: positions 3-6, widened by 1
    assert _changed_runs(swapped, before, 1) == [(2, 8)]
    assert _changed_runs(np.r_[before, 10], before, 3) == [(6, 11)]
    assert _changed_runs(np.r_[0, 1, 5, 6, 7], np.arange(8), 0) == [(1, 3)]


@pytest.mark.parametrize("seed", range(4))
def test_dropping_turning_points_keeps_every_disk_touched(seed):
    """`_drop_passed` cuts out turning points only while every disk the tour touched is still
    touched; a turning point off the straight line to a farther disk is cut when that line
    touches its disk."""
    from tourplan.geometry import shortest_through_disks
    from tourplan.routing.close_enough import _drop_passed

    rng = np.random.default_rng(seed)
    centres = rng.uniform(-40, 40, (25, 2))
    radii = rng.uniform(0.0, 12.0, 25)
    order = rng.permutation(25)
    points = shortest_through_disks(np.zeros(2), centres[order], radii[order], np.zeros(2))
    keep = _drop_passed(centres, radii, np.zeros(2), order, points)
    assert _touches(points[keep], centres, radii)
    # Out to (19.5, 0) and back, via (10, 3): the chord from the depot passes (10, 0) within 5.
    detour = np.array([[10.0, 3.0], [19.5, 0.0]])
    lone = _drop_passed(np.array([[10.0, 0.0], [20.0, 0.0]]), np.array([5.0, 1.0]),
                        np.zeros(2), np.arange(2), detour)
    assert lone.tolist() == [False, True]


@pytest.mark.parametrize("seed", range(3))
def test_best_point_of_a_disk_is_the_shortest_way_through_it(seed):
    """`_best_point` against a dense sampling of the circle: never longer than the shortest
    sampled way a -> p -> b (within the sampling's error), always inside the disk, and on the
    segment itself where the segment touches the disk."""
    from tourplan.routing.disk_rounds import _best_point

    rng = np.random.default_rng(seed)
    angles = np.linspace(0.0, 2 * np.pi, 200001)
    for _ in range(50):
        a, b, c = rng.uniform(-20, 20, (3, 2))
        r = rng.uniform(0.1, 8.0)
        p = np.array(_best_point(*a, *b, *c, r, 40))
        assert np.hypot(*(p - c)) <= r
        via = np.hypot(*(p - a)) + np.hypot(*(b - p))
        ring = c + r * np.c_[np.cos(angles), np.sin(angles)]
        sampled = (np.hypot(*(ring - a).T) + np.hypot(*(b - ring).T)).min()
        shortest = np.hypot(*(b - a)) if _touches_segment(a, b, c, r) else sampled
        assert via <= shortest + 1e-6 * r


def _touches_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: float) -> bool:
    t = np.clip(np.dot(c - a, b - a) / max(np.dot(b - a, b - a), 1e-300), 0, 1)
    return bool(np.hypot(*(a + t * (b - a) - c)) <= r)


@pytest.mark.parametrize("seed", range(4))
def test_ruin_and_recreate_rounds_keep_every_disk_touched(seed):
    """From a tour through the centres, `disk_rounds` returns a best tour that touches every
    disk and is no longer than where it started; the same state gives the same tour."""
    from scipy.spatial import cKDTree

    from tourplan.routing.disk_rounds import disk_rounds
    from tourplan.routing.local_search import seed_state

    rng = np.random.default_rng(seed)
    n = 40
    centres = rng.uniform(-50, 50, (n, 2))
    radii = rng.uniform(0.0, 15.0, n)
    radii[:3] = 0.0  # points to visit
    near = cKDTree(centres).query(centres, k=8)[1].astype(np.int64)

    def run() -> tuple[np.ndarray, np.ndarray, float]:
        ring, ids = np.zeros((n + 2, 2)), np.full(n + 2, -1, dtype=np.int64)
        ring[1:n + 1], ids[1:n + 1] = centres, np.arange(n)
        best_ring, best_ids = ring.copy(), ids.copy()
        _, size, length = disk_rounds(centres, radii, near, ring, ids, n + 2, 300, 0.01,
                                      best_ring, best_ids, n + 2, seed_state(seed))
        return best_ring[:size], best_ids[:size], length

    start = float(np.hypot(*np.diff(np.vstack([[0, 0], centres, [0, 0]]), axis=0).T).sum())
    ring, ids, length = run()
    assert ids[0] == ids[-1] == -1 and len(set(ids[1:-1].tolist())) == len(ids) - 2
    assert length <= start and length < 0.9 * start
    assert length == pytest.approx(float(np.hypot(*np.diff(ring, axis=0).T).sum()))
    assert _touches(ring[1:-1], centres, radii)
    again = run()
    np.testing.assert_array_equal(ring, again[0])
    assert length == again[2]


def test_disks_that_all_hold_the_depot_need_no_tour():
    """Every disk holds the depot: the tour never leaves it (length 0); this crashed the
    re-ordering of an order that dropping had left empty."""
    rng = np.random.default_rng(3)
    centres = rng.uniform(-10, 10, (12, 2))
    centres[:4] = centres[0]  # coincident centres too
    tour = solve_close_enough(centres, np.full(12, 50.0), np.zeros(2), stop=Stop(iterations=20))
    assert tour.length == pytest.approx(0.0, abs=1e-9)
    assert _touches(tour.points, centres, np.full(12, 50.0))
