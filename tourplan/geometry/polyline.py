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
    return np.asarray(centre) + radius * np.c_[np.cos(angles), np.sin(angles)]


def drop_repeats(points: np.ndarray) -> np.ndarray:
    """Remove consecutive duplicate points (zero-length segments carry nothing)."""
    if len(points) < 2:
        return points
    keep = np.r_[True, segment_lengths(points) > 0]
    return points[keep]


# Runs of this many polyline vertices equidistant from a target, with equal steps, are a
# loiter circle (the planner samples circles by `circle_arc`).
LOITER_RUN = 3


def loiter_runs(points: np.ndarray, centres: np.ndarray
                ) -> list[tuple[int, int, tuple[np.ndarray, float, float]]]:
    """Loiter circles in a polyline: (first vertex, last vertex, (centre, radius, sweep)) for
    each run of at least LOITER_RUN vertices equidistant from a served target's centre with
    equal steps, in path order (vertex 0, the start, is never part of one)."""
    runs = []
    i = 1
    distances = np.hypot(points[:, None, 0] - centres[None, :, 0],
                         points[:, None, 1] - centres[None, :, 1])
    steps = np.r_[segment_lengths(points), np.nan]
    while i < len(points):
        found = None
        for c in range(len(centres)):
            radius = distances[i, c]
            j = i
            while (j + 1 < len(points) and abs(distances[j + 1, c] - radius) <= 1e-9 * radius
                   and abs(steps[j] - steps[i]) <= 1e-6 * steps[i]):
                j += 1
            if j - i + 1 >= LOITER_RUN and radius > 0:
                found = (c, j)
                break
        if found is None:
            i += 1
            continue
        c, j = found
        angles = np.arctan2(points[i:j + 1, 1] - centres[c, 1], points[i:j + 1, 0] - centres[c, 0])
        turns = (np.diff(angles) + math.pi) % (2 * math.pi) - math.pi
        runs.append((i, j, (centres[c].copy(), float(distances[i, c]), float(turns.sum()))))
        i = j + 1
    return runs
