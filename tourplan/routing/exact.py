"""Exact routing for a handful of visits: Held-Karp per vehicle, then the best split of the
visits between the vehicles, both by dynamic programming (compiled)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .problem import RoutingProblem

__all__ = ["EXACT_MAX_VISITS", "exact_routes"]

# Up to this many visits, routes are found exactly (`exact_routes`: 2^n n^2 steps per vehicle
# and 3^n per vehicle for the split, milliseconds compiled), where a clocked search given a
# tenth of a second missed the best split of 7 targets between 2 vehicles by 18 % in t_f.
EXACT_MAX_VISITS = 12


@njit(cache=True)
def _held_karp(d: np.ndarray, service: np.ndarray, start: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """cost[mask, j]: least metres from `start` through the visits of mask (d's first n
    nodes), ending at visit j; parent[mask, j]: the visit before j."""
    n = service.shape[0]
    full = (1 << n) - 1
    cost = np.full((full + 1, n), np.inf)
    parent = np.full((full + 1, n), -1, dtype=np.int64)
    for j in range(n):
        cost[1 << j, j] = d[start, j] + service[j]
    for mask in range(1, full + 1):
        for j in range(n):
            here = cost[mask, j]
            if here == np.inf:
                continue
            for k in range(n):
                if mask & (1 << k):
                    continue
                trial = here + d[j, k] + service[k]
                if trial < cost[mask | (1 << k), k]:
                    cost[mask | (1 << k), k] = trial
                    parent[mask | (1 << k), k] = j
    return cost, parent


@njit(cache=True)
def _best_split(span: np.ndarray, mine: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every subset of the visits, the least makespan when one more vehicle (route times
    `mine` per subset) joins those of `span`, and the subset it takes (first best found)."""
    following = np.empty(span.shape[0])
    share = np.zeros(span.shape[0], dtype=np.int64)
    for mask in range(span.shape[0]):
        sub, value, choice = mask, np.inf, 0
        while True:  # every subset of mask, as the new vehicle's part
            trial = max(span[mask & ~sub], mine[sub])
            if trial < value:
                value, choice = trial, sub
            if sub == 0:
                break
            sub = (sub - 1) & mask
        following[mask], share[mask] = value, choice
    return following, share


def exact_routes(problem: RoutingProblem) -> tuple[tuple[int, ...], ...]:
    """The routes of least makespan, by dynamic programming (for a handful of visits).

    Per vehicle, Held-Karp gives the quickest route through every subset of the visits
    (start, the subset in its best order, end or a free end); then vehicle after vehicle, the
    best makespan of every subset is the best split into what the earlier vehicles serve and
    what this one does. Ties go to the first split found, so the result is deterministic.
    """
    visits = sorted(set(problem.visits))
    n, full = len(visits), (1 << len(visits)) - 1
    service = (np.zeros(len(problem.distances)) if problem.service is None
               else problem.service)[visits]
    best_time, best_route = [], []
    for v in range(problem.num_vehicles):
        start, end, speed = problem.starts[v], problem.ends[v], problem.speeds[v]
        nodes = visits + [start]  # the visits as nodes 0..n-1, the start as node n
        cost, parent = _held_karp(np.ascontiguousarray(problem.distances[np.ix_(nodes, nodes)]),
                                  np.ascontiguousarray(service), n)
        tail = np.zeros(n) if end is None else problem.distances[visits, end]
        totals = cost + tail[None, :]
        last = np.argmin(totals, axis=1)
        seconds = totals[np.arange(full + 1), last] / speed
        seconds[0] = (0.0 if end is None else problem.distances[start, end]) / speed
        routes: list[tuple[int, ...]] = [()]
        for mask in range(1, full + 1):
            order, j, left = [], int(last[mask]), mask
            while j >= 0:
                order.append(visits[j])
                j, left = int(parent[left, j]), left & ~(1 << j)
            routes.append(tuple(reversed(order)))
        best_time.append(seconds)
        best_route.append(routes)
    span, shares = best_time[0], [np.arange(full + 1)]
    for v in range(1, problem.num_vehicles):
        span, share = _best_split(span, best_time[v])
        shares.append(share)
    orders: list[tuple[int, ...]] = [()] * problem.num_vehicles
    mask = full
    for v in range(problem.num_vehicles - 1, -1, -1):
        part = int(shares[v][mask])
        orders[v] = best_route[v][part]
        mask &= ~part
    return tuple(orders)
