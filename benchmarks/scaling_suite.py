"""Suite e: wall time and peak memory of plan + verify, and of verify alone, 50 -> 100,000
targets and 1 -> 50 vehicles, targets spread uniformly or in clusters.

Each size runs in its own subprocess (`python -m benchmarks.scaling_suite N M LIMIT SEED
LAYOUT`), so the peak resident memory (getrusage) is that run's alone; verify alone is timed
in the same child on the plan's paths, with tracemalloc around it for its own peak. A child
that exceeds the wall-clock cap or the memory cap is reported as such. The settings carry the
fitted growth (log-log slope) of plan and of verify alone per layout.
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

__all__ = ["DEFAULT_SIZES", "LAYOUTS", "scaling_mission", "run_scaling", "measure"]

LAYOUTS = ("uniform", "clustered")
DEFAULT_SIZES = [(50, 1, "uniform"), (200, 2, "uniform"), (500, 5, "uniform"),
                 (1000, 5, "uniform"), (2000, 1, "uniform"), (2000, 10, "uniform"),
                 (2000, 20, "uniform"), (5000, 10, "uniform"), (10000, 20, "uniform"),
                 (20000, 20, "uniform"), (50000, 50, "uniform"), (100000, 50, "uniform"),
                 (2000, 10, "clustered"), (10000, 20, "clustered"), (20000, 20, "clustered"),
                 (50000, 50, "clustered"), (100000, 50, "clustered")]
WALL_CAP_S = 1800.0
_PER_CLUSTER = 50  # clustered layout: targets per cluster on average
MEMORY_CAP_BYTES = 8 * 2**30


def scaling_mission(targets: int, vehicles: int, *, seed: int = 0, layout: str = "uniform"):
    """Targets at one per 900 m^2 on average (the side grows as sqrt(n)), k ~ U(1, 3),
    info ~ U(0.5, 3), vehicles spread along the bottom edge. uniform: targets uniform in the
    square; clustered: n / 50 cluster centres uniform in it, each target normal about a
    random centre with a standard deviation of a tenth of the centres' mean spacing
    (clipped to the square)."""
    from tourplan.mission import Mission, Target, Vehicle

    rng = np.random.default_rng([seed, targets, vehicles])
    side = 30.0 * math.sqrt(targets)
    if layout == "uniform":
        xy = rng.uniform(0.0, side, (targets, 2))
    elif layout == "clustered":
        clusters = max(1, targets // _PER_CLUSTER)
        centres = rng.uniform(0.0, side, (clusters, 2))
        spread = 0.1 * side / math.sqrt(clusters)
        xy = centres[rng.integers(clusters, size=targets)] + rng.normal(0, spread, (targets, 2))
        xy = np.clip(xy, 0.0, side)
    else:
        raise ValueError(f"unknown layout {layout!r} (one of {', '.join(LAYOUTS)})")
    k = rng.uniform(1.0, 3.0, targets)
    info = rng.uniform(0.5, 3.0, targets)
    fleet = tuple(Vehicle(f"v{i}", side * (i + 0.5) / vehicles, 0.0, speed=1.0, bandwidth=1.0)
                  for i in range(vehicles))
    suffix = "" if layout == "uniform" else f"-{layout}"
    return Mission(tuple(Target(f"t{j}", float(x), float(y), k=float(kj), info=float(ij))
                         for j, ((x, y), kj, ij) in enumerate(zip(xy, k, info, strict=True))),
                   fleet, name=f"scale{targets}x{vehicles}{suffix}")


def measure(targets: int, vehicles: int, time_limit: float, seed: int,
            layout: str = "uniform") -> dict:
    """In this process: plan + verify, then verify alone; times and peaks."""
    from tourplan.planner import plan
    from tourplan.verification import verify

    mission = scaling_mission(targets, vehicles, seed=seed, layout=layout)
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


def run_scaling(*, sizes: list[tuple] | None, time_limit: float, seed: int,
                report: Callable[[str], None]) -> tuple[list[dict], dict]:
    """Each (targets, vehicles[, layout]) in its own child process; the rows and settings."""
    rows = []
    for size in sizes or DEFAULT_SIZES:
        targets, vehicles = int(size[0]), int(size[1])
        layout = str(size[2]) if len(size) > 2 else "uniform"
        suffix = "" if layout == "uniform" else f"-{layout}"
        row = {"instance": f"{targets}x{vehicles}{suffix}", "size": targets,
               "vehicles": vehicles, "layout": layout}
        began = time.perf_counter()
        try:
            child = subprocess.run(
                [sys.executable, "-m", "benchmarks.scaling_suite", str(targets), str(vehicles),
                 str(time_limit), str(seed), layout], capture_output=True, text=True,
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
        report(f"scaling {targets} targets x {vehicles} vehicles ({layout}): {row['status']}, "
               f"plan {row.get('wall_s') or float('nan'):.1f} s, verify "
               f"{row.get('verify_s') or float('nan'):.1f} s, peak "
               f"{row.get('peak_rss_mb') or float('nan'):.0f} MB")
    settings = {"planner_time_limit_s": time_limit, "seed": seed,
                "mission": "one target per 900 m^2, k ~ U(1, 3), info ~ U(0.5, 3); uniform, or "
                           "clustered (50 per cluster on average)",
                "caps": f"{WALL_CAP_S:g} s wall, {MEMORY_CAP_BYTES / 2**30:g} GiB address space",
                "memory": "peak RSS of the child (getrusage); verify: tracemalloc peak",
                "growth": fitted_growth(rows)}
    return rows, settings


def fitted_growth(rows: list[dict]) -> dict[str, float]:
    """Log-log slope of plan time (`wall_s`) and of verify alone against targets, per layout,
    over the sizes from 2,000 up (where fixed costs no longer dominate)."""
    growth = {}
    for layout in LAYOUTS:
        for field in ("wall_s", "verify_s"):
            points = [(r["size"], r[field]) for r in rows if r.get("layout", "uniform") == layout
                      and r.get(field) and r["size"] >= 2000]
            if len({n for n, _ in points}) >= 2:
                sizes, seconds = np.log([p[0] for p in points]), np.log([p[1] for p in points])
                growth[f"{layout} {field}"] = float(np.polyfit(sizes, seconds, 1)[0])
    return growth


if __name__ == "__main__":
    n, m, limit, seed_ = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
    print(json.dumps(measure(n, m, limit, seed_, sys.argv[5] if len(sys.argv) > 5 else "uniform")))
