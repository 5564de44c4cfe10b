"""Files in and out: the CSV core, the mission readers, and the writers of plans and
simulations (every output folder is replaced atomically)."""

from .csv_table import Cells, Row, records
from .folders import atomic_directory
from .readers import (
    parse_mission,
    parse_targets,
    parse_vehicles,
    parse_waypoints,
    read_mission,
    read_targets,
    read_text,
    read_vehicles,
    read_waypoints,
)
from .simulation import estimates_csv, simulation_json, write_simulation
from .writers import plan_geojson, plan_json, waypoints_csv, write_plan

__all__ = [
    "Cells",
    "Row",
    "records",
    "parse_mission",
    "parse_targets",
    "parse_vehicles",
    "parse_waypoints",
    "read_mission",
    "read_targets",
    "read_text",
    "read_vehicles",
    "read_waypoints",
    "atomic_directory",
    "plan_geojson",
    "plan_json",
    "waypoints_csv",
    "write_plan",
    "estimates_csv",
    "simulation_json",
    "write_simulation",
]
