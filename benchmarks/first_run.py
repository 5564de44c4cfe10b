"""Suite g: does a first run (numba's cache empty: everything compiles) plan as well as a warm
one? The planner compiles or loads its kernels before its clock starts (`load_kernels`), so
its t_f at a time limit should not depend on the cache.

Each run is its own process (`python -m benchmarks.first_run MISSION LIMIT SEED CACHE_DIR`).
A cold run gets a new, empty NUMBA_CACHE_DIR; warm runs reuse the cache a cold run filled.
Cold and warm runs alternate, so that both see the same load on the machine.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

__all__ = ["DEFAULT_MISSIONS", "run_first_run", "measure"]

ROOT = Path(__file__).resolve().parent.parent
# name -> (targets.csv, vehicles.csv), or a generated uniform mission "uniform:N:M".
DEFAULT_MISSIONS = ("uniform:30:3", "data/auv_mines")


def _mission(spec: str):
    if spec.startswith("uniform:"):
        from .scaling_suite import scaling_mission

        _, n, m = spec.split(":")
        return scaling_mission(int(n), int(m))
    from tourplan.io import read_mission

    folder = ROOT / spec
    return read_mission(folder / "targets.csv", folder / "vehicles.csv")


def measure(spec: str, time_limit: float, seed: int) -> dict:
    """In this process: import, load the compiled kernels, plan; seconds of each and t_f."""
    began = time.perf_counter()
    from tourplan.planner import plan
    from tourplan.planner.pipeline import load_kernels

    imported = time.perf_counter()
    load_kernels()
    loaded = time.perf_counter()
    result = plan(_mission(spec), time_limit=time_limit, seed=seed)
    planned = time.perf_counter()
    return {"import_s": imported - began, "kernels_s": loaded - imported,
            "plan_s": planned - loaded, "tf": result.mission_time,
            "verified": bool(result.verification.ok)}


def _child(spec: str, time_limit: float, seed: int, cache: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    done = subprocess.run([sys.executable, "-m", "benchmarks.first_run", spec, repr(time_limit),
                           str(seed), str(cache)], cwd=ROOT, env=env, capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1:] or ["no output"]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def run_first_run(missions: list[str] | None = None, *, time_limit: float = 5.0,
                  seed: int = 0, pairs: int = 3,
                  report: Callable[[str], None] = print) -> tuple[list[dict], dict]:
    """Per mission, `pairs` cold runs each followed by a warm run on the cache it filled."""
    rows = []
    for spec in missions or list(DEFAULT_MISSIONS):
        cold, warm = [], []
        for _ in range(pairs):
            with tempfile.TemporaryDirectory(prefix="tourplan-numba-") as cache:
                cold.append(_child(spec, time_limit, seed, Path(cache)))
                warm.append(_child(spec, time_limit, seed, Path(cache)))
        runs = [r for r in cold + warm if "error" not in r]
        if len(runs) < 2 * pairs:
            report(f"{spec}: a run failed: {[r for r in cold + warm if 'error' in r]}")
            rows.append({"instance": spec, "error": "a run failed"})
            continue
        cold_tf, warm_tf = [r["tf"] for r in cold], [r["tf"] for r in warm]
        row = {"instance": spec, "time_limit": time_limit, "pairs": pairs,
               "cold_tf": cold_tf, "warm_tf": warm_tf,
               "cold_kernels_s": [r["kernels_s"] for r in cold],
               "warm_kernels_s": [r["kernels_s"] for r in warm],
               "cold_plan_s": [r["plan_s"] for r in cold],
               "warm_plan_s": [r["plan_s"] for r in warm],
               "all_verified": all(r["verified"] for r in runs),
               # The cold runs' median within the warm runs' range (or better): compiling
               # cost no quality beyond run-to-run variation.
               "cold_within_warm_range":
                   statistics.median(cold_tf) <= max(warm_tf) * (1 + 1e-9)}
        report(f"{spec}: cold t_f {cold_tf}, warm t_f {warm_tf}, compile "
               f"{row['cold_kernels_s']} s vs load {row['warm_kernels_s']} s")
        rows.append(row)
    settings = {"time_limit_s": time_limit, "seed": seed, "pairs": pairs,
                "runs": "each its own process; cold = empty NUMBA_CACHE_DIR"}
    return rows, settings


if __name__ == "__main__":
    spec, limit, run_seed = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    print(json.dumps(measure(spec, limit, run_seed)))
