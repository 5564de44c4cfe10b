"""The frozen, validated mission: targets, vehicles, requirements and derived views."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan import InputError, Mission, Sensor, Target, Vehicle


def test_a_requirement_from_variances_is_the_information_gained():
    """I = 1/p_final - 1/p0 (the paper's Section III), and the final variance comes back."""
    target = Target.from_variances("a", 0, 0, k=1.0, p0=4.0, p_final=0.5)
    assert target.info == pytest.approx(2.0 - 0.25)
    assert target.final_variance(target.info) == pytest.approx(0.5)


def test_views_are_read_only_and_in_mission_order():
    """positions, visibility and required follow the targets and cannot be written to."""
    mission = Mission((Target("a", 1, 2, k=3.0, info=4.0), Target("b", 5, 6, k=7.0, info=8.0)),
                      (Vehicle("v", 0, 0, 2.0, 1.0),))
    assert mission.positions.tolist() == [[1, 2], [5, 6]]
    assert mission.visibility.tolist() == [3.0, 7.0] and mission.required.tolist() == [4.0, 8.0]
    with pytest.raises(ValueError):
        mission.positions[0, 0] = 9.0
    assert mission.target_index == {"a": 0, "b": 1} and mission.vehicle_index == {"v": 0}


def test_replace_revalidates_and_refuses_unknown_fields():
    """replace() builds a new mission through the same checks."""
    mission = Mission((Target("a", 1, 2, k=3.0, info=4.0),), (Vehicle("v", 0, 0, 2.0, 1.0),))
    assert mission.replace(sensor="shannon").sensor is Sensor.SHANNON
    with pytest.raises(InputError, match="duplicate target id"):
        mission.replace(targets=mission.targets * 2)
    with pytest.raises(TypeError):
        mission.replace(colour="red")


@pytest.mark.parametrize("speed, bandwidth", [(1e-9, 1e300), (1e300, 1e-300)])
def test_a_gain_that_leaves_float64_is_refused(speed, bandwidth):
    """w / V beyond 1e+-100 is a unit mistake whose rates would overflow: an InputError on
    the bandwidth column, not a crash later in the planner."""
    with pytest.raises(InputError, match="bandwidth / speed") as caught:
        Vehicle("v", 0, 0, speed=speed, bandwidth=bandwidth)
    assert caught.value.column == "bandwidth"


def test_vehicle_gain_is_bandwidth_over_speed():
    """gain = w / V, information per metre flown per unit of the integrand."""
    assert Vehicle("v", 0, 0, speed=4.0, bandwidth=2.0).gain == 0.5
    assert np.isfinite(Vehicle("v", 0, 0, speed=1e-9, bandwidth=1e-9).gain)
