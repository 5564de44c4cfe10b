"""The Dask cluster a batch runs on: an existing scheduler, or a LocalCluster started (and
stopped) here. This package is the only part of tourplan that imports dask/distributed.

A local cluster is started again when a worker dies while it starts (a nanny then reports
"failed to start"), and stopped without a word: distributed's warnings about workers it
has to kill at shutdown say nothing about the batch's results.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

from distributed import Client, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import InputError, SolverError

__all__ = ["START_ATTEMPTS", "check_cluster_options", "connect"]

log = logging.getLogger("tourplan")

# Local clusters are started this many times at most before the batch gives up.
START_ATTEMPTS = 3


def check_cluster_options(scheduler: str | None, workers: int | None) -> None:
    """A batch runs on an existing scheduler or on `workers` local processes, not both."""
    if scheduler is not None and workers is not None:
        raise InputError("workers (--workers) applies to a local cluster only, not with a "
                         "scheduler (--scheduler): an existing cluster has its own workers")
    if workers is not None and workers < 1:
        raise InputError(f"workers must be >= 1, got {workers}", column="workers")


@contextlib.contextmanager
def _distributed_level(level: int) -> Iterator[None]:
    """The "distributed" logger (scheduler, nannies: this process) at `level` or above for
    a while, restored afterwards."""
    logger = logging.getLogger("distributed")
    saved = logger.level
    logger.setLevel(max(saved, level))
    try:
        yield
    finally:
        logger.setLevel(saved)


class _QuietWorker(WorkerPlugin):
    """Workers of a local cluster log distributed's messages from ERROR up (a task cancelled
    at shutdown is not news); a worker restarted by its nanny gets this again."""

    name = "tourplan-quiet-worker"

    def setup(self, worker: object) -> None:
        logging.getLogger("distributed").setLevel(logging.ERROR)


@contextlib.contextmanager
def connect(scheduler: str | None = None, *, workers: int | None = None) -> Iterator[Client]:
    """A client of the scheduler at `scheduler`, or of a LocalCluster of `workers` processes
    (default: one per core) with one thread each (the planner is single-threaded, and
    processes keep OR-Tools and BLAS from fighting over one interpreter)."""
    check_cluster_options(scheduler, workers)
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as error:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler!r}: "
                             f"{error}") from None
        with client:
            log.info("connected to %s (%d workers)", scheduler,
                     len(client.scheduler_info()["workers"]))
            yield client
        return
    count = workers if workers is not None else (os.cpu_count() or 1)
    # The in-process scheduler logs at INFO; that is shown only when tourplan's own INFO
    # messages are.
    verbose = log.isEnabledFor(logging.INFO)
    with _distributed_level(logging.NOTSET if verbose else logging.WARNING):
        cluster = _start_local_cluster(count)
        try:
            client = Client(cluster)
            if not verbose:
                client.register_plugin(_QuietWorker())
        except BaseException:
            with _distributed_level(logging.CRITICAL):
                cluster.close()
            raise
        log.info("local cluster: %d worker processes at %s (dashboard %s)", count,
                 cluster.scheduler_address, client.dashboard_link)
        try:
            yield client
        finally:
            # The client first, so that no worker is waited on for it; what the nannies say
            # about workers they kill now (still running a cancelled task) is not shown.
            with _distributed_level(logging.CRITICAL):
                client.close()
                cluster.close()


def _start_local_cluster(count: int) -> LocalCluster:
    """A LocalCluster of `count` one-thread worker processes; started again (up to
    START_ATTEMPTS times) when a worker is lost while it starts."""
    for attempt in range(1, START_ATTEMPTS + 1):
        try:
            # ":0": the scheduler's HTTP server (and dashboard, where bokeh is installed) on
            # a free port, so that a second batch on the machine neither clashes nor warns.
            return LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                                dashboard_address=":0")
        except RuntimeError as error:  # "Nanny failed to start", "Cluster failed to start"
            log.warning("starting the local cluster failed (%s); attempt %d of %d", error,
                        attempt, START_ATTEMPTS)
            last = error
    raise SolverError(f"the local Dask cluster did not start in {START_ATTEMPTS} attempts "
                      f"({last})") from last
