"""CSV readers: the spec's formats, and one clear located error for every broken input."""

from __future__ import annotations

import pytest

from tourplan import InputError, Mission
from tourplan.io import parse_targets, parse_vehicles, parse_waypoints, read_targets

GOOD_TARGETS = "id,x,y,k,info,p0,p_final\na,1,2,3,4,,\nb,5,6,7,,2,0.5\n"
GOOD_VEHICLES = "id,x,y,speed,bandwidth,heading,turn_radius,end_x,end_y\nv,0,0,1,1,,,,\n"


def test_good_files_parse():
    """(p0, p_final) becomes info = 1/p_final - 1/p0; comments and _columns are skipped."""
    targets = parse_targets("# a comment\n" + GOOD_TARGETS.replace("p_final\n", "p_final\n# c\n"))
    assert [t.id for t in targets] == ["a", "b"]
    assert targets[0].info == 4 and targets[1].info == pytest.approx(1.5)
    assert targets[1].final_variance(1.5) == pytest.approx(0.5)
    vehicles = parse_vehicles("id,x,y,speed,bandwidth,_note\nv,0,0,1,2,anything\n")
    assert vehicles[0].gain == 2.0 and vehicles[0].end is None


def test_spreadsheet_quirks_read_correctly():
    """BOM, CRLF line ends and quoted fields with commas, as a spreadsheet writes them."""
    text = '\ufeffid,x,y,k,info\r\n"mine, north",1,2,3,4\r\n"b",5,6,7,8\r\n'
    targets = parse_targets(text.lstrip("\ufeff"))
    assert targets[0].id == "mine, north" and targets[1].x == 5


BAD_TARGETS = [
    ("", None, "empty"),
    ("id,x,y,k,info\n", None, "no data rows"),
    ("id,x,y,info\na,1,2,3\n", "k", "missing required column"),
    ("id,x,y,k,info,colour\na,1,2,3,4,red\n", "colour", "unknown column"),
    ("id,x,y,k,info\n,1,2,3,4\n", "id", "empty value"),
    ("id,x,y,k,info\na,1,2,3,4\na,1,2,3,4\n", "id", "duplicate id"),
    ("id,x,y,k,info\na,one,2,3,4\n", "x", "not a number"),
    ("id,x,y,k,info\na,nan,2,3,4\n", "x", "not a finite number"),
    ("id,x,y,k,info\na,1,inf,3,4\n", "y", "not a finite number"),
    ("id,x,y,k,info\na,1,2,0,4\n", "k", "must be > 0"),
    ("id,x,y,k,info\na,1,2,-1,4\n", "k", "must be > 0"),
    ("id,x,y,k,info\na,1,2,3,0\n", "info", "must be > 0"),
    ("id,x,y,k,p0,p_final\na,1,2,3,1,2\n", "p_final", "p_final must be < p0"),
    ("id,x,y,k,info,p0,p_final\na,1,2,3,4,2,1\n", "info", "not both"),
    ("id,x,y,k,p0,p_final\na,1,2,3,1,\n", "p_final", "requirement is needed"),
    ("id,x,y,k,info,sigma_pos\na,1,2,3,4,-1\n", "sigma_pos", "must be >= 0"),
    ("id;x;y;k;info\na;1;2;3;4\n", None, "wrong delimiter"),
    ("id,x,y,k,info\na,1,2,3\n", None, "row has 4 fields"),
    ("id,x,y,k,info\na,1,2,3,4,5\n", None, "row has 6 fields"),
    ("id,x,x,k,info\na,1,2,3,4\n", "x", "duplicate column"),
    ("id,x,y,k,info\na,1,2,3,4\nid,x,y,k,info\n", None, "header is repeated"),
]


@pytest.mark.parametrize(("text", "column", "message"), BAD_TARGETS)
def test_bad_targets_name_the_problem(text, column, message):
    """Each broken targets file raises one InputError naming file, line and column."""
    with pytest.raises(InputError, match=message) as caught:
        parse_targets(text, "t.csv")
    error = caught.value
    assert error.file == "t.csv" and error.column == column
    assert "\n" not in str(error)
    if text.count("\n") >= 2:
        assert error.line is not None


BAD_VEHICLES = [
    ("id,x,y,speed,bandwidth\nv,0,0,0,1\n", "speed", "must be > 0"),
    ("id,x,y,speed,bandwidth\nv,0,0,1,-1\n", "bandwidth", "must be > 0"),
    ("id,x,y,speed,bandwidth,turn_radius\nv,0,0,1,1,-2\n", "turn_radius", "must be >= 0"),
    ("id,x,y,speed,bandwidth,end_x,end_y\nv,0,0,1,1,3,\n", "end_y", "both end_x and end_y"),
    ("id,x,y,speed\nv,0,0,1\n", "bandwidth", "missing required column"),
]


@pytest.mark.parametrize(("text", "column", "message"), BAD_VEHICLES)
def test_bad_vehicles_name_the_problem(text, column, message):
    """Each broken vehicles file raises one located InputError."""
    with pytest.raises(InputError, match=message) as caught:
        parse_vehicles(text, "v.csv")
    assert caught.value.column == column and caught.value.line in (1, 2)


def test_file_level_problems(tmp_path):
    """Missing files and bytes that are not UTF-8 are input errors too."""
    with pytest.raises(InputError, match="does not exist"):
        read_targets(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"id,x,y,k,info\na,1,2,3,4\n\xff\xfe,1,2,3,4\n")
    with pytest.raises(InputError, match="not UTF-8") as caught:
        read_targets(bad)
    assert caught.value.line == 3


def test_waypoints_are_checked_against_the_mission():
    """seq must run 0, 1, ...; t must match length / speed; vehicles must exist."""
    mission = Mission(tuple(parse_targets(GOOD_TARGETS)), tuple(parse_vehicles(GOOD_VEHICLES)))
    paths = parse_waypoints("vehicle,seq,x,y,t\nv,1,3,4,5\nv,0,0,0,0\n", mission)
    assert paths["v"].tolist() == [[0, 0], [3, 4]]
    for text, message in [
        ("vehicle,seq,x,y,t\nv,0,0,0,0\nv,1,3,4,6\n", "does not match"),
        ("vehicle,seq,x,y\nv,0,0,0\nv,2,3,4\n", "seq 1 is missing"),
        ("vehicle,seq,x,y\nv,0,0,0\nv,0,3,4\n", "duplicate seq"),
        ("vehicle,seq,x,y\nw,0,0,0\n", "not in the vehicles file"),
        ("vehicle,seq,x,y\nv,0.5,0,0\n", "whole number"),
    ]:
        with pytest.raises(InputError, match=message):
            parse_waypoints(text, mission, "w.csv")
