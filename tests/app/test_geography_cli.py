"""Geographic missions through the command line: plan -> verify round trips in degrees,
--origin and --crs, and bad input (exit 2, one located line, nothing written)."""

from __future__ import annotations

import csv
import io
import json

import pytest
from pyproj import Transformer

from tourplan.app.cli import main

PLAN = ["--time-limit", "5", "--iterations", "20", "--no-picture", "-q"]


def _verify_json(targets, waypoints, vehicles, capsys, *options) -> tuple[int, dict]:
    code = main(["verify", str(targets), str(waypoints), "--vehicles", str(vehicles), "--json",
                 *options])
    return code, json.loads(capsys.readouterr().out)


def test_plan_then_verify_a_geographic_mission_in_degrees(repo_dir, tmp_path, capsys):
    """data/auv_mines_geo plans; verify reproduces the verdict and t_f from the written
    waypoints, and from their lat, lon alone (x, y dropped)."""
    folder = repo_dir / "data" / "auv_mines_geo"
    targets, vehicles, out = folder / "targets.csv", folder / "vehicles.csv", tmp_path / "out"
    assert main(["plan", str(targets), "--vehicles", str(vehicles), "--out", str(out),
                 *PLAN]) == 0
    planned = json.loads((out / "plan.json").read_text())
    assert planned["frame"]["lat"] == pytest.approx(51.40, abs=0.01)
    code, verdict = _verify_json(targets, out / "waypoints.csv", vehicles, capsys)
    assert code == 0 and verdict["mission_time"] == planned["mission_time"]
    rows = list(csv.DictReader(io.StringIO((out / "waypoints.csv").read_text())))
    degrees = tmp_path / "degrees.csv"
    degrees.write_text("vehicle,seq,lat,lon\n" + "".join(
        f"{r['vehicle']},{r['seq']},{r['lat']},{r['lon']}\n" for r in rows))
    code, from_degrees = _verify_json(targets, degrees, vehicles, capsys)
    assert code == 0
    assert from_degrees["mission_time"] == pytest.approx(planned["mission_time"], rel=1e-9)
    for ours, theirs in zip(verdict["targets"], from_degrees["targets"], strict=True):
        assert theirs["collected"] == pytest.approx(ours["collected"], rel=1e-6)
    # vehicles that stay at their starts collect (almost) nothing: exit 4 from degrees too
    first = [r for r in rows if r["seq"] == "0"]
    degrees.write_text("vehicle,seq,lat,lon\n" + "".join(
        f"{r['vehicle']},0,{r['lat']},{r['lon']}\n" for r in first))
    code, _ = _verify_json(targets, degrees, vehicles, capsys)
    assert code == 4


def test_origin_and_crs_place_a_metric_mission(tmp_path, capsys):
    """--origin writes lat, lon beside x, y from that origin; --crs EPSG:32631 reads UTM."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,300,50,30,1\nb,600,-100,20,0.5\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1\n")
    out = tmp_path / "out"
    assert main(["plan", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(out), "--origin=-33.9,18.4", *PLAN]) == 0
    first = next(csv.DictReader(io.StringIO((out / "waypoints.csv").read_text())))
    assert (float(first["x"]), float(first["y"])) == (0.0, 0.0)
    assert (float(first["lat"]), float(first["lon"])) == pytest.approx((-33.9, 18.4))
    geojson = json.loads((out / "plan.geojson").read_text())
    assert geojson["tourplan:frame"]["lat"] == -33.9
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32631", always_xy=True)
    (tmp_path / "ut.csv").write_text("id,x,y,k,info\n" + "".join(
        "{},{!r},{!r},30,1\n".format(name, *to_utm.transform(lon, lat))
        for name, lat, lon in [("a", 51.40, 3.06), ("b", 51.41, 3.07)]))
    (tmp_path / "uv.csv").write_text("id,x,y,speed,bandwidth\nv,{!r},{!r},2,1\n".format(
        *to_utm.transform(3.05, 51.395)))
    utm = ["--vehicles", str(tmp_path / "uv.csv"), "--crs", "EPSG:32631"]
    assert main(["plan", str(tmp_path / "ut.csv"), *utm, "--out", str(out), *PLAN]) == 0
    first = next(csv.DictReader(io.StringIO((out / "waypoints.csv").read_text())))
    assert (float(first["lat"]), float(first["lon"])) == pytest.approx((51.395, 3.05))
    code, _ = _verify_json(tmp_path / "ut.csv", out / "waypoints.csv", tmp_path / "uv.csv",
                           capsys, "--crs", "EPSG:32631")
    assert code == 0


GEO_TARGETS = "id,lat,lon,k,info\na,51.40,3.06,20,1\n"
GEO_VEHICLES = "id,lat,lon,speed,bandwidth\nv,51.39,3.05,2,1\n"


@pytest.mark.parametrize(("targets", "vehicles", "options", "expected"), [
    (GEO_TARGETS.replace("51.40", "95"), GEO_VEHICLES, [], "t.csv, line 2, column 'lat'"),
    (GEO_TARGETS.replace("3.06", "190"), GEO_VEHICLES, [], "t.csv, line 2, column 'lon'"),
    (GEO_TARGETS, "id,x,y,speed,bandwidth\nv,0,0,2,1\n", [], "v.csv, line 1, column 'x'"),
    (GEO_TARGETS + "far,60.0,3.06,20,1\n", GEO_VEHICLES, [], "t.csv, line 3, column 'lat'"),
    (GEO_TARGETS, GEO_VEHICLES, ["--crs", "EPSG:32631"], "t.csv, line 1, column 'lat'"),
    (GEO_TARGETS, GEO_VEHICLES, ["--origin", "51,3"], "gives lat, lon already"),
    ("id,x,y,k,info\na,1,2,20,1\n", "id,x,y,speed,bandwidth\nv,0,0,2,1\n",
     ["--crs", "EPSG:99999"], "not a coordinate reference system"),
    ("id,x,y,k,info\na,1,2,20,1\n", "id,x,y,speed,bandwidth\nv,0,0,2,1\n",
     ["--crs", "EPSG:4326"], "not a projected CRS"),
    ("id,x,y,k,info\na,1,2,20,1\n", "id,x,y,speed,bandwidth\nv,0,0,2,1\n",
     ["--origin", "91,3"], "latitude must be within"),
    ("id,x,y,k,info\na,1,2,20,1\n", "id,x,y,speed,bandwidth\nv,0,0,2,1\n",
     ["--origin", "north"], "must be LAT,LON"),
    ("id,x,y,k,info\na,1,2,20,1\n", "id,x,y,speed,bandwidth\nv,0,0,2,1\n",
     ["--origin", "51,3", "--crs", "EPSG:32631"], "not allowed with argument"),
])
def test_bad_geographic_input_exits_2_with_one_line(tmp_path, capsys, targets, vehicles,
                                                    options, expected):
    """Impossible degrees, mixed frames, a mission too wide, a bad --crs or --origin: exit 2,
    one line naming where, no traceback, nothing written."""
    (tmp_path / "t.csv").write_text(targets)
    (tmp_path / "v.csv").write_text(vehicles)
    try:
        code = main(["plan", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                     "--out", str(tmp_path / "out"), *PLAN, *options])
    except SystemExit as exit_:  # argparse refuses a malformed option itself
        code = exit_.code
    error = capsys.readouterr().err
    assert code == 2 and expected in error
    assert error.count("\n") == 1 and "Traceback" not in error
    assert not (tmp_path / "out").exists()


def test_verify_refuses_degrees_for_a_mission_with_no_place(tmp_path, capsys):
    """Waypoints in lat, lon against a mission in plain metres: exit 2, located."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,1,2,20,1\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1\n")
    (tmp_path / "w.csv").write_text("vehicle,seq,lat,lon\nv,0,51,3\n")
    code = main(["verify", str(tmp_path / "t.csv"), str(tmp_path / "w.csv"), "--vehicles",
                 str(tmp_path / "v.csv")])
    assert code == 2 and "w.csv, line 1, column 'lat'" in capsys.readouterr().err
