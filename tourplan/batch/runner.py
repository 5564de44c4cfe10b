"""Many missions at once on a Dask cluster: studies, parameter sweeps, Monte Carlo campaigns.

A manifest (CSV: `name,targets,vehicles` and optional `sensor,seed,time_limit,kind,iterations,
runs`) lists the missions; each becomes one Dask task that plans (`kind=plan`) or simulates
(`kind=simulate`) it. Without a client, a `distributed.LocalCluster` is started on this
machine's cores; with one (or a scheduler address in the CLI), an existing cluster is used.

What travels: the client reads each mission's two CSV files and ships their text with the task;
the worker parses, plans and writes the output files into a private temporary folder, and sends
them back as bytes; the client writes them under `DIR/<name>/`. Workers therefore need tourplan
installed (the same version), but no access to the client's files and no shared file system.
Errors still name the client's paths, because those are the names the texts carry.

Every mission is accounted for: a bad input, an infeasible mission, a crash inside the planner
or a lost worker (a task that killed more workers than the scheduler's `allowed-failures`)
becomes a row with its reason, and the other missions still finish. `DIR/results.csv` is
rewritten atomically as results come in, so a batch interrupted or crashed can be re-run with
the same command: a mission whose row says ok, whose inputs and settings are unchanged (the
`inputs_sha256` column) and whose main output file exists is skipped.

This is the only tourplan module that imports dask/distributed.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import logging
import math
import os
import re
import tempfile
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from distributed import CancelledError, Client, KilledWorker, LocalCluster, as_completed

from .errors import InfeasibleError, InputError
from .mission import Mission, Sensor
from .outputs import atomic_directory
from .readers import _Cells, _rows, parse_targets, parse_vehicles, read_text

__all__ = [
    "KINDS",
    "STATUSES",
    "RESULT_COLUMNS",
    "MANIFEST_COLUMNS",
    "DEFAULT_TIME_LIMIT",
    "BatchItem",
    "BatchRow",
    "BatchResult",
    "parse_manifest",
    "read_manifest",
    "connect",
    "run",
    "results_csv",
    "plot_summary",
]

log = logging.getLogger("tourplan")

KINDS = ("plan", "simulate")
# ok: done; input_error: a file is missing or malformed; infeasible: the planner could not
# satisfy every target; error: anything else raised while planning; lost: the task's worker
# died (more often than the scheduler's allowed-failures) or the cluster went away.
STATUSES = ("ok", "input_error", "infeasible", "error", "lost")
RESULT_COLUMNS = ("name", "status", "mission_time", "targets", "unsatisfied", "wall_s", "error",
                  "kind", "success_rate", "inputs_sha256")
MANIFEST_COLUMNS = ("name", "targets", "vehicles", "sensor", "seed", "time_limit", "kind",
                    "iterations", "runs")
MANIFEST_REQUIRED = ("name", "targets", "vehicles")
# Seconds of search per mission where neither the manifest nor the caller says: the plan
# command's default for a plan, the simulate command's (per re-plan) for a simulation.
DEFAULT_TIME_LIMIT = {"plan": 10.0, "simulate": 2.0}
# Search budget of each (re-)plan of a simulation when the manifest gives none (as simulate's).
_SIMULATE_ITERATIONS = 200
# The file whose presence marks a finished mission, per kind.
_MAIN_OUTPUT = {"plan": "plan.json", "simulate": "simulation.json"}
# A name becomes a folder under DIR: plain, portable, and not one of the batch's own files.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")
_RESERVED = {"results.csv", "summary.png"}
# results.csv is rewritten at most this often while results arrive (and always at the end).
_SAVE_INTERVAL_S = 2.0


@dataclass(frozen=True)
class BatchItem:
    """One mission of a batch. time_limit/iterations None: the run's (or the kind's) default."""

    name: str
    targets: Path
    vehicles: Path
    sensor: str = Sensor.LOW_SNR.value
    seed: int = 0
    time_limit: float | None = None
    kind: str = "plan"
    iterations: int | None = None
    runs: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name) or \
                self.name.lower() in _RESERVED:
            raise InputError(f"name {self.name!r} must be 1-128 letters, digits, '_', '-' or "
                             "'.', start with a letter or digit, and not be results.csv or "
                             "summary.png (it becomes a folder)", column="name")
        object.__setattr__(self, "targets", Path(self.targets))
        object.__setattr__(self, "vehicles", Path(self.vehicles))
        if self.kind not in KINDS:
            raise InputError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}",
                             column="kind")
        try:
            object.__setattr__(self, "sensor", Sensor(self.sensor).value)
        except ValueError:
            raise InputError(f"sensor must be one of {', '.join(s.value for s in Sensor)}, "
                             f"got {self.sensor!r}", column="sensor") from None
        if self.time_limit is not None and not self.time_limit > 0:
            raise InputError(f"time_limit must be > 0, got {self.time_limit!r}",
                             column="time_limit")
        if self.iterations is not None and self.iterations < 1:
            raise InputError(f"iterations must be >= 1, got {self.iterations!r}",
                             column="iterations")
        if self.runs < 1:
            raise InputError(f"runs must be >= 1, got {self.runs!r}", column="runs")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0, got {self.seed!r}", column="seed")


@dataclass(frozen=True)
class BatchRow:
    """One line of results.csv. For a simulation, mission_time is the mean t_f over its runs
    and unsatisfied counts the first run's targets short of their requirement (as in its
    simulation.json). `skipped` (not written) marks a row kept from an earlier run."""

    name: str
    status: str
    mission_time: float | None = None
    targets: int | None = None
    unsatisfied: int | None = None
    wall_s: float | None = None
    error: str = ""
    kind: str = "plan"
    success_rate: float | None = None
    inputs_sha256: str = ""
    skipped: bool = False

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def cells(self) -> list[str]:
        """The row as results.csv cells (numbers in full, None as empty)."""
        def number(value: float | int | None) -> str:
            if value is None:
                return ""
            return str(value) if isinstance(value, int) else repr(float(value))

        return [self.name, self.status, number(self.mission_time), number(self.targets),
                number(self.unsatisfied), number(self.wall_s), self.error, self.kind,
                number(self.success_rate), self.inputs_sha256]


@dataclass(frozen=True)
class BatchResult:
    """The table a batch returns: one row per mission in manifest order (missions cut short
    by an interruption have none)."""

    rows: tuple[BatchRow, ...]
    out: Path | None = None
    settings: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(row.ok for row in self.rows)

    @property
    def skipped(self) -> int:
        return sum(row.skipped for row in self.rows)

    def counts(self) -> dict[str, int]:
        """Missions per status (only statuses that occur)."""
        counts: dict[str, int] = {}
        for row in self.rows:
            counts[row.status] = counts.get(row.status, 0) + 1
        return counts

    def row(self, name: str) -> BatchRow:
        return next(r for r in self.rows if r.name == name)

    def to_csv(self) -> str:
        return results_csv(self.rows)


def results_csv(rows: Iterable[BatchRow]) -> str:
    """The text of results.csv."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(RESULT_COLUMNS)
    for row in rows:
        writer.writerow(row.cells())
    return buffer.getvalue()


def _whole(cells: _Cells, name: str, low: int) -> int | None:
    value = cells.number(name, optional=True, check=lambda v: v >= low and v == int(v),
                         rule=f"a whole number >= {low}")
    return None if value is None else int(value)


def parse_manifest(text: str, base: str | Path, file: str = "<manifest>") -> list[BatchItem]:
    """Batch items from a manifest's text; relative paths are taken from `base` (the
    manifest's folder) and made absolute. Names must be unique (ignoring case, as file
    systems may)."""
    base = Path(base).absolute()
    items: list[BatchItem] = []
    seen: dict[str, int] = {}
    for row in _rows(text, file, MANIFEST_COLUMNS, MANIFEST_REQUIRED):
        cells = _Cells(row, file)
        values = row.cells
        for column in MANIFEST_REQUIRED:
            if not values.get(column):
                raise cells.error("empty value (required)", column)
        time_limit = cells.number("time_limit", optional=True, check=lambda v: v > 0,
                                  rule="> 0")
        try:
            item = BatchItem(
                values["name"],
                base / Path(values["targets"]).expanduser(),
                base / Path(values["vehicles"]).expanduser(),
                sensor=values.get("sensor") or Sensor.LOW_SNR.value,
                seed=_whole(cells, "seed", 0) or 0,
                time_limit=time_limit,
                kind=values.get("kind") or "plan",
                iterations=_whole(cells, "iterations", 1),
                runs=_whole(cells, "runs", 1) or 1,
            )
        except InputError as error:
            raise error.located(file=file, line=row.line) from None
        key = item.name.casefold()
        if key in seen:
            raise cells.error(f"name {item.name!r} is used twice (first on line {seen[key]})",
                              "name")
        seen[key] = row.line
        items.append(item)
    if not items:
        raise InputError("the header has no data rows below it", file=file)
    return items


def read_manifest(path: str | Path) -> list[BatchItem]:
    """Batch items from a manifest file; its paths are relative to the manifest's folder."""
    path = Path(path)
    return parse_manifest(read_text(path), path.absolute().parent, str(path))


class _QuietDistributed:
    """Raise the "distributed" logger to WARNING for a while (restored afterwards)."""

    def __enter__(self) -> None:
        self.logger = logging.getLogger("distributed")
        self.level = self.logger.level
        self.logger.setLevel(max(self.level, logging.WARNING))

    def __exit__(self, *exc: object) -> None:
        self.logger.setLevel(self.level)


@contextlib.contextmanager
def connect(scheduler: str | None = None, *, workers: int | None = None) -> Iterator[Client]:
    """A client of the scheduler at `scheduler`, or of a LocalCluster of `workers` processes
    (default: one per core) with one thread each (the planner is single-threaded, and
    processes keep OR-Tools and BLAS from fighting over one interpreter)."""
    if scheduler is not None:
        if workers is not None:
            raise InputError("workers (--workers) applies to a local cluster only, not "
                             "with a scheduler (--scheduler): an existing cluster has its "
                             "own workers")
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
    if count < 1:
        raise InputError(f"workers must be >= 1, got {count}", column="workers")
    # ":0": the scheduler's HTTP server (and dashboard, where bokeh is installed) on a free
    # port, so that a second batch on the machine neither clashes nor warns. The in-process
    # scheduler logs at INFO; that is shown only when tourplan's own INFO messages are.
    quiet = _QuietDistributed() if not log.isEnabledFor(logging.INFO) else contextlib.nullcontext()
    with quiet, LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        log.info("local cluster: %d worker processes at %s (dashboard %s)", count,
                 cluster.scheduler_address, client.dashboard_link)
        yield client


@dataclass(frozen=True)
class _Task:
    """What travels to a worker: the item's settings and its two files' text."""

    name: str
    kind: str
    sensor: str
    seed: int
    time_limit: float
    iterations: int | None
    runs: int
    targets_file: str
    targets_text: str
    vehicles_file: str
    vehicles_text: str
    files: bool  # send the output files back
    pictures: bool


def _fingerprint(task: _Task) -> str:
    """Hash of everything that decides a mission's result (inputs and settings)."""
    content = json.dumps([task.kind, task.sensor, task.seed, task.time_limit, task.iterations,
                          task.runs, task.targets_text, task.vehicles_text])
    return hashlib.sha256(content.encode("utf-8")).hexdigest()[:16]


def _run_task(task: _Task) -> dict:
    """On a worker: plan or simulate one mission; every failure becomes a status and reason
    (the batch goes on), and the output files come back as bytes."""
    started = time.perf_counter()
    outcome: dict = {"status": "ok", "error": "", "files": {}}
    try:
        mission = Mission(tuple(parse_targets(task.targets_text, task.targets_file)),
                          tuple(parse_vehicles(task.vehicles_text, task.vehicles_file)),
                          Sensor(task.sensor), name=task.name)
        outcome["targets"] = len(mission.targets)
        with tempfile.TemporaryDirectory(prefix="tourplan-batch-") as scratch:
            folder = Path(scratch) / "out"
            if task.kind == "plan":
                _plan_into(mission, task, folder, outcome)
            else:
                _simulate_into(mission, task, folder, outcome)
            if task.files:
                outcome["files"] = {p.name: p.read_bytes() for p in sorted(folder.iterdir())
                                    if p.is_file()}
    except InputError as error:
        outcome.update(status="input_error", error=str(error))
    except InfeasibleError as error:
        outcome.update(status="infeasible", error=str(error))
    except Exception as error:  # noqa: BLE001 - a bug in one mission must not stop the batch
        log.exception("mission %s failed", task.name)
        outcome.update(status="error", error=f"{type(error).__name__}: {error}")
    outcome["wall_s"] = time.perf_counter() - started
    return outcome


def _plan_into(mission: Mission, task: _Task, folder: Path, outcome: dict) -> None:
    from .outputs import write_plan
    from .planner import plan

    result = plan(mission, time_limit=task.time_limit, iterations=task.iterations,
                  seed=task.seed)
    outcome["mission_time"] = float(result.mission_time)
    outcome["unsatisfied"] = int((~result.verification.satisfied).sum())
    if task.files:
        write_plan(result, folder, picture=task.pictures)


def _simulate_into(mission: Mission, task: _Task, folder: Path, outcome: dict) -> None:
    from .simulate import simulate, write_simulation

    iterations = task.iterations if task.iterations is not None else _SIMULATE_ITERATIONS
    result = simulate(mission, runs=task.runs, seed=task.seed, time_limit=task.time_limit,
                      iterations=iterations)
    times = result.mission_times
    outcome["mission_time"] = float(times.mean())
    outcome["unsatisfied"] = int((~result.runs[0].verification.satisfied).sum())
    outcome["success_rate"] = float(result.success_rate)
    if task.files:
        write_simulation(result, folder, pictures=task.pictures)


def _read_previous(out: Path) -> dict[str, BatchRow]:
    """Rows of an earlier run's results.csv (an unreadable one is ignored: all re-run)."""
    path = out / "results.csv"
    if not path.is_file():
        return {}

    def number(text: str, kind: type) -> float | int | None:
        return kind(float(text)) if text else None

    try:
        with path.open(encoding="utf-8", newline="") as stream:
            rows = {}
            for record in csv.DictReader(stream):
                rows[record["name"]] = BatchRow(
                    record["name"], record["status"], number(record["mission_time"], float),
                    number(record["targets"], int), number(record["unsatisfied"], int),
                    number(record["wall_s"], float), record["error"], record["kind"],
                    number(record["success_rate"], float), record["inputs_sha256"],
                    skipped=True)
            return rows
    except (KeyError, ValueError, TypeError, csv.Error) as error:
        log.warning("%s is not a results file of ours (%s); every mission runs again", path,
                    error)
        return {}


def _prepare(item: BatchItem, *, time_limit: float | None, files: bool, pictures: bool,
             texts: dict[Path, str]) -> _Task:
    """The task of an item: its texts read here on the client (each file once)."""
    for path in (item.targets, item.vehicles):
        if path not in texts:
            texts[path] = read_text(path)
    limit = item.time_limit or time_limit or DEFAULT_TIME_LIMIT[item.kind]
    return _Task(item.name, item.kind, item.sensor, item.seed, limit, item.iterations,
                 item.runs, str(item.targets), texts[item.targets], str(item.vehicles),
                 texts[item.vehicles], files, pictures)


def _write_outputs(out: Path, name: str, files: dict[str, bytes]) -> None:
    with atomic_directory(out / name) as staging:
        for file_name, data in files.items():
            if Path(file_name).name != file_name or file_name.startswith("."):
                raise ValueError(f"unexpected output file name {file_name!r}")
            (staging / file_name).write_bytes(data)


def run(items: Iterable[BatchItem], client: Client | None = None, *,
        out: str | Path | None = None, scheduler: str | None = None,
        workers: int | None = None, time_limit: float | None = None, pictures: bool = True,
        resume: bool = True,
        on_result: Callable[[BatchRow], None] | None = None) -> BatchResult:
    """Plan/simulate every item on the cluster of `client` (or, without one, that of the
    scheduler at `scheduler`, or a LocalCluster of `workers` processes: see `connect`; none
    is started when every item is already done) and return one row per item, in their order.

    With `out`, each mission's files go to `out/<name>/`, and `out/results.csv` and
    `out/summary.png` are written; with `resume`, missions already finished there with the
    same inputs and settings are skipped (their rows kept). time_limit is the search time of
    items that give none (default: DEFAULT_TIME_LIMIT of their kind). `on_result(row)` is
    called on the client as each row is known, skipped ones included (for a progress bar).
    """
    items = list(items)
    if scheduler is not None and workers is not None:
        raise InputError("workers (--workers) applies to a local cluster only, not with a "
                         "scheduler (--scheduler): an existing cluster has its own workers")
    names = [item.name.casefold() for item in items]
    if len(set(names)) != len(names):
        raise InputError("batch item names must be unique (ignoring case)", column="name")
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"time_limit must be > 0, got {time_limit!r}", column="time_limit")
    out_dir = None if out is None else Path(out)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    previous = _read_previous(out_dir) if out_dir is not None and resume else {}
    started = time.perf_counter()
    rows: dict[str, BatchRow] = {}
    tasks: dict[str, _Task] = {}
    texts: dict[Path, str] = {}
    digests: dict[str, str] = {}

    def record(row: BatchRow) -> None:
        rows[row.name] = row
        if on_result is not None:
            on_result(row)

    for item in items:
        try:
            task = _prepare(item, time_limit=time_limit, files=out_dir is not None,
                            pictures=pictures, texts=texts)
        except InputError as error:
            record(BatchRow(item.name, "input_error", error=str(error), kind=item.kind))
            continue
        digest = _fingerprint(task)
        earlier = previous.get(item.name)
        if (earlier is not None and earlier.ok and earlier.inputs_sha256 == digest
                and (out_dir / item.name / _MAIN_OUTPUT[item.kind]).is_file()):
            record(earlier)
            continue
        tasks[item.name] = task
        digests[item.name] = digest
    log.info("batch: %d missions, %d to run, %d already done", len(items), len(tasks),
             sum(r.ok for r in rows.values()))

    def save(final: bool = False) -> None:
        if out_dir is None:
            return
        ordered = tuple(rows[i.name] for i in items if i.name in rows)
        with atomic_directory(out_dir) as staging:
            (staging / "results.csv").write_text(results_csv(ordered), encoding="utf-8")
            if final and ordered:
                plot_summary(ordered, staging / "summary.png")

    with contextlib.ExitStack() as stack:
        if tasks and client is None:
            client = stack.enter_context(connect(scheduler, workers=workers))
        pending = {}
        last_save = time.perf_counter()
        try:
            for name, task in tasks.items():
                key = f"tourplan-{name}-{uuid.uuid4().hex}"
                pending[client.submit(_run_task, task, key=key, pure=False)] = name
            for future in as_completed(list(pending)) if pending else ():
                name = pending.pop(future)
                task = tasks[name]
                row, files = _row_of(future, task, digests[name])
                future.release()
                if row.ok and out_dir is not None:
                    _write_outputs(out_dir, name, files)
                record(row)
                if time.perf_counter() - last_save > _SAVE_INTERVAL_S:
                    save()
                    last_save = time.perf_counter()
        finally:
            save(final=not pending)
            if pending:  # interrupted: keep what is done, stop what is left
                with contextlib.suppress(Exception):  # the cluster may be gone already
                    client.cancel(list(pending))
    settings = {"missions": len(items), "ran": len(tasks), "time_limit": time_limit,
                "wall_s": time.perf_counter() - started}
    ordered = tuple(rows[i.name] for i in items if i.name in rows)
    return BatchResult(ordered, out_dir, settings)


def _row_of(future: object, task: _Task, digest: str) -> tuple[BatchRow, dict[str, bytes]]:
    """A finished future as a row (and its files); a lost worker or cluster as status lost."""
    try:
        outcome = future.result()  # type: ignore[attr-defined]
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


def plot_summary(rows: Iterable[BatchRow], path: str | Path) -> None:
    """summary.png: mission time of every finished mission (one bar each, or a histogram
    beyond 40) and the count of missions per status, so a study's outliers and failures are
    seen at a glance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(rows)
    done = [r for r in rows if r.ok and r.mission_time is not None
            and math.isfinite(r.mission_time)]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5),
                                      gridspec_kw={"width_ratios": [3, 1]})
    if not done:
        left.text(0.5, 0.5, "no mission finished", ha="center", va="center",
                  transform=left.transAxes)
    elif len(done) <= 40:
        colours = ["tab:blue" if r.kind == "plan" else "tab:orange" for r in done]
        left.barh(range(len(done)), [r.mission_time for r in done], color=colours)
        left.set_yticks(range(len(done)), [r.name for r in done], fontsize=8)
        left.invert_yaxis()
        left.set_xlabel("mission time t_f [s] (simulations: mean over runs)")
        kinds = sorted({r.kind for r in done})
        left.legend(handles=[plt.Rectangle((0, 0), 1, 1,
                                           color="tab:blue" if k == "plan" else "tab:orange")
                             for k in kinds], labels=kinds, loc="lower right")
    else:
        left.hist([r.mission_time for r in done], bins=min(50, max(10, len(done) // 10)),
                  color="tab:blue")
        left.set_xlabel("mission time t_f [s]")
        left.set_ylabel("missions")
    left.set_title(f"{len(done)} of {len(rows)} missions finished")
    counts = [sum(r.status == s for r in rows) for s in STATUSES]
    bars = right.bar(STATUSES, counts, color=["tab:green", "tab:red", "tab:purple", "tab:gray",
                                              "black"])
    right.bar_label(bars)
    right.set_ylabel("missions")
    right.yaxis.get_major_locator().set_params(integer=True)
    right.tick_params(axis="x", labelrotation=45)
    right.set_title("status")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
