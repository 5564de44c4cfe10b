"""The batch manifest: one row a mission (`name,targets,vehicles` and optional `sensor,seed,
time_limit,kind,iterations,runs`), read with the same CSV core and located errors as the
mission files."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..io import Cells, read_text, records
from ..mission import Sensor

__all__ = ["KINDS", "MANIFEST_COLUMNS", "DEFAULT_TIME_LIMIT", "BatchItem", "parse_manifest",
           "read_manifest"]

KINDS = ("plan", "simulate")
MANIFEST_COLUMNS = ("name", "targets", "vehicles", "sensor", "seed", "time_limit", "kind",
                    "iterations", "runs")
MANIFEST_REQUIRED = ("name", "targets", "vehicles")
# Search budget of a mission where neither the manifest nor the caller gives one: the plan
# command's (seconds of the whole plan) for a plan; for a simulation, that of each of its
# (re-)plans, as the simulate command's replan budget.
DEFAULT_TIME_LIMIT = {"plan": 10.0, "simulate": 2.0}
# A name becomes a folder under DIR: plain, portable, and not one of the batch's own files.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")
_RESERVED = {"results.csv", "summary.png"}


@dataclass(frozen=True)
class BatchItem:
    """One mission of a batch. time_limit/iterations None: the run's (or the kind's) default;
    for kind=simulate they are the budget of each (re-)plan."""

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


def parse_manifest(text: str, base: str | Path, file: str = "<manifest>") -> list[BatchItem]:
    """Batch items from a manifest's text; relative paths are taken from `base` (the
    manifest's folder) and made absolute. Names must be unique (ignoring case, as file
    systems may)."""
    base = Path(base).absolute()
    items: list[BatchItem] = []
    seen: dict[str, int] = {}
    for row in records(text, file, MANIFEST_COLUMNS, MANIFEST_REQUIRED):
        cells = Cells(row, file)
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
                seed=cells.whole("seed", low=0) or 0,
                time_limit=time_limit,
                kind=values.get("kind") or "plan",
                iterations=cells.whole("iterations", low=1),
                runs=cells.whole("runs", low=1) or 1,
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
