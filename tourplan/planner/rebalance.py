"""Rebalance: targets moved between vehicles, each move scored on the verified plan.

Routing balances the fleet on close-enough costs, and repair then shrinks and grows disks
without ever moving a target to another vehicle: the vehicle that ends last often carries a
target that another vehicle, passing near it anyway, could take for less. Here the targets of
the vehicle that ends last are tried one by one, the largest detour first, each moved to the
cheapest place in the route of the vehicle that would then end earliest. Where no vehicle has
the time to take it, the move is tried as a chain: the vehicle that takes it hands one of its
own targets on to a third vehicle or back (a swap), if the estimate says every vehicle then
ends earlier. A trial re-refines the tours it touches and verifies the whole plan
(information from every vehicle counts); targets it leaves short are repaired as after
routing (their disks shrink, a few rounds, each re-refining the tours that serve them). A
trial is kept only when the plan verifies and its t_f falls, and then the vehicle that ends
last is looked at again. No clock is read: the trials are a fixed sequence, each a
checkpoint of the run's deadline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mission import Mission
from ..stop import Stop
from ..tours import Tour
from ..verification import Verification, verify
from .loiters import DiskState
from .repair import repair
from .tours import refined_tour

__all__ = ["Rebalanced", "rebalance"]

# Trials per call: each costs two or three refinements and one verification of the whole
# plan, and as many again for each repair round (at most _REPAIRS) of the targets it leaves
# short.
TRIALS = 24
_REPAIRS = 3
# Chains tried after the single moves, the best estimates first.
_CHAINS = 8

# One step of a move: (target, from vehicle, to vehicle, position in the new route).
Step = tuple[int, int, int, int]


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
              trials: int = TRIALS, *, chains: bool = True) -> Rebalanced:
    """Up to `trials` moves off the vehicle that ends last, single or chained (see the module
    docstring; `chains`: whether chains are tried); loitered targets stay where they are (their
    circle belongs to the vehicle).
    `pass_radii`: the disks' radii before any repair, as `repair` takes them."""
    orders = [list(order) for order in orders]
    tours = list(tours)
    moves = tried = 0
    limited = True
    while tried < trials:
        slowest = int(np.argmax(result.path_times))
        for move in _candidates(mission, orders, state, result, slowest, chains):
            if tried >= trials:
                break
            stop.checkpoint()
            tried += 1
            trial_orders = [list(order) for order in orders]
            for j, source, destination, at in move:
                trial_orders[source].remove(j)
                trial_orders[destination].insert(at, j)
            touched = {step[1] for step in move} | {step[2] for step in move}
            trial = _trial(mission, trial_orders, state.copy(), list(tours), touched,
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


def _trial(mission: Mission, orders: list[list[int]], state: DiskState, tours: list[Tour],
           touched: set[int], beat: float, pass_radii: np.ndarray, stop: Stop
           ) -> tuple[DiskState, list[Tour], Verification] | None:
    """The plan of `orders` (the `touched` routes re-refined, and repaired up to _REPAIRS
    rounds), or None unless it verifies with a t_f below `beat`. Repairs only shrink disks
    and lengthen loiters, which cannot shorten a refined tour (its turning points get less
    room), so a trial already slower than `beat` is given up at once."""
    for round_ in range(_REPAIRS + 1):
        for v in sorted(touched):
            tours[v] = refined_tour(mission, mission.vehicles[v], orders[v], state)
        result = verify(mission, {t.vehicle_id: t.points for t in tours})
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


def _candidates(mission: Mission, orders: list[list[int]], state: DiskState,
                result: Verification, slowest: int, chains: bool) -> list[list[Step]]:
    """Moves off `slowest`, estimated over centre distances: its targets by detour, largest
    first, each to the insertion that adds the least time to another vehicle that would still
    end before the current t_f; then, for the targets no vehicle has the time to take, up to
    _CHAINS chains (the taker hands one of its targets on to a third vehicle or to `slowest`)
    whose estimated ends are all before t_f, the earliest latest end first. The last target
    of a free-end tour neither leaves nor joins one: its disk is the head-on approach radius
    (`use_approach_radii`), which another stop would not have."""
    fleet = mission.vehicles
    times, t_f = result.path_times, result.mission_time
    route = orders[slowest]
    # Vehicles that can take a target (a free end with no target takes none: its first would
    # be its last, see above), with the cost of inserting any target anywhere in their routes.
    takers = [v for v, vehicle in enumerate(fleet) if vehicle.end is not None or orders[v]]
    rings = {v: _stops(mission, v, orders[v]) for v in takers}
    detours = {v: _detours(mission, v, orders[v], state) for v in takers}
    handing: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}  # v's targets into q

    def inserted(v: int, q: int) -> tuple[np.ndarray, np.ndarray]:
        """`_insertion` of every target of v into q's route, computed once per call."""
        if (v, q) not in handing:
            handing[v, q] = _insertion(mission, q, rings[q], orders[v])
        return handing[v, q]

    singles, chained_moves = [], []
    for i in np.argsort(detours[slowest], kind="stable")[::-1]:
        if not np.isfinite(detours[slowest][i]):
            continue  # loitered, or a free end's last
        j = route[int(i)]
        left = float(times[slowest]) - detours[slowest][i] / fleet[slowest].speed
        best: tuple[float, int, int] | None = None
        chained: tuple[float, list[Step]] | None = None
        for v in takers:
            if v == slowest:
                continue
            cost, at = inserted(slowest, v)
            ends = float(times[v]) + float(cost[i]) / fleet[v].speed
            if ends < t_f:
                if best is None or ends < best[0]:
                    best = (ends, v, int(at[i]))
                continue
            if not chains or not orders[v]:
                continue
            # v has no time for j unless it hands on one of its own targets, k, to q.
            ends_v = np.where(np.isfinite(detours[v]), ends - detours[v] / fleet[v].speed,
                              np.inf)  # inf where k cannot leave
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
                if worst[kk] < t_f and (chained is None or worst[kk] < chained[0]):
                    chained = (float(worst[kk]), [(j, slowest, v, int(at[i])),
                                                  (orders[v][kk], v, q, int(at_q[kk]))])
        if best is not None:
            singles.append([(j, slowest, best[1], best[2])])
        elif chained is not None:
            chained_moves.append(chained)
    chained_moves.sort(key=lambda chain: chain[0])
    return singles + [steps for _, steps in chained_moves[:_CHAINS]]


def _detours(mission: Mission, v: int, route: list[int], state: DiskState) -> np.ndarray:
    """Metres saved by taking each target out of the route (between the centres around it);
    inf where it cannot leave (loitered, or the last target of a free end)."""
    stops = _stops(mission, v, route)
    centres = stops[1:-1]
    saved = (np.hypot(*(stops[:-2] - centres).T) + np.hypot(*(centres - stops[2:]).T)
             - np.hypot(*(stops[:-2] - stops[2:]).T))
    fixed = state.loiter_sweep[route] > 0
    if mission.vehicles[v].end is None and route:
        fixed[-1] = True
    return np.where(fixed, np.inf, saved)


def _insertion(mission: Mission, v: int, ring: np.ndarray, targets: list[int]
               ) -> tuple[np.ndarray, np.ndarray]:
    """For each target, the least metres it adds to vehicle v's route (stops `ring`) and the
    position in the route where it does (never after a free end's last target)."""
    centres = mission.positions[targets]
    legs = np.hypot(*(ring[1:] - ring[:-1]).T)
    added = (np.hypot(*(ring[None, :-1] - centres[:, None]).transpose(2, 0, 1))
             + np.hypot(*(ring[None, 1:] - centres[:, None]).transpose(2, 0, 1)) - legs)
    if mission.vehicles[v].end is None:
        added[:, -1] = np.inf  # after the last target of a free end (see `_candidates`)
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
