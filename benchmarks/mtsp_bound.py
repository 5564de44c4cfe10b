"""A certified lower bound on the min-max mTSP optimum, for a gap that needs no best-known tour.

Problem: m closed tours from the depot (node 0) that together visit every other node once;
minimise the longest tour; `distances` symmetric and metric (Euclidean here). The bound is
the larger of two valid blocks, so `ours / bound - 1` is an upper bound on how far any plan
is from the optimum.

- Reach: every node j lies on some closed tour from the depot, and by the triangle inequality
  that tour is at least d(0, j) + d(j, 0). So longest >= 2 max_j d(0, j).
- Held-Karp over m depot copies: replace the depot by m copies (the same row and column of
  distances), two copies joined by a prohibitive weight. m non-empty closed tours, written
  one after another, are a Hamiltonian cycle of this graph that never joins two copies
  (each tour leaves one copy and returns to the next), and the cycle's weight is the sum of
  the m tour lengths. `held_karp_bound` is at most the weight of every Hamiltonian cycle, so
  sum of the tours >= HK, and longest >= sum / m >= HK / m. Every copy has degree 2 in such a
  cycle, so the depot has degree 2m: the Lagrangian m-tree bound of the min-sum m-TSP.
  Empty tours do not weaken it: with n - 1 >= m other nodes, some optimal min-max solution
  has none (move a node j out of a tour with two or more nodes into an empty one: the new
  tour is 2 d(0, j), at most the longest tour, which contains j; shortcutting j out of the
  other does not lengthen it), so that solution is such a cycle. With m >= n - 1 the reach
  block alone is the optimum (every node on its own tour).
"""

from __future__ import annotations

import numpy as np

from tourplan.bounds.trees import held_karp_bound

__all__ = ["depot_copies", "min_max_lower_bound"]


def depot_copies(distances: np.ndarray, m: int) -> np.ndarray:
    """The (n + m - 1) square matrix with node 0 repeated m times (nodes 0..m-1), two
    copies joined by more than any Hamiltonian cycle of the original nodes can weigh."""
    n = len(distances)
    index = np.concatenate([np.zeros(m, dtype=int), np.arange(1, n)])
    expanded = distances[np.ix_(index, index)].astype(float)
    expanded[:m, :m] = n * float(distances.max()) + 1.0
    np.fill_diagonal(expanded, 0.0)
    return expanded


def min_max_lower_bound(distances: np.ndarray, m: int, *, iterations: int = 1000
                        ) -> dict[str, float]:
    """The bound and its two blocks: `reach` = 2 max d(0, j), `held_karp_m` = HK of
    `depot_copies` / m (0 where m >= n - 1, see the module docstring)."""
    distances = np.asarray(distances, dtype=float)
    n = len(distances)
    reach = 2.0 * float(distances[0, 1:].max()) if n > 1 else 0.0
    cycle = 0.0
    if 1 <= m < n - 1:
        cycle = held_karp_bound(depot_copies(distances, m), iterations=iterations) / m
    return {"lower_bound": max(reach, cycle), "reach": reach, "held_karp_m": cycle}
