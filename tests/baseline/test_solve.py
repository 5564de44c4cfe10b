"""solve_baseline on tiny missions with analytic or near-analytic answers."""

from __future__ import annotations

import json
import logging
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.baseline import BaselineParams, BaselineStats, solve_baseline, visiting_orders
from tourplan.baseline import solve as solve_module
from tourplan.baseline import starts as starts_module
from tourplan.stop import Stop
from tourplan.verification import verify

from .helpers import BANDWIDTH, QUICK, SPEED, approach_stop, vehicle


@pytest.mark.parametrize("sensor", [Sensor.LOW_SNR, Sensor.SHANNON])
def test_one_target_ahead_matches_the_approach_geometry(sensor):
    """One target 10 m ahead, free end: fly straight at it and stop where the information is
    complete (low-snr closed form: k^4/3 (1/r^3 - 1/D^3) = info / gain); t_f = (D - r) / V."""
    k, info, distance = 2.0, 1.0, 10.0
    mission = Mission((Target("a", distance, 0.0, k=k, info=info),), (vehicle(),), sensor)
    stop = approach_stop(sensor, k, info, distance)
    if sensor is Sensor.LOW_SNR:
        assert_allclose(stop, (3 * info / (BANDWIDTH / SPEED) / k**4 + distance**-3) ** (-1 / 3),
                        rtol=1e-9)
    best = (distance - stop) / SPEED
    plan = solve_baseline(mission, params=QUICK)
    assert plan.ok and plan.solver.verified
    # No verified path can beat the optimum; the baseline is within 0.2 % of it.
    assert best * (1 - 1e-5) <= plan.mission_time <= best * 1.002
    assert_allclose(plan.tours[0].points[-1], [distance - stop, 0.0], atol=0.02 * stop)


def test_two_targets_on_a_line_fly_straight_through_the_first():
    """Targets at 6 m and 14 m on the x axis: the straight line passes through the first
    (unbounded low-snr information) and stops short of the second as if it were alone."""
    k, info = 2.0, 1.0
    mission = Mission((Target("a", 6.0, 0.0, k=k, info=info),
                       Target("b", 14.0, 0.0, k=k, info=info)), (vehicle(),))
    best = (14.0 - approach_stop(Sensor.LOW_SNR, k, info, 14.0)) / SPEED
    plan = solve_baseline(mission, params=QUICK)
    assert plan.ok
    assert best * (1 - 1e-5) <= plan.mission_time <= best * 1.002
    assert plan.tours[0].target_ids == ("a", "b")


def test_the_result_is_what_the_verifier_says(two_targets):
    """The plan's paths re-verify to the same t_f and information; the solver settings are
    recorded (starts, grid, IPOPT status and iterations, wall time, verified)."""
    params = BaselineParams(nodes=30, starts=2, refine=True, max_iterations=300)
    plan = solve_baseline(two_targets, params=params)
    again = verify(two_targets, plan.paths)
    assert again.ok and again.mission_time == plan.mission_time
    assert_allclose(again.collected, plan.verification.collected, rtol=1e-12)
    stats = plan.solver
    assert isinstance(stats, BaselineStats) and stats.params == params
    assert len({s.label.removesuffix(" (try 2)").removesuffix(" (try 3)")
                for s in stats.starts}) == 2
    assert stats.final_nodes in (30, 60) and stats.verified is True
    assert all(s.status and s.iterations >= 0 and s.wall_s >= 0 for a in stats.starts
               for s in a.solves)
    data = json.loads(json.dumps(stats.to_dict()))  # plan.json must be able to hold it
    assert data["name"] == "baseline" and data["verified"] is True
    assert data["params"]["nodes"] == 30 and data["starts"][0]["solves"][0]["status"]


def test_fixed_end_heading_and_turn_radius_are_respected():
    """A vehicle with a start heading, a 3 m turn radius and a required end: the path starts
    along the heading, ends at the end point and never turns tighter than the radius."""
    radius = 3.0
    fleet = (Vehicle("v", 0.0, 0.0, speed=SPEED, bandwidth=BANDWIDTH, heading=0.0,
                     turn_radius=radius, end=(12.0, 0.0)),)
    mission = Mission((Target("a", 6.0, 4.0, k=2.0, info=1.0),), fleet)
    plan = solve_baseline(mission, params=BaselineParams(nodes=30, starts=1, refine=False,
                                                         max_iterations=300))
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
    plan = solve_baseline(mission, params=BaselineParams(nodes=30, starts=2, refine=False,
                                                         max_iterations=300))
    assert plan.ok
    assert visiting_orders(plan) == {"w": ("west",), "e": ("east",)}
    stop = approach_stop(Sensor.LOW_SNR, 2.0, 1.0, 8.0)
    assert plan.mission_time <= (8.0 - stop) / SPEED * 1.002


def test_at_least_as_good_as_the_planner(two_targets):
    """Warm-started from the planner's plan, the baseline's verified t_f is no worse."""
    from tourplan.planner import plan as planner

    planned = planner(two_targets, iterations=50, seed=0)
    result = solve_baseline(two_targets, initial=planned, params=BaselineParams(
        nodes=40, starts=0, refine=False, max_iterations=300))
    assert result.ok and result.solver.warm_start
    assert result.mission_time <= planned.mission_time * (1 + 1e-9)


def test_a_reference_that_ends_worse_keeps_the_warm_start(two_targets, caplog):
    """With 1 IPOPT iteration per solve no start gets near the optimum: the baseline returns
    the planner's tours, re-verified, says so in its stats and logs a warning."""
    from tourplan.planner import plan as planner

    planned = planner(two_targets, iterations=50, seed=0)
    with caplog.at_level(logging.WARNING, logger="tourplan"):
        result = solve_baseline(two_targets, initial=planned, params=BaselineParams(
            nodes=20, starts=1, refine=False, max_iterations=1))
    assert result.solver.warm_start_kept and result.solver.verified and result.ok
    assert result.mission_time == planned.mission_time
    assert_allclose(result.tours[0].points, planned.tours[0].points, rtol=0, atol=0)
    assert "the reference did not improve on the planner" in caplog.text
    assert all(s.mission_time > planned.mission_time or not s.verified
               for a in result.solver.starts for s in a.solves)
    # The warning says whether the reference's own best verifies (a t_f below the planner's
    # that misses a target is not an improvement).
    unverified = not any(s.verified for a in result.solver.starts for s in a.solves)
    assert ("which does not verify" in caplog.text) == unverified


def test_a_spent_budget_starts_nothing_new(two_targets):
    """With a time limit smaller than one solve, only the first try runs: no other start,
    way, correction round or refinement begins, and its result is returned."""
    params = BaselineParams(nodes=20, starts=3, refine=True, max_iterations=300,
                            time_limit=1e-6)
    result = solve_baseline(two_targets, params=params)
    stats = result.solver
    assert len(stats.starts) == 1 and len(stats.starts[0].solves) == 1
    assert stats.refinement is None and stats.budget_spent


def test_the_time_limit_ends_a_running_solve(two_targets, monkeypatch):
    """The budget is asked at every IPOPT iteration too: with a clock that runs out after
    eight readings, the first solve stops there (User_Requested_Stop), where without a limit
    it runs on to convergence."""
    readings = iter([0.0] * 8 + [1e9] * 100_000)
    monkeypatch.setattr(solve_module, "Stop", lambda seconds: Stop(
        seconds=seconds, clock=lambda: next(readings)))
    params = BaselineParams(nodes=20, starts=1, refine=False, max_iterations=300)
    cut = solve_baseline(two_targets, params=replace(params, time_limit=1.0))
    first = cut.solver.starts[0].solves[0]
    assert first.status == "User_Requested_Stop" and first.iterations <= 8
    assert cut.solver.budget_spent
    free = solve_baseline(two_targets, params=params).solver.starts[0].solves[0]
    assert free.converged and free.iterations > 8


def test_a_start_far_behind_the_best_is_abandoned():
    """Of three targets, the orders A, C, B and B, A, C end far behind the planner's order
    A, B, C: those starts are given up after their first solve, and the best verified result
    is that of A, B, C."""
    from tourplan.planner import plan as planner

    targets = (Target("A", 10.0, 0.0, k=1.5, info=1.0), Target("B", 20.0, 8.0, k=1.5, info=1.0),
               Target("C", 30.0, -4.0, k=1.2, info=1.0))
    mission = Mission(targets, (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),))
    planned = planner(mission, iterations=50, seed=0)
    result = solve_baseline(mission, initial=planned, params=BaselineParams(
        starts=3, nodes=40, refine=False, max_iterations=300))
    abandoned = [a for a in result.solver.starts if a.abandoned]
    assert [a.label for a in abandoned] == ["order A,C,B", "order B,A,C"]
    assert all(a.solves[-1].mission_time > 1.1 * result.mission_time for a in abandoned)
    assert result.ok and result.mission_time <= planned.mission_time * (1 + 1e-9)
    assert visiting_orders(result)["v"] == ("A", "B", "C")


def test_same_seed_same_paths(two_targets):
    """IPOPT and the seeded start search are deterministic: same inputs, same points."""
    params = BaselineParams(nodes=20, starts=2, refine=False, seed=3)
    first = solve_baseline(two_targets, params=params)
    second = solve_baseline(two_targets, params=params)
    assert_allclose(first.tours[0].points, second.tours[0].points, rtol=0, atol=0)


def test_a_result_that_does_not_verify_is_reported(monkeypatch):
    """A guess that passes far from the target and one IPOPT iteration cannot satisfy it: the
    plan says so, it is not hidden."""
    monkeypatch.setattr(starts_module, "PULL", 30.0)
    mission = Mission((Target("a", 10.0, 3.0, k=1.0, info=1.0),), (vehicle(end=(20.0, 0.0)),))
    plan = solve_baseline(mission, params=BaselineParams(nodes=20, starts=1, refine=False,
                                                         max_iterations=1))
    assert not plan.ok and plan.solver.verified is False
    assert plan.solver.starts[0].solves[0].status == "Maximum_Iterations_Exceeded"
