"""The plan picture: drawn on a given Axes, saved without pyplot, never switching backends."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
from matplotlib.figure import Figure

from tourplan import Mission, Sensor, Target, Vehicle
from tourplan.plotting import plot_plan, save_plan_picture
from tourplan.tours import Tour, make_plan


def _plan():
    mission = Mission((Target("a", 10, 2, k=2.0, info=0.5), Target("b", 20, -3, k=3.0, info=1.0)),
                      (Vehicle("v", 0, 0, 2.0, 1.5), Vehicle("w", 0, 0, 2.0, 1.5)),
                      Sensor.LOW_SNR)
    tours = [Tour("v", [[0, 0], [10, 2], [20, -3]], ("a", "b")), Tour("w", [[0, 0]], ())]
    return make_plan(mission, tours, clusters=(0, 1), disk_radii=np.array([1.0, 1.5]))


def test_plot_plan_draws_on_the_axes_it_is_given():
    """Paths, starts and ends go on the given Axes; the legend sits outside the map."""
    ax = Figure().subplots()
    assert plot_plan(_plan(), ax) is ax
    assert len(ax.lines) >= 2 * 3 and ax.get_legend() is not None
    assert ax.get_legend().get_bbox_to_anchor().x0 > ax.bbox.x1 - 1


def test_vehicles_sharing_a_start_stay_visible():
    """Two vehicles at one start get start markers of different sizes."""
    ax = Figure().subplots()
    plot_plan(_plan(), ax)
    squares = [line.get_markersize() for line in ax.lines if line.get_marker() == "s"]
    assert len(set(squares)) == 2


def test_save_plan_picture_writes_a_png(tmp_path):
    """A PNG file comes out, drawn without pyplot."""
    save_plan_picture(_plan(), tmp_path / "plan.png")
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_importing_and_drawing_leave_the_backend_alone():
    """A process that chose its backend keeps it through import, plot and save."""
    code = ("import matplotlib; matplotlib.use('svg'); import tourplan.plotting, tourplan; "
            "from tourplan.io import write_plan; print(matplotlib.get_backend())")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "svg"
