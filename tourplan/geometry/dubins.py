"""Dubins curves: the shortest paths between poses for a vehicle with a minimum turn radius
(Dubins 1957), as lengths (compiled and elementwise, for choosing headings) and as sampled
polylines."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .polyline import circle_arc

__all__ = ["dubins_leg", "dubins_length", "dubins_path"]


_WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


@njit(cache=True)
def _mod2pi(angle: float) -> float:
    return angle % (2.0 * math.pi)


@njit(cache=True)
def _shortest_word(alpha: float, beta: float, d: float) -> tuple[int, float, float, float]:
    """The shortest of the six Dubins words in normalised form (turn radius 1, poses at
    headings alpha and beta relative to the chord of length d): its index in _WORDS and its
    three segment lengths; index -1 where none exists (numerically degenerate poses).
    Compiled: the free headings are chosen by thousands of these per tour."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    best, best_total = -1, math.inf
    t_best = p_best = q_best = 0.0
    tmp_rsr = math.atan2(ca - cb, d - sa + sb)
    for word in range(6):
        if word == 0:  # LSL
            square = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
            if square < 0:
                continue
            p = math.sqrt(square)
            tmp = math.atan2(cb - ca, d + sa - sb)
            t, q = _mod2pi(tmp - alpha), _mod2pi(beta - tmp)
        elif word == 1:  # RSR
            square = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
            if square < 0:
                continue
            p = math.sqrt(square)
            t, q = _mod2pi(alpha - tmp_rsr), _mod2pi(tmp_rsr - beta)
        elif word == 2:  # LSR
            square = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
            if square < 0:
                continue
            p = math.sqrt(square)
            tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
            t, q = _mod2pi(tmp - alpha), _mod2pi(tmp - _mod2pi(beta))
        elif word == 3:  # RSL
            square = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
            if square < 0:
                continue
            p = math.sqrt(square)
            tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
            t, q = _mod2pi(alpha - tmp), _mod2pi(beta - tmp)
        elif word == 4:  # RLR
            cosine = (6.0 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8.0
            if abs(cosine) > 1:
                continue
            p = _mod2pi(2 * math.pi - math.acos(cosine))
            t = _mod2pi(alpha - tmp_rsr + p / 2.0)
            q = _mod2pi(alpha - beta - t + p)
        else:  # LRL
            cosine = (6.0 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8.0
            if abs(cosine) > 1:
                continue
            p = _mod2pi(2 * math.pi - math.acos(cosine))
            t = _mod2pi(-alpha + math.atan2(-ca + cb, d + sa - sb) + p / 2.0)
            q = _mod2pi(_mod2pi(beta) - alpha - t + p)
        total = t + p + q
        if total < best_total:
            best, best_total, t_best, p_best, q_best = word, total, t, p, q
    return best, t_best, p_best, q_best


@njit(cache=True)
def _shortest_between(x0: float, y0: float, start_heading: float, x1: float, y1: float,
                      end_heading: float, radius: float
                      ) -> tuple[int, float, float, float, float]:
    """`_shortest_word` for two poses: the poses turned to their chord and scaled by the
    radius; also returns the chord's length in radii."""
    dx, dy = x1 - x0, y1 - y0
    dist = math.hypot(dx, dy) / radius
    theta = math.atan2(dy, dx) if dist > 0 else 0.0
    word, t, p, q = _shortest_word((start_heading - theta) % (2.0 * math.pi),
                                   (end_heading - theta) % (2.0 * math.pi), dist)
    return word, t, p, q, dist


@njit(cache=True)
def dubins_leg(x0: float, y0: float, start_heading: float, x1: float, y1: float,
               end_heading: float, radius: float) -> float:
    """The length of one shortest curvature-bounded path (the straight distance where no word
    exists), compiled for the heading search of `flight` (scalars: no arrays to build)."""
    word, t, p, q, dist = _shortest_between(x0, y0, start_heading, x1, y1, end_heading,
                                            radius)
    return radius * (dist if word < 0 else t + p + q)


@njit(cache=True)
def _leg_lengths(poses: np.ndarray, radius: float) -> np.ndarray:
    out = np.empty(poses.shape[0])
    for i in range(poses.shape[0]):
        x0, y0, h0, x1, y1, h1 = poses[i]
        out[i] = dubins_leg(x0, y0, h0, x1, y1, h1, radius)
    return out


def dubins_length(start: np.ndarray, start_heading: np.ndarray | float, end: np.ndarray,
                  end_heading: np.ndarray | float, radius: float) -> np.ndarray:
    """Length of the shortest curvature-bounded path between poses (the straight distance
    where no word exists, as in `dubins_path`), elementwise: points of shape (..., 2) and
    headings broadcast against their leading shape (...)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    parts = np.broadcast_arrays(start[..., 0], start[..., 1],
                                np.asarray(start_heading, dtype=float), end[..., 0],
                                end[..., 1], np.asarray(end_heading, dtype=float))
    poses = np.stack([np.ravel(part) for part in parts], axis=1)
    return _leg_lengths(poses, float(radius)).reshape(parts[0].shape)


def dubins_path(start: np.ndarray, start_heading: float, end: np.ndarray, end_heading: float,
                radius: float) -> np.ndarray:
    """The shortest curvature-bounded path between two poses (Dubins 1957), sampled: straight
    parts by their ends, arcs by chords within 1e-3 x radius. Includes both end points."""
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    choice, *lengths, _ = _shortest_between(float(start[0]), float(start[1]),
                                            float(start_heading), float(end[0]),
                                            float(end[1]), float(end_heading), float(radius))
    if choice < 0:  # numerically degenerate: fall back to a straight line
        return np.vstack([start, end])
    word = _WORDS[choice]
    pieces = [start[None]]
    position, heading = start.copy(), start_heading
    for move, length in zip(word, lengths, strict=True):
        if length <= 1e-12:
            continue
        if move == "S":
            position = position + radius * length * np.array([math.cos(heading),
                                                              math.sin(heading)])
            pieces.append(position[None])
            continue
        turn = 1.0 if move == "L" else -1.0
        centre = position + radius * np.array([-math.sin(heading), math.cos(heading)]) * turn
        start_angle = math.atan2(position[1] - centre[1], position[0] - centre[0])
        arc = circle_arc(centre, radius, start_angle, turn * length)
        pieces.append(arc[1:])
        position = arc[-1]
        heading += turn * length
    points = np.concatenate(pieces)
    points[-1] = end  # remove the rounding drift of the last sample
    return points
