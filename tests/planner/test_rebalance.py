"""Rebalance: targets moved off the vehicle that ends last, each move kept only when the
verified plan gets faster."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.geometry import visibility_disks
from tourplan.planner import plan
from tourplan.planner.loiters import assign_loiters, initial_state
from tourplan.planner.rebalance import rebalance
from tourplan.planner.repair import repair
from tourplan.planner.tours import refine_and_verify
from tourplan.stop import Stop


def _pass(mission: Mission) -> np.ndarray:
    return visibility_disks(mission).radii


def _repaired(mission: Mission, orders: list[list[int]]):
    """The orders refined and repaired until verified, as the planner carries a routing."""
    pass_radii = _pass(mission)
    state = initial_state(mission, pass_radii, None)
    tours, result = refine_and_verify(mission, orders, state)
    while not result.satisfied.all():
        repair(mission, state, result, pass_radii)
        tours, result = refine_and_verify(mission, orders, state)
    return state, tours, result


def _lopsided() -> tuple[Mission, list[list[int]]]:
    """Vehicle a (closed tour) is routed to every target, one of them beside b's start."""
    targets = (Target("t0", 20.0, 0.0, k=2.0, info=1.0),
               Target("t1", 20.0, 20.0, k=2.0, info=1.0),
               Target("t2", 0.0, 20.0, k=2.0, info=1.0),
               Target("far", 95.0, 5.0, k=2.0, info=1.0))
    fleet = (Vehicle("a", 0.0, 0.0, speed=1.0, bandwidth=1.0, end=(0.0, 0.0)),
             Vehicle("b", 100.0, 0.0, speed=1.0, bandwidth=1.0, end=(100.0, 0.0)))
    return Mission(targets, fleet, Sensor.LOW_SNR), [[0, 3, 1, 2], []]


def test_a_target_beside_an_idle_vehicle_moves_to_it():
    mission, orders = _lopsided()
    state, tours, result = _repaired(mission, orders)
    balanced = rebalance(mission, orders, state, tours, result, _pass(mission),
                         Stop(iterations=10))
    assert balanced.moves >= 1 and balanced.result.ok
    assert balanced.orders[1] == [3] and sorted(balanced.orders[0]) == [0, 1, 2]
    assert balanced.result.mission_time < 0.8 * result.mission_time
    # The tours are the refined tours of those orders in the repaired disks.
    again = refine_and_verify(mission, balanced.orders, balanced.state)[1]
    assert again.mission_time == pytest.approx(balanced.result.mission_time)


def test_crossed_targets_are_swapped_when_no_single_move_helps():
    """Each vehicle is routed to the target beside the other's base: moving either target
    alone makes its taker slower than the plan, so only the chain that hands the taker's own
    target back (a swap) helps, and it cuts t_f several times."""
    targets = (Target("near_b", 90.0, 10.0, k=2.0, info=1.0),
               Target("near_a", 10.0, 10.0, k=2.0, info=1.0))
    fleet = (Vehicle("a", 0.0, 0.0, speed=1.0, bandwidth=1.0, end=(0.0, 0.0)),
             Vehicle("b", 100.0, 0.0, speed=1.0, bandwidth=1.0, end=(100.0, 0.0)))
    mission = Mission(targets, fleet, Sensor.LOW_SNR)
    orders = [[0], [1]]
    state, tours, result = _repaired(mission, orders)
    balanced = rebalance(mission, orders, state, tours, result, _pass(mission),
                         Stop(iterations=10))
    assert balanced.orders == [[1], [0]] and balanced.moves == 1 and balanced.result.ok
    assert balanced.result.mission_time < 0.25 * result.mission_time


def test_no_trial_budget_changes_nothing():
    mission, orders = _lopsided()
    state, tours, result = _repaired(mission, orders)
    balanced = rebalance(mission, orders, state, tours, result, _pass(mission),
                         Stop(iterations=10), trials=0)
    assert balanced.moves == 0 and balanced.orders == orders
    assert balanced.result is result and balanced.budget_limited


def _random(seed: int, sensor: Sensor) -> Mission:
    rng = np.random.default_rng(seed)
    targets = tuple(Target(f"t{i}", *rng.uniform(0, 60, 2), k=float(rng.uniform(1, 6)),
                           info=float(rng.uniform(0.5, 2))) for i in range(12))
    fleet = (Vehicle("a", 0.0, 0.0, speed=1.0, bandwidth=1.0),
             Vehicle("b", 60.0, 0.0, speed=1.5, bandwidth=0.8, end=(60.0, 0.0)),
             Vehicle("c", 30.0, 60.0, speed=0.8, bandwidth=1.2, turn_radius=2.0))
    return Mission(targets, fleet, sensor)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("sensor", list(Sensor))
def test_rebalancing_never_loses_a_target_or_time(seed, sensor):
    """From a deliberately poor split (vehicle a routed to every target), every accepted move
    keeps the plan verified and faster, and every target stays on exactly one route."""
    mission = _random(seed, sensor)
    orders = [list(range(12)), [], []]
    state, tours, result = _repaired(mission, orders)
    balanced = rebalance(mission, orders, state, tours, result, _pass(mission),
                         Stop(iterations=100))
    assert balanced.result.ok
    assert balanced.result.mission_time <= result.mission_time
    assert sorted(j for order in balanced.orders for j in order) == list(range(12))
    assert (balanced.moves > 0) == (balanced.result.mission_time < result.mission_time)
    # Ended for want of a helpful move, it is what any larger budget gives (the planner's
    # memo reuses it); cut by its budget, a larger one may go further, never back.
    larger = rebalance(mission, orders, state, tours, result, _pass(mission),
                       Stop(iterations=100), trials=2 * 24)
    if not balanced.budget_limited:
        assert larger.orders == balanced.orders
    assert larger.result.mission_time <= balanced.result.mission_time


def test_the_planner_keeps_a_rebalanced_plan_only_verified_and_faster(monkeypatch):
    """On 200 targets in one dense field (suite f's dense200 #0), two iterations already end
    in a rebalanced plan: it verifies on its own, says which stage made it, and beats the
    same search without rebalancing."""
    from benchmarks.regimes_suite import family_mission
    from tourplan.planner import pipeline
    from tourplan.verification import verify

    mission = family_mission("dense200", 0)
    balanced = plan(mission, iterations=2, seed=0)
    assert balanced.solver.stage == "rebalance"
    again = verify(mission, balanced.paths)
    assert again.ok and again.mission_time == pytest.approx(balanced.mission_time)
    monkeypatch.setattr(pipeline, "REBALANCE_TRIALS", 0)
    routed = plan(mission, iterations=2, seed=0)
    assert routed.solver.stage == "refine-and-repair"
    assert balanced.mission_time < routed.mission_time


def _crossed_stretches(free: bool) -> tuple[Mission, list[list[int]]]:
    """Each vehicle first serves the target beside its own base, then three beside the other's
    base (which it crosses the field to reach): only exchanging the two stretches helps."""
    near_a = [(10.0, 5.0), (12.0, 15.0), (5.0, 20.0)]
    near_b = [(90.0, 5.0), (88.0, 15.0), (95.0, 20.0)]
    targets = (Target("a0", 5.0, 5.0, k=2.0, info=1.0), Target("b0", 95.0, 5.0, k=2.0, info=1.0),
               *(Target(f"na{i}", x, y, k=2.0, info=1.0) for i, (x, y) in enumerate(near_a)),
               *(Target(f"nb{i}", x, y, k=2.0, info=1.0) for i, (x, y) in enumerate(near_b)))
    fleet = (Vehicle("a", 0.0, 0.0, speed=1.0, bandwidth=1.0, end=None if free else (0.0, 0.0)),
             Vehicle("b", 100.0, 0.0, speed=1.0, bandwidth=1.0,
                     end=None if free else (100.0, 0.0)))
    return Mission(targets, fleet, Sensor.LOW_SNR), [[0, 5, 6, 7], [1, 2, 3, 4]]


@pytest.mark.parametrize("free", [False, True])
def test_crossed_stretches_are_exchanged_whole(free):
    """A tail exchange (2-opt*) gives each vehicle the stretch beside its base and the plan
    still verifies. With free ends no single move or chain pays off (measured: the test
    fails without exchanges); with fixed ends chains get there too, in more trials."""
    mission, orders = _crossed_stretches(free)
    state, tours, result = _repaired(mission, orders)
    balanced = rebalance(mission, orders, state, tours, result, _pass(mission),
                         Stop(iterations=30))
    assert balanced.result.ok and balanced.moves >= 1
    assert sorted(balanced.orders[0]) == [0, 2, 3, 4] and sorted(balanced.orders[1]) == [1, 5, 6, 7]
    assert balanced.result.mission_time < 0.6 * result.mission_time


def test_estimated_lengths_are_those_of_the_exchanged_routes():
    """The estimate's centre lengths for every pair of cuts equal the lengths of the routes
    the exchange makes, tails and heads, fixed and free ends alike (cuts a free end never
    takes are left out)."""
    from tourplan.planner.rebalance import _heads, _Route, _stops, _tails
    from tourplan.verification import path_length

    for free in (False, True):
        mission, orders = _crossed_stretches(free)
        state = initial_state(mission, _pass(mission), None)
        mine, theirs = (_Route(mission, v, orders[v], state) for v in (0, 1))
        grids = {_tails: (mine.joined(theirs), theirs.joined(mine).T),
                 _heads: (mine.headed(theirs).T, theirs.headed(mine))}
        for exchanged, (ours, others) in grids.items():
            for i in range(len(orders[0]) + (0 if free else 1)):
                for k in range(len(orders[1]) + (0 if free else 1)):
                    move = exchanged(orders, 0, i, 1, k)
                    assert ours[i, k] == pytest.approx(path_length(_stops(mission, 0, move[0])))
                    assert others[i, k] == pytest.approx(
                        path_length(_stops(mission, 1, move[1])))


def test_a_loitered_target_moves_to_an_idle_vehicle_on_its_own_circle():
    """Loiters go to the vehicle that flies them fastest, whatever its load: here a, which
    also serves two targets near its base, while c, idle beside the loitered target, would
    loiter on its wider turning circle. Moved with its loiter, re-sized for c's circle and
    gain, the target leaves a far earlier, and c's empty free-end route takes it."""
    targets = (Target("t0", 10.0, 0.0, k=2.0, info=1.0),
               Target("t1", 0.0, 10.0, k=2.0, info=1.0),
               Target("loiter", 100.0, 0.0, k=1.0, info=20.0))
    fleet = (Vehicle("a", 0.0, 0.0, speed=1.0, bandwidth=1.0, end=(0.0, 0.0)),
             Vehicle("c", 104.0, 0.0, speed=1.0, bandwidth=1.0, turn_radius=3.0))
    mission = Mission(targets, fleet, Sensor.SHANNON)
    orders = [[0, 2, 1], []]
    pass_radii = _pass(mission)
    state = initial_state(mission, pass_radii, None)
    assign_loiters(mission, orders, state, None)
    assert orders == [[0, 2, 1], []] and state.loiter_sweep[2] > 0  # a flies it fastest
    assert state.loiter_radius[2] == pytest.approx(0.5)  # on a's circle, k / 2
    tours, result = refine_and_verify(mission, orders, state)
    while not result.satisfied.all():
        repair(mission, state, result, pass_radii)
        tours, result = refine_and_verify(mission, orders, state)
    balanced = rebalance(mission, orders, state, tours, result, pass_radii,
                         Stop(iterations=10))
    assert balanced.orders == [[0, 1], [2]] and balanced.result.ok
    assert balanced.state.loiter_radius[2] == 3.0 and balanced.state.loiter_sweep[2] > 0
    assert balanced.result.mission_time < 0.5 * result.mission_time


def test_a_move_the_estimate_puts_past_t_f_is_still_tried():
    """suite f's loiters_mixed #21 as the planner routed it: drone a ends last with loitered
    t4, 10 m from t2, the last target of drone b's route. On centre distances b has no time
    for t4's loiter, but b's pass at t2 already collects most of it; and b has time once
    the idle slow vehicle takes t6 (one pass straight through nearly satisfies it). The
    chain is tried though the estimate's best chain for t4 is another one, and the plan
    verifies about 10 % faster (48.35 -> 43.22 s at 200 iterations in the planner)."""
    from benchmarks.regimes_suite import family_mission

    mission = family_mission("loiters_mixed", 21)
    orders = [[7, 5, 3, 4], [6, 0, 1, 2], []]
    state, tours, result = _repaired(mission, orders)
    balanced = rebalance(mission, orders, state, tours, result, _pass(mission),
                         Stop(iterations=100), loiter_radius=None)
    assert balanced.result.ok
    assert balanced.result.mission_time < 0.95 * result.mission_time
    assert 4 in balanced.orders[1] and 6 in balanced.orders[2]
