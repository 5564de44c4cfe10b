"""`run`: a batch's missions through a Dask cluster, every one accounted for.

The client reads each distinct input file (refusing anything but a regular file: a FIFO would
block it) and sends its text to the cluster once, as a task of its own, however many missions
share it (the client's cache is keyed by the text's SHA-256, so equal files at two paths go
once too); it submits the missions in a bounded window (a few per worker thread), so that
neither the client nor the scheduler holds the whole batch at once. A text is released when
the last mission in flight that uses it is done. A worker lost with a text in its memory costs
nothing (the scheduler runs the task that holds it again); one lost while it computed that
task makes the missions waiting for it go again.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import time
import uuid
from collections.abc import Callable, Iterable
from dataclasses import replace
from pathlib import Path

from distributed import CancelledError, Client, Future, KilledWorker, as_completed

from ..errors import InputError
from ..io import read_text
from ..io.folders import atomic_file
from .cluster import check_cluster_options, connect
from .manifest import (
    DEFAULT_REPLAN_ITERATIONS,
    DEFAULT_REPLAN_TIME_LIMIT,
    DEFAULT_TIME_LIMIT,
    BatchItem,
)
from .results import BatchResult, BatchRow, results_csv
from .resume import finished, read_previous, write_outputs
from .tasks import Task, fingerprint, input_reason, run_task

__all__ = ["run"]

log = logging.getLogger("tourplan")

# results.csv is rewritten at most this often while results arrive (and always at the end).
_SAVE_INTERVAL_S = 2.0
# Times a mission is submitted again when a worker died while it computed the mission's
# input texts (not the mission).
_INPUT_RETRIES = 3
# Missions in flight per worker thread (at least _MIN_WINDOW in all).
_WINDOW_PER_THREAD = 2
_MIN_WINDOW = 4


def _text_of(text: str) -> str:
    """The task that holds an input file's text on the cluster."""
    return text


class _Inputs:
    """The batch's input files: each read once for its hash (to decide what is done), then
    again when a mission needs it and the cluster does not hold it (the first time, or after
    it was released), and sent as one task per distinct text."""

    def __init__(self) -> None:
        self.digests: dict[Path, str] = {}  # what each file held when the batch began
        self.futures: dict[str, Future] = {}  # the texts the cluster holds, by hash
        self.users: dict[str, int] = {}  # missions in flight per text
        self.sent: dict[Path, str] = {}  # which text a file gave when last read

    def digest(self, path: Path) -> str:
        if path not in self.digests:
            self.digests[path] = hashlib.sha256(
                read_text(path, regular_only=True).encode("utf-8")).hexdigest()
        return self.digests[path]

    def future(self, client: Client, path: Path) -> tuple[Future, str]:
        """The cluster's copy of the file's text, and that text's hash (read again here: a
        file changed since `digest` is run as it is now)."""
        digest = self.sent.get(path)
        if digest not in self.futures:
            text = read_text(path, regular_only=True)
            digest = self.sent[path] = hashlib.sha256(text.encode("utf-8")).hexdigest()
            if digest not in self.futures:
                self.futures[digest] = client.submit(
                    _text_of, text, key=f"tourplan.input-{digest[:16]}-{uuid.uuid4().hex}",
                    pure=False)
        self.users[digest] = self.users.get(digest, 0) + 1
        return self.futures[digest], digest

    def pair(self, client: Client, targets: Path, vehicles: Path
             ) -> tuple[tuple[Future, str], tuple[Future, str]]:
        """`future` of a mission's two files (neither kept when the second cannot be read)."""
        first = self.future(client, targets)
        try:
            return first, self.future(client, vehicles)
        except InputError:
            self.release(first[1])
            raise

    def release(self, digest: str) -> None:
        self.users[digest] -= 1
        if self.users[digest] == 0:
            del self.users[digest]
            future = self.futures.pop(digest, None)  # None: renewed, and released already
            if future is not None:
                future.release()

    def renew_failed(self) -> None:
        """Forget the texts whose task failed (its worker died while it ran): the next
        mission that needs one sends it again."""
        for digest in [d for d, f in self.futures.items() if f.status == "error"]:
            self.futures.pop(digest)


def run(items: Iterable[BatchItem], client: Client | None = None, *,
        out: str | Path | None = None, scheduler: str | None = None,
        workers: int | None = None, time_limit: float | None = None,
        replan_time_limit: float | None = None, pictures: bool = True, resume: bool = True,
        on_result: Callable[[BatchRow], None] | None = None) -> BatchResult:
    """Plan/simulate every item on the cluster of `client` (or, without one, that of the
    scheduler at `scheduler`, or a LocalCluster of `workers` processes: see `connect`; none
    is started when every item is already done) and return one row per item, in their order.

    With `out`, each mission's files go to `out/<name>/`, and `out/results.csv` and
    `out/summary.png` are written; with `resume`, missions already finished there with the
    same inputs and settings and intact output files are skipped (their rows kept).
    time_limit is the budget of plans that give none (default DEFAULT_TIME_LIMIT),
    replan_time_limit that of each re-plan of simulations that give none (default
    DEFAULT_REPLAN_TIME_LIMIT; DEFAULT_REPLAN_ITERATIONS where a simulation gives no
    replan_iterations). `on_result(row)` is called on the
    client as each row is known, skipped ones included (for a progress bar).
    """
    items = list(items)
    check_cluster_options(scheduler, workers)
    names = [item.name.casefold() for item in items]
    if len(set(names)) != len(names):
        raise InputError("batch item names must be unique (ignoring case)", column="name")
    for column, value in (("time_limit", time_limit), ("replan_time_limit", replan_time_limit)):
        if value is not None and not value > 0:
            raise InputError(f"{column} must be > 0, got {value!r}", column=column)
    out_dir = None if out is None else Path(out)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    previous = read_previous(out_dir) if out_dir is not None and resume else {}
    started = time.perf_counter()
    rows: dict[str, BatchRow] = {}
    inputs = _Inputs()

    def record(row: BatchRow) -> None:
        rows[row.name] = row
        if on_result is not None:
            on_result(row)

    queue: list[tuple[BatchItem, Task]] = []
    for item in items:
        task = _task(item, time_limit=time_limit, replan_time_limit=replan_time_limit,
                     files=out_dir is not None, pictures=pictures)
        try:
            digest = fingerprint(task, inputs.digest(item.targets), inputs.digest(item.vehicles))
        except InputError as error:
            record(BatchRow(item.name, "input_error", error=input_reason(error), kind=item.kind))
            continue
        earlier = previous.get(item.name)
        if out_dir is not None and finished(earlier, digest, out_dir / item.name):
            record(earlier)
            continue
        queue.append((item, task))
    log.info("batch: %d missions, %d to run, %d already done", len(items), len(queue),
             sum(r.ok for r in rows.values()))

    def save(final: bool = False) -> None:
        if out_dir is None:
            return
        ordered = tuple(rows[i.name] for i in items if i.name in rows)
        # Files beside the missions' folders: each replaced alone, the folders left as they are.
        with atomic_file(out_dir / "results.csv") as staged:
            staged.write_text(results_csv(ordered), encoding="utf-8")
        if final and ordered:
            from ..plotting.batch import save_summary  # matplotlib only for the picture

            with atomic_file(out_dir / "summary.png") as staged:
                save_summary(ordered, staged)

    with contextlib.ExitStack() as stack:
        if queue and client is None:
            client = stack.enter_context(connect(scheduler, workers=workers))
        window = max(_MIN_WINDOW, _WINDOW_PER_THREAD * sum(client.nthreads().values())
                     ) if queue else 0
        pending: dict[Future, tuple[BatchItem, Task, tuple[str, str]]] = {}
        waiting = as_completed()
        next_item = 0
        again: list[tuple[BatchItem, Task]] = []  # missions to submit again, first
        resent: dict[str, int] = dict.fromkeys((task.name for _, task in queue), 0)
        last_save = time.perf_counter()

        def submit_more() -> None:
            nonlocal next_item
            while len(pending) < window and (again or next_item < len(queue)):
                if again:
                    item, task = again.pop()
                else:
                    item, task = queue[next_item]
                    next_item += 1
                try:
                    (targets, targets_sha), (vehicles, vehicles_sha) = inputs.pair(
                        client, item.targets, item.vehicles)
                except InputError as error:  # a file went away since it was hashed
                    record(BatchRow(item.name, "input_error", error=input_reason(error),
                                    kind=item.kind))
                    continue
                future = client.submit(run_task, task, targets, vehicles,
                                       key=f"tourplan-{task.name}-{uuid.uuid4().hex}",
                                       pure=False)
                pending[future] = item, task, (targets_sha, vehicles_sha)
                waiting.add(future)

        try:
            submit_more()
            for future in waiting:
                item, task, shas = pending.pop(future)
                if _lost_an_input(future) and resent[task.name] < _INPUT_RETRIES:
                    # Not the mission's fault: it runs again with its texts sent again.
                    resent[task.name] += 1
                    inputs.renew_failed()
                    again.append((item, task))
                    future.release()
                    for sha in shas:
                        inputs.release(sha)
                    submit_more()
                    continue
                row, files = _row_of(future, task, fingerprint(task, *shas))
                future.release()
                if row.ok and out_dir is not None:
                    row = _written(row, out_dir / task.name, files)
                record(row)
                submit_more()  # before the texts are released: the next missions may share them
                for sha in shas:
                    inputs.release(sha)
                if time.perf_counter() - last_save > _SAVE_INTERVAL_S:
                    save()
                    last_save = time.perf_counter()
        finally:
            save(final=not pending and not again and next_item == len(queue))
            if pending:  # interrupted: keep what is done, stop what is left
                with contextlib.suppress(Exception):  # the cluster may be gone already
                    client.cancel(list(pending))
    settings = {"missions": len(items), "ran": len(queue), "time_limit": time_limit,
                "replan_time_limit": replan_time_limit,
                "wall_s": time.perf_counter() - started}
    ordered = tuple(rows[i.name] for i in items if i.name in rows)
    return BatchResult(ordered, out_dir, settings)


def _task(item: BatchItem, *, time_limit: float | None, replan_time_limit: float | None,
          files: bool, pictures: bool) -> Task:
    """An item's task, with the defaults of its kind filled in."""
    plan = item.kind == "plan"
    return Task(
        item.name, item.kind, item.sensor, item.seed,
        time_limit=(item.time_limit or time_limit or DEFAULT_TIME_LIMIT) if plan else None,
        iterations=item.iterations if plan else None, runs=item.runs,
        replan_time_limit=None if plan else (item.replan_time_limit or replan_time_limit
                                             or DEFAULT_REPLAN_TIME_LIMIT),
        replan_iterations=None if plan else (item.replan_iterations
                                             or DEFAULT_REPLAN_ITERATIONS),
        targets_file=str(item.targets), vehicles_file=str(item.vehicles), files=files,
        pictures=pictures, origin=item.origin, crs=item.crs)


def _written(row: BatchRow, folder: Path, files: dict[str, bytes]) -> BatchRow:
    """The row once its files are in `folder`, or status error with the reason when they
    cannot be written there (the other missions go on)."""
    try:
        return replace(row, outputs_sha256=write_outputs(folder, files))
    except (OSError, ValueError) as error:
        reason = getattr(error, "strerror", None) or str(error)
        return replace(row, status="error", error=f"cannot write {folder}: {reason}")


def _lost_an_input(future: Future) -> bool:
    """Whether the mission failed only because a worker died while it computed one of the
    mission's input texts (the mission itself never ran)."""
    if future.status != "error":
        return False
    error = future.exception()
    return isinstance(error, KilledWorker) and error.task != future.key


def _row_of(future: Future, task: Task, digest: str) -> tuple[BatchRow, dict[str, bytes]]:
    """A finished future as a row (and its files); a lost worker or cluster as status lost."""
    try:
        outcome = future.result()
    except KilledWorker as error:
        return BatchRow(task.name, "lost", error=f"worker lost: {error}", kind=task.kind,
                        inputs_sha256=digest), {}
    except CancelledError:
        return BatchRow(task.name, "lost", error="cancelled: the scheduler or its workers "
                        "went away", kind=task.kind, inputs_sha256=digest), {}
    except Exception as error:  # noqa: BLE001 - e.g. tourplan missing on a remote worker
        return BatchRow(task.name, "error", error=f"{type(error).__name__}: {error}",
                        kind=task.kind, inputs_sha256=digest), {}
    row = BatchRow(task.name, outcome["status"], outcome.get("mission_time"),
                   outcome.get("targets"), outcome.get("unsatisfied"), outcome["wall_s"],
                   outcome["error"], task.kind, outcome.get("success_rate"), digest)
    return row, outcome["files"]
