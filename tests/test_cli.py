"""The command line through main(argv), in a temporary folder: exit codes and outputs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tourplan.cli import main

TARGETS = "id,x,y,k,info\na,10,2,2,0.5\nb,20,-3,3,1\n"
VEHICLES = "id,x,y,speed,bandwidth\nv,0,0,2,1.5\n"


@pytest.fixture
def mission_files(tmp_path):
    (tmp_path / "targets.csv").write_text(TARGETS)
    (tmp_path / "vehicles.csv").write_text(VEHICLES)
    return tmp_path


def test_verify_satisfied_exits_0_with_a_table(mission_files, capsys):
    """A path that passes both targets closely verifies: exit 0 and a per-target table."""
    (mission_files / "w.csv").write_text("vehicle,seq,x,y\nv,0,0,0\nv,1,10,1\nv,2,20,-2\n")
    code = main(["verify", str(mission_files / "targets.csv"), str(mission_files / "w.csv"),
                 "--vehicles", str(mission_files / "vehicles.csv")])
    out = capsys.readouterr().out
    assert code == 0 and "2/2 targets satisfied" in out and "ratio" in out


def test_verify_json_and_exit_4_when_short(mission_files, capsys):
    """A path that stays away exits 4; --json prints one object in the spec's shape."""
    (mission_files / "w.csv").write_text("vehicle,seq,x,y\nv,0,0,0\nv,1,0,-30\n")
    code = main(["verify", str(mission_files / "targets.csv"), str(mission_files / "w.csv"),
                 "--vehicles", str(mission_files / "vehicles.csv"), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 4
    assert result["mission_time"] == pytest.approx(15.0)
    assert [t["id"] for t in result["targets"]] == ["a", "b"]
    assert set(result["targets"][0]) == {"id", "required", "collected", "satisfied"}
    assert not any(t["satisfied"] for t in result["targets"])


def test_bad_input_is_one_line_and_exit_2(mission_files, capsys):
    """A broken file: exit 2, one line on stderr naming file, line and column; no traceback."""
    (mission_files / "targets.csv").write_text("id,x,y,k,info\na,1,2,zero,1\n")
    (mission_files / "w.csv").write_text("vehicle,seq,x,y\nv,0,0,0\n")
    code = main(["verify", str(mission_files / "targets.csv"), str(mission_files / "w.csv"),
                 "--vehicles", str(mission_files / "vehicles.csv")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "targets.csv, line 2, column 'k'" in err


def test_python_dash_m_is_the_same_command(mission_files):
    """`python -m tourplan` runs the same CLI (usage error: exit 2, one line)."""
    done = subprocess.run([sys.executable, "-m", "tourplan", "verify"], capture_output=True,
                          text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
