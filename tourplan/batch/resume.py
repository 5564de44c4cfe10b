"""Resuming a batch: which missions an earlier run already finished, judged by the files.

A mission's folder gets a SHA256SUMS file (the format `sha256sum -c` checks) listing every
file the mission wrote, and its row in results.csv records the hash of that list. A mission
is done when its row says ok with the same inputs and settings, and every listed file is
there with its recorded hash: a deleted, truncated or replaced output makes it run again.
"""

from __future__ import annotations

import csv
import hashlib
import logging
from pathlib import Path

from ..io import atomic_directory
from .results import BatchRow

__all__ = ["SUMS_FILE", "read_previous", "finished", "write_outputs"]

log = logging.getLogger("tourplan")

SUMS_FILE = "SHA256SUMS"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def read_previous(out: Path) -> dict[str, BatchRow]:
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
                    record.get("outputs_sha256") or "", skipped=True)
            return rows
    except (KeyError, ValueError, TypeError, csv.Error, UnicodeDecodeError) as error:
        log.warning("%s is not a results file of ours (%s); every mission runs again", path,
                    error)
        return {}


def finished(row: BatchRow | None, fingerprint: str, folder: Path) -> bool:
    """Whether `row` (an earlier run's) stands for this mission: ok, the same inputs and
    settings, and every file of its SHA256SUMS present with its hash."""
    if row is None or not row.ok or row.inputs_sha256 != fingerprint or not row.outputs_sha256:
        return False
    try:
        listing = (folder / SUMS_FILE).read_bytes()
        if _sha256(listing)[:16] != row.outputs_sha256:
            return False
        for line in listing.decode("utf-8").splitlines():
            digest, name = line.split("  ", 1)
            if Path(name).name != name or _sha256((folder / name).read_bytes()) != digest:
                return False
    except (OSError, ValueError):
        return False
    return True


def write_outputs(folder: Path, files: dict[str, bytes]) -> str:
    """Write a mission's files and their SHA256SUMS into `folder`, atomically; returns the
    short hash of the SHA256SUMS (for the row)."""
    listing = "".join(f"{_sha256(data)}  {name}\n" for name, data in sorted(files.items()))
    with atomic_directory(folder) as staging:
        for name, data in files.items():
            if Path(name).name != name or name.startswith(".") or name == SUMS_FILE:
                raise ValueError(f"unexpected output file name {name!r}")
            (staging / name).write_bytes(data)
        (staging / SUMS_FILE).write_text(listing, encoding="utf-8")
    return _sha256(listing.encode("utf-8"))[:16]
