"""The planner: verified, time-optimised tours for a fleet (`plan`), its settings, its report
and the hooks it calls while it works."""

from .callbacks import PlanCallbacks
from .loiters import DEFAULT_LOITER_FRACTION
from .params import PlannerParams
from .pipeline import plan, plan_with_confidence
from .stats import PlannerStats

__all__ = ["plan", "plan_with_confidence", "PlannerParams", "PlannerStats", "PlanCallbacks",
           "DEFAULT_LOITER_FRACTION"]
