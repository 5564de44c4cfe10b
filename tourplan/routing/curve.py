"""A first tour through very many points: their order along a Hilbert curve.

Cheapest insertion is O(N^2) and OR-Tools needs a dense matrix; the Hilbert order needs a
sort (O(N log N)) and is a fair start for 2-opt and Or-opt on neighbour lists: nearby points
on the curve are nearby in the plane, so the tour has few long legs to untangle.
"""

from __future__ import annotations

import numpy as np

from .local_search import optimise_route
from .problem import NodePaths, RoutingProblem

__all__ = ["hilbert_order", "curve_route"]

_LEVELS = 16  # the curve fills a 2^16 x 2^16 grid over the points' bounding box


def hilbert_order(points: np.ndarray) -> np.ndarray:
    """Indices of `points` (N, 2) in the order the Hilbert curve over their bounding box
    passes them (ties, points in one grid cell, by index)."""
    points = np.asarray(points, dtype=float)
    if len(points) == 0:
        return np.zeros(0, dtype=int)
    low, span = points.min(axis=0), np.ptp(points, axis=0).max()
    side = 2**_LEVELS
    cells = (np.zeros(points.shape, dtype=np.int64) if span == 0 else
             np.minimum(((points - low) / span * side).astype(np.int64), side - 1))
    x, y = cells[:, 0].copy(), cells[:, 1].copy()
    key = np.zeros(len(points), dtype=np.int64)
    s = side // 2
    while s > 0:  # the classic xy -> d conversion, for all points at once
        rx = (x & s) > 0
        ry = (y & s) > 0
        key += s * s * ((3 * rx) ^ ry)
        flip = ~ry
        mirror = flip & rx
        x[mirror], y[mirror] = side - 1 - x[mirror], side - 1 - y[mirror]
        x[flip], y[flip] = y[flip], x[flip].copy()
        s //= 2
    return np.argsort(key, kind="stable")


def curve_route(problem: RoutingProblem) -> list[int]:
    """One vehicle's route through all of a problem's visits: the Hilbert order of their
    points, then 2-opt and Or-opt on neighbour lists to a local optimum. The problem's costs
    must be `PointCosts` (a dense matrix has no points)."""
    paths = NodePaths(problem)
    visits = np.asarray(problem.visits, dtype=int)
    order = visits[hilbert_order(problem.distances.points[visits])]
    return optimise_route(paths, 0, order.tolist())
