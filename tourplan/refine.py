"""Refinement of a visiting order into the paper's shape: straight legs joined by short turns.

For a fixed order, the turning points are moved inside their disks to make the route as short
as possible: a convex problem (a sum of distances with each point constrained to a disk), solved
exactly as a second-order cone program (Clarabel). Where a straight leg crosses a disk the point
lies on it (no turn: the target is served in passing). Vehicles with a turn radius then fly
Dubins curves between the turning points, and loiters are circles sampled as chords.
"""

from __future__ import annotations

import logging
import math

import clarabel
import numpy as np
from scipy import sparse

log = logging.getLogger("tourplan")

__all__ = [
    "shortest_through_disks",
    "CHORD_ANGLE",
    "circle_arc",
    "dubins_length",
    "dubins_path",
    "tour_path",
]


def shortest_through_disks(start: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                           end: np.ndarray | None = None) -> np.ndarray:
    """Turning points p_1..p_n, with |p_i - centres[i]| <= radii[i], minimising
    |start - p_1| + sum |p_i - p_(i+1)| (+ |p_n - end| when the end is fixed).

    A second-order cone program, solved by Clarabel's interior-point method. Where many
    placements are equally short (a straight leg across overlapping disks), an interior-point
    method lands in the middle of them, which keeps the passes well inside the disks.
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.maximum(np.asarray(radii, dtype=float), 0.0)
    n = len(centres)
    if n == 0:
        return centres.copy()
    start = np.asarray(start, dtype=float)
    # Work relative to the start and in units of the route's extent, for a well-scaled problem.
    scale = max(float(np.abs(centres - start).max()), float(radii.max()), 1e-300)
    c = (centres - start) / scale
    r = radii / scale
    e = None if end is None else (np.asarray(end, dtype=float) - start) / scale
    legs = n + (e is not None)
    nvar = 2 * n + legs  # p (x, y per point), then one length per leg
    rows, cols, vals, rhs = [], [], [], []

    def cone(row: int, t_col: int | None, t_const: float, plus: int | None,
             minus: int | None, const: np.ndarray) -> None:
        """Rows for (t, p_plus - p_minus + const) in the second-order cone; s = b - A x."""
        if t_col is not None:
            rows.append(row), cols.append(t_col), vals.append(-1.0)
        rhs.append(t_const)
        for axis in (0, 1):
            if plus is not None:
                rows.append(row + 1 + axis), cols.append(2 * plus + axis), vals.append(-1.0)
            if minus is not None:
                rows.append(row + 1 + axis), cols.append(2 * minus + axis), vals.append(1.0)
            rhs.append(float(const[axis]))

    row = 0
    zero = np.zeros(2)
    cone(row, 2 * n, 0.0, 0, None, zero)  # start (the origin here) to p_1
    row += 3
    for i in range(n - 1):
        cone(row, 2 * n + 1 + i, 0.0, i + 1, i, zero)
        row += 3
    if e is not None:
        cone(row, 2 * n + n, 0.0, None, n - 1, e)
        row += 3
    for i in range(n):
        cone(row, None, float(r[i]), i, None, -c[i])
        row += 3
    a_matrix = sparse.csc_matrix((vals, (rows, cols)), shape=(row, nvar))
    q = np.concatenate([np.zeros(2 * n), np.ones(legs)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sparse.csc_matrix((nvar, nvar)), q, a_matrix,
                                    np.array(rhs), [clarabel.SecondOrderConeT(3)] * (row // 3),
                                    settings)
    solution = solver.solve()
    if str(solution.status) not in ("Solved", "AlmostSolved"):
        log.warning("refinement: Clarabel status %s; keeping the disk centres", solution.status)
        return centres.copy()
    points = np.asarray(solution.x[: 2 * n]).reshape(n, 2)
    # Pull any point the solver left a rounding error outside its disk back onto it.
    offset = points - c
    norm = np.hypot(offset[:, 0], offset[:, 1])
    outside = norm > r
    points[outside] = c[outside] + offset[outside] * (r[outside] / norm[outside])[:, None]
    return start + scale * points


# Largest angle step whose chord stays within 1e-3 x radius of its arc (the spec's sampling).
CHORD_ANGLE = 2.0 * math.acos(1.0 - 1e-3)


def circle_arc(centre: np.ndarray, radius: float, start_angle: float, sweep: float
               ) -> np.ndarray:
    """Points along a circle from start_angle through sweep radians (sign = direction),
    spaced so the chords stay within 1e-3 x radius of the arc; includes both ends."""
    steps = max(1, math.ceil(abs(sweep) / CHORD_ANGLE - 1e-12))
    angles = start_angle + np.linspace(0.0, sweep, steps + 1)
    return np.asarray(centre) + radius * np.c_[np.cos(angles), np.sin(angles)]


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


def tour_path(start: np.ndarray, turning_points: np.ndarray,
              loiters: list[tuple[np.ndarray, float, float] | None], *, turn_radius: float = 0.0,
              start_heading: float | None = None, end: np.ndarray | None = None) -> np.ndarray:
    """The polyline a vehicle flies: start -> turning points (-> end), with loiters.

    loiters[i], when given, is (centre, radius, sweep): at turning point i (on that circle)
    the vehicle flies `sweep` radians counter-clockwise around the centre before going on.
    With a turn radius, each turning point is passed with the heading of the chord from the
    previous exit to the next entry (so the vehicle goes through it, inside its disk), loiters
    are entered and left on their tangent, and consecutive poses are joined by Dubins paths.
    """
    start = np.asarray(start, dtype=float)
    entries, exits, arcs = [], [], []
    for point, loiter in zip(np.asarray(turning_points, dtype=float).reshape(-1, 2), loiters,
                             strict=True):
        if loiter is None:
            entries.append((point, None))
            exits.append((point, None))
            arcs.append(None)
            continue
        centre, radius, sweep = loiter
        angle = math.atan2(point[1] - centre[1], point[0] - centre[0])
        arc = circle_arc(centre, radius, angle, sweep)
        entries.append((arc[0], angle + math.pi / 2))
        exits.append((arc[-1], angle + sweep + math.pi / 2))
        arcs.append(arc)
    if end is not None:
        end = np.asarray(end, dtype=float)
        entries.append((end, None))
        exits.append((end, None))
        arcs.append(None)
    if turn_radius <= 0:
        pieces = [start[None]]
        for (entry, _), arc in zip(entries, arcs, strict=True):
            pieces.append(entry[None] if arc is None else arc)
        return _drop_repeats(np.vstack(pieces))
    # Headings where none is fixed: along the chord from the previous exit to the next entry.
    poses = [(start, start_heading)] + entries
    previous_exit = [start] + [e[0] for e in exits]
    headings = []
    for i, (point, heading) in enumerate(poses):
        if heading is not None:
            headings.append(heading)
            continue
        before = previous_exit[i - 1] if i > 0 else point
        after = entries[i][0] if i < len(entries) else point
        if i == 0 and len(entries):
            before, after = point, entries[0][0]
        delta = after - before
        if np.hypot(*delta) == 0:
            delta = point - before
        headings.append(math.atan2(delta[1], delta[0]) if np.hypot(*delta) > 0 else 0.0)
    free = [i for i, (_, heading) in enumerate(poses) if heading is None]
    departures = [start] + [e[0] for e in exits[:-1]]  # where leg i (into entries[i]) begins
    headings = _shorter_headings(headings, free, departures,
                                 [e[0] for e in entries], [arc is not None for arc in arcs],
                                 [e[1] for e in exits], turn_radius)
    pieces = [start[None]]
    pose = (start, headings[0])
    for i, (entry, _) in enumerate(entries):
        pieces.append(dubins_path(pose[0], pose[1], entry, headings[i + 1], turn_radius)[1:])
        if arcs[i] is not None:
            pieces.append(arcs[i][1:])
            pose = exits[i]
        else:
            pose = (entry, headings[i + 1])
    return _drop_repeats(np.vstack(pieces))


# Free headings are chosen among this many directions (plus the chord's), in a few sweeps.
_HEADING_CHOICES = 16
_HEADING_SWEEPS = 2


def _shorter_headings(headings: list[float], free: list[int], departures: list[np.ndarray],
                      arrivals: list[np.ndarray], loitered: list[bool],
                      exit_headings: list[float | None], radius: float) -> list[float]:
    """Headings at the free poses that shorten the Dubins legs next to them.

    The chord rule aims each turning point at its neighbours, which with a turn radius can
    force a loop (a sharp turn at a small disk just after the start); coordinate descent over
    a few directions per pose, keeping the current heading when nothing is shorter, removes
    such loops. Pose 0 is the start, pose i + 1 the entry of leg i; a loitered pose leaves
    with its loiter's heading, other poses with the heading they arrive with. A pose's legs
    depend only on its neighbours' headings, so the even and the odd poses are each updated
    all at once (one array evaluation per half sweep)."""
    result = np.asarray(headings, dtype=float)
    legs = len(arrivals)
    start_points, end_points = np.asarray(departures), np.asarray(arrivals)
    loitered_pose = np.r_[False, np.asarray(loitered, dtype=bool)]  # per pose
    fixed_exit = np.r_[0.0, [h if h is not None else 0.0 for h in exit_headings]]
    choices = 2 * math.pi * np.arange(_HEADING_CHOICES) / _HEADING_CHOICES
    free_poses = np.asarray(free, dtype=int)
    for _ in range(_HEADING_SWEEPS):
        for parity in (0, 1):
            poses = free_poses[free_poses % 2 == parity]
            if not len(poses):
                continue
            leaving = np.where(loitered_pose, fixed_exit, result)  # heading each leg starts with
            # The current heading first, so that it is kept on ties.
            trial = np.c_[result[poses], np.broadcast_to(choices, (len(poses), len(choices)))]
            total = np.zeros_like(trial)
            into = poses > 0  # the leg arriving at the pose
            if into.any():
                legs_in = poses[into] - 1
                total[into] += dubins_length(start_points[legs_in, None], leaving[legs_in, None],
                                             end_points[legs_in, None], trial[into], radius)
            out = (poses < legs) & ~loitered_pose[poses]  # the leg leaving with that heading
            if out.any():
                legs_out = poses[out]
                total[out] += dubins_length(start_points[legs_out, None], trial[out],
                                            end_points[legs_out, None],
                                            result[legs_out + 1, None], radius)
            best = total.argmin(axis=1)
            better = total[np.arange(len(poses)), best] < total[:, 0] * (1 - 1e-9)
            result[poses[better]] = trial[better, best[better]]
    return result.tolist()


def _drop_repeats(points: np.ndarray) -> np.ndarray:
    """Remove consecutive duplicate points (zero-length segments carry nothing)."""
    if len(points) < 2:
        return points
    keep = np.r_[True, np.hypot(*np.diff(points, axis=0).T) > 0]
    return points[keep]
