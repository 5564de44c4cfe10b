"""The planner's settings: validated once, turned into one budget, recorded as used."""

from __future__ import annotations

import pytest

from tourplan.planner import PlannerParams


def test_iterations_replace_the_clock():
    """With iterations the run's Stop never reads the clock; without, it is the time limit."""
    assert not PlannerParams(iterations=5, time_limit=0.1).stop().clocked
    stop = PlannerParams(time_limit=3.0).stop()
    assert stop.clocked and stop.seconds == 3.0 and stop.iterations is None


@pytest.mark.parametrize("bad", [{"time_limit": 0}, {"time_limit": float("nan")},
                                 {"iterations": 0}, {"iterations": 2.5}, {"seed": 1.5},
                                 {"loiter_radius": -1.0}, {"time_limit": "10"},
                                 {"polish": 1}])
def test_bad_settings_are_refused(bad):
    """A setting that cannot run is a ValueError naming it."""
    with pytest.raises(ValueError, match=next(iter(bad))):
        PlannerParams(**bad)


def test_settings_are_recorded_as_given():
    """to_dict is what plan.json's solver block carries."""
    assert PlannerParams(seed=3, iterations=7).to_dict() == {
        "time_limit": 10.0, "iterations": 7, "seed": 3, "loiter_radius": None,
        "keep_best_on_interrupt": False, "polish": True}


def test_params_and_keywords_do_not_mix(two_targets):
    """plan(mission, params, time_limit=...) is ambiguous, so it is refused."""
    from tourplan import plan

    with pytest.raises(TypeError):
        plan(two_targets, PlannerParams(), time_limit=1.0)
