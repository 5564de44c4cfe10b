"""The close-enough TSP: a shortest closed tour from a depot that comes within a radius of
every centre (the routing half of the planner's disks, on its own)."""

from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..geometry import path_length, shortest_through_disks
from ..stop import Stop
from .disk_rounds import disk_rounds, segment_gap
from .local_search import route_search, seed_state
from .problem import NodePaths, RoutingProblem, RoutingStats
from .solve import solve_routing

__all__ = ["CloseEnoughTour", "CloseEnoughStats", "solve_close_enough"]

log = logging.getLogger("tourplan")

# Kicks per turning point of each re-ordering inside an alternation. Measured when the
# alternations followed double-bridge kicks of the best order (which the ruin-and-recreate
# rounds replaced): at 15 rather than 100, 3-5 x as many kicks fit in 10 s, and on 7 of
# Mennell's instances the gap to the best known fell from 0.7-8.5 % to 0.1-6.2 %.
_REORDER_KICKS_PER_DISK = 15
# A changed order re-solves its turning points only around what changed: the runs of
# positions whose disk or neighbours differ from the tour it came from, widened by this many
# positions each side, between the turning points kept on either side. Above
# _LOCAL_SHARE of the order changed, the whole order is solved again.
_LOCAL_MARGIN = 3
_LOCAL_SHARE = 0.5
# Starts besides the routing order: tours through the centres on distances less this share
# of both radii (0: through the centres). With 0.3 added, rat195rdmRad came within 0.01 % of
# its best known where both other starts led to 3.9 % (10 CPU-seconds, 2-core EPYC).
_START_SHRINKS = (0.0, 0.3)
# Ruin and recreate (`disk_rounds`): a round cuts out up to _RUIN disks near one another
# (1-16, at random); rounds run in batches of _ROUND_WORK / disks (one `stop.grant` each),
# accepted within a threshold of the best that falls from _THRESHOLD to 0 over the budget.
# Measured at 10 s on 9 of Mennell's instances, seeds 0-1 (2-core EPYC, one core): mean gap
# 0.74 / 0.49 / 0.22 / 0.26 / 0.34 % with up to 6 / 10 / 16 / 24 / 32 disks cut out;
# thresholds 0.3 % and 3 % gave 0.76 % and 0.51 % (with 10).
_RUIN = 16
_ROUND_WORK = 10_000
_THRESHOLD = 0.01
# The first order's share of the seconds (0.2 instead measured the same: 0.215 %).
_FIRST_SHARE = 0.5


@dataclass(frozen=True)
class CloseEnoughStats:
    """routing: the first order's routing; lengths: the best length after the alternations
    from each start; rounds: ruin-and-recreate rounds run."""

    routing: RoutingStats | None
    lengths: tuple[float, ...]
    rounds: int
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
        for i in range(centres.shape[0]):
            gap = segment_gap(centres[i, 0], centres[i, 1], starts[k, 0], starts[k, 1],
                              ends[k, 0], ends[k, 1])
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
    ring = np.ascontiguousarray(np.vstack([depot, points, depot]))
    detour = (np.hypot(*(ring[1:-1] - ring[:-2]).T) + np.hypot(*(ring[2:] - ring[1:-1]).T)
              - np.hypot(*(ring[2:] - ring[:-2]).T))
    candidates = np.argsort(-detour, kind="stable")
    candidates = candidates[detour[candidates] > 1e-12]
    return _drop_compiled(*_contiguous(centres), np.ascontiguousarray(radii, dtype=float),
                          ring, candidates.astype(np.int64))


@njit(cache=True)
def _drop_compiled(centres: np.ndarray, radii: np.ndarray, ring: np.ndarray,
                   candidates: np.ndarray) -> np.ndarray:
    """`_drop_passed` after its detours: point i (ring[i + 1]) is cut out when every disk its
    two legs touch is still touched by the chord or by another leg of the current tour."""
    size = ring.shape[0]
    keep = np.ones(size - 2, dtype=np.bool_)
    prev_of = np.arange(-1, size - 1)
    next_of = np.arange(1, size + 1)
    for i in candidates:
        k = i + 1
        a, b = prev_of[k], next_of[k]
        droppable = True
        for j in range(centres.shape[0]):
            cx, cy = centres[j, 0], centres[j, 1]
            near = radii[j] * (1 + 1e-9)
            if (segment_gap(cx, cy, ring[a, 0], ring[a, 1], ring[k, 0], ring[k, 1]) > near
                    and segment_gap(cx, cy, ring[k, 0], ring[k, 1], ring[b, 0], ring[b, 1])
                    > near):
                continue  # not at risk
            reach = radii[j] * (1 - 1e-9)
            if segment_gap(cx, cy, ring[a, 0], ring[a, 1], ring[b, 0], ring[b, 1]) <= reach:
                continue  # the chord touches it
            touched = False
            s = 0
            while s != size - 1:  # the other legs of the current tour
                t = next_of[s]
                if s != a and s != k and segment_gap(cx, cy, ring[s, 0], ring[s, 1],
                                                     ring[t, 0], ring[t, 1]) <= reach:
                    touched = True
                    break
                s = t
            if not touched:
                droppable = False
                break
        if droppable:
            keep[i] = False
            next_of[a], prev_of[b] = b, a
    return keep


def _changed_runs(order: np.ndarray, before: np.ndarray, margin: int) -> list[tuple[int, int]]:
    """Runs [lo, hi) of positions of `order` whose turning points must be solved again after
    `before` became `order`: a position is kept when its disk sat in `before` between the same
    two neighbours (the depot at either end counts as -1); the others, widened by `margin`."""
    where = {int(d): j for j, d in enumerate(before)}
    padded_before = np.r_[-1, before, -1]
    padded = np.r_[-1, order, -1]
    changed = np.ones(len(order), dtype=bool)
    for i, disk in enumerate(order.tolist()):
        j = where.get(disk)
        if (j is not None and padded_before[j] == padded[i]
                and padded_before[j + 2] == padded[i + 2]):
            changed[i] = False
    at = np.flatnonzero(changed)
    steps = np.zeros(len(order) + 1, dtype=np.int64)  # each change widened by the margin
    np.add.at(steps, np.maximum(at - margin, 0), 1)
    np.add.at(steps, np.minimum(at + margin + 1, len(order)), -1)
    changed = np.cumsum(steps[:-1]) > 0
    edges = np.diff(np.r_[0, changed.astype(np.int8), 0])
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(),
                    strict=True))


def solve_close_enough(centres: np.ndarray, radii: np.ndarray, depot: np.ndarray, *,
                       stop: Stop, seed: int = 0, passes: int = 12) -> CloseEnoughTour:
    """The close-enough TSP: a shortest closed tour from `depot` that comes within radii[i]
    of every centre (the routing half of the planner's disks, on its own).

    A first order comes from `solve_routing` on close-enough costs (centre distance less both
    radii, a lower bound on each leg). Then, alternately: the exact turning points of the
    order (`tourplan.geometry.shortest_through_disks`, a second-order cone program); disks the
    tour crosses anyway lose their turning point (the tour is re-solved without them and any
    disk left untouched is put back where it is cheapest); the order is re-optimised as a tour
    through the remaining points (iterated local search). Alternation starts from the routing
    order and from tours through the centres (_START_SHRINKS); after a step that changes the
    order only locally, only the changed runs' turning points are solved again. The best of
    them is improved by compiled ruin-and-recreate rounds (`disk_rounds`), whose best tour
    gets its turning points solved whole at the end. The best tour that touches every disk is
    returned; `order` lists only the disks that have a turning point, the others are crossed
    in passing.

    Budget: the first order gets half the seconds and 100 kicks per disk (at most 20,000) of
    its one-vehicle search; the alternations run to the end (`passes` at most from each
    start, each re-ordering with _REORDER_KICKS_PER_DISK kicks per turning point), ending
    early only when a clocked stop runs out; then one iteration of `stop` is one
    ruin-and-recreate round.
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
    routes = solve_routing(problem, stop=stop.share(_FIRST_SHARE, iterations=_first_kicks(n)),
                           seed=seed)
    state = seed_state(seed)

    def turning(order: np.ndarray, before: tuple[np.ndarray, np.ndarray] | None = None
                ) -> np.ndarray:
        """The shortest turning points of `order`; given the tour `before` it came from, only
        the runs that changed are solved again, between the kept points on either side (a
        feasible placement, 2-3 x cheaper per kick; the best tour is solved whole at the end)."""
        if before is not None:
            runs = _changed_runs(order, before[0], _LOCAL_MARGIN)
            if sum(hi - lo for lo, hi in runs) <= _LOCAL_SHARE * len(order):
                where = {int(d): j for j, d in enumerate(before[0])}
                points = np.array([before[1][where[d]] if d in where else centres[d]
                                   for d in order.tolist()]).reshape(-1, 2)
                for lo, hi in runs:
                    first = points[lo - 1] if lo > 0 else depot
                    last = points[hi] if hi < len(order) else depot
                    run = order[lo:hi]
                    points[lo:hi] = shortest_through_disks(first, centres[run], radii[run], last)
                return points
        return shortest_through_disks(depot, centres[order], radii[order], depot)

    def covering(order: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Put untouched disks back into the order (cheapest leg) until all are touched."""
        for _ in range(20):
            ring = np.vstack([depot, points, depot])
            missing = _uncovered(centres, radii, ring)
            if not len(missing):
                return order, points
            legs = _nearest_segments(*_contiguous(centres[missing], ring[:-1], ring[1:]))[1]
            order_before, order = order, list(order)
            for leg, j in sorted(zip(legs.tolist(), missing.tolist(), strict=True),
                                 reverse=True):
                order.insert(leg, j)
            order, before = np.asarray(order), (order_before, points)
            points = turning(order, before)
        raise RuntimeError("close-enough tour: disks left untouched")  # pragma: no cover

    history: list[float] = []

    def alternate(order: np.ndarray, points: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        best = (_closed_length(depot, points), order, points)
        for _ in range(passes):
            if stop.clocked and stop.remaining_seconds() <= 0:
                break
            keep = _drop_passed(centres, radii, depot, order, points)
            if not keep.all():
                order, points = covering(order[keep], turning(order[keep], (order, points)))
            # Re-order as a tour through the current turning points (node 0 = the depot).
            ring = np.vstack([depot, points])
            size = len(order)
            d = np.hypot(*(ring[:, None] - ring[None]).transpose(2, 0, 1))
            through = NodePaths(RoutingProblem(d, tuple(range(1, size + 1)), (0,), (0,),
                                               (1.0,)))
            kicks = _REORDER_KICKS_PER_DISK * size
            relabelled = route_search(through, 0, list(range(1, size + 1)), kicks=kicks,
                                      stall=kicks, state=state)
            candidate = order[np.asarray(relabelled, dtype=int) - 1]
            if not np.array_equal(candidate, order):
                order, points = covering(candidate, turning(candidate, (order, points)))
            length = _closed_length(depot, points)
            if length < best[0] * (1 - 1e-9):
                best = (length, order, points)
            else:
                break
        history.append(best[0])
        return best

    # Starts: the close-enough routing order, and tours through the centres (_START_SHRINKS).
    starts = [np.asarray(routes.orders[0]) - 1]
    for shrink in _START_SHRINKS:
        shrunk = np.maximum(spans - shrink * (ring_radii[:, None] + ring_radii[None, :]), 0.0)
        paths = NodePaths(RoutingProblem(shrunk, tuple(range(1, n + 1)), (0,), (0,), (1.0,)))
        starts.append(np.asarray(route_search(paths, 0, list(range(1, n + 1)),
                                              kicks=_first_kicks(n), stall=10**9,
                                              state=state)) - 1)
    best = min((alternate(*covering(o, turning(o))) for o in starts), key=lambda b: b[0])
    best, rounds = _ruin_and_recreate(centres, radii, depot, best, stop.share(1.0), state)
    length, order, points = best
    whole = covering(order, turning(order))  # the best order's points solved as a whole
    missed = _uncovered(centres, radii, np.vstack([depot, points, depot]))
    if len(missed):  # never returned: `covering` made `whole` touch every disk
        log.warning("close-enough tour: the rounds' best misses %d disks; re-solved", len(missed))
    if len(missed) or _closed_length(depot, whole[1]) < length:
        order, points = whole
        length = _closed_length(depot, points)
    stats = CloseEnoughStats(routes.stats, tuple(history), rounds, len(order),
                             time.perf_counter() - started)
    log.info("close-enough tour: %.6g after %d passes", length, len(history) - 1)
    return CloseEnoughTour(tuple(int(i) for i in order), points, length, stats)


def _ruin_and_recreate(centres: np.ndarray, radii: np.ndarray, depot: np.ndarray,
                       best: tuple[float, np.ndarray, np.ndarray], stop: Stop,
                       state: np.ndarray) -> tuple[tuple[float, np.ndarray, np.ndarray], int]:
    """`disk_rounds` from the tour `best` (length, order, turning points) for as long as
    `stop` grants rounds, in batches; the threshold of its record-to-record acceptance falls
    linearly from _THRESHOLD to 0 over the budget. Returns the best tour and the rounds run."""
    n = len(centres)
    capacity = n + 2
    ring, ids = np.empty((capacity, 2)), np.full(capacity, -1, dtype=np.int64)
    size = len(best[1]) + 2
    ring[0] = ring[size - 1] = depot
    ring[1:size - 1], ids[1:size - 1] = best[2], best[1]
    best_ring, best_ids = ring.copy(), ids.copy()
    best_size = size
    near = cKDTree(centres).query(centres, k=min(n, _RUIN))[1].reshape(n, -1).astype(np.int64)
    rounds = 0
    batch = max(1, _ROUND_WORK // n)
    while size >= 3 and (granted := stop.grant(batch)):
        threshold = _THRESHOLD * (1.0 - stop.spent())
        size, best_size, _ = disk_rounds(centres, radii, near, ring, ids, size, granted,
                                         threshold, best_ring, best_ids, best_size, state)
        rounds += granted
    order, points = best_ids[1:best_size - 1].copy(), best_ring[1:best_size - 1].copy()
    return (_closed_length(depot, points), order, points), rounds


def _first_kicks(size: int) -> int:
    """Kicks of the one-vehicle search for an order of `size` disks: 100 each, at most 20,000."""
    return int(min(20_000, 100 * size))
