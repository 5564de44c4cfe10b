"""What runs on a worker: every failure a status and a reason, never a crash; input errors
located without the file's own text."""

from __future__ import annotations

import pytest

from tourplan.batch.tasks import Task, input_reason, run_task
from tourplan.errors import InputError
from tourplan.io import parse_targets


def test_unexpected_failure_is_a_row_not_a_crash(tmp_path, make):
    """An exception nobody planned for (here an unknown sensor slipping past validation)
    comes back as status error with its type and message, on the worker's side."""
    targets, vehicles = make.mission(tmp_path / "x", seed=1, n=2)
    task = Task("x", "plan", "radar", 0, 30.0, 10, 1, None, None, str(targets), str(vehicles),
                files=False, pictures=False)
    outcome = run_task(task, targets.read_text(), vehicles.read_text())
    assert outcome["status"] == "error" and outcome["error"].startswith("ValueError")
    assert outcome["files"] == {} and outcome["wall_s"] >= 0


@pytest.mark.parametrize("text, line, column", [
    ("root:SECRET:0:0,x\n1,2\n", 1, None),  # a first line that is no header
    ("id,x,y,k,info\nt0,1,2,SECRET,1\n", 2, "k"),  # a cell that is no number
    ("id,x,y,k,info\nSECRET,1,2,3,1\nSECRET,4,5,6,1\n", 3, "id"),  # a duplicate id
])
def test_input_reason_keeps_the_place_and_drops_the_text(text, line, column):
    """The reason names file, line and (a mission file's) column, and no text of the file."""
    with pytest.raises(InputError) as caught:
        parse_targets(text, "t.csv")
    reason = input_reason(caught.value)
    assert "SECRET" not in reason
    assert reason.startswith(f"t.csv, line {line}")
    assert (f"column {column!r}" in reason) if column else ("column '" not in reason)
