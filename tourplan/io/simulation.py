"""A simulation's files: simulation.json (the spec's summary), estimates.csv (the estimate
histories) and, when asked, its three pictures; written atomically like a plan's."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..estimation import QUANTITIES
from .folders import atomic_directory

if TYPE_CHECKING:
    from ..simulate import MonteCarloResult

__all__ = ["simulation_json", "estimates_csv", "write_simulation"]


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def simulation_json(result: MonteCarloResult) -> dict:
    """The spec's simulation.json object (per-target rows from the first run)."""
    first = result.runs[0]
    times = result.mission_times
    targets = []
    for j, target in enumerate(result.mission.targets):
        targets.append({
            "id": target.id,
            "k_true": float(first.truth[j, 3]), "k_est": float(first.estimate[j, 3]),
            "k_var": float(first.variance[j, 3]),
            "x_true": float(first.truth[j, 1]), "y_true": float(first.truth[j, 2]),
            "x_est": float(first.estimate[j, 1]), "y_est": float(first.estimate[j, 2]),
            "pos_var": float(0.5 * (first.variance[j, 1] + first.variance[j, 2])),
            "collected": _number(first.verification.collected[j]),
            "required": float(first.verification.required[j]),
            "satisfied": bool(first.verification.satisfied[j]),
        })
    nees = np.array([r.normalised_errors.sum() for r in result.runs])
    return {
        "runs": len(result.runs),
        "success_rate": result.success_rate,
        "mission_time": {"mean": float(times.mean()), "p95": float(np.percentile(times, 95)),
                         "min": float(times.min()), "max": float(times.max()),
                         "planned": result.settings.get("planned_mission_time")},
        "replans": {"mean": float(np.mean([r.replans for r in result.runs]))},
        "normalised_error": {"mean": float(nees.mean()),
                             "dof": int((first.history_variance[0] > 0).sum())},
        "targets": targets,
        "settings": result.settings,
    }


def estimates_csv(result: MonteCarloResult) -> str:
    """run,vehicle,target,t,quantity,estimate,variance: each run's estimate histories; vehicle
    is the one that learnt most about the target in that step (empty before any)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["run", "vehicle", "target", "t", "quantity", "estimate", "variance"])
    vehicle_ids = [v.id for v in result.mission.vehicles]
    for run, r in enumerate(result.runs):
        for h, t in enumerate(r.history_times):
            for j, target in enumerate(result.mission.targets):
                who = r.history_observer[h, j]
                name = vehicle_ids[who] if who >= 0 else ""
                for q, quantity in enumerate(QUANTITIES):
                    writer.writerow([run, name, target.id, f"{t:.6g}", quantity,
                                     repr(float(r.history_mean[h, j, q])),
                                     repr(float(r.history_variance[h, j, q]))])
    return buffer.getvalue()


def write_simulation(result: MonteCarloResult, out_dir: str | Path, *,
                     pictures: bool = True) -> Path:
    """simulation.json, estimates.csv and the plots (estimates.png, paths.png,
    mission_times.png), written atomically. matplotlib is imported only for the plots."""
    with atomic_directory(out_dir) as staging:
        (staging / "simulation.json").write_text(
            json.dumps(simulation_json(result), indent=2) + "\n", encoding="utf-8")
        (staging / "estimates.csv").write_text(estimates_csv(result), encoding="utf-8")
        if pictures:
            from ..plotting.simulation import save_simulation_pictures

            save_simulation_pictures(result, staging)
    return Path(out_dir)
