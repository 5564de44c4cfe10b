"""The information-filter integrator: what given paths really collect, target by target.

This module is the judge of every plan (ours, a baseline's, a user's). It integrates the exact
sensing model along whole piecewise-linear paths, about every target, summed over vehicles; it
shares nothing with the planner's approximations (disks, passes, clusters).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .errors import InputError
from .geometry.polyline import path_length, segment_lengths
from .mission import Mission, Sensor
from .sensing import polyline_low_snr, rate, segment_integrals

__all__ = [
    "SATISFACTION_TOLERANCE",
    "Verification",
    "path_length",
    "collected_information",
    "verify",
    "riccati_variance",
    "steady_state_variance",
]

# A target is satisfied when collected >= required * (1 - SATISFACTION_TOLERANCE) (the spec).
SATISFACTION_TOLERANCE = 1e-6
# Segment-target pairs evaluated at once: bounds memory at a few hundred MB.
_PAIRS_PER_CHUNK = 1_000_000


def collected_information(sensor: Sensor | str, points: np.ndarray, gain: float,
                          targets: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Nats collected about each target by one vehicle (gain = w/V) flying the polyline."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    total = np.zeros(len(targets))
    if len(points) < 2:
        return total
    if Sensor(sensor) is Sensor.LOW_SNR:  # compiled, without the (segments x targets) matrix
        return gain * polyline_low_snr(np.ascontiguousarray(points),
                                       np.ascontiguousarray(targets),
                                       np.ascontiguousarray(k, dtype=float))
    chunk = max(1, _PAIRS_PER_CHUNK // max(1, len(targets)))
    for lo in range(0, len(points) - 1, chunk):
        hi = min(len(points) - 1, lo + chunk)
        total += segment_integrals(sensor, points[lo:hi], points[lo + 1:hi + 1], targets,
                                   k).sum(axis=0)
    return gain * total


@dataclass(frozen=True)
class Verification:
    """What a set of paths collects: per target (in mission order) and per vehicle."""

    target_ids: tuple[str, ...]
    required: np.ndarray
    collected: np.ndarray
    vehicle_ids: tuple[str, ...]
    path_lengths: np.ndarray
    path_times: np.ndarray
    end_errors: tuple[str, ...] = ()

    @property
    def satisfied(self) -> np.ndarray:
        return self.collected >= self.required * (1.0 - SATISFACTION_TOLERANCE)

    @property
    def ok(self) -> bool:
        """Every target satisfied and every required end point reached."""
        return bool(self.satisfied.all()) and not self.end_errors

    @property
    def mission_time(self) -> float:
        """t_f: the largest end time over all vehicles."""
        return float(self.path_times.max()) if len(self.path_times) else 0.0

    @property
    def ratios(self) -> np.ndarray:
        """collected / required per target."""
        return self.collected / self.required

    @property
    def worst_margin(self) -> float:
        """min(collected / required) - 1: negative when some target is short."""
        return float(self.ratios.min() - 1.0)

    def to_dict(self) -> dict:
        """The spec's verify --json object, with `ok` and every end-point error, so that a
        script can tell why a run was not ok."""
        return {
            "mission_time": self.mission_time,
            "ok": self.ok,
            "end_errors": list(self.end_errors),
            "targets": [
                {"id": tid, "required": float(req), "collected": float(col),
                 "satisfied": bool(sat)}
                for tid, req, col, sat in zip(self.target_ids, self.required, self.collected,
                                              self.satisfied, strict=True)
            ],
        }


def verify(mission: Mission, paths: Mapping[str, np.ndarray]) -> Verification:
    """Integrate what every vehicle's polyline collects about every target.

    paths maps vehicle id -> (m, 2) points traversed at the vehicle's speed; a vehicle
    without a path stays at its start (time 0). A path must start at its vehicle's start;
    one that misses its required end point is reported in `end_errors`.
    """
    unknown = sorted(set(paths) - set(mission.vehicle_index))
    if unknown:
        raise InputError(f"path for unknown vehicle {unknown[0]!r}", column="vehicle")
    tolerance = 1e-6 * mission.scale
    collected = np.zeros(len(mission.targets))
    lengths = np.zeros(len(mission.vehicles))
    end_errors = []
    for i, vehicle in enumerate(mission.vehicles):
        points = np.asarray(paths.get(vehicle.id, [vehicle.start]), dtype=float).reshape(-1, 2)
        if len(points) == 0:
            points = np.array([vehicle.start])
        if not np.isfinite(points).all():
            raise InputError(f"path of vehicle {vehicle.id!r} has a non-finite point")
        if np.hypot(*(points[0] - vehicle.start)) > tolerance:
            raise InputError(
                f"path of vehicle {vehicle.id!r} starts at ({points[0][0]:g}, {points[0][1]:g}), "
                f"not at the vehicle's start ({vehicle.x:g}, {vehicle.y:g})")
        if vehicle.end is not None and np.hypot(*(points[-1] - vehicle.end)) > tolerance:
            end_errors.append(f"vehicle {vehicle.id!r} ends at ({points[-1][0]:g}, "
                              f"{points[-1][1]:g}), not at its required end "
                              f"({vehicle.end[0]:g}, {vehicle.end[1]:g})")
        lengths[i] = path_length(points)
        collected += collected_information(mission.sensor, points, vehicle.gain,
                                           mission.positions, mission.visibility)
    speeds = np.array([v.speed for v in mission.vehicles])
    return Verification(
        target_ids=tuple(t.id for t in mission.targets),
        required=mission.required.copy(),
        collected=collected,
        vehicle_ids=tuple(v.id for v in mission.vehicles),
        path_lengths=lengths,
        path_times=lengths / speeds,
        end_errors=tuple(end_errors),
    )


def riccati_variance(sensor: Sensor | str, points: np.ndarray, speed: float, bandwidth: float,
                     target: tuple[float, float], k: float, p0: float,
                     process_noise: float = 0.0, *, rtol: float = 1e-11,
                     atol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """The covariance form of the filter along a path: Pdot = -P C^T R_v^-1 C P + R_w.

    With C = sqrt(w) and R_v^-1 = f(r) (k^4/r^4 for low-snr) this is the paper's Section III
    filter; with R_w = 0 its solution is 1/(1/p0 + I(t)). Returns the times at the path's
    vertices and P there, integrated with scipy (DOP853, segment by segment).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    seg = segment_lengths(points)
    times = np.concatenate([[0.0], np.cumsum(seg) / speed])
    target_xy = np.asarray(target, dtype=float)
    variances = [float(p0)]
    for i in range(len(seg)):  # segment by segment: the range is smooth within each
        if seg[i] == 0:
            variances.append(variances[-1])
            continue
        velocity = (points[i + 1] - points[i]) * speed / seg[i]

        def derivative(t: float, p: np.ndarray, i: int = i, velocity: np.ndarray = velocity):
            r = np.hypot(*(points[i] + (t - times[i]) * velocity - target_xy))
            return -p * p * bandwidth * rate(sensor, k, r) + process_noise

        solution = solve_ivp(derivative, (times[i], times[i + 1]), [variances[-1]],
                             method="DOP853", rtol=rtol, atol=atol)
        variances.append(float(solution.y[0, -1]))
    return times, np.array(variances)


def steady_state_variance(process_noise: float, k: float, r: float, bandwidth: float,
                          sensor: Sensor | str = Sensor.LOW_SNR) -> float:
    """The paper's eq. 56: P_ss = sqrt(R_w R_v / C^2), with R_v = 1/f(r) and C^2 = w."""
    return float(np.sqrt(process_noise / (bandwidth * rate(sensor, k, r))))
