"""The batch's answer: one row per mission (results.csv), and the table of them."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["STATUSES", "RESULT_COLUMNS", "BatchRow", "BatchResult", "results_csv"]

# ok: done; input_error: a file is missing or malformed; infeasible: the planner could not
# satisfy every target; error: anything else raised while planning or writing the mission's
# files; lost: the task's worker died (more often than the scheduler's allowed-failures) or
# the cluster went away.
STATUSES = ("ok", "input_error", "infeasible", "error", "lost")
RESULT_COLUMNS = ("name", "status", "mission_time", "targets", "unsatisfied", "wall_s", "error",
                  "kind", "success_rate", "inputs_sha256", "outputs_sha256")


@dataclass(frozen=True)
class BatchRow:
    """One line of results.csv. For a simulation, mission_time is the mean t_f over its runs
    and unsatisfied counts the first run's targets short of their requirement (as in its
    simulation.json). inputs_sha256 fingerprints the inputs and settings, outputs_sha256 the
    mission folder's SHA256SUMS. `skipped` (not written) marks a row kept from an earlier
    run."""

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
    outputs_sha256: str = ""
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
                number(self.success_rate), self.inputs_sha256, self.outputs_sha256]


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
