"""Polylines: what every path in tourplan is (straight segments flown at constant speed)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHORD_TOLERANCE", "CHORD_ANGLE", "path_length", "segment_lengths", "circle_arc",
           "drop_repeats"]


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
