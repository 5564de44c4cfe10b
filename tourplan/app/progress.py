"""The terminal's progress line (rich), as the planner's callbacks."""

from __future__ import annotations

from ..planner import PlanCallbacks

__all__ = ["PlanProgress"]


class PlanProgress(PlanCallbacks):
    """A one-line status on stderr that follows the planner's phases and best t_f."""

    def __init__(self) -> None:
        from rich.console import Console

        self._status = Console(stderr=True).status("planning")
        self._phase, self._best = "", ""

    def __enter__(self) -> PlanProgress:
        self._status.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._status.__exit__(*exc)

    def on_phase(self, phase: str) -> None:
        self._phase = phase
        self._status.update(f"planning: {phase}{self._best}")

    def on_best(self, mission_time: float) -> None:
        self._best = f" (best t_f so far {mission_time:.6g} s)"
        self._status.update(f"planning: {self._phase}{self._best}")
