"""Min-max (makespan) multi-vehicle routing: OR-Tools for the search, then an improvement phase
of our own aimed at the longest tour. This is the only module that imports OR-Tools.

The problem is given on nodes 0..N-1 with a distance matrix in metres; each vehicle leaves its
own start node, ends at its end node or anywhere (free end), and every visit node is served by
exactly one vehicle. Costs are times (distance / speed), so mixed fleets are handled honestly.
OR-Tools needs integer arc costs: times are scaled so the largest arc is 10^6 units and rounded
(a float callback would silently be truncated to zero costs), and passed as transit matrices
(C++ side, far faster than a Python callback).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

__all__ = ["RoutingProblem", "Routes", "solve_routing", "route_times"]

log = logging.getLogger("tourplan")

_COST_RESOLUTION = 1_000_000  # integer units of the longest arc
_SPAN_COEFFICIENT = 100  # makespan weight against the sum of times (OR-Tools' min-max recipe)


@dataclass(frozen=True)
class RoutingProblem:
    """Who must visit what, on a distance matrix.

    distances: (N, N) metres, distances[i, j] from node i to node j (need not be symmetric).
    visits: the nodes that must each be served once. starts: each vehicle's start node.
    ends: each vehicle's end node, or None for a free end (it stops at its last visit).
    speeds: each vehicle's speed (m/s). service: (N,) metres flown at a node (a loiter), or None.
    """

    distances: np.ndarray
    visits: tuple[int, ...]
    starts: tuple[int, ...]
    ends: tuple[int | None, ...]
    speeds: tuple[float, ...]
    service: np.ndarray | None = None

    def __post_init__(self) -> None:
        distances = np.asarray(self.distances, dtype=float)
        n = distances.shape[0]
        if distances.shape != (n, n) or not np.isfinite(distances).all() or (distances < 0).any():
            raise ValueError("distances must be a finite, non-negative square matrix")
        object.__setattr__(self, "distances", distances)
        for name in ("visits", "starts", "ends", "speeds"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if not len(self.starts) == len(self.ends) == len(self.speeds) >= 1:
            raise ValueError("starts, ends and speeds need one entry per vehicle")
        if self.service is not None:
            object.__setattr__(self, "service", np.asarray(self.service, dtype=float))

    @property
    def num_vehicles(self) -> int:
        return len(self.starts)


@dataclass(frozen=True)
class Routes:
    """Each vehicle's visits in order (visit nodes only) and the route times they give."""

    orders: tuple[tuple[int, ...], ...]
    times: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def makespan(self) -> float:
        return float(self.times.max())


def route_times(problem: RoutingProblem, orders: Sequence[Sequence[int]]) -> np.ndarray:
    """Time of each vehicle's route: start -> visits -> end (nothing after the last visit
    for a free end), service included."""
    paths = _Paths(problem)
    return np.array([paths.time(v, order) for v, order in enumerate(orders)])


def solve_routing(problem: RoutingProblem, *, time_limit: float = 10.0,
                  iterations: int | None = None, seed: int = 0, improve: bool = True,
                  on_progress: Callable[[float], None] | None = None) -> Routes:
    """Routes minimising the makespan.

    OR-Tools (parallel cheapest insertion, then guided local search with a span cost) gets
    most of the time limit; the rest goes to `improve_min_max`, which moves and swaps visits
    between the longest route and the others and re-optimises each changed route alone.
    With `iterations`, both phases run a fixed budget instead of a clock (OR-Tools' solution
    limit and a move count), so the result is repeatable exactly; a time limit alone is not.
    """
    started = time.perf_counter()
    if not problem.visits:
        orders = tuple(() for _ in problem.starts)
        return Routes(orders, route_times(problem, orders), {"solver": "none"})
    search_share = 0.7 if improve else 1.0
    orders, ortools_stats = _ortools_routes(problem, time_limit * search_share, iterations)
    stats = {"ortools": ortools_stats,
             "ortools_makespan": float(route_times(problem, orders).max())}
    if on_progress:
        on_progress(search_share)
    if improve:
        remaining = max(0.0, time_limit - (time.perf_counter() - started))
        orders, moves = improve_min_max(problem, orders, time_limit=remaining,
                                        max_moves=None if iterations is None else 50 * iterations)
        stats["improvement_moves"] = moves
    times = route_times(problem, orders)
    stats["makespan"] = float(times.max())
    stats["wall_s"] = time.perf_counter() - started
    log.info("routing: makespan %.6g s (OR-Tools %.6g s)", stats["makespan"],
             stats["ortools_makespan"])
    return Routes(tuple(tuple(o) for o in orders), times, stats)


def _ortools_routes(problem: RoutingProblem, time_limit: float,
                    iterations: int | None) -> tuple[list[list[int]], dict]:
    """OR-Tools on the problem; returns visit orders per vehicle."""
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
    metres[:n, :n] = problem.distances + service[:, None]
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
    horizon = int(np.rint(metres.sum(axis=1).max() / speeds.min() / unit)) * 2 + 1
    routing.AddDimensionWithVehicleTransits(transit_per_vehicle, 0, min(horizon, 2**62), True,
                                            "time")
    routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(_SPAN_COEFFICIENT)
    visit_set = set(problem.visits)
    for node in range(n):  # nodes that are neither visits nor anyone's start/end are skipped
        if node not in visit_set and node not in starts and node not in ends:
            routing.AddDisjunction([manager.NodeToIndex(node)], 0)

    parameters = pywrapcp.DefaultRoutingSearchParameters()
    parameters.first_solution_strategy = (
        routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION)
    parameters.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
    parameters.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    if iterations is not None:
        parameters.solution_limit = max(1, iterations)
        parameters.time_limit.FromSeconds(10**6)
    started = time.perf_counter()
    solution = routing.SolveWithParameters(parameters)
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
    return orders, {"wall_s": time.perf_counter() - started, "status": int(routing.status()),
                    "objective": int(solution.ObjectiveValue()), "cost_unit_s": unit}


# --- improvement phase -----------------------------------------------------------------------
# Routes are handled as node paths [start, visits..., end]; a free end is a virtual node V with
# zero distance to and from everything, so open and closed routes are one case.


class _Paths:
    """Distance matrix extended by the virtual free end, and per-vehicle path helpers."""

    def __init__(self, problem: RoutingProblem) -> None:
        n = len(problem.distances)
        self.virtual = n
        self.d = np.zeros((n + 1, n + 1))
        self.d[:n, :n] = problem.distances
        self.service = problem.service if problem.service is not None else np.zeros(n)
        self.problem = problem

    def nodes(self, v: int, order: Sequence[int]) -> np.ndarray:
        end = self.problem.ends[v]
        return np.array([self.problem.starts[v], *order, self.virtual if end is None else end])

    def time(self, v: int, order: Sequence[int]) -> float:
        path = self.nodes(v, order)
        metres = self.d[path[:-1], path[1:]].sum() + self.service[list(order)].sum()
        return float(metres / self.problem.speeds[v])


def _two_opt_pass(d: np.ndarray, path: np.ndarray) -> bool:
    """Apply the best 2-opt reversal of path[i..j] (ends fixed) in place; True if one helped."""
    k = len(path)
    if k < 4:
        return False
    i = np.arange(1, k - 2)[:, None]
    j = np.arange(2, k - 1)[None, :]
    valid = j > i
    ii, jj = np.broadcast_arrays(i, j)
    delta = (d[path[ii - 1], path[jj]] + d[path[ii], path[jj + 1]]
             - d[path[ii - 1], path[ii]] - d[path[jj], path[jj + 1]])
    delta = np.where(valid, delta, np.inf)
    flat = int(np.argmin(delta))
    if delta.flat[flat] >= -1e-9 * (1.0 + d[path[:-1], path[1:]].sum()):
        return False
    a, b = int(ii.flat[flat]), int(jj.flat[flat])
    path[a:b + 1] = path[a:b + 1][::-1].copy()
    return True


def _or_opt_pass(d: np.ndarray, path: np.ndarray) -> np.ndarray | None:
    """The best move of a run of 1-3 interior nodes (either way round) to another edge."""
    k = len(path)
    best_gain, best_path = 1e-9 * (1.0 + d[path[:-1], path[1:]].sum()), None
    for run in (1, 2, 3):
        for i in range(1, k - run):
            first, last = path[i], path[i + run - 1]
            before, after = path[i - 1], path[i + run]
            removal = d[before, first] + d[last, after] - d[before, after]
            rest = np.concatenate([path[:i], path[i + run:]])
            a, b = rest[:-1], rest[1:]
            forward = d[a, first] + d[last, b] - d[a, b]
            backward = d[a, last] + d[first, b] - d[a, b]
            insertion = np.minimum(forward, backward)
            insertion[i - 1] = np.inf  # putting it back where it was
            e = int(np.argmin(insertion))
            gain = removal - insertion[e]
            if gain > best_gain:
                segment = path[i:i + run] if forward[e] <= backward[e] else path[i:i + run][::-1]
                best_gain = gain
                best_path = np.concatenate([rest[:e + 1], segment, rest[e + 1:]])
    return best_path


def optimise_route(paths: _Paths, v: int, order: Sequence[int], *,
                   max_passes: int = 10_000) -> list[int]:
    """2-opt and Or-opt on one route until neither shortens it (start and end stay put)."""
    path = paths.nodes(v, order)
    for _ in range(max_passes):
        if _two_opt_pass(paths.d, path):
            continue
        moved = _or_opt_pass(paths.d, path)
        if moved is None:
            break
        path = moved
    return [int(x) for x in path[1:-1]]


def _best_transfer(paths: _Paths, times: np.ndarray, orders: list[list[int]], longest: int
                   ) -> tuple[float, int, int, int] | None:
    """The move of one visit off the longest route that most lowers max(the two route times)."""
    d, speeds = paths.d, np.asarray(paths.problem.speeds, dtype=float)
    path = paths.nodes(longest, orders[longest])
    if len(path) <= 2:
        return None
    inner = path[1:-1]
    saving = (d[path[:-2], inner] + d[inner, path[2:]] - d[path[:-2], path[2:]]
              + paths.service[inner])
    t_without = times[longest] - saving / speeds[longest]
    best = None
    best_value = times[longest] * (1 - 1e-9)
    for other in range(len(orders)):
        if other == longest:
            continue
        target = paths.nodes(other, orders[other])
        a, b = target[:-1], target[1:]
        # extra[u, e]: inserting visit u of the longest route on edge e of the other route.
        extra = d[a][:, inner].T + d[inner][:, b] - d[a, b][None, :] + paths.service[inner, None]
        e = np.argmin(extra, axis=1)
        t_other = times[other] + extra[np.arange(len(inner)), e] / speeds[other]
        value = np.maximum(t_without, t_other)
        u = int(np.argmin(value))
        if value[u] < best_value:
            best_value, best = float(value[u]), (float(value[u]), u, other, int(e[u]))
    return best


def improve_min_max(problem: RoutingProblem, orders: Sequence[Sequence[int]], *,
                    time_limit: float, max_moves: int | None = None
                    ) -> tuple[list[list[int]], int]:
    """Lower the makespan: move visits off the longest route where that lowers the larger of
    the two route times, re-optimising both routes with 2-opt/Or-opt after each move; stop
    when no move helps, at the move budget, or at the clock."""
    deadline = time.perf_counter() + time_limit
    paths = _Paths(problem)
    orders = [optimise_route(paths, v, o) for v, o in enumerate(orders)]
    times = np.array([paths.time(v, o) for v, o in enumerate(orders)])
    moves = 0
    while (max_moves is None or moves < max_moves) and time.perf_counter() < deadline:
        longest = int(np.argmax(times))
        move = _best_transfer(paths, times, orders, longest)
        if move is None:
            break
        _, u, other, edge = move
        node = orders[longest].pop(u)
        orders[other].insert(edge, node)
        for v in (longest, other):
            orders[v] = optimise_route(paths, v, orders[v])
            times[v] = paths.time(v, orders[v])
        moves += 1
    return orders, moves
