"""Geographic missions in the library: the frame against pyproj.Geod, lat/lon and --crs/--origin
input placed in one frame, located errors, and the outputs in both frames."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
import shapely
from pyproj import Geod, Transformer

from tourplan import Mission, Target, Vehicle
from tourplan.errors import InputError
from tourplan.geography import MAX_FRAME_RADIUS, GeoFrame
from tourplan.io import parse_mission, parse_targets, parse_waypoints, read_mission
from tourplan.io.writers import (
    GEOJSON_DECIMALS,
    LOCAL_FRAME,
    plan_geojson,
    plan_json,
    waypoints_csv,
)
from tourplan.tours import Plan, Tour
from tourplan.verification import verify

GEOD = Geod(ellps="WGS84")
# A small mission off Zeebrugge: two targets and a vehicle, in degrees.
TARGETS = "id,lat,lon,k,info\na,51.40,3.06,20,1\nb,51.41,3.08,30,2\n"
VEHICLES = ("id,lat,lon,speed,bandwidth,end_lat,end_lon\n"
            "v,51.39,3.05,2,1,51.39,3.05\nw,51.395,3.07,1,1,,\n")


def _geodesic(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.asarray(GEOD.inv(a[:, 0], a[:, 1], b[:, 0], b[:, 1])[2])


def _pairs(frame: GeoFrame, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar and geodesic lengths of every pair of the points."""
    i, j = np.triu_indices(len(xy), 1)
    lonlat = frame.to_lonlat(xy)
    return np.hypot(*(xy[i] - xy[j]).T), _geodesic(lonlat[i], lonlat[j])


@pytest.mark.parametrize("lat", [0.0, 51.4, -70.0])
def test_frame_distances_are_within_0_1_percent_of_the_geodesic_over_50_km(lat):
    """Points over a 50 km mission: every distance in the frame within 0.1 % of pyproj.Geod
    (measured: 3.6e-4 % at most, the r^2 / 6R^2 of an azimuthal-equidistant frame)."""
    rng = np.random.default_rng(1)
    corner = np.array([3.0, lat])
    # a 50 km square of lon, lat from its south-west corner
    east = 50e3 / (111_320 * np.cos(np.radians(lat + 0.45)))
    lonlat = corner + rng.uniform(0, 1, (60, 2)) * [east, 50e3 / 110_574]
    frame = GeoFrame.centred_on(lonlat)
    planar, geodesic = _pairs(frame, frame.from_lonlat(lonlat))
    assert geodesic.max() > 45e3  # the mission really spans about 50 km
    assert np.max(np.abs(planar / geodesic - 1)) < 1e-3


def test_the_frame_rule_keeps_distances_within_0_07_percent():
    """Points anywhere within MAX_FRAME_RADIUS of the origin (the width rule): every
    distance within 0.07 % of the geodesic, short steps along the rim included."""
    rng = np.random.default_rng(2)
    frame = GeoFrame(60.0, -20.0)
    angle = rng.uniform(0, 2 * np.pi, 400)
    radius = MAX_FRAME_RADIUS * np.sqrt(rng.uniform(0, 1, 400))
    radius[:50] = MAX_FRAME_RADIUS
    xy = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    planar, geodesic = _pairs(frame, xy)
    step = xy[:50] + 100 * np.column_stack([-np.sin(angle[:50]), np.cos(angle[:50])])
    rim = np.hypot(*(step - xy[:50]).T) / _geodesic(frame.to_lonlat(xy[:50]),
                                                    frame.to_lonlat(step))
    worst = max(np.max(np.abs(planar / geodesic - 1)), np.max(np.abs(rim - 1)))
    assert 5e-4 < worst < 7e-4  # the rim costs 0.066 %: the rule is not loose either


def test_frames_round_trip_and_centre_across_the_antimeridian():
    """to_lonlat and from_lonlat invert each other; the centre of points either side of
    +-180 degrees lies between them (a mean of degrees would put it near Greenwich)."""
    frame = GeoFrame.centred_on(np.array([[179.99, -16.0], [-179.99, -16.02]]))
    assert abs(abs(frame.lon) - 180) < 1e-3 and frame.lat == pytest.approx(-16.01, abs=1e-3)
    xy = np.array([[0.0, 0.0], [1234.5, -678.9], [-3e5, 2e5]])
    assert np.allclose(frame.from_lonlat(frame.to_lonlat(xy)), xy, atol=1e-6)
    mission = parse_mission("id,lat,lon,k,info\na,-16.0,179.99,5,1\n",
                            "id,lat,lon,speed,bandwidth\nv,-16.02,-179.99,1,1\n")
    assert np.hypot(*mission.positions[0] - mission.vehicles[0].start) == pytest.approx(
        _geodesic(np.array([[179.99, -16.0]]), np.array([[-179.99, -16.02]]))[0], rel=1e-6)


def test_a_geographic_mission_is_planned_in_metres_of_its_frame():
    """lat, lon (and end_lat, end_lon) land in a frame centred on all the points; lengths in
    it are geodesic lengths."""
    mission = parse_mission(TARGETS, VEHICLES)
    frame = mission.frame
    everything = np.array([[3.06, 51.40], [3.08, 51.41], [3.05, 51.39], [3.07, 51.395],
                           [3.05, 51.39]])
    assert frame == GeoFrame.centred_on(everything)
    v = mission.vehicles[0]
    assert v.end == pytest.approx(v.start, abs=1e-9)
    assert np.allclose(frame.to_lonlat(mission.positions), everything[:2], atol=1e-12)
    planar = np.hypot(*(mission.positions[1] - np.array(v.start)))
    assert planar == pytest.approx(_geodesic(everything[1:2], everything[2:3])[0], rel=1e-5)


def test_the_shipped_geographic_mission_is_the_metric_one_on_the_earth(data_dir, repo_dir):
    """data/auv_mines_geo gives the same distances as data/auv_mines (to 1 cm and 1e-5),
    and the same requirements, speeds and end constraint."""
    metric = read_mission(repo_dir / "data/auv_mines/targets.csv",
                          repo_dir / "data/auv_mines/vehicles.csv")
    geographic = read_mission(repo_dir / "data/auv_mines_geo/targets.csv",
                              repo_dir / "data/auv_mines_geo/vehicles.csv")
    assert geographic.frame is not None and metric.frame is None
    assert geographic.name == "auv_mines_geo"

    def points(mission: Mission) -> np.ndarray:
        return np.vstack([mission.positions, [v.start for v in mission.vehicles]])

    i, j = np.triu_indices(len(points(metric)), 1)
    for_metric = np.hypot(*(points(metric)[i] - points(metric)[j]).T)
    for_geo = np.hypot(*(points(geographic)[i] - points(geographic)[j]).T)
    assert np.allclose(for_geo, for_metric, rtol=1e-5, atol=0.01)
    assert np.array_equal(geographic.required, metric.required)
    assert [v.speed for v in geographic.vehicles] == [v.speed for v in metric.vehicles]
    assert geographic.vehicles[1].end == pytest.approx(geographic.vehicles[1].start, abs=1e-6)


def test_an_origin_places_metric_x_y_as_they_are():
    """origin=(lat, lon): x, y unchanged, the frame's origin there."""
    text = "id,x,y,k,info\na,100,-50,3,1\n"
    vehicles = "id,x,y,speed,bandwidth\nv,0,0,1,1\n"
    mission = parse_mission(text, vehicles, origin=(-33.9, 18.4))
    assert mission.frame == GeoFrame(-33.9, 18.4)
    assert mission.positions.tolist() == [[100.0, -50.0]]
    lon, lat = mission.frame.to_lonlat(mission.positions)[0]
    assert _geodesic(np.array([[18.4, -33.9]]), np.array([[lon, lat]]))[0] == pytest.approx(
        np.hypot(100, 50), rel=1e-9)


def test_x_y_in_a_projected_crs_read_like_their_lat_lon():
    """--crs EPSG:32631 (UTM 31N): the same mission as the lat, lon it stands for."""
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32631", always_xy=True)
    rows = list(csv.reader(io.StringIO(TARGETS)))[1:]
    utm_targets = "id,x,y,k,info\n" + "".join(
        "{},{!r},{!r},{},{}\n".format(r[0], *to_utm.transform(float(r[2]), float(r[1])), *r[3:])
        for r in rows)
    ex, ey = to_utm.transform(3.05, 51.39)
    wx, wy = to_utm.transform(3.07, 51.395)
    utm_vehicles = (f"id,x,y,speed,bandwidth,end_x,end_y\nv,{ex!r},{ey!r},2,1,{ex!r},{ey!r}\n"
                    f"w,{wx!r},{wy!r},1,1,,\n")
    from_utm = parse_mission(utm_targets, utm_vehicles, crs="EPSG:32631")
    from_degrees = parse_mission(TARGETS, VEHICLES)
    assert from_utm.frame.lat == pytest.approx(from_degrees.frame.lat, abs=1e-9)
    assert from_utm.frame.lon == pytest.approx(from_degrees.frame.lon, abs=1e-9)
    assert np.allclose(from_utm.positions, from_degrees.positions, atol=1e-3)
    assert from_utm.vehicles[0].end == pytest.approx(from_degrees.vehicles[0].end, abs=1e-3)


def _bad(targets: str = TARGETS, vehicles: str = VEHICLES, **options) -> InputError:
    with pytest.raises(InputError) as caught:
        parse_mission(targets, vehicles, targets_file="t.csv", vehicles_file="v.csv",
                      **options)
    assert "\n" not in str(caught.value)
    return caught.value


FAR = f"{51.40 + 600e3 / 111_200:.4f}"  # about 600 km north of the rest


@pytest.mark.parametrize(("targets", "vehicles", "where", "message"), [
    (TARGETS.replace("51.41", "91.5"), VEHICLES, ("t.csv", 3, "lat"), "within +-90 degrees"),
    (TARGETS.replace("3.08", "-181"), VEHICLES, ("t.csv", 3, "lon"), "within +-180 degrees"),
    ("id,x,y,lat,lon,k,info\na,1,2,51,3,20,1\n", VEHICLES, ("t.csv", 1, "lat"), "mixes x, y"),
    (TARGETS, "id,x,y,speed,bandwidth\nv,0,0,1,1\n", ("v.csv", 1, "x"), "one frame"),
    ("id,x,y,k,info\na,1,2,20,1\n", VEHICLES, ("v.csv", 1, "lat"), "one frame"),
    (TARGETS, VEHICLES.replace("id,lat,lon,speed,bandwidth,end_lat,end_lon",
                               "id,lat,lon,speed,bandwidth,end_x,end_y"),
     ("v.csv", 1, "end_x"), "mixes x, y"),
    ("id,lat,k,info\na,51,20,1\n", VEHICLES, ("t.csv", 1, "lon"), "missing required column"),
    ("id,k,info\na,20,1\n", VEHICLES, ("t.csv", 1, "x"), "missing the position columns"),
    (TARGETS, VEHICLES.replace("51.39,3.05\n", "51.39,\n"), ("v.csv", 2, "end_lon"),
     "give both end_lat and end_lon"),
    (TARGETS.replace("51.41", FAR), VEHICLES, ("t.csv", 3, "lat"), "km from the mission's "
     "centre"),
    ("id,lat,lon,k,info,true_x,true_y\na,51,3,20,1,1,2\n", VEHICLES, ("t.csv", 1, "true_x"),
     "mixes x, y"),
])
def test_bad_geographic_input_is_located(targets, vehicles, where, message):
    """Impossible degrees, mixed frames (in a file or between the two), half a point and a
    mission wider than its frame serves: one line naming file, line and column."""
    error = _bad(targets, vehicles)
    assert (error.file, error.line, error.column) == where
    assert message in error.problem


def test_bad_frame_options_are_refused():
    """An unknown or geographic CRS, --crs or --origin on a lat, lon mission, both options,
    an impossible origin, x, y a CRS cannot place: each an InputError saying which."""
    metric, vehicles = "id,x,y,k,info\na,1,2,20,1\n", "id,x,y,speed,bandwidth\nv,0,0,1,1\n"
    assert "not a coordinate reference system" in str(_bad(metric, vehicles, crs="EPSG:99999"))
    assert "not a projected CRS" in str(_bad(metric, vehicles, crs="EPSG:4326"))
    assert _bad(crs="EPSG:32631").column == "lat"
    assert "gives lat, lon already" in _bad(origin=(51.0, 3.0)).problem
    assert "not both" in str(_bad(metric, vehicles, origin=(51.0, 3.0), crs="EPSG:32631"))
    assert "within +-90" in str(_bad(metric, vehicles, origin=(95.0, 3.0)))
    outside = _bad("id,x,y,k,info\na,1e11,1e11,20,1\n", vehicles, crs="EPSG:32631")
    assert (outside.file, outside.line, outside.column) == ("t.csv", 2, "x")
    far = _bad("id,x,y,k,info\na,500e3,0,20,1\n", vehicles, origin=(51.0, 3.0))
    assert (far.line, far.column) == (2, "x") and "500 km" in far.problem


def test_a_geographic_file_alone_is_not_read_as_metres():
    """parse_targets (one file, no frame) refuses lat, lon instead of misreading them."""
    with pytest.raises(InputError, match="read together") as caught:
        parse_targets(TARGETS, "t.csv")
    assert (caught.value.line, caught.value.column) == (1, "lat")


@pytest.fixture(scope="module")
def geographic_plan() -> Plan:
    """A verified plan of the small geographic mission by hand: v goes out and back, w idles."""
    mission = parse_mission(TARGETS, VEHICLES)
    v = np.array(mission.vehicles[0].start)
    a, b = mission.positions
    tours = (Tour("v", [v, a, b, v], ("a", "b")), Tour("w", [mission.vehicles[1].start]))
    result = verify(mission, {t.vehicle_id: t.points for t in tours})
    assert result.ok
    return Plan(mission, tours, result, clusters=(0, 1), disk_radii=np.array([15.0, 20.0]))


def test_waypoints_carry_lat_lon_beside_x_y(geographic_plan):
    """waypoints.csv: vehicle,seq,x,y,lat,lon,t with lat, lon the frame's image of x, y."""
    text = waypoints_csv(geographic_plan)
    rows = list(csv.DictReader(io.StringIO(text)))
    assert text.splitlines()[0] == "vehicle,seq,x,y,lat,lon,t"
    frame = geographic_plan.mission.frame
    xy = np.array([[float(r["x"]), float(r["y"])] for r in rows])
    lonlat = np.array([[float(r["lon"]), float(r["lat"])] for r in rows])
    assert np.allclose(frame.to_lonlat(xy), lonlat, rtol=0, atol=1e-12)
    assert lonlat[0] == pytest.approx([3.05, 51.39], abs=1e-12)


def test_waypoints_may_give_lat_lon_instead_of_or_beside_x_y(geographic_plan):
    """lat, lon alone give the paths back to a micrometre; with x, y, x, y are used and
    lat, lon must agree with them; lat, lon for a mission with no place is an error."""
    mission = geographic_plan.mission
    text = waypoints_csv(geographic_plan)
    rows = list(csv.reader(io.StringIO(text)))
    degrees_only = "\n".join(",".join(r[:2] + r[4:]) for r in rows) + "\n"
    both = parse_waypoints(text, mission)
    from_degrees = parse_waypoints(degrees_only, mission)
    for tour in geographic_plan.tours:
        assert np.array_equal(both[tour.vehicle_id], tour.points)
        assert np.allclose(from_degrees[tour.vehicle_id], tour.points, rtol=0, atol=1e-6)
    edited = text.splitlines()
    edited[2] = edited[2].replace(rows[2][4], f"{float(rows[2][4]) + 1e-4!r}")
    with pytest.raises(InputError, match="lie 11.1 m from x, y") as caught:
        parse_waypoints("\n".join(edited) + "\n", mission, "w.csv")
    assert (caught.value.line, caught.value.column) == (3, "lat")
    with pytest.raises(InputError, match="not geolocated") as caught:
        parse_waypoints(degrees_only, mission.replace(frame=None), "w.csv")
    assert (caught.value.line, caught.value.column) == (1, "lat")


def _rings_and_points(document: dict):
    for feature in document["features"]:
        geometry = feature["geometry"]
        if geometry["type"] == "Polygon":
            yield from geometry["coordinates"][0]
        elif geometry["type"] == "LineString":
            yield from geometry["coordinates"]
        else:
            yield geometry["coordinates"]


def test_geojson_is_rfc_7946_for_a_geolocated_mission(geographic_plan):
    """WGS84 lon, lat to 1e-7 degrees, counter-clockwise closed rings, the idle vehicle a
    Point, the frame declared; plan.json records the frame's origin."""
    document = json.loads(json.dumps(plan_geojson(geographic_plan)))
    coordinates = np.array(list(_rings_and_points(document)))
    assert np.all(np.abs(coordinates[:, 0] - 3.06) < 0.05)  # lon first, near the mission
    assert np.all(np.abs(coordinates[:, 1] - 51.40) < 0.05)
    assert np.allclose(coordinates, np.round(coordinates, GEOJSON_DECIMALS), rtol=0,
                       atol=1e-12)
    geometries = {(f["properties"]["kind"], f["properties"].get("vehicle")): f["geometry"]
                  for f in document["features"]}
    assert geometries[("path", "w")] == {"type": "Point", "coordinates": [3.07, 51.395]}
    assert geometries[("path", "v")]["type"] == "LineString"
    disks = [f["geometry"] for f in document["features"]
             if f["properties"]["kind"] == "visibility_disk"]
    assert len(disks) == 2
    for disk in disks:
        ring = disk["coordinates"][0]
        assert ring[0] == ring[-1] and shapely.LinearRing(ring).is_ccw
    assert all(shapely.geometry.shape(f["geometry"]).is_valid for f in document["features"])
    assert "crs" not in document  # RFC 7946 dropped it: WGS84 is implied
    assert document["tourplan:frame"]["lat"] == geographic_plan.mission.frame.lat
    assert plan_json(geographic_plan)["frame"]["lon"] == geographic_plan.mission.frame.lon


def test_geojson_in_local_metres_declares_its_frame():
    """A mission with no place: metres as they are, declared in tourplan:frame, rings
    counter-clockwise, an idle vehicle a Point; plan.json's frame is null."""
    mission = Mission((Target("a", 30.0, 5.0, k=3.0, info=1.0),),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0),
                       Vehicle("w", -5.0, 7.0, speed=1.0, bandwidth=1.0)))
    tours = (Tour("v", [[0, 0], [30, 4]], ("a",)), Tour("w", [[-5, 7]]))
    plan = Plan(mission, tours, verify(mission, {t.vehicle_id: t.points for t in tours}),
                clusters=(0,), disk_radii=np.array([2.0]))
    document = plan_geojson(plan)
    assert document["tourplan:frame"] == LOCAL_FRAME
    kinds = {f["properties"]["kind"]: f["geometry"] for f in document["features"]
             if f["properties"].get("vehicle") != "v"}
    assert kinds["path"] == {"type": "Point", "coordinates": [-5.0, 7.0]}
    assert kinds["target"]["coordinates"] == [30.0, 5.0]
    ring = kinds["visibility_disk"]["coordinates"][0]
    assert shapely.LinearRing(ring).is_ccw
    assert np.allclose(np.hypot(*(np.array(ring) - [30, 5]).T), 2.0)
    assert plan_json(plan)["frame"] is None
