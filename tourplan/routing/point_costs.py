"""Distances computed from coordinates when asked, for problems too large for a matrix.

A `PointCosts` stands in for a routing problem's (N, N) distance matrix: entry (i, j) is
max(0, |p_i - p_j| - o_i - o_j), the close-enough cost between two disks whose radii were
shrunk to the offsets o (o = 0: plain Euclidean distances). Indexing it with integer arrays
(broadcast as numpy does, so `costs[np.ix_(a, b)]` is the dense block) computes just those
entries; nothing of size N x N is ever formed. An infinite offset makes a node at distance 0
from every other: the virtual free end of `NodePaths`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["PointCosts"]


class PointCosts:
    """Close-enough costs between N points, entry by entry (see the module docstring)."""

    def __init__(self, points: np.ndarray, offsets: np.ndarray | None = None) -> None:
        points = np.ascontiguousarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or not np.isfinite(points).all():
            raise ValueError("points must be a finite (N, 2) array")
        offsets = (np.zeros(len(points)) if offsets is None
                   else np.ascontiguousarray(offsets, dtype=float))
        if offsets.shape != (len(points),) or np.isnan(offsets).any() or (offsets < 0).any():
            raise ValueError("offsets must be (N,) and non-negative")
        self.points, self.offsets = points, offsets
        self.shape = (len(points), len(points))

    def __len__(self) -> int:
        return len(self.points)

    def __getitem__(self, index: Any) -> Any:
        i, j = (np.asarray(x) for x in index)
        dx, dy = self.points[i, 0] - self.points[j, 0], self.points[i, 1] - self.points[j, 1]
        gap = np.sqrt(dx * dx + dy * dy)  # as the compiled search computes it, to the bit
        with np.errstate(invalid="ignore"):  # inf - inf only between a virtual node and itself
            cost = np.maximum(0.0, gap - self.offsets[i] - self.offsets[j])
        return np.where(i == j, 0.0, cost) if cost.ndim else float(0.0 if i == j else cost)

    def subset(self, nodes: np.ndarray) -> PointCosts:
        """The costs among `nodes` only, renumbered 0..len(nodes)-1."""
        nodes = np.asarray(nodes, dtype=int)
        return PointCosts(self.points[nodes], self.offsets[nodes])

    def with_virtual(self) -> PointCosts:
        """These costs and one more node, N, at distance 0 from every node."""
        return PointCosts(np.vstack([self.points, np.zeros((1, 2))]),
                          np.r_[self.offsets, np.inf])

    def dense(self) -> np.ndarray:
        """The whole matrix (for pieces small enough for OR-Tools or an exact search)."""
        index = np.arange(len(self))
        return self[np.ix_(index, index)]

    def neighbours(self, nodes: np.ndarray, width: int) -> np.ndarray:
        """For each of `nodes`, `width` others of `nodes` in order of cost (as positions in
        `nodes`), as a dense matrix's argsort would give them: a virtual node first (it is at
        distance 0), then candidates found by a KD-tree on the points (twice as many as
        needed, since offsets reorder them) ranked by their cost."""
        nodes = np.asarray(nodes, dtype=int)
        finite = np.isfinite(self.offsets[nodes])
        real, virtual = np.flatnonzero(finite), np.flatnonzero(~finite)
        width = min(width, len(nodes) - 1)
        query = min(len(real), 2 * width + 1)
        if width <= 0 or query == 0:
            return np.zeros((len(nodes), max(width, 0)), dtype=np.int64)
        _, found = cKDTree(self.points[nodes[real]]).query(self.points[nodes], k=query)
        found = real[np.asarray(found).reshape(len(nodes), query)]
        cost = self[nodes[:, None], nodes[found]]
        cost[found == np.arange(len(nodes))[:, None]] = np.inf  # not its own neighbour
        ranked = np.take_along_axis(found, np.argsort(cost, axis=1, kind="stable"), axis=1)
        ranked = ranked[:, :max(0, query - 1)]  # the last column may be the node itself
        ranked = np.hstack([np.broadcast_to(virtual, (len(nodes), len(virtual))), ranked])
        return np.ascontiguousarray(ranked[:, :width], dtype=np.int64)
