"""The paper's properties of optimal paths, measured on a plan."""

from __future__ import annotations

import numpy as np

from ..geometry import segment_lengths
from ..tours import Plan

__all__ = ["turning"]


def turning(plan: Plan, radii: np.ndarray) -> dict[str, float]:
    """Total absolute heading change of the plan's paths inside and outside the disks of the
    given radii around the targets (radians): the paper's Proposition 1 says an optimal path
    of isolated targets turns inside the disks and flies nearly straight between them."""
    inside = outside = 0.0
    positions = plan.mission.positions
    radii = np.asarray(radii, dtype=float)
    for tour in plan.tours:
        points = tour.points
        if len(points) < 3:
            continue
        keep = np.concatenate([[True], segment_lengths(points) > 0])
        points = points[keep]
        if len(points) < 3:
            continue
        delta, vertices = np.diff(points, axis=0), points[1:-1]
        angles = np.abs(np.diff(np.unwrap(np.arctan2(delta[:, 1], delta[:, 0]))))
        distance = np.hypot(vertices[:, None, 0] - positions[None, :, 0],
                            vertices[:, None, 1] - positions[None, :, 1])
        within = (distance <= radii[None, :]).any(axis=1)
        inside += float(angles[within].sum())
        outside += float(angles[~within].sum())
    return {"inside": inside, "outside": outside}
