"""tourplan: time-optimal exploration tours for teams of vehicles with range-based sensors.

Implements Klesh, Kabamba and Girard, "Optimal Path Planning for Uncertain Exploration".

    from tourplan import read_mission, plan, write_plan
    mission = read_mission("targets.csv", "vehicles.csv")
    result = plan(mission, time_limit=10)      # a verified Plan
    write_plan(result, "plan/")

Names are imported when first used, so that `import tourplan` (and `tourplan --help`) stays
quick: the numerical engines load only for the work that needs them.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from .errors import InfeasibleError, InputError, SolverError, TourplanError

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "Mission": "mission", "Sensor": "mission", "Target": "mission", "Vehicle": "mission",
    "Verification": "verification", "verify": "verification",
    "read_mission": "io",
    "write_plan": "io",
    "Plan": "tours", "Tour": "tours",
    "plan": "planner", "plan_with_confidence": "planner", "PlannerParams": "planner",
    "PlanCallbacks": "planner",
    "Stop": "stop",
}

__all__ = ["TourplanError", "InputError", "InfeasibleError", "SolverError", "__version__",
           "Mission", "Sensor", "Target", "Vehicle", "Verification", "verify", "read_mission",
           "write_plan", "Plan", "Tour", "plan", "plan_with_confidence", "PlannerParams",
           "PlanCallbacks", "Stop"]

if TYPE_CHECKING:
    from .io import read_mission, write_plan
    from .mission import Mission, Sensor, Target, Vehicle
    from .planner import PlanCallbacks, PlannerParams, plan, plan_with_confidence
    from .stop import Stop
    from .tours import Plan, Tour
    from .verification import Verification, verify


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tourplan' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
