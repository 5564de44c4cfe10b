"""tourplan: time-optimal exploration tours for teams of vehicles with range-based sensors.

Implements Klesh, Kabamba and Girard, "Optimal Path Planning for Uncertain Exploration".
"""

from .errors import InfeasibleError, InputError, SolverError, TourplanError
from .io import read_mission
from .mission import Mission, Sensor, Target, Vehicle
from .verify import Verification, verify

__version__ = "0.1.0"

__all__ = [
    "Mission",
    "Sensor",
    "Target",
    "Vehicle",
    "Verification",
    "verify",
    "read_mission",
    "TourplanError",
    "InputError",
    "InfeasibleError",
    "SolverError",
    "__version__",
]
