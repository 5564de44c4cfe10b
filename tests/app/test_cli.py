"""The command line through main(argv), in a temporary folder: exit codes and outputs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tourplan.app.cli import main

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


def test_help_loads_no_numerical_engine():
    """--help and --version import neither numba, scipy, OR-Tools nor CasADi (start-up stays
    quick: the engines load only for the command that needs them)."""
    code = ("import sys, contextlib, io\n"
            "from tourplan.app.cli import build_parser\n"
            "for argv in (['--help'], ['plan', '--help'], ['--version']):\n"
            "    with contextlib.suppress(SystemExit), contextlib.redirect_stdout(io.StringIO()):\n"
            "        build_parser().parse_args(argv)\n"
            "heavy = {'numba', 'scipy', 'ortools', 'casadi', 'matplotlib', 'shapely'}\n"
            "print(sorted(heavy & {m.split('.')[0] for m in sys.modules}))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]"


def test_help_names_units_and_exit_codes(capsys):
    """Every command's help says what its exit codes mean."""
    for command in ("plan", "verify", "simulate", "baseline", "compare", "batch"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        assert "exit codes: 0 success; 2 bad input" in text and "130 interrupted" in text
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    assert "seconds for the whole run" in capsys.readouterr().out


def _numpy_loaded(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as maps:
            return "_multiarray_umath" in maps.read()
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_while_the_libraries_load_is_one_line_and_exit_130(mission_files):
    """SIGINT as soon as the command has begun importing its libraries (numpy mapped: a sign
    the program gives, not a guessed delay): one line on stderr, exit code 130, no output."""
    import signal

    command = [sys.executable, "-m", "tourplan", "plan", str(mission_files / "targets.csv"),
               "--vehicles", str(mission_files / "vehicles.csv"),
               "--out", str(mission_files / "out")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    while process.poll() is None and not _numpy_loaded(process.pid):
        pass
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 130, err
    assert err.strip().splitlines() == ["tourplan: interrupted; nothing was written"]
    assert not (mission_files / "out").exists()


@pytest.mark.parametrize("command", ["plan", "baseline", "simulate"])
def test_an_output_path_that_cannot_be_a_folder_is_refused_before_any_work(
        mission_files, capsys, command):
    """--out naming a file (or nothing) is exit 2 with one line, before planning starts."""
    (mission_files / "taken").write_text("a file\n")
    for out in (str(mission_files / "taken"), ""):
        code = main([command, str(mission_files / "targets.csv"), "--vehicles",
                     str(mission_files / "vehicles.csv"), "--out", out])
        err = capsys.readouterr().err
        assert code == 2 and len(err.strip().splitlines()) == 1 and "--out" in err
    assert (mission_files / "taken").read_text() == "a file\n"


def test_verify_json_says_why_when_only_an_end_point_is_missed(mission_files, capsys):
    """Every target satisfied but the required end missed: exit 4, and the JSON says so."""
    (mission_files / "vehicles.csv").write_text(
        "id,x,y,speed,bandwidth,end_x,end_y\nv,0,0,2,1.5,0,0\n")
    (mission_files / "w.csv").write_text("vehicle,seq,x,y\nv,0,0,0\nv,1,10,2\nv,2,20,-3\n")
    code = main(["verify", str(mission_files / "targets.csv"), str(mission_files / "w.csv"),
                 "--vehicles", str(mission_files / "vehicles.csv"), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 4 and result["ok"] is False
    assert all(t["satisfied"] for t in result["targets"])
    assert len(result["end_errors"]) == 1 and "required end" in result["end_errors"][0]


def test_a_dash_reads_standard_input(mission_files):
    """`-` names standard input (the spec): the targets piped in verify like the file."""
    (mission_files / "w.csv").write_text("vehicle,seq,x,y\nv,0,0,0\nv,1,10,1\nv,2,20,-2\n")
    done = subprocess.run([sys.executable, "-m", "tourplan", "verify", "-",
                           str(mission_files / "w.csv"), "--vehicles",
                           str(mission_files / "vehicles.csv"), "--json"],
                          input=TARGETS, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert [t["id"] for t in json.loads(done.stdout)["targets"]] == ["a", "b"]


def test_standard_input_errors_are_located_and_read_once(mission_files):
    """A broken file on standard input is located as <stdin>; two files cannot both be '-'."""
    done = subprocess.run([sys.executable, "-m", "tourplan", "verify", "-", "-", "--vehicles",
                           str(mission_files / "vehicles.csv")],
                          input=TARGETS, capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "only one file can be read from standard input" in done.stderr
    done = subprocess.run([sys.executable, "-m", "tourplan", "plan", "-", "--vehicles",
                           str(mission_files / "vehicles.csv"), "--out",
                           str(mission_files / "out")],
                          input="id,x,y,k,info\na,1,2,zero,1\n", capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert "<stdin>, line 2, column 'k'" in done.stderr
    assert not (mission_files / "out").exists()


def test_a_path_away_from_its_start_is_blamed_on_its_first_row(mission_files, capsys):
    """A waypoints file whose path does not begin at its vehicle's start names the file, the
    seq-0 row and the coordinate that is off."""
    (mission_files / "w.csv").write_text("vehicle,seq,x,y\nv,1,10,1\nv,0,0,7\n")
    code = main(["verify", str(mission_files / "targets.csv"), str(mission_files / "w.csv"),
                 "--vehicles", str(mission_files / "vehicles.csv")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "w.csv, line 3, column 'y'" in err and "not at the vehicle's start (0, 0)" in err


def test_a_full_disk_at_the_end_is_one_line_and_leaves_nothing(mission_files, capsys,
                                                                monkeypatch):
    """The disk fills up while the files are written (simulated: the system's ENOSPC from
    the plan.json writer): one line naming the problem, nothing left behind."""
    import errno

    from tourplan.io import writers

    def full(plan, folder):
        raise OSError(errno.ENOSPC, "No space left on device", str(folder / "plan.json"))

    monkeypatch.setitem(writers.FORMATS, "json", full)
    out = mission_files / "out"
    code = main(["plan", str(mission_files / "targets.csv"), "--vehicles",
                 str(mission_files / "vehicles.csv"), "--out", str(out), "--iterations", "3",
                 "-q"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "No space left on device" in err and "nothing was written" in err
    assert "internal error" not in err and not out.exists()
    assert sorted(p.name for p in mission_files.iterdir()) == ["targets.csv", "vehicles.csv"]


def test_no_polish_plans_without_the_polish(mission_files):
    """--no-polish reaches the planner: the polish left no record in plan.json (on this
    2-target mission it runs from rung 10, and records what IPOPT did, when not skipped)."""
    out = mission_files / "out"
    assert main(["plan", str(mission_files / "targets.csv"), "--vehicles",
                 str(mission_files / "vehicles.csv"), "--out", str(out), "--iterations", "10",
                 "--no-picture", "-q"]) == 0
    assert json.loads((out / "plan.json").read_text())["solver"]["polish"] is not None
    assert main(["plan", str(mission_files / "targets.csv"), "--vehicles",
                 str(mission_files / "vehicles.csv"), "--out", str(out), "--iterations", "3",
                 "--no-polish", "--no-picture", "-q"]) == 0
    solver = json.loads((out / "plan.json").read_text())["solver"]
    assert solver["polish"] is None and solver["stage"] == "refine-and-repair"
