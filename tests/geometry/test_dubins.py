"""Dubins curves: poses joined within the turn radius."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan.geometry import CHORD_ANGLE, dubins_length, dubins_path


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
