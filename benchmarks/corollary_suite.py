"""Suite i: the paper's Corollary 1 as a limit: as every target's visibility k goes to 0, the
optimal exploration becomes the (min-max, multi-vehicle) TSP through the targets.

Missions are built from min-max mTSP instances with a strong reference (LKH-3's tours where
`mtsp/lkh3/best_known.csv` has the row, `instances.mtsp_references`): a target at every node
but the depot, info 1 each, and m vehicles (speed 1, bandwidth 1, low-snr sensor) that start
and end at the depot, so that the routing part is exactly the closed-tour mTSP and its optimum
in seconds is the reference's longest tour. One k for all targets, chosen so that the pass
radius (`tourplan.geometry.disks.pass_radii`) is a given fraction of the mean
nearest-neighbour spacing; the ladder runs from sensing at range (t_f below the reference:
passing a target at a distance saves travel) to point-like targets (t_f / reference -> 1).

Every plan runs at a fixed iteration budget (deterministic, load-independent) and is verified
(`tourplan.plan` only returns verified plans); its certified lower bound is the library's
(`Plan.lower_bound`), so each row also shows how much of t_f the bound certifies.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
from scipy.spatial import cKDTree

from tourplan import Mission, Sensor, Target, Vehicle, plan
from tourplan.geometry.disks import pass_radii

from .instances import BestKnown, mtsp_instance, mtsp_references

__all__ = ["MISSIONS", "RATIOS", "corollary_mission", "run_corollary"]

# (instance, m) of the missions: mTSPLib and He & Hao Set I rows with LKH-3 or optimal values.
MISSIONS: tuple[tuple[str, int], ...] = (("eil51", 3), ("berlin52", 3), ("eil76", 3),
                                         ("rat99", 3), ("mtsp51", 5))
# Pass radius / mean nearest-neighbour spacing, from sensing at range to point-like targets.
RATIOS: tuple[float, ...] = (0.3, 0.1, 0.03, 0.01, 0.003, 0.001)


def _reference(instance: str, m: int) -> BestKnown:
    for entry in mtsp_references():
        if entry.instance == instance and entry.m == m:
            return entry
    raise KeyError(f"no min-max mTSP reference for {instance} m = {m}")


def corollary_mission(points: np.ndarray, m: int, ratio: float, name: str) -> Mission:
    """Targets at points[1:], m vehicles on closed tours from and back to points[0], one k
    for all targets such that the pass radius is `ratio` x the mean nearest-neighbour spacing.

    Low-snr pass radii grow as k^(4/3) (a straight pass at miss distance d collects
    pi k^4 / (2 d^3) per unit gain), so k follows from the radius at k = 1."""
    depot, nodes = points[0], points[1:]
    spacing = float(cKDTree(nodes).query(nodes, k=2)[0][:, 1].mean())
    fleet = tuple(Vehicle(f"v{i + 1}", float(depot[0]), float(depot[1]), speed=1.0,
                          bandwidth=1.0, end=(float(depot[0]), float(depot[1])))
                  for i in range(m))

    def build(k: float) -> Mission:
        targets = tuple(Target(f"n{j + 2}", float(x), float(y), k=k, info=1.0)
                        for j, (x, y) in enumerate(nodes))
        return Mission(targets, fleet, Sensor.LOW_SNR, name=name)

    unit = float(pass_radii(build(1.0))[0])
    return build((ratio * spacing / unit) ** 0.75)


def run_corollary(*, missions: Sequence[tuple[str, int]] = MISSIONS,
                  ratios: Sequence[float] = RATIOS, iterations: int, seed: int,
                  report: Callable[[str], None]) -> tuple[list[dict], dict]:
    """One row per mission and rung of the ladder (see the module docstring)."""
    rows = []
    for instance, m in missions:
        entry = _reference(instance, m)
        points = mtsp_instance(entry).points
        for ratio in ratios:
            mission = corollary_mission(points, m, ratio, f"{instance}-m{m}")
            radius = float(pass_radii(mission)[0])
            began = time.perf_counter()
            result = plan(mission, iterations=iterations, seed=seed)
            wall = time.perf_counter() - began
            tf = result.mission_time
            row = {"instance": instance, "vehicles": m, "size": len(mission.targets),
                   "radius_ratio": ratio, "k": float(mission.targets[0].k),
                   "pass_radius": radius, "tf": tf, "verified": bool(result.ok),
                   "reference": entry.value, "reference_source": entry.source,
                   "ratio_to_reference": tf / entry.value, "wall_s": wall}
            if result.bound is not None:
                row.update(lower_bound=result.bound.seconds, bound_block=result.bound.block,
                           bound_details=dict(result.bound.details),
                           bound_over_tf=result.bound.seconds / tf,
                           bound_over_reference=result.bound.seconds / entry.value)
            rows.append(row)
            report(f"corollary {instance} m={m} radius/spacing {ratio:g}: t_f {tf:.6g} s, "
                   f"/ reference {tf / entry.value:.4f}, LB / t_f "
                   f"{row.get('bound_over_tf', float('nan')):.4f} ({wall:.1f} s)")
    settings = {"missions": [f"{i} m={m}" for i, m in missions], "radius_ratios": list(ratios),
                "iterations": iterations, "seed": seed, "sensor": "low-snr",
                "speed": 1.0, "bandwidth": 1.0, "info": 1.0,
                "ends": "every vehicle starts and ends at the depot (closed tours)"}
    return rows, settings
