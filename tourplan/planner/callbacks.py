"""What a planning run tells its caller while it works: one mechanism, no display of its own.

The planner calls these hooks; a progress line (the CLI's, `tourplan.app.progress`) or a
notebook widget implements them. The base class does nothing, so a caller overrides only what
it needs.
"""

from __future__ import annotations

__all__ = ["PlanCallbacks"]


class PlanCallbacks:
    """Hooks of a planning run, each a no-op here."""

    def on_start(self, targets: int, vehicles: int) -> None:
        """The run begins."""

    def on_phase(self, phase: str) -> None:
        """A new stage begins (`phase` is a short human-readable name)."""

    def on_best(self, mission_time: float) -> None:
        """A verified plan better than every earlier one was found (its t_f, seconds)."""

    def on_end(self, mission_time: float) -> None:
        """The run ends with a plan of this t_f."""
