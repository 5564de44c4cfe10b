"""Output files (the spec's waypoints.csv, plan.json, plan.geojson, plan.png), written into a
staging folder that replaces the destination as a whole (`folders.atomic_directory`), so a
failed or interrupted run leaves no partial output behind."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.polyline import segment_lengths
from ..tours import Plan
from .autopilot import DEFAULT_ALTITUDE, NOT_GEOLOCATED, check_altitude, write_autopilot
from .folders import atomic_directory

__all__ = ["atomic_directory", "waypoints_csv", "waypoint_rows", "plan_json", "plan_geojson",
           "geojson_features", "write_plan", "FORMATS", "DEFAULT_FORMATS", "default_formats"]


def waypoint_rows(plan: Plan) -> Iterator[list]:
    """The rows of waypoints.csv, header first, one at a time (large plans stream):
    vehicle,seq,x,y,t: each vehicle's polyline from its start at t = 0; t grows by segment
    length / speed. A geolocated mission adds lat,lon beside x,y (x, y stay the planning
    frame's metres). Numbers are written in full (repr) so that verify re-reads them
    exactly."""
    frame = plan.mission.frame
    yield ["vehicle", "seq", "x", "y"] + (["lat", "lon"] if frame else []) + ["t"]
    speeds = {v.id: v.speed for v in plan.mission.vehicles}
    for tour in plan.tours:
        steps = segment_lengths(tour.points)
        times = np.concatenate([[0.0], np.cumsum(steps)]) / speeds[tour.vehicle_id]
        lonlat = frame.to_lonlat(tour.points) if frame else [()] * len(tour.points)
        for seq, ((x, y), degrees, t) in enumerate(zip(tour.points, lonlat, times,
                                                       strict=True)):
            yield [tour.vehicle_id, seq, repr(float(x)), repr(float(y)),
                   *(repr(float(v)) for v in degrees[::-1]), repr(float(t))]


def waypoints_csv(plan: Plan) -> str:
    """waypoints.csv as one string (see `waypoint_rows`)."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(waypoint_rows(plan))
    return buffer.getvalue()


def _json_number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def plan_json(plan: Plan) -> dict:
    """The spec's plan.json object."""
    result = plan.verification
    lengths = dict(zip(result.vehicle_ids, result.path_lengths, strict=True))
    times = dict(zip(result.vehicle_ids, result.path_times, strict=True))
    tours = {t.vehicle_id: t for t in plan.tours}
    clusters = plan.clusters or tuple(-1 for _ in plan.mission.targets)
    return {
        "mission_time": result.mission_time,
        "lower_bound": plan.lower_bound,
        "gap_bound": plan.gap_bound,
        "sensor": plan.mission.sensor.value,
        "vehicles": [
            {"id": v.id, "path_length": float(lengths[v.id]), "path_time": float(times[v.id]),
             "targets": list(tours[v.id].target_ids) if v.id in tours else []}
            for v in plan.mission.vehicles
        ],
        "targets": [
            {"id": tid, "required": float(req), "collected": _json_number(col),
             "satisfied": bool(sat), "cluster": int(cluster)}
            for tid, req, col, sat, cluster in zip(result.target_ids, result.required,
                                                   result.collected, result.satisfied, clusters,
                                                   strict=True)
        ],
        "end_errors": list(result.end_errors),
        "far_bound": result.largest_far_bound,
        "solver": plan.solver.to_dict() if plan.solver is not None else {},
        "bound": plan.bound.to_dict() if plan.bound is not None else None,
        "frame": plan.mission.frame.to_dict() if plan.mission.frame is not None else None,
    }


# Decimal places of GeoJSON degrees: 1e-7 degrees is about 1 cm.
GEOJSON_DECIMALS = 7
# How a GeoJSON in local metres declares them (a foreign member, RFC 7946 section 6.1).
LOCAL_FRAME = "local metres (x east, y north), not geolocated: not WGS84 despite RFC 7946"


def plan_geojson(plan: Plan) -> dict:
    """Paths as LineStrings (a Point for a vehicle that does not move), targets as Points,
    visibility disks as Polygons with counter-clockwise rings, with ids. RFC 7946 (WGS84
    lon, lat to 1e-7 degrees) for a geolocated mission; otherwise the same features in local
    metres, declared so in the "tourplan:frame" member."""
    return {"type": "FeatureCollection", "features": list(geojson_features(plan)),
            "tourplan:frame": _geojson_frame(plan)}


def _geojson_frame(plan: Plan) -> dict | str:
    frame = plan.mission.frame
    return frame.to_dict() if frame is not None else LOCAL_FRAME


def geojson_features(plan: Plan) -> Iterator[dict]:
    """The features of plan.geojson, one at a time (large plans stream)."""
    from ..geometry import disk_polygons  # shapely stays in the geometry module

    frame = plan.mission.frame

    def coordinates(xy: np.ndarray) -> list[list[float]]:
        if frame is None:
            return np.asarray(xy, dtype=float).reshape(-1, 2).tolist()
        return np.round(frame.to_lonlat(xy), GEOJSON_DECIMALS).tolist()

    for tour in plan.tours:
        moves = bool(segment_lengths(tour.points).sum() > 0)
        geometry = ({"type": "LineString", "coordinates": coordinates(tour.points)} if moves
                    else {"type": "Point", "coordinates": coordinates(tour.points[0])[0]})
        yield {"type": "Feature", "properties": {"kind": "path", "vehicle": tour.vehicle_id},
               "geometry": geometry}
    clusters = plan.clusters or tuple(-1 for _ in plan.mission.targets)
    for target, cluster in zip(plan.mission.targets, clusters, strict=True):
        yield {"type": "Feature",
               "properties": {"kind": "target", "id": target.id, "k": target.k,
                              "required": target.info, "cluster": int(cluster)},
               "geometry": {"type": "Point",
                            "coordinates": coordinates([target.x, target.y])[0]}}
    if plan.disk_radii is not None:
        for target, ring in zip(plan.mission.targets,
                                disk_polygons(plan.mission.positions, plan.disk_radii),
                                strict=True):
            if ring is not None:
                # counter-clockwise in metres, and so in lon, lat: the frame keeps orientation
                yield {"type": "Feature",
                       "properties": {"kind": "visibility_disk", "id": target.id},
                       "geometry": {"type": "Polygon", "coordinates": [coordinates(ring)]}}


def _write_waypoints(plan: Plan, folder: Path) -> None:
    with open(folder / "waypoints.csv", "w", encoding="utf-8", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(waypoint_rows(plan))


def _write_json(plan: Plan, folder: Path) -> None:
    (folder / "plan.json").write_text(json.dumps(plan_json(plan), indent=2) + "\n",
                                      encoding="utf-8")


def _write_geojson(plan: Plan, folder: Path) -> None:
    """json.dumps(plan_geojson(plan)), written feature by feature."""
    with open(folder / "plan.geojson", "w", encoding="utf-8") as handle:
        handle.write('{"type": "FeatureCollection", "features": [')
        for number, feature in enumerate(geojson_features(plan)):
            handle.write((", " if number else "") + json.dumps(feature))
        handle.write('], "tourplan:frame": ' + json.dumps(_geojson_frame(plan)) + "}\n")


def _write_report(plan: Plan, folder: Path) -> None:
    from .report import report_html  # plotly only when a report is asked for

    (folder / "plan.html").write_text(report_html(plan), encoding="utf-8")


def _write_picture(plan: Plan, folder: Path) -> None:
    from ..plotting import save_plan_picture  # matplotlib only when a picture is made

    save_plan_picture(plan, folder / "plan.png")


# Every output format by name: a writer puts its file(s) into the staging folder.
FORMATS: dict[str, Callable[[Plan, Path], None]] = {
    "csv": _write_waypoints,
    "json": _write_json,
    "geojson": _write_geojson,
    "png": _write_picture,
    "html": _write_report,
    "autopilot": write_autopilot,  # <vehicle>.plan and <vehicle>.waypoints
}
DEFAULT_FORMATS = ("csv", "json", "geojson", "png")


def default_formats(plan: Plan) -> tuple[str, ...]:
    """DEFAULT_FORMATS, with the autopilot missions when the mission is geolocated."""
    return DEFAULT_FORMATS + (("autopilot",) if plan.mission.frame is not None else ())


def write_plan(plan: Plan, out_dir: str | Path, *, formats: Iterable[str] | None = None,
               picture: bool = True, altitude: float = DEFAULT_ALTITUDE,
               extra: dict[str, Callable[[Path], None]] | None = None) -> Path:
    """Write a plan's files into out_dir, atomically: one file set per name in `formats`
    (keys of `FORMATS`; default `default_formats(plan)`); `picture=False` drops plan.png.
    `altitude` is the autopilot missions' height above home, metres. `extra` maps file names
    to writers for further files (e.g. a comparison picture)."""
    chosen = list(dict.fromkeys(default_formats(plan) if formats is None else formats))
    unknown = [name for name in chosen if name not in FORMATS]
    if unknown:
        raise ValueError(f"unknown output format(s) {unknown}; known: {sorted(FORMATS)}")
    if not picture:
        chosen = [name for name in chosen if name != "png"]
    if "autopilot" in chosen and plan.mission.frame is None:
        raise InputError(NOT_GEOLOCATED)
    settings = {"autopilot": {"altitude": check_altitude(altitude)}}
    with atomic_directory(out_dir) as staging:
        for name in chosen:
            FORMATS[name](plan, staging, **settings.get(name, {}))
        for name, writer in (extra or {}).items():
            writer(staging / name)
    return Path(out_dir)
