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
from numba import njit
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

__all__ = ["EXACT_MAX_VISITS", "RoutingProblem", "Routes", "solve_routing", "route_times",
           "exact_routes", "improve_min_max",
           "CloseEnoughTour", "solve_close_enough"]

log = logging.getLogger("tourplan")

_COST_RESOLUTION = 1_000_000  # integer units of the longest arc
_SPAN_COEFFICIENT = 100  # makespan weight against the sum of times (OR-Tools' min-max recipe)
_SEARCH_SHARE = 0.3  # share of the time limit for OR-Tools when our improvement phase follows
_MAX_COMPILED_ROUTE = 5000  # longer routes use the numpy fallback (a dense L x L local matrix)
_SEED_MIX = 0x9E3779B97F4A7C15
_ORTOOLS_MAX_NODES = 2500  # above this, OR-Tools' dense transit matrices cost too much memory
_THRESHOLD = 0.05  # record-to-record acceptance: makespan up to 5 % above the best, falling to 0
_STALL_BASE, _STALL_PER_VISIT = 20_000, 200  # ruin-and-recreate rounds without a new best
# Up to this many visits, routes are found exactly (`exact_routes`: 2^n n^2 steps per vehicle
# and 3^n per vehicle for the split, milliseconds compiled), where a clocked search given a
# tenth of a second missed the best split of 7 targets between 2 vehicles by 18 % in t_f.
EXACT_MAX_VISITS = 12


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
    return np.array([_route_time(problem, v, order) for v, order in enumerate(orders)])


def _route_time(problem: RoutingProblem, v: int, order: Sequence[int]) -> float:
    """Vehicle v's route time on the problem's own matrix (a free end has no last leg), so
    that no extended copy of the matrix is needed to evaluate a route."""
    end = problem.ends[v]
    nodes = np.array([problem.starts[v], *order] + ([] if end is None else [end]), dtype=int)
    metres = problem.distances[nodes[:-1], nodes[1:]].sum()
    if problem.service is not None:
        metres += problem.service[np.asarray(order, dtype=int)].sum()
    return float(metres / problem.speeds[v])


def solve_routing(problem: RoutingProblem, *, time_limit: float = 10.0,
                  iterations: int | None = None, seed: int = 0, improve: bool = True,
                  on_progress: Callable[[float], None] | None = None) -> Routes:
    """Routes minimising the makespan.

    OR-Tools (parallel cheapest insertion, then guided local search with a span cost) gets
    30 % of the time limit for a good start; the rest goes to `improve_min_max` (iterated
    local search for one vehicle, ruin-and-recreate on the makespan for several), which may
    stop early once its rounds stop paying.
    With `iterations`, both phases run a fixed budget instead of a clock (OR-Tools' solution
    limit and a move count), so the result is repeatable exactly; a time limit alone is not.
    """
    started = time.perf_counter()
    if not problem.visits:
        orders = tuple(() for _ in problem.starts)
        return Routes(orders, route_times(problem, orders), {"solver": "none"})
    if len(set(problem.visits)) <= EXACT_MAX_VISITS:
        orders = exact_routes(problem)
        times = route_times(problem, orders)
        return Routes(orders, times, {"solver": "exact", "makespan": float(times.max()),
                                      "wall_s": time.perf_counter() - started})
    search_share = _SEARCH_SHARE if improve else 1.0
    if len(problem.distances) > _ORTOOLS_MAX_NODES:
        orders, ortools_stats = _insertion_routes(problem), {"skipped": "too many nodes"}
    else:
        try:
            orders, ortools_stats = _ortools_routes(problem, time_limit * search_share,
                                                    iterations)
        except RuntimeError as error:  # no first solution in time: build one ourselves
            log.info("routing: %s; starting from cheapest insertion", error)
            orders, ortools_stats = _insertion_routes(problem), {"failed": str(error)}
    stats = {"ortools": ortools_stats,
             "ortools_makespan": float(route_times(problem, orders).max())}
    if on_progress:
        on_progress(search_share)
    if improve:
        remaining = max(0.0, time_limit - (time.perf_counter() - started))
        orders, moves = improve_min_max(problem, orders, time_limit=remaining,
                                        max_moves=None if iterations is None else 50 * iterations,
                                        seed=seed)
        stats["improvement_moves"] = moves
    times = route_times(problem, orders)
    stats["makespan"] = float(times.max())
    stats["wall_s"] = time.perf_counter() - started
    log.info("routing: makespan %.6g s (OR-Tools %.6g s)", stats["makespan"],
             stats["ortools_makespan"])
    return Routes(tuple(tuple(o) for o in orders), times, stats)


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


def _insertion_routes(problem: RoutingProblem) -> list[list[int]]:
    """Routes by insertion: visits farthest from every start first, each where it least
    raises the makespan (then where it adds least time). O(N^2) numpy work; the start
    for problems OR-Tools cannot take or does not solve in time."""
    paths = _Paths(problem)
    starts = np.asarray(problem.starts)
    visits = np.asarray(problem.visits)
    far = paths.d[np.ix_(starts, visits)].min(axis=0)
    speeds = np.asarray(problem.speeds, dtype=float)
    nodes = [list(paths.nodes(v, ())) for v in range(problem.num_vehicles)]
    times = np.zeros(problem.num_vehicles)
    d, service = paths.d, paths.service
    for node in visits[np.argsort(-far, kind="stable")]:
        best = None
        makespan = times.max()
        for v, path in enumerate(nodes):
            a, b = np.asarray(path[:-1]), np.asarray(path[1:])
            extra = d[a, node] + d[node, b] - d[a, b] + service[node]
            e = int(np.argmin(extra))
            new_time = times[v] + extra[e] / speeds[v]
            score = (max(new_time, makespan), extra[e] / speeds[v])
            if best is None or score < best[0]:
                best = (score, v, e, new_time)
        _, v, e, new_time = best
        nodes[v].insert(e + 1, int(node))
        times[v] = new_time
    return [path[1:-1] for path in nodes]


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
        return _route_time(self.problem, v, order)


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


def optimise_route_numpy(paths: _Paths, v: int, order: Sequence[int], *,
                         max_passes: int = 10_000) -> list[int]:
    """2-opt and Or-opt on one route by dense numpy passes: the fallback for routes too long
    for a dense local matrix in the compiled search."""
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


# --- single-route search (compiled) ----------------------------------------------------------
# A route is a path over local indices 0..L-1 whose first and last entries stay put (start and
# end; a closed tour's depot appears as two local nodes at distance 0). 2-opt and Or-opt moves
# are looked up through K-nearest-neighbour lists, with a work stack of "dirty" nodes
# (don't-look bits), and iterated local search kicks the path with local double bridges. The
# random numbers come from an explicit xorshift state, so a seed gives one result.

_NEIGHBOURS = 10
_KICK_WINDOW = 30


@njit(cache=True)
def _xorshift(state: np.ndarray) -> int:
    x = state[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    state[0] = x
    return int(x >> np.uint64(1))


@njit(cache=True)
def _reverse(path: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:
    while i < j:
        a, b = path[i], path[j]
        path[i], path[j] = b, a
        pos[b], pos[a] = i, j
        i += 1
        j -= 1


@njit(cache=True)
def _push(stack: np.ndarray, flags: np.ndarray, top: int, node: int) -> int:
    if not flags[node]:
        flags[node] = True
        stack[top] = node
        top += 1
    return top


@njit(cache=True)
def _move_segment(path: np.ndarray, pos: np.ndarray, i: int, s: int, e: int,
                  reverse: bool, buffer: np.ndarray) -> None:
    """Move path[i:i+s] between positions e and e+1 (e outside [i-1, i+s-1])."""
    for t in range(s):
        buffer[t] = path[i + s - 1 - t] if reverse else path[i + t]
    if e < i:
        for t in range(i - 1, e, -1):  # shift path[e+1 .. i-1] right by s
            path[t + s] = path[t]
            pos[path[t + s]] = t + s
        for t in range(s):
            path[e + 1 + t] = buffer[t]
            pos[buffer[t]] = e + 1 + t
    else:
        for t in range(i + s, e + 1):  # shift path[i+s .. e] left by s
            path[t - s] = path[t]
            pos[path[t - s]] = t - s
        for t in range(s):
            path[e - s + 1 + t] = buffer[t]
            pos[buffer[t]] = e - s + 1 + t


@njit(cache=True)
def _local_search(d: np.ndarray, neigh: np.ndarray, path: np.ndarray, pos: np.ndarray,
                  stack: np.ndarray, flags: np.ndarray, top: int) -> None:
    """2-opt (both directions) and Or-opt (runs of 1-3, either way round) until no move
    on a dirty node shortens the path; a moved edge's ends become dirty again."""
    size = path.shape[0]
    width = neigh.shape[1]
    eps = 1e-10
    buffer = np.empty(3, dtype=np.int64)
    while top > 0:
        top -= 1
        a = stack[top]
        flags[a] = False
        i = pos[a]
        moved = False
        # 2-opt with a's successor edge: new edges (a, c) and (b, succ c).
        if i < size - 1:
            b = path[i + 1]
            dab = d[a, b]
            for k in range(width):
                c = neigh[a, k]
                dac = d[a, c]
                if dac >= dab - eps:
                    break
                j = pos[c]
                if j >= size - 1 or j == i or j == i + 1 or j + 1 == i:
                    continue
                cn = path[j + 1]
                if dac + d[b, cn] - dab - d[c, cn] < -eps:
                    if i < j:
                        _reverse(path, pos, i + 1, j)
                    else:
                        _reverse(path, pos, j + 1, i)
                    for x in (a, b, c, cn):
                        top = _push(stack, flags, top, x)
                    moved = True
                    break
        # 2-opt with a's predecessor edge: new edges (a, c) and (b, pred c).
        if not moved and i > 0:
            b = path[i - 1]
            dab = d[a, b]
            for k in range(width):
                c = neigh[a, k]
                dac = d[a, c]
                if dac >= dab - eps:
                    break
                j = pos[c]
                if j <= 0 or j == i or j == i - 1 or j - 1 == i:
                    continue
                cp = path[j - 1]
                if dac + d[b, cp] - dab - d[c, cp] < -eps:
                    if j > i:
                        _reverse(path, pos, i, j - 1)
                    else:
                        _reverse(path, pos, j, i - 1)
                    for x in (a, b, c, cp):
                        top = _push(stack, flags, top, x)
                    moved = True
                    break
        # Or-opt: the run path[i : i+s] moved (maybe reversed) onto an edge near its ends.
        if not moved and 0 < i:
            for s in range(1, 4):
                if i + s > size - 1:
                    break
                first, last = path[i], path[i + s - 1]
                prev, nxt = path[i - 1], path[i + s]
                removal = d[prev, first] + d[last, nxt] - d[prev, nxt]
                if removal <= eps:
                    continue
                best, best_e, best_rev = eps, -1, False
                for side in range(2):
                    end = first if side == 0 else last
                    for k in range(width):
                        c = neigh[end, k]
                        if d[end, c] >= removal:
                            break
                        j = pos[c]
                        if i <= j <= i + s - 1:
                            continue
                        for e in (j - 1, j):  # edges (path[e], path[e+1]) at c
                            if e < 0 or e >= size - 1 or (i - 1 <= e <= i + s - 1):
                                continue
                            u, v = path[e], path[e + 1]
                            base = d[u, v]
                            forward = d[u, first] + d[last, v] - base
                            backward = d[u, last] + d[first, v] - base
                            if removal - forward > best:
                                best, best_e, best_rev = removal - forward, e, False
                            if removal - backward > best:
                                best, best_e, best_rev = removal - backward, e, True
                if best_e >= 0:
                    u, v = path[best_e], path[best_e + 1]
                    _move_segment(path, pos, i, s, best_e, best_rev, buffer)
                    for x in (prev, nxt, first, last, u, v):
                        top = _push(stack, flags, top, x)
                    moved = True
                    break
        if moved:
            top = _push(stack, flags, top, a)


@njit(cache=True)
def _path_length(d: np.ndarray, path: np.ndarray) -> float:
    total = 0.0
    for t in range(path.shape[0] - 1):
        total += d[path[t], path[t + 1]]
    return total


@njit(cache=True)
def _iterated_local_search(d: np.ndarray, neigh: np.ndarray, path: np.ndarray,
                           kicks: int, stall_limit: int, state: np.ndarray) -> tuple[float, int]:
    """Local search, then `kicks` rounds of: a random double bridge inside a window of the
    path, local search from the dirty ends, keep the result unless it is longer. Stops early
    after `stall_limit` rounds without a strict improvement. Returns (length, rounds)."""
    size = path.shape[0]
    pos = np.empty(size, dtype=np.int64)
    for t in range(size):
        pos[path[t]] = t
    stack = np.empty(size, dtype=np.int64)
    flags = np.zeros(size, dtype=np.bool_)
    top = 0
    for t in range(size):
        top = _push(stack, flags, top, path[t])
    _local_search(d, neigh, path, pos, stack, flags, top)
    current = _path_length(d, path)
    if size < 8:
        return current, 0
    backup = path.copy()
    segment = np.empty(size, dtype=np.int64)
    stall = 0
    rounds = 0
    while rounds < kicks:
        rounds += 1
        backup[:] = path
        p1 = _xorshift(state) % (size - 4)  # cut after p1, p2, p3 with p3 <= size - 2
        window = min(size - 2 - p1, _KICK_WINDOW)
        if window < 2:
            continue
        p2 = p1 + 1 + _xorshift(state) % (window - 1)
        p3 = p2 + 1 + _xorshift(state) % (p1 + window - p2)
        count = 0
        for t in range(p2 + 1, p3 + 1):  # A B C D -> A C B D
            segment[count] = path[t]
            count += 1
        for t in range(p1 + 1, p2 + 1):
            segment[count] = path[t]
            count += 1
        for t in range(count):
            path[p1 + 1 + t] = segment[t]
            pos[segment[t]] = p1 + 1 + t
        top = 0
        for t in (p1, p1 + 1, p2, p2 + 1, p3, p3 + 1, p1 + p3 - p2, p1 + p3 - p2 + 1):
            top = _push(stack, flags, top, path[t])
        _local_search(d, neigh, path, pos, stack, flags, top)
        length = _path_length(d, path)
        if length < current - 1e-9 * (1.0 + current):
            current = length
            stall = 0
        else:
            stall += 1
            if length <= current:
                current = length
            else:
                path[:] = backup
                for t in range(size):
                    pos[path[t]] = t
            if stall >= stall_limit:
                break
    return current, rounds


def _route_search(paths: _Paths, v: int, order: Sequence[int], kicks: int, stall: int,
                  state: np.ndarray) -> list[int]:
    """One route re-ordered by the compiled search (its start and end stay put)."""
    nodes = paths.nodes(v, order)
    if len(nodes) <= 3 or len(nodes) > _MAX_COMPILED_ROUTE:
        return list(order) if len(nodes) <= 3 else optimise_route_numpy(paths, v, order)
    d = paths.d[np.ix_(nodes, nodes)]
    masked = d + np.diag(np.full(len(nodes), np.inf))
    width = min(_NEIGHBOURS, len(nodes) - 1)
    neigh = np.argsort(masked, axis=1, kind="stable")[:, :width].astype(np.int64)
    path = np.arange(len(nodes), dtype=np.int64)
    _iterated_local_search(d, neigh, path, kicks, stall, state)
    return [int(x) for x in nodes[path[1:-1]]]


def optimise_route(paths: _Paths, v: int, order: Sequence[int]) -> list[int]:
    """2-opt and Or-opt on one route until neither shortens it (start and end stay put)."""
    return _route_search(paths, v, order, 0, 1, np.array([_SEED_MIX], dtype=np.uint64))


def _seed_state(seed: int) -> np.ndarray:
    return np.array([(_SEED_MIX ^ (seed * 0x2545F4914F6CDD1D)) % 2**64 or 1], dtype=np.uint64)


def _key(times: np.ndarray) -> tuple[float, float]:
    return float(times.max()), float(times.sum())


class _Search:
    """Ruin-and-recreate for the makespan: remove a few visits that lie close together,
    re-insert each where it least raises the makespan (then where it adds least time), re-run
    the route search on the changed routes, and accept by record-to-record travel on
    (makespan, total time); the best solution seen is kept."""

    def __init__(self, problem: RoutingProblem, paths: _Paths, orders: list[list[int]],
                 state: np.ndarray) -> None:
        self.problem, self.paths, self.state = problem, paths, state
        self.speeds = np.asarray(problem.speeds, dtype=float)
        self.orders = orders
        self.times = np.array([paths.time(v, o) for v, o in enumerate(orders)])
        visits = np.asarray(problem.visits)
        self.visits = visits
        width = min(len(visits), 25)
        self.near = np.empty((len(visits), width), dtype=int)
        for lo in range(0, len(visits), 512):  # row blocks: no second N x N matrix
            sub = paths.d[np.ix_(visits[lo:lo + 512], visits)]
            part = np.argpartition(sub, width - 1, axis=1)[:, :width]
            rank = np.argsort(np.take_along_axis(sub, part, axis=1), axis=1, kind="stable")
            self.near[lo:lo + 512] = visits[np.take_along_axis(part, rank, axis=1)]
        self.index = {int(x): i for i, x in enumerate(visits)}

    def random(self, n: int) -> int:
        return _xorshift(self.state) % max(1, n)

    def insert(self, orders: list[list[int]], times: np.ndarray, node: int) -> None:
        d, service = self.paths.d, self.paths.service
        best = None
        makespan = times.max()
        for v, order in enumerate(orders):
            path = self.paths.nodes(v, order)
            a, b = path[:-1], path[1:]
            extra = d[a, node] + d[node, b] - d[a, b] + service[node]
            e = int(np.argmin(extra))
            new_time = times[v] + extra[e] / self.speeds[v]
            score = (max(new_time, makespan), extra[e] / self.speeds[v])
            if best is None or score < best[0]:
                best = (score, v, e, new_time)
        _, v, e, new_time = best
        orders[v].insert(e, node)
        times[v] = new_time

    def round(self, threshold: float, record: float) -> bool:
        """One ruin-and-recreate step, accepted when it improves the current solution or keeps
        the makespan within `threshold` of the record; True when it improved."""
        orders = [list(o) for o in self.orders]
        times = self.times.copy()
        n = len(self.visits)
        longest = int(np.argmax(times))
        if orders[longest] and self.random(2) == 0:
            seed_node = orders[longest][self.random(len(orders[longest]))]
        else:
            seed_node = int(self.visits[self.random(n)])
        count = 1 + self.random(max(2, min(n // 8, 12)))
        removed = [int(x) for x in self.near[self.index[seed_node], :count]]
        removed_set = set(removed)
        touched = set()
        for v, order in enumerate(orders):
            kept = [x for x in order if x not in removed_set]
            if len(kept) != len(order):
                orders[v] = kept
                times[v] = self.paths.time(v, kept)
                touched.add(v)
        for t in range(len(removed) - 1, 0, -1):  # random insertion order
            j = self.random(t + 1)
            removed[t], removed[j] = removed[j], removed[t]
        for node in removed:
            before = [len(o) for o in orders]
            self.insert(orders, times, node)
            touched.update(v for v in range(len(orders)) if len(orders[v]) != before[v])
        for v in touched:
            orders[v] = _route_search(self.paths, v, orders[v], 0, 1, self.state)
            times[v] = self.paths.time(v, orders[v])
        new, old = _key(times), _key(self.times)
        if new < old or new[0] <= record * (1.0 + threshold):
            self.orders, self.times = orders, times
            return new < old
        return False


def improve_min_max(problem: RoutingProblem, orders: Sequence[Sequence[int]], *,
                    time_limit: float, max_moves: int | None = None, seed: int = 0
                    ) -> tuple[list[list[int]], int]:
    """Lower the makespan of given routes. One vehicle: iterated local search on its route
    (2-opt, Or-opt, double-bridge kicks). Several: each route so improved, then
    ruin-and-recreate rounds (see `_Search`) with moves of visits off the longest route.
    Stops at the clock, at `max_moves` rounds, or when rounds stop paying. Assumes symmetric
    distances (2-opt reverses runs); returns the routes and the number of rounds run."""
    deadline = time.perf_counter() + time_limit
    paths = _Paths(problem)
    state = _seed_state(seed)
    orders = [list(o) for o in orders]
    if not _symmetric(paths.d):
        log.info("routing: asymmetric distances, improvement phase skipped")
        return orders, 0
    budget = max_moves if max_moves is not None else 2**62
    rounds = 0
    if problem.num_vehicles == 1:
        size = len(orders[0]) + 2
        stall = 20_000 + 500 * size
        best_time, idle = paths.time(0, orders[0]), 0
        while rounds < budget and time.perf_counter() < deadline and idle < stall:
            batch = int(min(budget - rounds, 1000))
            candidate = _route_search(paths, 0, orders[0], batch, batch, state)
            rounds += batch
            value = paths.time(0, candidate)
            if value < best_time * (1 - 1e-12):
                orders[0], best_time, idle = candidate, value, 0
            else:
                orders[0], idle = candidate, idle + batch  # equal length: a plateau move
        return orders, rounds
    if max_moves is not None:  # a round of ruin-and-recreate costs about ten kicks
        budget = max(1, max_moves // 10)
    orders = [_route_search(paths, v, o, 10 * len(o), 1000, state)
              for v, o in enumerate(orders)]
    orders, moved = _transfers(problem, paths, orders, deadline, budget)
    search = _Search(problem, paths, orders, state)
    best_orders, best_key = [list(o) for o in search.orders], _key(search.times)
    horizon = budget if max_moves is not None else None
    started, stall = time.perf_counter(), 0
    stall_limit = _STALL_BASE + _STALL_PER_VISIT * len(problem.visits)
    while rounds < budget and time.perf_counter() < deadline and stall < stall_limit:
        if horizon is not None:
            progress = rounds / max(1, horizon)
        else:
            progress = (time.perf_counter() - started) / max(1e-9, deadline - started)
        search.round(_THRESHOLD * max(0.0, 1.0 - progress), best_key[0])
        rounds += 1
        key = _key(search.times)
        if key < best_key:
            best_orders, best_key, stall = [list(o) for o in search.orders], key, 0
        else:
            stall += 1
    # Polish the best: each route alone, then moves off the longest route.
    best_orders = [_route_search(paths, v, o, 20 * len(o), 2000, state)
                   for v, o in enumerate(best_orders)]
    best_orders, more = _transfers(problem, paths, best_orders, deadline + 1.0, 10_000)
    return best_orders, rounds + moved + more


def _symmetric(d: np.ndarray) -> bool:
    """d == d.T up to rounding, checked in row blocks (no N x N temporaries)."""
    for lo in range(0, len(d), 512):
        block, mirror = d[lo:lo + 512], d[:, lo:lo + 512].T
        if not np.allclose(block, mirror):
            return False
    return True


def _transfers(problem: RoutingProblem, paths: _Paths, orders: list[list[int]],
               deadline: float, budget: int) -> tuple[list[list[int]], int]:
    """Move visits off the longest route while that lowers the larger of the two times."""
    times = np.array([paths.time(v, o) for v, o in enumerate(orders)])
    moves = 0
    while moves < budget and time.perf_counter() < deadline:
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


# --- close-enough tours ----------------------------------------------------------------------


@dataclass(frozen=True)
class CloseEnoughTour:
    """A closed tour from a depot that touches every disk: the visiting order, the turning
    point in each disk (in that order) and the tour length."""

    order: tuple[int, ...]
    points: np.ndarray
    length: float
    stats: dict = field(default_factory=dict)


def _closed_length(depot: np.ndarray, points: np.ndarray) -> float:
    ring = np.vstack([depot, points, depot])
    return float(np.hypot(*np.diff(ring, axis=0).T).sum())


def _to_segments(centres: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(centres), len(a)) distances from centres to the segments a[k] -> b[k]."""
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    c = centres[:, None, :]
    t = np.clip(((c - a) * ab).sum(axis=2) / length2, 0.0, 1.0)
    return np.hypot(*(c - a - t[..., None] * ab).transpose(2, 0, 1))


def _uncovered(centres: np.ndarray, radii: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Indices of disks the closed polyline `ring` (first = last point) does not touch."""
    out = []
    for lo in range(0, len(centres), 512):
        gap = _to_segments(centres[lo:lo + 512], ring[:-1], ring[1:]).min(axis=1)
        out.extend(lo + np.flatnonzero(gap > radii[lo:lo + 512] * (1 + 1e-9) + 1e-12))
    return np.asarray(out, dtype=int)


def _drop_passed(centres: np.ndarray, radii: np.ndarray, depot: np.ndarray,
                 order: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Positions of `order` to keep: a disk whose turning point can be cut out (its two legs
    replaced by the chord) while the tour still touches it and every disk near those legs is
    dropped, the largest detours first. Returns a boolean mask over the order."""
    ring = np.vstack([depot, points, depot])
    keep = np.ones(len(order), dtype=bool)
    prev_of = np.arange(-1, len(order) + 1)  # over ring indices: point i is ring[i + 1]
    next_of = np.arange(1, len(order) + 3)
    detour = (np.hypot(*(ring[1:-1] - ring[:-2]).T) + np.hypot(*(ring[2:] - ring[1:-1]).T)
              - np.hypot(*(ring[2:] - ring[:-2]).T))
    alive = np.ones(len(ring), dtype=bool)
    for i in np.argsort(-detour, kind="stable"):
        if detour[i] <= 1e-12:
            break
        k = i + 1
        a, b = prev_of[k], next_of[k]
        chord_a, chord_b = ring[a][None], ring[b][None]
        # Disks touched by the two legs through point k are at risk; each must still be
        # touched by the chord or by another leg of the tour.
        legs_a = np.vstack([ring[a], ring[k]])
        legs_b = np.vstack([ring[k], ring[b]])
        near = _to_segments(centres, legs_a, legs_b).min(axis=1) <= radii * (1 + 1e-9)
        risk = np.flatnonzero(near)
        if len(risk):
            live = np.flatnonzero(alive[:-1])
            starts = ring[live]
            ends = ring[next_of[live]]
            others = (live != a) & (live != k)
            d_other = _to_segments(centres[risk], starts[others], ends[others])
            d_chord = _to_segments(centres[risk], chord_a, chord_b)[:, 0]
            reach = np.minimum(d_other.min(axis=1) if d_other.shape[1] else np.inf, d_chord)
            if (reach > radii[risk] * (1 - 1e-9)).any():
                continue
        keep[i] = False
        alive[k] = False
        next_of[a], prev_of[b] = b, a
    return keep


def solve_close_enough(centres: np.ndarray, radii: np.ndarray, depot: np.ndarray, *,
                       time_limit: float = 10.0, seed: int = 0, passes: int = 12
                       ) -> CloseEnoughTour:
    """The close-enough TSP: a shortest closed tour from `depot` that comes within radii[i]
    of every centre (the routing half of the planner's disks, on its own).

    A first order comes from `solve_routing` on close-enough costs (centre distance less both
    radii, a lower bound on each leg). Then, alternately: the exact turning points of the
    order (`tourplan.refine.shortest_through_disks`, a second-order cone program); disks the
    tour crosses anyway lose their turning point (the tour is re-solved without them and any
    disk left untouched is put back where it is cheapest); the order is re-optimised as a tour
    through the remaining points (iterated local search). The best tour that touches every
    disk is returned; `order` lists only the disks that have a turning point, the others are
    crossed in passing. Half the time limit goes to the first order.
    """
    from .refine import shortest_through_disks  # refinement is the next stage; import late

    started = time.perf_counter()
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float)
    depot = np.asarray(depot, dtype=float)
    n = len(centres)
    if n == 0:
        return CloseEnoughTour((), centres.copy(), 0.0, {})
    nodes = np.vstack([depot, centres])
    spans = np.hypot(*(nodes[:, None] - nodes[None]).transpose(2, 0, 1))
    ring_radii = np.r_[0.0, radii]
    costs = np.maximum(spans - ring_radii[:, None] - ring_radii[None, :], 0.0)
    problem = RoutingProblem(costs, tuple(range(1, n + 1)), (0,), (0,), (1.0,))
    routes = solve_routing(problem, time_limit=0.5 * time_limit, seed=seed)
    state = _seed_state(seed)

    def turning(order: np.ndarray) -> np.ndarray:
        return shortest_through_disks(depot, centres[order], radii[order], depot)

    def covering(order: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Put untouched disks back into the order (cheapest leg) until all are touched."""
        for _ in range(20):
            ring = np.vstack([depot, points, depot])
            missing = _uncovered(centres, radii, ring)
            if not len(missing):
                return order, points
            gaps = _to_segments(centres[missing], ring[:-1], ring[1:]) - radii[missing, None]
            legs = gaps.argmin(axis=1)
            order = list(order)
            for leg, j in sorted(zip(legs.tolist(), missing.tolist(), strict=True),
                                 reverse=True):
                order.insert(leg, j)
            order = np.asarray(order)
            points = turning(order)
        raise RuntimeError("close-enough tour: disks left untouched")  # pragma: no cover

    history: list[float] = []

    def alternate(order: np.ndarray, points: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        best = (_closed_length(depot, points), order, points)
        for _ in range(passes):
            if time.perf_counter() - started > time_limit:
                break
            keep = _drop_passed(centres, radii, depot, order, points)
            if not keep.all():
                order, points = covering(order[keep], turning(order[keep]))
            # Re-order as a tour through the current turning points (node 0 = the depot).
            ring = np.vstack([depot, points])
            size = len(order)
            d = np.hypot(*(ring[:, None] - ring[None]).transpose(2, 0, 1))
            through = _Paths(RoutingProblem(d, tuple(range(1, size + 1)), (0,), (0,), (1.0,)))
            kicks = int(min(20_000, 100 * size))
            relabelled = _route_search(through, 0, list(range(1, size + 1)), kicks, kicks,
                                       state)
            candidate = order[np.asarray(relabelled) - 1]
            if not np.array_equal(candidate, order):
                order, points = covering(candidate, turning(candidate))
            length = _closed_length(depot, points)
            if length < best[0] * (1 - 1e-9):
                best = (length, order, points)
            else:
                break
        history.append(best[0])
        return best

    # Two starts: the close-enough routing order, and the tour through the centres.
    starts = [np.asarray(routes.orders[0]) - 1]
    centre_paths = _Paths(RoutingProblem(spans, tuple(range(1, n + 1)), (0,), (0,), (1.0,)))
    starts.append(np.asarray(_route_search(centre_paths, 0, list(range(1, n + 1)),
                                           int(min(20_000, 100 * n)), 10**9, state)) - 1)
    best = min((alternate(*covering(o, turning(o))) for o in starts), key=lambda b: b[0])
    kicks = 0
    while time.perf_counter() - started < time_limit and len(best[1]) >= 8:
        # Perturb the best order by a local double bridge, then alternate again from there.
        order = best[1].copy()
        size = len(order)
        p1 = _xorshift(state) % (size - 3)
        window = min(size - 1 - p1, 12)
        if window >= 3:
            p2 = p1 + 1 + _xorshift(state) % (window - 2)
            p3 = p2 + 1 + _xorshift(state) % (p1 + window - p2 - 1)
            order = np.concatenate([order[:p1 + 1], order[p2 + 1:p3 + 1], order[p1 + 1:p2 + 1],
                                    order[p3 + 1:]])
        kicks += 1
        trial = alternate(*covering(order, turning(order)))
        if trial[0] < best[0] * (1 - 1e-9):
            best = trial
    length, order, points = best
    stats = {"routing": routes.stats, "lengths": history, "kicks": kicks,
             "turning_points": len(order),
             "wall_s": time.perf_counter() - started}
    log.info("close-enough tour: %.6g after %d passes", length, len(history) - 1)
    return CloseEnoughTour(tuple(int(i) for i in order), points, length, stats)
