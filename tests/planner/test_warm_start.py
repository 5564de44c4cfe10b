"""A warm start (an earlier plan's paths) is a candidate from the start: relaxing a
requirement or adding a vehicle, with the old plan as the warm start, never gives a slower
plan (issue 13, item 4), and a warm start that no longer fits is left out."""

from __future__ import annotations

import json
import logging
from dataclasses import replace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from benchmarks.regimes_suite import family_mission
from tourplan import Mission, Vehicle, plan
from tourplan.app.cli import main
from tourplan.errors import InfeasibleError

from ..support import check_plan
from ..test_properties import BUDGET_FAMILIES, BUDGET_PROPERTY


def _scaled(mission: Mission, factor: float) -> Mission:
    """The mission with every requirement times `factor`."""
    return mission.replace(targets=tuple(replace(t, info=t.info * factor)
                                         for t in mission.targets))


@BUDGET_PROPERTY
@given(family=BUDGET_FAMILIES, index=st.integers(0, 10**6),
       factor=st.floats(0.2, 1.0), iterations=st.integers(1, 10))
def test_relaxing_a_requirement_from_the_old_plan_is_never_slower(family, index, factor,
                                                                  iterations):
    """The old plan still satisfies the relaxed mission, so it is a candidate: the new plan
    verifies and is at most as slow (without the warm start a search run afresh once came
    out 4.4 % slower, mixed_speeds #1 at half the requirements)."""
    mission = family_mission(family, index)
    try:
        strict = plan(mission, iterations=iterations, seed=0)
    except InfeasibleError:
        return
    relaxed = _scaled(mission, factor)
    result = plan(relaxed, iterations=iterations, seed=0, warm_start=strict.paths)
    check_plan(relaxed, result)
    assert result.mission_time <= strict.mission_time


def test_an_added_vehicle_from_the_old_plan_is_never_slower():
    """A vehicle added to a fleet of any size: the old paths, with the new vehicle at its
    start, are a candidate."""
    mission = family_mission("mixed_speeds", 1)
    before = plan(mission, iterations=2, seed=0)
    extra = Vehicle("extra", -40.0, 10.0, speed=3.0, bandwidth=0.5)
    larger = mission.replace(vehicles=(*mission.vehicles, extra))
    after = plan(larger, iterations=2, seed=0, warm_start=before.paths)
    check_plan(larger, after)
    assert after.mission_time <= before.mission_time
    assert [t.vehicle_id for t in after.tours] == [v.id for v in larger.vehicles]


def test_a_warm_start_the_search_does_not_beat_is_returned_as_such():
    """A long search's plan as the warm start of a one-iteration run: that plan comes back,
    marked as the warm start, its tours listing every target they pass closest to."""
    mission = family_mission("dense40", 0)
    good = plan(mission, iterations=20, seed=0)
    quick = plan(mission, iterations=1, seed=0)
    assert good.mission_time < quick.mission_time  # otherwise this test shows nothing
    result = plan(mission, iterations=1, seed=0, warm_start=good.paths)
    assert result.solver.stage == "warm start"
    assert result.mission_time == good.mission_time
    assert result.clusters == good.clusters  # the summary counts them as for any plan
    served = [tid for tour in result.tours for tid in tour.target_ids]
    assert sorted(served) == sorted(t.id for t in mission.targets)


def test_a_warm_start_that_misses_targets_is_left_out(caplog):
    """Stricter requirements than the warm start was planned for: it is not a candidate
    (a warning says why), and the plan is the search's own, verified."""
    mission = family_mission("mixed_speeds", 1)
    old = plan(mission, iterations=1, seed=0)
    stricter = _scaled(mission, 4.0)
    with caplog.at_level(logging.WARNING, logger="tourplan"):
        result = plan(stricter, iterations=1, seed=0, warm_start=old.paths)
    assert "the warm start does not satisfy this mission" in caplog.text
    assert result.solver.stage != "warm start"
    check_plan(stricter, result)


def test_the_cli_takes_a_plans_waypoints_as_warm_start(tmp_path, capsys):
    """plan --warm-start WAYPOINTS: the run is never slower than the plan it starts from;
    a warm start naming a vehicle the mission lacks is bad input (exit 2, one line)."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,30,0,2,0.5\nb,60,20,2,0.5\n"
                                    "c,20,50,2,0.5\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,5,1\nu,0,10,4,1\n")
    common = [str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"), "-q"]
    assert main(["plan", *common, "--out", str(tmp_path / "first"), "--iterations", "10"]) == 0
    assert main(["plan", *common, "--out", str(tmp_path / "second"), "--iterations", "1",
                 "--warm-start", str(tmp_path / "first" / "waypoints.csv")]) == 0
    first, second = (json.loads((tmp_path / name / "plan.json").read_text())
                     for name in ("first", "second"))
    assert second["mission_time"] <= first["mission_time"]
    (tmp_path / "w.csv").write_text("vehicle,seq,x,y\nghost,0,0,0\nghost,1,5,5\n")
    capsys.readouterr()
    code = main(["plan", *common, "--out", str(tmp_path / "third"),
                 "--warm-start", str(tmp_path / "w.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "ghost" in err[0] and "w.csv" in err[0]
    assert not (tmp_path / "third").exists()


def test_tours_from_paths_order_the_targets_along_each_path():
    """The targets a path passes closest to, in the order it passes them."""
    from tourplan import Target
    from tourplan.planner.tours import tours_from_paths

    targets = tuple(Target(name, x, y, k=1.0, info=1.0)
                    for name, x, y in (("far", 90, 1), ("near", 10, -1), ("up", 0, 50)))
    mission = Mission(targets, (Vehicle("a", 0, 0, speed=1, bandwidth=1),
                                Vehicle("b", 0, 40, speed=1, bandwidth=1)))
    tours = tours_from_paths(mission, {"a": np.array([[0, 0], [100, 0]]),
                                       "b": np.array([[0, 40], [0, 60]])})
    assert [(t.vehicle_id, t.target_ids) for t in tours] == [("a", ("near", "far")),
                                                             ("b", ("up",))]
