"""Ruin-and-recreate rounds on a close-enough tour, compiled with numba.

A round cuts out the turning points of a disk and of its nearest neighbours, puts every disk
the tour no longer touches back where it lengthens the tour least (at the best point of that
disk for that leg), undoes crossings (2-opt), and slides each turning point to the best point
of its disk between its two neighbours. That slide is coordinate descent on the convex
problem the SOCP of `shortest_through_disks` solves, so repeated it tends to the SOCP's
points for the order; a turning point whose neighbours' chord touches its disk anyway is cut
out (any disk that loses its touch is put back by the same insertion). On Mennell's instances
of up to 200 disks a round costs 0.3-1.3 ms, where a kick (a re-ordering through fixed points
and an SOCP) cost 25-60 ms, and unlike them it moves the disks a tour crosses in passing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .local_search import random_below

__all__ = ["segment_gap", "disk_rounds"]

_INSIDE = 1.0 - 1e-9  # new turning points sit this far inside their circle
_TOUCH = 1.0 - 1e-10  # a leg touches a disk within this share of its radius
_SLIDE_STEPS = 40  # golden-section steps of one best point (0.618^40: 4e-9 of the arc)
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_SLIDE_SWEEPS = 2  # sweeps over the turning points in a round
_REFINED_LEGS = 3  # legs whose best insertion point is refined (of the cheapest first guesses)


@njit(cache=True)
def _along(cx: float, cy: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Where on the segment a -> b (0 at a, 1 at b) the point nearest (cx, cy) lies."""
    dx, dy = bx - ax, by - ay
    return min(1.0, max(0.0, ((cx - ax) * dx + (cy - ay) * dy) / max(dx * dx + dy * dy, 1e-300)))


@njit(cache=True)
def segment_gap(cx: float, cy: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from (cx, cy) to the segment a -> b."""
    t = _along(cx, cy, ax, ay, bx, by)
    return math.hypot(cx - ax - t * (bx - ax), cy - ay - t * (by - ay))


@njit(cache=True)
def _via(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    return math.hypot(px - ax, py - ay) + math.hypot(bx - px, by - py)


@njit(cache=True)
def _best_point(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, r: float,
                steps: int) -> tuple[float, float]:
    """A point p of the disk (c, r) for the shortest a -> p -> b: on the segment where it
    touches the disk; else on the circle, on the shorter arc between the directions of a and
    b from c, where a golden-section search of `steps` steps looks for it (a and b lie
    outside, and along that arc one distance only grows as the other shrinks). The shortest
    of the points it meets and the circle's point nearest the segment is returned."""
    t = _along(cx, cy, ax, ay, bx, by)
    qx, qy = ax + t * (bx - ax), ay + t * (by - ay)
    gap = math.hypot(qx - cx, qy - cy)
    if gap <= r * _TOUCH:
        return qx, qy
    reach = r * _INSIDE
    bestx, besty = cx + reach * (qx - cx) / gap, cy + reach * (qy - cy) / gap
    if steps == 0:
        return bestx, besty
    best = _via(ax, ay, bx, by, bestx, besty)
    start = math.atan2(ay - cy, ax - cx)
    sweep = math.atan2(by - cy, bx - cx) - start
    sweep -= 2.0 * math.pi * round(sweep / (2.0 * math.pi))  # the shorter way round
    lo, hi = 0.0, 1.0
    for _ in range(steps):
        m1, m2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
        a1, a2 = start + m1 * sweep, start + m2 * sweep
        x1, y1 = cx + reach * math.cos(a1), cy + reach * math.sin(a1)
        x2, y2 = cx + reach * math.cos(a2), cy + reach * math.sin(a2)
        f1, f2 = _via(ax, ay, bx, by, x1, y1), _via(ax, ay, bx, by, x2, y2)
        if f1 < best:
            best, bestx, besty = f1, x1, y1
        if f2 < best:
            best, bestx, besty = f2, x2, y2
        if f1 <= f2:
            hi = m2
        else:
            lo = m1
    return bestx, besty


@njit(cache=True)
def _touched(ring: np.ndarray, size: int, cx: float, cy: float, r: float) -> bool:
    """Whether a leg of ring[:size] touches the disk (c, r)."""
    reach = r * _TOUCH
    for t in range(size - 1):
        if segment_gap(cx, cy, ring[t, 0], ring[t, 1], ring[t + 1, 0], ring[t + 1, 1]) <= reach:
            return True
    return False


@njit(cache=True)
def _length(ring: np.ndarray, size: int) -> float:
    total = 0.0
    for t in range(size - 1):
        total += math.hypot(ring[t + 1, 0] - ring[t, 0], ring[t + 1, 1] - ring[t, 1])
    return total


@njit(cache=True)
def _insert(centres: np.ndarray, radii: np.ndarray, ring: np.ndarray, ids: np.ndarray,
            size: int, disk: int, guesses: np.ndarray) -> int:
    """Put `disk` into the leg where it lengthens the tour least; returns the new size. Every
    leg is priced at the circle's point nearest it, the cheapest _REFINED_LEGS refined."""
    cx, cy, r = centres[disk, 0], centres[disk, 1], radii[disk]
    legs = size - 1
    for t in range(legs):
        px, py = _best_point(ring[t, 0], ring[t, 1], ring[t + 1, 0], ring[t + 1, 1], cx, cy, r, 0)
        guesses[t] = (_via(ring[t, 0], ring[t, 1], ring[t + 1, 0], ring[t + 1, 1], px, py)
                      - math.hypot(ring[t + 1, 0] - ring[t, 0], ring[t + 1, 1] - ring[t, 1]))
    best, best_leg, bestx, besty = np.inf, 0, cx, cy
    for t in np.argsort(guesses[:legs])[:_REFINED_LEGS]:
        px, py = _best_point(ring[t, 0], ring[t, 1], ring[t + 1, 0], ring[t + 1, 1], cx, cy, r,
                             _SLIDE_STEPS)
        extra = (_via(ring[t, 0], ring[t, 1], ring[t + 1, 0], ring[t + 1, 1], px, py)
                 - math.hypot(ring[t + 1, 0] - ring[t, 0], ring[t + 1, 1] - ring[t, 1]))
        if extra < best:
            best, best_leg, bestx, besty = extra, t, px, py
    for t in range(size, best_leg + 1, -1):
        ring[t, 0], ring[t, 1], ids[t] = ring[t - 1, 0], ring[t - 1, 1], ids[t - 1]
    ring[best_leg + 1, 0], ring[best_leg + 1, 1], ids[best_leg + 1] = bestx, besty, disk
    return size + 1


@njit(cache=True)
def _repair(centres: np.ndarray, radii: np.ndarray, ring: np.ndarray, ids: np.ndarray,
            size: int, state: np.ndarray, guesses: np.ndarray) -> int:
    """Insert every disk the tour does not touch and that has no turning point (a point the
    SOCP put on the circle may lie a rounding error outside it), in random order, skipping a
    disk an earlier insertion's legs touch, until none is left: an insertion replaces a leg,
    and a disk only that leg touched must be put back too. Returns the new size."""
    n = centres.shape[0]
    present = np.zeros(n, dtype=np.bool_)
    for t in range(1, size - 1):
        present[ids[t]] = True
    missing = np.empty(n, dtype=np.int64)
    while True:
        count = 0
        for j in range(n):
            if not present[j] and not _touched(ring, size, centres[j, 0], centres[j, 1],
                                               radii[j]):
                missing[count] = j
                count += 1
        if count == 0:
            return size
        for t in range(count - 1, 0, -1):
            k = random_below(state, t + 1)
            missing[t], missing[k] = missing[k], missing[t]
        for k in range(count):
            j = missing[k]
            if k == 0 or not _touched(ring, size, centres[j, 0], centres[j, 1], radii[j]):
                size = _insert(centres, radii, ring, ids, size, j, guesses)
                present[j] = True


@njit(cache=True)
def _two_opt(ring: np.ndarray, ids: np.ndarray, size: int) -> None:
    """First-improvement 2-opt on the fixed turning points (depot ends stay), to no gain
    above 1e-10 of the legs swapped (at most `size` passes: rounding cannot make it cycle)."""
    improved, passes = True, 0
    while improved and passes < size:
        improved, passes = False, passes + 1
        for i in range(size - 3):
            ax, ay, bx, by = ring[i, 0], ring[i, 1], ring[i + 1, 0], ring[i + 1, 1]
            ab = math.hypot(bx - ax, by - ay)
            for j in range(i + 2, size - 1):
                cx, cy, dx, dy = ring[j, 0], ring[j, 1], ring[j + 1, 0], ring[j + 1, 1]
                cd = math.hypot(dx - cx, dy - cy)
                gain = ab + cd - math.hypot(cx - ax, cy - ay) - math.hypot(dx - bx, dy - by)
                if gain > 1e-10 * (ab + cd):
                    lo, hi = i + 1, j
                    while lo < hi:
                        for axis in range(2):
                            ring[lo, axis], ring[hi, axis] = ring[hi, axis], ring[lo, axis]
                        ids[lo], ids[hi] = ids[hi], ids[lo]
                        lo += 1
                        hi -= 1
                    improved = True
                    bx, by = ring[i + 1, 0], ring[i + 1, 1]
                    ab = math.hypot(bx - ax, by - ay)


@njit(cache=True)
def _slide(centres: np.ndarray, radii: np.ndarray, ring: np.ndarray, ids: np.ndarray,
           size: int) -> int:
    """Each turning point to its disk's best point between its neighbours, or cut out when
    their chord touches the disk; returns the new size."""
    for _ in range(_SLIDE_SWEEPS):
        t = 1
        while t < size - 1:
            j = ids[t]
            cx, cy, r = centres[j, 0], centres[j, 1], radii[j]
            ax, ay, bx, by = ring[t - 1, 0], ring[t - 1, 1], ring[t + 1, 0], ring[t + 1, 1]
            if segment_gap(cx, cy, ax, ay, bx, by) <= r * _TOUCH and size > 3:
                for k in range(t, size - 1):
                    ring[k, 0], ring[k, 1], ids[k] = ring[k + 1, 0], ring[k + 1, 1], ids[k + 1]
                size -= 1
                continue
            ring[t, 0], ring[t, 1] = _best_point(ax, ay, bx, by, cx, cy, r, _SLIDE_STEPS)
            t += 1
    return size


@njit(cache=True)
def disk_rounds(centres: np.ndarray, radii: np.ndarray, near: np.ndarray,
                ring: np.ndarray, ids: np.ndarray, size: int, rounds: int, threshold: float,
                best_ring: np.ndarray, best_ids: np.ndarray, best_size: int,
                state: np.ndarray) -> tuple[int, int, float]:
    """`rounds` rounds from the current tour (ring[:size], the depot first and last, ids the
    disk of each turning point, -1 at the depot), which a round replaces when its length is
    below the current's or within `threshold` of the best's (record-to-record); the best
    tour is kept in best_ring / best_ids. near[j]: disk j and its nearest disks, nearest
    first. Returns the sizes of the current and the best tour, and the best's length."""
    capacity = ring.shape[0]
    trial, trial_ids = np.empty_like(ring), np.empty_like(ids)
    guesses = np.empty(capacity)
    gone = np.zeros(centres.shape[0], dtype=np.bool_)
    length, best = _length(ring, size), _length(best_ring, best_size)
    for _ in range(rounds):
        if size < 3:
            break
        seed = ids[1 + random_below(state, size - 2)]
        count = 1 + random_below(state, near.shape[1])
        for k in range(count):
            gone[near[seed, k]] = True
        kept = 0
        for t in range(size):
            if ids[t] < 0 or not gone[ids[t]]:
                trial[kept, 0], trial[kept, 1], trial_ids[kept] = ring[t, 0], ring[t, 1], ids[t]
                kept += 1
        for k in range(count):
            gone[near[seed, k]] = False
        trial_size = _repair(centres, radii, trial, trial_ids, kept, state, guesses)
        _two_opt(trial, trial_ids, trial_size)
        trial_size = _slide(centres, radii, trial, trial_ids, trial_size)
        trial_size = _repair(centres, radii, trial, trial_ids, trial_size, state, guesses)
        trial_length = _length(trial, trial_size)
        if trial_length < length or trial_length <= best * (1.0 + threshold):
            ring[:trial_size], ids[:trial_size] = trial[:trial_size], trial_ids[:trial_size]
            size, length = trial_size, trial_length
            if length < best * (1.0 - 1e-12):
                best_ring[:size], best_ids[:size] = ring[:size], ids[:size]
                best_size, best = size, length
    return size, best_size, best
