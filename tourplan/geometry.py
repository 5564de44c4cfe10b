"""Visibility disks and clusters (shapely for the disks, networkx for their connectivity).

A target's visibility disk is where a straight pass must come to collect its requirement: its
radius is the pass radius of the sensing model for the fleet's smallest gain w/V (the
conservative choice for a mixed fleet: any vehicle that crosses the disk on a long straight pass
collects enough). Targets whose disks overlap form a cluster (a connected component of the
overlap graph); a target alone in its component is isolated, and an isolated target is poorly
visible when its disk is small against the distance to its nearest neighbour
(radius < POORLY_VISIBLE_RATIO x that distance): such targets are, for routing, points
(the paper's Corollary 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
import shapely
from scipy.spatial import cKDTree

from .mission import Mission
from .sensing import pass_radius

__all__ = ["POORLY_VISIBLE_RATIO", "Disks", "visibility_disks", "disk_polygons"]

POORLY_VISIBLE_RATIO = 0.1


@dataclass(frozen=True)
class Disks:
    """Visibility disks of a mission's targets and the clusters they form."""

    centres: np.ndarray  # (n, 2)
    radii: np.ndarray  # (n,) pass radii, metres (0 where one pass cannot suffice)
    clusters: tuple[int, ...]  # cluster number per target, numbered from 0 by first member
    poorly_visible: np.ndarray  # (n,) bool

    @property
    def cluster_members(self) -> list[list[int]]:
        members: dict[int, list[int]] = {}
        for i, c in enumerate(self.clusters):
            members.setdefault(c, []).append(i)
        return [members[c] for c in sorted(members)]

    @property
    def isolated(self) -> np.ndarray:
        sizes = np.bincount(np.asarray(self.clusters))
        return sizes[np.asarray(self.clusters)] == 1


def pass_radii(mission: Mission, gain: float | None = None) -> np.ndarray:
    """Pass radius per target for a vehicle of gain w/V (default: the fleet's smallest)."""
    gain = min(v.gain for v in mission.vehicles) if gain is None else gain
    return np.array([pass_radius(mission.sensor, t.k, t.info / gain) for t in mission.targets])


def visibility_disks(mission: Mission, radii: np.ndarray | None = None) -> Disks:
    """Disks (pass radii unless given) and their clusters."""
    centres = np.asarray(mission.positions)
    radii = pass_radii(mission) if radii is None else np.asarray(radii, dtype=float)
    disks = shapely.buffer(shapely.points(centres), np.maximum(radii, 0.0), quad_segs=16)
    tree = shapely.STRtree(disks)
    left, right = tree.query(disks, predicate="intersects")
    graph = nx.Graph()
    graph.add_nodes_from(range(len(centres)))
    graph.add_edges_from((int(a), int(b)) for a, b in zip(left, right, strict=True) if a < b)
    components = sorted((sorted(c) for c in nx.connected_components(graph)), key=lambda c: c[0])
    clusters = np.empty(len(centres), dtype=int)
    for number, members in enumerate(components):
        clusters[members] = number
    if len(centres) > 1:
        nearest = cKDTree(centres).query(centres, k=2)[0][:, 1]
    else:
        nearest = np.full(1, np.inf)
    sizes = np.bincount(clusters)
    poorly = (sizes[clusters] == 1) & (radii < POORLY_VISIBLE_RATIO * nearest)
    return Disks(centres, radii, tuple(int(c) for c in clusters), poorly)


def disk_polygons(centres: np.ndarray, radii: np.ndarray,
                  quad_segs: int = 16) -> list[list[list[float]] | None]:
    """Each disk's exterior ring as [[x, y], ...] (GeoJSON order), None for a zero radius."""
    rings: list[list[list[float]] | None] = []
    for centre, radius in zip(np.asarray(centres), np.asarray(radii), strict=True):
        if radius > 0:
            polygon = shapely.Point(centre).buffer(float(radius), quad_segs=quad_segs)
            rings.append([list(xy) for xy in polygon.exterior.coords])
        else:
            rings.append(None)
    return rings
