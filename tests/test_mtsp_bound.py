"""The min-max mTSP lower bound never exceeds the optimum (brute force on small instances) and
is the optimum where the reach block is exact."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from benchmarks.instances import euclid_matrix
from benchmarks.mtsp_bound import depot_copies, min_max_lower_bound


def _closed_tour(distances: np.ndarray, nodes: tuple[int, ...]) -> float:
    """The shortest closed tour from node 0 through `nodes` (by enumeration)."""
    if not nodes:
        return 0.0
    best = np.inf
    for order in itertools.permutations(nodes):
        path = (0, *order, 0)
        best = min(best, sum(distances[a, b] for a, b in itertools.pairwise(path)))
    return float(best)


def _min_max_optimum(distances: np.ndarray, m: int) -> float:
    """Every assignment of the other nodes to m tours, each tour at its own optimum."""
    others = range(1, len(distances))
    best = np.inf
    for labels in itertools.product(range(m), repeat=len(others)):
        tours = [tuple(j for j, k in zip(others, labels, strict=True) if k == v)
                 for v in range(m)]
        best = min(best, max(_closed_tour(distances, t) for t in tours))
    return float(best)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("m", [1, 2, 3])
def test_bound_is_at_most_the_brute_force_optimum(seed, m):
    """Random 7-node instances (depot anywhere, sometimes clustered): LB <= optimum, and
    each block is itself at most the optimum."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 100, (7, 2))
    if seed % 2:
        points[1:4] = points[1] + rng.normal(0, 2, (3, 2))  # a tight cluster
    distances = euclid_matrix(points)
    optimum = _min_max_optimum(distances, m)
    bound = min_max_lower_bound(distances, m)
    assert bound["lower_bound"] <= optimum * (1 + 1e-9)
    assert bound["lower_bound"] == max(bound["reach"], bound["held_karp_m"])
    if m == 1:  # one tour: Held-Karp of the instance itself, tight within 10 % here
        assert bound["held_karp_m"] >= 0.9 * optimum


def test_copies_are_the_depot_and_never_join_each_other():
    """Each copy has the depot's distances to the other nodes; a copy-copy edge weighs more
    than every Hamiltonian cycle of the original nodes."""
    distances = euclid_matrix(np.random.default_rng(1).uniform(0, 10, (5, 2)))
    expanded = depot_copies(distances, 3)
    assert expanded.shape == (7, 7)
    for copy in range(3):
        np.testing.assert_array_equal(expanded[copy, 3:], distances[0, 1:])
    np.testing.assert_array_equal(expanded[3:, 3:], distances[1:, 1:])
    assert expanded[0, 1] > len(distances) * distances.max()
    assert np.all(np.diag(expanded) == 0.0)


def test_spokes_are_bounded_exactly_by_the_reach():
    """Nodes on spokes from the depot with one tour per spoke: the optimum is twice the
    longest spoke, and so is the bound (reach); Held-Karp / m stays below it."""
    points = np.array([[0, 0], [10, 0], [5, 0], [0, 8], [0, 4], [-6, 0], [-3, 0]], float)
    distances = euclid_matrix(points)
    bound = min_max_lower_bound(distances, 3)
    assert bound["lower_bound"] == pytest.approx(20.0)
    assert bound["lower_bound"] == pytest.approx(_min_max_optimum(distances, 3))
    assert bound["held_karp_m"] <= 20.0


def test_many_vehicles_leave_the_reach_block_alone():
    """m >= n - 1: every node on its own tour is optimal, 2 max d(0, j) exactly."""
    distances = euclid_matrix(np.array([[0, 0], [3, 4], [6, 8]], float))
    bound = min_max_lower_bound(distances, 2)
    assert bound == {"lower_bound": 20.0, "reach": 20.0, "held_karp_m": 0.0}
    assert _min_max_optimum(distances, 2) == pytest.approx(20.0)
