"""Polylines: what every path in tourplan is (straight segments flown at constant speed)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHORD_TOLERANCE", "CHORD_ANGLE", "path_length", "segment_lengths", "circle_arc",
           "drop_repeats", "LOITER_RUN", "loiter_runs"]


def segment_lengths(points: np.ndarray) -> np.ndarray:
    """Length of each segment of a polyline (one fewer than its points)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.hypot(*np.diff(points, axis=0).T)


def path_length(points: np.ndarray) -> float:
    """Length of a polyline, metres (0 for a single point)."""
    return float(segment_lengths(points).sum()) if len(points) > 1 else 0.0


# Largest angle step whose chord stays within 1e-3 x radius of its arc (the spec's sampling).
CHORD_TOLERANCE = 1e-3
CHORD_ANGLE = 2.0 * math.acos(1.0 - CHORD_TOLERANCE)


def circle_arc(centre: np.ndarray, radius: float, start_angle: float, sweep: float
               ) -> np.ndarray:
    """Points along a circle from start_angle through sweep radians (sign = direction),
    spaced so the chords stay within 1e-3 x radius of the arc; includes both ends."""
    steps = max(1, math.ceil(abs(sweep) / CHORD_ANGLE - 1e-12))
    angles = start_angle + np.linspace(0.0, sweep, steps + 1)
    points = np.empty((steps + 1, 2))
    points[:, 0] = centre[0] + radius * np.cos(angles)
    points[:, 1] = centre[1] + radius * np.sin(angles)
    return points


def drop_repeats(points: np.ndarray) -> np.ndarray:
    """Remove consecutive duplicate points (zero-length segments carry nothing)."""
    if len(points) < 2:
        return points
    keep = np.r_[True, segment_lengths(points) > 0]
    return points[keep]


# Runs of this many polyline vertices on one circle, with equal steps, from a target, are a
# loiter circle (the planner samples circles by `circle_arc`).
LOITER_RUN = 3


def loiter_runs(points: np.ndarray, centres: np.ndarray
                ) -> list[tuple[int, int, tuple[np.ndarray, float, float], int]]:
    """Loiter circles in a polyline: (first vertex, last vertex, (centre, radius, sweep),
    target) for each run of at least LOITER_RUN vertices on one circle with equal steps that
    starts at a served target (the planner's loiters start on the target they pass over), in
    path order (vertex 0, the start, is never part of one); target indexes `centres`."""
    points = np.asarray(points, dtype=float)
    runs = []
    steps = np.r_[segment_lengths(points), np.nan]
    near = 1e-9 * max(1.0, float(np.abs(points).max()))
    i = 1
    while i + LOITER_RUN - 1 < len(points):
        at = np.flatnonzero(np.hypot(*(centres - points[i]).T) <= near)
        centre = _circumcentre(*points[i:i + 3]) if at.size else None
        if centre is None:
            i += 1
            continue
        radius = float(np.hypot(*(points[i] - centre)))
        j = i
        while (j + 1 < len(points)
               and abs(np.hypot(*(points[j + 1] - centre)) - radius) <= 1e-7 * radius
               and abs(steps[j] - steps[i]) <= 1e-6 * steps[i]):
            j += 1
        if j - i + 1 < LOITER_RUN:
            i += 1
            continue
        angles = np.arctan2(points[i:j + 1, 1] - centre[1], points[i:j + 1, 0] - centre[0])
        turns = (np.diff(angles) + math.pi) % (2 * math.pi) - math.pi
        runs.append((i, j, (centre, radius, float(turns.sum())), int(at[0])))
        i = j + 1
    return runs


def _circumcentre(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray | None:
    """The centre of the circle through three points (None when they are collinear)."""
    ab, ac = b - a, c - a
    cross = 2.0 * (ab[0] * ac[1] - ab[1] * ac[0])
    if abs(cross) <= 1e-12 * float(np.dot(ab, ab) + np.dot(ac, ac)):
        return None
    ab2, ac2 = float(np.dot(ab, ab)), float(np.dot(ac, ac))
    return a + np.array([ac[1] * ab2 - ab[1] * ac2, ab[0] * ac2 - ac[0] * ab2]) / cross
