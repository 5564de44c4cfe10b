"""The OR-Tools adapter (the only module that imports OR-Tools): min-max routes on a
`RoutingProblem`, for a good first solution.

OR-Tools needs integer arc costs: times (distance / speed, so mixed fleets are handled
honestly) are scaled so the largest arc is 10^6 units and rounded (a float callback would
silently be truncated to zero costs), and passed as transit matrices (C++ side, far faster
than a Python callback). Its budget comes from a `Stop`: a solution limit for the iterations,
a time limit only when the stop has a clock, so an iteration budget is repeatable exactly.
"""

from __future__ import annotations

import time

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from ..stop import Stop
from .point_costs import PointCosts
from .problem import OrToolsStats, RoutingProblem

__all__ = ["ORTOOLS_MAX_NODES", "ortools_routes"]

ORTOOLS_MAX_NODES = 2500  # above this, OR-Tools' dense transit matrices cost too much memory
_COST_RESOLUTION = 1_000_000  # integer units of the longest arc
_SPAN_COEFFICIENT = 100  # makespan weight against the sum of times (OR-Tools' min-max recipe)
_NO_TIME_LIMIT_S = 10**6


def ortools_routes(problem: RoutingProblem, *, stop: Stop
                   ) -> tuple[list[list[int]], OrToolsStats]:
    """Visit orders per vehicle by OR-Tools (parallel cheapest insertion, or path-cheapest-arc
    for one vehicle, then guided local search with a span cost on the time dimension).

    `stop`'s iterations are OR-Tools solutions (its solution limit), its seconds the time
    limit. Raises RuntimeError when OR-Tools finds no routes within them."""
    n = len(problem.distances)
    m = problem.num_vehicles
    # Node layout for OR-Tools: the problem's nodes, then one dummy end per free-end vehicle.
    free_end = [v for v in range(m) if problem.ends[v] is None]
    dummy = {v: n + i for i, v in enumerate(free_end)}
    size = n + len(free_end)
    starts = [int(s) for s in problem.starts]
    ends = [int(problem.ends[v]) if problem.ends[v] is not None else dummy[v] for v in range(m)]
    manager = pywrapcp.RoutingIndexManager(size, m, starts, ends)
    routing = pywrapcp.RoutingModel(manager)

    service = problem.service if problem.service is not None else np.zeros(n)
    metres = np.zeros((size, size))
    metres[:n, :n] = (problem.distances.dense() if isinstance(problem.distances, PointCosts)
                      else problem.distances) + service[:, None]
    metres[:n, n:] = service[:, None]  # into a dummy end: only the last loiter is flown
    metres[n:, :] = 0.0
    speeds = np.asarray(problem.speeds, dtype=float)
    unit = (metres.max() / speeds.min()) / _COST_RESOLUTION if metres.max() > 0 else 1.0
    # Nodes the matrix treats as unreachable: other vehicles' dummy ends stay reachable,
    # OR-Tools itself only lets a vehicle end at its own end node.
    transits = {}
    for speed in sorted(set(speeds.tolist())):
        matrix = np.rint(metres / speed / unit).astype(np.int64)
        transits[speed] = routing.RegisterTransitMatrix(matrix.tolist())
    transit_per_vehicle = [transits[float(s)] for s in speeds]
    for v, transit in enumerate(transit_per_vehicle):
        routing.SetArcCostEvaluatorOfVehicle(transit, v)
    if m > 1:  # one vehicle: the arc costs are the objective; a time dimension only slows it
        horizon = int(np.rint(metres.sum(axis=1).max() / speeds.min() / unit)) * 2 + 1
        routing.AddDimensionWithVehicleTransits(transit_per_vehicle, 0, min(horizon, 2**62),
                                                True, "time")
        routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(_SPAN_COEFFICIENT)
    visit_set = set(problem.visits)
    for node in range(n):  # nodes that are neither visits nor anyone's start/end are skipped
        if node not in visit_set and node not in starts and node not in ends:
            routing.AddDisjunction([manager.NodeToIndex(node)], 0)

    parameters = pywrapcp.DefaultRoutingSearchParameters()
    # Parallel cheapest insertion spreads visits over vehicles (path-cheapest-arc would put
    # them all on one); for one vehicle path-cheapest-arc is far faster (0.2 s at 2,000 nodes).
    parameters.first_solution_strategy = (
        routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION if m > 1
        else routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC)
    parameters.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    solution_limit = None if stop.iterations is None else int(stop.remaining_iterations())
    time_limit = stop.wall_limit()
    if solution_limit is not None:
        parameters.solution_limit = max(1, solution_limit)
    parameters.time_limit.FromMilliseconds(
        max(1, int(1000 * (_NO_TIME_LIMIT_S if time_limit is None else time_limit))))
    started = time.perf_counter()  # for the statistics only
    solution = routing.SolveWithParameters(parameters)
    stop.checkpoint()  # a search that a deadline cut short is abandoned
    if solution is None:
        raise RuntimeError(f"OR-Tools found no routes (status {routing.status()})")
    orders = []
    for v in range(m):
        order, index = [], routing.Start(v)
        while not routing.IsEnd(index):
            node = manager.IndexToNode(index)
            if node != starts[v]:
                order.append(node)
            index = solution.Value(routing.NextVar(index))
        orders.append(order)
    stats = OrToolsStats(wall_s=time.perf_counter() - started, status=int(routing.status()),
                         objective=int(solution.ObjectiveValue()), cost_unit_s=float(unit),
                         solution_limit=solution_limit, time_limit_s=time_limit)
    return orders, stats
