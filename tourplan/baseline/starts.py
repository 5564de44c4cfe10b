"""Cold starts: candidate visiting orders, polyline guesses through them, and their grids.

One local optimum exists per visiting order, so the baseline is a multi-start over the best
few orders by a cheap estimate (polylines through the target centres). A guess's polyline then
sets the start's grid: where its nodes sit along it (`place_nodes`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ..geometry import segment_lengths
from ..mission import Mission
from ..planner.costs import routing_problem
from ..routing import EXACT_MAX_VISITS, exact_routes
from .model import radii

__all__ = ["IDLE_WEIGHT", "candidate_orders", "guess_paths", "place_nodes"]

# Weight of the mean vehicle time next to t_f in the objective (and in the cheap estimate):
# vehicles that are not the last to finish stop early. With a tiny weight (1e-3), such a
# vehicle's path hardly changes the objective, and IPOPT's steps in it blew up on two-vehicle
# missions (3 of the first 4 polishes of the planner's plan on benchmark d failed); with 0.1
# they converged.
IDLE_WEIGHT = 0.1
# Corners of a guess are pulled inward by this fraction of the target's pass radius.
PULL = 0.5
# Extra nodes around a poorly visible target (pass radius below a grid step), at these
# multiples of its pass radius along the path from where the guess passes it closest; the
# first set that leaves at least half of the nodes to the rest of the path is used.
_FOCUS_OFFSETS = ((-2.0, -1.0, 0.0, 1.0, 2.0), (-1.0, 0.0, 1.0), (0.0,))

Order = tuple[tuple[int, ...], ...]


def _order_cost(mission: Mission, order: Sequence[Sequence[int]], approach: np.ndarray) -> float:
    """Cheap estimate of t_f for a visiting order: polylines through the target centres, the
    last leg of a free-end vehicle shortened by the approach radius."""
    times = []
    positions = mission.positions
    for vehicle, targets in zip(mission.vehicles, order, strict=True):
        points = [vehicle.start] + [tuple(positions[j]) for j in targets]
        if vehicle.end is not None:
            points.append(vehicle.end)
        steps = np.hypot(*np.diff(np.asarray(points, dtype=float), axis=0).T) if len(
            points) > 1 else np.zeros(0)
        length = float(steps.sum())
        if vehicle.end is None and targets:
            length -= min(float(steps[-1]), float(approach[targets[-1]]))
        times.append(length / vehicle.speed)
    return max(times) + IDLE_WEIGHT * sum(times) / len(times)


def _relocated(mission: Mission, routes: list[list[int]], approach: np.ndarray
               ) -> tuple[list[list[int]], float]:
    """A local optimum of the relocate neighbourhood (move one target to any place of any
    vehicle), first improvement."""
    cost = _order_cost(mission, routes, approach)
    improved = True
    while improved:
        improved = False
        moves = ((v, position, w, place) for v, route in enumerate(routes)
                 for position in range(len(route)) for w in range(len(routes))
                 for place in range(len(routes[w]) + (w != v)))
        for v, position, w, place in moves:
            trial = [list(r) for r in routes]
            j = trial[v].pop(position)
            trial[w].insert(place, j)
            trial_cost = _order_cost(mission, trial, approach)
            if trial_cost < cost - 1e-12:
                routes, cost, improved = trial, trial_cost, True
                break
    return routes, cost


def candidate_orders(mission: Mission, count: int, *, seed: int = 0) -> list[Order]:
    """The `count` best visiting orders (per vehicle, target indices) by the cheap estimate.

    One vehicle and at most 7 targets: all orders are ranked. Otherwise, local optima of a
    relocate search from seeded random starts, and (for a handful of targets) the exact
    min-max routes through the centres.
    """
    n, m = len(mission.targets), len(mission.vehicles)
    _, approach = radii(mission, min(v.gain for v in mission.vehicles))
    scored: dict[Order, float] = {}
    if n <= EXACT_MAX_VISITS:
        order = _centre_routes(mission)
        scored[order] = _order_cost(mission, order, approach)
    if m == 1 and n <= 7:
        for perm in itertools.permutations(range(n)):
            scored[(tuple(perm),)] = _order_cost(mission, (perm,), approach)
    else:
        rng = np.random.default_rng(seed)
        for _ in range(max(10, 4 * count)):
            routes: list[list[int]] = [[] for _ in range(m)]
            for j in rng.permutation(n):
                routes[int(rng.integers(m))].append(int(j))
            routes, cost = _relocated(mission, routes, approach)
            scored[tuple(tuple(r) for r in routes)] = cost
    ranked = sorted(scored, key=lambda order: (scored[order], order))
    return ranked[:max(1, count)]


def _centre_routes(mission: Mission) -> Order:
    """The visiting order of least makespan through the target centres (exact)."""
    problem = routing_problem(mission)
    return tuple(tuple(route) for route in exact_routes(problem))


def _unit(vector: np.ndarray) -> np.ndarray:
    norm = float(np.hypot(*vector))
    return vector / norm if norm > 0 else np.zeros(2)


def guess_paths(mission: Mission, order: Sequence[Sequence[int]]) -> dict[str, np.ndarray]:
    """Polylines through the targets of a visiting order, corners pulled inward.

    A corner at a target is moved towards the inside of the turn by half the target's pass
    radius (a guess through the centres is where the regularised rate peaks, and IPOPT is slow
    or fails from there); a straight-through corner is moved sideways. A free-end path ends
    short of its last target, near its approach radius on the way in. A vehicle with no
    targets gets a short stub towards the targets' centroid.
    """
    paths = {}
    centroid = mission.positions.mean(axis=0)
    for vehicle, targets in zip(mission.vehicles, order, strict=True):
        start = np.array(vehicle.start)
        if not targets:
            direction = _unit(centroid - start)
            if not direction.any():
                direction = np.array([1.0, 0.0])
            stub = start + 1e-3 * mission.scale * direction
            paths[vehicle.id] = np.array([start, stub] if vehicle.end is None
                                         else [start, vehicle.end])
            continue
        paths[vehicle.id] = _pulled_corners(mission, vehicle.gain, start, targets,
                                            None if vehicle.end is None
                                            else np.array(vehicle.end))
    return paths


def _pulled_corners(mission: Mission, gain: float, start: np.ndarray, targets: Sequence[int],
                    end: np.ndarray | None) -> np.ndarray:
    """One vehicle's guess (see `guess_paths`)."""
    passes, approaches = radii(mission, gain)
    centres = [mission.positions[j] for j in targets]
    anchors = [start] + centres + ([end] if end is not None else [])
    points = [start]
    for i, j in enumerate(targets, start=1):
        here = anchors[i]
        offset = PULL * (passes[j] if passes[j] > 0 else mission.targets[j].k)
        back = _unit(anchors[i - 1] - here)
        if not back.any():
            back = np.array([-1.0, 0.0])
        side = np.array([-back[1], back[0]])
        if i + 1 == len(anchors):  # the free end: stop short, on the way in
            reach = approaches[j] if approaches[j] > 0 else offset
            points.append(here + reach * (0.9 * back + 0.1 * side))
            continue
        inward = _unit(back + _unit(anchors[i + 1] - here))
        if not inward.any():  # straight through: step sideways
            inward = side
        points.append(here + offset * inward)
    if end is not None:
        points.append(end)
    return np.array(points)


def _closest_arc(points: np.ndarray, arc: np.ndarray, where: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per point of `where`: the arc length at which the polyline passes it closest, and the
    distance there."""
    a, b = points[:-1], points[1:]
    d = b - a
    rel = where[:, None, :] - a[None, :, :]
    u = np.clip((rel * d).sum(axis=2) / np.maximum((d * d).sum(axis=1), 1e-300), 0.0, 1.0)
    miss = np.hypot(*(rel - u[..., None] * d).transpose(2, 0, 1))
    segment = np.argmin(miss, axis=1)
    rows = np.arange(len(where))
    return (arc[segment] + u[rows, segment] * np.diff(arc)[segment], miss[rows, segment])


def _focus_breaks(points: np.ndarray, arc: np.ndarray, nodes: int, focus: np.ndarray,
                  room: int) -> np.ndarray:
    """Arc lengths of extra nodes around the poorly visible targets the polyline passes
    within a grid step of (`_FOCUS_OFFSETS`); at most `room` of them."""
    length = float(arc[-1])
    if not len(focus):
        return np.zeros(0)
    step = length / nodes
    s, miss = _closest_arc(points, arc, focus[:, :2])
    near = (focus[:, 2] > 0) & (focus[:, 2] < step) & (miss < step)
    for offsets in _FOCUS_OFFSETS:
        breaks = (s[near, None] + focus[near, 2, None] * np.array(offsets)[None, :]).ravel()
        breaks = breaks[(breaks > 0) & (breaks < length)]
        if len(breaks) <= room:
            return breaks
    return np.zeros(0)


def place_nodes(points: np.ndarray, nodes: int, *, corners: bool,
                focus: np.ndarray | None = None) -> tuple[np.ndarray, float, np.ndarray]:
    """nodes + 1 points along a polyline; its length; and the grid, the intervals' shares of
    that length.

    corners: the sharpest nodes // 2 corners become nodes (resampling at equal arc length
    instead cuts every corner: a guess that turned inside a poorly visible target's small pass
    radius would miss the target by a grid step and start with no information about it, nor
    a gradient to find it). focus: rows (x, y, pass radius) of the targets; around each one
    whose pass radius is below a grid step and that the polyline passes within a grid step,
    nodes are added at multiples of its pass radius, so that the path can bend within its
    disk. The pieces between these breaks get intervals in proportion to their lengths (at
    least one each), equally spaced.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    steps = segment_lengths(points)
    keep = np.concatenate([[True], steps > 0])
    points = points[keep]
    steps = steps[steps > 0]
    uniform = np.full(nodes, 1.0 / nodes)
    if len(points) < 2:
        return np.repeat(points[:1], nodes + 1, axis=0), 0.0, uniform
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    length = float(arc[-1])
    headings = np.unwrap(np.arctan2(*np.diff(points, axis=0).T[::-1]))
    bends = np.abs(np.diff(headings))  # at the interior vertices 1..len-2
    sharpest = np.argsort(-bends, kind="stable")[:nodes // 2 if corners else 0]
    vertices = np.sort(sharpest[bends[sharpest] > 1e-9]) + 1
    inner = arc[vertices]
    extra = _focus_breaks(points, arc, nodes,
                          np.zeros((0, 3)) if focus is None else np.asarray(focus, dtype=float),
                          nodes // 2 - len(inner))
    inner = np.unique(np.concatenate([inner, extra]))
    inner = inner[np.concatenate([[True], np.diff(inner) > 1e-9 * length])] if len(
        inner) else inner
    breaks = np.concatenate([[0.0], inner, [length]])
    pieces = np.diff(breaks)
    share = pieces / length * (nodes - len(pieces))
    counts = 1 + np.floor(share).astype(int)
    leftover = nodes - int(counts.sum())
    counts[np.argsort(-(share - np.floor(share)), kind="stable")[:leftover]] += 1
    where = np.concatenate([np.linspace(a, b, n, endpoint=False)
                            for a, b, n in zip(breaks[:-1], breaks[1:], counts, strict=True)]
                           + [[length]])
    placed = np.column_stack([np.interp(where, arc, points[:, 0]),
                              np.interp(where, arc, points[:, 1])])
    return placed, length, np.diff(where) / length
