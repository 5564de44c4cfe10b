"""Batch planning on a real Dask LocalCluster (2 worker processes): every mission accounted
for, outputs that verify, resume after a crash, a worker killed mid-run, the CLI."""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from tourplan.batch import (  # noqa: E402
    RESULT_COLUMNS,
    BatchItem,
    parse_manifest,
    read_manifest,
    run,
)
from tourplan.cli import main  # noqa: E402
from tourplan.errors import InputError  # noqa: E402
from tourplan.planner import plan  # noqa: E402
from tourplan.readers import read_mission, read_waypoints  # noqa: E402
from tourplan.verify import verify  # noqa: E402

# A fixed search budget; the generous clock never binds, so results repeat exactly even on a
# loaded machine (the routing's improvement phase also stops at the clock).
FAST = {"time_limit": 30.0, "iterations": 10}


@pytest.fixture(scope="module")
def cluster():
    """A real local cluster: 2 worker processes with one thread each, restarted by nannies."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as local, \
            distributed.Client(local) as client:
        yield local, client


def _mission_files(folder: Path, seed: int, n: int = 4) -> tuple[Path, Path]:
    """A small random mission (n targets, two vehicles) as targets.csv and vehicles.csv."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    rows = ["id,x,y,k,info"] + [f"t{i},{x:.3f},{y:.3f},{k:.3f},{info:.3f}" for i, (x, y, k, info)
                                in enumerate(zip(rng.uniform(0, 150, n), rng.uniform(0, 150, n),
                                                 rng.uniform(3, 8, n), rng.uniform(0.5, 2, n),
                                                 strict=True))]
    (folder / "targets.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    (folder / "vehicles.csv").write_text("id,x,y,speed,bandwidth\nv1,0,0,2,1\nv2,0,20,1.5,1\n",
                                         encoding="utf-8")
    return folder / "targets.csv", folder / "vehicles.csv"


def _manifest(path: Path, rows: list[str],
              header: str = "name,targets,vehicles,seed,time_limit,iterations") -> Path:
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _results(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(encoding="utf-8", newline="") as stream:
        return list(csv.DictReader(stream))


@pytest.fixture
def study(tmp_path: Path) -> Path:
    """Three good missions, one with a malformed targets file, one with a missing file."""
    for i in range(3):
        _mission_files(tmp_path / f"m{i}", seed=i)
    _mission_files(tmp_path / "bad", seed=9)
    (tmp_path / "bad" / "targets.csv").write_text("id,x,y,k,info\nt0,1,2,-3,1\n",
                                                  encoding="utf-8")
    rows = [f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,{i},30,10" for i in range(3)]
    rows += ["bad,bad/targets.csv,bad/vehicles.csv,0,30,10",
             "gone,nowhere/targets.csv,m0/vehicles.csv,0,30,10"]
    return _manifest(tmp_path / "manifest.csv", rows)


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


def test_every_mission_is_accounted_for_and_plans_verify(cluster, study):
    """Good missions are planned on the workers and their files verify independently (and
    match an in-process plan with the same seed and budget); a malformed file and a missing
    one are rows with reasons naming the file; summary.png is written."""
    _, client = cluster
    out = study.parent / "out"
    result = run(read_manifest(study), client, out=out, pictures=False)
    assert [r.name for r in result.rows] == ["m0", "m1", "m2", "bad", "gone"]
    assert result.counts() == {"ok": 3, "input_error": 2}
    rows = {r["name"]: r for r in _results(out)}
    assert list(_results(out)[0]) == list(RESULT_COLUMNS)
    assert "bad/targets.csv" in rows["bad"]["error"] and "'k'" in rows["bad"]["error"]
    assert "does not exist" in rows["gone"]["error"] and "nowhere" in rows["gone"]["error"]
    for i in range(3):
        folder = study.parent / f"m{i}"
        mission = read_mission(folder / "targets.csv", folder / "vehicles.csv")
        check = verify(mission, read_waypoints(out / f"m{i}" / "waypoints.csv", mission))
        assert check.ok
        row = rows[f"m{i}"]
        assert float(row["mission_time"]) == pytest.approx(check.mission_time, rel=1e-12)
        assert (int(row["targets"]), int(row["unsatisfied"])) == (4, 0)
        local = plan(mission, seed=i, **FAST)
        assert float(row["mission_time"]) == local.mission_time
        assert json.loads((out / f"m{i}" / "plan.json").read_text())["solver"]["seed"] == i
    assert not (out / "bad").exists() and not (out / "gone").exists()
    assert (out / "summary.png").stat().st_size > 1000


def test_rerun_skips_finished_missions(cluster, study):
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
    _mission_files(study.parent / "bad", seed=9)  # the bad file is fixed
    _mission_files(study.parent / "m1", seed=11)  # m1's targets change
    (out / "m2" / "plan.json").unlink()
    third = run(items, client, out=out, pictures=False)
    assert [r.skipped for r in third.rows] == [True, False, False, False, False]
    assert [r.status for r in third.rows] == ["ok", "ok", "ok", "ok", "input_error"]
    assert (out / "m0" / "plan.json").stat().st_mtime_ns == stamps[0]


def test_interrupted_batch_resumes(cluster, tmp_path):
    """A crash of the client after the first result leaves results.csv with that mission;
    the same call again finishes the others and does not redo it."""
    _, client = cluster
    rows = []
    for i in range(4):
        _mission_files(tmp_path / f"m{i}", seed=20 + i)
        rows.append(f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,0,30,10")
    items = read_manifest(_manifest(tmp_path / "manifest.csv", rows))
    out = tmp_path / "out"

    def crash(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(items, client, out=out, pictures=False, on_result=crash)
    first = _results(out)
    assert len(first) == 1 and first[0]["status"] == "ok"
    result = run(items, client, out=out, pictures=False)
    assert result.counts() == {"ok": 4}
    assert [r.name for r in result.rows if r.skipped] == [first[0]["name"]]


def _kill_a_busy_worker(client) -> str:
    """SIGKILL the process of a worker that is running a task (as the OOM killer would)."""
    busy = [address for address, keys in client.processing().items() if keys]
    address = busy[0]
    pid = client.run(os.getpid, workers=[address])[address]
    os.kill(pid, signal.SIGKILL)
    return address


def _slow_items(folder: Path, count: int) -> list[BatchItem]:
    """Missions searched by the clock (about a second each), so a kill lands mid-task."""
    rows = []
    for i in range(count):
        _mission_files(folder / f"s{i}", seed=40 + i, n=6)
        rows.append(f"s{i},s{i}/targets.csv,s{i}/vehicles.csv,0,1.0,")
    return read_manifest(_manifest(folder / "manifest.csv", rows))


def test_killed_worker_batch_still_completes(cluster, tmp_path):
    """A worker killed mid-run: the scheduler re-runs its tasks elsewhere, and the batch
    completes with every mission planned."""
    local, client = cluster
    client.wait_for_workers(2, timeout=60)
    before = set(client.run(os.getpid).values())
    killed = []

    def kill_once(row):
        if not killed:
            killed.append(_kill_a_busy_worker(client))

    result = run(_slow_items(tmp_path, 4), client, out=tmp_path / "out", pictures=False,
                 on_result=kill_once)
    assert killed
    assert result.counts() == {"ok": 4}
    assert len(_results(tmp_path / "out")) == 4
    assert all((tmp_path / "out" / f"s{i}" / "plan.json").is_file() for i in range(4))
    client.wait_for_workers(2, timeout=60)
    assert set(client.run(os.getpid).values()) != before  # a worker really died


def test_lost_missions_are_recorded(cluster, tmp_path):
    """With no retries allowed (allowed-failures 0), the missions of a killed worker are
    rows with status lost and the reason; all others still finish."""
    local, client = cluster
    client.wait_for_workers(2, timeout=60)
    saved = local.scheduler.allowed_failures
    local.scheduler.allowed_failures = 0
    busy: list[set[str]] = []

    def kill_once(row):
        if not busy:
            address = [a for a, keys in client.processing().items() if keys][0]
            busy.append(set(client.processing()[address]))
            pid = client.run(os.getpid, workers=[address])[address]
            os.kill(pid, signal.SIGKILL)

    try:
        result = run(_slow_items(tmp_path, 4), client, out=tmp_path / "out", pictures=False,
                     on_result=kill_once)
    finally:
        local.scheduler.allowed_failures = saved
    lost = [r for r in result.rows if r.status == "lost"]
    assert len(result.rows) == 4 and lost
    assert {r.status for r in result.rows} == {"ok", "lost"}
    assert all("worker lost" in r.error for r in lost)
    assert {r.name for r in lost} <= {key.split("-")[1] for key in busy[0]}
    assert not any((tmp_path / "out" / r.name).exists() for r in lost)
    client.wait_for_workers(2, timeout=60)


def test_simulate_missions(cluster, tmp_path):
    """kind=simulate runs the closed-loop Monte Carlo on a worker: simulation.json comes
    back, and the row's mission time and success rate are those of its runs."""
    pytest.importorskip("tourplan.simulate")
    _, client = cluster
    _mission_files(tmp_path / "s", seed=3, n=2)
    manifest = _manifest(tmp_path / "manifest.csv",
                         ["sim,s/targets.csv,s/vehicles.csv,1,30,10,simulate,2"],
                         header="name,targets,vehicles,seed,time_limit,iterations,kind,runs")
    result = run(read_manifest(manifest), client, out=tmp_path / "out", pictures=False)
    row = result.row("sim")
    assert row.status == "ok", row.error
    summary = json.loads((tmp_path / "out" / "sim" / "simulation.json").read_text())
    assert summary["runs"] == 2
    assert row.success_rate == summary["success_rate"]
    assert row.mission_time == pytest.approx(summary["mission_time"]["mean"], rel=1e-12)


def test_cli_batch_on_an_existing_scheduler(cluster, study):
    """tourplan batch --scheduler ADDRESS: exit 4 when some mission failed, 0 once all are
    done; --workers with --scheduler and a bad manifest are input errors (exit 2)."""
    local, _ = cluster
    out = study.parent / "cli-out"
    argv = ["batch", str(study), "--out", str(out), "--scheduler", local.scheduler_address,
            "--no-picture", "-q"]
    assert main(argv) == 4
    assert [r["status"] for r in _results(out)] == ["ok"] * 3 + ["input_error"] * 2
    _manifest(study, [f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,{i},30,10" for i in range(3)])
    assert main(argv) == 0
    assert main(argv + ["--workers", "2"]) == 2
    study.write_text("name,targets\n", encoding="utf-8")
    assert main(argv) == 2


def test_run_starts_its_own_local_cluster(tmp_path):
    """Without a client, run() starts (and stops) a LocalCluster of the given size."""
    _mission_files(tmp_path / "a", seed=5, n=3)
    item = BatchItem("a", tmp_path / "a" / "targets.csv", tmp_path / "a" / "vehicles.csv",
                     **FAST)
    result = run([item], workers=1)
    assert result.counts() == {"ok": 1} and result.out is None


def test_unexpected_failure_is_a_row_not_a_crash(tmp_path):
    """An exception nobody planned for (here an unknown sensor slipping past validation)
    comes back as status error with its type and message, on the worker's side."""
    from tourplan.batch import _run_task, _Task

    targets, vehicles = _mission_files(tmp_path / "x", seed=1, n=2)
    task = _Task("x", "plan", "radar", 0, 30.0, 10, 1, str(targets), targets.read_text(),
                 str(vehicles), vehicles.read_text(), files=False, pictures=False)
    outcome = _run_task(task)
    assert outcome["status"] == "error" and outcome["error"].startswith("ValueError")
    assert outcome["files"] == {} and outcome["wall_s"] >= 0
