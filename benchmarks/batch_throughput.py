"""Batch throughput: missions planned per minute by `tourplan.batch.run` on a LocalCluster of
1 and of 2 worker processes (one thread each), on the same generated missions.

Each mission is searched with a fixed budget (`iterations`; the clock never binds), so every
worker count does exactly the same work and the plans are identical; the time measured is the
batch's wall time after the cluster is up and its workers have planned once (start-up is
reported apart); the best of a few repeats is kept, the median shown beside it. Outputs are
written as a user's batch would write them (plan.png off by default: it costs more than
planning a small mission).

    python -m benchmarks.batch_throughput [--missions 12] [--targets 10] [--write]

With --write, the section "Batch throughput" of benchmarks/RESULTS.md is replaced (or added at
the end); the rest of the file is left as it is.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tourplan.batch import connect, read_manifest, run

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"
START, END = "<!-- batch_throughput:start -->", "<!-- batch_throughput:end -->"


def write_missions(folder: Path, *, missions: int, targets: int, vehicles: int,
                   iterations: int, seed: int) -> Path:
    """Random missions (targets uniform in a 1 km square, k 10-40 m, 1-5 nats; vehicles from
    the square's corner) and their manifest."""
    rng = np.random.default_rng(seed)
    rows = ["name,targets,vehicles,seed,time_limit,iterations"]
    for i in range(missions):
        mission = folder / f"m{i:03d}"
        mission.mkdir(parents=True)
        lines = ["id,x,y,k,info"] + [
            f"t{j},{x:.2f},{y:.2f},{k:.2f},{info:.3f}"
            for j, (x, y, k, info) in enumerate(zip(
                rng.uniform(0, 1000, targets), rng.uniform(0, 1000, targets),
                rng.uniform(10, 40, targets), rng.uniform(1, 5, targets), strict=True))]
        (mission / "targets.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
        fleet = ["id,x,y,speed,bandwidth"] + [f"v{v},0,{20 * v},2,1" for v in range(vehicles)]
        (mission / "vehicles.csv").write_text("\n".join(fleet) + "\n", encoding="utf-8")
        rows.append(f"m{i:03d},m{i:03d}/targets.csv,m{i:03d}/vehicles.csv,{i},600,{iterations}")
    manifest = folder / "manifest.csv"
    manifest.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return manifest


def _warm(client) -> None:
    """Import the planner on every worker and plan a tiny mission there (a process's first
    plan pays one-off costs; a user's long batch amortises them)."""
    def load() -> float:
        from tourplan.mission import Mission, Target, Vehicle
        from tourplan.planner import plan

        mission = Mission((Target("a", 50.0, 10.0, k=10.0, info=1.0),
                           Target("b", 90.0, -10.0, k=10.0, info=1.0)),
                          (Vehicle("v", 0.0, 0.0, speed=2.0, bandwidth=1.0),))
        return plan(mission, time_limit=60.0, iterations=5).mission_time

    client.run(load)


def measure(manifest: Path, workers: int, out: Path, *, pictures: bool, repeats: int) -> dict:
    """The batch's wall time on a ready cluster of `workers` processes, best and median of
    `repeats` runs (the machine may be shared: the best run is the least disturbed one)."""
    items = read_manifest(manifest)
    started = time.perf_counter()
    walls, rows = [], []
    with connect(workers=workers) as client:
        _warm(client)
        startup = time.perf_counter() - started
        for _ in range(repeats):
            ready = time.perf_counter()
            result = run(items, client, out=out, pictures=pictures, resume=False)
            walls.append(time.perf_counter() - ready)
            assert result.ok, result.counts()
            rows.extend(result.rows)
    best, median = min(walls), float(np.median(walls))
    return {"workers": workers, "startup_s": startup, "best_s": best, "median_s": median,
            "per_minute": 60.0 * len(items) / best,
            "median_per_minute": 60.0 * len(items) / median,
            "mission_times": [r.mission_time for r in result.rows],
            "mean_mission_wall_s": float(np.mean([r.wall_s for r in rows]))}


def _plan_one(paths: tuple[str, str, int, int, str]) -> float:
    """Reference job: what a worker does for one mission, without Dask."""
    from tourplan.io import read_mission, write_plan
    from tourplan.planner import plan

    targets, vehicles, seed, iterations, out = paths
    result = plan(read_mission(targets, vehicles), time_limit=600.0, iterations=iterations,
                  seed=seed)
    write_plan(result, out, picture=False)
    return result.mission_time


def reference(manifest: Path, workers: int, out: Path, *, repeats: int) -> dict:
    """The same missions on a plain ProcessPoolExecutor of `workers` processes: how much of
    the machine there was to use (best of `repeats`, after one warm-up job per process)."""
    from concurrent.futures import ProcessPoolExecutor

    jobs = [(str(i.targets), str(i.vehicles), i.seed, i.iterations or 30, str(out / i.name))
            for i in read_manifest(manifest)]
    walls = []
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(_plan_one, jobs[:workers]))
        for _ in range(repeats):
            started = time.perf_counter()
            list(pool.map(_plan_one, jobs))
            walls.append(time.perf_counter() - started)
    return {"workers": workers, "best_s": min(walls),
            "per_minute": 60.0 * len(jobs) / min(walls)}


def _cpu_pressure() -> str:
    """Linux PSI: the share of the last 5 minutes in which runnable tasks waited for a CPU."""
    try:
        line = Path("/proc/pressure/cpu").read_text().splitlines()[0]
        return dict(part.split("=") for part in line.split()[1:])["avg300"] + " %"
    except (OSError, IndexError, KeyError, ValueError):
        return "unknown"


def _machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical CPUs, Python {platform.python_version()}"


def markdown(results: list[dict], references: list[dict], args: argparse.Namespace,
             load: tuple[float, float]) -> str:
    base = results[0]["per_minute"]
    lines = [START, "## Batch throughput (`tourplan batch`, issue 8)", "",
             f"Measured {time.strftime('%Y-%m-%d')} by `python -m benchmarks.batch_throughput "
             f"--missions {args.missions} --targets {args.targets} --vehicles {args.vehicles} "
             f"--iterations {args.iterations} --repeats {args.repeats}"
             f"{' --pictures' if args.pictures else ''} --write`"
             f" on {_machine()}; load average {load[0]:.1f} before and {load[1]:.1f} after, "
             f"CPU pressure (PSI, some avg300) {_cpu_pressure()} at the end "
             "(the machine is shared, so the 2-worker speed-up is a lower bound of an idle "
             "machine's).", "",
             f"{args.missions} random missions ({args.targets} targets, {args.vehicles} vehicles, "
             f"low-snr), each planned with a fixed budget of {args.iterations} iterations (same "
             "work and the same plans at every worker count), outputs written"
             f"{' with' if args.pictures else ' without'} plan.png. Wall time from a ready "
             "cluster (workers started, one plan made on each) to the last row of results.csv.", "",
             f"Each batch was run {args.repeats} time(s) on the same cluster; missions per "
             "minute are from the best run (the least disturbed by other jobs), with the "
             "median run's in brackets.", "",
             "| workers | cluster start-up s | batch wall s, best (median) | missions / minute |"
             " speed-up | mean per-mission wall s |",
             "|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        lines.append(f"| {r['workers']} | {r['startup_s']:.1f} | {r['best_s']:.1f} "
                     f"({r['median_s']:.1f}) | {r['per_minute']:.1f} "
                     f"({r['median_per_minute']:.1f}) | {r['per_minute'] / base:.2f} | "
                     f"{r['mean_mission_wall_s']:.2f} |")
    same = all(r["mission_times"] == results[0]["mission_times"] for r in results)
    lines += ["", f"Plans identical across worker counts: {'yes' if same else 'NO'}.", ""]
    if references:
        lines += ["Reference, measured right after on the same machine: the same missions "
                  "(read, planned, written) on a plain `concurrent.futures."
                  "ProcessPoolExecutor`, no Dask: "
                  + "; ".join(f"{r['workers']} process(es) {r['per_minute']:.1f} missions / "
                              f"minute (best {r['best_s']:.1f} s)" for r in references)
                  + ". Where the pool does not speed up either, the machine had no second "
                  "core to give.", ""]
    lines.append(END)
    return "\n".join(lines) + "\n"


def write_section(section: str, path: Path = RESULTS) -> None:
    """Replace our section of RESULTS.md (between the markers), or add it at the end."""
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    if START in text and END in text:
        head, rest = text.split(START, 1)
        text = head + section.rstrip("\n") + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + ("\n\n" if text else "") + section
    path.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.batch_throughput",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--missions", type=int, default=12)
    parser.add_argument("--targets", type=int, default=10)
    parser.add_argument("--vehicles", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--repeats", type=int, default=3, help="runs per worker count")
    parser.add_argument("--pictures", action="store_true", help="write plan.png too")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the plain process-pool reference runs")
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    results = []
    with tempfile.TemporaryDirectory(prefix="tourplan-batch-bench-") as scratch:
        folder = Path(scratch)
        manifest = write_missions(folder / "missions", missions=args.missions,
                                  targets=args.targets, vehicles=args.vehicles,
                                  iterations=args.iterations, seed=args.seed)
        for workers in (int(w) for w in args.workers.split(",")):
            r = measure(manifest, workers, folder / f"out{workers}", pictures=args.pictures,
                        repeats=args.repeats)
            print(f"{workers} worker(s): {r['per_minute']:.1f} missions/min "
                  f"(best {r['best_s']:.1f} s, median {r['median_s']:.1f} s, start-up "
                  f"{r['startup_s']:.1f} s)",
                  file=sys.stderr)
            results.append(r)
        references = [] if args.no_reference else [
            reference(manifest, int(w), folder / f"ref{w}", repeats=args.repeats)
            for w in args.workers.split(",")]
    section = markdown(results, references, args, (load_before, os.getloadavg()[0]))
    print(section)
    if args.write:
        write_section(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
