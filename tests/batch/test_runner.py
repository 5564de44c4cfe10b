"""Batch planning on a real Dask LocalCluster (2 worker processes): every mission accounted
for, outputs that verify, a worker killed mid-run, simulations, the CLI."""

from __future__ import annotations

import json
import os
import signal
import threading

import distributed
import pytest

from tourplan.app.cli import main
from tourplan.batch import RESULT_COLUMNS, read_manifest, run
from tourplan.io import read_mission, read_waypoints
from tourplan.planner import plan
from tourplan.verification import verify

from .conftest import WORKERS_BACK_S


def test_every_mission_is_accounted_for_and_plans_verify(cluster, study, make):
    """Good missions are planned on the workers and their files verify independently (and
    match an in-process plan with the same seed and budget); a malformed file and a missing
    one are rows with reasons naming the file; summary.png is written."""
    _, client = cluster
    out = study.parent / "out"
    result = run(read_manifest(study), client, out=out, pictures=False)
    assert [r.name for r in result.rows] == ["m0", "m1", "m2", "bad", "gone"]
    assert result.counts() == {"ok": 3, "input_error": 2}
    rows = {r["name"]: r for r in make.results(out)}
    assert list(make.results(out)[0]) == list(RESULT_COLUMNS)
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
        local = plan(mission, seed=i, **make.fast)
        assert float(row["mission_time"]) == local.mission_time
        assert json.loads((out / f"m{i}" / "plan.json").read_text())["solver"]["seed"] == i
    assert not (out / "bad").exists() and not (out / "gone").exists()
    assert (out / "summary.png").stat().st_size > 1000


def _kill_a_busy_worker(client) -> str:
    """SIGKILL the process of a worker that is running a task (as the OOM killer would)."""
    busy = [address for address, keys in client.processing().items() if keys]
    return _kill(client, busy[0])


def _kill(client, address: str) -> str:
    """SIGKILL the process of the worker at `address`."""
    pid = client.run(os.getpid, workers=[address])[address]
    os.kill(pid, signal.SIGKILL)
    return address


def test_killed_worker_batch_still_completes(cluster, tmp_path, make):
    """A worker killed mid-run: the scheduler re-runs its tasks elsewhere, and the batch
    completes with every mission planned."""
    local, client = cluster
    client.wait_for_workers(2, timeout=WORKERS_BACK_S)
    before = set(client.run(os.getpid).values())
    killed = []

    def kill_once(row):
        if not killed:
            killed.append(_kill_a_busy_worker(client))

    result = run(make.slow_items(tmp_path, 4), client, out=tmp_path / "out", pictures=False,
                 on_result=kill_once)
    assert killed
    assert result.counts() == {"ok": 4}
    assert len(make.results(tmp_path / "out")) == 4
    assert all((tmp_path / "out" / f"s{i}" / "plan.json").is_file() for i in range(4))
    client.wait_for_workers(2, timeout=WORKERS_BACK_S)
    assert set(client.run(os.getpid).values()) != before  # a worker really died


def _executing(dask_worker) -> list[str]:
    """The keys a worker is running now (run on the worker by `Client.run`)."""
    return [str(task.key) for task in dask_worker.state.executing]


def test_lost_missions_are_recorded(cluster, tmp_path, make):
    """With no retries allowed (allowed-failures 0), the missions of a killed worker are
    rows with status lost and the reason, with no files; all others still finish. (Which
    missions are lost is the scheduler's to say: under load its view of a worker's tasks
    and the worker's own differed, so the test does not name them.)"""
    local, client = cluster
    client.wait_for_workers(2, timeout=WORKERS_BACK_S)
    saved = local.scheduler.allowed_failures
    local.scheduler.allowed_failures = 0
    killed: list[str] = []

    def kill_once(row):
        # A worker that is running a mission (not merely one of its input texts: a mission
        # whose input was lost is sent again, whatever allowed-failures says).
        # Asked only until the kill: asking a worker that is dying fails the call.
        if killed:
            return
        running = sorted(address for address, keys in client.run(_executing).items()
                         if any(key.startswith("tourplan-") for key in keys))
        if running:
            killed.append(_kill(client, running[0]))

    try:
        result = run(make.slow_items(tmp_path, 4), client, out=tmp_path / "out", pictures=False,
                     on_result=kill_once)
    finally:
        local.scheduler.allowed_failures = saved
    assert killed, "no worker was running a mission when a result came back"
    lost = [r for r in result.rows if r.status == "lost"]
    assert len(result.rows) == 4 and lost
    assert {r.status for r in result.rows} == {"ok", "lost"}
    assert all("worker lost" in r.error for r in lost)
    assert not any((tmp_path / "out" / r.name).exists() for r in lost)
    client.wait_for_workers(2, timeout=WORKERS_BACK_S)


def test_simulate_missions(cluster, tmp_path, make):
    """kind=simulate runs the closed-loop Monte Carlo on a worker: simulation.json comes
    back, and the row's mission time and success rate are those of its runs."""
    pytest.importorskip("tourplan.simulate")
    _, client = cluster
    make.mission(tmp_path / "s", seed=3, n=2)
    manifest = make.manifest(tmp_path / "manifest.csv",
                         ["sim,s/targets.csv,s/vehicles.csv,1,30,10,simulate,2"],
                         header="name,targets,vehicles,seed,replan_time_limit,replan_iterations,"
                                "kind,runs")
    result = run(read_manifest(manifest), client, out=tmp_path / "out", pictures=False)
    row = result.row("sim")
    assert row.status == "ok", row.error
    summary = json.loads((tmp_path / "out" / "sim" / "simulation.json").read_text())
    assert summary["runs"] == 2
    assert row.success_rate == summary["success_rate"]
    assert row.mission_time == pytest.approx(summary["mission_time"]["mean"], rel=1e-12)


def test_cli_batch_on_an_existing_scheduler(cluster, study, make):
    """tourplan batch --scheduler ADDRESS: exit 4 when some mission failed, 0 once all are
    done; --workers with --scheduler and a bad manifest are input errors (exit 2)."""
    local, _ = cluster
    out = study.parent / "cli-out"
    argv = ["batch", str(study), "--out", str(out), "--scheduler", local.scheduler_address,
            "--no-picture", "-q"]
    assert main(argv) == 4
    assert [r["status"] for r in make.results(out)] == ["ok"] * 3 + ["input_error"] * 2
    make.manifest(study, [f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,{i},30,10" for i in range(3)])
    assert main(argv) == 0
    assert main(argv + ["--workers", "2"]) == 2
    study.write_text("name,targets\n", encoding="utf-8")
    assert main(argv) == 2


def _three_missions(folder, make, *, seed: int) -> list:
    """Missions m0, m1, m2 (two targets each) on a fixed budget."""
    rows = []
    for i in range(3):
        make.mission(folder / f"m{i}", seed=seed + i, n=2)
        rows.append(f"m{i},m{i}/targets.csv,m{i}/vehicles.csv,0,30,10")
    return read_manifest(make.manifest(folder / "manifest.csv", rows))


def test_an_unwritable_mission_folder_is_a_row_not_an_abort(cluster, tmp_path, make):
    """A file where a mission's folder should be: that mission says error with the reason,
    the others are written, and results.csv has every row."""
    _, client = cluster
    out = tmp_path / "out"
    out.mkdir()
    (out / "m1").write_text("in the way\n", encoding="utf-8")
    result = run(_three_missions(tmp_path, make, seed=60), client, out=out, pictures=False)
    assert [r.status for r in result.rows] == ["ok", "error", "ok"]
    assert "cannot write" in result.row("m1").error and "m1" in result.row("m1").error
    assert [r["status"] for r in make.results(out)] == ["ok", "error", "ok"]
    assert (out / "m0" / "plan.json").is_file() and (out / "m2" / "plan.json").is_file()
    assert (out / "m1").read_text(encoding="utf-8") == "in the way\n"


def test_a_full_disk_for_one_mission_is_a_row_not_an_abort(cluster, tmp_path, make,
                                                           monkeypatch):
    """The disk fills while one mission's files are written (simulated: the system's ENOSPC
    for that folder): that row says error with the reason, the others are written, and
    results.csv has every row."""
    import errno

    from tourplan.batch import runner

    real = runner.write_outputs

    def full_for_m1(folder, files):
        if folder.name == "m1":
            raise OSError(errno.ENOSPC, "No space left on device", str(folder))
        return real(folder, files)

    monkeypatch.setattr(runner, "write_outputs", full_for_m1)
    _, client = cluster
    out = tmp_path / "out"
    result = run(_three_missions(tmp_path, make, seed=80), client, out=out, pictures=False)
    assert [r.status for r in result.rows] == ["ok", "error", "ok"]
    assert "No space left on device" in result.row("m1").error
    assert [r["status"] for r in make.results(out)] == ["ok", "error", "ok"]
    assert (out / "m0" / "plan.json").is_file() and not (out / "m1").exists()


def test_a_fifo_in_the_manifest_is_refused_not_read(cluster, tmp_path, make):
    """A FIFO named as a mission file is that mission's input_error (not a regular file),
    and the batch does not wait for someone to write into it."""
    _, client = cluster
    make.mission(tmp_path / "m0", seed=70, n=2)
    os.mkfifo(tmp_path / "pipe.csv")
    manifest = make.manifest(tmp_path / "manifest.csv", [
        "m0,m0/targets.csv,m0/vehicles.csv,0,30,10",
        "p,pipe.csv,m0/vehicles.csv,0,30,10"])
    outcome: list = []
    batch = threading.Thread(target=lambda: outcome.append(
        run(read_manifest(manifest), client, out=tmp_path / "out", pictures=False)))
    batch.start()
    batch.join(timeout=120)
    if batch.is_alive():  # today's failure: the client blocks in open(); let it go
        with open(tmp_path / "pipe.csv", "w", encoding="utf-8"):
            pass
        batch.join()
    assert outcome, "the batch blocked on the FIFO"
    assert [r.status for r in outcome[0].rows] == ["ok", "input_error"]
    assert "pipe.csv" in outcome[0].row("p").error
    assert "not a regular file" in outcome[0].row("p").error


def test_input_errors_do_not_copy_file_content_into_results(cluster, tmp_path, make):
    """Whatever file a manifest names, results.csv says where and what is wrong with it, but
    carries none of its text: not a first line that is no header, not a bad cell."""
    _, client = cluster
    make.mission(tmp_path / "m0", seed=71, n=2)
    (tmp_path / "secret.txt").write_text("db_password=hunter2,token\nsomething,else\n",
                                         encoding="utf-8")
    (tmp_path / "cell.csv").write_text("id,x,y,k,info\nt0,1,2,hunter2,1\n", encoding="utf-8")
    manifest = make.manifest(tmp_path / "manifest.csv", [
        "s,secret.txt,m0/vehicles.csv,0,30,10",
        "c,cell.csv,m0/vehicles.csv,0,30,10"])
    out = tmp_path / "out"
    result = run(read_manifest(manifest), client, out=out, pictures=False)
    assert [r.status for r in result.rows] == ["input_error", "input_error"]
    text = (out / "results.csv").read_text(encoding="utf-8")
    assert "hunter2" not in text and "db_password" not in text
    assert "secret.txt, line 1" in result.row("s").error
    assert "cell.csv, line 2, column 'k'" in result.row("c").error


class _Watch(distributed.diagnostics.plugin.SchedulerPlugin):
    """Counts, on the scheduler, the missions in flight at once and each input text's
    arrivals in memory."""

    def __init__(self) -> None:
        self.live: set[str] = set()
        self.most = 0
        self.inputs: dict[str, int] = {}

    def transition(self, key, start, finish, *args, **kwargs) -> None:
        key = str(key)
        if key.startswith("tourplan-"):
            if finish in ("waiting", "queued", "processing", "no-worker"):
                self.live.add(key)
                self.most = max(self.most, len(self.live))
            else:
                self.live.discard(key)
        elif key.startswith("tourplan.input-") and finish == "memory":
            self.inputs[key] = self.inputs.get(key, 0) + 1


def test_shared_inputs_travel_once_and_missions_go_in_windows(cluster, tmp_path, make):
    """Ten missions over two targets files and one vehicles file: three texts reach the
    cluster, once each, and at most a window of missions (4 on 2 worker threads) is in
    flight at any time."""
    local, client = cluster
    for i in range(2):
        make.mission(tmp_path / f"m{i}", seed=80 + i, n=2)
    rows = [f"r{j},m{j % 2}/targets.csv,m0/vehicles.csv,{j},30,5" for j in range(10)]
    watch = _Watch()
    local.scheduler.add_plugin(watch, name="tourplan-test-watch")
    try:
        result = run(read_manifest(make.manifest(tmp_path / "manifest.csv", rows)), client,
                     out=tmp_path / "out", pictures=False)
    finally:
        local.scheduler.remove_plugin(name="tourplan-test-watch")
    assert result.counts() == {"ok": 10}
    assert sorted(watch.inputs.values()) == [1, 1, 1]
    assert 1 <= watch.most <= 4


def test_a_mission_placed_by_its_row_gets_its_geographic_outputs(cluster, tmp_path, make):
    """A manifest row's origin places its metric files on the Earth: that mission's plan
    carries the frame and its autopilot files; the row without one stays local; and a
    changed origin is a new result on resume (the fingerprint holds it)."""
    _, client = cluster
    make.mission(tmp_path / "m", seed=90, n=2)
    manifest = make.manifest(tmp_path / "manifest.csv",
                             ["geo,m/targets.csv,m/vehicles.csv,0,30,10,51.4,3.05",
                              "local,m/targets.csv,m/vehicles.csv,0,30,10,,"],
                             header="name,targets,vehicles,seed,time_limit,iterations,"
                                    "origin_lat,origin_lon")
    out = tmp_path / "out"
    result = run(read_manifest(manifest), client, out=out, pictures=False)
    assert result.counts() == {"ok": 2}
    geo = json.loads((out / "geo" / "plan.json").read_text())
    assert geo["frame"] is not None and abs(geo["frame"]["lat"] - 51.4) < 1e-9
    assert sorted(p.name for p in (out / "geo").glob("*.plan")) == ["v1.plan", "v2.plan"]
    assert json.loads((out / "local" / "plan.json").read_text())["frame"] is None
    assert not list((out / "local").glob("*.plan"))
    moved = manifest.read_text().replace("51.4,3.05", "51.5,3.05")
    manifest.write_text(moved)
    again = run(read_manifest(manifest), client, out=out, pictures=False)
    assert json.loads((out / "geo" / "plan.json").read_text())["frame"]["lat"] > 51.45
    assert again.row("local").mission_time == result.row("local").mission_time
