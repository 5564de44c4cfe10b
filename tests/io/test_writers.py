"""Output files: the spec's shapes, exact round trip through verify, atomic writing."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tourplan import Mission, Target, Vehicle
from tourplan.app.cli import main
from tourplan.io import parse_waypoints, write_plan
from tourplan.planner import plan


@pytest.fixture(scope="module")
def small_plan():
    mission = Mission((Target("a", 30.0, 5.0, k=3.0, info=1.0),
                       Target("b", 60.0, -10.0, k=2.0, info=0.5)),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0, turn_radius=2.0),
                       Vehicle("w", 0.0, 10.0, speed=1.0, bandwidth=1.0, end=(0.0, 10.0))))
    return plan(mission, time_limit=1.0, iterations=10)


def test_files_follow_the_spec(small_plan, tmp_path):
    """waypoints.csv, plan.json, plan.geojson and plan.png, with the spec's fields."""
    write_plan(small_plan, tmp_path / "out")
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == [
        "plan.geojson", "plan.json", "plan.png", "waypoints.csv"]
    document = json.loads((out / "plan.json").read_text())
    assert document["mission_time"] == pytest.approx(small_plan.mission_time)
    assert document["sensor"] == "low-snr"
    assert {"id", "path_length", "path_time", "targets"} <= set(document["vehicles"][0])
    assert {"id", "required", "collected", "satisfied", "cluster"} <= set(document["targets"][0])
    assert all(t["satisfied"] for t in document["targets"])
    assert {"seed", "wall_s", "time_limit", "iterations"} <= set(document["solver"])
    kinds = [f["properties"]["kind"] for f in json.loads((out / "plan.geojson").read_text())
             ["features"]]
    assert kinds.count("path") == 2 and kinds.count("target") == 2
    assert kinds.count("visibility_disk") == 2
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_waypoints_read_back_exactly(small_plan, tmp_path):
    """The written waypoints re-read into the very same points, t consistent with speed."""
    write_plan(small_plan, tmp_path / "out", picture=False)
    text = (tmp_path / "out" / "waypoints.csv").read_text()
    assert text.splitlines()[0] == "vehicle,seq,x,y,t"
    paths = parse_waypoints(text, small_plan.mission)
    for tour in small_plan.tours:
        assert np.array_equal(paths[tour.vehicle_id], tour.points)


def test_formats_choose_the_files_and_unknown_ones_are_refused(small_plan, tmp_path):
    """write_plan(formats=...) writes exactly the named formats; a misspelt one is refused
    before anything is written."""
    write_plan(small_plan, tmp_path / "out", formats=["json", "csv"])
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["plan.json",
                                                                    "waypoints.csv"]
    with pytest.raises(ValueError, match="unknown output format"):
        write_plan(small_plan, tmp_path / "other", formats=["csv", "pgn"])
    assert not (tmp_path / "other").exists()


def test_a_failed_write_leaves_nothing_behind(small_plan, tmp_path):
    """An error while writing (here: in an extra file's writer) leaves no output folder and
    no temporary folder."""
    def broken(path):
        raise OSError("disk full")

    with pytest.raises(OSError):
        write_plan(small_plan, tmp_path / "out", picture=False, extra={"x.txt": broken})
    assert list(tmp_path.iterdir()) == []


def test_cli_plan_then_verify_round_trip(tmp_path, capsys):
    """`tourplan plan` writes a plan that `tourplan verify` accepts (exit 0)."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,30,5,3,1\nb,60,-10,2,0.5\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1\n")
    code = main(["plan", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(tmp_path / "out"), "--time-limit", "1", "--iterations", "10",
                 "--no-picture"])
    assert code == 0 and "mission time t_f" in capsys.readouterr().out
    code = main(["verify", str(tmp_path / "t.csv"), str(tmp_path / "out" / "waypoints.csv"),
                 "--vehicles", str(tmp_path / "v.csv"), "--json"])
    assert code == 0 and all(t["satisfied"] for t in json.loads(capsys.readouterr().out)
                             ["targets"])


def test_writing_without_a_picture_leaves_matplotlib_alone(tmp_path):
    """write_plan(picture=False) and write_simulation(pictures=False) do not import
    matplotlib (so they neither pay for it nor touch a user's backend)."""
    script = """
import sys
from tourplan import Mission, Target, Vehicle
from tourplan.io import write_plan, write_simulation
from tourplan.planner import plan
from tourplan.simulate import default_planner, simulate
mission = Mission((Target("a", 30.0, 5.0, k=3.0, info=1.0),),
                  (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0),))
write_plan(plan(mission, time_limit=30.0, iterations=5), sys.argv[1] + "/plan", picture=False)
write_simulation(simulate(mission, planner=default_planner(iterations=5)),
                 sys.argv[1] + "/sim", pictures=False)
print(sorted(m for m in sys.modules if m.split(".")[0] == "matplotlib"))
"""
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True,
                          text=True, check=True)
    assert done.stdout.strip() == "[]"
    assert (tmp_path / "plan" / "plan.json").is_file()
    assert (tmp_path / "sim" / "simulation.json").is_file()
