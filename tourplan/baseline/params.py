"""The baseline's settings: one validated, frozen record, written into plan.json as it is."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError

__all__ = ["BaselineParams"]


def _whole(name: str, value: object, least: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise InputError(f"{name} must be an integer >= {least}, got {value!r}")


def _seconds(name: str, value: float | None) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)
                              or not (value > 0 and math.isfinite(value))):
        raise InputError(f"{name} must be a positive number of seconds or None, got {value!r}")


@dataclass(frozen=True)
class BaselineParams:
    """How the optimal-control baseline searches (see `tourplan.baseline.solve_baseline`).

    nodes: shooting intervals per vehicle (>= 4); starts: cold starts, one per visiting order
    (0 only with a warm start); refine: solve the best start again on 2 x nodes; cold: run
    without the planner's warm start; max_iterations: IPOPT iterations per solve;
    solve_time_limit: wall seconds per IPOPT solve; time_limit: wall seconds for the whole
    baseline (once spent, the running solve ends and no new one begins). None means no
    limit, which keeps a run reproducible under any CPU load.
    """

    nodes: int = 100
    starts: int = 3
    refine: bool = True
    cold: bool = False
    max_iterations: int = 500
    solve_time_limit: float | None = None
    seed: int = 0
    time_limit: float | None = None

    def __post_init__(self) -> None:
        _whole("nodes", self.nodes, 4)
        _whole("starts", self.starts, 0)
        _whole("max_iterations", self.max_iterations, 1)
        _whole("seed", self.seed, 0)
        _seconds("solve_time_limit", self.solve_time_limit)
        _seconds("time_limit", self.time_limit)
        for name in ("refine", "cold"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be True or False, got {getattr(self, name)!r}")
