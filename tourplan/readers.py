"""CSV readers for targets, vehicles and waypoints, as the spec fixes them.

Reading a file and parsing its text are separate (`read_*` and `parse_*`), so parsing can be
tested on strings. Every problem is an InputError naming file, line and column.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .mission import Mission, Sensor, Target, Vehicle

__all__ = [
    "parse_targets",
    "parse_vehicles",
    "parse_waypoints",
    "read_targets",
    "read_vehicles",
    "read_waypoints",
    "read_mission",
    "read_text",
]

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
MAX_COORDINATE = 1e12
K_RANGE = (1e-12, 1e12)


def read_text(path: str | Path) -> str:
    """The file's text as UTF-8 (a BOM is dropped); InputError for missing or non-UTF-8 files."""
    path = Path(path)
    name = str(path)
    try:
        if path.is_dir():
            raise InputError("is a directory, not a CSV file", file=name)
        if path.stat().st_size > MAX_FILE_BYTES:
            raise InputError(f"file is larger than {MAX_FILE_BYTES // 2**20} MiB", file=name)
        # Read at most one byte past the limit: a pipe or a device has no size to check first.
        with path.open("rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise InputError(f"file is larger than {MAX_FILE_BYTES // 2**20} MiB", file=name)
    except FileNotFoundError:
        raise InputError("file does not exist", file=name) from None
    except PermissionError:
        raise InputError("file cannot be read (permission denied)", file=name) from None
    except OSError as error:
        raise InputError(f"file cannot be read ({error.strerror})", file=name) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = data[: error.start].count(b"\n") + 1
        raise InputError(f"bytes that are not UTF-8 (at byte {error.start})", file=name,
                         line=line) from None


@dataclass(frozen=True)
class _Row:
    line: int
    cells: dict[str, str]


# A physical line ends at \r\n, \n or \r, as for the csv module (str.splitlines would also
# split at form feeds, \x1c-\x1e, \x85 and \u2028/\u2029, which are ordinary characters here).
_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n)|[^\r\n]+\Z")
# A number as a person or a spreadsheet writes it: ASCII decimal, optional exponent. float()
# alone would also take "1_000" and non-ASCII digits, which are more likely typos than numbers.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)",
                     re.IGNORECASE | re.ASCII)


class _RecordStart:
    """Whether the csv reader is about to start a new record (not inside a quoted field)."""

    def __init__(self) -> None:
        self.value = True
        self.line = 0  # the physical line on which the current record began


def _physical_lines(text: str, start: _RecordStart) -> Iterator[str]:
    """The text's lines for csv.reader; a comment line becomes an empty line (so that line
    numbers stay the file's), but only where a record starts: a '#' at the start of a line
    inside a quoted, multi-line field is data."""
    for number, match in enumerate(_LINE.finditer(text), start=1):
        line = match.group()
        at_start, start.value = start.value, False
        if at_start:
            start.line = number
        yield "\n" if at_start and line.lstrip().startswith("#") else line


def _rows(text: str, file: str, known: tuple[str, ...], required: tuple[str, ...]
          ) -> Iterator[_Row]:
    """Records of a CSV text as {column: cell}, with their line numbers; checks the header.

    Reads what spreadsheets write: a BOM, CRLF or CR line ends, quoted fields with commas,
    quotes and line breaks, and empty columns at the right of the sheet (an empty header
    cell with only empty cells below it, at the end of the header)."""
    text = text.removeprefix("\ufeff")
    if "\x00" in text:
        line = _line_of(text, text.index("\x00"))
        raise InputError("file contains a NUL byte (binary data?)", file=file, line=line)
    start = _RecordStart()
    reader = csv.reader(_physical_lines(text, start), strict=True, skipinitialspace=True)
    header: list[str] | None = None
    header_line = 0
    try:
        for record in reader:
            start.value = True
            if not record or all(not cell.strip() for cell in record):
                continue
            line = reader.line_num - sum(_line_breaks(cell) for cell in record)
            if header is None:
                header_line = line
                header = [cell.strip() for cell in record]
                while len(header) > 1 and not header[-1]:
                    header.pop()
                _check_header(header, file, header_line, known, required)
                continue
            if len(record) != len(header):
                if len(record) < len(header) or any(cell.strip()
                                                    for cell in record[len(header):]):
                    raise InputError(f"row has {len(record)} fields, the header has "
                                     f"{len(header)}", file=file, line=line)
                record = record[: len(header)]
            if [cell.strip() for cell in record] == header:
                raise InputError("the header is repeated inside the file", file=file, line=line)
            yield _Row(line, {name: cell.strip() for name, cell in zip(header, record,
                                                                        strict=True)
                              if not name.startswith("_")})
    except csv.Error as error:
        problem = str(error)
        if "field limit" in problem:
            problem = f"a field is longer than {csv.field_size_limit()} characters"
        elif "unexpected end of data" in problem:
            problem = "a quoted field is opened on this line and never closed"
        raise InputError(f"malformed CSV ({problem})", file=file, line=start.line) from None
    if header is None:
        raise InputError("file is empty (no header row)", file=file)


def _line_breaks(cell: str) -> int:
    """Line breaks inside a (quoted) cell: \r\n, \n and \r each count once."""
    return cell.count("\n") + cell.count("\r") - cell.count("\r\n")


def _line_of(text: str, index: int) -> int:
    """The 1-based line of a character offset."""
    return _line_breaks(text[:index]) + 1


def _check_header(header: list[str], file: str, line: int, known: tuple[str, ...],
                  required: tuple[str, ...]) -> None:
    if len(header) == 1 and any(sep in header[0] for sep in ";\t|"):
        sep = next(sep for sep in ";\t|" if sep in header[0])
        raise InputError(f"wrong delimiter: fields must be separated by commas, found {sep!r}",
                         file=file, line=line)
    seen: set[str] = set()
    for name in header:
        if not name:
            raise InputError("empty column name in the header", file=file, line=line)
        if name in seen:
            raise InputError("duplicate column in the header", file=file, line=line, column=name)
        seen.add(name)
        if name not in known and not name.startswith("_"):
            raise InputError(f"unknown column (known: {', '.join(known)}; prefix a column "
                             f"with '_' to keep it unread)", file=file, line=line, column=name)
    for name in required:
        if name not in seen:
            raise InputError("missing required column", file=file, line=line, column=name)


class _Cells:
    """Typed access to one row's cells, raising located errors."""

    def __init__(self, row: _Row, file: str) -> None:
        self.row, self.file = row, file

    def error(self, problem: str, column: str | None = None) -> InputError:
        return InputError(problem, file=self.file, line=self.row.line, column=column)

    def text(self, name: str) -> str:
        value = self.row.cells.get(name, "")
        if not value:
            raise self.error("empty value (a non-empty id is required)", name)
        return value

    def number(self, name: str, *, optional: bool = False,
               check: Callable[[float], bool] | None = None, rule: str = "") -> float | None:
        raw = self.row.cells.get(name, "")
        if raw == "":
            if optional:
                return None
            raise self.error("empty value where a number is required", name)
        if not _NUMBER.fullmatch(raw):
            raise self.error(f"{raw!r} is not a number", name)
        value = float(raw)
        if not math.isfinite(value):
            raise self.error(f"{raw!r} is not a finite number", name)
        if check is not None and not check(value):
            raise self.error(f"{raw!r} must be {rule}", name)
        return value


def _positive(cells: _Cells, name: str, optional: bool = False) -> float | None:
    return cells.number(name, optional=optional, check=lambda v: v > 0, rule="> 0")


def _coordinate(cells: _Cells, name: str, optional: bool = False) -> float | None:
    return cells.number(name, optional=optional, check=lambda v: abs(v) <= MAX_COORDINATE,
                        rule=f"within +-{MAX_COORDINATE:g} m (is the unit right?)")


def _visibility(cells: _Cells, name: str, optional: bool = False) -> float | None:
    low, high = K_RANGE
    value = _positive(cells, name, optional)
    if value is not None and not low <= value <= high:
        raise cells.error(f"{cells.row.cells[name]!r} must be between {low:g} and {high:g} m "
                          "(is the unit right?)", name)
    return value


def _non_negative(cells: _Cells, name: str) -> float:
    value = cells.number(name, optional=True, check=lambda v: v >= 0, rule=">= 0")
    return 0.0 if value is None else value


def _unique_ids(items: list, rows: list[_Row], file: str) -> None:
    seen: dict[str, int] = {}
    for item, row in zip(items, rows, strict=True):
        if item.id in seen:
            raise InputError(f"duplicate id {item.id!r} (first on line {seen[item.id]})",
                             file=file, line=row.line, column="id")
        seen[item.id] = row.line


def _no_rows(file: str) -> InputError:
    return InputError("the header has no data rows below it", file=file)


def parse_targets(text: str, file: str = "<targets>") -> list[Target]:
    """Targets from the text of a targets.csv."""
    targets, rows = [], []
    for row in _rows(text, file, TARGET_COLUMNS, TARGET_REQUIRED):
        cells = _Cells(row, file)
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
        raise _no_rows(file)
    _unique_ids(targets, rows, file)
    return targets


def parse_vehicles(text: str, file: str = "<vehicles>") -> list[Vehicle]:
    """Vehicles from the text of a vehicles.csv."""
    vehicles, rows = [], []
    for row in _rows(text, file, VEHICLE_COLUMNS, VEHICLE_REQUIRED):
        cells = _Cells(row, file)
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
        raise _no_rows(file)
    _unique_ids(vehicles, rows, file)
    return vehicles


def parse_waypoints(text: str, mission: Mission, file: str = "<waypoints>"
                    ) -> dict[str, np.ndarray]:
    """Paths per vehicle from the text of a waypoints.csv, checked against the mission.

    Rows of a vehicle may come in any order; their seq must be 0, 1, 2, ... The optional t
    column is checked against the path: t grows by segment length / speed (1e-6 relative).
    """
    by_vehicle: dict[str, list[tuple[int, float, float, float | None, int]]] = {}
    for row in _rows(text, file, WAYPOINT_COLUMNS, WAYPOINT_REQUIRED):
        cells = _Cells(row, file)
        vehicle = cells.text("vehicle")
        if vehicle not in mission.vehicle_index:
            raise cells.error(f"vehicle {vehicle!r} is not in the vehicles file", "vehicle")
        seq = cells.number("seq", check=lambda v: v >= 0 and v == int(v),
                           rule="a whole number >= 0")
        by_vehicle.setdefault(vehicle, []).append(
            (int(seq), _coordinate(cells, "x"), _coordinate(cells, "y"),
             cells.number("t", optional=True, check=lambda v: v >= 0, rule=">= 0"), row.line))
    if not by_vehicle:
        raise _no_rows(file)
    paths = {}
    for vehicle_id, rows in by_vehicle.items():
        rows.sort()
        for expected, (seq, *_, line) in enumerate(rows):
            if seq != expected:
                problem = ("duplicate seq" if seq < expected else f"seq {expected} is missing")
                raise InputError(f"{problem} for vehicle {vehicle_id!r}", file=file, line=line,
                                 column="seq")
        points = np.array([(x, y) for _, x, y, _, _ in rows])
        speed = mission.vehicles[mission.vehicle_index[vehicle_id]].speed
        times = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))]) / speed
        for (_, _, _, t, line), expected_t in zip(rows, times, strict=True):
            if t is not None and abs(t - expected_t) > 1e-6 * max(1.0, expected_t):
                raise InputError(f"t = {t:g} does not match the path (length / speed gives "
                                 f"{expected_t:g})", file=file, line=line, column="t")
        paths[vehicle_id] = points
    return paths


def read_targets(path: str | Path) -> list[Target]:
    return parse_targets(read_text(path), str(path))


def read_vehicles(path: str | Path) -> list[Vehicle]:
    return parse_vehicles(read_text(path), str(path))


def read_waypoints(path: str | Path, mission: Mission) -> dict[str, np.ndarray]:
    return parse_waypoints(read_text(path), mission, str(path))


def read_mission(targets_path: str | Path, vehicles_path: str | Path,
                 sensor: Sensor | str = Sensor.LOW_SNR) -> Mission:
    """A mission from a targets.csv and a vehicles.csv."""
    path = Path(targets_path)
    name = path.absolute().parent.name if path.stem == "targets" else path.stem
    return Mission(tuple(read_targets(targets_path)), tuple(read_vehicles(vehicles_path)),
                   Sensor(sensor), name=name)
