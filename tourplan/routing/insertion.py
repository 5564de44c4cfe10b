"""Cheapest insertion for the makespan: a visit goes where it least raises the longest route
time (then where it adds least time). It builds routes from nothing, for problems OR-Tools
cannot take or does not solve, and re-inserts the visits ruin-and-recreate removed."""

from __future__ import annotations

import numpy as np

from .problem import NodePaths, RoutingProblem

__all__ = ["insert_cheapest", "insertion_routes", "shuffled_insertion_routes"]


def insert_cheapest(paths: NodePaths, orders: list[list[int]], times: np.ndarray,
                    node: int) -> int:
    """Insert `node` into `orders` in place (and update `times`); returns its vehicle.
    Ties go to the first vehicle and edge, so the result is deterministic."""
    d, service = paths.d, paths.service
    best = None
    makespan = times.max()
    for v, order in enumerate(orders):
        path = paths.nodes(v, order)
        a, b = path[:-1], path[1:]
        extra = d[a, node] + d[node, b] - d[a, b] + service[node]
        e = int(np.argmin(extra))
        added = extra[e] / paths.speeds[v]
        score = (max(times[v] + added, makespan), added)
        if best is None or score < best[0]:
            best = (score, v, e, times[v] + added)
    _, v, e, new_time = best
    orders[v].insert(e, int(node))
    times[v] = new_time
    return v


def insertion_routes(problem: RoutingProblem) -> list[list[int]]:
    """Routes by cheapest insertion, the visits farthest from every start first. O(N^2)
    numpy work."""
    paths = NodePaths(problem)
    visits = np.asarray(problem.visits)
    far = paths.d[np.ix_(np.asarray(problem.starts), visits)].min(axis=0)
    return _inserted(paths, visits[np.argsort(-far, kind="stable")])


def shuffled_insertion_routes(problem: RoutingProblem, seed: int) -> list[list[int]]:
    """Routes by cheapest insertion in a random order of the visits (from `seed`): first
    solutions that differ from seed to seed. OR-Tools' first solution is the same for every
    seed: on a mixed fleet (suite f's mixed_speeds #5, cost factor 0.3) `improve_min_max`
    from it ended at makespans of 54.83-60.00 s on 5 seeds (20,000 rounds), where 2 of 20
    shuffled starts reached 51.17 s in 100 rounds."""
    order = np.random.default_rng(seed % 2**63).permutation(np.asarray(problem.visits))
    return _inserted(NodePaths(problem), order)


def _inserted(paths: NodePaths, visits: np.ndarray) -> list[list[int]]:
    """Routes built by inserting `visits` one by one, in that order, where each is cheapest."""
    orders: list[list[int]] = [[] for _ in range(paths.problem.num_vehicles)]
    times = paths.times(orders)
    for node in visits:
        insert_cheapest(paths, orders, times, int(node))
    return orders
