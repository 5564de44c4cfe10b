"""Resuming a batch: finished missions are skipped, changed or damaged ones run again."""

from __future__ import annotations

import pytest

from tourplan.batch import read_manifest, run


def test_rerun_skips_finished_missions(cluster, study, make):
    """The same command again runs only what is not done; a changed input or a deleted
    output makes a mission run again."""
    _, client = cluster
    out = study.parent / "out"
    items = read_manifest(study)
    run(items, client, out=out, pictures=False)
    stamps = {i: (out / f"m{i}" / "plan.json").stat().st_mtime_ns for i in range(3)}
    again = run(items, client, out=out, pictures=False)
    assert [r.skipped for r in again.rows] == [True, True, True, False, False]
    assert again.counts() == {"ok": 3, "input_error": 2}
    assert all((out / f"m{i}" / "plan.json").stat().st_mtime_ns == stamps[i] for i in range(3))
    make.mission(study.parent / "bad", seed=9)  # the bad file is fixed
    make.mission(study.parent / "m1", seed=11)  # m1's targets change
    (out / "m2" / "plan.json").unlink()
    third = run(items, client, out=out, pictures=False)
    assert [r.skipped for r in third.rows] == [True, False, False, False, False]
    assert [r.status for r in third.rows] == ["ok", "ok", "ok", "ok", "input_error"]
    assert (out / "m0" / "plan.json").stat().st_mtime_ns == stamps[0]


def test_interrupted_batch_resumes(cluster, tmp_path, make):
    """A crash of the client after the first result leaves results.csv with that mission;
    the same call again finishes the others and does not redo it."""
    _, client = cluster
    rows = []
    for i in range(4):
        make.mission(tmp_path / f"m{i}", seed=20 + i)
        rows.append(f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,0,30,10")
    items = read_manifest(make.manifest(tmp_path / "manifest.csv", rows))
    out = tmp_path / "out"

    def crash(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(items, client, out=out, pictures=False, on_result=crash)
    first = make.results(out)
    assert len(first) == 1 and first[0]["status"] == "ok"
    result = run(items, client, out=out, pictures=False)
    assert result.counts() == {"ok": 4}
    assert [r.name for r in result.rows if r.skipped] == [first[0]["name"]]


def test_resume_checks_every_output_file(cluster, tmp_path, make):
    """A mission runs again when any of its files is gone or changed (not only plan.json),
    and is skipped while all match their SHA256SUMS."""
    _, client = cluster
    rows = []
    for i in range(3):
        make.mission(tmp_path / f"m{i}", seed=90 + i, n=2)
        rows.append(f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,0,30,10")
    items = read_manifest(make.manifest(tmp_path / "manifest.csv", rows))
    out = tmp_path / "out"
    first = run(items, client, out=out, pictures=False)
    assert first.counts() == {"ok": 3}
    listed = (out / "m0" / "SHA256SUMS").read_text(encoding="utf-8")
    assert {"plan.json", "waypoints.csv", "plan.geojson"} <= {
        line.split("  ")[1] for line in listed.splitlines()}
    with (out / "m0" / "waypoints.csv").open("a", encoding="utf-8") as stream:
        stream.write("v1,99,0,0,0\n")
    (out / "m1" / "plan.geojson").unlink()
    again = run(items, client, out=out, pictures=False)
    assert [r.skipped for r in again.rows] == [False, False, True]
    assert again.counts() == {"ok": 3}
    assert "v1,99" not in (out / "m0" / "waypoints.csv").read_text(encoding="utf-8")
    assert (out / "m1" / "plan.geojson").is_file()
