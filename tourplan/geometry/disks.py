"""Visibility disks (shapely, for pictures and GIS) and their clusters (a KD-tree and scipy's
sparse graphs).

A target's visibility disk is where a straight pass must come to collect its requirement: its
radius is the pass radius of the sensing model for the fleet's smallest gain w/V (the
conservative choice for a mixed fleet: any vehicle that crosses the disk on a long straight pass
collects enough). Targets whose disks overlap form a cluster (a connected component of the
overlap graph); a target alone in its component is isolated, and an isolated target is poorly
visible when its disk is small against the distance to its nearest neighbour
(radius < POORLY_VISIBLE_RATIO x that distance): such targets are, for routing, points
(the paper's Corollary 1).

Connectivity is computed chunk by chunk with scipy.sparse.csgraph: 10,000 targets in one
cluster overlap in about 5e7 pairs, which networkx (and shapely's polygon tests) needed
minutes for; here at most a chunk's pairs plus a spanning forest are held at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..mission import Mission
from ..sensing import pass_radius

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
    clusters = _overlap_components(centres, np.maximum(radii, 0.0))
    if len(centres) > 1:
        nearest = cKDTree(centres).query(centres, k=2)[0][:, 1]
    else:
        nearest = np.full(1, np.inf)
    sizes = np.bincount(clusters)
    poorly = (sizes[clusters] == 1) & (radii < POORLY_VISIBLE_RATIO * nearest)
    return Disks(centres, radii, tuple(int(c) for c in clusters), poorly)


def _overlap_components(centres: np.ndarray, radii: np.ndarray,
                        chunk: int = 1024) -> np.ndarray:
    """Connected components of the disk-overlap graph (|c_i - c_j| <= r_i + r_j, exact for
    circles), numbered from 0 in order of their first member. Candidate pairs come from a
    KD-tree a chunk of disks at a time; after each chunk the edges so far are replaced by a
    spanning forest (each node to its component's first node), so memory stays at one
    chunk's pairs plus n edges."""
    n = len(centres)
    tree = cKDTree(centres)
    reach = 2.0 * float(radii.max()) if n else 0.0
    forest = np.zeros((2, 0), dtype=np.int64)
    labels = np.arange(n)
    for lo in range(0, n, chunk):
        pairs = cKDTree(centres[lo:lo + chunk]).sparse_distance_matrix(
            tree, reach, output_type="ndarray")
        left, right = pairs["i"] + lo, pairs["j"]
        touching = pairs["v"] <= radii[left] + radii[right]
        edges = np.hstack([forest, np.vstack([left[touching], right[touching]])])
        graph = coo_matrix((np.ones(edges.shape[1]), (edges[0], edges[1])), shape=(n, n))
        _, labels = connected_components(graph, directed=False)
        first = np.full(labels.max() + 1, n)
        np.minimum.at(first, labels, np.arange(n))
        forest = np.vstack([np.arange(n), first[labels]])
    # Renumber so that cluster numbers follow the order of each cluster's first target.
    first = np.full(labels.max() + 1, n)
    np.minimum.at(first, labels, np.arange(n))
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[labels]


def disk_polygons(centres: np.ndarray, radii: np.ndarray,
                  quad_segs: int = 16) -> list[list[list[float]] | None]:
    """Each disk's exterior ring as [[x, y], ...] (GeoJSON order: closed, counter-clockwise,
    as RFC 7946 asks of exterior rings), None for a zero radius."""
    import shapely  # only the GIS output needs polygons: keep it off the planner's import path

    rings: list[list[list[float]] | None] = []
    for centre, radius in zip(np.asarray(centres), np.asarray(radii), strict=True):
        if radius > 0:
            polygon = shapely.geometry.polygon.orient(
                shapely.Point(centre).buffer(float(radius), quad_segs=quad_segs))
            rings.append([list(xy) for xy in polygon.exterior.coords])
        else:
            rings.append(None)
    return rings
