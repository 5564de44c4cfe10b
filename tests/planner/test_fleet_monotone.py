"""One more vehicle never makes the plan slower: a slow, turn-limited vehicle added to two
fast ones (the regimes suite's loiters_mixed family, where it used to cost 15-35 % of t_f)."""

from __future__ import annotations

import pytest

from benchmarks.regimes_suite import family_mission
from tourplan import plan


@pytest.mark.parametrize("index", [0, 1])
def test_an_extra_slow_vehicle_does_not_slow_the_mission(index):
    """With an iteration budget (deterministic), the three-vehicle plan is at least as fast
    as the plan of the two fast vehicles alone, and verified."""
    mission = family_mission("loiters_mixed", index)
    # The slow vehicle listed first, so that leaving it idle must keep the fleet's order.
    fleet_of_three = mission.replace(vehicles=mission.vehicles[2:] + mission.vehicles[:2])
    fleet_of_two = fleet_of_three.replace(
        vehicles=tuple(v for v in fleet_of_three.vehicles if v.id != "slow"))
    three = plan(fleet_of_three, iterations=20, seed=0)
    two = plan(fleet_of_two, iterations=20, seed=0)
    assert three.verification.ok and two.verification.ok
    assert three.mission_time <= two.mission_time * (1 + 1e-9)
    # The tours stay in the fleet's order (the polish and the writers pair them so).
    assert [t.vehicle_id for t in three.tours] == [v.id for v in fleet_of_three.vehicles]
