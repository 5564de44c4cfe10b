"""Refinement: turning points in disks, circle sampling, Dubins paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan.refine import (
    CHORD_ANGLE,
    circle_arc,
    dubins_length,
    dubins_path,
    shortest_through_disks,
    tour_path,
)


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


def test_circle_sampling_meets_the_chord_tolerance():
    """Chords of a sampled arc stay within 1e-3 x radius of it."""
    arc = circle_arc(np.array([1.0, 2.0]), 5.0, 0.3, 2 * math.pi)
    mid = 0.5 * (arc[1:] + arc[:-1])
    sagitta = 5.0 - np.hypot(mid[:, 0] - 1.0, mid[:, 1] - 2.0)
    assert sagitta.max() <= 1e-3 * 5.0 + 1e-12
    assert CHORD_ANGLE == pytest.approx(2 * math.acos(1 - 1e-3))


@pytest.mark.parametrize("spread", [10.0, 3.0])
@pytest.mark.parametrize("seed", range(12))
def test_dubins_paths_join_the_poses_and_respect_the_turn_radius(seed, spread):
    """Random poses, far apart and within a few turn radii (where the three-arc words win):
    the sampled path leaves and arrives with the asked headings (within half a chord angle),
    never turns tighter than the radius, is as long as `dubins_length` says, and is no longer
    than a turn-around bound."""
    rng = np.random.default_rng(seed)
    radius = 2.0
    start, end = rng.uniform(-spread, spread, 2), rng.uniform(-spread, spread, 2)
    h0, h1 = rng.uniform(0, 2 * np.pi, 2)
    path = dubins_path(start, h0, end, h1, radius)
    steps = np.diff(path, axis=0)
    lengths = np.hypot(*steps.T)
    assert_allclose(path[0], start)
    assert_allclose(path[-1], end)
    headings = np.arctan2(steps[:, 1], steps[:, 0])

    def angle_gap(a, b):
        return abs((a - b + np.pi) % (2 * np.pi) - np.pi)

    assert angle_gap(headings[0], h0) <= CHORD_ANGLE / 2 + 1e-6
    assert angle_gap(headings[-1], h1) <= CHORD_ANGLE / 2 + 1e-6
    turns = np.abs((np.diff(headings) + np.pi) % (2 * np.pi) - np.pi)
    # A chord of length c on a circle of radius R turns the heading by 2 asin(c / 2R); between
    # a straight part and an arc the turn is half a chord's.
    allowed = 2 * np.arcsin(np.minimum(1.0, np.maximum(lengths[1:], lengths[:-1]) / (2 * radius)))
    assert (turns <= allowed * (1 + 1e-6) + 1e-9).all()
    assert lengths.sum() <= np.hypot(*(end - start)) + 4 * np.pi * radius
    assert lengths.sum() == pytest.approx(float(dubins_length(start, h0, end, h1, radius)),
                                          rel=1e-3)


def test_dubins_length_takes_arrays_of_headings():
    """One call for many trial headings, each as long as its own path."""
    start, end = np.array([0.0, 0.0]), np.array([3.0, 1.0])
    headings = np.linspace(0.0, 2 * np.pi, 9)
    many = dubins_length(start, headings, end, 1.0, 2.0)
    one_by_one = [np.hypot(*np.diff(dubins_path(start, h, end, 1.0, 2.0), axis=0).T).sum()
                  for h in headings]
    assert_allclose(many, one_by_one, rtol=1e-3)


def test_tour_path_with_loiter_circles_the_target():
    """A loiter of 2 pi at a turning point flies a full circle around the target."""
    path = tour_path(np.array([0.0, 0.0]), np.array([[10.0, 0.0]]),
                     [(np.array([12.0, 0.0]), 2.0, 2 * np.pi)])
    ring = path[1:]
    assert_allclose(np.hypot(ring[:, 0] - 12.0, ring[:, 1]), 2.0)
    assert len(ring) >= 2 * np.pi / CHORD_ANGLE
