"""Cold starts: ranked visiting orders, and grids that reach into small disks."""

from __future__ import annotations

import numpy as np

from tourplan.baseline import candidate_orders
from tourplan.baseline.starts import place_nodes


def test_candidate_orders_are_ranked_and_distinct(two_targets):
    """All orders of a tiny one-vehicle mission, best first by the cheap estimate."""
    orders = candidate_orders(two_targets, 5)
    assert sorted(orders) == [((0, 1),), ((1, 0),)]
    assert orders[0] == ((0, 1),)


def test_nodes_crowd_around_a_poorly_visible_target():
    """A target of pass radius 0.4 on a 40-long path of 20 intervals (step 2): nodes are put
    at 0, +-0.4 and +-0.8 along the path from where it passes the target (2 mm from the
    corner)."""
    points = np.array([[0.0, 0.0], [21.0, 0.2], [40.0, 0.0]])
    placed, length, grid = place_nodes(points, 20, corners=False,
                                       focus=np.array([[21.0, 0.0, 0.4]]))
    assert len(placed) == 21 and np.isclose(grid.sum(), 1.0)
    near = np.sort(np.abs(np.hypot(*(placed - [21.0, 0.2]).T)))
    assert np.allclose(near[:5], [0.0, 0.4, 0.4, 0.8, 0.8], atol=3e-3)
    plain, _, _ = place_nodes(points, 20, corners=False)
    assert np.hypot(*(plain - [21.0, 0.2]).T).min() > 0.5  # equal spacing cuts the corner


def test_well_visible_targets_keep_the_equal_grid():
    """A pass radius above a grid step adds no node: the grid is the equal one."""
    points = np.array([[0.0, 0.0], [40.0, 0.0]])
    _, _, grid = place_nodes(points, 20, corners=False, focus=np.array([[20.0, 1.0, 3.0]]))
    assert np.allclose(grid, 1 / 20)
