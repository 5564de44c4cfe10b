"""The cluster a batch runs on: a LocalCluster started (again, if a worker dies while it
starts) and stopped by run() and connect() themselves, silently."""

from __future__ import annotations

import threading

import dask
import distributed

from tourplan.batch import BatchItem, connect, run

# A worker preload that kills the first worker process to load it (as a crash while the
# cluster starts would): the marker file says whether it already did.
_DIE_ONCE = '''
import os

def dask_setup(worker):
    try:
        os.close(os.open(os.environ["TOURPLAN_TEST_DIE_ONCE"], os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        return
    os._exit(1)
'''


def test_run_starts_its_own_local_cluster(tmp_path, make):
    """Without a client, run() starts (and stops) a LocalCluster of the given size."""
    make.mission(tmp_path / "a", seed=5, n=3)
    item = BatchItem("a", tmp_path / "a" / "targets.csv", tmp_path / "a" / "vehicles.csv",
                     **make.fast)
    result = run([item], workers=1)
    assert result.counts() == {"ok": 1} and result.out is None


def test_a_worker_lost_while_the_cluster_starts_is_retried(tmp_path, make, monkeypatch):
    """A worker process that dies as the local cluster starts makes run() start it again,
    and the batch completes (instead of failing with "Nanny failed to start")."""
    preload = tmp_path / "die_once.py"
    preload.write_text(_DIE_ONCE, encoding="utf-8")
    marker = tmp_path / "died"
    monkeypatch.setenv("TOURPLAN_TEST_DIE_ONCE", str(marker))
    make.mission(tmp_path / "a", seed=6, n=2)
    item = BatchItem("a", tmp_path / "a" / "targets.csv", tmp_path / "a" / "vehicles.csv",
                     **make.fast)
    with dask.config.set({"distributed.worker.preload": [str(preload)]}):
        result = run([item], workers=1)
    assert marker.exists()  # a worker really died
    assert result.counts() == {"ok": 1}


def _block_forever(started: str) -> None:
    """A task that never ends by itself (after saying that it runs)."""
    distributed.Event(started).set()
    threading.Event().wait()


def test_stopping_the_local_cluster_prints_nothing(capfd):
    """Closing a local cluster whose worker is still busy (an interrupted batch) kills the
    worker without distributed's "still alive after 4.0 seconds, killing" on stderr."""
    with connect(workers=1) as client:
        future = client.submit(_block_forever, "tourplan-test-started", pure=False)
        assert distributed.Event("tourplan-test-started", client=client).wait(timeout=120)
        client.cancel([future])
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""
