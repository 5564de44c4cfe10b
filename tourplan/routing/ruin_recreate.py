"""The min-max improvement phase: lower the makespan of given routes.

One vehicle: iterated local search on its route. Several: each route so improved, moves of
visits off the longest route, then ruin-and-recreate rounds (remove a few visits that lie
close together, re-insert each by cheapest insertion, re-run the local search on the changed
routes, accept by record-to-record travel on (makespan, total time); on a dense matrix the
round is compiled, `compiled_round`), keeping the best solution seen; the best is polished at
the end. A descent that stalls before the budget ends is followed by cycles that restart
from the best solution, their threshold falling from 30 % and from 5 % in turn: the high one
leaves the current split of the visits between vehicles.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..stop import Stop
from .compiled_round import compiled_round
from .insertion import insert_cheapest
from .local_search import (
    improve_route,
    optimise_route,
    random_below,
    route_search,
    seed_state,
)
from .point_costs import PointCosts
from .problem import NodePaths, RoutingProblem, symmetric

__all__ = ["improve_min_max"]

_THRESHOLD = 0.05  # record-to-record acceptance: makespan up to 5 % above the best, falling to 0
_STALL_BASE, _STALL_PER_VISIT = 20_000, 200  # ruin-and-recreate rounds without a new best
# After a stall, cycles of this many rounds, each threshold falling to 0 over one; the search
# ends after _GIVE_UP cycles in a row without a new best. The single descent left berlin52
# (m = 3) at 3149.8 on every seed, stalled after half of 60 s; cycles from every round on
# reached LKH-3's 3069.6 there but, on 150-200 visits, ended 60 s inside a 30 % cycle
# (suite b's max 5.33 % against 2.99 %), so they begin only where the descent stalls.
_CYCLE_THRESHOLDS = (0.3, 0.05)
_CYCLE_BASE, _CYCLE_PER_VISIT = 10_000, 100
_GIVE_UP = 4
_NEAR = 25  # neighbours of a visit that a ruin may remove with it
# Transfers on costs from points: the visits of the longest route tried (those whose removal
# saves most), and the visits of each other route whose edges each is tried next to.
_TRANSFER_CANDIDATES, _TRANSFER_NEAR = 200, 6
_POLISH_MOVES = 10_000

log = logging.getLogger("tourplan")


def improve_min_max(problem: RoutingProblem, orders: Sequence[Sequence[int]], *, stop: Stop,
                    seed: int = 0, polished: bool = False) -> tuple[list[list[int]], int]:
    """Routes of lower makespan from `orders`, and the iterations run.

    One iteration is, for one vehicle, one kick of the iterated local search (see
    `improve_route`); for several, one move of a visit off the longest route or one
    ruin-and-recreate round (a few milliseconds at most on a few hundred visits). The local
    optimisation of each route before and after, and the final moves off the longest route
    (at most 10,000, each strictly lowering the larger of two route times), are bounded work
    of their own that the stop does not count. Once 20,000 + 200 per visit rounds bring no
    new best, cycles of 10,000 + 100 per visit rounds restart from the best, and the search
    ends when 4 of them in a row bring none. `polished`: the orders are this function's own
    result (a search continued), so the local optimisation before is skipped. Assumes
    symmetric distances (2-opt reverses runs).
    """
    paths = NodePaths(problem)
    state = seed_state(seed)
    orders = [list(o) for o in orders]
    if not symmetric(paths.d):
        log.info("routing: asymmetric distances, improvement phase skipped")
        return orders, 0
    if problem.num_vehicles == 1:
        order, kicks = improve_route(paths, 0, orders[0], stop=stop, state=state)
        return [order], kicks
    moved = 0
    if not polished:
        orders = [route_search(paths, v, o, kicks=10 * len(o), stall=1000, state=state)
                  for v, o in enumerate(orders)]
        orders, moved = _transfers(paths, orders, stop=stop)
    search = (_PointRuinRecreate if isinstance(paths.d, PointCosts) else _MatrixRuinRecreate)(
        paths, orders, state)
    phase = stop.share(1.0)  # the descent's threshold falls over what is left of the budget
    stall, stall_limit = 0, _STALL_BASE + _STALL_PER_VISIT * len(problem.visits)
    while stall < stall_limit and not phase():
        stall = 0 if search.round(_THRESHOLD * max(0.0, 1.0 - phase.spent())) else stall + 1
    if stall >= stall_limit:  # stalled with budget left
        _cycles(search, phase, _CYCLE_BASE + _CYCLE_PER_VISIT * len(problem.visits))
    best_orders = [route_search(paths, v, o, kicks=20 * len(o), stall=2000, state=state)
                   for v, o in enumerate(search.best_orders)]
    best_orders, more = _transfers(paths, best_orders, stop=Stop(iterations=_POLISH_MOVES))
    return best_orders, moved + search.rounds + more


def _cycles(search: _RuinRecreate, phase: Stop, length: int) -> None:
    """Rounds in cycles of `length` that restart from the best solution, the threshold of
    each falling to 0 from the next of _CYCLE_THRESHOLDS, until `phase` ends or _GIVE_UP
    cycles in a row bring no new best."""
    cycle = fruitless = 0
    while fruitless < _GIVE_UP:
        search.restart()
        top = _CYCLE_THRESHOLDS[cycle % len(_CYCLE_THRESHOLDS)]
        found = False
        for step in range(length):
            if phase():
                return
            found = search.round(top * (1.0 - (step + 1) / length)) or found
        fruitless = 0 if found else fruitless + 1
        cycle += 1


def _key(times: np.ndarray) -> tuple[float, float]:
    return float(times.max()), float(times.sum())


def _best_transfer(paths: NodePaths, times: np.ndarray, orders: list[list[int]], longest: int
                   ) -> tuple[float, int, int, int] | None:
    """The move of one visit off the longest route that most lowers max(the two route times):
    (that time, the visit's place in the longest route, the other vehicle, its edge)."""
    d, speeds = paths.d, paths.speeds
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


def _best_near_transfer(paths: NodePaths, times: np.ndarray, orders: list[list[int]],
                        longest: int, trees: dict[int, cKDTree]
                        ) -> tuple[float, int, int, int] | None:
    """`_best_transfer` for costs from coordinates: the _TRANSFER_CANDIDATES visits of the
    longest route whose removal saves most are tried, on every other route, on the edges
    next to their _TRANSFER_NEAR nearest visits there (a KD-tree per route, kept in `trees`
    until the route changes), so a move costs O(m x candidates x neighbours) cost entries
    rather than O(route x all visits), and still reaches every route (as the matrix search
    does: a route alone in a cluster may best take visits from far away)."""
    d, speeds = paths.d, paths.speeds
    assert isinstance(d, PointCosts)
    path = paths.nodes(longest, orders[longest])
    if len(path) <= 2:
        return None
    saving = (d[path[:-2], path[1:-1]] + d[path[1:-1], path[2:]] - d[path[:-2], path[2:]]
              + paths.service[path[1:-1]])
    chosen = np.argsort(-saving, kind="stable")[:_TRANSFER_CANDIDATES]
    inner = path[1:-1][chosen]
    t_without = times[longest] - saving[chosen] / speeds[longest]
    best, best_value = None, times[longest] * (1 - 1e-9)
    for other, order in enumerate(orders):
        if other == longest:
            continue
        target = paths.nodes(other, order)
        if len(target) > 2:  # edges before and after each of the nearest visits
            if other not in trees:
                trees[other] = cKDTree(d.points[target[1:-1]])
            width = min(_TRANSFER_NEAR, len(target) - 2)
            near = trees[other].query(d.points[inner], k=width)[1]
            place = 1 + np.asarray(near).reshape(len(inner), width)
            edges = np.hstack([place - 1, place])
        else:  # an empty route: its one edge
            edges = np.zeros((len(inner), 1), dtype=int)
        a, b = target[edges], target[edges + 1]
        x = inner[:, None]
        extra = d[a, x] + d[x, b] - d[a, b] + paths.service[x]
        value = np.maximum(t_without[:, None], times[other] + extra / speeds[other])
        u, e = np.unravel_index(int(np.argmin(value)), value.shape)
        if value[u, e] < best_value:
            best_value = float(value[u, e])
            best = (best_value, int(chosen[u]), other, int(edges[u, e]))
    return best


def _transfers(paths: NodePaths, orders: list[list[int]], *, stop: Stop
               ) -> tuple[list[list[int]], int]:
    """Move visits off the longest route while that lowers the larger of the two times (one
    iteration of `stop` per move); on costs from coordinates, only onto edges near the
    visit."""
    times = paths.times(orders)
    moves = 0
    near = isinstance(paths.d, PointCosts)
    trees: dict[int, cKDTree] = {}
    while True:
        longest = int(np.argmax(times))
        move = (_best_near_transfer(paths, times, orders, longest, trees) if near
                else _best_transfer(paths, times, orders, longest))
        if move is None or stop():
            break
        _, u, other, edge = move
        node = orders[longest].pop(u)
        orders[other].insert(edge, node)
        for v in (longest, other):
            orders[v] = optimise_route(paths, v, orders[v])
            times[v] = paths.time(v, orders[v])
            trees.pop(v, None)
        moves += 1
    return orders, moves


class _RuinRecreate:
    """The current and the best solution of ruin-and-recreate, the rounds run, and one round
    (`round`); the subclasses hold the current solution and ruin and recreate it."""

    def __init__(self, paths: NodePaths, orders: list[list[int]], state: np.ndarray) -> None:
        self.paths, self.state = paths, state
        self.current = self._load(orders)
        self.times = paths.times(orders)
        self.best_orders, self.best_key = [list(o) for o in orders], _key(self.times)
        self.rounds = 0
        visits = np.asarray(paths.problem.visits)
        self.visits = visits
        width = min(len(visits), _NEAR)
        if isinstance(paths.d, PointCosts):  # each visit first, as on the matrix (its 0)
            found = paths.d.neighbours(visits, width - 1)
            self.near = np.hstack([visits[:, None], visits[found]])
            return
        self.near = np.empty((len(visits), width), dtype=np.int64)
        for lo in range(0, len(visits), 512):  # row blocks: no second N x N matrix
            sub = paths.d[np.ix_(visits[lo:lo + 512], visits)]
            part = np.argpartition(sub, width - 1, axis=1)[:, :width]
            rank = np.argsort(np.take_along_axis(sub, part, axis=1), axis=1, kind="stable")
            self.near[lo:lo + 512] = visits[np.take_along_axis(part, rank, axis=1)]

    def restart(self) -> None:
        """Continue from the best solution (a new cycle)."""
        self.current = self._load(self.best_orders)
        self.times = self.paths.times(self.best_orders)

    def round(self, threshold: float) -> bool:
        """One ruin-and-recreate step, accepted when it improves the current solution or keeps
        the makespan within `threshold` of the best; True when it is a new best."""
        self.rounds += 1
        candidate, times = self._recreated()
        new = _key(times)
        if new < _key(self.times) or new[0] <= self.best_key[0] * (1.0 + threshold):
            self.current, self.times = candidate, times
            if new < self.best_key:
                self.best_orders, self.best_key = self._orders(candidate), new
                return True
        return False

    def _load(self, orders: list[list[int]]) -> Any:
        """The current solution as the subclass holds it, from visit orders."""
        raise NotImplementedError

    def _orders(self, solution: Any) -> list[list[int]]:
        raise NotImplementedError

    def _recreated(self) -> tuple[Any, np.ndarray]:
        """A ruined and recreated copy of the current solution, and its route times."""
        raise NotImplementedError


class _MatrixRuinRecreate(_RuinRecreate):
    """On a dense matrix: routes as rows of node paths (start, visits, end), each round one
    call of the compiled `compiled_round`."""

    def __init__(self, paths: NodePaths, orders: list[list[int]], state: np.ndarray) -> None:
        super().__init__(paths, orders, state)
        assert isinstance(paths.d, np.ndarray)
        self.row_of = np.full(len(paths.d), -1, dtype=np.int64)
        self.row_of[self.visits] = np.arange(len(self.visits))

    def _load(self, orders: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
        rows = np.zeros((len(orders), len(self.paths.d) + 1), dtype=np.int64)
        sizes = np.zeros(len(orders), dtype=np.int64)
        for v, order in enumerate(orders):
            nodes = self.paths.nodes(v, order)
            rows[v, :len(nodes)], sizes[v] = nodes, len(nodes)
        return rows, sizes

    def _orders(self, solution: tuple[np.ndarray, np.ndarray]) -> list[list[int]]:
        rows, sizes = solution
        return [[int(x) for x in rows[v, 1:sizes[v] - 1]] for v in range(len(sizes))]

    def _recreated(self) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
        rows, sizes = (a.copy() for a in self.current)
        times = self.times.copy()
        compiled_round(self.paths.d, self.paths.service, self.paths.speeds, rows, sizes, times,
                       self.visits, self.near, self.row_of, self.state)
        return (rows, sizes), times


class _PointRuinRecreate(_RuinRecreate):
    """On costs from coordinates: routes as lists of visits, each round in Python with the
    KD-tree route searches of `route_search` (no dense local matrix)."""

    def __init__(self, paths: NodePaths, orders: list[list[int]], state: np.ndarray) -> None:
        super().__init__(paths, orders, state)
        self.index = {int(x): i for i, x in enumerate(self.visits)}

    def _load(self, orders: list[list[int]]) -> list[list[int]]:
        return [list(o) for o in orders]

    def _orders(self, solution: list[list[int]]) -> list[list[int]]:
        return [list(o) for o in solution]

    def _recreated(self) -> tuple[list[list[int]], np.ndarray]:
        orders = [list(o) for o in self.current]
        times = self.times.copy()
        n = len(self.visits)
        longest = int(np.argmax(times))
        if orders[longest] and random_below(self.state, 2) == 0:
            seed_node = orders[longest][random_below(self.state, len(orders[longest]))]
        else:
            seed_node = int(self.visits[random_below(self.state, n)])
        count = 1 + random_below(self.state, max(2, min(n // 8, 12)))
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
            j = random_below(self.state, t + 1)
            removed[t], removed[j] = removed[j], removed[t]
        for node in removed:
            touched.add(insert_cheapest(self.paths, orders, times, node))
        for v in touched:
            orders[v] = route_search(self.paths, v, orders[v], kicks=0, stall=1,
                                     state=self.state)
            times[v] = self.paths.time(v, orders[v])
        return orders, times
