"""The planner and the baseline on one mission, side by side."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

from ..errors import InfeasibleError
from ..mission import Mission
from ..tours import Plan
from .params import BaselineParams
from .solve import solve_baseline

__all__ = ["Comparison", "compare", "warm_start_plan"]

logger = logging.getLogger("tourplan")


@dataclass(frozen=True)
class Comparison:
    """The planner's plan and the baseline's for one mission, with their wall times (s)."""

    planner: Plan
    baseline: Plan
    planner_wall_time: float
    baseline_wall_time: float

    def rows(self) -> list[tuple[str, float, str, bool, float]]:
        """(method, verified t_f, satisfied targets, verified, wall time) per method."""
        out = []
        for name, plan, wall in (("planner", self.planner, self.planner_wall_time),
                                 ("baseline", self.baseline, self.baseline_wall_time)):
            satisfied = f"{int(plan.verification.satisfied.sum())}/{len(plan.mission.targets)}"
            out.append((name, plan.mission_time, satisfied, plan.ok, wall))
        return out

    @property
    def gap(self) -> float:
        """(planner t_f - baseline t_f) / baseline t_f: how much faster the baseline is."""
        return (self.planner.mission_time - self.baseline.mission_time) / max(
            self.baseline.mission_time, 1e-300)


def compare(mission: Mission, *, params: BaselineParams | None = None,
            planner_time_limit: float = 10.0, planner_iterations: int | None = None,
            loiter_radius: float | None = None) -> Comparison:
    """Run the planner (seeded by params.seed), then the baseline on the same mission, warm
    started from the planner's plan unless params.cold. params.time_limit, when given, is
    the budget of the whole comparison: the baseline gets what the planner left of it."""
    from ..planner import plan  # the planner is only needed here and for warm starts

    params = params or BaselineParams()
    began = time.perf_counter()
    planned = plan(mission, time_limit=planner_time_limit, iterations=planner_iterations,
                   seed=params.seed, loiter_radius=loiter_radius)
    middle = time.perf_counter()
    if params.time_limit is not None:
        params = replace(params, time_limit=max(1e-3, params.time_limit - (middle - began)))
    baseline = solve_baseline(mission, params=params,
                              initial=None if params.cold else planned)
    return Comparison(planned, baseline, middle - began, time.perf_counter() - middle)


def warm_start_plan(mission: Mission, *, time_limit: float = 10.0,
                    iterations: int | None = None, seed: int = 0,
                    loiter_radius: float | None = None) -> Plan | None:
    """The planner's plan (its own time_limit and iterations) as a warm start, or None
    (logged) when the planner finds the mission infeasible: the baseline then runs from cold
    starts only."""
    from ..planner import plan

    try:
        return plan(mission, time_limit=time_limit, iterations=iterations, seed=seed,
                    loiter_radius=loiter_radius)
    except InfeasibleError as error:
        logger.warning("baseline: no warm start, the planner says: %s", error)
        return None
