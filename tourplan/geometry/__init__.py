"""Plane geometry of missions: visibility disks and clusters, polylines, Dubins curves and the
paths vehicles fly."""

from .disks import POORLY_VISIBLE_RATIO, Disks, disk_polygons, pass_radii, visibility_disks
from .dubins import dubins_length, dubins_path
from .flight import tour_path
from .polyline import (
           CHORD_ANGLE,
           CHORD_TOLERANCE,
           LOITER_RUN,
           circle_arc,
           drop_repeats,
           loiter_runs,
           path_length,
           segment_lengths,
)
from .through_disks import shortest_through_disks

__all__ = ["POORLY_VISIBLE_RATIO", "Disks", "disk_polygons", "pass_radii", "visibility_disks",
           "dubins_length", "dubins_path", "tour_path", "CHORD_ANGLE", "CHORD_TOLERANCE",
           "LOITER_RUN", "circle_arc", "drop_repeats", "loiter_runs", "path_length",
           "segment_lengths", "shortest_through_disks"]
