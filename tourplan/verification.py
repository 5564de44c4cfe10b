"""The information-filter integrator: what given paths really collect, target by target.

This module is the judge of every plan (ours, a baseline's, a user's). It integrates the exact
sensing model along whole piecewise-linear paths, about every target, summed over vehicles; it
shares nothing with the planner's approximations (disks, passes, clusters). Large missions are
integrated near each target only, with a rigorous bound on the rest (`verify`), at a cost that
grows with segments x nearby targets rather than segments x targets.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from scipy.integrate import solve_ivp
from scipy.spatial import cKDTree

from .errors import InputError
from .geometry.polyline import path_length, segment_lengths
from .mission import PATH_END_TOLERANCE, Mission, Sensor
from .sensing import (
    kernel_arrays,
    paired_segment_integrals,
    polyline_low_snr,
    rate,
    segment_integrals,
)

__all__ = [
    "SATISFACTION_TOLERANCE",
    "DENSE_PAIRS",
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
# The far field (`verify`): up to this many segment-target pairs, every pair is integrated.
DENSE_PAIRS = 2_000_000
# The first cut-off, in units of the median k; it grows by _CUTOFF_GROWTH for the targets whose
# verdict the far bound leaves open.
_FIRST_CUTOFF_IN_K = 30.0
_CUTOFF_GROWTH = 4.0
# Cells per cut-off (the pyramid's finest side), cells per piece of a segment (at most), and
# the largest cell side / distance at which a pyramid cell is bounded as a whole.
_CELLS_PER_CUTOFF = 8
_CELLS_PER_PIECE = 2
_OPENING = 0.5
# Caps on the pieces, on the finest level's cells and on its side (the cell grows to stay under).
_MAX_PIECES = 10_000_000
_MAX_CELLS = 4_000_000
_MAX_SIDE = 4_000
# Targets per cKDTree query (bounds the pair list's memory).
_TARGETS_PER_QUERY = 20_000


def collected_information(sensor: Sensor | str, points: np.ndarray, gain: float,
                          targets: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Nats collected about each target by one vehicle (gain = w/V) flying the polyline."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    targets = np.asarray(targets, dtype=float).reshape(-1, 2)
    total = np.zeros(len(targets))
    if len(points) < 2:
        return total
    if Sensor(sensor) is Sensor.LOW_SNR:  # compiled, without the (segments x targets) matrix
        return gain * polyline_low_snr(*kernel_arrays(points, targets, k))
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
    # Upper bound on what the segments left out of `collected` add (0 where all were integrated)
    far_bound: np.ndarray | None = None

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
    def largest_far_bound(self) -> float:
        """The largest far-field bound over the targets (nats; 0 when all pairs were
        integrated): every collected value is within it of the dense integral."""
        if self.far_bound is None or not len(self.far_bound):
            return 0.0
        return float(self.far_bound.max())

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
            "far_bound": self.largest_far_bound,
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

    Each target is integrated exactly along the segments near it (`_near_and_far`); what the
    other segments add is counted as zero in `collected` and bounded in `far_bound`: with
    pieces of at most l metres cut from the segments, and their gain x length summed on
    square cells c of a pyramid, far_bound_j = k_j^4 sum_c mass_c / (dist(target_j, c) -
    l/2)^4, which is at least what the left-out segments collect (low-snr's rate is
    w k^4 / r^4; shannon's w ln(1 + k^4/r^4) is less). So dense - far_bound <= collected <=
    dense. Where that bound could change a verdict, the cut-off grows (x _CUTOFF_GROWTH) for
    that target until it cannot, or until every segment is near (then the bound is 0); so
    `satisfied` is the dense integrator's verdict. Up to DENSE_PAIRS segment-target pairs,
    every pair is integrated (far_bound 0).
    """
    unknown = sorted(set(paths) - set(mission.vehicle_index))
    if unknown:
        raise InputError(f"path for unknown vehicle {unknown[0]!r}", column="vehicle")
    tolerance = PATH_END_TOLERANCE * mission.scale
    lengths = np.zeros(len(mission.vehicles))
    polylines = []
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
        polylines.append((points, vehicle.gain))
    collected, far_bound = _collect(mission, _Segments.of(polylines))
    speeds = np.array([v.speed for v in mission.vehicles])
    return Verification(
        target_ids=tuple(t.id for t in mission.targets),
        required=mission.required.copy(),
        collected=collected,
        vehicle_ids=tuple(v.id for v in mission.vehicles),
        path_lengths=lengths,
        path_times=lengths / speeds,
        end_errors=tuple(end_errors),
        far_bound=far_bound,
    )


def load_far_field_kernels(mission: Mission, paths: Mapping[str, np.ndarray]) -> None:
    """Compile (or load from numba's cache) what the far field of a large mission's
    verification runs, on a small mission's paths: `verify` only reaches it above
    DENSE_PAIRS, and a planner's first such verification should not pay for it."""
    polylines = [(np.asarray(paths[v.id], dtype=float).reshape(-1, 2), v.gain)
                 for v in mission.vehicles if v.id in paths]
    segments = _Segments.of(polylines)
    if len(segments):
        _near_and_far(mission, segments, np.arange(len(mission.targets)),
                      _FIRST_CUTOFF_IN_K * float(np.median(mission.visibility)))


@dataclass(frozen=True)
class _Segments:
    """Every vehicle's segments of positive length, with the flying vehicle's gain (w/V)."""

    starts: np.ndarray
    ends: np.ndarray
    gains: np.ndarray
    lengths: np.ndarray

    @classmethod
    def of(cls, polylines: list[tuple[np.ndarray, float]]) -> _Segments:
        starts = [p[:-1] for p, _ in polylines]
        ends = [p[1:] for p, _ in polylines]
        gains = [np.full(len(p) - 1, g) for p, g in polylines]
        starts, ends, gains = (np.concatenate(a) if a else np.zeros(0) for a in (starts, ends,
                                                                                   gains))
        starts, ends = starts.reshape(-1, 2), ends.reshape(-1, 2)
        lengths = np.hypot(*(ends - starts).T)
        keep = lengths > 0
        return cls(starts[keep], ends[keep], gains[keep], lengths[keep])

    def __len__(self) -> int:
        return len(self.lengths)


def _collect(mission: Mission, segments: _Segments) -> tuple[np.ndarray, np.ndarray]:
    """(collected, far_bound) per target: see `verify`."""
    n = len(mission.targets)
    collected = np.zeros(n)
    far_bound = np.zeros(n)
    threshold = mission.required * (1.0 - SATISFACTION_TOLERANCE)
    undecided = np.arange(n)
    cutoff = _FIRST_CUTOFF_IN_K * float(np.median(mission.visibility)) if n else 0.0
    while len(undecided) and len(segments):
        if len(undecided) * len(segments) <= DENSE_PAIRS:
            targets, near = np.divmod(np.arange(len(undecided) * len(segments)), len(segments))
            bound = np.zeros(len(undecided))
        else:
            targets, near, bound, cutoff = _near_and_far(mission, segments,
                                                         undecided, cutoff)
        part = _integrate(mission, segments, undecided, targets, near)
        collected[undecided] = part
        far_bound[undecided] = bound
        open_ = (part < threshold[undecided]) & (part + bound >= threshold[undecided])
        undecided = undecided[open_]
        cutoff *= _CUTOFF_GROWTH
    return collected, far_bound


def _integrate(mission: Mission, segments: _Segments, chosen: np.ndarray, targets: np.ndarray,
               near: np.ndarray) -> np.ndarray:
    """Nats collected about each chosen target along its paired segments: pair p is
    (segment near[p], target chosen[targets[p]])."""
    total = np.zeros(len(chosen))
    for lo in range(0, len(targets), _PAIRS_PER_CHUNK):
        t = targets[lo:lo + _PAIRS_PER_CHUNK]
        s = near[lo:lo + _PAIRS_PER_CHUNK]
        j = chosen[t]
        values = paired_segment_integrals(mission.sensor, segments.starts[s], segments.ends[s],
                                          mission.positions[j], mission.visibility[j])
        total += np.bincount(t, weights=segments.gains[s] * values, minlength=len(chosen))
    return total


def _near_and_far(mission: Mission, segments: _Segments, chosen: np.ndarray,
                  cutoff: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Near pairs (target index into chosen, segment) and the far bound per chosen target at
    a cut-off of at least `cutoff` (returned: it grows where the pieces would be too many).

    Segments are cut into pieces no longer than _CELLS_PER_PIECE cells (a cell is cut-off /
    _CELLS_PER_CUTOFF); a segment is near a target when one of its pieces' midpoints lies
    within the cut-off (scipy's cKDTree finds them, in the same shifted coordinates as the
    pyramid, so that both see the same distances). Every other segment's pieces lie in
    pyramid cells that `_far_field_bounds` bounds: a piece of length l whose points are all
    at least delta from the target collects at most gain k^4 l / delta^4 (low-snr: the rate
    is k^4/r^4; shannon: ln(1 + x) <= x), with delta = distance to the cell - l/2.
    """
    span = np.ptp(np.vstack([segments.starts, segments.ends]), axis=0)
    cell = max(cutoff / _CELLS_PER_CUTOFF, float(segments.lengths.sum()) / _MAX_PIECES,
               float(np.sqrt(span[0] * span[1] / _MAX_CELLS)), float(span.max()) / _MAX_SIDE)
    cutoff = _CELLS_PER_CUTOFF * cell
    piece = _CELLS_PER_PIECE * cell
    pieces = np.maximum(1, np.ceil(segments.lengths / piece)).astype(np.int64)
    owner = np.repeat(np.arange(len(segments)), pieces)
    first = np.cumsum(pieces) - pieces
    fraction = (np.arange(len(owner)) - first[owner] + 0.5) / pieces[owner]
    middles = segments.starts[owner] + fraction[:, None] * (segments.ends
                                                            - segments.starts)[owner]
    masses = segments.gains[owner] * segments.lengths[owner] / pieces[owner]
    corner = middles.min(axis=0)
    middles -= corner
    positions = np.ascontiguousarray(mission.positions[chosen] - corner)
    piece_tree = cKDTree(middles)
    found_targets, found_segments = [], []
    for lo in range(0, len(chosen), _TARGETS_PER_QUERY):
        pairs = cKDTree(positions[lo:lo + _TARGETS_PER_QUERY]).sparse_distance_matrix(
            piece_tree, cutoff, output_type="ndarray")
        keys = np.sort((pairs["i"].astype(np.int64) + lo) * len(segments) + owner[pairs["j"]])
        keys = keys[np.r_[True, keys[1:] != keys[:-1]]] if len(keys) else keys
        found_targets.append(keys // len(segments))
        found_segments.append(keys % len(segments))
    pyramid = _Pyramid.of(middles, masses, cell)
    sums = _far_field_bounds(pyramid.masses, pyramid.offsets, pyramid.shapes, cell,
                             0.5 * piece, positions, cutoff * (1.0 - 1e-12), _OPENING)
    bound = mission.visibility[chosen] ** 4 * sums
    return np.concatenate(found_targets), np.concatenate(found_segments), bound, cutoff


@dataclass(frozen=True)
class _Pyramid:
    """Piece masses summed on square cells, level 0 of side `cell`, each next level of
    twice the side, up to one cell; levels stored one after the other, row-major."""

    masses: np.ndarray
    offsets: np.ndarray
    shapes: np.ndarray

    @classmethod
    def of(cls, middles: np.ndarray, masses: np.ndarray, cell: float) -> _Pyramid:
        shape = np.floor(middles.max(axis=0) / cell).astype(np.int64) + 1
        index = np.minimum(np.floor(middles / cell).astype(np.int64), shape - 1)
        level = np.bincount(index[:, 0] * shape[1] + index[:, 1], weights=masses,
                            minlength=int(shape.prod())).reshape(shape)
        levels = [level]
        while level.shape != (1, 1):
            padded = np.zeros((level.shape[0] + level.shape[0] % 2,
                               level.shape[1] + level.shape[1] % 2))
            padded[:level.shape[0], :level.shape[1]] = level
            level = padded[0::2, 0::2] + padded[1::2, 0::2] + padded[0::2, 1::2] \
                + padded[1::2, 1::2]
            levels.append(level)
        sizes = [lv.size for lv in levels]
        return cls(np.concatenate([lv.ravel() for lv in levels]),
                   np.cumsum([0] + sizes[:-1]).astype(np.int64),
                   np.array([lv.shape for lv in levels], dtype=np.int64))


@njit(cache=True, parallel=True)
def _far_field_bounds(masses: np.ndarray, offsets: np.ndarray, shapes: np.ndarray, cell: float,
                      half_piece: float, targets: np.ndarray, cutoff: float,
                      opening: float) -> np.ndarray:
    """Per target, the sum of mass / delta^4 over pyramid cells, delta = the distance from the
    target to the cell less half a piece, skipping the cells whose every point lies within the
    cut-off (their pieces are near). A cell is taken whole once its side is at most
    `opening` x delta; level-0 cells always are (delta >= cutoff - (sqrt 2 + 1) cells > 0
    there, since cutoff = 8 cells and pieces are at most 2)."""
    top = len(offsets) - 1
    out = np.zeros(targets.shape[0])
    for t in prange(targets.shape[0]):
        tx, ty = targets[t, 0], targets[t, 1]
        stack = np.empty((4 * top + 8, 3), dtype=np.int64)
        stack[0] = (top, 0, 0)
        depth = 1
        total = 0.0
        while depth:
            depth -= 1
            level, i, j = stack[depth]
            mass = masses[offsets[level] + i * shapes[level, 1] + j]
            if mass == 0.0:
                continue
            side = cell * 2.0**level
            x0, y0 = i * side, j * side
            near_x = max(x0 - tx, 0.0, tx - x0 - side)
            near_y = max(y0 - ty, 0.0, ty - y0 - side)
            far_x = max(abs(tx - x0), abs(tx - x0 - side))
            far_y = max(abs(ty - y0), abs(ty - y0 - side))
            if math.hypot(far_x, far_y) < cutoff:
                continue
            nearest = math.hypot(near_x, near_y)
            delta = nearest - half_piece
            if level == 0 or (nearest >= cutoff and side <= opening * delta):
                total += mass / delta**4
                continue
            for ci in range(2 * i, min(2 * i + 2, shapes[level - 1, 0])):
                for cj in range(2 * j, min(2 * j + 2, shapes[level - 1, 1])):
                    stack[depth] = (level - 1, ci, cj)
                    depth += 1
        out[t] = total
    return out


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
