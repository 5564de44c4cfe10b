"""Hostile input (issue 7, part 1): every file ends in a valid mission or one located InputError.

Valid-looking CSVs are generated the way spreadsheets and scripts write them (quoted fields with
commas, quotes and line breaks, CRLF, a BOM, comments, ignored `_` columns, empty columns at the
right); each then gets one defect. Random bytes and CSV-like noise must never raise anything but
InputError. The CLI is driven through main(argv): exit 2 with one stderr line, nothing written.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import tempfile
import threading
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tourplan.app.cli import main
from tourplan.errors import InputError
from tourplan.io import parse_targets, parse_vehicles, read_targets, readers

SOAK = bool(os.environ.get("TOURPLAN_SOAK"))
FUZZ = settings(max_examples=2000 if SOAK else 120, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

# Ids: any text a spreadsheet cell may hold, without the characters no CSV can carry (NUL,
# lone surrogates) and without surrounding blanks (the reader strips cells).
ID_CHARS = st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00")
IDS = st.text(ID_CHARS, min_size=1, max_size=12).map(str.strip).filter(bool)


def _number_text(low: float, high: float) -> st.SearchStrategy[str]:
    """A number in [low, high] written as people and programs write numbers."""
    values = st.floats(low, high, allow_nan=False, allow_infinity=False)
    styles = st.sampled_from([repr, lambda v: f"{v:.17g}", lambda v: f"{v:e}",
                              lambda v: f"{v:+.6f}", lambda v: f" {v:g} "])
    return st.builds(lambda v, style: style(v), values, styles)


@st.composite
def target_tables(draw: st.DrawFn) -> tuple[list[str], list[list[str]]]:
    """A header and rows of a valid targets.csv, as cell texts."""
    header = ["id", "x", "y", "k"]
    by_variance = draw(st.booleans())
    header += ["p0", "p_final"] if by_variance else ["info"]
    if draw(st.booleans()):
        header.append("sigma_pos")
    if draw(st.booleans()):
        header.insert(draw(st.integers(0, len(header))), "_note")
    ids = draw(st.lists(IDS, min_size=1, max_size=6, unique=True))
    rows = []
    for ident in ids:
        cells = {"id": ident, "x": draw(_number_text(-1e7, 1e7)),
                 "y": draw(_number_text(-1e7, 1e7)), "k": draw(_number_text(1e-3, 1e3)),
                 "sigma_pos": draw(st.sampled_from(["", "0", "1.5"])),
                 "_note": draw(st.text(ID_CHARS, max_size=8))}
        if by_variance:
            p0 = draw(st.floats(1e-3, 1e3))
            cells["p0"], cells["p_final"] = repr(p0), repr(p0 * draw(st.floats(1e-3, 0.9)))
        else:
            cells["info"] = draw(_number_text(1e-3, 1e3))
        rows.append([cells[name] for name in header])
    return header, rows


def _write_csv(header: list[str], rows: list[list[str]], *, terminator: str = "\n",
               bom: bool = False, comments: bool = False, padding: int = 0,
               quote_all: bool = False) -> tuple[str, list[int]]:
    """The CSV text, and the physical line on which each data row begins."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator=terminator,
                        quoting=csv.QUOTE_ALL if quote_all else csv.QUOTE_MINIMAL)
    starts = []
    line = 1
    if comments:
        buffer.write("# written by a test" + terminator)
        line += 1
    writer.writerow(header + [""] * padding)
    line += 1
    for row in rows:
        if comments:
            buffer.write(terminator + "  # a comment between rows" + terminator)
            line += 2
        starts.append(line)
        before = buffer.tell()
        writer.writerow(row + [""] * padding)
        written = buffer.getvalue()[before:]
        line += written.count("\n") + written.count("\r") - written.count("\r\n")
    return ("\ufeff" if bom else "") + buffer.getvalue(), starts


def _quote_first(cell: str) -> bool:
    """A cell that csv.writer would leave bare but that begins like a comment."""
    return cell.startswith("#")


@FUZZ
@given(table=target_tables(), terminator=st.sampled_from(["\n", "\r\n", "\r"]),
       bom=st.booleans(), comments=st.booleans(), padding=st.integers(0, 2),
       quote_all=st.booleans())
def test_valid_files_read_exactly(table, terminator, bom, comments, padding, quote_all):
    """Spreadsheet-written targets files (quotes, CRLF, BOM, comments) read back cell for cell."""
    header, rows = table
    # csv.writer leaves "\n" unquoted when the line terminator is "\r"; spreadsheets quote it.
    quote_all = quote_all or any(_quote_first(row[0]) or "\n" in "".join(row) or
                                 "\r" in "".join(row) for row in rows)
    text, _ = _write_csv(header, rows, terminator=terminator, bom=bom, comments=comments,
                         padding=padding, quote_all=quote_all)
    targets = parse_targets(text, "t.csv")
    assert [t.id for t in targets] == [row[header.index("id")] for row in rows]
    for target, row in zip(targets, rows, strict=True):
        assert target.x == float(row[header.index("x")])
        assert target.k == float(row[header.index("k")])
        if "info" in header:
            assert target.info == float(row[header.index("info")])
        else:
            p0, p_final = (float(row[header.index(c)]) for c in ("p0", "p_final"))
            assert target.info == 1.0 / p_final - 1.0 / p0


def _defects() -> list[tuple[str, str | None]]:
    """Defect kinds: (name, the column the error must name, or None for a row-level error)."""
    return [("not_a_number", "x"), ("nan", "y"), ("infinite", "x"), ("k_zero", "k"),
            ("k_negative", "k"), ("k_out_of_range", "k"), ("coordinate_out_of_range", "y"),
            ("info_zero", None), ("empty_id", "id"), ("duplicate_id", "id"),
            ("short_row", None), ("long_row", None), ("unterminated_quote", None),
            ("nul_byte", None), ("repeated_header", None), ("very_long_field", None),
            ("unicode_digits", "x"), ("underscore_number", "k"), ("stray_quote", None)]


HEADER_DEFECTS = ["missing_column", "unknown_column", "duplicate_column", "empty_column_name",
                  "semicolons"]


def _apply(defect: str, header: list[str], rows: list[list[str]], victim: int) -> None:
    """Break one row (rows[victim]) of the table in place."""
    row = rows[victim]
    column = dict(_defects())[defect]
    where = header.index(column) if column else None
    if defect in ("not_a_number",):
        row[where] = "twelve"
    elif defect == "nan":
        row[where] = "NaN"
    elif defect == "infinite":
        row[where] = "-inf"
    elif defect == "k_zero":
        row[where] = "0"
    elif defect == "k_negative":
        row[where] = "-2.5"
    elif defect == "k_out_of_range":
        row[where] = "1e30"
    elif defect == "coordinate_out_of_range":
        row[where] = "-3e15"
    elif defect == "info_zero":
        name = "info" if "info" in header else "p_final"
        row[header.index(name)] = "0"
    elif defect == "empty_id":
        row[where] = "  "
    elif defect == "duplicate_id":
        row[where] = rows[victim - 1][where] if victim else row[where]
    elif defect == "short_row":
        row.pop()
    elif defect == "long_row":
        row.append("surplus")
    elif defect == "unicode_digits":
        row[where] = "\u0661\u0662"
    elif defect == "underscore_number":
        row[where] = "1_5"
    elif defect == "very_long_field":
        row[header.index("id")] = "x" * 200_000


@FUZZ
@given(table=target_tables(), defect=st.sampled_from([name for name, _ in _defects()]),
       victim=st.integers(0, 10), terminator=st.sampled_from(["\n", "\r\n"]),
       bom=st.booleans(), comments=st.booleans())
def test_one_defect_is_one_located_error(table, defect, victim, terminator, bom, comments):
    """Each row defect raises one InputError naming the file, the row's line and the column."""
    header, rows = table
    victim = min(victim, len(rows) - 1)
    if defect == "duplicate_id":
        if len(rows) < 2:
            rows.append(["t" + cell for cell in rows[0]])  # any cells: the id is overwritten
            rows[1] = list(rows[0])
        victim = max(victim, 1)
    # Line breaks inside cells are covered above; here they would blur which line is which.
    rows = [[cell.replace("\r", " ").replace("\n", " ") for cell in row] for row in rows]
    _apply(defect, header, rows, victim)
    for row in rows:  # an id beginning with '#' would turn its line into a comment
        if row and _quote_first(row[0]):
            row[0] = "t" + row[0]
    quote_all = header[0] != "id"
    text, starts = _write_csv(header, rows, terminator=terminator, bom=bom, comments=comments,
                              quote_all=quote_all)
    if defect == "unterminated_quote":
        lines = text.split(terminator)
        lines[starts[victim] - 1] += ',"open'
        text = terminator.join(lines)
    elif defect == "stray_quote":  # a quote right after a closed quoted field
        lines = text.split(terminator)
        index = starts[victim] - 1
        lines[index] = '"a"b,' + lines[index]
        text = terminator.join(lines)
    elif defect == "nul_byte":
        lines = text.split(terminator)
        lines[starts[victim] - 1] += "\x00"
        text = terminator.join(lines)
    elif defect == "repeated_header":
        lines = text.split(terminator)
        lines.insert(starts[victim] - 1, ",".join(header))
        text = terminator.join(lines)
    with pytest.raises(InputError) as caught:
        parse_targets(text, "t.csv")
    error = caught.value
    assert error.file == "t.csv" and "\n" not in str(error) and "\r" not in str(error)
    if defect in ("unterminated_quote", "repeated_header", "nul_byte", "stray_quote",
                  "very_long_field", "short_row", "long_row"):
        assert error.line == starts[victim], (defect, error)
    elif defect == "duplicate_id":
        assert error.line == starts[victim] and error.column == "id"
    elif defect == "info_zero":
        assert error.line == starts[victim] and error.column in ("info", "p_final")
    else:
        assert error.line == starts[victim] and error.column == dict(_defects())[defect]


@FUZZ
@given(table=target_tables(), defect=st.sampled_from(HEADER_DEFECTS))
def test_header_defects_name_the_header_line(table, defect):
    """A broken header (missing, unknown, duplicate or empty name, wrong delimiter) is line 1."""
    header, rows = table
    header = list(header)
    if defect == "missing_column":
        index = header.index("k")
        header.pop(index)
        rows = [row[:index] + row[index + 1:] for row in rows]
    elif defect == "unknown_column":
        header.append("colour")
        rows = [row + ["red"] for row in rows]
    elif defect == "duplicate_column":
        header.append("x")
        rows = [row + ["1"] for row in rows]
    elif defect == "empty_column_name":
        header.insert(1, "")
        rows = [row[:1] + ["1"] + row[1:] for row in rows]
    text, _ = _write_csv(header, rows, quote_all=True)
    if defect == "semicolons":
        text = text.replace('","', '";"')
    with pytest.raises(InputError) as caught:
        parse_targets(text, "t.csv")
    assert caught.value.line == 1 and caught.value.file == "t.csv"


CSV_NOISE = st.lists(st.sampled_from(list('id,x,y,k,info\n\r"#; \t0123456789.e-+_\ufeff') +
                                     ["nan", "inf", "\x00", "\u2028", "é", "id,x,y,k,info\n",
                                      "id,x,y,speed,bandwidth\n"]), max_size=120).map("".join)


@FUZZ
@given(data=st.binary(max_size=400))
def test_random_bytes_never_crash(data):
    """Arbitrary bytes: targets or one InputError, nothing else."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "t.csv"
        path.write_bytes(data)
        try:
            targets = read_targets(path)
        except InputError as error:
            assert "\n" not in str(error) and error.file == str(path)
        else:
            assert targets


@FUZZ
@given(text=CSV_NOISE)
def test_csv_like_noise_never_crashes(text):
    """Text made of CSV's own characters: targets or vehicles, or one InputError."""
    for parse in (parse_targets, parse_vehicles):
        try:
            parse(text, "f.csv")
        except InputError as error:
            assert "\n" not in str(error)


VEHICLES = "id,x,y,speed,bandwidth\nv,0,0,2,1.5\n"
WAYPOINTS = "vehicle,seq,x,y\nv,0,0,0\nv,1,10,1\n"


def _run_cli(targets: bytes, vehicles: bytes = VEHICLES.encode()) -> tuple[int, str, list[str]]:
    """tourplan verify on the given files: exit code, stderr, and the folder's files after."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "t.csv").write_bytes(targets)
        (root / "v.csv").write_bytes(vehicles)
        (root / "w.csv").write_text(WAYPOINTS)
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["verify", str(root / "t.csv"), str(root / "w.csv"),
                         "--vehicles", str(root / "v.csv")])
        return code, err.getvalue(), sorted(p.name for p in root.iterdir())


@settings(FUZZ, max_examples=400 if SOAK else 40)
@given(data=st.one_of(st.binary(max_size=200), CSV_NOISE.map(str.encode)))
def test_cli_on_hostile_targets_exits_2_with_one_line(data):
    """Through main(argv): exit 2 with one stderr line naming the file, or a verified run."""
    code, err, files = _run_cli(data)
    assert files == ["t.csv", "v.csv", "w.csv"]
    assert "Traceback" not in err
    assert code in (0, 2, 4), err
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("tourplan: error: ") and "t.csv" in err


@pytest.mark.parametrize(("vehicles", "message"), [
    (b"\xef\xbb\xbfid,x,y,speed,bandwidth\r\nv,0,0,2,1.5\r\nw,1,1,0,1\r\n",
     "v.csv, line 3, column 'speed'"),
    (b'id,x,y,speed,bandwidth\n"v\nw",0,0,2,1.5\n"v\nw",1,1,1,1\n', "v.csv, line 4, column 'id'"),
    (b"id,x,y,speed,bandwidth,end_x\nv,0,0,2,1.5,1e13\n", "column 'end_x'"),
])
def test_cli_names_the_vehicles_file_line_and_column(vehicles, message):
    """Located errors survive BOM, CRLF and multi-line quoted ids, all the way to stderr."""
    code, err, _ = _run_cli(b"id,x,y,k,info\na,10,2,2,0.5\n", vehicles)
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_spreadsheet_export_reads_through_the_cli():
    """A BOM, CRLF, quoted ids with commas and line breaks, and empty right-hand columns."""
    targets = ('\ufeffid,x,y,k,info,,\r\n"mine, north",10,2,2,0.5,,\r\n'
               '"two\r\nlines",10.5,2,2,0.5,,\r\n').encode()
    code, err, _ = _run_cli(targets)
    assert code in (0, 4) and err == ""


def test_oversized_files_are_refused_before_parsing(tmp_path, monkeypatch):
    """Files past the size limit are one InputError, checked on the bytes read (pipes too)."""
    monkeypatch.setattr(readers, "MAX_FILE_BYTES", 1000)
    big = tmp_path / "t.csv"
    big.write_text("id,x,y,k,info\n" + "a,1,2,3,4\n" * 200)
    with pytest.raises(InputError, match="larger than"):
        read_targets(big)
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    writer = threading.Thread(target=fifo.write_text, args=("id,x,y,k,info\n" * 200,))
    writer.start()
    with pytest.raises(InputError, match="larger than"):
        read_targets(fifo)
    writer.join()


def test_a_pipe_reads_like_a_file(tmp_path):
    """Process substitution and named pipes work: the reader does not need a file size."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    writer = threading.Thread(target=fifo.write_text, args=("id,x,y,k,info\na,1,2,3,4\n",))
    writer.start()
    assert [t.id for t in read_targets(fifo)] == ["a"]
    writer.join()


def test_large_and_long_files_parse():
    """100,000 rows and a 100,000-character id parse; a longer field is refused (their speed
    is measured by benchmarks, not asserted here)."""
    rows = "".join(f"t{i},{i % 997}.5,{i % 991}.25,1.5,2\n" for i in range(100_000))
    targets = parse_targets("id,x,y,k,info\n" + rows, "t.csv")
    assert len(targets) == 100_000
    long_id = "m" * 100_000
    assert parse_targets(f"id,x,y,k,info\n{long_id},1,2,3,4\n")[0].id == long_id
    with pytest.raises(InputError, match="longer than") as caught:
        parse_targets(f"id,x,y,k,info\na,1,2,3,4\n{long_id * 2},1,2,3,4\n", "t.csv")
    assert caught.value.line == 3


@pytest.mark.parametrize(("text", "column"), [
    ("id,x,y,k,info\na,1e13,2,3,4\n", "x"),
    ("id,x,y,k,info\na,1,2,1e-13,4\n", "k"),
    ("id,x,y,k,p0,p_final\na,1,2,3,1,1e-320\n", "p_final"),
    ("id,x,y,k,info,true_x,true_y\na,1,2,3,4,1e300,0\n", "true_x"),
])
def test_magnitudes_beyond_float64_safety_are_refused(text, column):
    """Coordinates past 1e12 m, k outside [1e-12, 1e12] m and 1/p_final overflow are refused."""
    with pytest.raises(InputError) as caught:
        parse_targets(text, "t.csv")
    assert caught.value.column == column and caught.value.line == 2


def test_form_feed_and_line_separators_are_not_line_breaks():
    """Only CR, LF and CRLF end a CSV line; \\f, \\x85 and \\u2028 are ordinary characters."""
    text = "id,x,y,k,info\na\u2028b,1,2,3,4\nc\x85d\x0c,1,2,3,4\n"
    assert [t.id for t in parse_targets(text)] == ["a\u2028b", "c\x85d"]
    with pytest.raises(InputError) as caught:
        parse_targets("id,x,y,k,info\na,1,2,3,4\nb,one,2,3,4\n", "t.csv")
    assert caught.value.line == 3
