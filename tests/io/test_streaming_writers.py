"""The streaming writers (issue 18) write the same bytes as the whole-string forms."""

from __future__ import annotations

import json

import numpy as np

from tourplan import Mission, Target, Vehicle, verify
from tourplan.io import plan_geojson, waypoints_csv, write_plan
from tourplan.tours import Plan, Tour


def _plan() -> Plan:
    """Three vehicles (one that stays home), 40 targets, disks for the GeoJSON polygons."""
    rng = np.random.default_rng(3)
    targets = tuple(Target(f"t{j}", *rng.uniform(0.0, 200.0, 2), k=2.0, info=0.5)
                    for j in range(40))
    vehicles = (Vehicle("a", 0.0, 0.0, speed=2.0, bandwidth=1.0),
                Vehicle("b", 100.0, 0.0, speed=1.5, bandwidth=1.0),
                Vehicle("c", 50.0, 0.0, speed=1.0, bandwidth=1.0))
    mission = Mission(targets, vehicles)
    tours = (Tour("a", np.vstack([[0.0, 0.0], rng.uniform(0.0, 200.0, (25, 2))])),
             Tour("b", np.vstack([[100.0, 0.0], rng.uniform(0.0, 200.0, (9, 2))])),
             Tour("c", np.array([[50.0, 0.0]])))
    paths = {t.vehicle_id: t.points for t in tours}
    return Plan(mission, tours, verify(mission, paths), disk_radii=np.full(40, 3.0))


def test_streamed_files_equal_the_whole_string_forms(tmp_path):
    """waypoints.csv and plan.geojson, written row by row and feature by feature, are the
    bytes waypoints_csv and json.dumps(plan_geojson) give, and plan.json gets far_bound."""
    plan = _plan()
    out = write_plan(plan, tmp_path / "out", formats=["csv", "geojson", "json"])
    assert (out / "waypoints.csv").read_bytes() == waypoints_csv(plan).encode()
    assert (out / "plan.geojson").read_text() == json.dumps(plan_geojson(plan)) + "\n"
    kinds = {f["properties"]["kind"] for f in json.loads((out / "plan.geojson").read_text())
             ["features"]}
    assert kinds == {"path", "target", "visibility_disk"}
    assert json.loads((out / "plan.json").read_text())["far_bound"] == 0.0
