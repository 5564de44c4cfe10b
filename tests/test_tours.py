"""Plans and tours: frozen points, the verified t_f, and how a plan shows itself."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from tourplan import Mission, Plan, Sensor, Target, Tour, Vehicle
from tourplan.tours import make_plan


def _plan() -> Plan:
    mission = Mission((Target("a", 10, 2, k=2.0, info=0.5),),
                      (Vehicle("v", 0, 0, 2.0, 1.5),), Sensor.LOW_SNR)
    return make_plan(mission, [Tour("v", [[0, 0], [10, 2]], ("a",))])


def test_tour_points_are_read_only():
    """A tour's polyline cannot be changed behind its verification's back."""
    tour = Tour("v", [[0, 0], [3, 4]])
    with pytest.raises(ValueError):
        tour.points[0, 0] = 1.0


def test_make_plan_verifies_the_points_it_is_given():
    """mission_time is the integrator's: the path's length over the speed."""
    result = _plan()
    assert result.ok and result.mission_time == pytest.approx(np.hypot(10, 2) / 2.0)
    assert set(result.paths) == {"v"}


def test_plan_shows_itself_in_a_notebook_and_a_shell():
    """repr names t_f and the satisfied count; the HTML view has a row per vehicle."""
    result = _plan()
    assert "t_f = 5.09902 s" in repr(result) and "1/1 targets satisfied" in repr(result)
    html = result._repr_html_()
    assert "<table>" in html and "<td>v</td>" in html and "<td>a</td>" in html


def test_plan_plot_draws_on_the_given_axes():
    """plan.plot(ax) is plot_plan on that Axes."""
    ax = Figure().subplots()
    assert _plan().plot(ax) is ax and ax.lines
