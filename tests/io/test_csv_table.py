"""The CSV core shared by every table: records with their lines, typed and located cells."""

from __future__ import annotations

import pytest

from tourplan.errors import InputError
from tourplan.io import Cells, records

KNOWN, REQUIRED = ("name", "count", "size"), ("name",)


def test_records_keep_their_first_line_and_drop_unread_columns():
    """A record's line is where it begins (comments and quoted line breaks counted), and
    columns marked with '_' are not in its cells."""
    text = '# note\nname,count,_memo\n"a\nb",1,x\n\nc,2,y\n'
    rows = list(records(text, "f.csv", KNOWN, REQUIRED))
    assert [(r.line, r.cells) for r in rows] == [(3, {"name": "a\nb", "count": "1"}),
                                                  (6, {"name": "c", "count": "2"})]


def test_whole_numbers_are_checked_where_they_stand():
    """Cells.whole gives an int, None when empty, and a located error otherwise."""
    first, second = records("name,count,size\na,3,\nb,2.5,\n", "f.csv", KNOWN, REQUIRED)
    assert Cells(first, "f.csv").whole("count", low=1) == 3
    assert Cells(first, "f.csv").whole("size", low=0) is None
    with pytest.raises(InputError) as caught:
        Cells(second, "f.csv").whole("count", low=1)
    assert (caught.value.file, caught.value.line, caught.value.column) == ("f.csv", 3, "count")


def test_an_unknown_column_is_refused_at_the_header():
    """A column that is neither known nor marked unread is an error naming it."""
    with pytest.raises(InputError, match="unknown column") as caught:
        list(records("name,colour\na,red\n", "f.csv", KNOWN, REQUIRED))
    assert (caught.value.line, caught.value.column) == (1, "colour")
