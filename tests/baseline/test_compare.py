"""Planner and baseline side by side, and the picture of the two."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tourplan import Mission, Target
from tourplan.app.cli import main
from tourplan.baseline import BaselineParams, compare
from tourplan.plotting.comparison import plot_comparison, save_comparison_picture

from .helpers import vehicle


@pytest.fixture(scope="module")
def comparison():
    mission = Mission((Target("a", 10.0, 2.0, k=2.0, info=0.5),
                       Target("b", 20.0, -3.0, k=3.0, info=1.0)), (vehicle(),))
    return compare(mission, params=BaselineParams(nodes=20, starts=1, refine=False),
                   planner_iterations=30)


def test_the_baseline_is_no_worse_than_the_planner(comparison):
    """compare warm-starts the baseline from the planner's plan: its t_f is no worse."""
    assert comparison.baseline.ok and comparison.planner.ok
    assert comparison.baseline.mission_time <= comparison.planner.mission_time * (1 + 1e-9)
    assert comparison.gap >= -1e-9
    assert [row[0] for row in comparison.rows()] == ["planner", "baseline"]


def test_the_picture_holds_every_disk_whole(comparison):
    """The axes' window contains every visibility disk and every path point."""
    ax = plot_comparison(comparison)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    plan = comparison.baseline
    low = plan.mission.positions - plan.disk_radii[:, None]
    high = plan.mission.positions + plan.disk_radii[:, None]
    assert (low[:, 0] >= x0).all() and (high[:, 0] <= x1).all()
    assert (low[:, 1] >= y0).all() and (high[:, 1] <= y1).all()
    points = np.vstack([t.points for p in (plan, comparison.planner) for t in p.tours])
    assert (points >= [x0, y0]).all() and (points <= [x1, y1]).all()


def test_the_picture_is_written_without_pyplot(comparison, tmp_path):
    """save_comparison_picture writes a PNG from a bare Figure."""
    path = tmp_path / "comparison.png"
    save_comparison_picture(comparison, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_cli_compare_prints_both_and_draws_one_picture(tmp_path, capsys):
    """`tourplan compare` prints planner and baseline side by side and writes one picture."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,2,2,0.5\nb,20,-3,3,1\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1.5\n")
    code = main(["compare", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(tmp_path / "cmp"), "--planner-iterations", "30", "--nodes", "20",
                 "--starts", "1", "--no-refine"])
    out = capsys.readouterr().out
    assert code == 0 and "planner" in out and "baseline" in out and "wall time" in out
    assert (tmp_path / "cmp" / "comparison.png").stat().st_size > 10_000
    result = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert result["baseline"]["mission_time"] <= result["planner"]["mission_time"] * (1 + 1e-9)
    # One verdict line: equal t_f (the reference kept the planner's tours) is said so.
    planner, baseline = result["planner"]["mission_time"], result["baseline"]["mission_time"]
    same = abs(planner - baseline) < 5e-6 * baseline
    assert ("the baseline and the planner end at the same t_f" in out) == same
    assert ("% faster than the planner" in out) == (not same)
