"""Min-max (makespan) multi-vehicle routing on a distance matrix, and the close-enough TSP.

The problem is given on nodes 0..N-1 with a distance matrix in metres; each vehicle leaves its
own start node, ends at its end node or anywhere (free end), and every visit node is served by
exactly one vehicle. Costs are times (distance / speed), so mixed fleets are handled honestly.
`solve_routing` is the one entry point; every search takes a `tourplan.stop.Stop` and a seed.

For large missions the matrix is replaced by `point_costs.PointCosts` (each cost computed from
coordinates when asked, neighbour lists from a KD-tree): the local search, transfers and ruins
then look only at neighbours, insertion is linear in the route, and only pieces small enough
for OR-Tools get a dense matrix of their own, so no (N, N) array is formed.

Modules: `problem` (types, route times, statistics), `point_costs` (costs from coordinates),
`curve` (the Hilbert-curve first tour), `exact` (Held-Karp and the best split),
`or_tools` (the only module importing OR-Tools), `insertion` (cheapest insertion),
`local_search` (compiled 2-opt / Or-opt and iterated local search), `ruin_recreate` (the
min-max improvement), `search` (one problem as a whole), `decompose` (large fleets' problems),
`solve` (the entry point), `close_enough` (tours that touch disks), `disk_rounds` (their
compiled ruin-and-recreate rounds).
"""

from .close_enough import CloseEnoughStats, CloseEnoughTour, solve_close_enough
from .decompose import DECOMPOSE_ABOVE
from .exact import EXACT_MAX_VISITS, exact_routes
from .point_costs import PointCosts
from .problem import OrToolsStats, Routes, RoutingProblem, RoutingStats, route_times
from .ruin_recreate import improve_min_max
from .solve import solve_routing

__all__ = ["EXACT_MAX_VISITS", "DECOMPOSE_ABOVE", "PointCosts", "RoutingProblem", "Routes",
           "RoutingStats", "OrToolsStats", "solve_routing", "route_times", "exact_routes",
           "improve_min_max", "CloseEnoughTour", "CloseEnoughStats", "solve_close_enough"]
