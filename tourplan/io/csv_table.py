"""The CSV core every tourplan table is read with (targets, vehicles, waypoints, a batch
manifest): records with the physical line they began on, a checked header, and typed cells
whose errors name file, line and column.

Reads what spreadsheets write: a BOM, CRLF or CR line ends, quoted fields with commas, quotes
and line breaks, `#` comment lines, and empty columns at the right of the sheet. Columns whose
header starts with `_` are kept out of the rows (marked as not to be read).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from ..errors import InputError

__all__ = ["Row", "Cells", "records"]

# A physical line ends at \r\n, \n or \r, as for the csv module (str.splitlines would also
# split at form feeds, \x1c-\x1e, \x85 and \u2028/\u2029, which are ordinary characters here).
_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n)|[^\r\n]+\Z")
# A number as a person or a spreadsheet writes it: ASCII decimal, optional exponent. float()
# alone would also take "1_000" and non-ASCII digits, which are more likely typos than numbers.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)",
                     re.IGNORECASE | re.ASCII)


@dataclass(frozen=True)
class Row:
    """One record: the line it began on and its cells by column name (stripped)."""

    line: int
    cells: dict[str, str]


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


def records(text: str, file: str, known: tuple[str, ...], required: tuple[str, ...],
            check_header: Callable[[list[str], int], None] | None = None) -> Iterator[Row]:
    """The records of a CSV text as Rows, after checking its header against the `known`
    and `required` column names (and `check_header(header, line)`, for rules between
    columns); an InputError (file, line, column) for anything malformed.
    An empty column at the end of the header is taken as the sheet's blank right margin
    (allowed while the cells below it are empty)."""
    text = text.removeprefix("\ufeff")
    if "\x00" in text:
        line = _line_breaks(text[:text.index("\x00")]) + 1
        raise InputError("file contains a NUL byte (binary data?)", file=file, line=line)
    start = _RecordStart()
    reader = csv.reader(_physical_lines(text, start), strict=True, skipinitialspace=True)
    header: list[str] | None = None
    try:
        for record in reader:
            start.value = True
            if not record or all(not cell.strip() for cell in record):
                continue
            line = reader.line_num - sum(_line_breaks(cell) for cell in record)
            if header is None:
                header = [cell.strip() for cell in record]
                while len(header) > 1 and not header[-1]:
                    header.pop()
                _check_header(header, file, line, known, required)
                if check_header is not None:
                    check_header(header, line)
                continue
            if len(record) != len(header):
                if len(record) < len(header) or any(cell.strip()
                                                    for cell in record[len(header):]):
                    raise InputError(f"row has {len(record)} fields, the header has "
                                     f"{len(header)}", file=file, line=line)
                record = record[: len(header)]
            if [cell.strip() for cell in record] == header:
                raise InputError("the header is repeated inside the file", file=file, line=line)
            yield Row(line, {name: cell.strip() for name, cell in zip(header, record,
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
                             "with an underscore to keep it unread)", file=file, line=line,
                             column=name)
    for name in required:
        if name not in seen:
            raise InputError("missing required column", file=file, line=line, column=name)


class Cells:
    """Typed access to one row's cells, raising errors located at its line and column."""

    def __init__(self, row: Row, file: str) -> None:
        self.row, self.file = row, file

    def error(self, problem: str, column: str | None = None) -> InputError:
        return InputError(problem, file=self.file, line=self.row.line, column=column)

    def text(self, name: str) -> str:
        """A cell that must not be empty (an id, a name, a path)."""
        value = self.row.cells.get(name, "")
        if not value:
            raise self.error("empty value (a non-empty id is required)", name)
        return value

    def number(self, name: str, *, optional: bool = False,
               check: Callable[[float], bool] | None = None, rule: str = "") -> float | None:
        """A finite number (None for an empty optional cell); `check` it obeys `rule`."""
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

    def whole(self, name: str, *, low: int) -> int | None:
        """An optional whole number >= low (a seed, a count)."""
        value = self.number(name, optional=True, check=lambda v: v >= low and v == int(v),
                            rule=f"a whole number >= {low}")
        return None if value is None else int(value)
