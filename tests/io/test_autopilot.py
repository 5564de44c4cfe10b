"""Autopilot missions: QGroundControl .plan and QGC WPL 110 files, read back with pymavlink and
checked against waypoints.csv, the documented .plan structure and the thinning promise."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from pymavlink import mavutil, mavwp
from scipy.spatial import cKDTree

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.app.cli import main
from tourplan.errors import InfeasibleError, InputError
from tourplan.geography import GeoFrame
from tourplan.geometry import circle_arc, loiter_runs
from tourplan.io import write_plan
from tourplan.io.autopilot import (
    MAX_MISSION_ITEMS,
    NOT_GEOLOCATED,
    mission_file_stem,
    routes,
)
from tourplan.planner import plan
from tourplan.sensing import pass_through_capacity
from tourplan.tours import Tour, make_plan
from tourplan.verification import verify

FRAME = GeoFrame(47.3977, 8.5456)
CM = 0.01
MAV = mavutil.mavlink

# The .plan structure as QGroundControl's "Plan File Format" documentation gives it: the
# top-level keys, the mission object's required values, SimpleItem fields, and the geofence
# and rally-point objects.
_NUMBER = {"type": "number"}
SIMPLE_ITEM = {
    "type": "object",
    "required": ["type", "autoContinue", "command", "doJumpId", "frame", "params"],
    "properties": {
        "type": {"const": "SimpleItem"},
        "autoContinue": {"type": "boolean"},
        "command": {"type": "integer", "minimum": 0},
        "doJumpId": {"type": "integer", "minimum": 1},
        "frame": {"type": "integer", "minimum": 0},
        "params": {"type": "array", "minItems": 7, "maxItems": 7,
                   "items": {"type": ["number", "null"]}},
        "AltitudeMode": {"type": "integer"},
        "Altitude": _NUMBER,
        "AMSLAltAboveTerrain": {"type": ["number", "null"]},
    },
}
PLAN_SCHEMA = {
    "type": "object",
    "required": ["fileType", "version", "groundStation", "mission", "geoFence", "rallyPoints"],
    "properties": {
        "fileType": {"const": "Plan"},
        "version": {"const": 1},
        "groundStation": {"type": "string"},
        "mission": {
            "type": "object",
            "required": ["version", "firmwareType", "globalPlanAltitudeMode", "vehicleType",
                         "cruiseSpeed", "hoverSpeed", "items", "plannedHomePosition"],
            "properties": {
                "version": {"const": 2},
                "firmwareType": {"type": "integer", "minimum": 0},
                "globalPlanAltitudeMode": {"type": "integer"},
                "vehicleType": {"type": "integer", "minimum": 0},
                "cruiseSpeed": _NUMBER,
                "hoverSpeed": _NUMBER,
                "items": {"type": "array", "minItems": 1, "items": SIMPLE_ITEM},
                "plannedHomePosition": {"type": "array", "minItems": 3, "maxItems": 3,
                                        "items": _NUMBER},
            },
        },
        "geoFence": {"type": "object", "required": ["version", "circles", "polygons"],
                     "properties": {"version": {"const": 2},
                                    "circles": {"type": "array"},
                                    "polygons": {"type": "array"}}},
        "rallyPoints": {"type": "object", "required": ["version", "points"],
                        "properties": {"version": {"type": "integer"},
                                       "points": {"type": "array"}}},
    },
}


@pytest.fixture(scope="module")
def turning_plan():
    """A turn-radius plane serving three targets, and a far, slow vehicle that stays idle."""
    mission = Mission((Target("a", 300.0, 50.0, k=30.0, info=1.0),
                       Target("b", 600.0, -100.0, k=20.0, info=0.5),
                       Target("c", 200.0, -300.0, k=20.0, info=0.5)),
                      (Vehicle("plane/1", 0.0, 0.0, speed=15.0, bandwidth=1.0,
                               turn_radius=60.0),
                       Vehicle("idle", 5000.0, 5000.0, speed=0.1, bandwidth=0.001)),
                      frame=FRAME)
    return plan(mission, iterations=20)


def _loiter_mission(vehicle: Vehicle) -> Mission:
    """Shannon targets beyond what one pass collects: the planner loiters over them."""
    info = 3.0 * float(pass_through_capacity(3.0))
    return Mission((Target("t0", 60.0, 40.0, k=3.0, info=info),
                    Target("t1", 140.0, 80.0, k=3.0, info=info)),
                   (vehicle,), Sensor.SHANNON, frame=FRAME)


@pytest.fixture(scope="module", params=["free turns", "turn radius"])
def loiter_plan(request):
    vehicle = (Vehicle("drone", 0.0, 0.0, 10.0, 1.0) if request.param == "free turns"
               else Vehicle("boat", 0.0, 0.0, 5.0, 1.0, turn_radius=4.0))
    return plan(_loiter_mission(vehicle), iterations=20)


def _csv_paths(folder: Path) -> dict[str, np.ndarray]:
    paths: dict[str, list[tuple[float, float]]] = {}
    with open(folder / "waypoints.csv", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            paths.setdefault(row["vehicle"], []).append((float(row["x"]), float(row["y"])))
    return {vid: np.array(points) for vid, points in paths.items()}


def _loaded(path: Path) -> list:
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    return [loader.wp(i) for i in range(loader.count())]


def _local(items) -> np.ndarray:
    """The items' lat/lon in the mission's local metres."""
    return FRAME.from_lonlat(np.array([[item.y, item.x] for item in items]))


def _flown(items) -> np.ndarray:
    """The path the mission file describes: straight between waypoints, loiters as circles
    from where the vehicle enters them."""
    pieces, here = [], None
    for item in items:
        (x, y), = _local([item])
        if item.command == MAV.MAV_CMD_NAV_WAYPOINT:
            here = np.array([x, y])
            pieces.append(here[None])
        elif item.command == MAV.MAV_CMD_NAV_LOITER_TURNS:
            start = math.atan2(here[1] - y, here[0] - x)
            sweep = 2 * math.pi * item.param1 * (-1 if item.param3 < 0 else 1)
            pieces.append(circle_arc(np.array([x, y]), abs(item.param3), start, sweep)[1:])
    return np.vstack(pieces)


def _farthest(points: np.ndarray, path: np.ndarray, spacing: float) -> float:
    """How far the farthest point lies from the polyline: an upper bound at most spacing / 2
    too high (the polyline is densified to that spacing for a k-d tree)."""
    steps = np.hypot(*np.diff(path, axis=0).T)
    dense = [path[:1]]
    for start, end, length in zip(path[:-1], path[1:], steps, strict=True):
        fractions = np.linspace(0.0, 1.0, max(2, int(np.ceil(length / spacing)) + 1))[1:]
        dense.append(start + fractions[:, None] * (end - start))
    distances, _ = cKDTree(np.vstack(dense)).query(points)
    return float(distances.max())


def _written(plan_, tmp_path: Path, **options) -> Path:
    out = tmp_path / "out"
    write_plan(plan_, out, picture=False, **options)
    return out


def test_geolocated_plans_get_two_files_per_vehicle_by_default(turning_plan, tmp_path):
    """Both files for every vehicle, named by its id (escaped); a mission that is not
    geolocated gets none."""
    out = _written(turning_plan, tmp_path)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["waypoints.csv", "plan.json", "plan.geojson", "idle.plan", "idle.waypoints",
         "plane%2F1.plan", "plane%2F1.waypoints"])
    local = dataclasses.replace(turning_plan,
                                mission=turning_plan.mission.replace(frame=None))
    write_plan(local, tmp_path / "local", picture=False)
    assert sorted(p.name for p in (tmp_path / "local").iterdir()) == [
        "plan.geojson", "plan.json", "waypoints.csv"]


def test_plan_files_follow_the_documented_structure(turning_plan, loiter_plan, tmp_path):
    """Each .plan validates against the schema written from QGroundControl's documentation;
    home is the vehicle's start, the speed the vehicle's, items numbered from 1 and in the
    relative-altitude frame at the altitude asked for."""
    for result in (turning_plan, loiter_plan):
        out = _written(result, tmp_path / result.mission.vehicles[0].id, altitude=35.0)
        for vehicle in result.mission.vehicles:
            document = json.loads((out / f"{mission_file_stem(vehicle.id)}.plan").read_text())
            jsonschema.validate(document, PLAN_SCHEMA)
            mission = document["mission"]
            home = FRAME.from_lonlat(np.array([mission["plannedHomePosition"][1::-1]]))[0]
            assert np.hypot(*(home - vehicle.start)) < CM
            assert mission["cruiseSpeed"] == vehicle.speed
            items = mission["items"]
            assert [item["doJumpId"] for item in items] == list(range(1, len(items) + 1))
            assert items[0]["command"] == MAV.MAV_CMD_DO_CHANGE_SPEED
            assert items[0]["params"][1] == vehicle.speed
            for item in items[1:]:
                assert item["command"] in (MAV.MAV_CMD_NAV_WAYPOINT,
                                           MAV.MAV_CMD_NAV_LOITER_TURNS)
                assert item["frame"] == MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT
                assert item["params"][6] == 35.0


def test_waypoint_files_read_back_with_pymavlink_match_waypoints_csv(turning_plan,
                                                                     loiter_plan, tmp_path):
    """pymavlink's loader reads every file: home at the start, then items equal to the .plan's;
    each waypoint is a waypoints.csv point of that vehicle (to 1 cm), in path order."""
    for result in (turning_plan, loiter_plan):
        out = _written(result, tmp_path / result.mission.vehicles[0].id)
        csv_paths = _csv_paths(out)
        for vehicle in result.mission.vehicles:
            stem = mission_file_stem(vehicle.id)
            items = _loaded(out / f"{stem}.waypoints")
            assert items[0].seq == 0 and items[0].frame == MAV.MAV_FRAME_GLOBAL
            assert np.hypot(*(_local(items[:1])[0] - vehicle.start)) < CM
            plan_items = json.loads((out / f"{stem}.plan").read_text())["mission"]["items"]
            assert len(plan_items) == len(items) - 1
            for mav, item in zip(items[1:], plan_items, strict=True):
                assert (mav.command, mav.frame) == (item["command"], item["frame"])
                assert np.allclose([mav.param1, mav.param2, mav.param3, mav.x, mav.y, mav.z],
                                   [item["params"][i] for i in (0, 1, 2, 4, 5, 6)],
                                   rtol=0, atol=1e-9)
            waypoints = [i for i in items[1:] if i.command == MAV.MAV_CMD_NAV_WAYPOINT]
            points = csv_paths[vehicle.id]
            gaps = np.hypot(*(_local(waypoints)[:, None, :] - points[None, :, :]).T).T
            assert (gaps.min(axis=1) < CM).all()
            assert (np.diff(gaps.argmin(axis=1)) >= 0).all()
            assert gaps[0, 0] < CM and gaps[-1, -1] < CM  # from the start to the end


def test_thinning_keeps_every_dropped_point_within_the_tolerance(turning_plan, loiter_plan,
                                                                 tmp_path):
    """Every waypoints.csv point lies within max(1 m, 0.05 x turn radius) of the path the file
    describes; the turns are thinned (under half as many items as points); the files' paths
    still satisfy every target."""
    for result in (turning_plan, loiter_plan):
        out = _written(result, tmp_path / result.mission.vehicles[0].id)
        csv_paths = _csv_paths(out)
        flown = {}
        for vehicle in result.mission.vehicles:
            items = _loaded(out / f"{mission_file_stem(vehicle.id)}.waypoints")[1:]
            flown[vehicle.id] = _flown(items)
            points = csv_paths[vehicle.id]
            if len(points) < 3:
                continue
            tolerance = max(1.0, 0.05 * vehicle.turn_radius)
            assert _farthest(points, flown[vehicle.id], spacing=CM) <= tolerance + CM
            assert len(items) < len(points) / 2
        assert verify(result.mission, flown).ok


def test_loiters_are_loiter_turns_over_their_target(loiter_plan, tmp_path):
    """A loiter becomes LOITER_TURNS about the centre of the planner's circle, which passes
    over the target, counter-clockwise (negative radius), with the whole turns the plan flies
    there."""
    out = _written(loiter_plan, tmp_path)
    vehicle = loiter_plan.mission.vehicles[0]
    items = _loaded(out / f"{mission_file_stem(vehicle.id)}.waypoints")
    loiters = [i for i in items if i.command == MAV.MAV_CMD_NAV_LOITER_TURNS]
    assert loiters
    points = _csv_paths(out)[vehicle.id]
    targets = {t.id: t for t in loiter_plan.mission.targets}
    for loiter in loiters:
        centre = _local([loiter])[0]
        assert loiter.param3 < 0 and loiter.param1 == int(loiter.param1) >= 1
        radius = -loiter.param3
        target = min(targets.values(), key=lambda t: abs(np.hypot(t.x - centre[0],
                                                                  t.y - centre[1]) - radius))
        assert abs(np.hypot(target.x - centre[0], target.y - centre[1]) - radius) < CM
        if vehicle.turn_radius > 0:
            assert radius == pytest.approx(vehicle.turn_radius)
        on_circle = np.abs(np.hypot(*(points - centre).T) - radius) < 1e-6 * radius
        angles = np.unwrap(np.arctan2(*(points[on_circle] - centre).T[::-1]))
        assert loiter.param1 <= (angles.max() - angles.min()) / (2 * math.pi)
        runs = loiter_runs(points, np.array([[target.x, target.y]]))  # Dubins arcs there too
        sweep = max(abs(run[2][2]) for run in runs)  # the planner's loiter
        assert loiter.param1 == math.floor(sweep / (2 * math.pi))


def test_a_long_loiter_is_split_into_items_of_at_most_255_turns(tmp_path):
    """300.5 laps (as the planner samples them) are LOITER_TURNS of 255 and 45 turns, then
    the last half lap as waypoints on the circle."""
    vehicle = Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0)
    mission = Mission((Target("t", 20.0, 0.0, k=1.0, info=0.1),), (vehicle,), frame=FRAME)
    laps = circle_arc(np.array([20.0, 2.0]), 2.0, -math.pi / 2, 2 * math.pi * 300.5)
    result = make_plan(mission, [Tour("v", np.vstack([[0.0, 0.0], laps]), ("t",))])
    items = _loaded(_written(result, tmp_path) / "v.waypoints")
    loiters = [i for i in items if i.command == MAV.MAV_CMD_NAV_LOITER_TURNS]
    assert [i.param1 for i in loiters] == [255.0, 45.0]
    assert [i.param3 for i in loiters] == pytest.approx([-2.0, -2.0], rel=1e-9)
    assert items[-1].command == MAV.MAV_CMD_NAV_WAYPOINT
    assert np.hypot(*(_local(items[-1:])[0] - laps[-1])) < CM


def test_an_idle_vehicle_holds_at_its_start(turning_plan, tmp_path):
    out = _written(turning_plan, tmp_path)
    items = _loaded(out / "idle.waypoints")
    assert [i.command for i in items] == [MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_DO_CHANGE_SPEED,
                                          MAV.MAV_CMD_NAV_WAYPOINT]
    assert np.hypot(*(_local(items[2:])[0] - (5000.0, 5000.0))) < CM


def test_file_names_are_distinct_and_stay_in_the_folder():
    ids = ["a b", "a%20b", "../up", ".hidden", "x/y", "ok-1_2.3", "é"]
    stems = [mission_file_stem(i) for i in ids]
    assert len(set(stems)) == len(ids)
    assert all("/" not in s and not s.startswith(".") for s in stems)
    assert mission_file_stem("ok-1_2.3") == "ok-1_2.3"


@pytest.mark.parametrize("altitude", [0.0, -5.0, math.nan, math.inf])
def test_a_bad_altitude_is_refused_before_anything_is_written(turning_plan, tmp_path, altitude):
    with pytest.raises(InputError, match="altitude"):
        write_plan(turning_plan, tmp_path / "out", altitude=altitude)
    assert not (tmp_path / "out").exists()


def test_autopilot_files_need_a_geolocated_mission(turning_plan, tmp_path):
    local = dataclasses.replace(turning_plan, mission=turning_plan.mission.replace(frame=None))
    with pytest.raises(InputError, match="geolocated"):
        write_plan(local, tmp_path / "out", formats=["csv", "autopilot"])
    assert not (tmp_path / "out").exists()


def test_a_mission_too_long_for_an_autopilot_is_refused(tmp_path):
    """A zigzag with nothing to thin needs more items than MAX_MISSION_ITEMS: refused, nothing
    written."""
    vehicle = Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0)
    mission = Mission((Target("t", 0.0, 0.0, k=1.0, info=0.1),), (vehicle,), frame=FRAME)
    steps = np.arange(MAX_MISSION_ITEMS + 1, dtype=float)
    zigzag = np.c_[10.0 * steps, 20.0 * (steps % 2)]
    result = make_plan(mission, [Tour("v", zigzag, ("t",))])
    with pytest.raises(InfeasibleError, match="items"):
        routes(result)
    with pytest.raises(InfeasibleError):
        write_plan(result, tmp_path / "out", picture=False)
    assert not (tmp_path / "out").exists()


# --- the command line ---

def _mission_files(tmp_path: Path) -> tuple[str, str]:
    (tmp_path / "targets.csv").write_text("id,x,y,k,info\na,300,50,30,1\n")
    (tmp_path / "vehicles.csv").write_text("id,x,y,speed,bandwidth,turn_radius\nv,0,0,15,1,60\n")
    return str(tmp_path / "targets.csv"), str(tmp_path / "vehicles.csv")


def _exit_code(argv: list[str]) -> int:
    """main's exit code, also where argparse exits by itself."""
    try:
        return main(argv)
    except SystemExit as stop:
        return int(stop.code)


@pytest.mark.parametrize("altitude", ["0", "-3", "nan", "inf", "high"])
def test_cli_refuses_a_bad_altitude_before_planning(tmp_path, capsys, monkeypatch, altitude):
    monkeypatch.setattr("tourplan.planner.plan", lambda *a, **k: pytest.fail("planned"))
    targets, vehicles = _mission_files(tmp_path)
    code = _exit_code(["plan", targets, "--vehicles", vehicles, "--out", str(tmp_path / "out"),
                       f"--altitude={altitude}"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "altitude" in err
    assert not (tmp_path / "out").exists()


def test_cli_altitude_on_a_local_mission_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("tourplan.planner.plan", lambda *a, **k: pytest.fail("planned"))
    targets, vehicles = _mission_files(tmp_path)
    code = main(["plan", targets, "--vehicles", vehicles, "--out", str(tmp_path / "out"),
                 "--altitude", "30"])
    assert code == 2 and capsys.readouterr().err.strip() == f"tourplan: error: {NOT_GEOLOCATED}"
    assert not (tmp_path / "out").exists()


def test_cli_writes_the_missions_at_the_altitude_asked(tmp_path):
    """A metric mission placed on the Earth with --origin gets its autopilot files at
    --altitude."""
    targets, vehicles = _mission_files(tmp_path)
    out = tmp_path / "out"
    assert main(["plan", targets, "--vehicles", vehicles, "--out", str(out), "--iterations",
                 "5", "--no-picture", "-q", "--altitude", "42.5", "--origin", "54.5,10.2"]) == 0
    items = _loaded(out / "v.waypoints")
    assert {i.z for i in items[1:] if i.command == MAV.MAV_CMD_NAV_WAYPOINT} == {42.5}
