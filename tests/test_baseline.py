"""The optimal-control baseline on tiny missions with analytic or near-analytic answers."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from tourplan import InputError, Mission, Sensor, Target, Vehicle, baseline
from tourplan.baseline import candidate_orders, solve_baseline, turning, visiting_orders
from tourplan.cli import main
from tourplan.geometry import visibility_disks
from tourplan.sensing import segment_integrals
from tourplan.verification import verify

SPEED, BANDWIDTH = 2.0, 1.5
GAIN = BANDWIDTH / SPEED
QUICK = dict(nodes=40, starts=1, refine=False, max_iterations=300)


def _vehicle(**extra: object) -> Vehicle:
    return Vehicle("v", 0.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH, **extra)


def _approach_stop(sensor: Sensor, k: float, info: float, distance: float) -> float:
    """Where a vehicle flying straight at a target `distance` away has collected `info`."""
    def short(r: float) -> float:
        gathered = segment_integrals(sensor, [[0.0, 0.0]], [[distance - r, 0.0]],
                                     [[distance, 0.0]], [k])[0, 0]
        return GAIN * gathered - info

    return brentq(short, 1e-9, distance - 1e-9, xtol=1e-13)


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
def test_one_target_ahead_matches_the_approach_geometry(sensor):
    """One target 10 m ahead, free end: fly straight at it and stop where the information is
    complete (low-snr closed form: k^4/3 (1/r^3 - 1/D^3) = info / gain); t_f = (D - r) / V."""
    k, info, distance = 2.0, 1.0, 10.0
    mission = Mission((Target("a", distance, 0.0, k=k, info=info),), (_vehicle(),), sensor)
    stop = _approach_stop(sensor, k, info, distance)
    if sensor is Sensor.LOW_SNR:
        assert_allclose(stop, (3 * info / GAIN / k**4 + distance**-3) ** (-1 / 3), rtol=1e-9)
    best = (distance - stop) / SPEED
    plan = solve_baseline(mission, **QUICK)
    assert plan.ok and plan.solver["verified"]
    # No verified path can beat the optimum; the baseline is within 0.2 % of it.
    assert best * (1 - 1e-5) <= plan.mission_time <= best * 1.002
    assert_allclose(plan.tours[0].points[-1], [distance - stop, 0.0], atol=0.02 * stop)


def test_two_targets_on_a_line_fly_straight_through_the_first():
    """Targets at 6 m and 14 m on the x axis: the straight line passes through the first
    (unbounded low-snr information) and stops short of the second as if it were alone."""
    k, info = 2.0, 1.0
    mission = Mission((Target("a", 6.0, 0.0, k=k, info=info),
                       Target("b", 14.0, 0.0, k=k, info=info)), (_vehicle(),))
    best = (14.0 - _approach_stop(Sensor.LOW_SNR, k, info, 14.0)) / SPEED
    plan = solve_baseline(mission, **QUICK)
    assert plan.ok
    assert best * (1 - 1e-5) <= plan.mission_time <= best * 1.002
    assert plan.tours[0].target_ids == ("a", "b")


def test_the_result_is_what_the_verifier_says(two_targets):
    """The plan's paths re-verify to the same t_f and information; the solver settings are
    recorded (starts, grid, IPOPT status and iterations, wall time, verified)."""
    plan = solve_baseline(two_targets, nodes=30, starts=2, refine=True, max_iterations=300)
    again = verify(two_targets, plan.paths)
    assert again.ok and again.mission_time == plan.mission_time
    assert_allclose(again.collected, plan.verification.collected, rtol=1e-12)
    solver = plan.solver
    assert solver["starts"] == 2 and solver["nodes"] == 30 and solver["refine"]
    assert solver["final_nodes"] in (30, 60) and solver["verified"] is True
    assert all({"status", "iterations", "wall_time"} <= set(s) for a in solver["attempts"]
               for s in a["solves"])
    assert json.dumps(solver)  # plan.json must be able to hold it


def test_fixed_end_heading_and_turn_radius_are_respected():
    """A vehicle with a start heading, a 3 m turn radius and a required end: the path starts
    along the heading, ends at the end point and never turns tighter than the radius."""
    radius = 3.0
    vehicle = Vehicle("v", 0.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH, heading=0.0,
                      turn_radius=radius, end=(12.0, 0.0))
    mission = Mission((Target("a", 6.0, 4.0, k=2.0, info=1.0),), (vehicle,))
    plan = solve_baseline(mission, nodes=30, starts=1, refine=False, max_iterations=300)
    assert plan.ok and not plan.verification.end_errors
    points = plan.tours[0].points
    assert_allclose(points[-1], [12.0, 0.0], atol=1e-9)
    first = points[1] - points[0]
    assert abs(np.arctan2(first[1], first[0])) < 0.05  # the first chord of an arc from psi=0
    chords = np.diff(points, axis=0)
    lengths = np.hypot(*chords.T)
    bends = np.abs(np.diff(np.unwrap(np.arctan2(chords[:, 1], chords[:, 0]))))
    # Turning angle per unit length between chords of an arc of radius >= R is <= 1/R.
    assert (bends / (0.5 * (lengths[1:] + lengths[:-1])) <= (1 + 1e-3) / radius).all()


def test_two_vehicles_share_the_targets():
    """Two vehicles from opposite sides split two far-apart targets, one each."""
    mission = Mission((Target("west", -10.0, 0.0, k=2.0, info=1.0),
                       Target("east", 10.0, 0.0, k=2.0, info=1.0)),
                      (Vehicle("w", -2.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH),
                       Vehicle("e", 2.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH)))
    plan = solve_baseline(mission, nodes=30, starts=2, refine=False, max_iterations=300)
    assert plan.ok
    assert visiting_orders(plan) == {"w": ("west",), "e": ("east",)}
    stop = _approach_stop(Sensor.LOW_SNR, 2.0, 1.0, 8.0)
    assert plan.mission_time <= (8.0 - stop) / SPEED * 1.002


def test_at_least_as_good_as_the_planner(two_targets):
    """Warm-started from the planner's plan, the baseline's verified t_f is no worse."""
    from tourplan.planner import plan as planner

    planned = planner(two_targets, iterations=50, seed=0)
    result = solve_baseline(two_targets, initial=planned, nodes=40, starts=0, refine=False,
                            max_iterations=300)
    assert result.ok and result.solver["warm_start"]
    assert result.mission_time <= planned.mission_time * (1 + 1e-9)


def test_a_start_far_behind_the_best_is_abandoned():
    """Of three targets, the orders A, C, B and B, A, C end far behind the planner's order
    A, B, C: those starts are given up after their first solve, and the best verified result
    is that of A, B, C."""
    from tourplan.planner import plan as planner

    targets = (Target("A", 10.0, 0.0, k=1.5, info=1.0), Target("B", 20.0, 8.0, k=1.5, info=1.0),
               Target("C", 30.0, -4.0, k=1.2, info=1.0))
    mission = Mission(targets, (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),))
    planned = planner(mission, iterations=50, seed=0)
    result = solve_baseline(mission, initial=planned, starts=3, nodes=40, refine=False,
                            max_iterations=300)
    attempts = result.solver["attempts"]
    abandoned = [a for a in attempts if a["abandoned"]]
    assert [a["start"] for a in abandoned] == ["order A,C,B", "order B,A,C"]
    assert all(a["solves"][-1]["mission_time"] > 1.1 * result.mission_time for a in abandoned)
    assert result.ok and result.mission_time <= planned.mission_time * (1 + 1e-9)
    assert visiting_orders(result)["v"] == ("A", "B", "C")


def test_same_seed_same_paths(two_targets):
    """IPOPT and the seeded start search are deterministic: same inputs, same points."""
    first = solve_baseline(two_targets, nodes=20, starts=2, refine=False, seed=3)
    second = solve_baseline(two_targets, nodes=20, starts=2, refine=False, seed=3)
    assert_allclose(first.tours[0].points, second.tours[0].points, rtol=0, atol=0)


def test_a_result_that_does_not_verify_is_reported(monkeypatch):
    """A guess that passes far from the target and one IPOPT iteration cannot satisfy it: the
    plan says so, it is not hidden."""
    monkeypatch.setattr(baseline, "_PULL", 30.0)
    mission = Mission((Target("a", 10.0, 3.0, k=1.0, info=1.0),), (_vehicle(end=(20.0, 0.0)),))
    plan = solve_baseline(mission, nodes=20, starts=1, refine=False, max_iterations=1)
    assert not plan.ok and plan.solver["verified"] is False
    assert plan.solver["attempts"][0]["solves"][0]["status"] == "Maximum_Iterations_Exceeded"


def test_bad_settings_are_input_errors(two_targets):
    """Grids that are too coarse and zero starts without a warm start are refused."""
    with pytest.raises(InputError, match="nodes"):
        solve_baseline(two_targets, nodes=2)
    with pytest.raises(InputError, match="starts"):
        solve_baseline(two_targets, starts=0)


def test_proposition_2_mission_time_falls_as_visibility_grows():
    """Proposition 2: with every k scaled up, t_f falls (towards 0)."""
    times = []
    for scale in (1.0, 3.0, 9.0):
        mission = Mission((Target("a", 8.0, 3.0, k=1.0 * scale, info=1.0),
                           Target("b", 14.0, -2.0, k=1.0 * scale, info=1.0)), (_vehicle(),))
        plan = solve_baseline(mission, nodes=30, starts=1, refine=False, max_iterations=300)
        assert plan.ok
        times.append(plan.mission_time)
    assert times[0] > times[1] > times[2]
    assert times[2] < 0.3 * times[0]


def _shortest_open_order(start: tuple[float, float], xy: np.ndarray) -> tuple[int, ...]:
    """The order of the shortest open polyline from start through every point (brute force)."""
    def length(order: tuple[int, ...]) -> float:
        points = np.vstack([start, xy[list(order)]])
        return float(np.hypot(*np.diff(points, axis=0).T).sum())

    return min(itertools.permutations(range(len(xy))), key=length)


def test_proposition_1_on_poorly_visible_isolated_targets():
    """Isolated, poorly visible targets: the path is nearly straight away from them
    (Proposition 1: turning happens inside the disks). The path can bend only at its nodes,
    so a turn at a target spreads to the nodes next to it: "near" is within twice the pass
    radius plus one grid step."""
    positions = {"a": (10.0, 8.0), "b": (20.0, -4.0), "c": (4.0, -9.0), "d": (-6.0, 5.0)}
    mission = Mission(tuple(Target(n, x, y, k=0.6, info=1.0) for n, (x, y) in
                            positions.items()), (_vehicle(),))
    disks = visibility_disks(mission)
    assert disks.poorly_visible.all()
    plan = solve_baseline(mission, nodes=60, starts=3, refine=False, max_iterations=300)
    assert plan.ok
    step = float(np.hypot(*np.diff(plan.tours[0].points, axis=0).T).max())
    turned = turning(plan, 2 * disks.radii + step)
    assert turned["outside"] < 0.05 * (turned["inside"] + turned["outside"])


@pytest.mark.parametrize("seed", range(4))
def test_corollary_1_poorly_visible_targets_are_visited_in_tsp_order(seed):
    """Corollary 1 on seeded missions of 4 isolated, poorly visible targets (pass radius
    about 0.5 m, at least 8 m apart): the baseline's visiting order is the order of the
    shortest open tour through the centres, and its plan verifies."""
    rng = np.random.default_rng([7, seed])
    xy = np.empty((0, 2))
    while len(xy) < 4:
        point = rng.uniform(-20.0, 20.0, 2)
        if np.hypot(*point) > 5.0 and all(np.hypot(*(point - q)) >= 8.0 for q in xy):
            xy = np.vstack([xy, point])
    mission = Mission(tuple(Target("abcd"[j], float(x), float(y), k=0.6, info=1.0)
                            for j, (x, y) in enumerate(xy)), (_vehicle(),))
    assert visibility_disks(mission).poorly_visible.all()
    plan = solve_baseline(mission, nodes=40, starts=3, refine=False, max_iterations=300)
    assert plan.ok
    assert plan.tours[0].target_ids == tuple("abcd"[i] for i in
                                             _shortest_open_order((0.0, 0.0), xy))


def test_candidate_orders_are_ranked_and_distinct(two_targets):
    """All orders of a tiny one-vehicle mission, best first by the cheap estimate."""
    orders = candidate_orders(two_targets, 5)
    assert sorted(orders) == [((0, 1),), ((1, 0),)]
    assert orders[0] == ((0, 1),)


def test_cli_baseline_writes_the_spec_files_and_they_verify(tmp_path, capsys):
    """`tourplan baseline --cold` writes the spec's outputs; `verify` accepts the waypoints."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,2,2,0.5\nb,20,-3,3,1\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1.5\n")
    out = tmp_path / "out"
    code = main(["baseline", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(out), "--cold", "--nodes", "20", "--starts", "1", "--no-refine",
                 "--no-picture"])
    assert code == 0
    assert {p.name for p in out.iterdir()} == {"waypoints.csv", "plan.json", "plan.geojson"}
    written = json.loads((out / "plan.json").read_text())
    assert written["solver"]["verified"] is True and written["solver"]["name"] == "baseline"
    capsys.readouterr()
    assert main(["verify", str(tmp_path / "t.csv"), str(out / "waypoints.csv"), "--vehicles",
                 str(tmp_path / "v.csv"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mission_time"] == pytest.approx(
        written["mission_time"], rel=1e-12)


def test_cli_compare_prints_both_and_draws_one_picture(tmp_path, capsys):
    """`tourplan compare` prints planner and baseline side by side and writes one picture."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,2,2,0.5\nb,20,-3,3,1\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1.5\n")
    code = main(["compare", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(tmp_path / "cmp"), "--iterations", "30", "--nodes", "20",
                 "--starts", "1", "--no-refine"])
    out = capsys.readouterr().out
    assert code == 0 and "planner" in out and "baseline" in out and "wall time" in out
    assert (tmp_path / "cmp" / "comparison.png").stat().st_size > 10_000
    result = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert result["baseline"]["mission_time"] <= result["planner"]["mission_time"] * (1 + 1e-9)


def test_cli_bad_grid_is_exit_2(tmp_path, capsys):
    """--nodes below 4 is bad input: exit 2, one line."""
    (tmp_path / "t.csv").write_text("id,x,y,k,info\na,10,2,2,0.5\n")
    (tmp_path / "v.csv").write_text("id,x,y,speed,bandwidth\nv,0,0,2,1.5\n")
    code = main(["baseline", str(tmp_path / "t.csv"), "--vehicles", str(tmp_path / "v.csv"),
                 "--out", str(tmp_path / "o"), "--cold", "--nodes", "2"])
    assert code == 2 and capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "o").exists()
