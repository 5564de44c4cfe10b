"""Suite verify: wall time and peak memory of `verify` alone, 2,000 -> 100,000 targets at a
fixed density (uniform and clustered), sparse (today's) against dense (every segment against
every target, what `verify` did before issue 18), with the fitted growth exponent.

The paths are made without the planner, cheaply: each vehicle sweeps its vertical strip of the
field in rows 60 m apart (boustrophedon), passing within a few metres of each of its targets.
Each size runs in its own subprocess (`python -m benchmarks.verify_scaling N M FAMILY METHOD`),
so that its peak resident memory (getrusage) is its own; the compiled kernels are loaded by
one untimed verification of a small mission first.
"""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

__all__ = ["DEFAULT_SIZES", "sweep_mission", "measure", "run_verify_scaling", "growth"]

DEFAULT_SIZES = [(2000, 10), (10000, 20), (20000, 25), (50000, 40), (100000, 50)]
FAMILIES = ("uniform", "clustered")
DENSE_MAX_TARGETS = 20000  # the dense integrator beyond this would take tens of minutes
WALL_CAP_S = 1200.0
MEMORY_CAP_BYTES = 8 * 2**30
ROW_SPACING = 60.0
TARGETS_PER_CLUSTER = 50


def sweep_mission(targets: int, vehicles: int, family: str, *, seed: int = 0):
    """A mission of one target per 900 m^2 on average (side 30 sqrt(n) m), k ~ U(1, 3),
    info ~ U(0.5, 3), and each vehicle's sweep of its strip. clustered: targets ~ N(centre,
    40 m) around n/50 uniform centres. Returns (mission, paths)."""
    from tourplan.mission import Mission, Target, Vehicle

    rng = np.random.default_rng([seed, targets, vehicles, FAMILIES.index(family)])
    side = 30.0 * math.sqrt(targets)
    if family == "uniform":
        xy = rng.uniform(0.0, side, (targets, 2))
    else:
        centres = rng.uniform(0.0, side, (max(1, targets // TARGETS_PER_CLUSTER), 2))
        xy = centres[rng.integers(0, len(centres), targets)] + rng.normal(0.0, 40.0,
                                                                          (targets, 2))
    k = rng.uniform(1.0, 3.0, targets)
    info = rng.uniform(0.5, 3.0, targets)
    fleet = tuple(Vehicle(f"v{i}", side * (i + 0.5) / vehicles, 0.0, speed=1.0, bandwidth=1.0)
                  for i in range(vehicles))
    mission = Mission(tuple(Target(f"t{j}", float(x), float(y), k=float(kj), info=float(ij))
                            for j, ((x, y), kj, ij) in enumerate(zip(xy, k, info, strict=True))),
                      fleet, name=f"{family}{targets}x{vehicles}")
    strip = np.clip((xy[:, 0] / side * vehicles).astype(int), 0, vehicles - 1)
    paths = {}
    for i, vehicle in enumerate(fleet):
        mine = np.flatnonzero(strip == i)
        row = np.floor(xy[mine, 1] / ROW_SPACING).astype(int)
        along = np.where(row % 2 == 0, xy[mine, 0], -xy[mine, 0])
        order = mine[np.lexsort((along, row))]
        passes = xy[order] + rng.normal(0.0, 3.0, (len(order), 2))
        paths[vehicle.id] = np.vstack([vehicle.start, passes])
    return mission, paths


def _dense(mission, paths) -> np.ndarray:
    """Every segment against every target, vehicle by vehicle (the verifier before issue 18)."""
    from tourplan.verification import collected_information

    return sum(collected_information(mission.sensor, paths[v.id], v.gain, mission.positions,
                                     mission.visibility) for v in mission.vehicles)


def measure(targets: int, vehicles: int, family: str, method: str) -> dict:
    """In this process: one untimed warm-up, then one timed verification."""
    from tourplan.verification import verify

    warm_mission, warm_paths = sweep_mission(2000, 10, family, seed=1)
    verify(warm_mission, warm_paths)
    _dense(warm_mission, {v: p[:3] for v, p in warm_paths.items()})
    mission, paths = sweep_mission(targets, vehicles, family)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    began, cpu_began = time.perf_counter(), time.process_time()
    if method == "sparse":
        result = verify(mission, paths)
        collected, satisfied = result.collected, result.satisfied
        extra = {"far_bound_max": result.largest_far_bound,
                 "far_bound_relative_max": float((result.far_bound / mission.required).max())}
    else:
        collected = _dense(mission, paths)
        satisfied = collected >= mission.required * (1 - 1e-6)
        extra = {}
    seconds, cpu_seconds = time.perf_counter() - began, time.process_time() - cpu_began
    return {"verify_s": seconds, "verify_cpu_s": cpu_seconds,
            "segments": sum(len(p) - 1 for p in paths.values()),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "rss_before_verify_mb": rss_before, "satisfied": int(satisfied.sum()),
            "collected_sum": float(np.sum(collected[np.isfinite(collected)])), **extra}


def growth(rows: list[dict], field: str = "verify_s") -> float | None:
    """The exponent b of field ~ a n^b, least squares in log-log over the rows given."""
    points = [(r["size"], r[field]) for r in rows if r.get(field)]
    if len(points) < 2:
        return None
    n, s = np.log(np.array(points)).T
    return float(np.polyfit(n, s, 1)[0])


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP_BYTES, MEMORY_CAP_BYTES))


def run_verify_scaling(*, sizes: list[tuple[int, int]] | None, dense: bool,
                       report: Callable[[str], None]) -> tuple[list[dict], dict]:
    rows = []
    methods = ("sparse", "dense") if dense else ("sparse",)
    for family in FAMILIES:
        for method in methods:
            for targets, vehicles in sizes or DEFAULT_SIZES:
                if method == "dense" and targets > DENSE_MAX_TARGETS:
                    continue
                row = {"instance": f"{family}{targets}x{vehicles}", "family": family,
                       "method": method, "size": targets, "vehicles": vehicles}
                try:
                    child = subprocess.run(
                        [sys.executable, "-m", "benchmarks.verify_scaling", str(targets),
                         str(vehicles), family, method], capture_output=True, text=True,
                        timeout=WALL_CAP_S, preexec_fn=_limit_memory)
                    if child.returncode == 0:
                        row.update(json.loads(child.stdout.strip().splitlines()[-1]))
                    else:
                        row["status"] = "failed: " + (child.stderr.strip().splitlines()
                                                      or ["?"])[-1][:120]
                except subprocess.TimeoutExpired:
                    row["status"] = f"over the {WALL_CAP_S:g} s cap"
                rows.append(row)
                report(f"verify {method} {family} {targets} x {vehicles}: "
                       f"{row.get('verify_s', float('nan')):.2f} s "
                       f"(cpu {row.get('verify_cpu_s', float('nan')):.2f} s), peak "
                       f"{row.get('peak_rss_mb', float('nan')):.0f} MB {row.get('status', '')}")
    exponents = {f"{family} {method} {field}": growth([r for r in rows if r["family"] == family
                                                       and r["method"] == method], field)
                 for family in FAMILIES for method in methods
                 for field in ("verify_s", "verify_cpu_s")}
    settings = {"mission": "one target per 900 m^2, k ~ U(1, 3), info ~ U(0.5, 3); uniform, or "
                           "clustered (N(centre, 40 m) around n/50 centres); boustrophedon "
                           "sweeps of vertical strips, rows 60 m apart",
                "growth_exponents": exponents,
                "memory": "peak RSS of the child (getrusage), mission and paths included",
                "time": "verify_s wall clock, verify_cpu_s the process's CPU time (all threads)",
                "caps": f"{WALL_CAP_S:g} s wall, {MEMORY_CAP_BYTES / 2**30:g} GiB address space"}
    return rows, settings


if __name__ == "__main__":
    n_, m_, family_, method_ = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
    print(json.dumps(measure(n_, m_, family_, method_)))
