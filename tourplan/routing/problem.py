"""What routing is asked and what it answers: the problem on a distance matrix (or on costs
computed from coordinates, `PointCosts`, where a matrix would not fit), the routes, their times
and the statistics of the search that found them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from .point_costs import PointCosts

__all__ = ["RoutingProblem", "Routes", "RoutingStats", "OrToolsStats", "route_times",
           "route_time", "NodePaths", "symmetric"]


@dataclass(frozen=True)
class RoutingProblem:
    """Who must visit what, on a distance matrix.

    distances: (N, N) metres, distances[i, j] from node i to node j (need not be symmetric),
    or a `PointCosts` computing them from coordinates (symmetric; for large problems).
    visits: the nodes that must each be served once. starts: each vehicle's start node.
    ends: each vehicle's end node, or None for a free end (it stops at its last visit).
    speeds: each vehicle's speed (m/s). service: (N,) metres flown at a node (a loiter), or None.
    """

    distances: np.ndarray | PointCosts
    visits: tuple[int, ...]
    starts: tuple[int, ...]
    ends: tuple[int | None, ...]
    speeds: tuple[float, ...]
    service: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.distances, PointCosts):  # PointCosts checks its own input
            distances = np.asarray(self.distances, dtype=float)
            n = distances.shape[0]
            if (distances.shape != (n, n) or not np.isfinite(distances).all()
                    or (distances < 0).any()):
                raise ValueError("distances must be a finite, non-negative square matrix")
            object.__setattr__(self, "distances", distances)
        for name in ("visits", "starts", "ends", "speeds"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if not len(self.starts) == len(self.ends) == len(self.speeds) >= 1:
            raise ValueError("starts, ends and speeds need one entry per vehicle")
        if self.service is not None:
            object.__setattr__(self, "service", np.asarray(self.service, dtype=float))

    @property
    def num_vehicles(self) -> int:
        return len(self.starts)

    @property
    def sparse(self) -> bool:
        """Whether the costs are computed from coordinates (no matrix is held)."""
        return isinstance(self.distances, PointCosts)

    def sub_distances(self, nodes: np.ndarray) -> np.ndarray | PointCosts:
        """The costs among `nodes` only (renumbered), in the problem's own kind."""
        if isinstance(self.distances, PointCosts):
            return self.distances.subset(nodes)
        return self.distances[np.ix_(nodes, nodes)]


@dataclass(frozen=True)
class OrToolsStats:
    """What the OR-Tools phase was given (a solution limit, a time limit or both) and did."""

    wall_s: float
    status: int
    objective: int
    cost_unit_s: float
    solution_limit: int | None
    time_limit_s: float | None


@dataclass(frozen=True)
class RoutingStats:
    """How routes were found. solver: "none" (no visits), "exact" or "search"; start: where
    the search began ("ortools", or "insertion: " and why); start_makespan: the makespan of
    that first solution; improvement_moves: rounds of the improvement phase."""

    solver: str
    makespan: float
    wall_s: float
    start: str | None = None
    start_makespan: float | None = None
    ortools: OrToolsStats | None = None
    improvement_moves: int = 0
    decomposed: bool = False

    def to_dict(self) -> dict:
        """Plain JSON-ready values (for plan.json)."""
        return asdict(self)


@dataclass(frozen=True)
class Routes:
    """Each vehicle's visits in order (visit nodes only) and the route times they give."""

    orders: tuple[tuple[int, ...], ...]
    times: np.ndarray
    stats: RoutingStats

    @property
    def makespan(self) -> float:
        return float(self.times.max())


def route_times(problem: RoutingProblem, orders: Sequence[Sequence[int]]) -> np.ndarray:
    """Time of each vehicle's route: start -> visits -> end (nothing after the last visit
    for a free end), service included."""
    return np.array([route_time(problem, v, order) for v, order in enumerate(orders)])


def route_time(problem: RoutingProblem, v: int, order: Sequence[int]) -> float:
    """Vehicle v's route time on the problem's own matrix (a free end has no last leg), so
    that no extended copy of the matrix is needed to evaluate a route."""
    end = problem.ends[v]
    nodes = np.array([problem.starts[v], *order] + ([] if end is None else [end]), dtype=int)
    metres = problem.distances[nodes[:-1], nodes[1:]].sum()
    if problem.service is not None:
        metres += problem.service[np.asarray(order, dtype=int)].sum()
    return float(metres / problem.speeds[v])


class NodePaths:
    """Routes as node paths [start, visits..., end], where a free end is a virtual node with
    zero distance to and from everything, so open and closed routes are one case for the
    searches. `d` is the distance matrix extended by that node (for `PointCosts`, costs
    with a node of infinite offset)."""

    def __init__(self, problem: RoutingProblem) -> None:
        n = len(problem.distances)
        self.virtual = n
        self.d: np.ndarray | PointCosts
        if isinstance(problem.distances, PointCosts):
            self.d = problem.distances.with_virtual()
        else:
            self.d = np.zeros((n + 1, n + 1))
            self.d[:n, :n] = problem.distances
        self.service = problem.service if problem.service is not None else np.zeros(n)
        self.speeds = np.asarray(problem.speeds, dtype=float)
        self.problem = problem

    def nodes(self, v: int, order: Sequence[int]) -> np.ndarray:
        end = self.problem.ends[v]
        return np.array([self.problem.starts[v], *order, self.virtual if end is None else end])

    def time(self, v: int, order: Sequence[int]) -> float:
        return route_time(self.problem, v, order)

    def times(self, orders: Sequence[Sequence[int]]) -> np.ndarray:
        return route_times(self.problem, orders)


def symmetric(d: np.ndarray | PointCosts) -> bool:
    """d == d.T up to rounding, checked in row blocks (no N x N temporaries)."""
    if isinstance(d, PointCosts):
        return True  # by construction
    for lo in range(0, len(d), 512):
        block, mirror = d[lo:lo + 512], d[:, lo:lo + 512].T
        if not np.allclose(block, mirror):
            return False
    return True
