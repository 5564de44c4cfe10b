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
and |s_v e_v| for an empty group; v flies at most V_v T. So T is refuted when no split of X
gives every vehicle a group that fits it, floor_v(G_v) <= V_v T; and there is none when no
choice of one fitting group per vehicle covers X (groups may overlap there; a split is such
a choice). Larger T gives larger R_j, so smaller floors and longer reaches: the requirement
weakens as T grows, as bisection needs. Any X is valid; X only decides how strong the block
is.

Computed exactly, in two steps.
- The floors. Held-Karp's dynamic programme gives the floor of every subset of X at base
  radii R^0 <= R_j(T) (2^N N^2; bound.py takes R_j of the largest T refuted so far). At
  R_j(T) = R^0_j + d_j every floor is at least that floor less 2 sum_{j in G} d_j: a target
  enters at most two gaps of an order, and (x - d)+ >= x+ - d.
- The cover. By inclusion and exclusion over the targets left out, the number of choices
  of one fitting group per vehicle that cover X is the sum over S within X of
  (-1)^|X - S| prod_v z_v(S), z_v(S) the number of groups within S that fit v (a zeta
  transform: 2^N N per kind). The count is below 2^(N m); it is computed modulo 2^64 and
  modulo the prime 2^31 - 1, so for N m <= 94 it is zero exactly when both residues are
  (Chinese remainder theorem).
Two sets X are tried, chosen once with all radii 0, each as large as _MOST, the count's
N m <= 94 and _WORK allow: by the shared-vehicle block's greedy rule (targets whose triples
have long floors; the stronger on a grid with the depot at a corner, rat99), and spread by
farthest points from the starts (the stronger on 2 of 4 mixed_speeds missions, equal on a
third, and on the tests' poorly visible mission of seed 5: 30 targets, 2 alike vehicles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial.distance import cdist

from ..mission import Mission
from .shared import FleetKinds, SharedVehicle

__all__ = ["SplitFloors", "Splits"]

_MOST = 19  # targets in X at most (the floors' table is 2^N x N)
_WORK = 2.0e8  # Held-Karp steps (2^N N^2 per start and end) at most: about 0.13 s
_COUNTED_BITS = 94  # N m up to this: the cover count is below 2^64 (2^31 - 1)
_PRIME = 2**31 - 1
_SHARE = 2  # one X by the greedy rule: the smallest floor of the triples (q = 2) it completes
_CANDIDATES = 64  # the other X spread over the targets farthest from every start


@njit(cache=True)
def _floors(start_gap: np.ndarray, end_gap: np.ndarray, pair_gap: np.ndarray,
            empty: float) -> np.ndarray:
    """The floor of every subset of N targets (bit j: target j), over the best visiting order:
    start_gap[j] to the first, pair_gap between consecutive ones, end_gap[j] after the last
    (zeros for a free end); `empty` for the empty subset."""
    size = start_gap.shape[0]
    full = 1 << size
    # path[S, k]: through S from the start, ending at k (inf for k outside S: the inner
    # minimum needs no test of membership, which makes it about twice as fast)
    path = np.full((full, size), np.inf)
    into = pair_gap.T.copy()  # into[k, j]: the gap from j to k
    floors = np.empty(full)
    floors[0] = empty
    for subset in range(1, full):
        best = np.inf
        for k in range(size):
            if subset & (1 << k) == 0:
                continue
            before = subset ^ (1 << k)
            if before == 0:
                here = start_gap[k]
            else:
                here = np.inf
                for j in range(size):
                    here = min(here, path[before, j] + into[k, j])
            path[subset, k] = here
            best = min(best, here + end_gap[k])
        floors[subset] = best
    return floors


@njit(cache=True)
def _covered(fits: np.ndarray, copies: np.ndarray) -> bool:
    """Whether one group per vehicle, each fitting its vehicle (fits[k, G]: group G fits a
    vehicle of kind k; copies[k] vehicles of kind k), can cover all N targets: the cover
    count modulo 2^64 (unsigned wrap-around) and modulo _PRIME, nonzero in either."""
    kinds, full = fits.shape
    prime = np.uint64(_PRIME)
    wide = np.ones(full, dtype=np.uint64)  # prod_v z_v(S) modulo 2^64
    narrow = np.ones(full, dtype=np.uint64)  # and modulo the prime
    within = np.empty(full, dtype=np.uint64)
    for k in range(kinds):
        for subset in range(full):
            within[subset] = np.uint64(1) if fits[k, subset] else np.uint64(0)
        bit = 1
        while bit < full:  # within[S]: the fitting groups inside S (below 2^N < the prime)
            for subset in range(full):
                if subset & bit:
                    within[subset] += within[subset ^ bit]
            bit <<= 1
        for subset in range(full):
            for _ in range(copies[k]):
                wide[subset] *= within[subset]
                narrow[subset] = narrow[subset] * within[subset] % prime
    wide_sum, narrow_sum = np.uint64(0), np.uint64(0)
    for subset in range(full):
        left, odd = (full - 1) ^ subset, False
        while left:
            left &= left - 1
            odd = not odd
        if odd:
            wide_sum -= wide[subset]
            narrow_sum = (narrow_sum + prime - narrow[subset]) % prime
        else:
            wide_sum += wide[subset]
            narrow_sum = (narrow_sum + narrow[subset]) % prime
    return wide_sum != 0 or narrow_sum != 0


@dataclass(frozen=True)
class SplitFloors:
    """Every subset's floor of a set X at base radii (metres), a row per kind of vehicle."""

    targets: np.ndarray  # X
    tables: np.ndarray
    base: np.ndarray  # X's base radii


class Splits:
    """The split block of one mission: its sets X and the fleet's vehicle kinds."""

    def __init__(self, mission: Mission, shared: SharedVehicle) -> None:
        kinds = FleetKinds.of(mission)
        self.speed = kinds.speed
        self.copies = np.bincount(kinds.kind_of, minlength=len(kinds.speed))
        self.starts, self.ends, self.fixed = kinds.starts, kinds.ends, kinds.fixed
        self.empty = np.where(self.fixed, np.hypot(*(self.starts - self.ends).T), 0.0)
        # Kinds alike but in speed share their floors (metres): one table per way.
        ways, self._first_of_way, self._way_of = np.unique(
            np.c_[self.starts, self.ends, self.fixed], axis=0, return_index=True,
            return_inverse=True)
        self._way_of = self._way_of.reshape(-1)
        self._centres = np.asarray(mission.positions, dtype=float).reshape(-1, 2)
        vehicles = len(mission.vehicles)
        size = _affordable(len(self._centres), vehicles, len(ways))
        self.sets: list[np.ndarray] = []
        if vehicles > 1 and size > vehicles:  # else one path (Held-Karp) or the reach block
            greedy = shared.chosen(size, _SHARE)
            ranked = kinds.farthest_first(self._centres)
            spread = _spread(self._centres, self.starts, ranked[:max(size, _CANDIDATES)], size)
            self.sets = [greedy] + ([spread] if set(spread) != set(greedy) else [])

    @property
    def active(self) -> bool:
        return len(self.sets) > 0

    def floors_work(self, targets: np.ndarray) -> float:
        """Held-Karp's steps for the floors of X = targets."""
        return _work(len(targets), len(self._first_of_way))

    def floors(self, targets: np.ndarray, base: np.ndarray) -> SplitFloors:
        """The floors of the subsets of X = targets at the mission's radii `base` (nan: 0)."""
        near = np.nan_to_num(base[targets])
        centres = self._centres[targets]
        pair = np.maximum(0.0, cdist(centres, centres) - near[:, None] - near[None, :])
        start = np.maximum(0.0, cdist(centres, self.starts) - near[:, None])
        end = np.where(self.fixed, np.maximum(0.0, cdist(centres, self.ends) - near[:, None]),
                       0.0)
        tables = np.array([_floors(start[:, k], end[:, k], pair, self.empty[k])
                           for k in self._first_of_way])
        return SplitFloors(targets, tables[self._way_of], near)

    def refutes(self, seconds: float, radii: np.ndarray, floors: SplitFloors) -> bool:
        """Whether no groups that fit their vehicles by T = seconds cover X, at the mission's
        radii R_j(T) (at least floors' base radii; nan: refuted, the fleet cannot collect)."""
        near = radii[floors.targets]
        if np.isnan(near).any():
            return True
        gained = _subset_sums(2.0 * np.maximum(0.0, near - floors.base))
        shortest = np.maximum(floors.tables - gained, 0.0)
        shortest[:, 0] = floors.tables[:, 0]
        fits = shortest <= (self.speed * seconds)[:, None]
        return not _covered(fits, self.copies)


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


def _subset_sums(values: np.ndarray) -> np.ndarray:
    """sum_{j in S} values[j] for every subset S (bit j: values[j])."""
    sums = np.zeros(1)
    for value in values:
        sums = np.concatenate([sums, sums + value])
    return sums


def _affordable(targets: int, vehicles: int, ways: int) -> int:
    """The largest N <= min(targets, _MOST) whose count is exact and floors fit in _WORK."""
    most = min(targets, _MOST, _COUNTED_BITS // vehicles)
    for size in range(most, 0, -1):
        if _work(size, ways) <= _WORK:
            return size
    return 0


def _work(size: int, ways: int) -> float:
    return ways * 2.0**size * size * size
