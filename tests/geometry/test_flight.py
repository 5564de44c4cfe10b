"""The flown path: loiters and turns through the turning points."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from tourplan.geometry import CHORD_ANGLE, tour_path


def test_tour_path_with_loiter_circles_the_target():
    """A loiter of 2 pi at a turning point flies a full circle around the target."""
    path = tour_path(np.array([0.0, 0.0]), np.array([[10.0, 0.0]]),
                     [(np.array([12.0, 0.0]), 2.0, 2 * np.pi)])
    ring = path[1:]
    assert_allclose(np.hypot(ring[:, 0] - 12.0, ring[:, 1]), 2.0)
    assert len(ring) >= 2 * np.pi / CHORD_ANGLE
