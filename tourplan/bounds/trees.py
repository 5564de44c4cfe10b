"""How far the fleet must fly in all to touch every disk: trees over gap distances.

Nodes: one root (all starts merged), the targets, and the fixed ends. Edge weights are lower
bounds on the path between two nodes: gap(i, j) = max(0, |c_i - c_j| - R_i - R_j) between
disks, min_v |s_v - c_j| - R_j from the root (a path from any start), |c_j - e| - R_j to an
end. Give each target the first moment some vehicle touches its disk; each vehicle then
visits its targets in an order, and its path is at least the sum of the edge weights
root -> j1 -> j2 -> ... (-> its end). These paths form a spanning tree of the nodes (a union of
paths from one root is acyclic and connected) in which every target has degree <= 2, every
end degree 1 and the root degree <= m (the number of vehicles). So sum_v L_v, at most
T sum_v V_v, is at least
- the minimum spanning tree weight (no degree limits), and at least
- the Lagrangian (Held-Karp) value for any multipliers lam >= 0: the spanning tree minimum of
  w_uv + lam_u + lam_v, less sum_v lam_v b_v (b: the degree limits). For the tree of the
  paths, sum lam_v (deg_v - b_v) <= 0, so its weight is at least that minimum less the sum.
- Without a dense matrix: each target's two incident edges go to distinct nodes, each edge is
  counted from both of its target ends, and only the last targets of free-end paths (one per
  such vehicle at most) have degree 1. So sum_v L_v >= 1/2 (sum_j (a_j + b_j) - the largest
  m_free of the b_j), with a_j <= b_j the two smallest weights at j.
Larger radii (larger T) give smaller weights, so every such requirement weakens as T grows.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial import cKDTree

from ..mission import Mission

__all__ = ["PathGraph"]

_NEIGHBOURS = 8  # exact neighbours per target in the sparse bound; farther ones are bounded


class PathGraph:
    """Gap weights between root, targets and fixed ends of one mission (the radii vary)."""

    def __init__(self, mission: Mission, *, dense: bool) -> None:
        self.centres = np.asarray(mission.positions)
        starts = np.array([v.start for v in mission.vehicles])
        self.ends = np.array([v.end for v in mission.vehicles if v.end is not None]
                             ).reshape(-1, 2)
        self.vehicles = len(mission.vehicles)
        self.free_ends = sum(v.end is None for v in mission.vehicles)
        n, e = len(self.centres), len(self.ends)
        self.root_distance = _distances(self.centres, starts).min(axis=1)
        self.end_distance = _distances(self.centres, self.ends)  # (n, e)
        self.budgets = np.concatenate([[self.vehicles], np.full(n, 2.0), np.ones(e)])
        self.distances: np.ndarray | None = None
        if dense:
            points = np.vstack([starts[:1], self.centres, self.ends])
            distances = _distances(points, points)
            distances[0, 1:n + 1] = distances[1:n + 1, 0] = self.root_distance
            if e:
                root_end = _distances(self.ends, starts).min(axis=1)
                distances[0, n + 1:] = distances[n + 1:, 0] = root_end
            self.distances = distances

    @property
    def size(self) -> int:
        return len(self.budgets)

    def weights(self, radii: np.ndarray) -> np.ndarray:
        """The dense (N, N) gap weights for target radii `radii`."""
        assert self.distances is not None
        node_radii = np.concatenate([[0.0], radii, np.zeros(len(self.ends))])
        return np.maximum(0.0, self.distances - node_radii[:, None] - node_radii[None, :])

    def neighbour_bound(self, radii: np.ndarray) -> float:
        """1/2 (sum_j (a_j + b_j) - the largest m_free b_j), from a KD-tree: the exact gaps to
        the nearest centres, and |c - c'| - R_max - R_j for all farther ones."""
        n = len(self.centres)
        candidates = [self.root_distance - radii, *(self.end_distance - radii[:, None]).T]
        if n > 1:
            count = min(n - 1, _NEIGHBOURS)
            near, index = cKDTree(self.centres).query(self.centres, k=count + 1)
            near, index = near[:, 1:], index[:, 1:]
            candidates += list((near - radii[:, None] - radii[index]).T)
            if count < n - 1:
                farther = near[:, -1] - radii.max() - radii
                candidates += [farther, farther]  # at least two more nodes lie that far
        if len(candidates) < 2:
            candidates.append(np.full(n, np.inf))
        two = np.partition(np.maximum(0.0, np.column_stack(candidates)), 1, axis=1)[:, :2]
        second = np.sort(np.where(np.isfinite(two[:, 1]), two[:, 1], 0.0))
        dropped = second[len(second) - self.free_ends:].sum() if self.free_ends else 0.0
        return 0.5 * (two[:, 0].sum() + second.sum() - dropped)


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])


def spanning_tree(weights: np.ndarray, penalties: np.ndarray) -> tuple[float, np.ndarray]:
    """Minimum spanning tree of w_uv + p_u + p_v (scipy's sparse-graph MST): its weight and
    every node's degree. scipy reads a zero as a missing edge, so a constant c is added to
    every edge first: every spanning tree has N - 1 edges, so the minimum is the same tree
    and its weight drops by exactly c (N - 1)."""
    size = len(weights)
    if size < 2:
        return 0.0, np.zeros(size)
    shifted = weights + penalties[:, None] + penalties[None, :]
    offset = 1.0 + float(np.abs(shifted).max())
    shifted += offset
    np.fill_diagonal(shifted, 0.0)
    tree = minimum_spanning_tree(shifted).tocoo()
    degrees = np.bincount(tree.row, minlength=size) + np.bincount(tree.col, minlength=size)
    total = float(tree.data.sum()) - offset * (size - 1)
    return total, degrees.astype(float)
