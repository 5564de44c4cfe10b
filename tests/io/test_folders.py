"""Output folders replaced as a whole: no mix of two runs, no leftovers, the user's files kept."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from tourplan.errors import InputError
from tourplan.io.folders import MANIFEST, atomic_directory


def _write(out: Path, files: dict[str, str]) -> None:
    with atomic_directory(out) as staging:
        for name, text in files.items():
            (staging / name).write_text(text)


def test_a_new_output_replaces_the_old_folder_whole(tmp_path):
    """Files of the old output that the new one lacks (plan.png after --no-picture) go."""
    out = tmp_path / "plan"
    _write(out, {"plan.json": "old", "plan.png": "old picture"})
    _write(out, {"plan.json": "new"})
    assert sorted(p.name for p in out.iterdir()) == ["plan.json"]
    assert (out / "plan.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan"]


def test_a_failure_leaves_the_old_folder_and_nothing_else(tmp_path):
    """An error inside the block: the old folder as it was, no staging folder left."""
    out = tmp_path / "plan"
    _write(out, {"plan.json": "old"})
    with pytest.raises(RuntimeError), atomic_directory(out) as staging:
        (staging / "plan.json").write_text("half")
        raise RuntimeError("failed half-way")
    assert (out / "plan.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan"]


def test_concurrent_writers_never_mix(tmp_path):
    """Eight writers into one folder: it ends holding exactly one writer's files."""
    out = tmp_path / "plan"
    start = threading.Barrier(8)

    def writer(number: int) -> None:
        start.wait()
        _write(out, {f"part{i}.txt": str(number) for i in range(5)})

    threads = [threading.Thread(target=writer, args=(n,)) for n in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    contents = {p.read_text() for p in out.iterdir()}
    assert len(contents) == 1 and len(list(out.iterdir())) == 5


def test_a_killed_writer_leaves_the_old_folder_and_its_leftovers_are_cleaned(tmp_path):
    """SIGKILL while staging: the old folder is untouched; the next run removes the staging
    folder the dead process left (it signals when it has staged, no guessed delay)."""
    out = tmp_path / "plan"
    _write(out, {"plan.json": "old"})
    code = ("import sys\nfrom tourplan.io.folders import atomic_directory\n"
            f"with atomic_directory({str(out)!r}) as staging:\n"
            "    (staging / 'plan.json').write_text('half')\n"
            "    print('staged', flush=True)\n"
            "    sys.stdin.read()\n")
    process = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "staged"
    process.kill()
    process.wait()
    assert (out / "plan.json").read_text() == "old"
    assert len(list(tmp_path.iterdir())) == 2  # the folder and the dead run's staging
    _write(out, {"plan.json": "new"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan"]


def test_the_working_directory_is_replaced_in_place_and_the_users_files_stay(
        tmp_path, monkeypatch):
    """--out .: staged inside, the earlier output's files give way, the user's own stay."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "targets.csv").write_text("mine")
    _write(Path("."), {"plan.json": "old", "plan.png": "old picture"})
    _write(Path("."), {"plan.json": "new"})
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [MANIFEST, "plan.json", "targets.csv"]
    assert (tmp_path / "targets.csv").read_text() == "mine"
    assert (tmp_path / "plan.json").read_text() == "new"


@pytest.mark.parametrize("name", ["", "  "])
def test_an_empty_name_is_refused(name):
    """--out "" would write into the working directory: refused as input."""
    with pytest.raises(InputError, match="empty"), atomic_directory(name):
        pass


def test_an_existing_file_is_refused(tmp_path):
    """A file where the folder should be is input error, and the file stays."""
    (tmp_path / "plan").write_text("a file")
    with pytest.raises(InputError, match="not a folder"), atomic_directory(tmp_path / "plan"):
        pass
    assert (tmp_path / "plan").read_text() == "a file"
    assert os.listdir(tmp_path) == ["plan"]


def test_a_file_beside_other_folders_is_replaced_alone(tmp_path):
    """atomic_file replaces one file (a batch's results.csv) and leaves its neighbours."""
    from tourplan.io.folders import atomic_file

    _write(tmp_path / "m0", {"plan.json": "mission"})
    for text in ("first", "second"):
        with atomic_file(tmp_path / "results.csv") as staged:
            staged.write_text(text)
    assert (tmp_path / "results.csv").read_text() == "second"
    assert (tmp_path / "m0" / "plan.json").read_text() == "mission"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m0", "results.csv"]
