"""The polish: turning points re-optimised against the information yields, verified."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.geometry import tour_path
from tourplan.nlp import ca
from tourplan.planner import plan
from tourplan.planner.polish import PolishResult, _layout, _Program, _Watcher, polish
from tourplan.stop import Stop
from tourplan.tours import Tour, make_plan


def dense_mission(seed: int = 7, *, sensor: Sensor = Sensor.LOW_SNR, n: int = 40,
                  side: float = 150.0) -> Mission:
    """Targets whose disks overlap into one cluster (k 10-18 m in a 150 m square), two drones
    at 10 m/s starting 200 m away: the planner's t_f there varies by several % with its seed."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, side, (n, 2))
    targets = tuple(Target(f"t{i}", *xy[i], k=float(rng.uniform(10, 18)),
                           info=float(rng.uniform(0.5, 2.0))) for i in range(n))
    vehicles = (Vehicle("a", -200.0, side / 2, speed=10.0, bandwidth=1.0),
                Vehicle("b", -200.0, side / 2 + 5, speed=10.0, bandwidth=1.0))
    return Mission(targets, vehicles, sensor)


def _pair(sensor: Sensor) -> Mission:
    """Two targets 6 m apart whose pass disks (5 m) overlap: one pass between them serves both."""
    return Mission((Target("a", 30.0, 3.0, k=3.0, info=1.0),
                    Target("b", 30.0, -3.0, k=3.0, info=1.0)),
                   (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),), sensor)


def _small(seed: int, sensor: Sensor, *, turn_radius: float = 0.0) -> Mission:
    rng = np.random.default_rng(seed)
    targets = tuple(Target(f"t{i}", *rng.uniform(0, 40, 2), k=float(rng.uniform(1.5, 4)),
                           info=float(rng.uniform(0.5, 2))) for i in range(6))
    vehicles = (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0, turn_radius=turn_radius),
                Vehicle("w", 40.0, 0.0, speed=1.5, bandwidth=0.7, end=(40.0, 0.0)))
    return Mission(targets, vehicles, sensor)


@pytest.mark.parametrize("sensor", list(Sensor))
def test_one_pass_between_overlapping_disks_serves_both(sensor):
    """Where the planner turns into both disks, the polish flies one straight pass between."""
    mission = _pair(sensor)
    before = plan(mission, time_limit=5.0, iterations=20, polish=False)
    result = polish(mission, before, stop=Stop(iterations=300))
    assert result.accepted and result.plan.ok
    assert result.t_f_after <= 0.99 * result.t_f_before
    assert result.t_f_after == result.plan.mission_time
    np.testing.assert_allclose(result.plan.tours[0].points[:, 1], 0.0, atol=0.05)


@pytest.mark.parametrize("sensor", list(Sensor))
@pytest.mark.parametrize("seed", [0, 1])
def test_never_worse_and_verified(sensor, seed):
    """Whatever IPOPT does, the plan returned verifies and is no slower than the input."""
    mission = _small(seed, sensor)
    before = plan(mission, time_limit=5.0, iterations=20, polish=False)
    result = polish(mission, before, stop=Stop(iterations=200))
    assert isinstance(result, PolishResult)
    assert result.plan.ok
    assert result.plan.mission_time <= before.mission_time
    assert result.accepted == (result.plan is not before)
    if result.accepted:
        assert result.stats()["t_f_after"] == result.plan.mission_time


def test_turn_radius_tours_fly_dubins_curves_through_the_polished_points():
    """A turn-radius vehicle's tour is re-flown by Dubins curves and still judged by verify."""
    mission = _small(2, Sensor.LOW_SNR, turn_radius=2.0)
    before = plan(mission, time_limit=5.0, iterations=20, polish=False)
    result = polish(mission, before, stop=Stop(iterations=200))
    assert result.plan.ok and result.plan.mission_time <= before.mission_time
    assert len(result.plan.tours[0].points) > len(result.plan.tours[0].target_ids) + 1


def test_an_iteration_budget_gives_identical_output_twice():
    """With iterations only, two polishes of one plan give the same points to the bit."""
    mission = _small(3, Sensor.LOW_SNR)
    before = plan(mission, time_limit=5.0, iterations=20, polish=False)
    first = polish(mission, before, stop=Stop(iterations=150))
    second = polish(mission, before, stop=Stop(iterations=150))
    assert first.wall_s == 0.0  # the clock is not read
    assert (first.status, first.iterations) == (second.status, second.iterations)
    for a, b in zip(first.plan.tours, second.plan.tours, strict=True):
        np.testing.assert_array_equal(a.points, b.points)


def test_iterations_spent_come_out_of_the_budget():
    """The IPOPT iterations granted are counted as used on the Stop."""
    mission = _pair(Sensor.LOW_SNR)
    stop = Stop(iterations=7)
    result = polish(mission, plan(mission, time_limit=5.0, iterations=20, polish=False), stop=stop)
    assert stop.used == 7 and result.iterations <= 7
    assert result.plan.ok


def test_nothing_to_move_returns_the_input():
    """A plan with no free turning point (the vehicle flies start -> fixed end) is kept."""
    mission = Mission((Target("a", 5.0, 0.5, k=2.0, info=1.0),),
                      (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0, end=(10.0, 0.0)),))
    before = make_plan(mission, [Tour("v", [(0.0, 0.0), (10.0, 0.0)], ("a",))])
    result = polish(mission, before, stop=Stop(iterations=50))
    assert result.plan is before and not result.accepted
    assert result.status == "nothing to move"


def test_loiters_are_read_back_and_kept_as_they_were():
    """A loiter circle in a polyline (through its target, as the planner flies them) is
    recognised, and the program's starting point flies the input's path again exactly."""
    mission = Mission((Target("a", 10.0, 0.0, k=1.0, info=30.0),
                       Target("b", 20.0, 5.0, k=2.0, info=1.0)),
                      (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),), Sensor.SHANNON)
    turning = np.array([[10.0, 0.0], [19.0, 3.5]])
    loiter = (np.array([10.0, 0.5]), 0.5, 9.0)
    points = tour_path(np.zeros(2), turning, [loiter, None])
    tour = Tour("v", points, ("a", "b"))
    layout = _layout(mission, tour)
    np.testing.assert_allclose(layout.points, turning, atol=1e-12)
    assert layout.loiters[1] is None
    np.testing.assert_allclose(layout.loiters[0][0], loiter[0])
    np.testing.assert_allclose(layout.loiters[0][1:], loiter[1:], rtol=1e-9)
    before = make_plan(mission, [tour])
    program = _Program(mission, before, [layout], margin=1e-4)
    np.testing.assert_allclose(program.tours(program.x0, before.tours)[0].points, points,
                               atol=1e-9)


def test_the_planner_polishes_its_best_plan():
    """plan() runs the polish itself: the shared pass comes out of the planner, and its
    statistics say which stage produced the plan."""
    mission = _pair(Sensor.LOW_SNR)
    routed = plan(mission, iterations=20, polish=False)
    polished = plan(mission, iterations=20)
    assert polished.ok and polished.mission_time <= 0.99 * routed.mission_time
    assert polished.solver.stage == "polish" and polished.solver.polish["accepted"]
    assert routed.solver.stage == "refine-and-repair" and routed.solver.polish is None


def test_a_clock_that_runs_out_stops_the_program_being_built():
    """Building the yields takes seconds on dense missions: a clock already spent stops the
    build (before any IPOPT solve), and the plan comes back unchanged."""
    mission = _pair(Sensor.LOW_SNR)
    before = plan(mission, iterations=20, polish=False)
    spent = Stop(seconds=1e-9)
    while spent.remaining_seconds() > 0:  # a clock that has run out, whatever the machine
        pass
    result = polish(mission, before, stop=spent)
    assert result.status == "out of time while building the program"
    assert result.plan is before and not result.accepted and result.solves == 0


def test_a_plan_polished_again_goes_on_from_its_last_polish(monkeypatch):
    """The planner polishes its leading plan at every rung from 10 on; while the same plan
    leads, a polish its budget cut short is continued from where it ended, not repeated
    from the plan: the second polish starts from the first one's plan, never ends slower
    than it, and the record counts both."""
    from tourplan.planner import pipeline

    mission = dense_mission()
    routed = plan(mission, iterations=5, seed=0, polish=False)
    inputs = []

    def recorded(mission, start, *, stop):
        inputs.append(start)
        return polish(mission, start, stop=stop)

    monkeypatch.setattr(pipeline, "polish", recorded)
    memo = pipeline._Memo()
    first = pipeline._polished(mission, routed, Stop(iterations=50), memo)
    assert first.accepted and first.budget_limited and inputs == [routed]
    second = pipeline._polished(mission, routed, Stop(iterations=100), memo)
    assert inputs[1] is first.plan
    assert second.accepted and second.plan.ok
    assert second.plan.mission_time <= first.plan.mission_time < routed.mission_time
    assert second.t_f_before == routed.mission_time and second.iterations > first.iterations


def test_a_polish_not_accepted_is_not_run_again_on_the_same_budget(monkeypatch):
    """A polish that did not verify faster is what the same budget gives again (the plan
    and the iterations are its only inputs): a later rung on the same budget reuses it, and
    the search can end once the budget is the largest there is; a larger one runs anew."""
    from tourplan.planner import pipeline

    mission = _pair(Sensor.LOW_SNR)
    routed = plan(mission, iterations=5, polish=False)
    calls = []

    def refused(mission, start, *, stop):
        calls.append(stop.iterations)
        return PolishResult(start, False, "Infeasible_Problem_Detected", start.mission_time,
                            start.mission_time, 60, 3, 0.0, budget_limited=True)

    monkeypatch.setattr(pipeline, "polish", refused)
    memo = pipeline._Memo()
    cap = pipeline.POLISH_MAX_ITERATIONS
    for budget in (1000, cap, cap, cap):
        pipeline._polished(mission, routed, Stop(iterations=budget), memo)
    assert calls == [1000, cap]
    budget, final = memo.polishes[next(iter(memo.polishes))]
    assert budget == cap
    assert pipeline._polish_final(final, cap)
    assert not pipeline._polish_final(final, cap // 2)


def test_the_watcher_keeps_the_feasible_iterate_of_least_objective():
    """IPOPT's iterates are not feasible in turn; the polish's callback keeps, of those that
    meet the floors, the one of least objective, and forgets them when a new solve begins."""
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    watcher = _Watcher({"x": x, "f": x[0], "g": x, "p": p}, np.array([0.0, 1.0]))

    def iterate(point, objective):
        point = np.asarray(point, dtype=float)
        return watcher.eval([point, objective, point, np.zeros(2), np.zeros(2), np.zeros(1)])

    watcher.begin(None)
    assert watcher.best is None
    assert iterate([0.5, 2.0], 0.5) == [0]  # feasible: kept; and no clock, so no stop
    iterate([0.1, 0.9], 0.1)  # lower objective, but a floor missed
    np.testing.assert_array_equal(watcher.best, [0.5, 2.0])
    iterate([0.3, 1.0], 0.3)  # feasible and lower: replaces it
    iterate([0.4, 1.5], 0.4)  # feasible but higher
    np.testing.assert_array_equal(watcher.best, [0.3, 1.0])
    watcher.begin(None)
    assert watcher.best is None


def test_a_solve_that_ends_infeasible_keeps_its_feasible_iterate(monkeypatch):
    """Where a solve passes a feasible point and ends short of targets, the polish goes on
    from that point as if the solve had ended there."""
    from tourplan.planner import polish as module

    mission = dense_mission()
    routed = plan(mission, iterations=5, seed=0, polish=False)
    solve = module._Program.solve

    def ending_there(self, x0, correction, overhead, **options):
        x, _, status, used = solve(self, x0, correction, overhead, **options)
        return x, None, status, used

    def ending_far(self, x0, correction, overhead, **options):
        x, _, status, used = solve(self, x0, correction, overhead, **options)
        astray = x.copy()
        astray[0] += 50.0  # a turning point five mission lengths away: targets missed
        return astray, x, status, used

    monkeypatch.setattr(module._Program, "solve", ending_there)
    there = polish(mission, routed, stop=Stop(iterations=60))
    monkeypatch.setattr(module._Program, "solve", ending_far)
    rescued = polish(mission, routed, stop=Stop(iterations=60))
    assert there.accepted and rescued.accepted and rescued.plan.ok
    assert (rescued.solves, rescued.iterations) == (there.solves, there.iterations)
    for a, b in zip(rescued.plan.tours, there.plan.tours, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
