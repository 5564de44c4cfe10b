"""The routing entry point: one call for every problem size."""

from __future__ import annotations

from ..stop import Stop
from .decompose import DECOMPOSE_ABOVE, decomposed_routes
from .problem import Routes, RoutingProblem
from .search import continued_routes, search_routes

__all__ = ["solve_routing"]


def solve_routing(problem: RoutingProblem, *, stop: Stop, seed: int = 0,
                  improve: bool = True, start: Routes | None = None,
                  shuffled: bool = False) -> Routes:
    """Routes minimising the makespan within the budget `stop`.

    Several vehicles and more than DECOMPOSE_ABOVE visits: by decomposition
    (`decomposed_routes`); otherwise on the problem as a whole (`search_routes`: exact for a
    handful of visits, else OR-Tools then the improvement phase, whose rounds are what
    `stop`'s iterations count). With an iteration budget alone the clock decides nothing, so
    the same problem, seed and budget give the same routes on any machine load.
    `improve=False` keeps OR-Tools' (or cheapest insertion's) routes as they are. `start`:
    routes an earlier call returned, whose search this one continues (`continued_routes`).
    `shuffled`: a first solution drawn from the seed (see `search_routes`; not with
    decomposition or `start`).
    """
    if start is not None:
        return continued_routes(problem, start, stop=stop, seed=seed)
    if improve and problem.num_vehicles > 1 and len(problem.visits) > DECOMPOSE_ABOVE:
        return decomposed_routes(problem, stop=stop, seed=seed)
    return search_routes(problem, stop=stop, seed=seed, improve=improve, shuffled=shuffled)
