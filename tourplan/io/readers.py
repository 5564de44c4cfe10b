"""CSV readers for targets, vehicles and waypoints, as the spec fixes them.

Reading a file and parsing its text are separate (`read_*` and `parse_*`), so parsing can be
tested on strings. Every problem is an InputError naming file, line and column.
"""

from __future__ import annotations

import math
import os
import stat
import sys
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.polyline import segment_lengths
from ..mission import MAX_COORDINATE, Mission, Sensor, Target, Vehicle
from .csv_table import Cells, Row, records

__all__ = [
    "parse_targets",
    "parse_vehicles",
    "parse_waypoints",
    "read_targets",
    "read_vehicles",
    "read_waypoints",
    "read_mission",
    "read_text",
    "STDIN",
    "check_one_stdin",
]

# A file name that means standard input (the spec); errors name it "<stdin>".
STDIN = "-"

TARGET_COLUMNS = ("id", "x", "y", "k", "info", "p0", "p_final", "sigma_pos", "sigma_k", "q_k",
                  "true_x", "true_y", "true_k")
TARGET_REQUIRED = ("id", "x", "y", "k")
VEHICLE_COLUMNS = ("id", "x", "y", "speed", "bandwidth", "heading", "turn_radius", "end_x",
                   "end_y")
VEHICLE_REQUIRED = ("id", "x", "y", "speed", "bandwidth")
WAYPOINT_COLUMNS = ("vehicle", "seq", "x", "y", "t")
WAYPOINT_REQUIRED = ("vehicle", "seq", "x", "y")
# Larger files are refused before they are read: far beyond any real mission (about three
# million targets), and small enough to hold in memory while parsing.
MAX_FILE_BYTES = 128 * 1024 * 1024
# Coordinates (metres) and visibilities k (metres) outside these ranges are refused: they are
# unit mistakes, and k^4 / r^4 would leave float64's range (1e-308 .. 1e308) in the verifier.
K_RANGE = (1e-12, 1e12)
# A path's first point may miss its vehicle's start by this much, relative to the mission's
# extent (written numbers are exact; a user's own file may round).
START_TOLERANCE = 1e-6


def read_text(path: str | Path, *, regular_only: bool = False) -> str:
    """The file's text as UTF-8 (a BOM is dropped); InputError for missing or non-UTF-8 files.

    Pipes and devices are read too (`<(...)` on a command line is a pipe); `regular_only`
    refuses them before they are opened, for a caller that must not block on a FIFO that
    nobody writes to (the batch reads many files named by someone else).
    """
    if str(path) == STDIN:
        return _decode(sys.stdin.buffer.read(MAX_FILE_BYTES + 1), "<stdin>")
    path = Path(path)
    name = str(path)
    try:
        if path.is_dir():
            raise InputError("is a directory, not a CSV file", file=name)
        status = os.stat(path)
        if regular_only and not stat.S_ISREG(status.st_mode):
            raise InputError("is not a regular file (a pipe, socket or device is not read "
                             "here)", file=name)
        if status.st_size > MAX_FILE_BYTES:
            raise InputError(f"file is larger than {MAX_FILE_BYTES // 2**20} MiB", file=name)
        # Read at most one byte past the limit: a pipe or a device has no size to check first.
        with path.open("rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise InputError("file does not exist", file=name) from None
    except PermissionError:
        raise InputError("file cannot be read (permission denied)", file=name) from None
    except OSError as error:
        raise InputError(f"file cannot be read ({error.strerror})", file=name) from None
    return _decode(data, name)


def _decode(data: bytes, name: str) -> str:
    if len(data) > MAX_FILE_BYTES:
        raise InputError(f"file is larger than {MAX_FILE_BYTES // 2**20} MiB", file=name)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = data[: error.start].count(b"\n") + 1
        raise InputError(f"bytes that are not UTF-8 (at byte {error.start})", file=name,
                         line=line) from None


def _positive(cells: Cells, name: str, optional: bool = False) -> float | None:
    return cells.number(name, optional=optional, check=lambda v: v > 0, rule="> 0")


def _coordinate(cells: Cells, name: str, optional: bool = False) -> float | None:
    return cells.number(name, optional=optional, check=lambda v: abs(v) <= MAX_COORDINATE,
                        rule=f"within +-{MAX_COORDINATE:g} m (is the unit right?)")


def _visibility(cells: Cells, name: str, optional: bool = False) -> float | None:
    low, high = K_RANGE
    value = _positive(cells, name, optional)
    if value is not None and not low <= value <= high:
        raise cells.error(f"{cells.row.cells[name]!r} must be between {low:g} and {high:g} m "
                          "(is the unit right?)", name)
    return value


def _non_negative(cells: Cells, name: str) -> float:
    value = cells.number(name, optional=True, check=lambda v: v >= 0, rule=">= 0")
    return 0.0 if value is None else value


def _unique_ids(items: list, rows: list[Row], file: str) -> None:
    seen: dict[str, int] = {}
    for item, row in zip(items, rows, strict=True):
        if item.id in seen:
            raise InputError(f"duplicate id {item.id!r} (first on line {seen[item.id]})",
                             file=file, line=row.line, column="id")
        seen[item.id] = row.line


def _norecords(file: str) -> InputError:
    return InputError("the header has no data rows below it", file=file)


def parse_targets(text: str, file: str = "<targets>") -> list[Target]:
    """Targets from the text of a targets.csv."""
    targets, rows = [], []
    for row in records(text, file, TARGET_COLUMNS, TARGET_REQUIRED):
        cells = Cells(row, file)
        info = _positive(cells, "info", optional=True)
        p0 = _positive(cells, "p0", optional=True)
        p_final = _positive(cells, "p_final", optional=True)
        if info is not None and (p0 is not None or p_final is not None):
            raise cells.error("give the requirement as info or as (p0, p_final), not both",
                              "info")
        if info is None:
            if p0 is None or p_final is None:
                missing = "p_final" if p0 is not None else "p0" if p_final is not None else "info"
                raise cells.error("a requirement is needed: info, or both p0 and p_final",
                                  missing)
            if not p_final < p0:
                raise cells.error(f"p_final must be < p0 (got p_final={p_final:g}, p0={p0:g})",
                                  "p_final")
            if not math.isfinite(1.0 / p_final):
                raise cells.error(f"p_final = {p_final:g} is too small: 1/p_final overflows",
                                  "p_final")
        extra = dict(
            sigma_pos=_non_negative(cells, "sigma_pos"),
            sigma_k=_non_negative(cells, "sigma_k"),
            q_k=_non_negative(cells, "q_k"),
            true_x=_coordinate(cells, "true_x", optional=True),
            true_y=_coordinate(cells, "true_y", optional=True),
            true_k=_visibility(cells, "true_k", optional=True),
        )
        if (extra["true_x"] is None) != (extra["true_y"] is None):
            raise cells.error("give both true_x and true_y, or neither",
                              "true_y" if extra["true_y"] is None else "true_x")
        ident, x, y = cells.text("id"), _coordinate(cells, "x"), _coordinate(cells, "y")
        k = _visibility(cells, "k")
        try:
            if info is not None:
                target = Target(ident, x, y, k, info, **extra)
            else:
                target = Target.from_variances(ident, x, y, k, p0, p_final, **extra)
        except InputError as error:
            raise error.located(file=file, line=row.line) from None
        if not target.info > 0:  # 1/p_final - 1/p0 can round to 0 for nearly equal variances
            raise cells.error("1/p_final - 1/p0 is not > 0 in floating point", "p_final")
        targets.append(target)
        rows.append(row)
    if not targets:
        raise _norecords(file)
    _unique_ids(targets, rows, file)
    return targets


def parse_vehicles(text: str, file: str = "<vehicles>") -> list[Vehicle]:
    """Vehicles from the text of a vehicles.csv."""
    vehicles, rows = [], []
    for row in records(text, file, VEHICLE_COLUMNS, VEHICLE_REQUIRED):
        cells = Cells(row, file)
        end_x = _coordinate(cells, "end_x", optional=True)
        end_y = _coordinate(cells, "end_y", optional=True)
        if (end_x is None) != (end_y is None):
            raise cells.error("give both end_x and end_y, or neither",
                              "end_y" if end_y is None else "end_x")
        ident, x, y = cells.text("id"), _coordinate(cells, "x"), _coordinate(cells, "y")
        try:
            vehicle = Vehicle(
                ident, x, y, speed=_positive(cells, "speed"),
                bandwidth=_positive(cells, "bandwidth"),
                heading=cells.number("heading", optional=True),
                turn_radius=_non_negative(cells, "turn_radius"),
                end=None if end_x is None else (end_x, end_y),
            )
        except InputError as error:
            raise error.located(file=file, line=row.line) from None
        vehicles.append(vehicle)
        rows.append(row)
    if not vehicles:
        raise _norecords(file)
    _unique_ids(vehicles, rows, file)
    return vehicles


def parse_waypoints(text: str, mission: Mission, file: str = "<waypoints>"
                    ) -> dict[str, np.ndarray]:
    """Paths per vehicle from the text of a waypoints.csv, checked against the mission.

    Rows of a vehicle may come in any order; their seq must be 0, 1, 2, ... The optional t
    column is checked against the path: t grows by segment length / speed (1e-6 relative).
    """
    by_vehicle: dict[str, list[tuple[int, float, float, float | None, int]]] = {}
    for row in records(text, file, WAYPOINT_COLUMNS, WAYPOINT_REQUIRED):
        cells = Cells(row, file)
        vehicle = cells.text("vehicle")
        if vehicle not in mission.vehicle_index:
            raise cells.error(f"vehicle {vehicle!r} is not in the vehicles file", "vehicle")
        seq = cells.number("seq", check=lambda v: v >= 0 and v == int(v),
                           rule="a whole number >= 0")
        by_vehicle.setdefault(vehicle, []).append(
            (int(seq), _coordinate(cells, "x"), _coordinate(cells, "y"),
             cells.number("t", optional=True, check=lambda v: v >= 0, rule=">= 0"), row.line))
    if not by_vehicle:
        raise _norecords(file)
    paths = {}
    for vehicle_id, rows in by_vehicle.items():
        rows.sort()
        for expected, (seq, *_, line) in enumerate(rows):
            if seq != expected:
                problem = ("duplicate seq" if seq < expected else f"seq {expected} is missing")
                raise InputError(f"{problem} for vehicle {vehicle_id!r}", file=file, line=line,
                                 column="seq")
        points = np.array([(x, y) for _, x, y, _, _ in rows])
        vehicle = mission.vehicles[mission.vehicle_index[vehicle_id]]
        offset = points[0] - vehicle.start
        if np.hypot(*offset) > START_TOLERANCE * mission.scale:
            raise InputError(
                f"the path of vehicle {vehicle_id!r} starts at ({points[0][0]:g}, "
                f"{points[0][1]:g}), not at the vehicle's start ({vehicle.x:g}, {vehicle.y:g})",
                file=file, line=rows[0][-1], column="x" if abs(offset[0]) >= abs(offset[1])
                else "y")
        speed = vehicle.speed
        times = np.concatenate([[0.0], np.cumsum(segment_lengths(points))]) / speed
        for (_, _, _, t, line), expected_t in zip(rows, times, strict=True):
            if t is not None and abs(t - expected_t) > 1e-6 * max(1.0, expected_t):
                raise InputError(f"t = {t:g} does not match the path (length / speed gives "
                                 f"{expected_t:g})", file=file, line=line, column="t")
        paths[vehicle_id] = points
    return paths


def check_one_stdin(*paths: str | Path) -> None:
    """Standard input can be read once: at most one of a command's files may be '-'."""
    if [str(path) for path in paths].count(STDIN) > 1:
        raise InputError("only one file can be read from standard input ('-')")


def _file_name(path: str | Path) -> str:
    return "<stdin>" if str(path) == STDIN else str(path)


def read_targets(path: str | Path) -> list[Target]:
    return parse_targets(read_text(path), _file_name(path))


def read_vehicles(path: str | Path) -> list[Vehicle]:
    return parse_vehicles(read_text(path), _file_name(path))


def read_waypoints(path: str | Path, mission: Mission) -> dict[str, np.ndarray]:
    return parse_waypoints(read_text(path), mission, _file_name(path))


def read_mission(targets_path: str | Path, vehicles_path: str | Path,
                 sensor: Sensor | str = Sensor.LOW_SNR) -> Mission:
    """A mission from a targets.csv and a vehicles.csv."""
    check_one_stdin(targets_path, vehicles_path)
    path = Path(targets_path)
    name = ("stdin" if str(targets_path) == STDIN else
            path.absolute().parent.name if path.stem == "targets" else path.stem)
    return Mission(tuple(read_targets(targets_path)), tuple(read_vehicles(vehicles_path)),
                   Sensor(sensor), name=name)
