"""How far the fleet must fly in all to touch every disk: trees over gap distances.

Nodes: one root (all starts merged), the targets, and the fixed ends. Edge weights are lower
bounds on the path between two nodes: gap(i, j) = max(0, |c_i - c_j| - R_i - R_j) between
disks, min_v |s_v - c_j| - R_j from the root (a path from any start), |c_j - e| - R_j to an
end. Give each target to one vehicle whose path touches its disk (the first to, say); each
vehicle's targets, in the order its path first touches them, then bound its path: it is at
least the sum of the edge weights root -> j1 -> j2 -> ... (-> its end). These paths form a
spanning tree of the nodes (a union of paths from one root is acyclic and connected) in
which every target has degree <= 2, every end degree 1 and the root degree <= m (the number
of vehicles). So sum_v L_v, at most T sum_v V_v, is at least
- the minimum spanning tree weight (no degree limits), and at least
- the Lagrangian (Held-Karp) value. Join the last target of each free-end path to a terminal
  Z by a free edge (z_j = 1): then every target has tree degree + z_j = 2 exactly, every end
  degree 1, the root degree <= m, and sum_j z_j <= m_free. For multipliers of any sign on the
  equalities and lam_root >= 0, the tree of the paths weighs at least
  min_tree sum (w_uv + lam_u + lam_v) + min_z sum_j lam_j z_j - 2 sum_j lam_j - sum_e lam_e
  - m lam_root, where min_z takes the m_free most negative target multipliers (if negative).
- Without a dense matrix: each target's two incident edges go to distinct nodes, each edge is
  counted from both of its target ends, and only the last targets of free-end paths (one per
  such vehicle at most) have degree 1. So sum_v L_v >= 1/2 (sum_j (a_j + b_j) - the largest
  m_free of the b_j), with a_j <= b_j the two smallest weights at j.
End-end edges are never in these paths (an end's one edge goes to its vehicle's last target,
or to the root when the vehicle is given no target), so they are left out.

Every vehicle used. When the vehicles are alike (one start, one end or all free ends, one speed)
and there are at least m targets, some paths finishing by T touch every disk with every vehicle
given at least one target: while a vehicle v has none, some u has two or more (pigeonhole);
give v one of them, j, flown as start -> p_j (-> end), where p_j is where u's path first
touches disk j. That is no longer than u's path (the same start and end), so at most V T, and
u keeps its path and its other targets. Then the root has degree exactly m, no end is joined
to the root, and sum_j z_j = m_free exactly: the root's multiplier takes any sign and min_z
takes the m_free smallest target multipliers whatever their sign. The bound becomes the
shortest total of m non-empty paths instead of the shortest single path, which one vehicle
could fly alone (measured on eil51 m = 3 at the smallest k of suite i: see benchmarks/notes.md).
Larger radii (larger T) give smaller weights, so every such requirement weakens as T grows.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..mission import Mission

__all__ = ["PathGraph", "PolyakSteps", "held_karp_bound", "spanning_tree"]

_NEIGHBOURS = 8  # exact neighbours per target in the sparse bound; farther ones are bounded
_CYCLE_AIM = 1.05  # Polyak steps aim this far above the best 1-tree value so far
_CYCLE_PATIENCE = 20  # 1-tree steps without improvement before the step is halved
_CYCLE_SMALLEST_STEP = 1e-4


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
        alike = len({(v.start, v.end, v.speed) for v in mission.vehicles}) == 1
        self.all_used = alike and n >= self.vehicles
        self.root_distance = _distances(self.centres, starts).min(axis=1)
        self.end_distance = _distances(self.centres, self.ends)  # (n, e)
        self.budgets = np.concatenate([[self.vehicles], np.full(n, 2.0), np.ones(e)])
        self.targets = slice(1, n + 1)
        self.distances: np.ndarray | None = None
        if dense:
            points = np.vstack([starts[:1], self.centres, self.ends])
            distances = _distances(points, points)
            distances[0, 1:n + 1] = distances[1:n + 1, 0] = self.root_distance
            if e:
                root_end = np.inf if self.all_used else _distances(self.ends, starts).min(axis=1)
                distances[0, n + 1:] = distances[n + 1:, 0] = root_end
                distances[n + 1:, n + 1:] = np.inf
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

    def project(self, multipliers: np.ndarray) -> None:
        """Keep the root's multiplier >= 0 where its degree limit is an inequality."""
        if not self.all_used:
            multipliers[0] = max(0.0, multipliers[0])

    def lagrangian(self, weights: np.ndarray, multipliers: np.ndarray
                   ) -> tuple[float, np.ndarray]:
        """The Lagrangian value for `multipliers` (`project`ed) and a subgradient: tree
        degree + z - budget per node."""
        total, degrees = spanning_tree(weights, multipliers)
        on_targets = multipliers[self.targets]
        chosen = np.zeros(len(on_targets))
        if self.free_ends:
            lowest = np.argsort(on_targets)[:self.free_ends]
            chosen[lowest if self.all_used else lowest[on_targets[lowest] < 0.0]] = 1.0
        degrees[self.targets] += chosen
        value = total + float(on_targets @ chosen) - float(multipliers @ self.budgets)
        return value, degrees - self.budgets


def held_karp_bound(weights: np.ndarray, *, iterations: int = 1000) -> float:
    """A lower bound on the cost of every Hamiltonian cycle on symmetric `weights` (n x n):
    the best Lagrangian 1-tree value over at most `iterations` subgradient steps (Held and
    Karp 1971).

    A 1-tree is a spanning tree of nodes 1..n-1 plus two edges from node 0; a Hamiltonian
    cycle is one in which every node has degree 2. So for any penalties p (any sign) a
    cycle's cost is sum over its edges of (w_uv + p_u + p_v) - 2 sum p, at least the least
    1-tree under the penalised weights minus 2 sum p. Every iterate is therefore a bound,
    with no triangle inequality needed; the best is returned. Steps: p += t (degree - 2),
    Polyak t towards 5 % above the best value so far, halved after stalls. Each is one
    O(n^2) spanning tree (`spanning_tree`). n = 2: the cycle is the edge twice; n < 2: 0."""
    weights = np.asarray(weights, dtype=float)
    n = len(weights)
    if n < 3:
        return 2.0 * float(weights[0, 1]) if n == 2 else 0.0
    rest = np.ascontiguousarray(weights[1:, 1:])
    penalties = np.zeros(n)
    ascent = PolyakSteps(aim=_CYCLE_AIM, patience=_CYCLE_PATIENCE)
    for _ in range(iterations):
        value, degrees = _one_tree(weights, rest, penalties)
        ascent.record(value)
        if ascent.scale < _CYCLE_SMALLEST_STEP:
            break
        slack = degrees - 2.0
        norm = float(slack @ slack)
        if norm == 0.0:
            break  # the 1-tree is a cycle: the optimum itself
        penalties += ascent.step(value, ascent.best, norm) * slack
    return float(ascent.best)


class PolyakSteps:
    """The step of a subgradient ascent on a Lagrangian bound (Held and Karp): Polyak's,
    towards `aim` x a target value, its scale halved after `patience` steps without a new
    best value (every iterate is a bound, so the ascent need not be monotone)."""

    def __init__(self, *, aim: float, patience: int) -> None:
        self.aim, self.patience = aim, patience
        self.best, self.scale, self._idle = -math.inf, 2.0, 0

    def record(self, value: float) -> None:
        """One iterate's value: a new best, or one more step without one."""
        if value > self.best:
            self.best, self._idle = value, 0
        else:
            self._idle += 1
            if self._idle >= self.patience:
                self.scale, self._idle = 0.5 * self.scale, 0

    def step(self, value: float, target: float, norm: float) -> float:
        """The multiplier step per unit of subgradient (norm: its squared length, > 0)."""
        return self.scale * (self.aim * target - value) / norm


def _one_tree(weights: np.ndarray, rest: np.ndarray, penalties: np.ndarray
              ) -> tuple[float, np.ndarray]:
    """The least 1-tree under w_uv + p_u + p_v, minus 2 sum p; and every node's degree."""
    total, inner = spanning_tree(rest, penalties[1:])
    joins = weights[0, 1:] + penalties[1:]
    two = np.argpartition(joins, 1)[:2]
    degrees = np.concatenate([[2.0], inner])
    degrees[two + 1] += 1.0
    value = total + float(joins[two].sum()) + 2.0 * penalties[0] - 2.0 * float(penalties.sum())
    return value, degrees


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])


@njit(cache=True)
def spanning_tree(weights: np.ndarray, penalties: np.ndarray) -> tuple[float, np.ndarray]:
    """Minimum spanning tree of w_uv + p_u + p_v on a dense matrix: its weight and every
    node's degree. Prim's O(N^2) scan, compiled: on a complete graph it needs no sorting of
    N^2 edges (scipy's sparse-graph MST took 15 ms at N = 200, this 0.1 ms)."""
    size = len(weights)
    degrees = np.zeros(size)
    if size < 2:
        return 0.0, degrees
    done = np.zeros(size, dtype=np.bool_)
    nearest = np.empty(size)
    parent = np.zeros(size, dtype=np.int64)
    for v in range(size):
        nearest[v] = weights[0, v] + penalties[0] + penalties[v]
    done[0] = True
    total = 0.0
    for _ in range(size - 1):
        u, best = -1, np.inf
        for v in range(size):
            if not done[v] and nearest[v] < best:
                u, best = v, nearest[v]
        done[u] = True
        total += best
        degrees[u] += 1.0
        degrees[parent[u]] += 1.0
        for v in range(size):
            if not done[v]:
                cost = weights[u, v] + penalties[u] + penalties[v]
                if cost < nearest[v]:
                    nearest[v], parent[v] = cost, u
    return total, degrees
