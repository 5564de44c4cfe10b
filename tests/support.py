"""Checks that several test modules share."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tourplan import Mission
from tourplan.bounds import lower_bound
from tourplan.geometry import visibility_disks
from tourplan.planner import PlannerParams
from tourplan.planner.callbacks import PlanCallbacks
from tourplan.planner.pipeline import _search
from tourplan.stop import Deadline
from tourplan.verification import verify

__all__ = ["check_plan", "plan_until_tick"]


def plan_until_tick(mission: Mission, ticks: int):
    """The plan of a run whose time limit is `ticks` readings of a counter clock: where the
    deadline cuts the search is then exact, the same on any machine."""
    counter = itertools.count()
    deadline = Deadline(ticks, clock=lambda: float(next(counter)))
    return _search(mission, PlannerParams(), PlanCallbacks(), lower_bound(mission),
                   visibility_disks(mission), deadline)


def check_plan(mission: Mission, result) -> None:
    """The plan's promises, re-derived from its points by the integrator."""
    paths = {tour.vehicle_id: np.asarray(tour.points) for tour in result.tours}
    assert set(paths) <= set(mission.vehicle_index)
    scale = mission.scale
    for vehicle in mission.vehicles:
        points = paths.get(vehicle.id)
        if points is None:  # an unused vehicle stays where it is: it must not need an end
            assert vehicle.end is None or np.hypot(vehicle.x - vehicle.end[0],
                                                   vehicle.y - vehicle.end[1]) == 0
            continue
        assert np.all(np.isfinite(points))
        assert tuple(points[0]) == vehicle.start
        if vehicle.end is not None:
            assert np.hypot(*(points[-1] - np.asarray(vehicle.end))) <= 1e-9 * scale
    again = verify(mission, paths)
    assert again.ok, again.end_errors
    assert list(again.target_ids) == [t.id for t in mission.targets]  # nothing dropped
    assert np.all(again.collected >= again.required * (1 - 1e-6))
    assert result.verification.ok and result.mission_time == pytest.approx(again.mission_time)
    served = [tid for tour in result.tours for tid in tour.target_ids]
    assert set(served) <= set(mission.target_index)
