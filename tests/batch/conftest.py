"""Shared by the batch tests: one real local cluster (2 worker processes) for the session,
and helpers that write small missions and manifests and read results.csv."""

from __future__ import annotations

import csv
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")

from tourplan.batch import BatchItem, read_manifest  # noqa: E402

# A killed worker's nanny starts a new one, which imports tourplan (numba, OR-Tools, CasADi)
# again: on a loaded 2-core machine that took over 60 s. Only a guard: the waits end when
# both workers are back.
WORKERS_BACK_S = 600


@pytest.fixture(scope="session")
def cluster():
    """A real local cluster: 2 worker processes with one thread each, restarted by nannies.

    The cluster hard-closes a nanny whose worker has not re-registered within
    `distributed.deploy.lost-worker-timeout` (15 s by default) of its loss, and does not start
    it again: under load a restarted worker once came back after that, its nanny was closed,
    and the next wait for two workers failed. Here the timeout is the tests' own wait."""
    with dask.config.set({"distributed.deploy.lost-worker-timeout": f"{WORKERS_BACK_S}s"}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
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


def _write_manifest(path: Path, rows: list[str],
                    header: str = "name,targets,vehicles,seed,time_limit,iterations") -> Path:
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _read_results(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open(encoding="utf-8", newline="") as stream:
        return list(csv.DictReader(stream))


def _slow_items(folder: Path, count: int) -> list[BatchItem]:
    """A quick mission first (a small iteration budget), then missions searched by a 6 s
    clock: when the first result comes back, the others are still being planned, however
    busy the machine, so a kill then lands mid-task (the signal is that first result, not a
    guessed time)."""
    rows = []
    for i in range(count):
        _mission_files(folder / f"s{i}", seed=40 + i, n=6)
        rows.append(f"s{i},s{i}/targets.csv,s{i}/vehicles.csv,0,"
                    + ("30,3" if i == 0 else "6.0,"))
    return read_manifest(_write_manifest(folder / "manifest.csv", rows))


@pytest.fixture(scope="session")
def make() -> SimpleNamespace:
    """The helpers, and FAST: a fixed search budget whose generous clock never binds, so
    results repeat exactly even on a loaded machine."""
    return SimpleNamespace(mission=_mission_files, manifest=_write_manifest,
                           results=_read_results, slow_items=_slow_items,
                           fast={"time_limit": 30.0, "iterations": 10})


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
    return _write_manifest(tmp_path / "manifest.csv", rows)
