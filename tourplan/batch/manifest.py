"""The batch manifest: one row a mission (`name,targets,vehicles` and optional `sensor,seed,
time_limit,kind,iterations,runs,replan_time_limit,replan_iterations`), read with the same CSV
core and located errors as the mission files.

time_limit and iterations are a plan's whole budget, as for `tourplan plan`; a simulation has
none, only the budget of each of its (re-)plans, replan_time_limit and replan_iterations."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..io import Cells, read_text, records
from ..mission import Sensor

__all__ = ["KINDS", "MANIFEST_COLUMNS", "DEFAULT_TIME_LIMIT", "DEFAULT_REPLAN_TIME_LIMIT",
           "DEFAULT_REPLAN_ITERATIONS", "BatchItem", "parse_manifest", "read_manifest"]

KINDS = ("plan", "simulate")
MANIFEST_COLUMNS = ("name", "targets", "vehicles", "sensor", "seed", "time_limit", "kind",
                    "iterations", "runs", "replan_time_limit", "replan_iterations",
                    "origin_lat", "origin_lon", "crs")
MANIFEST_REQUIRED = ("name", "targets", "vehicles")
# Budgets where neither the manifest nor the caller gives one: the plan command's for a plan
# (seconds of the whole plan), the simulate command's for each (re-)plan of a simulation.
DEFAULT_TIME_LIMIT = 10.0
DEFAULT_REPLAN_TIME_LIMIT = 2.0
DEFAULT_REPLAN_ITERATIONS = 200
# A name becomes a folder under DIR: plain, portable, and not one of the batch's own files.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")
_RESERVED = {"results.csv", "summary.png"}


@dataclass(frozen=True)
class BatchItem:
    """One mission of a batch. A plan's budget is time_limit/iterations, a simulation's that
    of each (re-)plan, replan_time_limit/replan_iterations; None: the run's (or the
    default). `origin` (lat, lon) or `crs` place metric files on the Earth, as the plan
    command's --origin and --crs do."""

    name: str
    targets: Path
    vehicles: Path
    sensor: str = Sensor.LOW_SNR.value
    seed: int = 0
    time_limit: float | None = None
    kind: str = "plan"
    iterations: int | None = None
    runs: int = 1
    replan_time_limit: float | None = None
    replan_iterations: int | None = None
    origin: tuple[float, float] | None = None
    crs: str | None = None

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
        for column in ("time_limit", "replan_time_limit"):
            value = getattr(self, column)
            if value is not None and not value > 0:
                raise InputError(f"{column} must be > 0, got {value!r}", column=column)
        for column in ("iterations", "replan_iterations"):
            value = getattr(self, column)
            if value is not None and value < 1:
                raise InputError(f"{column} must be >= 1, got {value!r}", column=column)
        if self.kind == "simulate":
            for column in ("time_limit", "iterations"):
                if getattr(self, column) is not None:
                    raise InputError(f"a simulation has no {column} of its own: give the "
                                     f"budget of each re-plan, replan_{column}", column=column)
        else:
            for column in ("replan_time_limit", "replan_iterations"):
                if getattr(self, column) is not None:
                    raise InputError(f"{column} is for kind=simulate; a plan's budget is "
                                     f"{column.removeprefix('replan_')}", column=column)
        if self.origin is not None:
            lat, lon = self.origin
            if not (abs(lat) <= 90 and abs(lon) <= 180):
                raise InputError(f"origin must lie within +-90 degrees of latitude and +-180 "
                                 f"of longitude, got {lat!r}, {lon!r}", column="origin_lat")
            if self.crs is not None:
                raise InputError("give origin_lat, origin_lon or crs, not both", column="crs")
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
        seconds = {column: cells.number(column, optional=True, check=lambda v: v > 0,
                                        rule="> 0")
                   for column in ("time_limit", "replan_time_limit")}
        degrees = [cells.number(column, optional=True) for column in ("origin_lat", "origin_lon")]
        if (degrees[0] is None) != (degrees[1] is None):
            raise cells.error("origin_lat and origin_lon go together (give both or neither)",
                              "origin_lat" if degrees[0] is None else "origin_lon")
        try:
            item = BatchItem(
                values["name"],
                base / Path(values["targets"]).expanduser(),
                base / Path(values["vehicles"]).expanduser(),
                sensor=values.get("sensor") or Sensor.LOW_SNR.value,
                seed=cells.whole("seed", low=0) or 0,
                kind=values.get("kind") or "plan",
                iterations=cells.whole("iterations", low=1),
                runs=cells.whole("runs", low=1) or 1,
                replan_iterations=cells.whole("replan_iterations", low=1),
                origin=None if degrees[0] is None else (degrees[0], degrees[1]),
                crs=values.get("crs") or None,
                **seconds,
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
