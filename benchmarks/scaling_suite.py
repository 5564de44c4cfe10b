"""Suite e: wall time and peak memory of plan + verify, and of verify alone, 50 -> 10,000
targets and 1 -> 20 vehicles.

Each size runs in its own subprocess (`python -m benchmarks.scaling_suite N M LIMIT SEED`), so
the peak resident memory (getrusage) is that run's alone; verify alone is timed in the same
child on the plan's paths, with tracemalloc around it for its own peak. A child that exceeds
the wall-clock cap or the memory cap is reported as such.
"""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

__all__ = ["DEFAULT_SIZES", "scaling_mission", "run_scaling", "measure"]

DEFAULT_SIZES = [(50, 1), (200, 2), (500, 5), (1000, 5), (2000, 1), (2000, 10), (2000, 20),
                 (5000, 10), (10000, 20)]
WALL_CAP_S = 900.0
MEMORY_CAP_BYTES = 8 * 2**30


def scaling_mission(targets: int, vehicles: int, *, seed: int = 0):
    """Uniform targets, one per 900 m^2 (the side grows as sqrt(n)), k ~ U(1, 3),
    info ~ U(0.5, 3), vehicles spread along the bottom edge."""
    from tourplan.mission import Mission, Target, Vehicle

    rng = np.random.default_rng([seed, targets, vehicles])
    side = 30.0 * math.sqrt(targets)
    xy = rng.uniform(0.0, side, (targets, 2))
    k = rng.uniform(1.0, 3.0, targets)
    info = rng.uniform(0.5, 3.0, targets)
    fleet = tuple(Vehicle(f"v{i}", side * (i + 0.5) / vehicles, 0.0, speed=1.0, bandwidth=1.0)
                  for i in range(vehicles))
    return Mission(tuple(Target(f"t{j}", float(x), float(y), k=float(kj), info=float(ij))
                         for j, ((x, y), kj, ij) in enumerate(zip(xy, k, info, strict=True))),
                   fleet, name=f"scale{targets}x{vehicles}")


def measure(targets: int, vehicles: int, time_limit: float, seed: int) -> dict:
    """In this process: plan + verify, then verify alone; times and peaks."""
    from tourplan.planner import plan
    from tourplan.verification import verify

    mission = scaling_mission(targets, vehicles, seed=seed)
    began = time.perf_counter()
    result = plan(mission, time_limit=time_limit, seed=seed)
    wall = time.perf_counter() - began
    tracemalloc.start()
    began = time.perf_counter()
    check = verify(mission, result.paths)
    verify_s = time.perf_counter() - began
    verify_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    routing = result.solver.routing.to_dict()
    return {"wall_s": wall, "verify_s": verify_s, "verify_peak_mb": verify_peak / 2**20,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "mission_time": result.mission_time, "verified": bool(check.ok),
            "routing_wall_s": routing.get("wall_s"), "repairs": result.solver.repairs}


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP_BYTES, MEMORY_CAP_BYTES))


def run_scaling(*, sizes: list[tuple[int, int]] | None, time_limit: float, seed: int,
                report: Callable[[str], None]) -> tuple[list[dict], dict]:
    rows = []
    for targets, vehicles in sizes or DEFAULT_SIZES:
        row = {"instance": f"{targets}x{vehicles}", "size": targets, "vehicles": vehicles}
        began = time.perf_counter()
        try:
            child = subprocess.run(
                [sys.executable, "-m", "benchmarks.scaling_suite", str(targets), str(vehicles),
                 str(time_limit), str(seed)], capture_output=True, text=True,
                timeout=WALL_CAP_S, preexec_fn=_limit_memory)
            if child.returncode == 0:
                row.update(json.loads(child.stdout.strip().splitlines()[-1]))
                row["status"] = "verified" if row["verified"] else "NOT verified"
            else:
                tail = (child.stderr.strip().splitlines() or ["?"])[-1]
                row["status"] = f"failed: {tail[:120]}"
        except subprocess.TimeoutExpired:
            row["status"] = f"over the {WALL_CAP_S:g} s cap"
        row["child_wall_s"] = time.perf_counter() - began
        rows.append(row)
        report(f"scaling {targets} targets x {vehicles} vehicles: {row['status']}, "
               f"plan+verify {row.get('wall_s') or float('nan'):.1f} s, peak "
               f"{row.get('peak_rss_mb') or float('nan'):.0f} MB")
    settings = {"planner_time_limit_s": time_limit, "seed": seed,
                "mission": "uniform targets, one per 900 m^2, k ~ U(1, 3), info ~ U(0.5, 3)",
                "caps": f"{WALL_CAP_S:g} s wall, {MEMORY_CAP_BYTES / 2**30:g} GiB address space",
                "memory": "peak RSS of the child (getrusage); verify: tracemalloc peak"}
    return rows, settings


if __name__ == "__main__":
    n, m, limit, seed_ = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
    print(json.dumps(measure(n, m, limit, seed_)))
