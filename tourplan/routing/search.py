"""Routes for the makespan on one problem as a whole: exact for a handful of visits,
otherwise a first solution (OR-Tools, or cheapest insertion) improved by our own search."""

from __future__ import annotations

import logging
import time

from ..stop import Stop
from .curve import curve_route
from .exact import EXACT_MAX_VISITS, exact_routes
from .insertion import insertion_routes, shuffled_insertion_routes
from .or_tools import ORTOOLS_MAX_NODES, ortools_routes
from .problem import OrToolsStats, Routes, RoutingProblem, RoutingStats, route_times
from .ruin_recreate import improve_min_max

__all__ = ["continued_routes", "search_routes"]

log = logging.getLogger("tourplan")

_SEARCH_SHARE = 0.3  # share of the seconds for OR-Tools when our improvement phase follows
# OR-Tools' solution limit: a tenth of the iterations, at most this many. On 30 visits and 3
# vehicles a guided-local-search solution cost 5 ms (2,000 took 10 s) and a ruin-and-recreate
# round 0.2 ms; from 200 solutions, 1,000 rounds reached the makespan of 2,000 solutions.
_MAX_ORTOOLS_SOLUTIONS = 100
# One vehicle on `PointCosts` above this many nodes starts from the Hilbert-curve route, not
# OR-Tools: its dense model of 2,000 nodes (the pieces of 100,000 targets and 50 vehicles)
# takes longer to build than such a piece's share of the budget.
SPARSE_ORTOOLS_MAX_NODES = 1000


def search_routes(problem: RoutingProblem, *, stop: Stop, seed: int = 0,
                  improve: bool = True, shuffled: bool = False) -> Routes:
    """Routes minimising the makespan, without decomposition.

    Up to EXACT_MAX_VISITS visits the routes are exact (bounded work, no budget needed).
    Otherwise OR-Tools gives a first solution on 30 % of the seconds and a solution limit
    of a tenth of the iterations (at most 100), or cheapest insertion where OR-Tools cannot
    take the problem or finds nothing (one vehicle on `PointCosts` of more than
    SPARSE_ORTOOLS_MAX_NODES nodes: the Hilbert-curve route, since insertion is O(N^2));
    then `improve_min_max` spends the rest of the seconds and all the iterations (its
    rounds), unless `improve` is False (OR-Tools then gets the whole budget). `shuffled`:
    the first solution is cheapest insertion in an order drawn from `seed` instead
    (`shuffled_insertion_routes`), so that searches of different seeds begin apart.
    """
    started = time.perf_counter()  # for the statistics only
    if not problem.visits:
        orders = tuple(() for _ in problem.starts)
        times = route_times(problem, orders)
        return Routes(orders, times, RoutingStats("none", float(times.max()), 0.0))
    if len(set(problem.visits)) <= EXACT_MAX_VISITS:
        orders = exact_routes(problem)
        times = route_times(problem, orders)
        return Routes(orders, times, RoutingStats("exact", float(times.max()),
                                                  time.perf_counter() - started))
    ortools: OrToolsStats | None = None
    if shuffled:
        orders, start = shuffled_insertion_routes(problem, seed), "shuffled insertion"
    elif problem.sparse and problem.num_vehicles == 1 and \
            len(problem.distances) > SPARSE_ORTOOLS_MAX_NODES:
        orders, start = [curve_route(problem)], "hilbert curve: too many nodes for OR-Tools"
    elif len(problem.distances) > ORTOOLS_MAX_NODES:
        orders, start = insertion_routes(problem), "insertion: too many nodes for OR-Tools"
    else:
        solutions = None if stop.iterations is None else max(1, min(
            _MAX_ORTOOLS_SOLUTIONS, int(stop.remaining_iterations()) // 10))
        phase = stop.share(_SEARCH_SHARE if improve else 1.0, iterations=solutions)
        try:
            orders, ortools = ortools_routes(problem, stop=phase)
            start = "ortools"
        except RuntimeError as error:  # no first solution in time: build one ourselves
            log.info("routing: %s; starting from cheapest insertion", error)
            orders, start = insertion_routes(problem), f"insertion: {error}"
    start_makespan = float(route_times(problem, orders).max())
    moves = 0
    if improve:
        orders, moves = improve_min_max(problem, orders, stop=stop, seed=seed)
    times = route_times(problem, orders)
    stats = RoutingStats("search", float(times.max()), time.perf_counter() - started,
                         start=start, start_makespan=start_makespan, ortools=ortools,
                         improvement_moves=moves)
    log.info("routing: makespan %.6g s (first solution %.6g s)", stats.makespan,
             start_makespan)
    return Routes(tuple(tuple(o) for o in orders), times, stats)


def continued_routes(problem: RoutingProblem, start: Routes, *, stop: Stop,
                     seed: int = 0) -> Routes:
    """The search that found `start` (routes of this problem) continued on the budget
    `stop`: no new first solution, and the improvement phase from `start`'s orders. Exact
    or empty routes are returned as they are: there is nothing to improve."""
    if start.stats.solver in ("exact", "none"):
        return start
    started = time.perf_counter()  # for the statistics only
    orders, moves = improve_min_max(problem, start.orders, stop=stop, seed=seed, polished=True)
    times = route_times(problem, orders)
    stats = RoutingStats("search", float(times.max()), time.perf_counter() - started,
                         start="continued", start_makespan=start.stats.makespan,
                         improvement_moves=moves, decomposed=start.stats.decomposed)
    return Routes(tuple(tuple(o) for o in orders), times, stats)
