"""The search's lanes (`pipeline._trajectory`): which ones the race stops continuing, and
where the short restarts begin."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from tourplan import Mission, Sensor, Target, Vehicle, plan
from tourplan.geometry import visibility_disks
from tourplan.planner import pipeline
from tourplan.planner.loiters import initial_state
from tourplan.planner.pipeline import _IDLE_MARGIN, _RACE_MARGIN, _Lane, _retire_slow_lanes
from tourplan.routing import solve_routing


def _lanes() -> list[_Lane]:
    rng = np.random.default_rng(3)
    targets = tuple(Target(f"t{i}", *rng.uniform(0, 100, 2), k=4.0, info=1.0)
                    for i in range(6))
    fleet = (Vehicle("a", 0.0, 0.0, 2.0, 1.0), Vehicle("b", 0.0, 0.0, 2.0, 1.0))
    mission = Mission(targets, fleet, Sensor.LOW_SNR)
    radii = visibility_disks(mission).radii
    state = initial_state(mission, radii, None)
    lanes = [_Lane(mission, shrink, state, radii) for shrink in (1.0, 0.6, 0.0)]
    alone = mission.replace(vehicles=fleet[:1])
    lanes.append(_Lane(alone, 0.6, initial_state(alone, radii, None), radii, idle=fleet[1]))
    return lanes


def test_the_lane_of_the_fastest_plan_goes_on_whatever_its_last_plan():
    """The lane that found the fastest routed plan is continued even when its last rung
    ended slower than the margin allows (routing on a proxy can do that); a lane that never
    found it is retired for the same lag, one within the margin is not."""
    lanes = _lanes()
    best = SimpleNamespace(mission_time=10.0)
    lanes[0].latest = 10.0 * (1 + 2 * _RACE_MARGIN)  # found the best plan, slower since
    lanes[1].latest = 10.0 * (1 + 2 * _RACE_MARGIN)
    lanes[2].latest = 10.0 * (1 + 0.5 * _RACE_MARGIN)
    lanes[3].latest = 10.0 * (1 + 0.5 * _IDLE_MARGIN)
    _retire_slow_lanes(lanes, (best, lanes[0], None))
    assert [lane.retired for lane in lanes] == [False, True, False, False]


def test_an_idle_trial_far_slower_than_the_fleet_is_retired():
    """An idle trial (the fleet without one vehicle) is kept while it might still beat the
    fleet's plan, and retired once it is more than _IDLE_MARGIN slower."""
    lanes = _lanes()
    best = SimpleNamespace(mission_time=10.0)
    for lane in lanes[:3]:
        lane.latest = 10.0
    lanes[3].latest = 10.0 * (1 + 2 * _IDLE_MARGIN)
    _retire_slow_lanes(lanes, (best, lanes[0], None))
    assert [lane.retired for lane in lanes] == [False, False, False, True]


def test_restarts_above_the_short_rung_begin_apart(monkeypatch):
    """Up to rung _SHORT the restarts start from OR-Tools' first solution (the same for
    every seed); above it every restart, and each short restart with a seed of its own,
    starts from a shuffled insertion of its seed. Continued lanes are never reshuffled."""
    calls = []

    def spy(problem, *, stop, seed=0, start=None, shuffled=False):
        calls.append((seed, start is None, shuffled))
        return solve_routing(problem, stop=stop, seed=seed, start=start, shuffled=shuffled)

    monkeypatch.setattr(pipeline, "solve_routing", spy)
    rng = np.random.default_rng(11)
    targets = tuple(Target(f"t{i}", *rng.uniform(0, 300, 2), k=2.0, info=1.0)
                    for i in range(16))
    fleet = (Vehicle("a", 0.0, 0.0, 8.0, 1.0), Vehicle("b", 10.0, 0.0, 18.0, 1.0))
    above = 2 * pipeline._SHORT
    plan(Mission(targets, fleet, Sensor.LOW_SNR), iterations=above, polish=False, seed=4)
    lanes = len(pipeline._COST_SHRINKS)
    assert all(fresh and not shuffled for _, fresh, shuffled in calls[:lanes])
    at_short = [shuffled for seed, fresh, shuffled in calls
                if fresh and seed == hash((4, pipeline._SHORT))]
    assert at_short == [False] * lanes
    restarts = [shuffled for seed, fresh, shuffled in calls if fresh and seed == hash((4, above))]
    assert restarts == [True] * lanes
    draws = [seed for seed, fresh, shuffled in calls if fresh and shuffled
             and seed != hash((4, above))]
    assert sorted(draws) == sorted(hash((4, above, k))
                                   for k in range(1, 1 + pipeline._SHORT_PER_TEN * above // 10))
    assert not any(shuffled for _, fresh, shuffled in calls if not fresh)
