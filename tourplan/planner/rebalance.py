"""Rebalance: targets moved between vehicles, each move scored on the verified plan.

Routing balances the fleet on close-enough costs, and repair then shrinks and grows disks
without ever moving a target to another vehicle: the vehicle that ends last often carries a
target that another vehicle, passing near it anyway, could take for less. Here the targets of
the vehicle that ends last are tried one by one, the largest detour first, each moved to the
cheapest place in the route of the vehicle that would then end earliest. A trial re-refines
the two tours it touches and verifies the whole plan (information from every vehicle
counts); targets it leaves short are repaired as after routing (their disks shrink, a few
rounds, each re-refining the tours that serve them). A trial is kept only when the plan
verifies and its t_f falls, and then the vehicle that ends last is looked at again. No clock
is read: the trials are a fixed sequence, each a checkpoint of the run's deadline.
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

# Trials per call: each costs two refinements and one verification of the whole plan, and
# as many again for each repair round (at most _REPAIRS) of the targets it leaves short.
TRIALS = 24
_REPAIRS = 3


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
              trials: int = TRIALS) -> Rebalanced:
    """Up to `trials` single-target moves off the vehicle that ends last (see the module
    docstring); loitered targets stay where they are (their circle belongs to the vehicle).
    `pass_radii`: the disks' radii before any repair, as `repair` takes them."""
    orders = [list(order) for order in orders]
    tours = list(tours)
    moves = tried = 0
    limited = True
    while tried < trials:
        slowest = int(np.argmax(result.path_times))
        for j, other, at in _candidates(mission, orders, state, result, slowest):
            if tried >= trials:
                break
            stop.checkpoint()
            tried += 1
            trial_orders = [list(order) for order in orders]
            trial_orders[slowest].remove(j)
            trial_orders[other].insert(at, j)
            trial = _trial(mission, trial_orders, state.copy(), list(tours), {slowest, other},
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
                result: Verification, slowest: int) -> list[tuple[int, int, int]]:
    """(target, vehicle, position) moves off `slowest`: its targets by detour between the
    centres around them, largest first, each to the insertion that adds the least time to
    another vehicle (over centre distances), where that vehicle would still end before the
    current t_f. The last target of a free-end tour neither leaves nor joins one: its disk is
    the head-on approach radius (`use_approach_radii`), which another stop would not have."""
    centres = mission.positions
    fleet = mission.vehicles
    route = orders[slowest]
    stops = _stops(mission, slowest, route)
    detours = [float(np.hypot(*(stops[i] - centres[j])) + np.hypot(*(centres[j] - stops[i + 2]))
                     - np.hypot(*(stops[i] - stops[i + 2])))
               for i, j in enumerate(route)]
    fixed_last = fleet[slowest].end is None
    # The other routes' stops and legs, the same for every target tried; a free end with no
    # target takes none (its first would be its last, see above).
    rings = {v: _stops(mission, v, orders[v]) for v, vehicle in enumerate(fleet)
             if v != slowest and (vehicle.end is not None or orders[v])}
    legs = {v: np.hypot(*(ring[1:] - ring[:-1]).T) for v, ring in rings.items()}
    moves = []
    for i in np.argsort(detours, kind="stable")[::-1]:
        j = route[int(i)]
        if state.loiter_sweep[j] > 0 or (fixed_last and i == len(route) - 1):
            continue
        best: tuple[float, int, int] | None = None
        for v, ring in rings.items():
            vehicle = fleet[v]
            inserted = (np.hypot(*(ring[:-1] - centres[j]).T)
                        + np.hypot(*(ring[1:] - centres[j]).T) - legs[v])
            if vehicle.end is None:
                inserted[-1] = np.inf  # after the last target of a free end (see above)
            at = int(np.argmin(inserted))
            ends = float(result.path_times[v]) + float(inserted[at]) / vehicle.speed
            if ends < result.mission_time and (best is None or ends < best[0]):
                best = (ends, v, at)
        if best is not None:
            moves.append((j, best[1], best[2]))
    return moves


def _stops(mission: Mission, v: int, route: list[int]) -> np.ndarray:
    """The start, the route's centres and the end (a free end repeats the last stop, so
    that its last leg is empty)."""
    vehicle = mission.vehicles[v]
    start = np.asarray(vehicle.start, dtype=float)[None]
    centres = mission.positions[route].reshape(-1, 2)
    last = start if not len(route) else centres[-1:]
    end = last if vehicle.end is None else np.asarray(vehicle.end, dtype=float)[None]
    return np.vstack([start, centres, end])
