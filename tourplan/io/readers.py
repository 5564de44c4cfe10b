"""CSV readers for targets, vehicles and waypoints, as the spec fixes them.

Reading a file and parsing its text are separate (`read_*` and `parse_*`), so parsing can be
tested on strings. Every problem is an InputError naming file, line and column.

A mission's files give points in one frame: x, y in metres (local, or in a projected CRS with
`crs=`), or lat, lon in WGS84 degrees. A geolocated mission is planned in a `GeoFrame` centred
on all its points (targets, truths, starts and ends of both files), so both files are placed
together (`parse_mission`, `read_mission`).
"""

from __future__ import annotations

import math
import os
import stat
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..geography import MAX_FRAME_RADIUS, GeoFrame, crs_to_lonlat, projected_crs
from ..geometry.polyline import segment_lengths
from ..mission import MAX_COORDINATE, PATH_END_TOLERANCE, Mission, Sensor, Target, Vehicle
from .csv_table import Cells, Row, records

if TYPE_CHECKING:
    from pyproj import CRS

__all__ = [
    "parse_targets",
    "parse_vehicles",
    "parse_waypoints",
    "parse_mission",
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

TARGET_COLUMNS = ("id", "x", "y", "lat", "lon", "k", "info", "p0", "p_final", "sigma_pos",
                  "sigma_k", "q_k", "true_x", "true_y", "true_lat", "true_lon", "true_k")
TARGET_REQUIRED = ("id", "k")  # and a position: x, y or lat, lon
VEHICLE_COLUMNS = ("id", "x", "y", "lat", "lon", "speed", "bandwidth", "heading", "turn_radius",
                   "end_x", "end_y", "end_lat", "end_lon")
VEHICLE_REQUIRED = ("id", "speed", "bandwidth")
WAYPOINT_COLUMNS = ("vehicle", "seq", "x", "y", "lat", "lon", "t")
WAYPOINT_REQUIRED = ("vehicle", "seq")
# lat, lon given beside x, y in a waypoints file must name the same point to this (metres).
WAYPOINT_AGREEMENT = 0.01
# Larger files are refused before they are read: far beyond any real mission (about three
# million targets), and small enough to hold in memory while parsing.
MAX_FILE_BYTES = 128 * 1024 * 1024
# Coordinates (metres) and visibilities k (metres) outside these ranges are refused: they are
# unit mistakes, and k^4 / r^4 would leave float64's range (1e-308 .. 1e308) in the verifier.
K_RANGE = (1e-12, 1e12)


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


@dataclass(frozen=True)
class _Pair:
    """One point of a row: its columns in metres and in degrees (both in x-then-y order)."""

    metric: tuple[str, str]
    geographic: tuple[str, str]

    def columns(self, geographic: bool) -> tuple[str, str]:
        return self.geographic if geographic else self.metric

    def named(self, geographic: bool) -> str:
        """The column an error about the whole point names: its latitude, or its x."""
        return self.geographic[1] if geographic else self.metric[0]


POSITION = _Pair(("x", "y"), ("lon", "lat"))
TRUTH = _Pair(("true_x", "true_y"), ("true_lon", "true_lat"))
END = _Pair(("end_x", "end_y"), ("end_lon", "end_lat"))


@dataclass
class _Header:
    """What a file's header chose: which frames its points are in, and the header's line."""

    metric: bool = False
    geographic: bool = False
    line: int = 1


def _header_check(file: str, pairs: tuple[_Pair, ...], header: _Header, *,
                  both: bool = False) -> Callable[[list[str], int], None]:
    """The check of a header's point columns: a whole position in x, y or lat, lon, and no
    column of the other frame (unless `both`, for waypoints); fills in `header`."""

    def check(names: list[str], line: int) -> None:
        header.line = line
        header.metric = any(c in names for pair in pairs for c in pair.metric)
        header.geographic = any(c in names for pair in pairs for c in pair.geographic)
        if header.metric and header.geographic and not both:
            # the position's frame is the file's; a column of the other frame is the intruder
            positioned = any(c in names for c in POSITION.metric)
            column = next(c for c in names for pair in pairs
                          if c in pair.columns(geographic=positioned))
            raise InputError("mixes x, y columns (metres) with lat, lon columns (degrees): "
                             "give every point in one frame", file=file, line=line,
                             column=column)
        if not header.metric and not header.geographic:
            raise InputError("missing the position columns: x, y (metres) or lat, lon "
                             "(degrees)", file=file, line=line, column="x")
        for geographic, present in ((False, header.metric), (True, header.geographic)):
            missing = [c for c in POSITION.columns(geographic) if c not in names]
            if present and missing:
                raise InputError("missing required column", file=file, line=line,
                                 column=missing[0])

    return check


def _degrees(cells: Cells, name: str, limit: float, optional: bool) -> float | None:
    return cells.number(name, optional=optional, check=lambda v: abs(v) <= limit,
                        rule=f"within +-{limit:g} degrees")


def _point(cells: Cells, pair: _Pair, geographic: bool, optional: bool = False
           ) -> tuple[float, float] | None:
    """A row's point as written (x, y in metres, or lon, lat in degrees); None when an
    optional point is left empty."""
    first, second = pair.columns(geographic)
    if geographic:
        values = (_degrees(cells, first, 180, optional), _degrees(cells, second, 90, optional))
    else:
        values = (_coordinate(cells, first, optional), _coordinate(cells, second, optional))
    if values[0] is None and values[1] is None:
        return None
    if values[0] is None or values[1] is None:
        names = (second, first) if geographic else (first, second)  # lat, lon; x, y
        raise cells.error(f"give both {names[0]} and {names[1]}, or neither",
                          first if values[0] is None else second)
    return values  # type: ignore[return-value]


@dataclass
class _Sheet:
    """A parsed mission file whose points are still as written (lon, lat for a geographic
    file): they are placed in the mission's frame once both files are read."""

    file: str
    header: _Header
    items: list
    lines: list[int]

    @property
    def geographic(self) -> bool:
        return self.header.geographic


def _target_sheet(text: str, file: str) -> _Sheet:
    targets, rows = [], []
    header = _Header()
    for row in records(text, file, TARGET_COLUMNS, TARGET_REQUIRED,
                       _header_check(file, (POSITION, TRUTH), header)):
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
        truth = _point(cells, TRUTH, header.geographic, optional=True)
        extra = dict(
            sigma_pos=_non_negative(cells, "sigma_pos"),
            sigma_k=_non_negative(cells, "sigma_k"),
            q_k=_non_negative(cells, "q_k"),
            true_x=None if truth is None else truth[0],
            true_y=None if truth is None else truth[1],
            true_k=_visibility(cells, "true_k", optional=True),
        )
        ident = cells.text("id")
        x, y = _point(cells, POSITION, header.geographic)  # type: ignore[misc]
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
    return _Sheet(file, header, targets, [row.line for row in rows])


def _metric_only(sheet: _Sheet) -> list:
    """The items of a file read on its own, which must then be in metres."""
    if sheet.geographic:
        raise InputError("lat, lon columns: a geographic file is read together with the rest "
                         "of its mission (read_mission or parse_mission), which places both "
                         "files in one frame", file=sheet.file, line=sheet.header.line,
                         column="lat")
    return sheet.items


def parse_targets(text: str, file: str = "<targets>") -> list[Target]:
    """Targets from the text of a targets.csv in metres (x, y)."""
    return _metric_only(_target_sheet(text, file))


def _vehicle_sheet(text: str, file: str) -> _Sheet:
    vehicles, rows = [], []
    header = _Header()
    for row in records(text, file, VEHICLE_COLUMNS, VEHICLE_REQUIRED,
                       _header_check(file, (POSITION, END), header)):
        cells = Cells(row, file)
        end = _point(cells, END, header.geographic, optional=True)
        ident = cells.text("id")
        x, y = _point(cells, POSITION, header.geographic)  # type: ignore[misc]
        try:
            vehicle = Vehicle(
                ident, x, y, speed=_positive(cells, "speed"),
                bandwidth=_positive(cells, "bandwidth"),
                heading=cells.number("heading", optional=True),
                turn_radius=_non_negative(cells, "turn_radius"),
                end=end,
            )
        except InputError as error:
            raise error.located(file=file, line=row.line) from None
        vehicles.append(vehicle)
        rows.append(row)
    if not vehicles:
        raise _norecords(file)
    _unique_ids(vehicles, rows, file)
    return _Sheet(file, header, vehicles, [row.line for row in rows])


def parse_vehicles(text: str, file: str = "<vehicles>") -> list[Vehicle]:
    """Vehicles from the text of a vehicles.csv in metres (x, y)."""
    return _metric_only(_vehicle_sheet(text, file))


def _points_of(item: Target | Vehicle) -> Iterator[tuple[_Pair, tuple[float, float]]]:
    """The points an item was given, as written."""
    yield POSITION, (item.x, item.y)
    if isinstance(item, Target) and item.true_x is not None:
        yield TRUTH, (item.true_x, item.true_y)
    if isinstance(item, Vehicle) and item.end is not None:
        yield END, item.end


def _moved(item: Target | Vehicle, points: dict[_Pair, tuple[float, float]]):
    """The item with its points replaced by those in the mission's frame."""
    changes: dict[str, object] = {"x": points[POSITION][0], "y": points[POSITION][1]}
    if TRUTH in points:
        changes.update(true_x=points[TRUTH][0], true_y=points[TRUTH][1])
    if END in points:
        changes["end"] = points[END]
    return replace(item, **changes)


def _placed(sheets: list[_Sheet], origin: tuple[float, float] | None, crs: CRS | None
            ) -> tuple[list[list], GeoFrame | None]:
    """The sheets' items in the mission's planning frame, and that frame (None: local metres
    with no place on the Earth). Geographic points (or x, y in `crs`) go to a GeoFrame
    centred on them; `origin` (lat, lon) puts metric x, y on the Earth as they are."""
    first = sheets[0]
    for sheet in sheets[1:]:
        if sheet.geographic != first.geographic:
            frames = ("lat, lon", "x, y") if sheet.geographic else ("x, y", "lat, lon")
            raise InputError(f"gives {frames[0]} but {first.file} gives {frames[1]}: every "
                             "file of a mission uses one frame", file=sheet.file,
                             line=sheet.header.line, column=POSITION.named(sheet.geographic))
    if first.geographic and (origin is not None or crs is not None):
        option = "--origin" if origin is not None else "--crs"
        raise InputError(f"{option} places x, y columns on the Earth, but this file gives "
                         "lat, lon already", file=first.file, line=first.header.line,
                         column="lat")
    if origin is not None and crs is not None:
        raise InputError("give --origin or --crs, not both (x, y are either metres from an "
                         "origin or coordinates in a projected CRS)")
    if not first.geographic and origin is None and crs is None:
        return [sheet.items for sheet in sheets], None
    where = [(s, i, pair, point) for s, sheet in enumerate(sheets)
             for i, item in enumerate(sheet.items) for pair, point in _points_of(item)]
    written = np.array([point for *_, point in where], dtype=float)
    if origin is not None:
        frame, local = GeoFrame(*origin), written
    else:
        lonlat = written if first.geographic else crs_to_lonlat(crs, written)
        for (s, i, pair, _), ok in zip(where, np.isfinite(lonlat).all(axis=1), strict=True):
            if not ok:
                raise InputError(f"this x, y lies outside what {crs.name} can place on the "
                                 "Earth",
                                 file=sheets[s].file, line=sheets[s].lines[i],
                                 column=pair.metric[0])
        frame = GeoFrame.centred_on(lonlat)
        local = frame.from_lonlat(lonlat)
    distances = np.hypot(local[:, 0], local[:, 1])  # geodesic, in an azimuthal-equidistant frame
    for (s, i, pair, _), distance in zip(where, distances, strict=True):
        if not distance <= MAX_FRAME_RADIUS:
            raise InputError(
                f"this point is {distance / 1e3:.0f} km from the mission's centre (lat "
                f"{frame.lat:.5f}, lon {frame.lon:.5f}); a geolocated mission must lie within "
                f"{MAX_FRAME_RADIUS / 1e3:.0f} km of it, where its local frame keeps distances "
                "within 0.07 % of the geodesic: split the mission", file=sheets[s].file,
                line=sheets[s].lines[i], column=pair.named(first.geographic))
    points: list[list[dict[_Pair, tuple[float, float]]]] = [
        [{} for _ in sheet.items] for sheet in sheets]
    for (s, i, pair, _), xy in zip(where, local, strict=True):
        points[s][i][pair] = (float(xy[0]), float(xy[1]))
    placed = []
    for sheet, sheet_points in zip(sheets, points, strict=True):
        items = []
        for item, item_points, line in zip(sheet.items, sheet_points, sheet.lines, strict=True):
            try:
                items.append(_moved(item, item_points))
            except InputError as error:
                raise error.located(file=sheet.file, line=line) from None
        placed.append(items)
    return placed, frame


def parse_waypoints(text: str, mission: Mission, file: str = "<waypoints>"
                    ) -> dict[str, np.ndarray]:
    """Paths per vehicle from the text of a waypoints.csv, checked against the mission.

    Rows of a vehicle may come in any order; their seq must be 0, 1, 2, ... The optional t
    column is checked against the path: t grows by segment length / speed (1e-6 relative).
    A geolocated mission's waypoints may give lat, lon instead of (or beside) x, y; given
    both, x, y (the planning frame, exact) are used and lat, lon must name the same points
    to WAYPOINT_AGREEMENT metres.
    """
    header = _Header()
    entries: list[tuple[str, int, tuple | None, tuple | None, float | None, int]] = []
    for row in records(text, file, WAYPOINT_COLUMNS, WAYPOINT_REQUIRED,
                       _header_check(file, (POSITION,), header, both=True)):
        if header.geographic and mission.frame is None:
            raise InputError("lat, lon columns, but the mission is not geolocated (its files "
                             "give x, y: place it with --origin or --crs)", file=file,
                             line=header.line, column="lat")
        cells = Cells(row, file)
        vehicle = cells.text("vehicle")
        if vehicle not in mission.vehicle_index:
            raise cells.error(f"vehicle {vehicle!r} is not in the vehicles file", "vehicle")
        seq = cells.number("seq", check=lambda v: v >= 0 and v == int(v),
                           rule="a whole number >= 0")
        entries.append((vehicle, int(seq),
                     _point(cells, POSITION, False) if header.metric else None,
                     _point(cells, POSITION, True) if header.geographic else None,
                     cells.number("t", optional=True, check=lambda v: v >= 0, rule=">= 0"),
                     row.line))
    if not entries:
        raise _norecords(file)
    points = _waypoint_points(entries, mission.frame, file)
    by_vehicle: dict[str, list[tuple[int, float, float, float | None, int]]] = {}
    for (vehicle, seq, _, _, t, line), (x, y) in zip(entries, points, strict=True):
        by_vehicle.setdefault(vehicle, []).append((seq, x, y, t, line))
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
        if np.hypot(*offset) > PATH_END_TOLERANCE * mission.scale:
            columns = ("x", "y") if entries[0][2] is not None else ("lon", "lat")
            raise InputError(
                f"the path of vehicle {vehicle_id!r} starts at ({points[0][0]:g}, "
                f"{points[0][1]:g}), not at the vehicle's start ({vehicle.x:g}, {vehicle.y:g})",
                file=file, line=rows[0][-1],
                column=columns[int(abs(offset[1]) > abs(offset[0]))])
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


def _waypoint_points(rows: list, frame: GeoFrame | None, file: str) -> list[tuple[float, float]]:
    """Each waypoint row's point in the planning frame: its x, y, else its lat, lon projected
    (checked against x, y where a row gives both)."""
    if rows[0][3] is None:
        return [metric for _, _, metric, *_ in rows]
    local = frame.from_lonlat(np.array([lonlat for *_, lonlat, _, _ in rows], dtype=float))
    if rows[0][2] is None:
        for (*_, line), xy in zip(rows, local, strict=True):
            if not np.isfinite(xy).all():
                raise InputError("this lat, lon cannot be placed in the mission's frame",
                                 file=file, line=line, column="lat")
        return [(float(x), float(y)) for x, y in local]
    for (_, _, metric, _, _, line), xy in zip(rows, local, strict=True):
        apart = float(np.hypot(*(np.asarray(metric) - xy)))
        if not apart <= WAYPOINT_AGREEMENT:
            raise InputError(f"lat, lon lie {apart:.3g} m from x, y: they must name the same "
                             "point (x, y are used; were they planned with another frame, or "
                             "edited?)", file=file, line=line, column="lat")
    return [metric for _, _, metric, *_ in rows]


def read_targets(path: str | Path) -> list[Target]:
    return parse_targets(read_text(path), _file_name(path))


def read_vehicles(path: str | Path) -> list[Vehicle]:
    return parse_vehicles(read_text(path), _file_name(path))


def read_waypoints(path: str | Path, mission: Mission) -> dict[str, np.ndarray]:
    return parse_waypoints(read_text(path), mission, _file_name(path))


def parse_mission(targets_text: str, vehicles_text: str, *, targets_file: str = "<targets>",
                  vehicles_file: str = "<vehicles>", sensor: Sensor | str = Sensor.LOW_SNR,
                  name: str = "mission", origin: tuple[float, float] | None = None,
                  crs: str | None = None) -> Mission:
    """A mission from the texts of its targets.csv and vehicles.csv, placed in its frame:
    lat, lon files (or x, y in a projected `crs` such as "EPSG:32631") are planned in a
    GeoFrame centred on all their points; `origin` = (lat, lon) puts metric x, y on the
    Earth as metres east and north of it; otherwise x, y stay local metres."""
    projection = None if crs is None else projected_crs(crs)  # refused before the files
    sheets = [_target_sheet(targets_text, targets_file),
              _vehicle_sheet(vehicles_text, vehicles_file)]
    (targets, vehicles), frame = _placed(sheets, origin, projection)
    return Mission(tuple(targets), tuple(vehicles), Sensor(sensor), name=name, frame=frame)


def read_mission(targets_path: str | Path, vehicles_path: str | Path,
                 sensor: Sensor | str = Sensor.LOW_SNR, *,
                 origin: tuple[float, float] | None = None, crs: str | None = None) -> Mission:
    """A mission from a targets.csv and a vehicles.csv (see `parse_mission` for the frame)."""
    check_one_stdin(targets_path, vehicles_path)
    path = Path(targets_path)
    name = ("stdin" if str(targets_path) == STDIN else
            path.absolute().parent.name if path.stem == "targets" else path.stem)
    return parse_mission(read_text(targets_path), read_text(vehicles_path),
                         targets_file=_file_name(targets_path),
                         vehicles_file=_file_name(vehicles_path), sensor=sensor, name=name,
                         origin=origin, crs=crs)
