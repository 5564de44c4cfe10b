"""What runs on a worker: one mission planned or simulated from its files' text, every
failure turned into a status and a reason, the output files sent back as bytes."""

from __future__ import annotations

import hashlib
import json
import logging
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import InfeasibleError, InputError
from ..io import parse_mission
from ..io.readers import TARGET_COLUMNS, VEHICLE_COLUMNS
from ..mission import Mission

__all__ = ["Task", "fingerprint", "input_reason", "run_task"]

log = logging.getLogger("tourplan")

# Text quoted in a problem ('abc' is not a number): a cell of the file, never written out.
_QUOTED = re.compile(r"'(?:[^'\\]|\\.)*'|\"(?:[^\"\\]|\\.)*\"")
_COLUMNS = frozenset(TARGET_COLUMNS + VEHICLE_COLUMNS)


@dataclass(frozen=True)
class Task:
    """A mission's settings as they travel to a worker (its files' text travels apart, sent
    once however many missions share a file). A plan's budget is time_limit/iterations, a
    simulation's that of each (re-)plan (the others are None)."""

    name: str
    kind: str
    sensor: str
    seed: int
    time_limit: float | None
    iterations: int | None
    runs: int
    replan_time_limit: float | None
    replan_iterations: int | None
    targets_file: str
    vehicles_file: str
    files: bool  # send the output files back
    pictures: bool
    origin: tuple[float, float] | None = None  # where metric files lie on the Earth
    crs: str | None = None


def fingerprint(task: Task, targets_sha256: str, vehicles_sha256: str) -> str:
    """Hash of everything that decides a mission's result: its settings and its inputs'
    contents (by their SHA-256)."""
    placed = [] if task.origin is None and task.crs is None else [task.origin, task.crs]
    content = json.dumps([task.kind, task.sensor, task.seed, task.time_limit, task.iterations,
                          task.runs, task.replan_time_limit, task.replan_iterations,
                          targets_sha256, vehicles_sha256, *placed])
    return hashlib.sha256(content.encode("utf-8")).hexdigest()[:16]


def input_reason(error: InputError) -> str:
    """An input error as results.csv may carry it: file, line, column and the problem, but
    none of the file's own text (a manifest may name any file; its first line must not end up
    in the table). Quoted text becomes '...', and a column is named only if it is one of the
    mission files' columns."""
    where = [error.file] if error.file else []
    if error.line is not None:
        where.append(f"line {error.line}")
    if error.column:
        where.append(f"column {error.column!r}" if error.column in _COLUMNS
                     else "a column that is not a mission column")
    problem = _QUOTED.sub("'...'", error.problem)
    return (", ".join(where) + ": " if where else "") + problem


def run_task(task: Task, targets_text: str, vehicles_text: str) -> dict:
    """On a worker: plan or simulate one mission; every failure becomes a status and reason
    (the batch goes on), and the output files come back as bytes."""
    started = time.perf_counter()
    outcome: dict = {"status": "ok", "error": "", "files": {}}
    try:
        mission = parse_mission(targets_text, vehicles_text, targets_file=task.targets_file,
                                vehicles_file=task.vehicles_file, sensor=task.sensor,
                                name=task.name, origin=task.origin, crs=task.crs)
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
        outcome.update(status="input_error", error=input_reason(error))
    except InfeasibleError as error:
        outcome.update(status="infeasible", error=str(error))
    except Exception as error:  # noqa: BLE001 - a bug in one mission must not stop the batch
        log.exception("mission %s failed", task.name)
        outcome.update(status="error", error=f"{type(error).__name__}: {error}")
    outcome["wall_s"] = time.perf_counter() - started
    return outcome


def _plan_into(mission: Mission, task: Task, folder: Path, outcome: dict) -> None:
    from ..io import write_plan
    from ..planner import plan

    result = plan(mission, time_limit=task.time_limit, iterations=task.iterations,
                  seed=task.seed)
    outcome["mission_time"] = float(result.mission_time)
    outcome["unsatisfied"] = int((~result.verification.satisfied).sum())
    if task.files:
        write_plan(result, folder, picture=task.pictures)


def _simulate_into(mission: Mission, task: Task, folder: Path, outcome: dict) -> None:
    from ..io import write_simulation
    from ..simulate import simulate

    result = simulate(mission, runs=task.runs, seed=task.seed,
                      replan_time_limit=task.replan_time_limit,
                      replan_iterations=task.replan_iterations)
    outcome["mission_time"] = float(result.mission_times.mean())
    outcome["unsatisfied"] = int((~result.runs[0].verification.satisfied).sum())
    outcome["success_rate"] = float(result.success_rate)
    if task.files:
        write_simulation(result, folder, pictures=task.pictures)
