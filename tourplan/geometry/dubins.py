"""Dubins curves: the shortest paths between poses for a vehicle with a minimum turn radius
(Dubins 1957), as lengths (vectorised, for choosing headings) and as sampled polylines."""

from __future__ import annotations

import math

import numpy as np

from .polyline import circle_arc

__all__ = ["dubins_length", "dubins_path"]


def _mod2pi(angle: np.ndarray | float) -> np.ndarray | float:
    return angle % (2.0 * math.pi)


_WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


def _dubins_words(alpha: np.ndarray, beta: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The six Dubins paths in normalised form (turn radius 1), elementwise over arrays of
    poses: segment lengths of shape (6, 3, *shape) in the order of _WORDS, NaN where a word
    does not exist."""
    sa, sb, ca, cb = np.sin(alpha), np.sin(beta), np.cos(alpha), np.cos(beta)
    cab = np.cos(alpha - beta)
    with np.errstate(invalid="ignore"):
        lsl = np.sqrt(2 + d * d - 2 * cab + 2 * d * (sa - sb))
        rsr = np.sqrt(2 + d * d - 2 * cab + 2 * d * (sb - sa))
        lsr = np.sqrt(-2 + d * d + 2 * cab + 2 * d * (sa + sb))
        rsl = np.sqrt(-2 + d * d + 2 * cab - 2 * d * (sa + sb))
        rlr = _mod2pi(2 * math.pi - np.arccos((6.0 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8.0))
        lrl = _mod2pi(2 * math.pi - np.arccos((6.0 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8.0))
    tmp_lsl = np.arctan2(cb - ca, d + sa - sb)
    tmp_rsr = np.arctan2(ca - cb, d - sa + sb)
    tmp_lsr = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, lsr)
    tmp_rsl = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, rsl)
    t_rlr = _mod2pi(alpha - tmp_rsr + rlr / 2.0)
    t_lrl = _mod2pi(-alpha + np.arctan2(-ca + cb, d + sa - sb) + lrl / 2.0)
    words = np.array([
        [_mod2pi(tmp_lsl - alpha), lsl, _mod2pi(beta - tmp_lsl)],
        [_mod2pi(alpha - tmp_rsr), rsr, _mod2pi(tmp_rsr - beta)],
        [_mod2pi(tmp_lsr - alpha), lsr, _mod2pi(tmp_lsr - _mod2pi(beta))],
        [_mod2pi(alpha - tmp_rsl), rsl, _mod2pi(beta - tmp_rsl)],
        [t_rlr, rlr, _mod2pi(alpha - beta - t_rlr + rlr)],
        [t_lrl, lrl, _mod2pi(_mod2pi(beta) - alpha - t_lrl + lrl)]])
    return np.where(np.isnan(words).any(axis=1, keepdims=True), np.nan, words)


def _words_between(start: np.ndarray, start_heading: np.ndarray | float, end: np.ndarray,
                   end_heading: np.ndarray | float, radius: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The six Dubins words between poses, in units of the radius (see `_dubins_words`), and
    the distance between the points in the same units. Elementwise: points of shape (..., 2)
    and headings broadcast against their leading shape (...)."""
    delta = np.asarray(end, dtype=float) - np.asarray(start, dtype=float)
    dist = np.hypot(delta[..., 0], delta[..., 1]) / radius
    theta = np.where(dist > 0, np.arctan2(delta[..., 1], delta[..., 0]), 0.0)
    alpha = _mod2pi(np.asarray(start_heading, dtype=float) - theta)
    beta = _mod2pi(np.asarray(end_heading, dtype=float) - theta)
    alpha, beta, dist = np.broadcast_arrays(alpha, beta, dist)
    return _dubins_words(alpha, beta, dist), dist


def dubins_length(start: np.ndarray, start_heading: np.ndarray | float, end: np.ndarray,
                  end_heading: np.ndarray | float, radius: float) -> np.ndarray:
    """Length of the shortest curvature-bounded path between poses (the straight distance
    where no word exists, as in `dubins_path`), elementwise as `_words_between`."""
    words, dist = _words_between(start, start_heading, end, end_heading, radius)
    totals = words.sum(axis=1)
    shortest = np.where(np.isnan(totals).all(axis=0), dist,
                        np.where(np.isnan(totals), np.inf, totals).min(axis=0))
    return radius * shortest


def dubins_path(start: np.ndarray, start_heading: float, end: np.ndarray, end_heading: float,
                radius: float) -> np.ndarray:
    """The shortest curvature-bounded path between two poses (Dubins 1957), sampled: straight
    parts by their ends, arcs by chords within 1e-3 x radius. Includes both end points."""
    start = np.asarray(start, dtype=float)
    end = np.asarray(end, dtype=float)
    words, _ = _words_between(start, start_heading, end, end_heading, radius)
    totals = words.sum(axis=1)
    if np.isnan(totals).all():  # numerically degenerate: fall back to a straight line
        return np.vstack([start, end])
    choice = int(np.nanargmin(totals))
    word, lengths = _WORDS[choice], words[choice].tolist()
    points = [start]
    position, heading = start.copy(), start_heading
    for move, length in zip(word, lengths, strict=True):
        if length <= 1e-12:
            continue
        if move == "S":
            position = position + radius * length * np.array([math.cos(heading),
                                                              math.sin(heading)])
            points.append(position)
            continue
        turn = 1.0 if move == "L" else -1.0
        centre = position + radius * np.array([-math.sin(heading), math.cos(heading)]) * turn
        start_angle = math.atan2(position[1] - centre[1], position[0] - centre[0])
        arc = circle_arc(centre, radius, start_angle, turn * length)
        points.extend(arc[1:])
        position = arc[-1]
        heading += turn * length
    points[-1] = end  # remove the rounding drift of the last sample
    return np.vstack(points)
