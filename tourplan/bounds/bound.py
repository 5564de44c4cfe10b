"""A certified lower bound on the optimal mission time: the largest T that a block refutes.

Each block is a requirement that every plan finishing by T (every path of vehicle v at most
V_v T long) must meet. A plan finishing by T' < T also finishes by T, so a block that refutes
T proves t_f* > T: every refuted T is a valid bound, whatever the search does. Each block
also weakens as T grows (approach.py, trees.py and shared.py prove it), so bisection finds the edge:
bracketing and bisection on the cheap blocks (fixed ends, reach, spanning tree, neighbours,
one vehicle's path through targets it must share, shared.py),
then the Held-Karp block, whose multipliers are improved by subgradient steps while T moves:
a T is refuted as soon as one iterate's Lagrangian exceeds what the fleet can fly,
T sum_v V_v; the largest refuted T is kept. Last, the split block (the exact min-max of a few
targets, splits.py) raises it by a bisection of its own.

Requirements are those the verifier accepts (collected >= required (1 - 1e-6)), so the bound
holds for every plan `verify` passes. Turn radii and initial headings only remove paths: the
blocks are proved for free turns (with the fixed ends where given) and hold for them too.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from ..errors import SolverError
from ..mission import Mission
from ..stop import Stop
from ..verification import SATISFACTION_TOLERANCE
from .approach import Approach
from .shared import SharedVehicle
from .splits import Splits
from .trees import PathGraph, PolyakSteps, spanning_tree

__all__ = ["LowerBound", "lower_bound"]

log = logging.getLogger("tourplan")

DENSE_MAX = 3000  # targets above which no N x N matrix is formed (neighbour bound only)
SUBSET_ABOVE = 10_000  # targets above which a subset of this many is bounded
_RELATIVE = 1e-4  # bisection stops when the bracket is this narrow (relative)
_SPLIT_RELATIVE = 1e-3  # the same for the split block (each of its steps costs ~20 ms)
_SPLIT_STEP = 1.25  # the split block's steps up from the cheap blocks' bracket
_CHEAP_FLOORS = 1e6  # Held-Karp steps below which the split's floors follow every refuted T
_DOUBLINGS = 200
_SAFETY = 1.0 - 1e-9  # rounding allowance on the reported bound
_PATIENCE = 10  # Held-Karp steps without improvement before the step is halved
_AIM = 1.05  # Polyak steps aim this far above the best Lagrangian value so far
_SMALLEST_STEP = 1e-3


def _default_iterations(targets: int) -> int:
    """Held-Karp steps when no Stop is given: each is one dense MST, O(N^2) (measured: 0.1 ms
    at N = 200, 8 ms at N = 2,000; 60 steps at 2,000 targets and 10 vehicles take 1 s)."""
    if targets <= 250:
        return 300
    if targets <= 1000:
        return 200
    return 60


@dataclass(frozen=True)
class LowerBound:
    """t_f* >= seconds; `block` names the argument that gave it; `details` the value each
    stage reached (seconds) and the Held-Karp steps spent."""

    seconds: float
    block: str
    details: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"seconds": self.seconds, "block": self.block, "details": dict(self.details)}


class _Blocks:
    """The cheap blocks of one mission, asked whether they refute a T."""

    def __init__(self, mission: Mission) -> None:
        self.approach = Approach(mission, mission.required * (1.0 - SATISFACTION_TOLERANCE))
        self.graph = PathGraph(mission, dense=len(mission.targets) <= DENSE_MAX)
        self.shared = SharedVehicle(mission)
        self.splits = Splits(mission, self.shared)
        self.capacity = float(sum(v.speed for v in mission.vehicles))
        self.end = max((math.dist(v.start, v.end) / v.speed for v in mission.vehicles
                        if v.end is not None), default=0.0)

    def refute(self, seconds: float) -> str | None:
        """The name of a block that T = seconds fails, or None."""
        if seconds < self.end:
            return "end"
        radii = self.approach.radii(seconds)
        if not self.approach.reachable(seconds, radii).all():
            return "reach"
        flown = seconds * self.capacity
        if self.graph.neighbour_bound(radii) > flown:
            return "neighbours"
        if self.graph.distances is not None:
            if spanning_tree(self.graph.weights(radii), np.zeros(self.graph.size))[0] > flown:
                return "spanning-tree"
        if self.shared.refutes(seconds, radii):
            return "shared-vehicle"
        return None


def lower_bound(mission: Mission, *, stop: Stop | None = None) -> LowerBound:
    """A lower bound on the optimal mission time of `mission` as modelled (seconds).

    stop bounds the Held-Karp steps (one per round); without it, a number fitted to the size
    (300 steps up to 250 targets, 200 up to 1,000, 60 up to DENSE_MAX, none above). Above
    SUBSET_ABOVE targets it is the bound of SUBSET_ABOVE of them (`_bound_subset`; every
    plan of the mission also serves the subset, so the subset's optimum is no larger), and
    details["targets_bounded"] says how many: the radial blocks cost O(targets x vehicles)
    per T tried (118 s at 100,000 targets and 50 vehicles on a loaded 2-core machine)."""
    n = len(mission.targets)
    if n > SUBSET_ABOVE:
        kept = _bound_subset(mission)
        bound = lower_bound(mission.replace(targets=tuple(mission.targets[j] for j in kept)),
                            stop=stop)
        return replace(bound, details={**bound.details, "targets_bounded": float(len(kept))})
    blocks = _Blocks(mission)
    low, block = blocks.end, "end"
    high = max(low, mission.scale / blocks.capacity)
    for _ in range(_DOUBLINGS):  # every target is reachable in time, so this ends
        if (refuted := blocks.refute(high)) is None:
            break
        low, block, high = high, refuted, 2.0 * high
    else:
        raise SolverError(f"no time up to {high:g} s passes the lower-bound blocks")
    floor = high * 1e-12
    while low == 0.0 and high > floor:  # bracket from below
        half = 0.5 * high
        if (refuted := blocks.refute(half)) is not None:
            low, block = half, refuted
        else:
            high = half
    while low > 0.0 and high - low > _RELATIVE * high:  # low 0: nothing refuted, bound 0
        middle = 0.5 * (low + high)
        if not low < middle < high:
            break  # no float between them: the bracket is as narrow as it gets
        if (refuted := blocks.refute(middle)) is not None:
            low, block = middle, refuted
        else:
            high = middle
    details = {"end": blocks.end, "cheap": low, "held_karp": 0.0, "iterations": 0}
    if blocks.graph.distances is not None and len(mission.targets) > 1:
        if stop is None:
            stop = Stop(iterations=_default_iterations(len(mission.targets)))
        raised, steps = _held_karp(blocks, low, high, stop)
        details.update(held_karp=raised, iterations=steps)
        if raised > low:
            low, block = raised, "held-karp"
    if blocks.splits.active:
        raised = max(_split_bound(blocks, targets, low, high) for targets in blocks.splits.sets)
        details["split"] = raised
        if raised > low:
            low, block = raised, "split"
    log.debug("lower bound %.6g s (%s), %s", low, block, details)
    return LowerBound(low * _SAFETY, block, details)


def _split_bound(blocks: _Blocks, targets: np.ndarray, low: float, high: float) -> float:
    """The largest T the split block refutes with X = targets (low if none): from
    max(low, high), where every R_j is finite (the cheap blocks let `high` pass), up by
    _SPLIT_STEP while refuted, then bisection to _SPLIT_RELATIVE. Its floors are computed at
    R_j(low) and again whenever low rises (only once the steps are done, where the floors
    take more than _CHEAP_FLOORS steps): every T tried is at least low, so R_j(T) >= R_j(low)
    (splits.py), and the nearer R_j(low) is to R_j(T), the tighter."""
    splits, approach = blocks.splits, blocks.approach
    cheap = splits.floors_work(targets) <= _CHEAP_FLOORS
    floors = splits.floors(targets, approach.radii(low))

    def refuted(seconds: float) -> bool:
        nonlocal floors
        radii = approach.radii(seconds)
        if not splits.refutes(seconds, radii, floors):
            return False
        if cheap:
            floors = splits.floors(targets, radii)
        return True

    probe, start = max(low, high), low
    for _ in range(_DOUBLINGS):
        if not refuted(probe):
            break
        low, probe = probe, probe * _SPLIT_STEP
    high = probe
    if low > start and not cheap:
        floors = splits.floors(targets, approach.radii(low))
    while high - low > _SPLIT_RELATIVE * high:
        middle = 0.5 * (low + high)
        if refuted(middle):
            low = middle
        else:
            high = middle
    return low


def _bound_subset(mission: Mission) -> np.ndarray:
    """SUBSET_ABOVE targets (sorted indices) whose bound stays close to the whole mission's:
    half the farthest from every start (the reach block is decided by the hardest target),
    half evenly spread over the rest (the neighbour block grows with their number)."""
    starts = np.array([v.start for v in mission.vehicles])
    far = cKDTree(starts).query(mission.positions)[0]
    ranked = np.argsort(-far, kind="stable")
    farthest, rest = ranked[:SUBSET_ABOVE // 2], np.sort(ranked[SUBSET_ABOVE // 2:])
    spread = rest[np.linspace(0, len(rest) - 1, SUBSET_ABOVE - len(farthest)).astype(int)]
    return np.sort(np.r_[farthest, spread])


def _held_karp(blocks: _Blocks, low: float, high: float, stop: Stop) -> tuple[float, int]:
    """The largest T refuted by a Lagrangian of the degree-limited tree (low if none), searched
    from T = high (the cheap blocks' smallest unrefuted T) upwards; with the steps taken.

    Polyak steps towards 5 % above the best value at this T, halved after _PATIENCE steps
    without improvement. A refuted T moves up to value / capacity (the fixed point
    T cap = HK(T) is approached from below, every T on the way refuted)."""
    graph, approach = blocks.graph, blocks.approach
    multipliers = np.zeros(graph.size)
    refuted, seconds, steps = low, high, 0
    ascent = PolyakSteps(aim=_AIM, patience=_PATIENCE)
    weights = graph.weights(approach.radii(seconds))
    while ascent.scale > _SMALLEST_STEP and not stop():
        steps += 1
        bound, slack = graph.lagrangian(weights, multipliers)
        flown = seconds * blocks.capacity
        ascent.record(bound)
        norm = float(slack @ slack)
        if bound > flown:
            refuted, ascent.best = seconds, -math.inf  # a new T: its own best value
            seconds = bound / blocks.capacity
            weights = graph.weights(approach.radii(seconds))
        elif norm == 0.0:
            break  # the tree meets every degree limit: the relaxation is exact at this T
        if norm > 0.0:
            multipliers += ascent.step(bound, max(ascent.best, flown), norm) * slack
            graph.project(multipliers)
    return refuted, steps
