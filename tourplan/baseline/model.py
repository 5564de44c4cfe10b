"""The mission as the baseline's NLP sees it: its units, the targets' radii, the smoothing.

Lengths are scaled by the mission's extent and times by extent / fastest speed, so that every
variable of the NLP is of order one. The rate's r -> 0 singularity is smoothed by evaluating it
at sqrt(r^2 + eps_j^2), eps_j = REGULARISATION x min(k_j, pass radius_j): a pass at the pass
radius then collects 1.5 eps^2/d^2 = 1.5e-4 less than the exact model says, which MARGIN and
the defect correction absorb.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mission import Mission
from ..nlp import REGULARISATION, regularisation
from ..sensing import approach_radius, pass_radius

__all__ = ["REGULARISATION", "MARGIN", "Scaling", "scaling", "radii", "regularisation"]

# Requirement factor in the NLP: I_j >= required_j (1 + MARGIN), so that the re-integrated
# polyline verifies at the spec's 1e-6.
MARGIN = 1e-4


@dataclass(frozen=True)
class Scaling:
    """Lengths in units of `length` from `origin`, times in units of length / speed."""

    origin: np.ndarray
    length: float
    speed: float

    @property
    def time(self) -> float:
        return self.length / self.speed


def scaling(mission: Mission) -> Scaling:
    """The units of the NLP: the centre and extent of targets, starts and ends."""
    points = np.vstack([mission.positions, [v.start for v in mission.vehicles]]
                       + [[v.end] for v in mission.vehicles if v.end is not None])
    origin = 0.5 * (points.min(axis=0) + points.max(axis=0))
    length = max(float(np.ptp(points, axis=0).max()), float(mission.visibility.max()), 1e-9)
    return Scaling(origin, length, max(v.speed for v in mission.vehicles))


def radii(mission: Mission, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Pass radius and approach radius per target for a vehicle of this gain (metres)."""
    needed = mission.required / gain
    passes = np.array([pass_radius(mission.sensor, t.k, n)
                       for t, n in zip(mission.targets, needed, strict=True)])
    approaches = np.array([approach_radius(mission.sensor, t.k, n)
                           for t, n in zip(mission.targets, needed, strict=True)])
    return passes, approaches
