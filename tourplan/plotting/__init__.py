"""Pictures of plans (matplotlib is imported here only, and only when a picture is made)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files, never a window: works on machines without a display

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch  # noqa: E402

from ..tours import Plan  # noqa: E402

__all__ = ["plot_plan", "save_plan_picture"]


def plot_plan(plan: Plan, ax: Axes | None = None, *, title: str | None = None) -> Axes:
    """Targets (by cluster; unsatisfied ones marked), visibility disks, paths per vehicle with
    their starts and ends, and a legend: enough to brief a mission with."""
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 7))
    mission = plan.mission
    positions = mission.positions
    colours = plt.get_cmap("tab10")
    clusters = list(plan.clusters) or [-1] * len(mission.targets)
    sizes = {c: clusters.count(c) for c in set(clusters)}
    if plan.disk_radii is not None:
        patches = [Circle(tuple(p), r) for p, r in zip(positions, plan.disk_radii, strict=True)
                   if r > 0]
        ax.add_collection(PatchCollection(patches, facecolor="tab:blue", alpha=0.12,
                                          edgecolor="tab:blue", linewidth=0.5))
    clustered = [i for i, c in enumerate(clusters) if sizes[c] > 1]
    isolated = [i for i, c in enumerate(clusters) if sizes[c] == 1]
    if clustered:
        ax.scatter(positions[clustered, 0], positions[clustered, 1], s=18, marker="o",
                   c=[clusters[i] for i in clustered], cmap="Dark2", zorder=3)
    if isolated:
        ax.scatter(positions[isolated, 0], positions[isolated, 1], s=18, marker="^",
                   color="black", zorder=3)
    short = ~plan.verification.satisfied
    if short.any():
        ax.scatter(positions[short, 0], positions[short, 1], s=90, facecolors="none",
                   edgecolors="red", linewidths=1.5, zorder=4)
    if len(mission.targets) <= 40:
        for target in mission.targets:
            ax.annotate(target.id, (target.x, target.y), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
    handles = []
    times = dict(zip(plan.verification.vehicle_ids, plan.verification.path_times, strict=True))
    for i, tour in enumerate(plan.tours):
        colour = colours(i % 10)
        ax.plot(tour.points[:, 0], tour.points[:, 1], color=colour, linewidth=1.4, zorder=2)
        ax.plot(*tour.points[0], marker="s", color=colour, markersize=7, zorder=5)
        ax.plot(*tour.points[-1], marker="X", color=colour, markersize=7, zorder=5)
        handles.append(Line2D([], [], color=colour,
                              label=f"{tour.vehicle_id}: {times[tour.vehicle_id]:.4g} s"))
    handles += [
        Patch(facecolor="tab:blue", alpha=0.25, label="visibility disk"),
        Line2D([], [], marker="o", linestyle="", color="tab:green", label="clustered target"),
        Line2D([], [], marker="^", linestyle="", color="black", label="isolated target"),
        Line2D([], [], marker="s", linestyle="", color="grey", label="start"),
        Line2D([], [], marker="X", linestyle="", color="grey", label="end"),
    ]
    if short.any():
        handles.append(Line2D([], [], marker="o", linestyle="", markerfacecolor="none",
                              markeredgecolor="red", label="NOT satisfied"))
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.85)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    satisfied = int(plan.verification.satisfied.sum())
    ax.set_title(title or f"{mission.name}: t_f = {plan.mission_time:.5g} s, "
                 f"{satisfied}/{len(mission.targets)} targets satisfied ({mission.sensor})")
    ax.grid(True, linewidth=0.3, alpha=0.5)
    return ax


def save_plan_picture(plan: Plan, path: str | Path, *, title: str | None = None) -> None:
    """plot_plan into a PNG file."""
    fig, ax = plt.subplots(figsize=(9, 7))
    try:
        plot_plan(plan, ax, title=title)
        fig.tight_layout()
        fig.savefig(path, dpi=130)
    finally:
        plt.close(fig)
