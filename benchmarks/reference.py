"""The plain OR-Tools recipe: what a user would write around OR-Tools for these problems.

One depot, m closed routes, integer arc costs, the documented min-max recipe (a distance
dimension with a global span cost), PATH_CHEAPEST_ARC first solution and guided local search
for the time limit. Deliberately plain: no tuning of ours, so the tables show what tourplan
adds over it.
"""

from __future__ import annotations

import time

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

__all__ = ["ortools_routes"]


def ortools_routes(costs: np.ndarray, vehicles: int, *, time_limit: float,
                   depot: int = 0) -> tuple[list[list[int]], float]:
    """Closed routes from `depot` on an integer cost matrix; returns (visit orders, wall s).

    With one vehicle this is the OR-Tools TSP example; with more, the span-cost example
    (SetGlobalSpanCostCoefficient(100))."""
    costs = np.asarray(costs, dtype=np.int64)
    started = time.perf_counter()
    manager = pywrapcp.RoutingIndexManager(len(costs), vehicles, depot)
    routing = pywrapcp.RoutingModel(manager)
    matrix = costs.tolist()

    def distance(from_index: int, to_index: int) -> int:
        return matrix[manager.IndexToNode(from_index)][manager.IndexToNode(to_index)]

    transit = routing.RegisterTransitCallback(distance)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    if vehicles > 1:
        horizon = int(costs.sum(axis=1).max()) * 2 + 1
        routing.AddDimension(transit, 0, horizon, True, "distance")
        routing.GetDimensionOrDie("distance").SetGlobalSpanCostCoefficient(100)
    parameters = pywrapcp.DefaultRoutingSearchParameters()
    parameters.first_solution_strategy = (
        routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC)
    parameters.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    parameters.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    solution = routing.SolveWithParameters(parameters)
    if solution is None:
        raise RuntimeError("OR-Tools found no solution")
    orders = []
    for v in range(vehicles):
        index, order = routing.Start(v), []
        index = solution.Value(routing.NextVar(index))
        while not routing.IsEnd(index):
            order.append(manager.IndexToNode(index))
            index = solution.Value(routing.NextVar(index))
        orders.append(order)
    return orders, time.perf_counter() - started
