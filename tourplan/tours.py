"""What a planner (ours or the optimal-control baseline) hands back: verified tours."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .mission import Mission
from .verification import Verification, verify

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .bounds import LowerBound

__all__ = ["Tour", "Plan", "SolverReport", "make_plan"]


class SolverReport(Protocol):
    """What produced a plan (the planner's or the baseline's statistics): plan.json's
    `solver` object is its `to_dict()`."""

    def to_dict(self) -> dict: ...


@dataclass(frozen=True)
class Tour:
    """One vehicle's path: a polyline from its start, flown at its speed, and the targets it
    serves in visiting order (those whose turn or loiter it flies; others may be satisfied
    in passing)."""

    vehicle_id: str
    points: np.ndarray
    target_ids: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=float).reshape(-1, 2)
        points.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "target_ids", tuple(self.target_ids))


@dataclass(frozen=True)
class Plan:
    """Tours for the fleet, with what the integrator says they collect.

    `verification` always comes from `tourplan.verification.verify` on exactly these points;
    `mission_time` is the verified t_f. `clusters` gives each target's cluster number (targets
    whose visibility disks connect share one), `disk_radii` the visibility disk radii used,
    `solver` the typed report of whatever produced the plan, `bound` a certified lower bound
    on the mission's optimal t_f (`tourplan.bounds`), so that `gap_bound` says how far from
    the optimum the plan can at most be.
    """

    mission: Mission
    tours: tuple[Tour, ...]
    verification: Verification
    clusters: tuple[int, ...] = ()
    disk_radii: np.ndarray | None = None
    solver: SolverReport | None = None
    bound: LowerBound | None = None

    @property
    def mission_time(self) -> float:
        return self.verification.mission_time

    @property
    def ok(self) -> bool:
        return self.verification.ok

    @property
    def lower_bound(self) -> float | None:
        """Seconds that no plan of this mission can beat (None where none was computed)."""
        return None if self.bound is None else self.bound.seconds

    @property
    def gap_bound(self) -> float | None:
        """t_f / lower bound - 1: the most this plan can be above the optimum."""
        if self.bound is None or self.bound.seconds <= 0:
            return None
        return self.mission_time / self.bound.seconds - 1.0

    @property
    def paths(self) -> dict[str, np.ndarray]:
        return {tour.vehicle_id: tour.points for tour in self.tours}

    def plot(self, ax: Axes | None = None, **options: Any) -> Axes:
        """Draw the plan (`tourplan.plotting.plot_plan`): on `ax`, or the current figure."""
        from .plotting import plot_plan

        return plot_plan(self, ax, **options)

    def __repr__(self) -> str:
        satisfied = int(self.verification.satisfied.sum())
        bound = ("" if self.gap_bound is None else
                 f" (lower bound {self.lower_bound:.6g} s, within {100 * self.gap_bound:.3g} %)")
        return (f"<Plan {self.mission.name!r}: t_f = {self.mission_time:.6g} s{bound}, "
                f"{len(self.tours)} vehicles, {satisfied}/{len(self.mission.targets)} "
                f"targets satisfied>")

    def _repr_html_(self) -> str:
        """A notebook's view: t_f and a row per vehicle."""
        from html import escape

        result = self.verification
        served = {tour.vehicle_id: tour.target_ids for tour in self.tours}
        rows = "".join(
            f"<tr><td>{escape(vid)}</td><td>{length:.6g}</td><td>{t:.6g}</td>"
            f"<td>{escape(', '.join(served.get(vid, ())))}</td></tr>"
            for vid, length, t in zip(result.vehicle_ids, result.path_lengths,
                                      result.path_times, strict=True))
        satisfied = int(result.satisfied.sum())
        return (f"<p><b>{escape(self.mission.name)}</b>: t<sub>f</sub> = "
                f"{self.mission_time:.6g} s, {satisfied}/{len(result.target_ids)} targets "
                f"satisfied ({self.mission.sensor})</p><table><tr><th>vehicle</th>"
                f"<th>length m</th><th>time s</th><th>targets in order</th></tr>{rows}</table>")


def make_plan(mission: Mission, tours: list[Tour] | tuple[Tour, ...], **extra: object) -> Plan:
    """A Plan whose verification is computed here, from the tours' points, by the integrator."""
    tours = tuple(tours)
    return Plan(mission, tours, verify(mission, {t.vehicle_id: t.points for t in tours}),
                **extra)  # type: ignore[arg-type]
