"""BaselineParams: validated once, recorded as it is."""

from __future__ import annotations

import dataclasses
import json

import pytest

from tourplan import InputError
from tourplan.baseline import BaselineParams, solve_baseline


def test_bad_settings_are_input_errors(two_targets):
    """Grids that are too coarse and zero starts without a warm start are refused."""
    with pytest.raises(InputError, match="nodes"):
        solve_baseline(two_targets, params=BaselineParams(nodes=2))
    with pytest.raises(InputError, match="starts"):
        solve_baseline(two_targets, params=BaselineParams(starts=0))


@pytest.mark.parametrize(("settings", "name"), [
    ({"nodes": 4.5}, "nodes"), ({"starts": -1}, "starts"), ({"max_iterations": 0},
                                                             "max_iterations"),
    ({"seed": True}, "seed"), ({"solve_time_limit": 0.0}, "solve_time_limit"),
    ({"time_limit": float("inf")}, "time_limit"), ({"refine": 1}, "refine"),
    ({"cold": "no"}, "cold")])
def test_each_bad_field_is_named(settings, name):
    """Every field is checked when the params are made, and the message names it."""
    with pytest.raises(InputError, match=name):
        BaselineParams(**settings)


def test_unknown_settings_are_refused():
    """A misspelt setting is an error, not silently ignored."""
    with pytest.raises(TypeError):
        BaselineParams(node=40)  # type: ignore[call-arg]


def test_params_are_recorded_as_json():
    """asdict of the params is plain JSON (it goes into plan.json)."""
    params = BaselineParams(nodes=30, time_limit=12.5)
    assert json.loads(json.dumps(dataclasses.asdict(params)))["time_limit"] == 12.5


def test_a_cold_baseline_takes_no_warm_start(two_targets):
    """cold=True with an initial plan is a contradiction, refused before any solve."""
    from tourplan.planner import plan as planner

    planned = planner(two_targets, iterations=20, seed=0)
    with pytest.raises(InputError, match="cold"):
        solve_baseline(two_targets, params=BaselineParams(cold=True), initial=planned)
