"""The batch manifest: paths relative to it, defaults, located errors, unknown columns."""

from __future__ import annotations

from pathlib import Path

import pytest

from tourplan.batch import parse_manifest
from tourplan.errors import InputError


def test_manifest_paths_are_relative_to_the_manifest(tmp_path):
    """Relative paths are taken from the manifest's folder; empty optional cells give the
    defaults (low-snr, seed 0, plan, one run)."""
    text = ("# a study\nname,targets,vehicles,sensor,seed,kind,runs\n"
            "a,x/t.csv,/abs/v.csv,,,,\n"
            "b,t.csv,v.csv,shannon,3,simulate,5\n")
    a, b = parse_manifest(text, tmp_path, "study.csv")
    assert a.targets == tmp_path / "x" / "t.csv" and a.vehicles == Path("/abs/v.csv")
    assert (a.sensor, a.seed, a.kind, a.runs, a.time_limit) == ("low-snr", 0, "plan", 1, None)
    assert (b.sensor, b.seed, b.kind, b.runs) == ("shannon", 3, "simulate", 5)


@pytest.mark.parametrize("row, column, line", [
    ("a,t.csv,v.csv,,,,\nA,t.csv,v.csv,,,,", "name", 3),
    ("a,t.csv,v.csv,,,walk,", "kind", 2),
    ("../up,t.csv,v.csv,,,,", "name", 2),
    ("results.csv,t.csv,v.csv,,,,", "name", 2),
    ("a,t.csv,v.csv,radar,,,", "sensor", 2),
    ("a,t.csv,v.csv,,-1,,", "seed", 2),
    ("a,t.csv,v.csv,,1.5,,", "seed", 2),
    ("a,t.csv,v.csv,,,,0", "runs", 2),
    ("a,,v.csv,,,,", "targets", 2),
])
def test_bad_manifests_are_located(row, column, line):
    """A bad manifest cell is an InputError naming file, line and column."""
    text = "name,targets,vehicles,sensor,seed,kind,runs\n" + row + "\n"
    with pytest.raises(InputError) as caught:
        parse_manifest(text, ".", "study.csv")
    assert (caught.value.file, caught.value.line, caught.value.column) == (
        "study.csv", line, column)


def test_unknown_manifest_column_is_refused():
    """A typo in the header is an error, not silently ignored."""
    with pytest.raises(InputError, match="seeds"):
        parse_manifest("name,targets,vehicles,seeds\na,t.csv,v.csv,1\n", ".", "m.csv")


@pytest.mark.parametrize("row, column", [
    ("s,t.csv,v.csv,simulate,5,,", "time_limit"),
    ("s,t.csv,v.csv,simulate,,20,", "iterations"),
    ("p,t.csv,v.csv,plan,,,3", "replan_time_limit"),
])
def test_budgets_say_whose_they_are(row, column):
    """time_limit/iterations are a plan's whole budget; a simulation gives the budget of
    each re-plan (replan_*), and a column of the other kind is a located error."""
    text = "name,targets,vehicles,kind,time_limit,iterations,replan_time_limit\n" + row + "\n"
    with pytest.raises(InputError) as caught:
        parse_manifest(text, ".", "study.csv")
    assert (caught.value.line, caught.value.column) == (2, column)


def test_a_simulation_row_takes_replan_budgets():
    """replan_time_limit and replan_iterations of a simulate row are read as given."""
    (item,) = parse_manifest("name,targets,vehicles,kind,replan_time_limit,replan_iterations\n"
                             "s,t.csv,v.csv,simulate,1.5,40\n", ".", "study.csv")
    assert (item.replan_time_limit, item.replan_iterations) == (1.5, 40)
    assert (item.time_limit, item.iterations) == (None, None)


def test_a_row_may_place_its_metric_files_on_the_earth(tmp_path):
    """origin_lat, origin_lon (or crs) are the plan command's --origin (--crs) per mission;
    half an origin, a latitude beyond 90 degrees, or an origin with a crs is located."""
    header = "name,targets,vehicles,origin_lat,origin_lon,crs\n"
    a, b, c = parse_manifest(header + "a,t.csv,v.csv,51.4,3.05,\nb,t.csv,v.csv,,,EPSG:32631\n"
                             "c,t.csv,v.csv,,,\n", tmp_path, "m.csv")
    assert (a.origin, a.crs) == ((51.4, 3.05), None)
    assert (b.origin, b.crs) == (None, "EPSG:32631") and (c.origin, c.crs) == (None, None)
    for row, column in (("a,t.csv,v.csv,51.4,,", "origin_lon"),
                        ("a,t.csv,v.csv,91,3,", "origin_lat"),
                        ("a,t.csv,v.csv,51.4,3.05,EPSG:32631", "crs")):
        with pytest.raises(InputError) as caught:
            parse_manifest(header + row + "\n", tmp_path, "m.csv")
        assert (caught.value.file, caught.value.line, caught.value.column) == ("m.csv", 2,
                                                                              column)
