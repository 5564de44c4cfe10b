"""Large missions: no (N, N) matrix above SPARSE_ABOVE targets, and the sparse path plans as
well as the dense one where both can."""

from __future__ import annotations

import tracemalloc

import numpy as np

from benchmarks.scaling_suite import scaling_mission
from tests.support import check_plan
from tourplan.planner import costs, pipeline, plan
from tourplan.planner.costs import SPARSE_ABOVE, routing_problem
from tourplan.routing import PointCosts, solve_routing
from tourplan.stop import Stop


def test_routing_above_the_threshold_holds_no_square_matrix():
    """4,000 targets: the problem computes costs from coordinates, and routing it (giant tour,
    pieces, balancing) never holds a quarter of the 128 MB one distance matrix would take
    (the pieces' OR-Tools models, 500 nodes each, are the largest part: 16 MB measured)."""
    n = SPARSE_ABOVE + 1000
    mission = scaling_mission(n, 8, seed=1)
    problem = routing_problem(mission, np.full(n, 5.0), 0.6)
    assert isinstance(problem.distances, PointCosts) and problem.sparse
    solve_routing(problem, stop=Stop(iterations=5))  # compiled code loaded outside the trace
    tracemalloc.start()
    try:
        routes = solve_routing(problem, stop=Stop(iterations=40), seed=2)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert sorted(j for order in routes.orders for j in order) == list(range(n))
    assert peak < 0.25 * 8 * n**2, f"peak {peak / 2**20:.0f} MB"


def test_sparse_plan_verifies_and_matches_the_dense_one(monkeypatch):
    """600 targets and 4 vehicles, the same iteration budget: both plans verify, the second
    routed on costs from coordinates, within 3 % of the dense plan's mission time (measured:
    the same, 3,292.46 s)."""
    mission = scaling_mission(600, 4, seed=0)
    dense = plan(mission, iterations=50, seed=0)
    kinds = []

    def spied(*args, **kwargs):
        problem = routing_problem(*args, **kwargs)
        kinds.append(problem.sparse)
        return problem

    monkeypatch.setattr(costs, "SPARSE_ABOVE", 200)
    monkeypatch.setattr(pipeline, "routing_problem", spied)
    sparse = plan(mission, iterations=50, seed=0)
    assert kinds and all(kinds)  # every run of the iteration ladder routed sparse
    for result in (dense, sparse):
        check_plan(mission, result)
    assert sparse.mission_time <= 1.03 * dense.mission_time
