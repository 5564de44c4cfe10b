"""Suite d: the planner against the optimal-control baseline on small seeded random missions.

For each mission: `tourplan.planner.plan`, `tourplan.baseline.solve_baseline` from its own
multi-start (cold starts only), and the combination (the baseline warm-started from the
planner's plan). Every t_f is the integrator's (both return verified Plans); a baseline whose
best result does not verify is reported as such, not counted in the ratios.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from tourplan.baseline import BaselineParams, solve_baseline
from tourplan.mission import Mission, Sensor, Target, Vehicle
from tourplan.planner import plan

__all__ = ["random_mission", "run_control"]

AREA = 60.0  # side of the square the targets are drawn in (metres)


def random_mission(index: int, *, seed: int = 0) -> Mission:
    """Mission `index` of the suite: 3-10 targets, 1-2 vehicles, sensors alternating in
    pairs, drawn from the Generator seeded by (seed, index)."""
    rng = np.random.default_rng([seed, index])
    count = int(rng.integers(3, 11))
    vehicles = 1 + index % 2
    sensor = Sensor.LOW_SNR if (index // 2) % 2 == 0 else Sensor.SHANNON
    xy = rng.uniform(0.0, AREA, (count, 2))
    targets = tuple(Target(f"t{j}", float(x), float(y), k=float(rng.uniform(1.0, 3.0)),
                           info=float(rng.uniform(0.5, 3.0)))
                    for j, (x, y) in enumerate(xy))
    fleet = tuple(Vehicle(f"v{i}", AREA * i, 0.0, speed=1.0, bandwidth=1.0)
                  for i in range(vehicles))
    return Mission(targets, fleet, sensor, name=f"random{index:02d}")


def run_control(*, count: int, time_limit: float, seed: int,
                report: Callable[[str], None], starts: int = 3, nodes: int = 40,
                max_iterations: int = 500, solve_time_limit: float = 60.0
                ) -> tuple[list[dict], dict]:
    """Planner vs. baseline (multi-start) vs. baseline polished from the planner's plan.
    nodes, max_iterations and solve_time_limit (per IPOPT solve) size the baseline."""
    rows = []
    cold = BaselineParams(starts=starts, seed=seed, nodes=nodes, max_iterations=max_iterations,
                          solve_time_limit=solve_time_limit)
    warm = dataclasses.replace(cold, starts=0)
    for index in range(count):
        mission = random_mission(index, seed=seed)
        began = time.perf_counter()
        ours = plan(mission, time_limit=time_limit, seed=seed)
        planner_wall = time.perf_counter() - began
        row = {"instance": mission.name, "size": len(mission.targets),
               "vehicles": len(mission.vehicles), "sensor": str(mission.sensor),
               "planner_tf": ours.mission_time, "planner_wall_s": planner_wall,
               "planner_verified": ours.ok}
        began = time.perf_counter()
        try:
            base = solve_baseline(mission, params=cold)
            row.update(baseline_tf=base.mission_time, baseline_verified=base.ok)
        except Exception as error:  # noqa: BLE001 - a failed baseline is a measured outcome
            row.update(baseline_tf=None, baseline_verified=False, baseline_error=str(error))
        row["baseline_wall_s"] = time.perf_counter() - began
        began = time.perf_counter()
        try:
            polished = solve_baseline(mission, params=warm, initial=ours)
            if polished.ok:  # never worse than the planner's plan, which it may keep
                row.update(polished_tf=polished.mission_time,
                           polish_kept_planner=polished.solver.warm_start_kept,
                           polish_gain_pct=100.0 * (1 - polished.mission_time
                                                    / ours.mission_time))
        except Exception as error:  # noqa: BLE001
            row["polish_error"] = str(error)
        row["polish_wall_s"] = time.perf_counter() - began
        if row.get("baseline_verified") and row["baseline_tf"]:
            row["tf_ratio"] = ours.mission_time / row["baseline_tf"]
            row["wall_ratio"] = planner_wall / row["baseline_wall_s"]
        rows.append(row)
        report(f"control {index + 1}/{count} {mission.name} ({row['size']} targets, "
               f"{row['vehicles']} vehicles, {row['sensor']}): planner {ours.mission_time:.4g}"
               f" in {planner_wall:.2f} s; baseline {row.get('baseline_tf') or float('nan'):.4g}"
               f" in {row['baseline_wall_s']:.1f} s; polished "
               f"{row.get('polished_tf') or float('nan'):.4g}")
    settings = {"missions": count, "seed": seed, "planner_time_limit_s": time_limit,
                "baseline_starts": starts, "baseline_nodes": nodes,
                "baseline_max_iterations": max_iterations,
                "baseline_solve_time_limit_s": solve_time_limit,
                "missions_drawn": f"3-10 targets uniform in {AREA:g} m square, k ~ U(1, 3), "
                                  "info ~ U(0.5, 3), 1-2 vehicles (speed 1, w 1), "
                                  "sensors alternating in pairs"}
    return rows, settings
