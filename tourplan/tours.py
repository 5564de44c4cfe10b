"""What a planner (ours or the optimal-control baseline) hands back: verified tours."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .mission import Mission
from .verify import Verification, verify

__all__ = ["Tour", "Plan", "make_plan"]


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

    `verification` always comes from `tourplan.verify.verify` on exactly these points;
    `mission_time` is the verified t_f. `clusters` gives each target's cluster number (targets
    whose visibility disks connect share one), `disk_radii` the visibility disk radii used.
    """

    mission: Mission
    tours: tuple[Tour, ...]
    verification: Verification
    clusters: tuple[int, ...] = ()
    disk_radii: np.ndarray | None = None
    solver: dict = field(default_factory=dict)

    @property
    def mission_time(self) -> float:
        return self.verification.mission_time

    @property
    def ok(self) -> bool:
        return self.verification.ok

    @property
    def paths(self) -> dict[str, np.ndarray]:
        return {tour.vehicle_id: tour.points for tour in self.tours}


def make_plan(mission: Mission, tours: list[Tour] | tuple[Tour, ...], **extra: object) -> Plan:
    """A Plan whose verification is computed here, from the tours' points, by the integrator."""
    tours = tuple(tours)
    return Plan(mission, tours, verify(mission, {t.vehicle_id: t.points for t in tours}),
                **extra)  # type: ignore[arg-type]
