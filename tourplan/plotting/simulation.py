"""Pictures of a simulation: estimate errors over time, the flown paths, the t_f histogram.

Each function draws on the Axes it is given (or on a new `matplotlib.figure.Figure`) and
returns them; none uses pyplot or picks a backend, so they work in notebooks and scripts
alike, and saving needs no display.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator

from ..estimation import QUANTITIES
from ..mission import Mission
from ..simulate import MonteCarloResult, RunResult

__all__ = ["plot_estimates", "plot_paths", "plot_mission_times", "save_simulation_pictures"]

_LABELS = {"z": "Z (target state)", "x": "A (x position), m", "y": "B (y position), m",
           "k": "k (visibility)"}


def plot_estimates(run: RunResult, mission: Mission, ax: Sequence[Axes] | None = None
                   ) -> list[Axes]:
    """Estimate minus truth with 2-sigma bands over time: one panel per quantity (Z, A, B, k),
    on the four Axes of `ax` or on a new figure's."""
    axes = list(Figure(figsize=(8, 10)).subplots(4, 1, sharex=True) if ax is None else ax)
    if len(axes) != len(QUANTITIES):
        raise ValueError(f"plot_estimates draws {len(QUANTITIES)} panels, got {len(axes)} Axes")
    for q, (panel, quantity) in enumerate(zip(axes, QUANTITIES, strict=True)):
        for j, target in enumerate(mission.targets):
            error = run.history_mean[:, j, q] - run.truth[j, q]
            band = 2.0 * np.sqrt(run.history_variance[:, j, q])
            (line,) = panel.plot(run.history_times, error, lw=1, label=target.id)
            panel.fill_between(run.history_times, -band, band, color=line.get_color(),
                               alpha=0.12)
        panel.axhline(0.0, color="k", lw=0.5)
        panel.set_ylabel(f"error in {_LABELS[quantity]}")
    axes[0].set_title("Estimate - truth, with 2-sigma bands (run 0)")
    axes[-1].set_xlabel("t, s")
    if len(mission.targets) <= 12:
        axes[0].legend(fontsize="small", ncol=4)
    return axes


def plot_paths(run: RunResult, mission: Mission, ax: Axes | None = None) -> Axes:
    """Flown paths, prior and final estimates and the true targets (red: short of their
    requirement), with 2-sigma circles around the final position estimates."""
    ax = Figure(figsize=(8, 7)).subplots() if ax is None else ax
    for vehicle_id, points in run.paths.items():
        ax.plot(points[:, 0], points[:, 1], lw=1.2, label=f"path {vehicle_id}")
    ax.scatter(mission.positions[:, 0], mission.positions[:, 1], marker="x", c="grey",
               label="prior estimate")
    ax.scatter(run.estimate[:, 1], run.estimate[:, 2], marker="+", c="tab:blue", s=60,
               label="final estimate")
    colours = np.where(run.verification.satisfied, "tab:green", "tab:red")
    ax.scatter(run.truth[:, 1], run.truth[:, 2], marker="o", facecolors="none",
               edgecolors=colours, s=50, label="true target (red: short)")
    radius = 2.0 * np.sqrt(0.5 * (run.variance[:, 1] + run.variance[:, 2]))
    for j, target in enumerate(mission.targets):
        if radius[j] > 0:
            ax.add_patch(Circle(run.estimate[j, 1:3], radius[j], fill=False, lw=0.5,
                                color="tab:blue"))
        ax.annotate(target.id, run.truth[j, 1:3], fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_title(f"Simulated mission (run 0): t_f = {run.mission_time:.1f} s, "
                 f"{int(run.verification.satisfied.sum())}/{len(mission.targets)} satisfied")
    ax.legend(fontsize="small")
    return ax


def plot_mission_times(result: MonteCarloResult, ax: Axes | None = None) -> Axes:
    """The t_f distribution over the runs (a count of runs per bin: whole numbers on the
    y axis), with the planned t_f and the 95th percentile."""
    ax = Figure(figsize=(7, 4)).subplots() if ax is None else ax
    times = result.mission_times
    ax.hist(times, bins=max(5, min(40, len(times) // 3)), color="tab:blue", alpha=0.7)
    planned = result.settings.get("planned_mission_time")
    if planned is not None:
        ax.axvline(planned, color="k", ls="--", label=f"planned t_f {planned:.1f} s")
    ax.axvline(np.percentile(times, 95), color="tab:red", ls=":", label="95th percentile")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("t_f, s")
    ax.set_ylabel("runs")
    ax.set_title(f"{len(times)} runs: success rate {100 * result.success_rate:.1f} %")
    ax.legend()
    return ax


def save_simulation_pictures(result: MonteCarloResult, folder: str | Path) -> None:
    """estimates.png, paths.png (both of the first run) and mission_times.png into `folder`."""
    folder, first = Path(folder), result.runs[0]
    estimates, paths, times = Figure(figsize=(8, 10)), Figure(figsize=(8, 7)), Figure(
        figsize=(7, 4))
    plot_estimates(first, result.mission, estimates.subplots(4, 1, sharex=True))
    plot_paths(first, result.mission, paths.subplots())
    plot_mission_times(result, times.subplots())
    for figure, name in ((estimates, "estimates.png"), (paths, "paths.png"),
                         (times, "mission_times.png")):
        figure.tight_layout()
        figure.savefig(folder / name, dpi=110)
