"""The routing problem of a mission: who must visit what, at close-enough costs."""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from ..mission import Mission
from ..routing import RoutingProblem

__all__ = ["routing_problem"]


def routing_problem(mission: Mission, radii: np.ndarray | None = None, shrink: float = 0.0,
                    service: np.ndarray | None = None) -> RoutingProblem:
    """Nodes: targets, then vehicle starts, then fixed ends; distances between centres less
    `shrink` times both disk radii (close-enough costs; shrink 0 routes between centres), and
    `service` metres flown at each target (its loiter)."""
    n, m = len(mission.targets), len(mission.vehicles)
    starts = np.array([v.start for v in mission.vehicles])
    fixed = [i for i, v in enumerate(mission.vehicles) if v.end is not None]
    ends = np.array([mission.vehicles[i].end for i in fixed]).reshape(-1, 2)
    points = np.vstack([mission.positions, starts, ends])
    distances = cdist(points, points)  # no (N, N, 2) temporary: 10,000 targets fit
    if radii is not None and shrink:
        padded = shrink * np.concatenate([radii, np.zeros(m + len(fixed))])
        distances -= padded[:, None]
        distances -= padded[None, :]
        np.maximum(distances, 0.0, out=distances)
    extra = None if service is None else np.concatenate([service, np.zeros(m + len(fixed))])
    end_nodes: list[int | None] = [None] * m
    for slot, i in enumerate(fixed):
        end_nodes[i] = n + m + slot
    return RoutingProblem(distances, tuple(range(n)), tuple(range(n, n + m)), tuple(end_nodes),
                          tuple(v.speed for v in mission.vehicles), extra)
