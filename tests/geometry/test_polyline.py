"""Polylines: lengths and circle sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tourplan.geometry import CHORD_ANGLE, circle_arc, drop_repeats, path_length, segment_lengths


def test_circle_sampling_meets_the_chord_tolerance():
    """Chords of a sampled arc stay within 1e-3 x radius of it."""
    arc = circle_arc(np.array([1.0, 2.0]), 5.0, 0.3, 2 * math.pi)
    mid = 0.5 * (arc[1:] + arc[:-1])
    sagitta = 5.0 - np.hypot(mid[:, 0] - 1.0, mid[:, 1] - 2.0)
    assert sagitta.max() <= 1e-3 * 5.0 + 1e-12
    assert CHORD_ANGLE == pytest.approx(2 * math.acos(1 - 1e-3))


def test_path_length_of_a_right_triangle_walk():
    """A 3-4 walk is 7 m long; a single point has no length."""
    assert path_length(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])) == pytest.approx(7.0)
    assert path_length(np.array([[1.0, 1.0]])) == 0.0
    assert segment_lengths(np.array([[0.0, 0.0], [0.0, 2.0], [0.0, 2.0]])).tolist() == [2.0, 0.0]


def test_drop_repeats_removes_only_zero_length_segments():
    """Consecutive duplicates go; a point visited twice at different times stays."""
    points = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert drop_repeats(points).tolist() == [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]
