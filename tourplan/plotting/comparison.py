"""The planner's plan and the baseline's in one picture (matplotlib only when one is drawn).

Both plans share the mission, so they are drawn on one set of axes: the baseline as a full
plan (disks, targets, its paths), the planner's paths over it, dashed. The window holds every
path and every disk whole, so that no disk is cut off at the edge. No backend is chosen here:
`save_comparison_picture` draws on a bare `matplotlib.figure.Figure`, which needs none.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..baseline import Comparison
    from ..tours import Plan

__all__ = ["plot_comparison", "save_comparison_picture"]


def _window(comparison: Comparison) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corners holding every path point and every disk."""
    plans = (comparison.planner, comparison.baseline)
    positions = comparison.baseline.mission.positions
    radii = np.zeros(len(positions))
    for plan in plans:
        if plan.disk_radii is not None:
            radii = np.maximum(radii, np.asarray(plan.disk_radii, dtype=float))
    points = np.vstack([t.points for p in plans for t in p.tours]
                       + [positions - radii[:, None], positions + radii[:, None]])
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * max(float((high - low).max()), 1e-9)
    return low - pad, high + pad


def _verdict(plan: Plan) -> str:
    return "verified" if plan.ok else "NOT verified"


def plot_comparison(comparison: Comparison, ax: Axes | None = None) -> Axes:
    """The baseline's plan with the planner's paths over it (dashed), titled with both
    verified t_f and wall times."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from .plan import plot_plan

    if ax is None:
        ax = Figure(figsize=(10, 7.5)).add_subplot()
    baseline, planner = comparison.baseline, comparison.planner
    plot_plan(baseline, ax)
    legend = ax.get_legend()
    handles = list(legend.legend_handles) if legend is not None else []
    for tour in planner.tours:
        ax.plot(tour.points[:, 0], tour.points[:, 1], color="black", linestyle="--",
                linewidth=0.9, alpha=0.7, zorder=2)
    handles.append(Line2D([], [], color="black", linestyle="--", label="planner's paths"))
    # Outside the map, as on the plan's picture: inside, it covered paths of long missions.
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              framealpha=0.85, borderaxespad=0.0)
    low, high = _window(comparison)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_title(f"baseline t_f = {baseline.mission_time:.5g} s ({_verdict(baseline)}, "
                 f"{comparison.baseline_wall_time:.3g} s wall); planner t_f = "
                 f"{planner.mission_time:.5g} s ({_verdict(planner)}, "
                 f"{comparison.planner_wall_time:.3g} s wall)", fontsize=9)
    return ax


def save_comparison_picture(comparison: Comparison, path: str | Path) -> None:
    """plot_comparison into a PNG file."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 7.5))
    plot_comparison(comparison, figure.add_subplot())
    figure.tight_layout()
    figure.savefig(path, dpi=120)
