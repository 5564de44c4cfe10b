"""Suite f: plan quality in every regime, on seeded mission families generated here.

Families (each mission drawn from a Generator seeded by (seed, family, index)):
- `dense40`, `dense200`: 40 / 200 targets with heavily overlapping visibility disks in a small
  square, 2 drones at 10 m/s starting 200 m away (low-snr);
- `loiters_mixed`: shannon, targets that need loiters (1.5-4 x what a pass straight through
  collects), two free-turn vehicles and one slow vehicle with a 15 m turn radius;
- `mixed_speeds`: 3 vehicles at 8 / 12 / 18 m/s with w 0.5 / 1 / 2, 30 targets, half of them
  in three tight clusters;
- `turn_fixed_ends`: 2 vehicles with 10 and 20 m turn radii that must end at given points,
  15 targets;
- `shipped`: the missions in data/ (auv_mines, clustered).

Per mission: t_f at the planner's default limit for every seed (the spread is max/min over
seeds), the best of `best_of` seeds at `long_limit`, the certified lower bound where the
library has one, and (up to `polish_max_targets` targets) the optimal-control baseline
polished from the seed-0 plan (its warm start only; no solve begins after `polish_seconds`
and none runs longer than a quarter of it). With `before`, the same missions are planned by an
older commit (its `tourplan plan` run in a subprocess from a copy of that commit), for
before/after columns.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tourplan import Mission, Sensor, Target, Vehicle, plan, read_mission
from tourplan.sensing import pass_through_capacity

__all__ = ["FAMILIES", "family_mission", "run_regimes"]

REPO = Path(__file__).resolve().parent.parent


def _dense(rng: np.random.Generator, count: int, side: float) -> tuple:
    xy = rng.uniform(0.0, side, (count, 2))
    targets = tuple(Target(f"t{j}", float(x), float(y), k=float(rng.uniform(3.0, 5.0)),
                           info=float(rng.uniform(0.5, 2.0))) for j, (x, y) in enumerate(xy))
    fleet = (Vehicle("d1", -200.0, side / 2 - 5, speed=10.0, bandwidth=1.0),
             Vehicle("d2", -200.0, side / 2 + 5, speed=10.0, bandwidth=1.0))
    return targets, fleet, Sensor.LOW_SNR


def _loiters_mixed(rng: np.random.Generator) -> tuple:
    targets = []
    for j in range(int(rng.integers(6, 11))):
        k = float(rng.uniform(2.0, 5.0))
        once = float(pass_through_capacity(k)) / 10.0  # w = 1, V = 10: one pass through
        targets.append(Target(f"t{j}", *map(float, rng.uniform(0.0, 300.0, 2)), k=k,
                              info=once * float(rng.uniform(1.5, 4.0))))
    fleet = (Vehicle("a", 0.0, 0.0, speed=10.0, bandwidth=1.0),
             Vehicle("b", 300.0, 0.0, speed=10.0, bandwidth=1.0),
             Vehicle("slow", 150.0, -20.0, speed=5.0, bandwidth=1.0, turn_radius=15.0))
    return tuple(targets), fleet, Sensor.SHANNON


def _mixed_speeds(rng: np.random.Generator) -> tuple:
    centres = rng.uniform(50.0, 450.0, (3, 2))
    xy = np.vstack([c + rng.normal(0.0, 6.0, (5, 2)) for c in centres]
                   + [rng.uniform(0.0, 500.0, (15, 2))])
    targets = tuple(Target(f"t{j}", float(x), float(y), k=float(rng.uniform(2.0, 6.0)),
                           info=float(rng.uniform(0.5, 3.0))) for j, (x, y) in enumerate(xy))
    fleet = tuple(Vehicle(f"v{i}", 250.0 + 10 * i, -50.0, speed=speed, bandwidth=w)
                  for i, (speed, w) in enumerate(((8.0, 0.5), (12.0, 1.0), (18.0, 2.0))))
    return targets, fleet, Sensor.LOW_SNR


def _turn_fixed_ends(rng: np.random.Generator) -> tuple:
    xy = rng.uniform(0.0, 400.0, (15, 2))
    targets = tuple(Target(f"t{j}", float(x), float(y), k=float(rng.uniform(1.0, 3.0)),
                           info=float(rng.uniform(0.5, 2.0))) for j, (x, y) in enumerate(xy))
    fleet = (Vehicle("r10", 0.0, -50.0, speed=8.0, bandwidth=1.0, heading=np.pi / 2,
                     turn_radius=10.0, end=(0.0, -50.0)),
             Vehicle("r20", 400.0, -50.0, speed=8.0, bandwidth=1.0, heading=np.pi / 2,
                     turn_radius=20.0, end=(400.0, 450.0)))
    return targets, fleet, Sensor.LOW_SNR


FAMILIES: dict[str, Callable[[np.random.Generator], tuple]] = {
    "dense40": lambda rng: _dense(rng, 40, 30.0),
    "dense200": lambda rng: _dense(rng, 200, 70.0),
    "loiters_mixed": _loiters_mixed,
    "mixed_speeds": _mixed_speeds,
    "turn_fixed_ends": _turn_fixed_ends,
}
SHIPPED = ("auv_mines", "clustered")


def family_mission(family: str, index: int, *, seed: int = 0) -> Mission:
    """Mission `index` of a family (or a shipped mission by name when family is 'shipped')."""
    if family == "shipped":
        name = SHIPPED[index]
        folder = REPO / "data" / name
        return read_mission(folder / "targets.csv", folder / "vehicles.csv")
    rng = np.random.default_rng([seed, sorted(FAMILIES).index(family), index])
    targets, fleet, sensor = FAMILIES[family](rng)
    return Mission(targets, fleet, sensor, name=f"{family}{index:02d}")


def _write_csv(mission: Mission, folder: Path) -> None:
    with open(folder / "targets.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "x", "y", "k", "info"])
        for t in mission.targets:
            writer.writerow([t.id, repr(t.x), repr(t.y), repr(t.k), repr(t.info)])
    with open(folder / "vehicles.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["id", "x", "y", "speed", "bandwidth", "heading", "turn_radius",
                         "end_x", "end_y"])
        for v in mission.vehicles:
            end = v.end or ("", "")
            writer.writerow([v.id, repr(v.x), repr(v.y), repr(v.speed), repr(v.bandwidth),
                             "" if v.heading is None else repr(v.heading), repr(v.turn_radius),
                             *(repr(e) if e != "" else "" for e in end)])


def _before_tf(tree: Path, mission: Mission, time_limit: float, seed: int) -> float | None:
    """t_f of an older commit's `tourplan plan` (a copy of its tree), or None if it failed."""
    with tempfile.TemporaryDirectory() as work:
        folder = Path(work)
        _write_csv(mission, folder)
        command = [sys.executable, "-m", "tourplan", "plan", str(folder / "targets.csv"),
                   "--vehicles", str(folder / "vehicles.csv"), "--out", str(folder / "out"),
                   "--sensor", str(mission.sensor), "--time-limit", str(time_limit),
                   "--seed", str(seed), "--no-picture", "-q"]
        done = subprocess.run(command, cwd=tree, capture_output=True, text=True,
                              env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"})
        if done.returncode != 0:
            return None
        return float(json.loads((folder / "out" / "plan.json").read_text())["mission_time"])


def _old_tree(commit: str) -> Path:
    """A copy of the commit's files (git archive), once per run."""
    tree = Path(tempfile.mkdtemp(prefix=f"tourplan-{commit}-"))
    archive = subprocess.run(["git", "-C", str(REPO), "archive", commit], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def run_regimes(*, missions: int, seeds: int, time_limit: float, long_limit: float,
                best_of: int, seed: int, report: Callable[[str], None],
                families: list[str] | None = None, polish_max_targets: int = 40,
                polish_seconds: float = 600.0, before: str | None = None
                ) -> tuple[list[dict], dict]:
    """Rows of per-mission quality measurements (see the module docstring)."""
    chosen = families or [*FAMILIES, "shipped"]
    old = _old_tree(before) if before else None
    rows = []
    for family in chosen:
        count = len(SHIPPED) if family == "shipped" else missions
        for index in range(count):
            mission = family_mission(family, index, seed=seed)
            row: dict = {"family": family, "instance": mission.name,
                         "size": len(mission.targets), "vehicles": len(mission.vehicles),
                         "sensor": str(mission.sensor)}
            times, walls, first = [], [], None
            for s in range(seeds):
                began = time.perf_counter()
                result = plan(mission, time_limit=time_limit, seed=s)
                walls.append(time.perf_counter() - began)
                times.append(result.mission_time)
                first = first or result
            row.update(tf=times[0], tf_seeds=times, spread=max(times) / min(times),
                       wall_s=float(np.median(walls)))
            long = [plan(mission, time_limit=long_limit, seed=s).mission_time
                    for s in range(best_of)]
            reference = min(long + times)
            row.update(best_long=min(long), ratio_to_best=times[0] / reference)
            bound = getattr(first, "lower_bound", None)
            if bound is not None:
                row.update(lower_bound=float(bound), ratio_to_bound=times[0] / float(bound))
            if len(mission.targets) <= polish_max_targets:
                from tourplan.baseline import BaselineParams, solve_baseline

                began = time.perf_counter()
                polished = solve_baseline(mission, initial=first, params=BaselineParams(
                    starts=0, seed=seed, time_limit=polish_seconds,
                    solve_time_limit=polish_seconds / 4))
                row.update(polished_tf=polished.mission_time if polished.ok else None,
                           polish_wall_s=time.perf_counter() - began)
                if polished.ok:
                    row["ratio_to_polish"] = times[0] / polished.mission_time
            if old is not None:
                row["before_tf"] = _before_tf(old, mission, time_limit, 0)
            rows.append(row)
            report(f"regimes {mission.name}: t_f {times[0]:.5g} s, spread {row['spread']:.4f}, "
                   f"/best {row['ratio_to_best']:.4f}"
                   + (f", /polish {row['ratio_to_polish']:.4f}" if "ratio_to_polish" in row
                      else "")
                   + (f", before {row['before_tf']}" if old is not None else ""))
    settings = {"missions_per_family": missions, "seeds": seeds, "time_limit_s": time_limit,
                "long_limit_s": long_limit, "best_of": best_of, "seed": seed,
                "families": chosen, "polish_max_targets": polish_max_targets,
                "polish_seconds": polish_seconds,
                "before_commit": before}
    return rows, settings
