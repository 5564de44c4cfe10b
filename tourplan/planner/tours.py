"""From visiting orders to flown tours: turning points in the disks, loiters, Dubins curves,
and the order of turn-radius routes chosen by the length they really fly."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import shapely

from ..geometry import path_length, shortest_through_disks, tour_path
from ..mission import Mission, Vehicle
from ..sensing import approach_radius
from ..stop import Stop
from ..tours import Tour
from ..verification import Verification, verify
from .loiters import DiskState, loiter_circle, start_loiter

__all__ = ["refined_tour", "refine_and_verify", "use_approach_radii", "order_for_turning",
           "tours_from_paths"]

# Routes of turn-radius vehicles up to this many targets get 2-opt on the lengths they fly
# (each move costs one refinement, an SOCP); longer ones only have their reverse tried.
TURN_AWARE_MAX = 12


def use_approach_radii(mission: Mission, orders: list[list[int]], state: DiskState,
                       loiter_radius: float | None) -> None:
    """The last target of a free-end tour is flown at head-on and the tour stops at its disk,
    so that disk is the approach radius (where a head-on approach has collected enough)."""
    for vehicle, order in zip(mission.vehicles, orders, strict=True):
        if vehicle.end is None and order and state.loiter_sweep[order[-1]] == 0:
            j = order[-1]
            target = mission.targets[j]
            state.radii[j] = min(state.radii[j],
                                 approach_radius(mission.sensor, target.k,
                                                 target.info / vehicle.gain))
            if state.radii[j] <= 0:
                state.loiter_gain[j] = vehicle.gain
                state.loiter_radius[j] = loiter_circle(vehicle, target.k, loiter_radius)
                start_loiter(mission, state, j)


def refined_tour(mission: Mission, vehicle: Vehicle, order: list[int], state: DiskState) -> Tour:
    """The vehicle's tour through its targets in this order: turning points inside the disks,
    loiters, and Dubins curves for a turn radius."""
    if not order:
        return Tour(vehicle.id, [vehicle.start] + ([vehicle.end] if vehicle.end else []), ())
    index = np.asarray(order)
    centres = mission.positions[index]
    turning = shortest_through_disks(np.asarray(vehicle.start), centres, state.radii[index],
                                     None if vehicle.end is None else np.asarray(vehicle.end))
    loiters = [_loiter_through(centres[i], turning[i - 1] if i else np.asarray(vehicle.start),
                               float(state.loiter_radius[j]), float(state.loiter_sweep[j]))
               if state.loiter_sweep[j] > 0 else None for i, j in enumerate(order)]
    points = tour_path(np.asarray(vehicle.start), turning, loiters,
                       turn_radius=vehicle.turn_radius, start_heading=vehicle.heading,
                       end=None if vehicle.end is None else np.asarray(vehicle.end))
    return Tour(vehicle.id, points, tuple(mission.targets[j].id for j in order))


def _loiter_through(target: np.ndarray, before: np.ndarray, radius: float, sweep: float
                    ) -> tuple[np.ndarray, float, float]:
    """The loiter circle through a target, entered there along the way the vehicle arrives
    (from `before`) and flown counter-clockwise: its centre is one radius to the left."""
    arrival = target - before
    heading = math.atan2(arrival[1], arrival[0]) if np.hypot(*arrival) > 0 else 0.0
    centre = target + radius * np.array([-math.sin(heading), math.cos(heading)])
    return centre, radius, sweep


def refine_and_verify(mission: Mission, orders: list[list[int]], state: DiskState
                      ) -> tuple[list[Tour], Verification]:
    """Every vehicle's refined tour, and what the integrator says they collect together."""
    tours = [refined_tour(mission, vehicle, order, state)
             for vehicle, order in zip(mission.vehicles, orders, strict=True)]
    return tours, verify(mission, {t.vehicle_id: t.points for t in tours})


def order_for_turning(mission: Mission, orders: list[list[int]], state: DiskState,
                      stop: Stop) -> None:
    """Re-order the routes of turn-radius vehicles by the length they really fly.

    Routing sees straight-line costs, to which a route and its reverse are nearly alike; with
    a turn radius they are not (a sharp turn at a small disk costs a loop of that radius: on
    four poorly visible targets around the start with a 5 m radius, 42.4 s against 29.3 s).
    So the reversed route is tried, and on routes of up to TURN_AWARE_MAX targets every
    segment reversal (2-opt on Dubins lengths, the best move each round), while one shortens
    the refined tour (each round a checkpoint of the run's deadline)."""
    for v, vehicle in enumerate(mission.vehicles):
        order = orders[v]
        if vehicle.turn_radius <= 0 or len(order) < 2:
            continue

        def length(candidate: list[int], vehicle: Vehicle = vehicle) -> float:
            return path_length(refined_tour(mission, vehicle, candidate, state).points)

        best = length(order)
        size = len(order)
        spans = ([(i, j) for i in range(size - 1) for j in range(i + 1, size)]
                 if size <= TURN_AWARE_MAX else [(0, size - 1)])
        while True:
            stop.checkpoint()
            moves = [order[:i] + order[i:j + 1][::-1] + order[j + 1:] for i, j in spans]
            lengths = [length(candidate) for candidate in moves]
            shortest = int(np.argmin(lengths))
            if lengths[shortest] >= best * (1 - 1e-9):
                break
            order, best = moves[shortest], lengths[shortest]
        orders[v] = order


def tours_from_paths(mission: Mission, paths: Mapping[str, np.ndarray]) -> tuple[Tour, ...]:
    """Tours, in the fleet's order, for paths by vehicle id that came from elsewhere (a warm
    start): each serves the targets it passes closest to, in the order it passes them (the
    planner's own tours list the targets they turn or loiter for; these paths carry no such
    record). A vehicle without a path stays at its start."""
    moving = [(v.id, np.asarray(paths.get(v.id, [v.start]), dtype=float).reshape(-1, 2))
              for v in mission.vehicles]
    lines = [(vid, shapely.LineString(points)) for vid, points in moving
             if len(points) > 1 and path_length(points) > 0]
    served: dict[str, list[str]] = {vid: [] for vid, _ in moving}
    if lines:
        targets = shapely.points(mission.positions)
        nearest = shapely.STRtree([line for _, line in lines]).query_nearest(
            targets, all_matches=False)[1]
        along = shapely.line_locate_point([lines[i][1] for i in nearest], targets)
        for t in np.lexsort((along, nearest)):
            served[lines[nearest[t]][0]].append(mission.targets[t].id)
    return tuple(Tour(vid, points, tuple(served[vid])) for vid, points in moving)
