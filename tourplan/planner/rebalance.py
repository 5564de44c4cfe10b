"""Rebalance: targets moved between vehicles, each move scored on the verified plan.

Routing balances the fleet on close-enough costs, and repair then shrinks and grows disks
without ever moving a target to another vehicle: the vehicle that ends last often carries a
target that another vehicle, passing near it anyway, could take for less. Here the targets of
the vehicle that ends last are tried one by one, the largest detour first, each moved to the
cheapest place in the route of the vehicle that would then end earliest. Where no vehicle has
the time to take it, the move is tried as a chain: the vehicle that takes it hands one of its
own targets on to a third vehicle or back (a swap), if the estimate says every vehicle then
ends earlier. Last come exchanges of stretches: the last vehicle and another swap the ends of
their routes (2-opt*) or their beginnings, where the estimate says both then end earlier;
that re-assigns a whole stretch of targets, which single moves reach only one target at a
time, each of them first having to pay off alone. Then single moves that the estimate puts
past t_f: it cannot see what the taker's passes near a target already collect about it. A
loitered target moves with its loiter, re-sized for the taker's circle (loiters go to the
vehicle that flies them fastest, which may be one that already ends last). A trial
re-refines the tours it touches and verifies the whole plan (information from every vehicle
counts); targets it leaves short are repaired as after routing (their disks shrink, a few
rounds, each re-refining the tours that serve them). A trial is kept only when the plan
verifies and its t_f falls, and then the vehicle that ends last is looked at again. No clock
is read: the trials are a fixed sequence, each a checkpoint of the run's deadline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from ..mission import Mission
from ..stop import Stop
from ..tours import Tour
from ..verification import Verification, verify
from .loiters import DiskState, loiter_circle, loiter_seconds, size_loiter
from .repair import repair, trim_loiters
from .tours import refined_tour, use_approach_radii

__all__ = ["Rebalanced", "rebalance"]

# Trials per call: each costs two or three refinements and one verification of the whole
# plan, and as many again for each repair round (at most _REPAIRS) of the targets it leaves
# short.
TRIALS = 24
_REPAIRS = 3
# Chains tried after the single moves, the best estimates first; then exchanges of stretches.
_CHAINS = 8
_EXCHANGES = 4
# Last, single moves that the estimate puts past t_f, the least estimated end first: the
# estimate over centre distances cannot see the information a target gets from the taker's
# passes near it (loiters_mixed #21: a loitered target 10 m from the taker's last target).
_BEYOND = 4

# One step of a move: (target, from vehicle, to vehicle, position in the new route).
Step = tuple[int, int, int, int]
# A move: the new route of every vehicle it touches.
Move = dict[int, list[int]]


@dataclass(frozen=True)
class Rebalanced:
    """The routes after the accepted moves, their disks, tours and verification, the number
    of moves, and whether the trials ran out (False: no candidate was left that helped, so
    any larger budget gives the same)."""

    orders: list[list[int]]
    state: DiskState
    tours: list[Tour]
    result: Verification
    moves: int
    budget_limited: bool


def rebalance(mission: Mission, orders: list[list[int]], state: DiskState, tours: list[Tour],
              result: Verification, pass_radii: np.ndarray, stop: Stop,
              trials: int = TRIALS, *, chains: bool = True,
              loiter_radius: float | None = None) -> Rebalanced:
    """Up to `trials` moves off the vehicle that ends last, single or chained (see the module
    docstring; `chains`: whether chains are tried). A loitered target moves with its loiter,
    flown on the taker's own circle (`loiter_circle`, with the user's `loiter_radius`).
    `pass_radii`: the disks' radii before any repair, as `repair` takes them."""
    orders = [list(order) for order in orders]
    tours = list(tours)
    moves = tried = 0
    limited = True
    while tried < trials:
        slowest = int(np.argmax(result.path_times))
        for move in _candidates(mission, orders, state, result, slowest, chains,
                                loiter_radius):
            if tried >= trials:
                break
            stop.checkpoint()
            tried += 1
            trial_orders = [move.get(v, order) for v, order in enumerate(orders)]
            trial_state = _taken_over(mission, orders, move, state, loiter_radius)
            trial = _trial(mission, trial_orders, trial_state, list(tours), set(move),
                           result.mission_time, pass_radii, stop)
            if trial is not None:
                state, tours, result = trial
                orders = trial_orders
                moves += 1
                break
        else:
            limited = False  # no candidate helped: the vehicle that ends last keeps its targets
            break
    return Rebalanced(orders, state, tours, result, moves, limited)


def _taken_over(mission: Mission, orders: list[list[int]], move: Move, state: DiskState,
                loiter_radius: float | None) -> DiskState:
    """The disks and loiters of the plan after `move`: a loitered target that changes
    vehicle is loitered on its taker's circle, at the taker's gain, for as long as its
    requirement needs there; a target that becomes the last of a free-end tour gets the
    head-on approach radius (`use_approach_radii`)."""
    state = state.copy()
    for v, order in move.items():
        for j in set(order).difference(orders[v]):
            if state.loiter_sweep[j] > 0:
                size_loiter(mission, state, j, mission.vehicles[v], loiter_radius)
    use_approach_radii(mission, [move.get(v, order) for v, order in enumerate(orders)], state,
                       loiter_radius)
    return state


def _trial(mission: Mission, orders: list[list[int]], state: DiskState, tours: list[Tour],
           touched: set[int], beat: float, pass_radii: np.ndarray, stop: Stop
           ) -> tuple[DiskState, list[Tour], Verification] | None:
    """The plan of `orders` (the `touched` routes re-refined, and repaired up to _REPAIRS
    rounds; once it verifies, its loiters trimmed: a loiter that changed vehicle is sized as
    if its new circle alone collected the requirement), or None unless it verifies with a
    t_f below `beat`. Repairs only shrink disks
    and lengthen loiters, which cannot shorten a refined tour (its turning points get less
    room), so a trial already slower than `beat` is given up at once."""
    for round_ in range(_REPAIRS + 1):
        for v in sorted(touched):
            tours[v] = refined_tour(mission, mission.vehicles[v], orders[v], state)
        result = verify(mission, {t.vehicle_id: t.points for t in tours})
        if result.ok:
            tours, result = trim_loiters(mission, orders, state, tours, result, stop)
        if result.mission_time >= beat * (1 - 1e-9):
            return None
        if result.ok:
            return state, tours, result
        if round_ == _REPAIRS:
            return None
        stop.checkpoint()
        repair(mission, state, result, pass_radii)
        short = set(np.flatnonzero(~result.satisfied).tolist())
        touched = {v for v, order in enumerate(orders) if short.intersection(order)}
    return None


def _applied(orders: list[list[int]], steps: list[Step]) -> Move:
    """The routes `steps` make of the ones they touch, each step taken in turn."""
    move = {v: list(orders[v]) for step in steps for v in step[1:3]}
    for j, source, destination, at in steps:
        move[source].remove(j)
        move[destination].insert(at, j)
    return move


def _candidates(mission: Mission, orders: list[list[int]], state: DiskState,
                result: Verification, slowest: int, chains: bool,
                loiter_radius: float | None = None) -> list[Move]:
    """Moves off `slowest`, estimated over centre distances: its targets by detour, largest
    first, each to the insertion that adds the least time to another vehicle that would still
    end before the current t_f; then, for the targets no vehicle has the time to take, up to
    _CHAINS chains (the taker hands one of its targets on to a third vehicle or to `slowest`;
    the best for each taker and third vehicle) whose estimated ends are all before t_f, the
    earliest latest end first; then the exchanges; last, up to _BEYOND of those targets each
    to the vehicle the estimate puts least past t_f. A loitered target's detour and insertion
    include its loiter, on the circle of the vehicle that flies it. A free end's last target
    saves the way there when it leaves, and a target joining after it adds the way there; a
    last target's disk is the head-on approach radius (`use_approach_radii`), which the
    trial then gives it."""
    fleet = mission.vehicles
    times, t_f = result.path_times, result.mission_time
    route = orders[slowest]
    takers = range(len(fleet))
    rings = {v: _stops(mission, v, orders[v]) for v in takers}
    detours = {v: _detours(mission, v, orders[v], state) for v in takers}
    handing: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}  # v's targets into q

    def inserted(v: int, q: int) -> tuple[np.ndarray, np.ndarray]:
        """`_insertion` of every target of v into q's route (with q's loiter where it is
        loitered), computed once per call."""
        if (v, q) not in handing:
            added, at = _insertion(mission, q, rings[q], orders[v])
            loitered = [i for i, j in enumerate(orders[v]) if state.loiter_sweep[j] > 0]
            for i in loitered:
                added[i] += _loiter_length(mission, q, orders[v][i], loiter_radius)
            handing[v, q] = added, at
        return handing[v, q]

    singles, chained_moves, beyond = [], [], []
    for i in np.argsort(detours[slowest], kind="stable")[::-1]:
        j = route[int(i)]
        left = float(times[slowest]) - detours[slowest][i] / fleet[slowest].speed
        best: tuple[float, int, int] | None = None
        chained: list[tuple[float, list[Step]]] = []  # one per (taker, third vehicle)
        nearest: tuple[float, int, int] | None = None  # the least estimated end, past t_f
        for v in takers:
            if v == slowest:
                continue
            cost, at = inserted(slowest, v)
            ends = float(times[v]) + float(cost[i]) / fleet[v].speed
            if nearest is None or ends < nearest[0]:
                nearest = (ends, v, int(at[i]))
            if ends < t_f:
                if best is None or ends < best[0]:
                    best = (ends, v, int(at[i]))
                continue
            if not chains or not orders[v]:
                continue
            # v has no time for j unless it hands on one of its own targets, k, to q.
            ends_v = ends - detours[v] / fleet[v].speed
            for q in takers:
                if q == v:
                    continue
                cost_q, at_q = inserted(v, q)
                if q == slowest:  # a swap: slowest has lost j
                    ends_q = left + cost_q / fleet[q].speed
                    at_q = at_q - (at_q > i)
                    worst = np.maximum(ends_v, ends_q)
                else:
                    ends_q = times[q] + cost_q / fleet[q].speed
                    worst = np.maximum(np.maximum(ends_v, ends_q), left)
                kk = int(np.argmin(worst))
                if worst[kk] < t_f:
                    chained.append((float(worst[kk]), [(j, slowest, v, int(at[i])),
                                                       (orders[v][kk], v, q, int(at_q[kk]))]))
        if best is not None:
            singles.append([(j, slowest, best[1], best[2])])
            continue
        chained_moves += chained
        if nearest is not None:
            beyond.append((nearest[0], [(j, slowest, nearest[1], nearest[2])]))
    chained_moves.sort(key=lambda chain: chain[0])
    beyond.sort(key=lambda move: move[0])
    return ([_applied(orders, steps) for steps in singles]
            + [_applied(orders, steps) for _, steps in chained_moves[:_CHAINS]]
            + _exchanges(mission, orders, state, result, slowest)
            + [_applied(orders, steps) for _, steps in beyond[:_BEYOND]])


def _exchanges(mission: Mission, orders: list[list[int]], state: DiskState,
               result: Verification, slowest: int) -> list[Move]:
    """Up to _EXCHANGES moves that swap a stretch between `slowest` and another vehicle v:
    tails (2-opt*: each keeps its first targets and finishes the other's route, to its own
    end) or heads (each flies the other's first targets, from its own start, and goes on
    with its own rest). The estimate over centre distances must put both ends before t_f,
    the earliest latest end first. A stretch holding a loitered target stays. Free ends
    trade only with free ends, and each keeps a route after the cut: a free end's last
    target keeps being one (see `_candidates`)."""
    fleet, times, t_f = mission.vehicles, result.path_times, result.mission_time
    free = fleet[slowest].end is None
    mine = _Route(mission, slowest, orders[slowest], state)
    found: list[tuple[float, Move]] = []
    for v, order in enumerate(orders):
        if v == slowest or (fleet[v].end is None) != free:
            continue
        theirs = _Route(mission, v, order, state)
        # (i + 1, k + 1) grids over slowest's cut i and v's cut k: the two new lengths; and
        # the cuts left out: nothing exchanged (and for heads, all for all: the tails' (0, 0)).
        kinds = ((_tails, mine.joined(theirs), theirs.joined(mine).T, mine.tail_movable,
                  theirs.tail_movable, [(-1, -1)]),
                 (_heads, mine.headed(theirs).T, theirs.headed(mine), mine.head_movable,
                  theirs.head_movable, [(0, 0), (-1, -1)]))
        for exchanged, length_mine, length_theirs, movable_mine, movable_theirs, left in kinds:
            worst = np.maximum(
                times[slowest] + (length_mine - mine.length) / fleet[slowest].speed,
                times[v] + (length_theirs - theirs.length) / fleet[v].speed)
            worst[~(movable_mine[:, None] & movable_theirs[None, :])] = np.inf
            for cell in left:
                worst[cell] = np.inf
            if free:
                worst[-1, :] = worst[:, -1] = np.inf
            best = np.argsort(worst, axis=None)[:_EXCHANGES]
            for i, k in zip(*np.unravel_index(best, worst.shape), strict=True):
                if worst[i, k] < t_f:
                    found.append((float(worst[i, k]), exchanged(orders, slowest, i, v, k)))
    found.sort(key=lambda pair: pair[0])
    return [move for _, move in found[:_EXCHANGES]]


def _tails(orders: list[list[int]], a: int, i: int, b: int, k: int) -> Move:
    """a keeps its first i targets and b its first k; each then flies the other's rest."""
    return {a: orders[a][:i] + orders[b][k:], b: orders[b][:k] + orders[a][i:]}


def _heads(orders: list[list[int]], a: int, i: int, b: int, k: int) -> Move:
    """a flies b's first k targets and then its own from the i-th; b a's first i and then
    its own from the k-th."""
    return {a: orders[b][:k] + orders[a][i:], b: orders[a][:i] + orders[b][k:]}


class _Route:
    """One vehicle's route over centres, cut anywhere (i = 0..n targets before the cut):
    lengths from its start to the cut (`head`), from the cut to its end (`rest`), of each
    side among its targets alone (`lead`, `tail`), its stops, and whether the part before
    or after a cut may move (no loitered target in it)."""

    def __init__(self, mission: Mission, v: int, route: list[int], state: DiskState) -> None:
        self.stops = _stops(mission, v, route)  # start, centres, end: n + 2
        legs = np.hypot(*np.diff(self.stops, axis=0).T)  # n + 1
        n = len(route)
        inner = np.concatenate([[0.0], np.cumsum(legs[1:n])])  # c_1 .. c_i+1 (i < n)
        self.head = np.concatenate([[0.0], np.cumsum(legs[:n])])
        self.rest = np.concatenate([np.cumsum(legs[::-1])[::-1][1:], [0.0]])
        self.lead = np.concatenate([[0.0], inner[:n]])  # c_1 .. c_i
        self.tail = np.concatenate([inner[-1] - inner[:n], [0.0]])  # c_i+1 .. c_n
        self.length = float(legs.sum())
        self.free = mission.vehicles[v].end is None
        loitered = state.loiter_sweep[route] > 0 if n else np.zeros(0, dtype=bool)
        self.tail_movable = ~np.concatenate([np.cumsum(loitered[::-1])[::-1] > 0, [False]])
        self.head_movable = ~np.concatenate([[False], np.cumsum(loitered) > 0])

    def joined(self, other: _Route) -> np.ndarray:
        """(n + 1, n' + 1) lengths of this route's head i followed by `other`'s tail from k
        and then this route's end."""
        cut = self.stops[:-1]  # the last stop kept: the start, or centre i
        given = other.stops[1:]  # the first stop taken over (other's end: none)
        total = self.head[:, None] + cdist(cut, given) + other.tail[None, :]
        if self.free:
            return total
        total += np.hypot(*(other.stops[-2] - self.stops[-1]))
        total[:, -1] = self.head + np.hypot(*(cut - self.stops[-1]).T)  # nothing taken over
        return total

    def headed(self, other: _Route) -> np.ndarray:
        """(n' + 1, n + 1) lengths from this route's start through `other`'s first k targets,
        then on with this route from its i-th target to its end (a free end: to its last)."""
        before = other.stops[:-1].copy()  # where the head taken over ends: other's c_k
        before[0] = self.stops[0]  # nothing taken over: this route's own start
        flown = other.lead.copy()
        flown[1:] += np.hypot(*(self.stops[0] - other.stops[1]))
        after = self.stops[1:]  # where this route goes on: c_i+1, or its end
        total = flown[:, None] + cdist(before, after) + self.rest[None, :]
        if self.free:
            total[:, -1] = flown  # nothing left of this route: the head is all
        return total


def _detours(mission: Mission, v: int, route: list[int], state: DiskState) -> np.ndarray:
    """Metres saved by taking each target out of the route (between the centres around it,
    and its loiter's circle; a free end's last, the way there)."""
    stops = _stops(mission, v, route)
    centres = stops[1:-1]
    saved = (np.hypot(*(stops[:-2] - centres).T) + np.hypot(*(centres - stops[2:]).T)
             - np.hypot(*(stops[:-2] - stops[2:]).T))
    if mission.vehicles[v].end is None and route:
        saved[-1] = np.hypot(*(stops[-3] - centres[-1]))
    return saved + state.loiter_sweep[route] * state.loiter_radius[route]


def _loiter_length(mission: Mission, v: int, j: int, loiter_radius: float | None) -> float:
    """Metres of the loiter that vehicle v would fly over target j (on its own circle)."""
    vehicle = mission.vehicles[v]
    circle = loiter_circle(vehicle, mission.targets[j].k, loiter_radius)
    return vehicle.speed * loiter_seconds(mission, vehicle, j, circle)


def _insertion(mission: Mission, v: int, ring: np.ndarray, targets: list[int]
               ) -> tuple[np.ndarray, np.ndarray]:
    """For each target, the least metres it adds to vehicle v's route (stops `ring`) and the
    position in the route where it does (after a free end's last target, or into its empty
    route: the way there)."""
    centres = mission.positions[targets]
    legs = np.hypot(*(ring[1:] - ring[:-1]).T)
    into = np.hypot(*(ring[None, :-1] - centres[:, None]).transpose(2, 0, 1))
    added = into + np.hypot(*(ring[None, 1:] - centres[:, None]).transpose(2, 0, 1)) - legs
    if mission.vehicles[v].end is None:  # after a free end's last: the way there
        added[:, -1] = into[:, -1]
    at = np.argmin(added, axis=1)
    return added[np.arange(len(targets)), at], at


def _stops(mission: Mission, v: int, route: list[int]) -> np.ndarray:
    """The start, the route's centres and the end (a free end repeats the last stop, so
    that its last leg is empty)."""
    vehicle = mission.vehicles[v]
    start = np.asarray(vehicle.start, dtype=float)[None]
    centres = mission.positions[route].reshape(-1, 2)
    last = start if not len(route) else centres[-1:]
    end = last if vehicle.end is None else np.asarray(vehicle.end, dtype=float)[None]
    return np.vstack([start, centres, end])
