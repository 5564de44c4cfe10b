"""The polyline a vehicle flies through its turning points: straight legs, loiter circles and,
for a vehicle with a turn radius, Dubins curves with the free headings chosen to shorten them."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .dubins import dubins_leg, dubins_path
from .polyline import circle_arc, drop_repeats

__all__ = ["tour_path"]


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
        return drop_repeats(np.vstack(pieces))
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
    return drop_repeats(np.vstack(pieces))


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
    against the others' headings of before (compiled: `_descend_headings`)."""
    result = np.asarray(headings, dtype=float)
    loitered_pose = np.r_[False, np.asarray(loitered, dtype=bool)]  # per pose
    fixed_exit = np.r_[0.0, [h if h is not None else 0.0 for h in exit_headings]]
    _descend_headings(result, np.asarray(free, dtype=np.int64),
                      np.asarray(departures, dtype=float).reshape(-1, 2),
                      np.asarray(arrivals, dtype=float).reshape(-1, 2), loitered_pose,
                      fixed_exit, float(radius))
    return result.tolist()


@njit(cache=True)
def _descend_headings(result: np.ndarray, free: np.ndarray, departures: np.ndarray,
                      arrivals: np.ndarray, loitered_pose: np.ndarray, fixed_exit: np.ndarray,
                      radius: float) -> None:
    """`_shorter_headings`' sweeps on `result` in place: each free pose tries its current
    heading (first, so that ties keep it) and _HEADING_CHOICES directions, with the legs on
    either side of it, the poses of one parity against the others' headings of before."""
    legs = arrivals.shape[0]
    leaving = np.empty(result.shape[0])
    for _ in range(_HEADING_SWEEPS):
        for parity in range(2):
            for i in range(result.shape[0]):  # the heading each leg starts with
                leaving[i] = fixed_exit[i] if loitered_pose[i] else result[i]
            for pose in free:
                if pose % 2 != parity:
                    continue
                best_total, best_heading, first = math.inf, result[pose], math.inf
                for k in range(_HEADING_CHOICES + 1):
                    heading = result[pose] if k == 0 else (
                        2 * math.pi * (k - 1) / _HEADING_CHOICES)
                    total = 0.0
                    if pose > 0:  # the leg arriving at the pose
                        a, b = departures[pose - 1], arrivals[pose - 1]
                        total += dubins_leg(a[0], a[1], leaving[pose - 1], b[0], b[1],
                                            heading, radius)
                    if pose < legs and not loitered_pose[pose]:  # the leg leaving with it
                        a, b = departures[pose], arrivals[pose]
                        total += dubins_leg(a[0], a[1], heading, b[0], b[1],
                                            result[pose + 1], radius)
                    if k == 0:
                        first = total
                    if total < best_total:
                        best_total, best_heading = total, heading
                if best_total < first * (1 - 1e-9):
                    result[pose] = best_heading
