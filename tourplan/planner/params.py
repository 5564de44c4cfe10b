"""The planner's settings: one validated object, recorded in plan.json as it was used."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..stop import Stop

__all__ = ["PlannerParams"]


@dataclass(frozen=True)
class PlannerParams:
    """How `tourplan.plan` searches.

    time_limit: seconds for the whole run: the search (one fixed sequence of rungs, see
        `iteration_ladder`) is cut there, so more time never gives a worse plan.
    iterations: a fixed search budget instead of the clock: the rungs up to it. The same
        inputs and seed then give the same plan on any machine and under any load
        (time_limit is then not consulted), and a larger budget never a worse one.
    seed: the search's random seed. loiter_radius: circle radius (m) of loiters flown by
        free-turn vehicles (default: half the target's k). keep_best_on_interrupt: on Ctrl-C,
        return the best verified plan found so far instead of raising KeyboardInterrupt.
        polish: re-optimise the turning points of the best routed plan against the exact
        information yields (`tourplan.planner.polish`), kept only when verified faster.
    """

    time_limit: float = 10.0
    iterations: int | None = None
    seed: int = 0
    loiter_radius: float | None = None
    keep_best_on_interrupt: bool = False
    polish: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.time_limit, int | float) and self.time_limit > 0
                and math.isfinite(self.time_limit)):
            raise ValueError(f"time_limit must be a positive number of seconds, "
                             f"not {self.time_limit!r}")
        if self.iterations is not None and (isinstance(self.iterations, bool)
                                            or not isinstance(self.iterations, int)
                                            or self.iterations < 1):
            raise ValueError(f"iterations must be a positive integer, not {self.iterations!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an integer, not {self.seed!r}")
        if not isinstance(self.polish, bool):
            raise ValueError(f"polish must be True or False, not {self.polish!r}")
        if self.loiter_radius is not None and not (self.loiter_radius > 0
                                                   and math.isfinite(self.loiter_radius)):
            raise ValueError(f"loiter_radius must be a positive number of metres, "
                             f"not {self.loiter_radius!r}")

    def stop(self) -> Stop:
        """The run's budget: the iterations when given (then the clock decides nothing),
        else the time limit."""
        if self.iterations is not None:
            return Stop(iterations=self.iterations)
        return Stop(seconds=self.time_limit)

    def to_dict(self) -> dict:
        return asdict(self)
