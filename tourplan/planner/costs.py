"""The routing problem of a mission: who must visit what, at close-enough costs."""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from ..mission import Mission
from ..routing import RoutingProblem
from ..routing.point_costs import PointCosts

__all__ = ["SPARSE_ABOVE", "routing_problem"]

# Targets above which the costs are computed from coordinates (`PointCosts`) instead of held
# in an (N, N) matrix (800 MB at 10,000 targets).
SPARSE_ABOVE = 3000


def routing_problem(mission: Mission, radii: np.ndarray | None = None, shrink: float = 0.0,
                    service: np.ndarray | None = None) -> RoutingProblem:
    """Nodes: targets, then vehicle starts, then fixed ends; distances between centres less
    `shrink` times both disk radii (close-enough costs; shrink 0 routes between centres), and
    `service` metres flown at each target (its loiter). Above SPARSE_ABOVE targets the costs
    are computed from coordinates when routing asks for them."""
    n, m = len(mission.targets), len(mission.vehicles)
    starts = np.array([v.start for v in mission.vehicles])
    fixed = [i for i, v in enumerate(mission.vehicles) if v.end is not None]
    ends = np.array([mission.vehicles[i].end for i in fixed]).reshape(-1, 2)
    points = np.vstack([mission.positions, starts, ends])
    padded = (shrink * np.concatenate([radii, np.zeros(m + len(fixed))])
              if radii is not None and shrink else None)
    distances: np.ndarray | PointCosts
    if n > SPARSE_ABOVE:
        distances = PointCosts(points, None if padded is None else np.maximum(padded, 0.0))
    else:
        distances = cdist(points, points)  # no (N, N, 2) temporary
        if padded is not None:
            distances -= padded[:, None]
            distances -= padded[None, :]
            np.maximum(distances, 0.0, out=distances)
    extra = None if service is None else np.concatenate([service, np.zeros(m + len(fixed))])
    end_nodes: list[int | None] = [None] * m
    for slot, i in enumerate(fixed):
        end_nodes[i] = n + m + slot
    return RoutingProblem(distances, tuple(range(n)), tuple(range(n, n + m)), tuple(end_nodes),
                          tuple(v.speed for v in mission.vehicles), extra)
