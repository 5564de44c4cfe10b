"""Readers for the benchmark instance formats and their best-known values.

The instances live outside the repository, in `../shared/bench` beside the clone (override with
the environment variable TOURPLAN_BENCH_DATA); nothing is copied into the repo. Parsing text and
reading files are separate, so the parsers are tested on plain strings.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "Instance",
    "BestKnown",
    "data_dir",
    "parse_tsplib",
    "parse_hehao",
    "parse_cetsp_csv",
    "read_best_known",
    "mtsp_references",
    "nint_matrix",
    "euclid_matrix",
    "tsp_instance",
    "mtsp_instance",
    "cetsp_instance",
    "closed_length",
]


def data_dir() -> Path:
    """The folder with the benchmark sets: $TOURPLAN_BENCH_DATA or ../shared/bench."""
    override = os.environ.get("TOURPLAN_BENCH_DATA")
    if override:
        return Path(override)
    return Path(__file__).resolve().parents[1].parent / "shared" / "bench"


@dataclass(frozen=True)
class Instance:
    """Points of one instance (node 0 is the depot where the family has one) and radii (CETSP)."""

    name: str
    points: np.ndarray
    radii: np.ndarray | None = None


@dataclass(frozen=True)
class BestKnown:
    """A best-known (or optimal) value with where it comes from."""

    instance: str
    m: int
    value: float
    source: str
    status: str
    file: str


def parse_tsplib(text: str, name: str = "tsplib") -> Instance:
    """NODE_COORD_SECTION of a TSPLIB EUC_2D file (coordinates may use exponent notation)."""
    points, in_coords = [], False
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("NAME"):
            name = line.split(":", 1)[1].strip()
        elif line.startswith("NODE_COORD_SECTION"):
            in_coords = True
        elif line == "EOF":
            break
        elif in_coords and line:
            _, x, y = line.split()[:3]
            points.append((float(x), float(y)))
    if not points:
        raise ValueError(f"{name}: no NODE_COORD_SECTION")
    return Instance(name, np.array(points))


def parse_hehao(text: str, name: str = "hehao") -> Instance:
    """He & Hao Set I files: a header line, then `id x y` per node (first = depot); other
    non-numeric lines (blank, EOF) are skipped."""
    points = []
    for line in text.splitlines()[1:]:
        fields = line.split()
        if len(fields) >= 3:
            try:
                points.append((float(fields[1]), float(fields[2])))
            except ValueError:
                continue
    return Instance(name, np.array(points))


def parse_cetsp_csv(text: str, name: str = "cetsp") -> Instance:
    """normalized_2d CSV: `x,y,r`, the first row is the depot (r = 0)."""
    rows = list(csv.DictReader(io.StringIO(text)))
    points = np.array([(float(r["x"]), float(r["y"])) for r in rows])
    radii = np.array([float(r["r"]) for r in rows])
    return Instance(name, points, radii)


def read_best_known(family: str) -> list[BestKnown]:
    """Rows of `<family>/best_known.csv` (family: tsplib, mtsp, cetsp)."""
    path = data_dir() / family / "best_known.csv"
    with path.open(newline="", encoding="utf-8") as handle:
        return [BestKnown(r["instance"], int(r["m"]), float(r["best_known"]), r["source"],
                          r.get("status", ""), r.get("file", ""))
                for r in csv.DictReader(handle)]


def mtsp_references() -> list[BestKnown]:
    """The min-max mTSP rows: those of `mtsp/best_known.csv` (instances, files), each with the
    value of LKH-3's tour from `mtsp/lkh3/best_known.csv` wherever that has the (instance, m):
    the strongest published tours, re-evaluated with real-valued distances (data README, 4);
    then LKH-3's rows the older file lacks (e.g. kroA200 m = 15, pcb1173 m = 50), read from the
    instance file of the same instance at another m (the coordinates do not depend on m)."""
    older = read_best_known("mtsp")
    path = data_dir() / "mtsp" / "lkh3" / "best_known.csv"
    if not path.exists():
        return older
    with path.open(newline="", encoding="utf-8") as handle:
        lkh3 = {(r["instance"].lower(), int(r["m"])): r for r in csv.DictReader(handle)}
    files = {entry.instance.lower(): entry for entry in older}
    rows = []
    for entry in older:
        best = lkh3.pop((entry.instance.lower(), entry.m), None)
        rows.append(entry if best is None else _lkh3_entry(best, entry))
    for (name, _), best in lkh3.items():
        if name in files:
            rows.append(_lkh3_entry(best, files[name]))
    return rows


def _lkh3_entry(best: dict[str, str], same_instance: BestKnown) -> BestKnown:
    return BestKnown(same_instance.instance, int(best["m"]), float(best["lkh3_longest_tour"]),
                     f"LKH-3 min-max tour mtsp/lkh3/{best['tour_file']} "
                     "(Helsgaun 2017), re-evaluated with real-valued distances",
                     "published tour, verified", same_instance.file)


def euclid_matrix(points: np.ndarray) -> np.ndarray:
    """Real-valued Euclidean distances (mTSP and CETSP conventions)."""
    delta = points[:, None, :] - points[None, :, :]
    return np.hypot(delta[..., 0], delta[..., 1])


def nint_matrix(points: np.ndarray) -> np.ndarray:
    """TSPLIB EUC_2D distances: nint(x) = (int)(x + 0.5)."""
    return np.floor(euclid_matrix(points) + 0.5)


def tsp_instance(name: str) -> Instance:
    return parse_tsplib((data_dir() / "tsplib" / f"{name}.tsp").read_text(), name)


def mtsp_instance(entry: BestKnown) -> Instance:
    """The instance file of a row of mtsp/best_known.csv (mTSPLib .tsp or He & Hao .txt)."""
    relative = entry.file.split(" ")[0]
    text = (data_dir() / "mtsp" / relative).read_text()
    if relative.endswith(".tsp"):
        return parse_tsplib(text, entry.instance)
    return parse_hehao(text, entry.instance)


def cetsp_instance(name: str) -> Instance:
    return parse_cetsp_csv((data_dir() / "cetsp" / "normalized_2d" / f"{name}.csv").read_text(),
                           name)


def closed_length(points: np.ndarray) -> float:
    """Length of the closed polyline through points (back to the first)."""
    ring = np.vstack([points, points[:1]])
    return float(np.hypot(*np.diff(ring, axis=0).T).sum())
