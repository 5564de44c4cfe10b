"""The close-enough TSP: a shortest closed tour from a depot that comes within a radius of
every centre (the routing half of the planner's disks, on its own)."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from ..geometry import path_length, shortest_through_disks
from ..stop import Stop
from .local_search import double_bridge, route_search, seed_state
from .problem import NodePaths, RoutingProblem, RoutingStats
from .solve import solve_routing

__all__ = ["CloseEnoughTour", "CloseEnoughStats", "solve_close_enough"]

log = logging.getLogger("tourplan")

_KICK_WINDOW = 12  # a kick swaps two runs within this many turning points
# Kicks per turning point of each re-ordering inside an alternation. A few suffice there (the
# order only moves near the last double bridge): at 15 rather than 100, 3-5 x as many double
# bridges fit in 10 s, and on 7 of Mennell's instances the gap to the best known fell from
# 0.7-8.5 % to 0.1-6.2 % (10 s each, 2-core EPYC under load).
_REORDER_KICKS_PER_DISK = 15


@dataclass(frozen=True)
class CloseEnoughStats:
    """routing: the first order's routing; lengths: the best length after each alternation
    (the two starts, then each kick); kicks: kick rounds run."""

    routing: RoutingStats | None
    lengths: tuple[float, ...]
    kicks: int
    turning_points: int
    wall_s: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class CloseEnoughTour:
    """A closed tour from a depot that touches every disk: the visiting order, the turning
    point in each disk (in that order) and the tour length."""

    order: tuple[int, ...]
    points: np.ndarray
    length: float
    stats: CloseEnoughStats


def _closed_length(depot: np.ndarray, points: np.ndarray) -> float:
    ring = np.vstack([depot, points, depot])
    return path_length(ring)


@njit(cache=True)
def _nearest_segments(centres: np.ndarray, starts: np.ndarray,
                      ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each centre, the distance to the nearest of the segments starts[k] -> ends[k]
    and that segment's index (compiled: the kick loop asks this thousands of times)."""
    gaps = np.full(centres.shape[0], np.inf)
    nearest = np.zeros(centres.shape[0], dtype=np.int64)
    for k in range(starts.shape[0]):
        ax, ay = starts[k, 0], starts[k, 1]
        dx, dy = ends[k, 0] - ax, ends[k, 1] - ay
        length2 = max(dx * dx + dy * dy, 1e-300)
        for i in range(centres.shape[0]):
            t = min(1.0, max(0.0, ((centres[i, 0] - ax) * dx + (centres[i, 1] - ay) * dy)
                             / length2))
            gap = math.hypot(centres[i, 0] - ax - t * dx, centres[i, 1] - ay - t * dy)
            if gap < gaps[i]:
                gaps[i], nearest[i] = gap, k
    return gaps, nearest


def _contiguous(*arrays: np.ndarray) -> list[np.ndarray]:
    return [np.ascontiguousarray(a, dtype=float).reshape(-1, 2) for a in arrays]


def _gaps(centres: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    return _nearest_segments(*_contiguous(centres, starts, ends))[0]


def _uncovered(centres: np.ndarray, radii: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Indices of disks the closed polyline `ring` (first = last point) does not touch."""
    gap = _gaps(centres, ring[:-1], ring[1:])
    return np.flatnonzero(gap > radii * (1 + 1e-9) + 1e-12)


def _drop_passed(centres: np.ndarray, radii: np.ndarray, depot: np.ndarray,
                 order: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Positions of `order` to keep: a disk whose turning point can be cut out (its two legs
    replaced by the chord) while the tour still touches it and every disk near those legs is
    dropped, the largest detours first. Returns a boolean mask over the order."""
    ring = np.vstack([depot, points, depot])
    keep = np.ones(len(order), dtype=bool)
    prev_of = np.arange(-1, len(order) + 1)  # over ring indices: point i is ring[i + 1]
    next_of = np.arange(1, len(order) + 3)
    detour = (np.hypot(*(ring[1:-1] - ring[:-2]).T) + np.hypot(*(ring[2:] - ring[1:-1]).T)
              - np.hypot(*(ring[2:] - ring[:-2]).T))
    alive = np.ones(len(ring), dtype=bool)
    for i in np.argsort(-detour, kind="stable"):
        if detour[i] <= 1e-12:
            break
        k = i + 1
        a, b = prev_of[k], next_of[k]
        chord_a, chord_b = ring[a][None], ring[b][None]
        # Disks touched by the two legs through point k are at risk; each must still be
        # touched by the chord or by another leg of the tour.
        legs_a = np.vstack([ring[a], ring[k]])
        legs_b = np.vstack([ring[k], ring[b]])
        near = _gaps(centres, legs_a, legs_b) <= radii * (1 + 1e-9)
        risk = np.flatnonzero(near)
        if len(risk):
            live = np.flatnonzero(alive[:-1])
            others = live[(live != a) & (live != k)]
            d_other = (_gaps(centres[risk], ring[others], ring[next_of[others]]) if len(others)
                       else np.full(len(risk), np.inf))
            reach = np.minimum(d_other, _gaps(centres[risk], chord_a, chord_b))
            if (reach > radii[risk] * (1 - 1e-9)).any():
                continue
        keep[i] = False
        alive[k] = False
        next_of[a], prev_of[b] = b, a
    return keep


def solve_close_enough(centres: np.ndarray, radii: np.ndarray, depot: np.ndarray, *,
                       stop: Stop, seed: int = 0, passes: int = 12) -> CloseEnoughTour:
    """The close-enough TSP: a shortest closed tour from `depot` that comes within radii[i]
    of every centre (the routing half of the planner's disks, on its own).

    A first order comes from `solve_routing` on close-enough costs (centre distance less both
    radii, a lower bound on each leg). Then, alternately: the exact turning points of the
    order (`tourplan.geometry.shortest_through_disks`, a second-order cone program); disks the
    tour crosses anyway lose their turning point (the tour is re-solved without them and any
    disk left untouched is put back where it is cheapest); the order is re-optimised as a tour
    through the remaining points (iterated local search). The best tour that touches every
    disk is returned; `order` lists only the disks that have a turning point, the others are
    crossed in passing.

    Budget: the first order gets half the seconds and 100 kicks per disk (at most 20,000) of
    its one-vehicle search; then one iteration of `stop` is one kick round (a double bridge of
    the best order and up to `passes` alternations from there, each re-ordering with
    _REORDER_KICKS_PER_DISK kicks per turning point). Alternation passes end early
    only when a clocked stop runs out.
    """
    started = time.perf_counter()  # for the statistics only
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float)
    depot = np.asarray(depot, dtype=float)
    n = len(centres)
    if n == 0:
        return CloseEnoughTour((), centres.copy(), 0.0, CloseEnoughStats(None, (), 0, 0, 0.0))
    nodes = np.vstack([depot, centres])
    spans = np.hypot(*(nodes[:, None] - nodes[None]).transpose(2, 0, 1))
    ring_radii = np.r_[0.0, radii]
    costs = np.maximum(spans - ring_radii[:, None] - ring_radii[None, :], 0.0)
    problem = RoutingProblem(costs, tuple(range(1, n + 1)), (0,), (0,), (1.0,))
    routes = solve_routing(problem, stop=stop.share(0.5, iterations=_first_kicks(n)), seed=seed)
    state = seed_state(seed)

    def turning(order: np.ndarray) -> np.ndarray:
        return shortest_through_disks(depot, centres[order], radii[order], depot)

    def covering(order: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Put untouched disks back into the order (cheapest leg) until all are touched."""
        for _ in range(20):
            ring = np.vstack([depot, points, depot])
            missing = _uncovered(centres, radii, ring)
            if not len(missing):
                return order, points
            legs = _nearest_segments(*_contiguous(centres[missing], ring[:-1], ring[1:]))[1]
            order = list(order)
            for leg, j in sorted(zip(legs.tolist(), missing.tolist(), strict=True),
                                 reverse=True):
                order.insert(leg, j)
            order = np.asarray(order)
            points = turning(order)
        raise RuntimeError("close-enough tour: disks left untouched")  # pragma: no cover

    history: list[float] = []

    def alternate(order: np.ndarray, points: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        best = (_closed_length(depot, points), order, points)
        for _ in range(passes):
            if stop.clocked and stop.remaining_seconds() <= 0:
                break
            keep = _drop_passed(centres, radii, depot, order, points)
            if not keep.all():
                order, points = covering(order[keep], turning(order[keep]))
            # Re-order as a tour through the current turning points (node 0 = the depot).
            ring = np.vstack([depot, points])
            size = len(order)
            d = np.hypot(*(ring[:, None] - ring[None]).transpose(2, 0, 1))
            through = NodePaths(RoutingProblem(d, tuple(range(1, size + 1)), (0,), (0,),
                                               (1.0,)))
            kicks = _REORDER_KICKS_PER_DISK * size
            relabelled = route_search(through, 0, list(range(1, size + 1)), kicks=kicks,
                                      stall=kicks, state=state)
            candidate = order[np.asarray(relabelled) - 1]
            if not np.array_equal(candidate, order):
                order, points = covering(candidate, turning(candidate))
            length = _closed_length(depot, points)
            if length < best[0] * (1 - 1e-9):
                best = (length, order, points)
            else:
                break
        history.append(best[0])
        return best

    # Two starts: the close-enough routing order, and the tour through the centres.
    starts = [np.asarray(routes.orders[0]) - 1]
    centre_paths = NodePaths(RoutingProblem(spans, tuple(range(1, n + 1)), (0,), (0,), (1.0,)))
    starts.append(np.asarray(route_search(centre_paths, 0, list(range(1, n + 1)),
                                          kicks=_first_kicks(n), stall=10**9, state=state)) - 1)
    best = min((alternate(*covering(o, turning(o))) for o in starts), key=lambda b: b[0])
    kicks = 0
    while len(best[1]) >= 8 and not stop():
        # Perturb the best order by a local double bridge, then alternate again from there.
        order = double_bridge(best[1], state, window=_KICK_WINDOW)
        kicks += 1
        trial = alternate(*covering(order, turning(order)))
        if trial[0] < best[0] * (1 - 1e-9):
            best = trial
    length, order, points = best
    stats = CloseEnoughStats(routes.stats, tuple(history), kicks, len(order),
                             time.perf_counter() - started)
    log.info("close-enough tour: %.6g after %d passes", length, len(history) - 1)
    return CloseEnoughTour(tuple(int(i) for i in order), points, length, stats)


def _first_kicks(size: int) -> int:
    """Kicks of the one-vehicle search for an order of `size` disks: 100 each, at most 20,000."""
    return int(min(20_000, 100 * size))
