"""Autopilot missions: per vehicle a QGroundControl `.plan` and a MAVLink `QGC WPL 110` file.

Both hold the same items, at `altitude` metres above home (MAV_FRAME_GLOBAL_RELATIVE_ALT),
home being the vehicle's start: a MAV_CMD_DO_CHANGE_SPEED to the vehicle's speed (the plan's
times assume it), then the path as MAV_CMD_NAV_WAYPOINTs from the start on, with loiters as
MAV_CMD_NAV_LOITER_TURNS. Take-off and landing are left to the operator.

Rules (the README's "Autopilot missions"):
- Thinning. waypoints.csv samples turns finely (chords within 1e-3 x radius); an autopilot
  needs far fewer points. Each stretch between loiters is thinned by Douglas-Peucker (shapely's
  `simplify`) at max(1 m, 0.05 x turn radius): every kept waypoint is a point of waypoints.csv
  and every dropped one lies within that tolerance of the thinned path. The thinned paths are
  verified together by the integrator; where some target would fall short of its
  requirement, the tolerance is halved until none does (at worst the plan's own points are
  written). A vehicle whose mission needs more than MAX_MISSION_ITEMS items (home included:
  what many ArduPilot boards store) is refused.
- Loiters. A plan keeps only polylines; a loiter is the run of equal steps on a circle that
  starts at a target the tour serves (`geometry.loiter_runs`, as the planner samples it: the
  circle passes over the target). Its whole turns become LOITER_TURNS about the circle's
  centre, with the circle's radius (negative: counter-
  clockwise, MAVLink's sign) and at most MAX_TURNS_PER_ITEM turns an item (ArduPilot keeps
  the count in a byte); the vehicle enters on the circle at a waypoint, flies the turns back
  to it, and the remaining part of a turn stays as waypoints. A loiter of less than one turn
  is waypoints only.
- File names: `<vehicle id>.plan` and `<vehicle id>.waypoints`, the id percent-encoded
  outside letters, digits and `-_.` (and a leading dot), so that every id gets its own file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np

from ..errors import InfeasibleError, InputError
from ..geometry import circle_arc, loiter_runs
from ..mission import Mission, Vehicle
from ..tours import Plan
from ..verification import verify

__all__ = ["DEFAULT_ALTITUDE", "MAX_MISSION_ITEMS", "MAX_TURNS_PER_ITEM", "NOT_GEOLOCATED",
           "Loiter", "Route", "check_altitude", "mission_file_stem", "routes", "qgc_plan",
           "wpl_text", "write_autopilot"]

DEFAULT_ALTITUDE = 50.0  # metres above home
MAX_MISSION_ITEMS = 700  # home included
MAX_TURNS_PER_ITEM = 255
MIN_TOLERANCE = 1.0  # metres: finer than GNSS positioning means nothing to an autopilot
TOLERANCE_PER_RADIUS = 0.05
_HALVINGS = 12  # then the plan's own points are written
NOT_GEOLOCATED = "autopilot files need a geolocated mission: give lat/lon columns or --origin"

# MAVLink numbers (common.xml), written here so that the writer needs no MAVLink library.
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_GENERIC = 0
MAV_TYPE_GENERIC = 0  # the mission does not say what airframe or hull flies it
SPEED_TYPE_GROUND = 1
QGC_ALTITUDE_RELATIVE = 1  # QGroundControl's AltitudeMode for MAV_FRAME_GLOBAL_RELATIVE_ALT


def check_altitude(altitude: float) -> float:
    """The altitude above home in metres, refused unless a finite number > 0."""
    value = float(altitude)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"altitude (--altitude) must be a finite height > 0 m above home, "
                         f"got {altitude}")
    return value


def mission_file_stem(vehicle_id: str) -> str:
    """The vehicle's file name without its suffix: the id, percent-encoded where a character
    could not stand in a file name on every system (distinct ids give distinct names)."""
    stem = quote(vehicle_id, safe="-_.")
    return "%2E" + stem[1:] if stem.startswith(".") else stem


@dataclass(frozen=True)
class Loiter:
    """Whole turns on a circle about `centre` (local metres), entered where the vehicle is."""

    centre: tuple[float, float]
    radius: float
    turns: int
    counter_clockwise: bool


@dataclass(frozen=True)
class Route:
    """One vehicle's autopilot mission in the local frame: waypoints (x, y) and loiters in
    flying order, `flown` the polyline they make (loiters sampled as the planner samples
    circles), `tolerance` the thinning tolerance used (0: the plan's own points)."""

    vehicle_id: str
    items: tuple[tuple[float, float] | Loiter, ...]
    flown: np.ndarray
    tolerance: float


def _thin(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Douglas-Peucker at `tolerance`: a subset of the points, both ends kept."""
    if len(points) < 3 or tolerance <= 0:
        return points
    from shapely import LineString  # shapely only where files are thinned

    kept = np.asarray(LineString(points).simplify(tolerance, preserve_topology=False).coords)
    return kept if len(kept) >= 2 else points[[0, -1]]


def _whole_turns(points: np.ndarray, first: int, final: int, centre: np.ndarray,
                 sweep: float) -> tuple[int, int]:
    """(whole turns in a loiter run, index of the first run vertex past them)."""
    turns = int(abs(sweep) / (2 * math.pi) + 1e-9)
    angles = np.unwrap(np.arctan2(points[first:final + 1, 1] - centre[1],
                                  points[first:final + 1, 0] - centre[0]))
    past = np.abs(angles - angles[0]) > 2 * math.pi * turns * (1 + 1e-12) + 1e-12
    return turns, first + (int(np.argmax(past)) if past.any() else final - first + 1)


def _route(mission: Mission, vehicle: Vehicle, points: np.ndarray, served: tuple[str, ...],
           tolerance: float, loiters: bool) -> Route:
    """The vehicle's items at this thinning tolerance (with or without LOITER_TURNS)."""
    centres = mission.positions[[mission.target_index[t] for t in served]]
    runs = loiter_runs(points, centres) if loiters and len(centres) else []
    items: list[tuple[float, float] | Loiter] = []
    flown: list[np.ndarray] = []
    stretch_start, previous_end = 0, -1
    for first, final, (centre, radius, sweep), _ in runs:
        turns, resume = _whole_turns(points, first, final, centre, sweep)
        if turns == 0 or first <= previous_end:
            continue
        stretch = _thin(points[stretch_start:first + 1], tolerance)
        items.extend(map(tuple, stretch[1:] if items else stretch))
        flown.append(stretch[1:] if flown else stretch)
        angle = math.atan2(points[first, 1] - centre[1], points[first, 0] - centre[0])
        direction = 1.0 if sweep > 0 else -1.0
        flown.append(circle_arc(centre, radius, angle, direction * 2 * math.pi * turns)[1:])
        for done in range(0, turns, MAX_TURNS_PER_ITEM):
            items.append(Loiter((float(centre[0]), float(centre[1])), radius,
                                min(MAX_TURNS_PER_ITEM, turns - done), sweep > 0))
        # After the turns the vehicle is back at the entry: the rest of the run goes on there.
        points = np.vstack([points[:resume - 1], points[first], points[resume:]])
        stretch_start, previous_end = resume - 1, final
    stretch = _thin(points[stretch_start:], tolerance)
    items.extend(map(tuple, stretch[1:] if items else stretch))
    flown.append(stretch[1:] if flown else stretch)
    return Route(vehicle.id, tuple((float(i[0]), float(i[1])) if isinstance(i, tuple) else i
                                   for i in items), np.vstack(flown), tolerance)


def _all_routes(plan: Plan, factor: float, loiters: bool) -> dict[str, Route]:
    paths = plan.paths
    served = {tour.vehicle_id: tour.target_ids for tour in plan.tours}
    return {v.id: _route(plan.mission, v,
                         np.asarray(paths.get(v.id, [v.start]), dtype=float).reshape(-1, 2),
                         served.get(v.id, ()),
                         factor * max(MIN_TOLERANCE, TOLERANCE_PER_RADIUS * v.turn_radius),
                         loiters)
            for v in plan.mission.vehicles}


def _item_count(route: Route) -> int:
    """MAVLink items of the route's file: home, the speed, its waypoints and loiters."""
    return 2 + len(route.items)


def routes(plan: Plan) -> dict[str, Route]:
    """Every vehicle's thinned route, the coarsest (down from the full tolerance by halves)
    whose paths the integrator still finds satisfying every target; at worst (and for a plan
    that does not verify) the plan's own points. Refuses a route of more than
    MAX_MISSION_ITEMS items."""
    attempts = [(0.5 ** n, True) for n in range(_HALVINGS)] + [(0.0, False)]
    for factor, loiters in attempts:
        chosen = _all_routes(plan, factor, loiters)
        if verify(plan.mission, {vid: r.flown for vid, r in chosen.items()}).ok:
            break
    for route in chosen.values():
        if _item_count(route) > MAX_MISSION_ITEMS:
            raise InfeasibleError(
                f"vehicle {route.vehicle_id!r}: its autopilot mission needs "
                f"{_item_count(route)} items (thinned at {route.tolerance:.3g} m), more than "
                f"the {MAX_MISSION_ITEMS} many autopilots store")
    return chosen


def _mission_items(plan: Plan, vehicle: Vehicle, route: Route, altitude: float
                   ) -> list[tuple[int, int, list[float | None]]]:
    """(command, frame, params 1-7) per item after home; lat/lon in degrees, yaw None (NaN:
    the autopilot's own yaw behaviour)."""
    frame = plan.mission.frame
    located = [item if isinstance(item, tuple) else item.centre for item in route.items]
    lonlat = frame.to_lonlat(np.asarray(located, dtype=float))
    result: list[tuple[int, int, list[float | None]]] = [
        (MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION,
         [SPEED_TYPE_GROUND, float(vehicle.speed), -1.0, 0.0, 0.0, 0.0, 0.0])]
    for item, (lon, lat) in zip(route.items, lonlat, strict=True):
        if isinstance(item, Loiter):
            radius = -item.radius if item.counter_clockwise else item.radius
            result.append((MAV_CMD_NAV_LOITER_TURNS, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                           [float(item.turns), 0.0, radius, 0.0, float(lat), float(lon),
                            altitude]))
        else:
            result.append((MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                           [0.0, 0.0, 0.0, None, float(lat), float(lon), altitude]))
    return result


def _home(plan: Plan, vehicle: Vehicle) -> tuple[float, float]:
    """(lat, lon) of the vehicle's start."""
    lon, lat = plan.mission.frame.to_lonlat(np.asarray([vehicle.start]))[0]
    return float(lat), float(lon)


def qgc_plan(plan: Plan, vehicle: Vehicle, route: Route, altitude: float) -> dict:
    """The QGroundControl plan file (fileType "Plan", version 1) of one vehicle: its mission
    (version 2) with SimpleItems, home at its start (AMSL altitude unknown: 0), and the
    required, here empty, geofence and rally points."""
    lat, lon = _home(plan, vehicle)
    items = [{"type": "SimpleItem", "autoContinue": True, "command": command,
              "doJumpId": number, "frame": frame, "params": params,
              **({"AltitudeMode": QGC_ALTITUDE_RELATIVE, "Altitude": altitude,
                  "AMSLAltAboveTerrain": None} if frame == MAV_FRAME_GLOBAL_RELATIVE_ALT else {})}
             for number, (command, frame, params)
             in enumerate(_mission_items(plan, vehicle, route, altitude), start=1)]
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "tourplan",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_GENERIC,
            "vehicleType": MAV_TYPE_GENERIC,
            "cruiseSpeed": float(vehicle.speed),
            "hoverSpeed": float(vehicle.speed),
            "globalPlanAltitudeMode": QGC_ALTITUDE_RELATIVE,
            "plannedHomePosition": [lat, lon, 0.0],
            "items": items,
        },
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def _wpl_number(value: float | None) -> str:
    return "nan" if value is None else repr(float(value))


def wpl_text(plan: Plan, vehicle: Vehicle, route: Route, altitude: float) -> str:
    """The mission as MAVLink waypoint text: `QGC WPL 110`, then tab-separated items
    (index, current, frame, command, param1-4, lat, lon, alt, autocontinue), item 0 home."""
    lat, lon = _home(plan, vehicle)
    rows = [(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, [0.0, 0.0, 0.0, 0.0, lat, lon, 0.0])]
    rows += _mission_items(plan, vehicle, route, altitude)
    lines = ["QGC WPL 110"]
    for index, (command, frame, params) in enumerate(rows):
        fields = [str(index), "1" if index == 0 else "0", str(frame), str(command),
                  *map(_wpl_number, params), "1"]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def write_autopilot(plan: Plan, folder: Path, altitude: float = DEFAULT_ALTITUDE) -> None:
    """`<vehicle>.plan` and `<vehicle>.waypoints` for every vehicle of a geolocated plan."""
    if plan.mission.frame is None:
        raise InputError(NOT_GEOLOCATED)
    altitude = check_altitude(altitude)
    for vehicle_id, route in routes(plan).items():
        vehicle = plan.mission.vehicles[plan.mission.vehicle_index[vehicle_id]]
        stem = mission_file_stem(vehicle_id)
        (folder / f"{stem}.plan").write_text(
            json.dumps(qgc_plan(plan, vehicle, route, altitude), indent=2) + "\n",
            encoding="utf-8")
        (folder / f"{stem}.waypoints").write_text(wpl_text(plan, vehicle, route, altitude),
                                                  encoding="utf-8")
