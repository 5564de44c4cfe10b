"""Route first, cluster second, for missions too large for one multi-vehicle search.

Above DECOMPOSE_ABOVE visits a multi-vehicle OR-Tools model is too slow even for a first
solution (measured: 30-45 s for 2,000 targets and 10 vehicles). So one giant tour through
every visit is found by the one-vehicle search, cut into pieces of equal time for the
vehicles' speeds, each piece given to the vehicle whose start is nearest (an assignment
problem) and routed alone, then the pieces balanced by the min-max improvement phase.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..stop import Stop
from .problem import Routes, RoutingProblem, RoutingStats, route_times
from .ruin_recreate import improve_min_max
from .search import search_routes

__all__ = ["DECOMPOSE_ABOVE", "decomposed_routes"]

DECOMPOSE_ABOVE = 400
_GIANT_SHARE = 0.3  # of the budget, for the giant tour
_PIECES_SHARE = 0.4  # of the budget, for all the pieces together


def decomposed_routes(problem: RoutingProblem, *, stop: Stop, seed: int = 0) -> Routes:
    """Min-max routes by decomposition. The giant tour gets 30 % of the budget (OR-Tools
    alone), each of the m pieces 40 % / m (OR-Tools and the one-vehicle search), the
    balancing what is left of the seconds and all the iterations (its rounds)."""
    started = time.perf_counter()  # for the statistics only
    m = problem.num_vehicles
    visits = np.asarray(problem.visits)
    giant = _route_alone(problem, visits, 0, None, 1.0, stop=stop.share(_GIANT_SHARE),
                         seed=seed, improve=False)
    service = problem.service if problem.service is not None else np.zeros(len(problem.distances))
    steps = np.r_[0.0, problem.distances[giant[:-1], giant[1:]]] + service[giant]
    share = np.cumsum(np.asarray(problem.speeds) / sum(problem.speeds))[:-1]
    # Cut where the cumulative work reaches each vehicle's share of it; a giant tour of no
    # length at all (one cluster whose disks all overlap) is cut by count instead.
    work = np.cumsum(steps) if steps.sum() > 0 else np.arange(1.0, len(giant) + 1)
    pieces = np.split(giant, np.searchsorted(work / work[-1], share))
    cost = np.array([[min(problem.distances[start, p[0]], problem.distances[start, p[-1]])
                      / speed if len(p) else 0.0 for p in pieces]
                     for start, speed in zip(problem.starts, problem.speeds, strict=True)])
    orders: list[list[int]] = [[] for _ in range(m)]
    for v, piece in zip(*linear_sum_assignment(cost), strict=True):
        if len(pieces[piece]):
            orders[v] = _route_alone(problem, pieces[piece], v, problem.ends[v],
                                     problem.speeds[v], stop=stop.share(_PIECES_SHARE / m),
                                     seed=seed, improve=True).tolist()
    start_makespan = float(route_times(problem, orders).max())
    orders, moves = improve_min_max(problem, orders, stop=stop, seed=seed)
    times = route_times(problem, orders)
    stats = RoutingStats("search", float(times.max()), time.perf_counter() - started,
                         start="decomposition", start_makespan=start_makespan,
                         improvement_moves=moves, decomposed=True)
    return Routes(tuple(tuple(o) for o in orders), times, stats)


def _route_alone(problem: RoutingProblem, visits: np.ndarray, vehicle: int, end: int | None,
                 speed: float, *, stop: Stop, seed: int, improve: bool) -> np.ndarray:
    """One vehicle's route over some visits, on the costs among just those nodes (OR-Tools
    is much slower with thousands of optional nodes); returns the visits in order."""
    nodes = np.r_[visits, problem.starts[vehicle], [] if end is None else [end]].astype(int)
    service = None if problem.service is None else problem.service[nodes]
    sub = RoutingProblem(problem.sub_distances(nodes), tuple(range(len(visits))),
                         (len(visits),), (None if end is None else len(visits) + 1,), (speed,),
                         service)
    routes = search_routes(sub, stop=stop, seed=seed, improve=improve)
    return nodes[list(routes.orders[0])]
