"""Shared vehicles: among any q m + 1 targets, one of the m vehicles comes near q + 1 of them.

The sum-of-paths blocks (trees.py) bound the fleet's total path, so with m equal vehicles they
certify at most about TSP / m; a min-max optimum is often well above that (every vehicle pays
its own way out to the targets and back). This block bounds one vehicle's path instead.

The argument. In a plan finishing by T, some vehicle comes within R_j(T) of every target j
(approach.py). Name one such vehicle for each target of a set S of q m + 1 targets: by the
pigeonhole principle some vehicle v is named for q + 1 of them, a subset C. Order C by the
moment v first touches each disk B(c_j, R_j), and let p_1, ..., p_{q+1} be those points. By
the triangle inequality v's path is at least |s_v p_1| + sum_i |p_i p_{i+1}| (+ |p_{q+1} e_v|
with a fixed end e_v), and since p_i lies in B_i that is at least
    (|s_v c_1| - R_1)+ + sum_i (|c_i c_{i+1}| - R_i - R_{i+1})+ (+ (|c_{q+1} e_v| - R_{q+1})+),
the floor of that visiting order. v flies at most V_v T. So T is refuted when, for every
vehicle v, every (q + 1)-subset C of S and every order of C, the floor exceeds V_v T. Larger
T gives larger R_j (approach.py), smaller floors and a longer V_v T: the requirement weakens
as T grows, as bisection needs. Any S is valid; S only decides how strong the block is.

S is chosen once, with all radii 0 (the Corollary-1 limit): greedily (the next target is the
one that keeps the smallest floor largest, the first the one farthest to go to), among the
targets with the largest single-target floor.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.spatial.distance import cdist

from ..mission import Mission

__all__ = ["FleetKinds", "SharedVehicle"]

_ORDERS = 10_000  # visiting orders (subsets x permutations) per set size, at most
_CANDIDATES = 128  # targets considered for the sets: those with the largest one-target floor


@dataclass(frozen=True)
class FleetKinds:
    """The fleet's vehicles by kind: vehicles alike in start, end and speed have the same
    floors, so the blocks bound one column per kind (rows in np.unique's order)."""

    starts: np.ndarray
    ends: np.ndarray  # the start again where the end is free
    fixed: np.ndarray  # whether the kind's end is fixed
    speed: np.ndarray
    kind_of: np.ndarray  # each vehicle's kind

    @classmethod
    def of(cls, mission: Mission) -> FleetKinds:
        rows = np.array([(*v.start, *(v.end or v.start), v.end is not None, v.speed)
                         for v in mission.vehicles])
        kinds, kind_of = np.unique(rows, axis=0, return_inverse=True)
        return cls(kinds[:, :2], kinds[:, 2:4], kinds[:, 4] > 0, kinds[:, 5],
                   kind_of.reshape(-1))

    def farthest_first(self, centres: np.ndarray) -> np.ndarray:
        """Target indices by their one-target floor at radius 0, largest first: the time the
        fastest kind takes to reach the target (and go on to its fixed end)."""
        alone = cdist(centres, self.starts) + np.where(self.fixed, cdist(centres, self.ends), 0.0)
        return np.argsort(-(alone / self.speed).min(axis=1), kind="stable")


class SharedVehicle:
    """The pigeonhole block of one mission: sets S of q m + 1 targets, for every q whose
    orders fit in _ORDERS, and their visiting orders."""

    def __init__(self, mission: Mission) -> None:
        vehicles = len(mission.vehicles)
        kinds = FleetKinds.of(mission)
        starts, ends, fixed, self.speed = kinds.starts, kinds.ends, kinds.fixed, kinds.speed
        centres = np.asarray(mission.positions)
        # One-target floors at radius 0 decide the pool; from here on, indices are the pool's.
        self.targets = kinds.farthest_first(centres)[:_CANDIDATES]
        pool = centres[self.targets]
        self.reach = cdist(pool, starts)  # (pool, kinds)
        self.back = np.where(fixed, cdist(pool, ends), np.nan)  # nan: a free end
        self.pair = cdist(pool, pool)
        self.orders: list[np.ndarray] = []  # per q: (orders, q + 1) pool indices
        chosen: list[int] = []
        for q in itertools.count(1):
            size = q * vehicles + 1
            if size > len(pool) or math.comb(size, q + 1) * math.factorial(q + 1) > _ORDERS:
                break
            chosen = self._grow(chosen, size, q)
            self.orders.append(np.array(chosen)[_visiting_orders(size, q + 1)])

    def _floors(self, orders: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(orders, kinds) floor of each visiting order's path (pool indices) for each kind
        of vehicle, over the pool's radii, in seconds (divided by the kind's speed)."""
        first, last = orders[:, 0], orders[:, -1]
        total = np.maximum(0.0, self.reach[first] - radii[first][:, None])
        total += np.nan_to_num(np.maximum(0.0, self.back[last] - radii[last][:, None]))
        if orders.shape[1] > 1:
            a, b = orders[:, :-1], orders[:, 1:]
            gaps = np.maximum(0.0, self.pair[a, b] - radii[a] - radii[b]).sum(axis=1)
            total += gaps[:, None]
        return total / self.speed

    def _grow(self, chosen: list[int], size: int, q: int) -> list[int]:
        """`chosen` extended greedily to `size` pool targets (radii 0): each addition
        maximises the smallest floor over the (q + 1)-subsets it completes."""
        chosen = list(chosen)
        zero = np.zeros(len(self.targets))
        while len(chosen) < size:
            left = np.array([c for c in range(len(self.targets)) if c not in chosen])
            if len(chosen) < q:  # too few for a subset: the farthest one to go to
                chosen.append(int(left[0]))
                continue
            partners = np.array(list(itertools.combinations(chosen, q)), dtype=int)
            subsets = np.concatenate(  # (candidates, partners, q + 1)
                [np.broadcast_to(partners, (len(left), *partners.shape)),
                 np.broadcast_to(left[:, None, None], (len(left), len(partners), 1))], axis=2)
            orders = subsets[:, :, _permutations(q + 1)].reshape(-1, q + 1)
            worst = self._floors(orders, zero).min(axis=1).reshape(len(left), -1).min(axis=1)
            chosen.append(int(left[np.argmax(worst)]))
        return chosen

    def chosen(self, size: int, q: int) -> np.ndarray:
        """`size` of the mission's targets (indices) chosen by the greedy rule for q."""
        return self.targets[np.array(self._grow([], size, q), dtype=int)]

    def refutes(self, seconds: float, radii: np.ndarray) -> bool:
        """Whether for some q every vehicle's every visiting order of every (q + 1)-subset of
        S has a floor above T (radii: R_j(T) of all the mission's targets)."""
        near = radii[self.targets]
        return any((self._floors(orders, near).min(axis=0) > seconds).all()
                   for orders in self.orders)


@cache
def _permutations(length: int) -> np.ndarray:
    return np.array(list(itertools.permutations(range(length))))


def _visiting_orders(size: int, length: int) -> np.ndarray:
    """Every ordered choice of `length` of `size` positions: (count, length)."""
    subsets = np.array(list(itertools.combinations(range(size), length)))
    return subsets[:, _permutations(length)].reshape(-1, length)
