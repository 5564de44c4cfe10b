"""Which targets a vehicle serves, and in which order, read off its path."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..geometry import segment_lengths
from ..mission import Mission
from ..tours import Plan
from ..verification import collected_information

__all__ = ["visiting_orders"]


def visiting_orders(plan_or_mission: Plan | Mission,
                    paths: Mapping[str, np.ndarray] | None = None) -> dict[str, tuple[str, ...]]:
    """Per vehicle, the targets it serves in the order it serves them: each target goes to the
    vehicle that collects most about it, ordered by where on its path that vehicle passes the
    target closest. (The NLP knows no visiting order; this is how its result is read.)"""
    if isinstance(plan_or_mission, Plan):
        mission, paths = plan_or_mission.mission, plan_or_mission.paths
    else:
        mission = plan_or_mission
    if paths is None:
        raise TypeError("visiting_orders needs paths with a mission")
    gathered = np.zeros((len(mission.vehicles), len(mission.targets)))
    closest = np.zeros_like(gathered)
    for v, vehicle in enumerate(mission.vehicles):
        points = np.asarray(paths.get(vehicle.id, [vehicle.start]), dtype=float).reshape(-1, 2)
        gathered[v] = collected_information(mission.sensor, points, vehicle.gain,
                                            mission.positions, mission.visibility)
        distance = np.hypot(points[:, None, 0] - mission.positions[None, :, 0],
                            points[:, None, 1] - mission.positions[None, :, 1])
        arc = np.concatenate([[0.0], np.cumsum(segment_lengths(points))])
        closest[v] = arc[np.argmin(distance, axis=0)]
    owner = np.argmax(gathered, axis=0)
    orders = {}
    for v, vehicle in enumerate(mission.vehicles):
        mine = [j for j in range(len(mission.targets)) if owner[j] == v]
        mine.sort(key=lambda j: (closest[v, j], j))
        orders[vehicle.id] = tuple(mission.targets[j].id for j in mine)
    return orders
