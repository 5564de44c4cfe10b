"""Pictures: one function per picture, each drawing on a given matplotlib Axes (`ax=None`
draws on the current figure). Nothing here chooses matplotlib's backend: a notebook keeps its
inline figures, and files are drawn on figures that need no backend at all."""

from .batch import plot_summary, save_summary
from .comparison import plot_comparison, save_comparison_picture
from .plan import plot_plan, save_plan_picture
from .simulation import (
    plot_estimates,
    plot_mission_times,
    plot_paths,
    save_simulation_pictures,
)

__all__ = ["plot_plan", "save_plan_picture", "plot_comparison", "save_comparison_picture",
           "plot_estimates", "plot_paths", "plot_mission_times", "save_simulation_pictures",
           "plot_summary", "save_summary"]
