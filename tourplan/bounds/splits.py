"""Splits: the fleet's exact min-max over a few targets far apart bounds the whole mission.

The sum-of-paths blocks (trees.py) bound the fleet's total and the shared-vehicle block
(shared.py) one vehicle's share of a few targets; neither sees that a min-max optimum must
balance its paths. This block solves the min-max exactly, for a set X of a few targets.

The argument. In a plan finishing by T, some vehicle comes within R_j(T) of every target j
(approach.py). Name one such vehicle for each target of X: that splits X into one group per
vehicle, some of them empty. Vehicle v touches the disks B(c_j, R_j) of its group G, so
(ordering G by the moment v first touches each disk, as in shared.py) its path is at least
the floor of the best visiting order of G,
    floor_v(G) = min over orders of (|s_v c_1| - R_1)+ + sum_i (|c_i c_{i+1}| - R_i - R_{i+1})+
                 (+ (|c_last e_v| - R_last)+ with a fixed end e_v),
and |s_v e_v| for an empty group; v flies at most V_v T. So T is refuted when every split of
X has a group with floor_v(G) > V_v T, that is when the min-max split value
    min over splits of max_v floor_v(G_v) / V_v
exceeds T. Larger T gives larger R_j, so smaller floors: the requirement weakens as T grows,
as bisection needs. Any X is valid; X only decides how strong the block is.

Computed exactly: the floor of every subset of X for each kind of vehicle by Held-Karp's
dynamic programme (2^N N^2), then the min-max split over the vehicles one at a time (3^N per
vehicle; with vehicles alike in start, end and speed the newest vehicle's group holds the
first target left, 3^N / 2). X is as large as _WORK allows (at most _MOST targets), chosen
once with all radii 0: spread by farthest points from the starts, then swaps of one target
that raise the split's value.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial.distance import cdist

from ..mission import Mission
from .shared import FleetKinds

__all__ = ["Splits"]

_WORK = 5_000_000  # subset pairs a split may enumerate (about 14 ms compiled)
_MOST = 16  # targets in X at most (the floors' table is 2^N x N)
_SWAPS = 12  # tries to raise the radius-0 value by swapping one target of X for another
_CANDIDATES = 64  # swaps draw from the targets farthest from every start


@njit(cache=True)
def _floors(start_gap: np.ndarray, end_gap: np.ndarray, pair_gap: np.ndarray,
            empty: float) -> np.ndarray:
    """The floor of every subset of N targets (bit j: target j), over the best visiting order:
    start_gap[j] to the first, pair_gap between consecutive ones, end_gap[j] after the last
    (zeros for a free end); `empty` for the empty subset."""
    size = start_gap.shape[0]
    full = 1 << size
    path = np.full((full, size), np.inf)  # path[S, j]: through S from the start, ending at j
    for j in range(size):
        path[1 << j, j] = start_gap[j]
    for subset in range(1, full):
        for j in range(size):
            here = path[subset, j]
            if here == np.inf:
                continue
            for k in range(size):
                if subset & (1 << k) == 0:
                    longer = here + pair_gap[j, k]
                    if longer < path[subset | (1 << k), k]:
                        path[subset | (1 << k), k] = longer
    floors = np.empty(full)
    floors[0] = empty
    for subset in range(1, full):
        best = np.inf
        for j in range(size):
            if subset & (1 << j):
                best = min(best, path[subset, j] + end_gap[j])
        floors[subset] = best
    return floors


@njit(cache=True)
def _split(tables: np.ndarray, alike: bool) -> float:
    """min over splits of all N targets into one group per vehicle (row v of `tables`: each
    subset's floor for vehicle v, seconds) of the largest group's floor. Vehicle by vehicle:
    best[U] is the value of U over the vehicles so far; with vehicles alike, the newest one
    is idle or its group holds U's lowest target (groups are interchangeable)."""
    vehicles, full = tables.shape
    best = tables[0].copy()
    for v in range(1, vehicles):
        last = v == vehicles - 1
        after = np.empty(full) if not last else best
        for union in range(full - 1 if last else 0, full):
            value = max(best[union], tables[v, 0])  # vehicle v idle
            if alike:
                low = union & -union
                rest = union ^ low
                part = rest
                while True:  # the groups holding the lowest target: low | subsets of rest
                    group = low | part
                    value = min(value, max(tables[v, group], best[union ^ group]))
                    if part == 0:
                        break
                    part = (part - 1) & rest
            else:
                group = union
                while group:
                    value = min(value, max(tables[v, group], best[union ^ group]))
                    group = (group - 1) & union
            if last:
                return value
            after[union] = value
        best = after
    return best[full - 1]


class Splits:
    """The split block of one mission: a set X of targets and the fleet's vehicle kinds."""

    def __init__(self, mission: Mission) -> None:
        vehicles = mission.vehicles
        kinds = FleetKinds.of(mission)
        self.kind_of, self.alike = kinds.kind_of, len(kinds.speed) == 1
        self.starts, self.ends, self.fixed, self.speed = (kinds.starts, kinds.ends, kinds.fixed,
                                                          kinds.speed)
        self.empty = np.where(self.fixed, np.hypot(*(self.starts - self.ends).T), 0.0)
        centres = np.asarray(mission.positions, dtype=float).reshape(-1, 2)
        self.size = _affordable(len(centres), len(vehicles), self.alike)
        self.targets = np.zeros(0, dtype=int)
        if len(vehicles) == 1 or self.size <= len(vehicles):
            return  # one path (Held-Karp bounds it), or a group per target: the reach block
        self._centres = centres
        ranked = kinds.farthest_first(centres)
        chosen = _spread(centres, self.starts, ranked[:max(self.size, _CANDIDATES)], self.size)
        self.targets = self._swapped(chosen, ranked[:_CANDIDATES])

    @property
    def active(self) -> bool:
        return len(self.targets) > 0

    def seconds(self, radii: np.ndarray) -> float:
        """The min-max split value of X at the mission's radii R_j (nan radius: inf)."""
        near = radii[self.targets]
        if np.isnan(near).any():
            return math.inf
        centres = self._centres[self.targets]
        pair = np.maximum(0.0, cdist(centres, centres) - near[:, None] - near[None, :])
        start = np.maximum(0.0, cdist(centres, self.starts) - near[:, None])
        end = np.where(self.fixed, np.maximum(0.0, cdist(centres, self.ends) - near[:, None]),
                       0.0)
        tables = np.array([_floors(start[:, k], end[:, k], pair, self.empty[k]) / self.speed[k]
                           for k in range(len(self.speed))])
        return float(_split(np.ascontiguousarray(tables[self.kind_of]), self.alike))

    def _swapped(self, chosen: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """`chosen` after _SWAPS tries to swap one of its targets for a candidate, each kept
        when it raises the radius-0 value (a fixed random sequence: the same X every run)."""
        zero = np.zeros(len(self._centres))
        self.targets = chosen
        value = self.seconds(zero)
        outside = np.setdiff1d(candidates, chosen)
        rng = np.random.default_rng(0)
        for _ in range(_SWAPS if len(outside) else 0):
            i, j = rng.integers(len(chosen)), rng.integers(len(outside))
            trial = chosen.copy()
            trial[i] = outside[j]
            self.targets = trial
            if (tried := self.seconds(zero)) > value:
                outside[j] = chosen[i]
                chosen, value = trial, tried
        return chosen


def _affordable(targets: int, vehicles: int, alike: bool) -> int:
    """The largest N <= min(targets, _MOST) whose split fits in _WORK subset pairs."""
    for size in range(min(targets, _MOST), 0, -1):
        if max(1, vehicles - 1) * 3**size / (2 if alike else 1) <= _WORK:
            return size
    return 0


def _spread(centres: np.ndarray, starts: np.ndarray, pool: np.ndarray, size: int) -> np.ndarray:
    """`size` targets of `pool` (the farthest to go to first), each next one the farthest
    from the starts and from those chosen."""
    chosen = [int(pool[0])]
    gap = np.minimum(cdist(centres[pool], starts).min(axis=1),
                     np.hypot(*(centres[pool] - centres[pool[0]]).T))
    while len(chosen) < size:
        pick = int(np.argmax(gap))
        chosen.append(int(pool[pick]))
        gap = np.minimum(gap, np.hypot(*(centres[pool] - centres[pool[pick]]).T))
    return np.array(chosen)
