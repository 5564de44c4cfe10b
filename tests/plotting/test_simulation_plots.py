"""The simulation's pictures: drawn on given Axes or a new Figure, never through pyplot."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from tourplan import Mission, Target, Vehicle
from tourplan.plotting.simulation import plot_estimates, plot_mission_times, plot_paths
from tourplan.simulate import default_planner, simulate


@pytest.fixture(scope="module")
def result():
    """Three short runs of one vehicle and two targets of uncertain position."""
    mission = Mission((Target("a", 60.0, 10.0, k=8.0, info=1.0, sigma_pos=2.0),
                       Target("b", 120.0, -10.0, k=8.0, info=1.0, sigma_pos=2.0)),
                      (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0),))
    return simulate(mission, runs=3, seed=4, planner=default_planner(iterations=10))


def test_plots_draw_on_the_axes_they_are_given(result):
    """Each plot returns the Axes it drew on: four estimate panels, one line per vehicle
    path, one histogram."""
    figure = Figure()
    panels = figure.subplots(4, 1)
    assert plot_estimates(result.runs[0], result.mission, panels) == list(panels)
    assert all(len(panel.lines) == 1 + len(result.mission.targets) for panel in panels)
    ax = figure.subplots()
    assert plot_paths(result.runs[0], result.mission, ax) is ax
    assert [line.get_label() for line in ax.lines] == ["path v"]
    assert plot_mission_times(result, Figure().subplots()).get_ylabel() == "runs"


def test_plots_make_their_own_figure_without_pyplot(result):
    """With ax=None each plot draws on a new Figure that pyplot does not manage."""
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    axes = [*plot_estimates(result.runs[0], result.mission), plot_paths(result.runs[0],
            result.mission), plot_mission_times(result)]
    assert all(isinstance(ax.figure, Figure) for ax in axes)
    assert plt.get_fignums() == before


def test_mission_times_counts_runs_in_whole_numbers(result):
    """The histogram's y ticks are whole numbers (runs are counted, not measured)."""
    ax = plot_mission_times(result)
    ticks = ax.yaxis.get_major_locator().tick_values(*ax.get_ylim())
    assert np.array_equal(ticks, np.round(ticks))


def test_plot_estimates_wants_four_axes(result):
    """Fewer Axes than quantities is a ValueError, not a half-drawn figure."""
    with pytest.raises(ValueError, match="4 panels"):
        plot_estimates(result.runs[0], result.mission, Figure().subplots(2, 1))
